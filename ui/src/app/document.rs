//! The document, with nothing of the UI: the generation settings, the takes, the project file and the
//! edit history.
//!
//! A project (`.tapmo`, JSON) holds the character's path (relative to the project's folder when it lies
//! inside it), the rig the takes were made with (re-opening never re-predicts and so never changes the
//! takes' meaning), every take with its settings and lock, the current take, and the prompt settings.
//! Written through a temporary file and a rename, so a crash never leaves half a project.
//!
//! [`History`] keeps snapshots of the document (settings, lock, takes) for undo and redo.

use anyhow::Context;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use tapmo::diffusion::animate::Keep;
use tapmo::motion::{HandleMotion, HandleRig};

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

/// One generation: its motion, with the settings and lock it was made with.
#[derive(Clone)]
pub struct Take {
    pub name: String,
    pub settings: Settings,
    pub motion: HandleMotion,
    pub locked: Option<Keep>,
}

pub const FORMAT: u32 = 1;
pub const EXTENSION: &str = "tapmo";

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedRig {
    pub rig: HandleRig,
    pub shape_feature: Vec<f32>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SavedTake {
    pub name: String,
    pub settings: Settings,
    pub locked: Option<Keep>,
    pub motion: HandleMotion,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Project {
    pub format: u32,
    pub mesh: PathBuf,
    pub rig: Option<SavedRig>,
    pub takes: Vec<SavedTake>,
    pub current: Option<usize>,
    pub settings: Settings,
    pub lock: Option<Keep>,
}

impl Project {
    /// Writes the project; the mesh path is stored relative to the project's folder when inside it.
    pub fn save(&self, path: &Path) -> anyhow::Result<()> {
        let mut p = self.clone();
        if let Some(dir) = path.parent()
            && let Ok(rel) = p.mesh.strip_prefix(dir)
        {
            p.mesh = rel.to_path_buf();
        }
        let json = serde_json::to_vec(&p).context("encoding the project")?;
        tapmo::error::write_atomic(path, &json)?;
        Ok(())
    }

    /// Reads and checks a project: every take must fit the saved rig, the current take must exist.
    pub fn load(path: &Path) -> anyhow::Result<Self> {
        let bytes =
            std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
        let mut p: Project = serde_json::from_slice(&bytes)
            .with_context(|| format!("{} is not a TapMo project", path.display()))?;
        anyhow::ensure!(
            p.format == FORMAT,
            "{}: project format {} (this TapMo reads format {FORMAT})",
            path.display(),
            p.format
        );
        if p.mesh.is_relative()
            && let Some(dir) = path.parent()
        {
            p.mesh = dir.join(&p.mesh);
        }
        for (i, t) in p.takes.iter().enumerate() {
            let stride = HandleMotion::stride(t.motion.handle_count);
            anyhow::ensure!(
                t.motion.data.len() % stride == 0 && t.motion.frame_count() > 0,
                "{}: take {} ({}) has {} values, not whole frames of {stride}",
                path.display(),
                i + 1,
                t.name,
                t.motion.data.len()
            );
            if let Some(r) = &p.rig {
                anyhow::ensure!(
                    t.motion.handle_count == r.rig.handle_count(),
                    "{}: take {} moves {} handles, the rig has {}",
                    path.display(),
                    i + 1,
                    t.motion.handle_count,
                    r.rig.handle_count()
                );
            }
        }
        if let Some(r) = &p.rig {
            let k = r.rig.handle_count();
            anyhow::ensure!(
                k > 0 && r.rig.weights.len() % k == 0,
                "{}: the rig's weights are not whole rows of {k} handles",
                path.display()
            );
        }
        if p.current.is_some_and(|c| c >= p.takes.len()) {
            p.current = None;
        }
        Ok(p)
    }
}

/// Where autosaves go: beside the project (`<name>.tapmo.autosave`), or in the user's data folder for a
/// project not saved yet.
pub fn autosave_path(project: Option<&Path>) -> PathBuf {
    match project {
        Some(p) => {
            let mut s = p.as_os_str().to_owned();
            s.push(".autosave");
            PathBuf::from(s)
        }
        None => {
            let base = std::env::var_os("XDG_DATA_HOME")
                .map(PathBuf::from)
                .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/share")))
                .unwrap_or_else(std::env::temp_dir);
            base.join("tapmo").join("autosave.tapmo")
        }
    }
}

/// The parts of the app undo and redo restore.
#[derive(Clone)]
pub struct Snapshot {
    pub settings: Settings,
    pub lock: Option<Keep>,
    pub takes: Vec<Take>,
    pub current: Option<usize>,
    /// Changes with every edit of `takes`, so a snapshot is compared without comparing motions.
    pub takes_revision: u64,
}

impl Snapshot {
    fn same(&self, other: &Snapshot) -> bool {
        self.settings == other.settings
            && self.lock == other.lock
            && self.takes_revision == other.takes_revision
    }
}

/// Undo and redo stacks of snapshots; `commit` records the document after each finished edit.
#[derive(Default)]
pub struct History {
    undo: Vec<Snapshot>,
    redo: Vec<Snapshot>,
    last: Option<Snapshot>,
}

const DEPTH: usize = 100;

impl History {
    /// Records `now` if it differs from the last recorded state (the old one becomes undoable).
    /// Returns true when something was recorded.
    pub fn commit(&mut self, now: Snapshot) -> bool {
        match &self.last {
            Some(last) if last.same(&now) => false,
            Some(_) => {
                if let Some(prev) = self.last.replace(now) {
                    self.undo.push(prev);
                    if self.undo.len() > DEPTH {
                        self.undo.remove(0);
                    }
                }
                self.redo.clear();
                true
            }
            None => {
                self.last = Some(now);
                false
            }
        }
    }

    /// Whether the last recorded state has these settings, lock and takes (cheap: no motion compared).
    pub fn records(&self, settings: &Settings, lock: &Option<Keep>, takes_revision: u64) -> bool {
        self.last.as_ref().is_some_and(|l| {
            &l.settings == settings && &l.lock == lock && l.takes_revision == takes_revision
        })
    }

    /// Forgets everything (a new document was opened) and starts from `now`.
    pub fn reset(&mut self, now: Snapshot) {
        self.undo.clear();
        self.redo.clear();
        self.last = Some(now);
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    /// The state to restore, given the state now (which becomes redoable).
    pub fn undo(&mut self, now: Snapshot) -> Option<Snapshot> {
        let prev = self.undo.pop()?;
        self.redo.push(now);
        self.last = Some(prev.clone());
        Some(prev)
    }

    pub fn redo(&mut self, now: Snapshot) -> Option<Snapshot> {
        let next = self.redo.pop()?;
        self.undo.push(now);
        self.last = Some(next.clone());
        Some(next)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use tapmo::diffusion::animate::BodyPreset;

    fn snap(seed: u64, rev: u64) -> Snapshot {
        Snapshot {
            settings: Settings {
                seed,
                ..Default::default()
            },
            lock: None,
            takes: Vec::new(),
            current: None,
            takes_revision: rev,
        }
    }

    #[test]
    fn undo_and_redo_walk_the_recorded_states() {
        let mut h = History::default();
        assert!(!h.commit(snap(1, 0)), "the first state is the base");
        assert!(!h.commit(snap(1, 0)), "no change, nothing recorded");
        assert!(h.commit(snap(2, 0)));
        assert!(h.commit(snap(2, 1)));
        let back = h.undo(snap(2, 1)).expect("undo");
        assert_eq!((back.settings.seed, back.takes_revision), (2, 0));
        let back = h.undo(back).expect("undo again");
        assert_eq!(back.settings.seed, 1);
        assert!(h.undo(back.clone()).is_none() && h.can_redo());
        let fwd = h.redo(back).expect("redo");
        assert_eq!(fwd.settings.seed, 2);
        // A new edit after undo drops the redo stack.
        assert!(h.commit(snap(9, 0)));
        assert!(!h.can_redo());
    }

    #[test]
    fn projects_round_trip_and_bad_ones_are_refused_with_the_reason() {
        let dir = tempfile::tempdir().expect("tempdir");
        let rig = HandleRig {
            names: vec!["a".into(), "b".into()],
            handles: vec![glam::Vec3::ZERO, glam::Vec3::Y],
            weights: vec![1.0, 0.0, 0.0, 1.0],
        };
        let mut p = Project {
            format: FORMAT,
            mesh: dir.path().join("chars/hero.glb"),
            rig: Some(SavedRig {
                rig,
                shape_feature: vec![0.5; 4],
            }),
            takes: vec![SavedTake {
                name: "take 1".into(),
                settings: Settings::default(),
                locked: Some(BodyPreset::LowerBody.into()),
                motion: HandleMotion::rest(2, 5, 20.0),
            }],
            current: Some(0),
            settings: Settings::default(),
            lock: None,
        };
        let path = dir.path().join("shot.tapmo");
        p.save(&path).expect("save");
        let text = std::fs::read_to_string(&path).expect("read");
        assert!(
            text.contains("\"chars/hero.glb\""),
            "mesh stored relative: {text:.200}"
        );
        let back = Project::load(&path).expect("load");
        assert_eq!(back.mesh, dir.path().join("chars/hero.glb"));
        assert_eq!(back.takes[0].motion, p.takes[0].motion);
        assert_eq!(back.takes[0].locked, Some(BodyPreset::LowerBody.into()));
        // A take that does not fit the rig is refused, naming the take.
        p.takes[0].motion = HandleMotion::rest(3, 5, 20.0);
        p.save(&path).expect("save");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(err.contains("take 1") && err.contains("3 handles"), "{err}");
        std::fs::write(&path, b"{not json").expect("write");
        let err = format!("{:#}", Project::load(&path).expect_err("refused"));
        assert!(err.contains("not a TapMo project"), "{err}");
    }

    fn project_of(frames: usize, dir: &Path) -> Project {
        let rig = HandleRig {
            names: vec!["a".into(), "b".into()],
            handles: vec![glam::Vec3::ZERO, glam::Vec3::Y],
            weights: vec![1.0, 0.0, 0.0, 1.0],
        };
        Project {
            format: FORMAT,
            mesh: dir.join("hero.glb"),
            rig: Some(SavedRig {
                rig,
                shape_feature: vec![0.5; 4],
            }),
            takes: (0..8)
                .map(|i| SavedTake {
                    name: format!("take {i}"),
                    settings: Settings::default(),
                    locked: None,
                    motion: HandleMotion::rest(2, frames, 20.0),
                })
                .collect(),
            current: Some(0),
            settings: Settings::default(),
            lock: None,
        }
    }

    /// Run by [`a_project_killed_while_saving_is_the_old_or_the_new_one_never_broken`] in a child
    /// process: saves two versions of a project in turn, forever (a no-op in a normal test run).
    #[test]
    fn child_saves_projects_until_killed() {
        let Ok(path) = std::env::var("TAPMO_SAVE_UNTIL_KILLED") else {
            return;
        };
        let path = PathBuf::from(path);
        let dir = path.parent().expect("folder").to_path_buf();
        let (small, large) = (project_of(100, &dir), project_of(20_000, &dir));
        loop {
            small.save(&path).expect("save");
            large.save(&path).expect("save");
        }
    }

    /// `kill -9` at random moments of a save (a large project takes tens of milliseconds to write): the
    /// file on disk always loads, as one of the two versions.
    #[test]
    fn a_project_killed_while_saving_is_the_old_or_the_new_one_never_broken() {
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("shot.tapmo");
        project_of(100, dir.path()).save(&path).expect("first save");
        let exe = std::env::current_exe().expect("test binary");
        // The child's test path follows this module wherever it moves: a stale path would match no
        // test, so the child would save nothing and this test pass without testing anything.
        let module = module_path!().split_once("::").map_or("", |(_, m)| m);
        let child_test = format!("{module}::child_saves_projects_until_killed");
        let mut rng = tapmo::math::Rng(3);
        for round in 0..12 {
            let mut child = std::process::Command::new(&exe)
                .args(["--exact", &child_test, "--test-threads", "1"])
                .env("TAPMO_SAVE_UNTIL_KILLED", &path)
                .stdout(std::process::Stdio::null())
                .stderr(std::process::Stdio::null())
                .spawn()
                .expect("child");
            std::thread::sleep(std::time::Duration::from_millis(
                150 + rng.below(400) as u64,
            ));
            child.kill().expect("SIGKILL");
            let _ = child.wait();
            let p = Project::load(&path)
                .unwrap_or_else(|e| panic!("round {round}: the project does not load: {e:#}"));
            let frames = p.takes[0].motion.frame_count();
            assert!(
                frames == 100 || frames == 20_000,
                "round {round}: {frames} frames"
            );
        }
    }
}
