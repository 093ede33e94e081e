//! Orbit camera with Blender-like controls: middle-drag (or left-drag, for trackpads) orbits,
//! shift + middle-drag pans, the wheel zooms, F frames everything.

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct OrbitCamera {
    pub target: Vec3,
    /// Radians about +Y; 0 looks at the character's front (from +Z).
    pub yaw: f32,
    pub pitch: f32,
    pub distance: f32,
    pub fov_y: f32,
}

impl Default for OrbitCamera {
    fn default() -> Self {
        Self {
            target: Vec3::new(0.0, 0.9, 0.0),
            yaw: 0.35,
            pitch: 0.2,
            distance: 3.5,
            fov_y: 40f32.to_radians(),
        }
    }
}

impl OrbitCamera {
    pub fn eye(&self) -> Vec3 {
        let dir = Vec3::new(
            self.yaw.sin() * self.pitch.cos(),
            self.pitch.sin(),
            self.yaw.cos() * self.pitch.cos(),
        );
        self.target + dir * self.distance
    }

    pub fn view(&self) -> Mat4 {
        glam::camera::rh::view::look_at_mat4(self.eye(), self.target, Vec3::Y)
    }

    /// wgpu clip space (depth 0..1).
    pub fn clip_from_world(&self, aspect: f32) -> Mat4 {
        let near = (self.distance * 0.01).max(1e-4);
        let far = self.distance * 100.0 + 10.0;
        glam::camera::rh::proj::directx::perspective(self.fov_y, aspect.max(1e-3), near, far)
            * self.view()
    }

    /// Drag by `(dx, dy)` pixels.
    pub fn orbit(&mut self, dx: f32, dy: f32) {
        self.yaw -= dx * 0.008;
        self.pitch = (self.pitch + dy * 0.008).clamp(-1.55, 1.55);
    }

    /// Moves the target in the view plane so that the point under the cursor follows it.
    pub fn pan(&mut self, dx: f32, dy: f32, viewport_height_px: f32) {
        let view = self.view();
        let right = Vec3::new(view.x_axis.x, view.y_axis.x, view.z_axis.x);
        let up = Vec3::new(view.x_axis.y, view.y_axis.y, view.z_axis.y);
        let per_px = 2.0 * self.distance * (self.fov_y * 0.5).tan() / viewport_height_px.max(1.0);
        self.target += (-right * dx + up * dy) * per_px;
    }

    pub fn zoom(&mut self, wheel: f32) {
        self.distance = (self.distance * (-wheel * 0.002).exp()).clamp(1e-3, 1e5);
    }

    /// Frames a bounding box from the current direction.
    pub fn frame(&mut self, lo: Vec3, hi: Vec3) {
        self.target = (lo + hi) * 0.5;
        let radius = ((hi - lo).length() * 0.5).max(1e-4);
        self.distance = radius / (self.fov_y * 0.5).sin() * 1.1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn framing_puts_the_box_in_view_and_zoom_is_bounded() {
        let mut c = OrbitCamera::default();
        c.frame(Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0));
        assert_eq!(c.target, Vec3::new(0.0, 1.0, 0.0));
        let m = c.clip_from_world(1.0);
        for corner in [Vec3::new(-1.0, 0.0, -1.0), Vec3::new(1.0, 2.0, 1.0)] {
            let p = m.project_point3(corner);
            assert!(
                p.x.abs() <= 1.0 && p.y.abs() <= 1.0 && (0.0..=1.0).contains(&p.z),
                "{p}"
            );
        }
        c.zoom(1e9);
        assert!(c.distance >= 1e-3);
        c.orbit(0.0, 1e6);
        assert!(c.pitch <= 1.55);
    }
}
