//! The desktop app: open a character, predict its handles, prompt, watch the motion stream in, lock a
//! half of the body and regenerate the rest, keep every take, export a GLB.
//!
//! Saved fields (`#[serde(default)]`) persist between runs; runtime state is `#[serde(skip)]`. All heavy
//! work runs on the [`Worker`]; the UI thread only polls its events.

use eframe::egui;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

mod demo;
mod dialogs;
mod document;
mod files;
mod library;
mod project;
mod takes;
#[cfg(test)]
mod tests;
pub mod viewport;
mod worker;

use crate::app::viewport::render::gpu_vertices;
use crate::app::viewport::{GpuVertex, OrbitCamera, Scene, viewport_ui};
use crate::app::worker::{Event, GenerateJob, Job, ModelPaths, Worker};
use tapmo::diffusion::animate::{BodyPreset, Keep, Segment};
use tapmo::diffusion::sample::{SampleOptions, Sampler};
use tapmo::mesh::Mesh;
use tapmo::motion::{HandleMotion, HandleRig};

pub fn run() -> anyhow::Result<()> {
    run_with(false, None)
}

/// Opens the app; `bench_ui` makes it generate once, print the UI frame figures and close; `shots`
/// runs the scripted session of `app_demo` instead, saving screenshots there.
pub fn run_with(bench_ui: bool, shots: Option<PathBuf>) -> anyhow::Result<()> {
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
            let mut app = TapmoApp::new(cc, models);
            app.rt.bench_ui = bench_ui;
            app.rt.demo = shots.map(crate::app::demo::Demo::new);
            Ok(Box::new(app))
        }),
    )
    .map_err(|e| anyhow::anyhow!("cannot open the window: {e}"))
}

/// Generation settings, kept with every take.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct Settings {
    pub prompt: String,
    pub seconds: f32,
    pub steps: usize,
    pub guidance: f32,
    pub seed: u64,
    /// σ (frames) of the temporal filter on the result; 0 = off.
    pub smoothing: f32,
    /// Optimise mesh distortion away after sampling (ARAP on the character's own mesh).
    pub fix_distortion: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            prompt: "a person walks forward".into(),
            seconds: 4.0,
            steps: 50,
            guidance: 2.5,
            seed: 1,
            smoothing: tapmo::motion::smooth::DEFAULT_SIGMA,
            fix_distortion: false,
        }
    }
}

#[derive(Clone)]
pub struct Take {
    pub name: String,
    pub settings: Settings,
    pub motion: HandleMotion,
    pub locked: Option<Keep>,
}

/// What is loaded now.
#[derive(Default)]
pub struct Runtime {
    pub worker: Option<Worker>,
    pub mesh_path: Option<PathBuf>,
    pub mesh: Option<Arc<Mesh>>,
    pub rig: Option<Arc<HandleRig>>,
    /// The character's own skeleton and skin, when it arrived rigged (exports can keep them).
    pub skeleton: Option<Arc<tapmo::rig::SkeletalRig>>,
    pub shape_feature: Option<Arc<Vec<f32>>>,
    pub takes: Vec<Take>,
    pub current: Option<usize>,
    /// A take shown beside the current one (both play together).
    pub compare: Option<usize>,
    /// x̂₀ of the generation running now, and its step.
    pub preview: Option<(usize, usize, HandleMotion)>,
    pub generating: bool,
    /// The running generation ends with the distortion fix.
    pub generating_fix: bool,
    pub time: f32,
    pub playing: bool,
    pub selected_handle: Option<usize>,
    pub status: String,
    pub error: Option<String>,
    pub version: u64,
    /// Events seen, for tests.
    pub previews_seen: usize,
    /// The project file this document was opened from or saved to.
    pub project_path: Option<PathBuf>,
    /// A project being opened: applied when its character has loaded.
    pub pending_project: Option<crate::app::document::Project>,
    pub history: crate::app::document::History,
    /// Bumped by every change of `takes`.
    pub takes_revision: u64,
    /// The history state last autosaved, and when.
    pub autosaved: Option<(u64, std::time::Instant)>,
    /// The autosave being written, on its own thread.
    pub autosaving: Option<std::thread::JoinHandle<()>>,
    /// Bumped by every recorded edit (for autosave).
    pub edits: u64,
    /// `edits` when the project was last saved or opened (unsaved takes make opening another file ask).
    pub saved_edits: Option<u64>,
    /// A file the user asked to open while takes were unsaved: waiting for their answer.
    pub confirm_open: Option<PathBuf>,
    pub dialogs: crate::app::dialogs::Dialogs,
    pub library: crate::app::library::Library,
    /// Opens (or closes) the library section once (the scripted session shows it).
    pub open_library: Option<bool>,
    /// The UI thread's frames while the current generation runs.
    pub generating_frames: Vec<crate::app::project::FrameSample>,
    /// `tapmo bench ui`: frames while a take plays and no job runs (the baseline of the figures above).
    pub idle_frames: Option<Vec<crate::app::project::FrameSample>>,
    /// `tapmo bench ui`: generate once when rigged, print the frame figures, close.
    pub bench_ui: bool,
    /// The GPU is a software rasteriser (lavapipe, llvmpipe).
    pub software_gpu: bool,
    /// Where the networks run (shown in the Generate button's tooltip).
    pub inference: tapmo::compute::Backend,
    /// The viewport's resolution scale this session (`tapmo bench ui` compares 1 and the reduced one).
    pub viewport_scale: Option<f32>,
    /// `tapmo bench ui --shots`: the scripted session that saves screenshots.
    pub demo: Option<crate::app::demo::Demo>,
    /// Times the GPU mesh was rebuilt (tests: a generation's previews must not rebuild it).
    pub gpu_mesh_builds: u64,
    /// The GPU mesh for `(version, heatmap, selected handle)`.
    #[allow(clippy::type_complexity)]
    pub gpu_cache: Option<(
        (u64, bool, Option<usize>),
        Arc<Vec<GpuVertex>>,
        Arc<Vec<u32>>,
    )>,
}

#[derive(Serialize, Deserialize)]
#[serde(default)]
pub struct TapmoApp {
    pub recent: Vec<PathBuf>,
    pub camera: OrbitCamera,
    pub settings: Settings,
    pub heatmap: bool,
    pub wireframe: bool,
    pub grid: bool,
    pub speed: f32,
    pub looping: bool,
    /// The camera follows the character across the ground as it moves.
    pub follow: bool,
    /// Part of the document (projects keep it), not of the app's preferences: a lock needs a take.
    #[serde(skip)]
    pub lock: Option<Keep>,
    pub open_path: String,
    pub export_path: String,
    /// Export writes every take (one animation each) instead of the current one.
    pub export_all_takes: bool,
    /// A rigged character's export keeps its own skeleton, skin and bone names (the motion fitted
    /// onto its joints) instead of TapMo's handle bones.
    pub export_own_skeleton: bool,
    /// Export also writes the (current) take as BVH beside the GLB.
    pub export_bvh: bool,
    pub project_field: String,
    #[serde(skip)]
    pub rt: Runtime,
}

impl Default for TapmoApp {
    fn default() -> Self {
        Self {
            recent: Vec::new(),
            camera: OrbitCamera::default(),
            settings: Settings::default(),
            heatmap: false,
            wireframe: false,
            grid: true,
            speed: 1.0,
            looping: true,
            follow: true,
            lock: None,
            open_path: String::new(),
            export_path: "take.glb".into(),
            export_all_takes: false,
            export_own_skeleton: true,
            export_bvh: false,
            project_field: String::new(),
            rt: Runtime::default(),
        }
    }
}

/// The character opened when nothing else is: bundled with the app (CC0).
pub fn default_character() -> PathBuf {
    tapmo::assets::assets_dir().join("characters/Casual.glb")
}

impl TapmoApp {
    pub fn new(cc: &eframe::CreationContext<'_>, models: ModelPaths) -> Self {
        let mut app: TapmoApp = cc
            .storage
            .and_then(|s| eframe::get_value(s, eframe::APP_KEY))
            .unwrap_or_default();
        let mut real_gpu = false;
        if let Some(rs) = cc.wgpu_render_state.as_ref() {
            crate::app::viewport::install(rs);
            use eframe::egui_wgpu::wgpu::DeviceType;
            let kind = rs.adapter.get_info().device_type;
            app.rt.software_gpu = kind == DeviceType::Cpu;
            real_gpu = matches!(
                kind,
                DeviceType::DiscreteGpu | DeviceType::IntegratedGpu | DeviceType::VirtualGpu
            );
        }
        app.rt.inference = tapmo::compute::inference_backend(real_gpu);
        tracing::info!("networks run on {}", app.rt.inference.label());
        let ctx = cc.egui_ctx.clone();
        app.rt.worker = Some(Worker::spawn(models, app.rt.inference, move || {
            ctx.request_repaint()
        }));
        let start = app
            .recent
            .first()
            .cloned()
            .filter(|p| p.exists())
            .unwrap_or_else(default_character);
        app.open(start);
        app
    }

    pub(crate) fn worker(&self) -> Option<&Worker> {
        self.rt.worker.as_ref()
    }

    pub fn open(&mut self, path: PathBuf) {
        if path
            .extension()
            .is_some_and(|e| e == crate::app::document::EXTENSION || e == "autosave")
        {
            self.open_project(&path);
            return;
        }
        self.rt.status = format!("loading {}", path.display());
        if let Some(w) = self.worker() {
            w.submit(Job::Load(path));
        }
    }

    pub fn generate(&mut self) {
        let (Some(mesh), Some(rig), Some(shape)) =
            (&self.rt.mesh, &self.rt.rig, &self.rt.shape_feature)
        else {
            self.rt.error = Some("Predict the rig first (Rig ▸ Predict handles).".into());
            return;
        };
        let lock = match (self.lock.clone(), self.rt.current) {
            (Some(k), Some(_)) if k.handles(rig).is_empty() => {
                self.rt.error = Some(
                    "Nothing is kept: pick handles (Ctrl+click in the viewport) or choose a preset.".into(),
                );
                return;
            }
            (Some(k), Some(i)) => Some((self.rt.takes[i].motion.clone(), k)),
            (Some(_), None) => {
                self.rt.error =
                    Some("Locking needs a take to keep parts of: generate one first.".into());
                return;
            }
            _ => None,
        };
        let job = GenerateJob {
            mesh: mesh.clone(),
            rig: rig.clone(),
            shape_feature: shape.clone(),
            segments: self
                .settings
                .prompt
                .split(" then ")
                .map(|p| Segment {
                    prompt: p.trim().to_string(),
                    seconds: self.settings.seconds,
                })
                .collect(),
            options: SampleOptions {
                frames: 1,
                steps: self.settings.steps,
                guidance: self.settings.guidance,
                seed: self.settings.seed,
                sampler: Sampler::Ddim,
                smoothing: self.settings.smoothing,
                adaptation: false,
                ..Default::default()
            },
            lock,
            refine: self.settings.fix_distortion,
        };
        self.rt.generating = true;
        self.rt.generating_fix = self.settings.fix_distortion;
        self.rt.error = None;
        self.rt.status = "generating…".into();
        if let Some(w) = self.worker() {
            w.submit(Job::Generate(Box::new(job)));
        }
    }

    /// Applies the worker's events.
    pub fn poll(&mut self) {
        let events = self.worker().map(|w| w.poll()).unwrap_or_default();
        for e in events {
            self.apply(e);
        }
    }

    /// Applies one event of the worker.
    pub fn apply(&mut self, e: Event) {
        {
            match e {
                Event::Loaded(path, Ok(c)) => {
                    let c = *c;
                    self.rt.status =
                        format!("{}: {} vertices", path.display(), c.mesh.vertex_count());
                    if let Some(b) = c.mesh.bounds() {
                        self.camera.frame(b.min, b.max);
                    }
                    let mesh = Arc::new(c.mesh);
                    let pending = self.rt.pending_project.take();
                    self.rt = Runtime {
                        worker: self.rt.worker.take(),
                        mesh_path: Some(path.clone()),
                        mesh: Some(mesh.clone()),
                        skeleton: c.rig.map(Arc::new),
                        inference: self.rt.inference,
                        version: self.rt.version + 1,
                        status: std::mem::take(&mut self.rt.status),
                        project_path: self.rt.project_path.take(),
                        takes_revision: self.rt.takes_revision + 1,
                        edits: self.rt.edits,
                        dialogs: std::mem::take(&mut self.rt.dialogs),
                        library: std::mem::take(&mut self.rt.library),
                        bench_ui: self.rt.bench_ui,
                        software_gpu: self.rt.software_gpu,
                        viewport_scale: self.rt.viewport_scale,
                        demo: self.rt.demo.take(),
                        ..Default::default()
                    };
                    self.recent.retain(|p| p != &path);
                    self.recent.insert(0, path);
                    self.recent.truncate(10);
                    let rigged = match pending {
                        Some(p) => self.apply_project(p),
                        None => {
                            self.rt.project_path = None;
                            false
                        }
                    };
                    self.rt.history.reset(self.snapshot());
                    // Rig right away: everything else needs the handles.
                    if !rigged && let Some(w) = self.worker() {
                        w.submit(Job::Predict(mesh));
                    }
                }
                Event::Loaded(path, Err(e)) => {
                    self.rt.pending_project = None;
                    self.rt.error = Some(format!("Could not open {}: {e}", path.display()));
                }
                Event::Predicted(Ok(p)) => {
                    self.rt.status = format!("{} handles predicted", p.rig.handle_count());
                    self.rt.rig = Some(Arc::new(p.rig));
                    self.rt.shape_feature = Some(Arc::new(p.shape_feature));
                    self.rt.version += 1;
                }
                Event::Predicted(Err(e)) => self.rt.error = Some(format!("Rigging failed: {e}")),
                // The GPU skins the cached rest mesh with the preview's handles: nothing to rebuild.
                Event::Preview(step, steps, m) => {
                    self.rt.preview = Some((step, steps, m));
                    self.rt.previews_seen += 1;
                }
                Event::Generated(Ok(m)) => {
                    self.rt.generating = false;
                    self.report_frames();
                    self.rt.preview = None;
                    let n = self.rt.takes.len() + 1;
                    self.rt.takes.push(Take {
                        name: format!("take {n}"),
                        settings: self.settings.clone(),
                        motion: m,
                        locked: self.lock.clone(),
                    });
                    self.rt.current = Some(self.rt.takes.len() - 1);
                    self.rt.takes_revision += 1;
                    self.rt.time = 0.0;
                    self.rt.playing = true;
                    self.rt.status = format!("take {n} ready");
                    self.rt.version += 1;
                }
                Event::Generated(Err(e)) => {
                    self.rt.generating = false;
                    self.rt.generating_frames.clear();
                    self.rt.preview = None;
                    self.rt.error = Some(format!("Generation stopped: {e}"));
                }
                Event::Exported(Ok((p, note))) => {
                    self.rt.status = format!("exported {}: {note}", p.display())
                }
                Event::Exported(Err(e)) => self.rt.error = Some(format!("Export failed: {e}")),
            }
        }
    }

    /// The motion on screen: the streamed preview while generating, else the current take.
    fn shown_motion(&self) -> Option<&HandleMotion> {
        if let Some((_, _, m)) = &self.rt.preview {
            return Some(m);
        }
        self.rt
            .current
            .and_then(|i| self.rt.takes.get(i))
            .map(|t| &t.motion)
    }

    /// The rest mesh with its colours and top-4 handles, rebuilt only when the mesh, rig or colouring
    /// changes; the GPU skins it every frame.
    fn gpu_mesh(&mut self) -> (Arc<Vec<GpuVertex>>, Arc<Vec<u32>>, u64) {
        let key = (self.rt.version, self.heatmap, self.rt.selected_handle);
        if let Some((k, v, i)) = &self.rt.gpu_cache
            && *k == key
        {
            return (v.clone(), i.clone(), hash_key(key));
        }
        let (mut vertices, mut indices) = (Vec::new(), Vec::new());
        if let Some(mesh) = &self.rt.mesh {
            let colors = self.vertex_colors(mesh);
            vertices = gpu_vertices(mesh, self.rt.rig.as_deref(), &colors);
            indices = mesh.triangles.iter().flatten().copied().collect();
        }
        let (v, i) = (Arc::new(vertices), Arc::new(indices));
        self.rt.gpu_cache = Some((key, v.clone(), i.clone()));
        self.rt.gpu_mesh_builds += 1;
        (v, i, hash_key(key))
    }

    fn scene(&mut self, aspect: f32) -> Scene {
        let (vertices, indices, version) = self.gpu_mesh();
        let handle_matrices = match (self.shown_motion(), &self.rt.rig) {
            (Some(m), Some(rig))
                if m.frame_count() > 0
                    && rig.handle_count() <= crate::app::viewport::render::MAX_HANDLES =>
            {
                let f = ((self.rt.time * m.fps) as usize).min(m.frame_count() - 1);
                m.frame(f)
                    .world_rigids(&rig.handles)
                    .iter()
                    .map(|r| r.to_mat4())
                    .collect()
            }
            _ => Vec::new(),
        };
        let compare_matrices = self.compare_matrices();
        Scene {
            compare_matrices,
            version,
            vertices,
            indices,
            handle_matrices,
            clip_from_world: self.camera.clip_from_world(aspect),
            eye: self.camera.eye(),
            grid: self.grid,
            wireframe: self.wireframe,
        }
    }

    /// How finely the 3D view is drawn (1 = screen resolution). Half resolution on a software
    /// rasteriser gained only ≈ 10 % of the UI frame time (`tapmo bench ui`) for a visibly softer picture,
    /// so full resolution is the default everywhere; the benchmark still compares both.
    pub fn viewport_scale(&self) -> f32 {
        self.rt.viewport_scale.unwrap_or(1.0)
    }

    fn vertex_colors(&self, mesh: &Mesh) -> Vec<[f32; 3]> {
        let n = mesh.vertex_count();
        match (&self.rt.rig, self.heatmap) {
            (Some(rig), true) => {
                let k = rig.handle_count();
                (0..n)
                    .map(|v| {
                        let row = rig.row(v);
                        match self.rt.selected_handle {
                            Some(h) => heat(row[h]).map(|x| x.powf(2.2)),
                            None => {
                                let mut c = [0.0f32; 3];
                                for h in 0..k {
                                    // The palette is sRGB; the shader works in linear light.
                                    let hc = tapmo::render::handle_color(h).map(|x| x.powf(2.2));
                                    for i in 0..3 {
                                        c[i] += row[h] * hc[i];
                                    }
                                }
                                c
                            }
                        }
                    })
                    .collect()
            }
            _ => {
                let mut c = vec![[0.72, 0.74, 0.78]; n];
                for g in &mesh.groups {
                    let base = mesh
                        .materials
                        .get(g.material)
                        .map(|m| m.base_color)
                        .unwrap_or([0.72; 4]);
                    for t in &mesh.triangles[g.triangles.clone()] {
                        for &v in t {
                            c[v as usize] = [base[0], base[1], base[2]];
                        }
                    }
                }
                c
            }
        }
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

    fn rig_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Rig");
        match &self.rt.rig {
            None => {
                ui.label(if self.worker().is_some_and(Worker::busy) {
                    "predicting handles…"
                } else {
                    "no rig yet"
                });
            }
            Some(rig) => {
                let k = rig.handle_count();
                ui.label(format!("{k} handles (root in red)"));
                ui.checkbox(&mut self.heatmap, "Heatmap");
                let current = self
                    .rt
                    .selected_handle
                    .map(|h| rig.names[h].clone())
                    .unwrap_or("all handles".into());
                let names = rig.names.clone();
                egui::ComboBox::from_label("Handle")
                    .selected_text(current)
                    .show_ui(ui, |ui| {
                        ui.selectable_value(&mut self.rt.selected_handle, None, "all handles");
                        for (h, n) in names.iter().enumerate() {
                            ui.selectable_value(&mut self.rt.selected_handle, Some(h), n);
                        }
                    });
                if ui.button("Predict handles again").clicked()
                    && let (Some(w), Some(m)) = (self.worker(), &self.rt.mesh)
                {
                    w.submit(Job::Predict(m.clone()));
                }
            }
        }
        ui.horizontal(|ui| {
            ui.checkbox(&mut self.wireframe, "Wireframe");
            ui.checkbox(&mut self.grid, "Grid");
            ui.checkbox(&mut self.follow, "Follow")
                .on_hover_text("The camera moves with the character");
        });
    }

    fn prompt_ui(&mut self, ui: &mut egui::Ui) {
        ui.strong("Prompt");
        let label = ui.label("What should it do? (\"… then …\" chains clips)");
        ui.add(egui::TextEdit::multiline(&mut self.settings.prompt).desired_rows(2))
            .labelled_by(label.id);
        ui.add(egui::Slider::new(&mut self.settings.seconds, 1.0..=9.8).text("seconds"));
        ui.add(egui::Slider::new(&mut self.settings.steps, 5..=200).text("steps"));
        ui.add(egui::Slider::new(&mut self.settings.guidance, 0.0..=6.0).text("guidance"));
        ui.add(
            egui::Slider::new(&mut self.settings.smoothing, 0.0..=3.0).text("smoothing (frames)"),
        )
        .on_hover_text("Temporal filter on the generated motion; 0 keeps the raw sample");
        ui.checkbox(&mut self.settings.fix_distortion, "fix distortion")
            .on_hover_text(
                "After sampling, move the handles so the mesh keeps its edge lengths \
                 (as-rigid-as-possible): removes tearing on unusual characters, but also flattens \
                 the motion a little; locked handles are not touched",
            );
        ui.horizontal(|ui| {
            let label = ui.label("seed");
            ui.add(egui::DragValue::new(&mut self.settings.seed))
                .labelled_by(label.id);
        });
        ui.horizontal(|ui| {
            ui.label("Keep:");
            ui.selectable_value(&mut self.lock, None, "nothing");
            ui.selectable_value(
                &mut self.lock,
                Some(BodyPreset::LowerBody.into()),
                "lower body",
            );
            ui.selectable_value(
                &mut self.lock,
                Some(BodyPreset::UpperBody.into()),
                "upper body",
            );
            let picked = matches!(self.lock, Some(Keep::Handles(_)));
            if ui
                .selectable_label(picked, "picked")
                .on_hover_text("Ctrl+click handles in the viewport to keep or free them")
                .clicked()
                && !picked
            {
                self.lock = Some(Keep::Handles(Vec::new()));
            }
        });
        if let (Some(k), Some(rig)) = (&self.lock, &self.rt.rig) {
            ui.small(format!(
                "{} handles kept from the current take (Ctrl+click a handle to keep or free it)",
                k.handles(rig).len()
            ));
        }
        ui.horizontal(|ui| {
            if self.rt.generating {
                if ui.button("Cancel").clicked()
                    && let Some(w) = self.worker()
                {
                    w.cancel.store(true, std::sync::atomic::Ordering::SeqCst);
                }
            } else if ui
                .add_enabled(self.rt.rig.is_some(), egui::Button::new("Generate"))
                .on_hover_text(format!(
                    "the networks run on the {}",
                    self.rt.inference.label()
                ))
                .clicked()
            {
                self.generate();
            }
        });
        if let Some((s, n, _)) = &self.rt.preview {
            // After the last step the distortion fix runs for a few seconds: say so.
            let fixing = s >= n && self.rt.generating_fix;
            ui.add(
                egui::ProgressBar::new(*s as f32 / (*n).max(1) as f32)
                    .text(if fixing {
                        format!("step {s}/{n} · fixing distortion…")
                    } else {
                        format!("step {s}/{n}")
                    })
                    .animate(fixing),
            );
        }
    }

    fn timeline_ui(&mut self, ui: &mut egui::Ui) {
        let duration = self.shown_motion().map(|m| m.duration()).unwrap_or(0.0);
        ui.horizontal(|ui| {
            if ui
                .button(if self.rt.playing { "Pause" } else { "Play" })
                .clicked()
            {
                self.rt.playing = !self.rt.playing;
            }
            ui.add(egui::Slider::new(&mut self.rt.time, 0.0..=duration.max(0.01)).text("s"));
            ui.checkbox(&mut self.looping, "loop");
            ui.add(egui::Slider::new(&mut self.speed, 0.1..=2.0).text("speed"));
            ui.label(&self.rt.status);
        });
        if let Some(e) = self.rt.error.clone() {
            ui.horizontal(|ui| {
                ui.colored_label(egui::Color32::from_rgb(230, 90, 80), e);
                if ui.small_button("dismiss").clicked() {
                    self.rt.error = None;
                }
            });
        }
    }

    fn advance(&mut self, dt: f32) {
        let duration = self.shown_motion().map(|m| m.duration()).unwrap_or(0.0);
        if self.rt.playing && duration > 0.0 {
            self.rt.time += dt * self.speed;
            if self.rt.time > duration {
                self.rt.time = if self.looping {
                    self.rt.time % duration
                } else {
                    duration
                };
            }
        }
    }
}

impl TapmoApp {
    /// How far the body (the mean of its handle centres) has moved over the ground from the rest pose
    /// in the frame on screen.
    fn body_shift(&self) -> glam::Vec3 {
        let Some(rig) = &self.rt.rig else {
            return glam::Vec3::ZERO;
        };
        let now = self.handle_positions();
        if now.is_empty() || rig.handles.is_empty() {
            return glam::Vec3::ZERO;
        }
        let mean = |p: &[glam::Vec3]| p.iter().copied().sum::<glam::Vec3>() / p.len() as f32;
        let d = mean(&now) - mean(&rig.handles);
        glam::Vec3::new(d.x, 0.0, d.z)
    }

    /// Handle positions of the frame on screen.
    fn handle_positions(&self) -> Vec<glam::Vec3> {
        let Some(rig) = &self.rt.rig else {
            return Vec::new();
        };
        match self.shown_motion() {
            Some(m) if m.frame_count() > 0 => {
                let f = ((self.rt.time * m.fps) as usize).min(m.frame_count() - 1);
                m.handle_positions(f, &rig.handles)
            }
            _ => rig.handles.clone(),
        }
    }

    /// A dot per handle over the viewport (root in red, the selected one ringed and labelled); a click
    /// near a dot selects that handle (its heatmap shows when the heatmap is on).
    fn gizmos_ui(&mut self, ui: &egui::Ui, response: &egui::Response, aspect: f32) {
        let Some(rig) = self.rt.rig.clone() else {
            return;
        };
        let clip = self.camera.clip_from_world(aspect);
        let rect = response.rect;
        let on_screen: Vec<Option<egui::Pos2>> = self
            .handle_positions()
            .iter()
            .map(|p| {
                let c = clip.project_point3(*p);
                ((0.0..=1.0).contains(&c.z)).then(|| {
                    egui::pos2(
                        rect.min.x + (c.x + 1.0) * 0.5 * rect.width(),
                        rect.min.y + (1.0 - c.y) * 0.5 * rect.height(),
                    )
                })
            })
            .collect();
        let painter = ui.painter_at(rect);
        let kept = self
            .lock
            .as_ref()
            .map(|k| k.handles(&rig))
            .unwrap_or_default();
        for (h, p) in on_screen.iter().enumerate() {
            let Some(p) = p else { continue };
            let selected = self.rt.selected_handle == Some(h);
            if kept.binary_search(&h).is_ok() {
                // Kept handles: a ring in the lock colour.
                painter.circle_stroke(*p, 6.5, egui::Stroke::new(2.0, KEPT_COLOR));
            }
            let fill = if h == 0 {
                egui::Color32::from_rgb(230, 30, 30)
            } else {
                egui::Color32::from_gray(235)
            };
            painter.circle_filled(*p, if h == 0 { 6.0 } else { 4.0 }, fill);
            if selected {
                painter.circle_stroke(*p, 9.0, egui::Stroke::new(2.0, egui::Color32::YELLOW));
            }
            if selected || h == 0 {
                painter.text(
                    *p + egui::vec2(10.0, -10.0),
                    egui::Align2::LEFT_BOTTOM,
                    &rig.names[h],
                    egui::FontId::proportional(13.0),
                    egui::Color32::WHITE,
                );
            }
        }
        if response.clicked()
            && let Some(click) = response.interact_pointer_pos()
        {
            let nearest = on_screen
                .iter()
                .enumerate()
                .filter_map(|(h, p)| p.map(|p| (h, p.distance(click))))
                .filter(|(_, d)| *d < 12.0)
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let toggle = ui.input(|i| i.modifiers.command || i.modifiers.ctrl);
            match (nearest, toggle) {
                (Some((h, _)), true) => {
                    let keep = self.lock.clone().unwrap_or(Keep::Handles(Vec::new()));
                    self.lock = Some(keep.toggled(&rig, h));
                    self.rt.selected_handle = Some(h);
                }
                (nearest, _) => self.rt.selected_handle = nearest.map(|(h, _)| h),
            }
        }
    }
}

/// The ring around handles a locked regeneration keeps.
const KEPT_COLOR: egui::Color32 = egui::Color32::from_rgb(255, 150, 40);

fn hash_key(k: (u64, bool, Option<usize>)) -> u64 {
    use std::hash::{Hash, Hasher};
    let mut h = std::collections::hash_map::DefaultHasher::new();
    k.hash(&mut h);
    h.finish()
}

fn heat(w: f32) -> [f32; 3] {
    let w = w.clamp(0.0, 1.0);
    [w, 0.15 + 0.5 * (1.0 - (2.0 * w - 1.0).abs()), 1.0 - w]
}

impl eframe::App for TapmoApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let sample = crate::app::project::FrameSample {
            interval_ms: ui.input(|i| i.unstable_dt) * 1e3,
            work_ms: frame.info().cpu_usage.map(|s| s * 1e3),
        };
        if self.rt.generating {
            self.rt.generating_frames.push(sample);
        } else if let Some(idle) = &mut self.rt.idle_frames {
            idle.push(sample);
        }
        self.poll();
        if self.rt.demo.is_some() {
            self.demo_step(ui.ctx());
        } else if self.rt.bench_ui {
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
        eframe::set_value(storage, eframe::APP_KEY, self);
    }
}
