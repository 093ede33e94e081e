//! The app's state: `TapmoApp` (what persists between runs and the document being edited), its
//! `Runtime` (what is loaded now) and its `Session` (what lasts while the app runs). Saved fields (`#[serde(default)]`) persist between runs; runtime state is
//! `#[serde(skip)]`. All heavy work runs on the [`Worker`]; the UI thread only polls its events.

use eframe::egui;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;
use std::sync::Arc;

use super::dialogs::Dialogs;
use super::document::{History, Project, Settings, Take};
use super::library::Library;
use super::viewport::{GpuVertex, OrbitCamera};
use super::worker::Worker;
use tapmo::diffusion::animate::Keep;
use tapmo::mesh::Mesh;
use tapmo::motion::{HandleMotion, HandleRig};

/// What is loaded now.
#[derive(Default)]
pub struct Runtime {
    pub mesh_path: Option<PathBuf>,
    pub mesh: Option<Arc<Mesh>>,
    pub rig: Option<Arc<HandleRig>>,
    /// The character's own skeleton and skin, when it arrived rigged (exports can keep them).
    pub skeleton: Option<Arc<tapmo::rig::SkeletalRig>>,
    pub shape_feature: Option<Arc<Vec<f32>>>,
    /// Shared with the undo history's snapshots, which copy the pointers, not the motions (copies made
    /// the n-th generation add n takes' worth of memory).
    pub takes: Vec<Arc<Take>>,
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
    /// Each handle's largest weight on any vertex, for the rig it was read from (the viewport dims
    /// handles that move nothing).
    pub largest_weights: Option<(Arc<HandleRig>, Vec<f32>)>,
    pub status: String,
    pub error: Option<String>,
    pub version: u64,
    /// Events seen, for tests.
    pub previews_seen: usize,
    /// The project file this document was opened from or saved to.
    pub project_path: Option<PathBuf>,
    /// A project being opened: applied when its character has loaded.
    pub pending_project: Option<Project>,
    pub history: History,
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
    /// Opens (or closes) the library section once (the scripted session shows it).
    pub open_library: Option<bool>,
    /// The UI thread's frames while the current generation runs.
    pub generating_frames: Vec<FrameSample>,
    /// `tapmo bench ui`: frames while a take plays and no job runs (the baseline of the figures above).
    pub idle_frames: Option<Vec<FrameSample>>,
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

/// What lasts the whole app session, whatever character is open: the worker and where it runs, the
/// dialogs and library, and how `tapmo bench ui` drives the session. Opening a character rebuilds
/// [`Runtime`] and leaves this alone.
#[derive(Default)]
pub struct Session {
    pub worker: Option<Worker>,
    pub dialogs: Dialogs,
    pub library: Library,
    /// `tapmo bench ui`: generate when rigged, print the frame figures, close.
    pub bench_ui: bool,
    /// `tapmo bench ui --generations N`: how many generations the session makes (at least 2).
    pub bench_generations: usize,
    /// Resident memory after each of those generations: `(takes, bytes)`.
    pub bench_memory: Vec<(usize, u64)>,
    /// The GPU is a software rasteriser (lavapipe, llvmpipe).
    pub software_gpu: bool,
    /// Where the networks run (shown in the Generate button's tooltip).
    pub inference: tapmo::compute::Backend,
    /// The viewport's resolution scale this session (`tapmo bench ui` compares 1 and the reduced one).
    pub viewport_scale: Option<f32>,
    /// `tapmo bench ui --shots`: the scripted session that saves screenshots.
    pub demo: Option<Box<dyn Script>>,
    /// The user's preferences were read at start and are saved on exit (not in a benchmark or the
    /// scripted session).
    pub preferences: bool,
    /// How often the document is autosaved while it changes; `None`: never (a benchmark or the
    /// scripted session must not replace the user's autosave unless asked to).
    pub autosave_every: Option<std::time::Duration>,
    /// The autosave files this session wrote (an autosave found anywhere else was left by another
    /// session and is kept: `document::set_aside_earlier_autosave`).
    pub autosaves_written: std::collections::HashSet<PathBuf>,
}

#[derive(Serialize, Deserialize)]
#[serde(default)]
pub struct TapmoApp {
    pub recent: Vec<PathBuf>,
    pub camera: OrbitCamera,
    pub settings: Settings,
    pub heatmap: bool,
    /// How the skin is made from the predicted weights (the Rig panel; applied when rigging).
    pub skin: tapmo::handles::SkinOptions,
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
    /// Which defaults the saved fields were written under ([`DEFAULTS_VERSION`]); missing in settings
    /// saved before it, which read as 0.
    #[serde(default)]
    pub defaults_version: u32,
    #[serde(skip)]
    pub rt: Runtime,
    #[serde(skip)]
    pub session: Session,
}

impl Default for TapmoApp {
    fn default() -> Self {
        Self {
            recent: Vec::new(),
            camera: OrbitCamera::default(),
            settings: Settings::default(),
            heatmap: false,
            skin: tapmo::handles::SkinOptions::authoring(),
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
            defaults_version: DEFAULTS_VERSION,
            rt: Runtime::default(),
            session: Session::default(),
        }
    }
}

/// The defaults the app writes its settings under: 1 since limbs are laid by default (session 31), 2
/// since a rigged humanoid's limbs may come from its skeleton and guidance is 1.5 (session 38).
pub const DEFAULTS_VERSION: u32 = 2;

impl TapmoApp {
    /// Saved settings brought to today's defaults where they only held an earlier default: settings
    /// saved before laid limbs were the default had them off because they were off for everyone.
    pub fn migrate_defaults(&mut self) {
        if self.defaults_version < 1 {
            self.skin.limbs = tapmo::handles::SkinOptions::authoring().limbs;
        }
        if self.defaults_version < 2 {
            self.skin.joint_parts = tapmo::handles::SkinOptions::authoring().joint_parts;
            // 2.5 was everyone's default, not a choice.
            if self.settings.guidance == 2.5 {
                self.settings.guidance = tapmo::project::DEFAULT_GUIDANCE;
            }
        }
        self.defaults_version = DEFAULTS_VERSION;
    }
}

/// The character opened when nothing else is: bundled with the app (CC0).
pub fn default_character() -> PathBuf {
    tapmo::assets::assets_dir().join("characters/Casual.glb")
}

impl TapmoApp {
    pub(crate) fn worker(&self) -> Option<&Worker> {
        self.session.worker.as_ref()
    }
}

/// One frame of the UI thread: the interval since the last frame (what the user sees) and the UI
/// thread's own work in it (eframe's figure: building the UI, tessellating and submitting, without
/// the wait for the GPU to hand out the next surface — on a software rasteriser that wait is where the
/// drawing happens, on other cores).
#[derive(Clone, Copy, Debug)]
pub struct FrameSample {
    pub interval_ms: f32,
    pub work_ms: Option<f32>,
}

/// Drives the app from inside its frame loop: the scripted screenshot session of `tapmo bench ui
/// --shots`. A trait, so that the state holds the script without depending on it.
pub trait Script {
    /// One step; called every frame, after the worker's events are applied.
    fn step(&mut self, app: &mut TapmoApp, ctx: &egui::Context);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn settings_saved_before_laid_limbs_were_the_default_get_them_and_later_choices_are_kept() {
        let mut old: TapmoApp =
            serde_json::from_str(r#"{"skin": {"limbs": false}}"#).expect("old settings");
        assert_eq!(old.defaults_version, 0);
        old.migrate_defaults();
        assert!(old.skin.limbs && old.defaults_version == DEFAULTS_VERSION);
        let mut chosen: TapmoApp =
            serde_json::from_str(r#"{"skin": {"limbs": false}, "defaults_version": 1}"#)
                .expect("settings");
        chosen.migrate_defaults();
        assert!(!chosen.skin.limbs, "an artist's own choice stays");
        assert!(
            chosen.skin.joint_parts,
            "a default newer than the settings is taken"
        );
        let mut chosen: TapmoApp = serde_json::from_str(
            r#"{"skin": {"limbs": true, "joint_parts": false}, "defaults_version": 2}"#,
        )
        .expect("settings");
        chosen.migrate_defaults();
        assert!(!chosen.skin.joint_parts, "an artist's own choice stays");
        assert!(TapmoApp::default().skin.limbs && TapmoApp::default().skin.joint_parts);
    }
}
