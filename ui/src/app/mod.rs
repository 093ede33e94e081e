//! The desktop app: open a character, predict its handles, prompt, watch the motion stream in, lock a
//! half of the body and regenerate the rest, keep every take, export a GLB.
//!
//! Each file imports only files below it: `document` (settings, takes, project files, history; no egui),
//! `worker` (the job thread), `dialogs`, `library` and `viewport` ← `state` (`TapmoApp`, its runtime) ←
//! what acts on the state (`generation`, `playback`, `scene`, `project`, `files`, `takes`), the panels
//! drawn from it (`rig`, `prompt`, `timeline`, `gizmos`) and the drivers `demo` and `bench_ui` ← this
//! file: the window, the frame and its layout.

use eframe::egui;
use std::path::PathBuf;

mod bench_ui;
mod demo;
mod dialogs;
mod document;
mod files;
mod generation;
mod gizmos;
mod library;
mod playback;
mod project;
mod prompt;
mod rig;
mod scene;
mod state;
mod takes;
#[cfg(test)]
mod tests;
mod timeline;
pub mod viewport;
mod worker;

use state::{FrameSample, Script, TapmoApp, default_character};
use viewport::viewport_ui;
use worker::{ModelPaths, Worker};

/// The app, opening `open` (a character or a project) if given, else the last character it had open.
pub fn run(open: Option<PathBuf>) -> anyhow::Result<()> {
    // Refused before a window opens: a typo on the command line is no empty app.
    if let Some(path) = &open {
        anyhow::ensure!(
            path.is_file(),
            "{}: no such file (expected a character .obj, .gltf, .glb or a project .tapmo)",
            path.display()
        );
    }
    run_with(None, None, None, open)
}

/// Opens the app; `bench_ui` (a number of generations, at least 2) makes it generate, print the UI
/// frame figures and the resident memory, and close; `shots` runs the scripted session of `demo.rs`
/// instead, saving screenshots there. Either autosaves every `autosave_every` (`None`: never); the
/// app itself (both `None`) autosaves as the user's app does. `open`: the file to open first.
pub fn run_with(
    bench_ui: Option<usize>,
    shots: Option<PathBuf>,
    autosave_every: Option<std::time::Duration>,
    open: Option<PathBuf>,
) -> anyhow::Result<()> {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([1280.0, 800.0])
            .with_title("TapMo"),
        renderer: eframe::Renderer::Wgpu,
        depth_buffer: 0,
        // egui draws flat colours, so dithering buys nothing visible; on a software rasteriser it is
        // ≈ 10 % of the frame.
        dithering: false,
        ..Default::default()
    };
    eframe::run_native(
        "TapMo",
        options,
        Box::new(|cc| {
            // Power users and tests can point the app at other weights.
            let models = ModelPaths {
                diffusion: std::env::var_os("TAPMO_DIFFUSION").map(PathBuf::from),
                handles: std::env::var_os("TAPMO_HANDLES").map(PathBuf::from),
            };
            // A benchmark or the scripted session starts from the defaults, not the user's last
            // session (a preference saved long ago changed what the screenshots show), and saves none.
            let scripted = bench_ui.is_some() || shots.is_some();
            let mut app = TapmoApp::new(cc, models, !scripted, open);
            app.session.bench_ui = bench_ui.is_some();
            if scripted {
                app.session.autosave_every = autosave_every;
            }
            app.session.bench_generations = bench_ui.unwrap_or(0).max(2);
            app.session.demo =
                shots.map(|dir| -> Box<dyn Script> { Box::new(demo::Demo::new(dir)) });
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}

/// What the app opens at start: the file named on the command line, else the last character it had
/// open (if it is still there), else the bundled one.
fn start_file(open: Option<PathBuf>, recent: &[PathBuf]) -> PathBuf {
    open.or_else(|| recent.first().cloned().filter(|p| p.exists()))
        .unwrap_or_else(default_character)
}

impl TapmoApp {
    /// The app in its window: the saved preferences back (with `preferences`), the viewport's renderer
    /// installed, the worker started on the best device for the networks, `open` (the file named on
    /// the command line) or else the last character (or the bundled one) opening.
    pub fn new(
        cc: &eframe::CreationContext<'_>,
        models: ModelPaths,
        preferences: bool,
        open: Option<PathBuf>,
    ) -> Self {
        let mut app: TapmoApp = cc
            .storage
            .filter(|_| preferences)
            .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
            .unwrap_or_default();
        app.migrate_defaults();
        app.session.preferences = preferences;
        app.session.autosave_every = preferences.then_some(project::AUTOSAVE_EVERY);
        let mut real_gpu = false;
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            viewport::install(rs);
            use eframe::egui_wgpu::wgpu::DeviceType;
            let kind = rs.adapter.get_info().device_type;
            app.session.software_gpu = kind == DeviceType::Cpu;
            real_gpu = matches!(
                kind,
                DeviceType::DiscreteGpu | DeviceType::IntegratedGpu | DeviceType::VirtualGpu
            );
        }
        app.session.inference = tapmo::compute::inference_backend(real_gpu);
        tracing::info!("networks run on {}", app.session.inference.label());
        let ctx = cc.egui_ctx.clone();
        app.session.worker = Some(Worker::spawn(models, app.session.inference, move || {
            ctx.request_repaint()
        }));
        let start = start_file(open, &app.recent);
        app.open(start);
        app
    }

    fn side_panel_ui(&mut self, ui: &mut egui::Ui) {
        ui.heading("TapMo");
        ui.separator();
        self.character_ui(ui);
        ui.separator();
        self.rig_ui(ui);
        ui.separator();
        self.prompt_ui(ui);
        ui.separator();
        self.takes_ui(ui);
        ui.separator();
        self.project_ui(ui);
    }
}

impl eframe::App for TapmoApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let sample = FrameSample {
            interval_ms: ui.input(|i| i.unstable_dt) * 1e3,
            work_ms: frame.info().cpu_usage.map(|s| s * 1e3),
        };
        if self.rt.generating {
            self.rt.generating_frames.push(sample);
        } else if let Some(idle) = &mut self.rt.idle_frames {
            idle.push(sample);
        }
        self.poll();
        if let Some(mut demo) = self.session.demo.take() {
            demo.step(self, ui.ctx());
            self.session.demo = Some(demo);
        } else if self.session.bench_ui {
            self.bench_ui_step(ui.ctx());
        }
        let dt = ui.input(|i| i.stable_dt).min(0.1);
        self.advance(dt);
        let dropped: Vec<PathBuf> = ui.ctx().input(|i| {
            i.raw
                .dropped_files
                .iter()
                .map(|f| f.path().to_path_buf())
                .collect()
        });
        if let Some(p) = dropped.into_iter().next() {
            self.request_open(p);
        }
        self.dialog_answer();
        self.confirm_open_ui(ui.ctx());
        egui::Panel::left("side").min_size(300.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| self.side_panel_ui(ui));
        });
        egui::Panel::bottom("timeline").show(ui, |ui| self.timeline_ui(ui));
        // No panel fill: the viewport covers the central panel, and on a software rasteriser filling
        // it first was a quarter of the frame.
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| {
                let bounds = self
                    .rt
                    .mesh
                    .as_ref()
                    .and_then(|m| m.bounds())
                    .map(|b| (b.min, b.max));
                // Following shifts the view by how far the body has moved; the user's own orbit and pan stay.
                let shift = if self.follow {
                    self.body_shift()
                } else {
                    glam::Vec3::ZERO
                };
                self.camera.target += shift;
                let rect = ui.available_rect_before_wrap();
                let aspect = rect.width() / rect.height().max(1.0);
                let scene = self.scene(aspect);
                let mut camera = self.camera.clone();
                let response = viewport_ui(ui, &mut camera, scene, bounds, self.viewport_scale());
                self.camera = camera;
                self.gizmos_ui(ui, &response, aspect);
                if let (Some(b), Some(a)) = (
                    self.compared(),
                    self.rt.current.and_then(|i| self.rt.takes.get(i)),
                ) {
                    ui.painter().text(
                        rect.left_top() + egui::vec2(10.0, 10.0),
                        egui::Align2::LEFT_TOP,
                        format!("left: {} · right: {}", a.name, b.name),
                        egui::FontId::proportional(14.0),
                        egui::Color32::from_gray(220),
                    );
                }
                self.camera.target -= shift;
            });
        self.shortcuts(ui.ctx());
        // One undo step per finished edit: a slider drag records when the pointer lets go.
        if !ui.ctx().input(|i| i.pointer.any_down()) {
            self.record_edit();
        }
        self.autosave();
        if self.rt.playing || self.rt.generating {
            ui.ctx().request_repaint();
        }
    }

    fn save(&mut self, storage: &mut dyn eframe::Storage) {
        if self.session.preferences {
            eframe::set_value(storage, eframe::APP_KEY, self);
        }
    }
}
