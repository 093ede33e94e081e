//! The 3D viewport inside egui: camera controls and the wgpu paint callback.

pub mod camera;
pub mod render;

pub use camera::OrbitCamera;
use eframe::egui;
pub use render::{GpuVertex, Scene, ViewportCallback, install};

/// Draws the scene filling the available space and applies the camera controls. Returns the response
/// (clicks pick handles in the caller).
/// The scene's camera matrices are replaced by `camera`'s after this frame's input. `scale` (≤ 1) draws
/// the 3D picture at that fraction of the screen's resolution.
pub fn viewport_ui(
    ui: &mut egui::Ui,
    camera: &mut OrbitCamera,
    mut scene: Scene,
    bounds: Option<(glam::Vec3, glam::Vec3)>,
    scale: f32,
) -> egui::Response {
    let rect = ui.available_rect_before_wrap();
    let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
    let shift = ui.input(|i| i.modifiers.shift);
    let delta = response.drag_delta();
    if response.dragged_by(egui::PointerButton::Middle) && shift {
        camera.pan(delta.x, delta.y, rect.height());
    } else if response.dragged_by(egui::PointerButton::Middle)
        || response.dragged_by(egui::PointerButton::Primary)
    {
        camera.orbit(delta.x, delta.y);
    } else if response.dragged_by(egui::PointerButton::Secondary) {
        camera.pan(delta.x, delta.y, rect.height());
    }
    if response.hovered() {
        let wheel = ui.input(|i| i.smooth_scroll_delta.y);
        if wheel != 0.0 {
            camera.zoom(wheel);
        }
        if let (true, Some((lo, hi))) = (ui.input(|i| i.key_pressed(egui::Key::F)), bounds) {
            camera.frame(lo, hi);
        }
    }
    let aspect = rect.width() / rect.height().max(1.0);
    let ppp = ui.ctx().pixels_per_point() * scale.clamp(0.25, 1.0);
    let size_px = [
        (rect.width() * ppp).round().max(1.0) as u32,
        (rect.height() * ppp).round().max(1.0) as u32,
    ];
    scene.clip_from_world = camera.clip_from_world(aspect);
    scene.eye = camera.eye();
    let cb = ViewportCallback { scene, size_px };
    ui.painter()
        .add(eframe::egui_wgpu::Callback::new_paint_callback(rect, cb));
    response
}
