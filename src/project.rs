//! The project file (`.tapmo`, JSON): the character's path (relative to the project's folder when it lies
//! inside it), the rig the takes were made with (re-opening never re-predicts and so never changes the
//! takes' meaning), every take with its settings and lock, the current take, and the prompt settings.
//! Written through a temporary file and a rename, so a crash never leaves half a project. The app's
//! document keeps everything else (undo history, the takes in memory); this module is the format alone,
//! so the reader can be fuzzed and tested without a UI.

use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result, read_file, write_atomic};
use crate::motion::lock::Keep;
use crate::motion::{HandleMotion, HandleRig};

pub const FORMAT: u32 = 1;
pub const EXTENSION: &str = "tapmo";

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
    /// Keep planted feet from sliding (`motion::feet`). Missing (settings saved before session 30), it
    /// reads as on, today's default.
    pub plant_feet: bool,
    /// Make the feet step where the body travels (`motion::steps`), before planting them. Missing
    /// (settings saved before session 32), it reads as on, today's default.
    pub step_feet: bool,
    /// Most a handle may turn against its neighbour in the joint tree, degrees
    /// (`diffusion::sample::SampleOptions::joint_limit`); 180 or more: no limit. Missing (settings
    /// saved before session 14, in the app's preferences or a project), it reads as today's default,
    /// like every field here: the next generation gets it. (Takes made before were made without one.)
    pub joint_limit_deg: f32,
}

impl Settings {
    /// [`Settings::joint_limit_deg`] as the sampler takes it (radians; `None`: no limit).
    pub fn joint_limit(&self) -> Option<f32> {
        let d = self.joint_limit_deg;
        (d.is_finite() && d < 180.0).then(|| d.max(0.0).to_radians())
    }
}

/// Classifier-free guidance by default (the app, `tapmo animate`, the evaluations). 1.5 since session 38
/// (`docs/EVAL.md`): against 2.5, FID 0.122 → 0.107, unseen ARAP 0.283 → 0.224, foot sliding 0.236 →
/// 0.172 h/s, bodies that fell in the prompt checks 16 → 4, raised hands, runs and turns even; the
/// evaluator's R-Precision 0.969 → 0.922 (real 1.000).
pub const DEFAULT_GUIDANCE: f32 = 1.5;

impl Default for Settings {
    fn default() -> Self {
        Self {
            prompt: "a person walks forward".into(),
            seconds: 4.0,
            steps: 50,
            guidance: DEFAULT_GUIDANCE,
            seed: 1,
            smoothing: crate::motion::smooth::DEFAULT_SIGMA,
            fix_distortion: false,
            plant_feet: true,
            step_feet: true,
            joint_limit_deg: crate::motion::articulate::DEFAULT_LIMIT
                .map_or(180.0, f32::to_degrees),
        }
    }
}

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
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut p = self.clone();
        if let Some(dir) = path.parent()
            && let Ok(rel) = p.mesh.strip_prefix(dir)
        {
            p.mesh = rel.to_path_buf();
        }
        let json = serde_json::to_vec(&p)
            .map_err(|e| Error::invalid(format!("saving {}", path.display()), e.to_string()))?;
        write_atomic(path, &json)
    }

    /// Reads and checks a project: every take must fit the saved rig, the current take must exist.
    pub fn load(path: &Path) -> Result<Self> {
        Self::from_bytes(path, &read_file(path)?)
    }

    /// [`Project::load`] of a file's bytes (`path` names it in errors and resolves the mesh path).
    pub fn from_bytes(path: &Path, bytes: &[u8]) -> Result<Self> {
        let bad = |element: &str, message: String| Error::format(path, element, message);
        let mut p: Project = serde_json::from_slice(bytes)
            .map_err(|e| bad("file", format!("not a TapMo project: {e}")))?;
        if p.format != FORMAT {
            return Err(bad(
                "format",
                format!(
                    "project format {} (this TapMo reads format {FORMAT})",
                    p.format
                ),
            ));
        }
        if p.mesh.is_relative()
            && let Some(dir) = path.parent()
        {
            p.mesh = dir.join(&p.mesh);
        }
        for (i, t) in p.takes.iter().enumerate() {
            let element = format!("take {} ({})", i + 1, t.name);
            let k = t.motion.handle_count;
            let stride = HandleMotion::stride(k);
            if k == 0 || t.motion.data.len() % stride != 0 || t.motion.frame_count() == 0 {
                return Err(bad(
                    &element,
                    format!(
                        "has {} values, not whole frames of {stride} ({k} handles)",
                        t.motion.data.len()
                    ),
                ));
            }
            if !t.motion.fps.is_finite() || t.motion.fps <= 0.0 {
                return Err(bad(
                    &element,
                    format!("plays at {} frames per second", t.motion.fps),
                ));
            }
            if let Some(r) = &p.rig
                && k != r.rig.handle_count()
            {
                return Err(bad(
                    &element,
                    format!("moves {k} handles, the rig has {}", r.rig.handle_count()),
                ));
            }
        }
        if let Some(r) = &p.rig {
            r.rig
                .validate(
                    "the project's rig",
                    r.rig.weights.len() / r.rig.handle_count().max(1),
                )
                .map_err(|e| bad("rig", e.to_string()))?;
            if r.shape_feature.iter().any(|x| !x.is_finite()) {
                return Err(bad(
                    "rig",
                    "the shape feature holds a non-finite value".into(),
                ));
            }
        }
        if p.current.is_some_and(|c| c >= p.takes.len()) {
            p.current = None;
        }
        Ok(p)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::lock::BodyPreset;

    #[test]
    fn projects_round_trip_and_bad_ones_are_refused_with_the_reason() {
        let dir = tempfile::tempdir().expect("tempdir");
        let rig = HandleRig {
            names: vec!["a".into(), "b".into()],
            handles: vec![glam::Vec3::ZERO, glam::Vec3::Y],
            weights: vec![1.0, 0.0, 0.0, 1.0],
            blend: None,
            chains: Vec::new(),
            skeleton_joints: vec![crate::motion::SkeletonJoint {
                parent: 0,
                child: 1,
                pivot: glam::Vec3::new(0.0, 0.5, 0.0),
            }],
            rest_turns: vec![crate::motion::RestTurn {
                handle: 1,
                turn: glam::Mat3::from_rotation_z(0.5),
                pivot: glam::Vec3::new(0.0, 0.5, 0.0),
            }],
            twins: Vec::new(),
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
        assert_eq!(
            back.rig.as_ref().map(|r| &r.rig),
            p.rig.as_ref().map(|r| &r.rig)
        );
        // A joint of the character's skeleton between handles the rig lacks: refused, naming it.
        if let Some(r) = p.rig.as_mut() {
            r.rig.skeleton_joints[0].child = 2;
        }
        p.save(&path).expect("save");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(err.contains("skeleton joint 0"), "{err}");
        if let Some(r) = p.rig.as_mut() {
            r.rig.skeleton_joints[0].child = 1;
            // A rest turn that is not a rotation: refused, naming it.
            r.rig.rest_turns[0].turn = glam::Mat3::from_diagonal(glam::Vec3::splat(2.0));
        }
        p.save(&path).expect("save");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(err.contains("rest turn 0"), "{err}");
        if let Some(r) = p.rig.as_mut() {
            r.rig.rest_turns[0].turn = glam::Mat3::IDENTITY;
            // A twin of a handle the rig lacks: refused, naming it.
            r.rig.twins = vec![crate::motion::Twin { handle: 1, of: 7 }];
        }
        p.save(&path).expect("save");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(err.contains("twin 0 (handle 1 as handle 7)"), "{err}");
        if let Some(r) = p.rig.as_mut() {
            r.rig.twins.clear();
        }
        // A take that does not fit the rig is refused, naming the file and the take.
        p.takes[0].motion = HandleMotion::rest(3, 5, 20.0);
        p.save(&path).expect("save");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(
            err.contains("shot.tapmo") && err.contains("take 1") && err.contains("3 handles"),
            "{err}"
        );
        // A motion of zero handles, a rig whose weights are not whole rows: refused, not a panic.
        p.takes[0].motion = HandleMotion::rest(0, 5, 20.0);
        p.save(&path).expect("save");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(err.contains("0 handles"), "{err}");
        p.takes.clear();
        if let Some(r) = p.rig.as_mut() {
            r.rig.weights.pop();
        }
        p.save(&path).expect("save");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(err.contains("rig"), "{err}");
        std::fs::write(&path, b"{not json").expect("write");
        let err = Project::load(&path).expect_err("refused").to_string();
        assert!(err.contains("not a TapMo project"), "{err}");
    }

    #[test]
    fn settings_saved_before_the_joint_limit_get_the_default_and_180_is_off() {
        let old: Settings = serde_json::from_str(r#"{"prompt": "a person waves", "seed": 3}"#)
            .expect("old settings");
        assert_eq!(old.joint_limit_deg, Settings::default().joint_limit_deg);
        assert_eq!(old.steps, Settings::default().steps);
        let off = Settings {
            joint_limit_deg: 180.0,
            ..Settings::default()
        };
        assert_eq!(off.joint_limit(), None);
        let new = Settings::default();
        let back: Settings =
            serde_json::from_str(&serde_json::to_string(&new).expect("json")).expect("back");
        assert_eq!(back, new);
        let same = match (new.joint_limit(), crate::motion::articulate::DEFAULT_LIMIT) {
            (Some(a), Some(b)) => (a - b).abs() < 1e-6,
            (a, b) => a == b,
        };
        assert!(same, "the app's default is the sampler's");
        let low = Settings {
            joint_limit_deg: -5.0,
            ..Settings::default()
        };
        assert_eq!(low.joint_limit(), Some(0.0));
    }
}
