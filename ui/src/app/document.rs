//! The document, with nothing of the UI: the takes, where autosaves go, and the edit history. The
//! project file's format is the engine's (`tapmo::project`).
//!
//! [`History`] keeps snapshots of the document (settings, lock, takes) for undo and redo.

use std::path::{Path, PathBuf};

use tapmo::diffusion::animate::Keep;
use tapmo::motion::HandleMotion;
pub use tapmo::project::{EXTENSION, FORMAT, Project, SavedRig, SavedTake, Settings};

/// One generation: its motion, with the settings and lock it was made with.
#[derive(Clone)]
pub struct Take {
    pub name: String,
    pub settings: Settings,
    pub motion: HandleMotion,
    pub locked: Option<Keep>,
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

/// Where an autosave left by an earlier session goes when this session first autosaves to the same
/// place (`autosave.previous.tapmo`, `shot.tapmo.previous.autosave`): a crash, then a new session that
/// autosaves before the user recovers, must not replace the work the crash left behind.
pub fn previous_autosave_path(autosave: &Path) -> PathBuf {
    let name = autosave
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match name.rsplit_once('.') {
        Some((stem, ext)) => format!("{stem}.previous.{ext}"),
        None => format!("{name}.previous"),
    };
    autosave.with_file_name(name)
}

/// The project a recovered autosave belongs to: `shot.tapmo` for `shot.tapmo.autosave` (or its
/// `.previous.autosave`), `None` for the autosave of a project never saved, and the file itself for
/// anything else.
pub fn project_of_autosave(path: &Path) -> Option<PathBuf> {
    let unsaved = autosave_path(None);
    if path == unsaved || path == previous_autosave_path(&unsaved) {
        return None;
    }
    let s = path.to_str()?;
    let project = s
        .strip_suffix(".previous.autosave")
        .or_else(|| s.strip_suffix(".autosave"))
        .unwrap_or(s);
    Some(PathBuf::from(project))
}

/// Before this session's first autosave to `autosave`: an autosave already there was left by another
/// session, so it is moved to [`previous_autosave_path`] (replacing an older one) and that path
/// returned. `written` holds the autosaves this session made.
pub fn set_aside_earlier_autosave(
    autosave: &Path,
    written: &mut std::collections::HashSet<PathBuf>,
) -> std::io::Result<Option<PathBuf>> {
    if !written.insert(autosave.to_path_buf()) || !autosave.is_file() {
        return Ok(None);
    }
    let previous = previous_autosave_path(autosave);
    std::fs::rename(autosave, &previous)?;
    Ok(Some(previous))
}

/// The parts of the app undo and redo restore.
#[derive(Clone)]
pub struct Snapshot {
    pub settings: Settings,
    pub lock: Option<Keep>,
    /// The takes themselves are shared with the document and the other snapshots.
    pub takes: Vec<std::sync::Arc<Take>>,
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
    use tapmo::motion::HandleRig;

    /// A crash leaves an autosave; the next session's first autosave to the same place moves it aside
    /// (once: its own later autosaves replace each other), and either copy recovers to its project.
    #[test]
    fn an_earlier_sessions_autosave_is_set_aside_once_and_recovers_to_its_project() {
        let dir = tempfile::tempdir().expect("tempdir");
        let project = dir.path().join("shot.tapmo");
        let auto = autosave_path(Some(&project));
        let previous = previous_autosave_path(&auto);
        assert_eq!(previous, dir.path().join("shot.tapmo.previous.autosave"));
        std::fs::write(&auto, b"the crashed session's work").expect("write");
        let mut written = std::collections::HashSet::new();
        let moved = set_aside_earlier_autosave(&auto, &mut written).expect("moved");
        assert_eq!(moved.as_deref(), Some(previous.as_path()));
        assert!(!auto.exists());
        std::fs::write(&auto, b"this session").expect("write");
        assert_eq!(
            set_aside_earlier_autosave(&auto, &mut written).expect("ok"),
            None
        );
        assert_eq!(std::fs::read(&auto).expect("read"), b"this session");
        assert_eq!(
            std::fs::read(&previous).expect("read"),
            b"the crashed session's work"
        );
        assert_eq!(project_of_autosave(&auto), Some(project.clone()));
        assert_eq!(project_of_autosave(&previous), Some(project.clone()));
        assert_eq!(project_of_autosave(&project), Some(project.clone()));
        // A project never saved: recovered, it is still unsaved (saving asks where).
        let unsaved = autosave_path(None);
        assert_eq!(
            previous_autosave_path(&unsaved).file_name(),
            Some(std::ffi::OsStr::new("autosave.previous.tapmo"))
        );
        assert_eq!(project_of_autosave(&unsaved), None);
        assert_eq!(project_of_autosave(&previous_autosave_path(&unsaved)), None);
    }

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

    fn project_of(frames: usize, dir: &Path) -> Project {
        let rig = HandleRig {
            names: vec!["a".into(), "b".into()],
            handles: vec![glam::Vec3::ZERO, glam::Vec3::Y],
            weights: vec![1.0, 0.0, 0.0, 1.0],
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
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
