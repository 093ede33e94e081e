//! Text → motion for any mesh, end to end: predict handles, encode the prompt(s), sample, and bring the
//! motion into the mesh's own units. Several prompts are chained: each clip after the first starts from
//! the last frames of the one before (locked, in-betweening), re-expressed where that clip begins, so
//! seams do not jump.

use glam::{Mat3, Vec3};
use std::sync::atomic::AtomicBool;

use super::MotionDiffusion;
use super::sample::{Condition, Lock, SampleOptions, StepPreview, sample};
use crate::error::{Error, Result};
use crate::math::Rigid;
use crate::mesh::Normalization;
use crate::motion::{Articulation, HandleFrame, HandleMotion, HandleRig};
use crate::text::TextEncoder;

// The lock types live with the motion (the project file and the app use them without the networks).
pub use crate::motion::lock::{BodyPreset, Keep, handle_mask, preset_handles};

/// Frames a chained clip shares with the one before it.
pub const OVERLAP: usize = 10;

#[derive(Clone, Debug)]
pub struct Segment {
    pub prompt: String,
    pub seconds: f32,
}

/// The prompt-chain syntax of the app and `tapmo animate`: clips separated by " then ", each with an
/// optional `@SECONDS` length — `"walk forward@4 then wave@2"`; a clip without one is `default_seconds`
/// long.
pub fn parse_chain(text: &str, default_seconds: f32) -> crate::error::Result<Vec<Segment>> {
    let invalid = |what: String| crate::error::Error::invalid(format!("prompt '{text}'"), what);
    let mut out = Vec::new();
    for (i, part) in text.split(" then ").enumerate() {
        let (prompt, seconds) = match part.rsplit_once('@') {
            Some((p, secs)) if secs.trim().parse::<f32>().is_ok() => {
                let seconds: f32 = secs.trim().parse().unwrap_or(0.0);
                if !(seconds > 0.0 && seconds.is_finite()) {
                    return Err(invalid(format!(
                        "clip {}: the length after '@' must be a positive number of seconds",
                        i + 1
                    )));
                }
                (p.trim(), seconds)
            }
            _ => (part.trim(), default_seconds),
        };
        if prompt.is_empty() {
            return Err(invalid(format!(
                "clip {} is empty (clips are separated by \" then \")",
                i + 1
            )));
        }
        out.push(Segment {
            prompt: prompt.to_string(),
            seconds,
        });
    }
    Ok(out)
}

/// A rig in the networks' normalised space (height 1, centred) with the way back to the mesh's space.
pub struct NormalizedRig {
    pub rig: HandleRig,
    pub norm: Normalization,
}

impl NormalizedRig {
    pub fn new(rig_in_mesh: &HandleRig, mesh_positions: &[Vec3]) -> Self {
        let norm = Normalization::from_points(mesh_positions);
        Self {
            rig: HandleRig {
                handles: norm.apply(&rig_in_mesh.handles),
                skeleton_joints: (rig_in_mesh.skeleton_joints.iter())
                    .map(|j| crate::motion::SkeletonJoint {
                        pivot: norm.normalized_from_world(j.pivot),
                        ..*j
                    })
                    .collect(),
                rest_turns: (rig_in_mesh.rest_turns.iter())
                    .map(|t| crate::motion::RestTurn {
                        pivot: norm.normalized_from_world(t.pivot),
                        ..*t
                    })
                    .collect(),
                ..rig_in_mesh.clone()
            },
            norm,
        }
    }
}

/// The motion (normalised units) with its distortion on this mesh optimised away (`motion::adapt`):
/// per-frame handle translations that keep the mesh's edges their rest lengths. Handles in `fixed`
/// (locked ones) keep their motion exactly.
pub fn refine_on_mesh(
    motion: &HandleMotion,
    nrig: &NormalizedRig,
    mesh_positions: &[Vec3],
    triangles: &[[u32; 3]],
    fixed: &[bool],
) -> HandleMotion {
    let rest = nrig.norm.apply(mesh_positions);
    let edges = crate::motion::adapt::edges_of(triangles);
    let adapter = crate::motion::adapt::Adapter::new(&rest, &edges, &nrig.rig, Default::default());
    crate::motion::adapt::refine(&adapter, motion, fixed)
}

/// A motion in the mesh's units in the networks' normalised units (the inverse of [`to_mesh_units`]).
pub fn to_network_units(motion: &HandleMotion, norm: &Normalization) -> HandleMotion {
    let inv = Normalization {
        center: Vec3::ZERO,
        scale: 1.0 / norm.scale,
    };
    to_mesh_units(motion, &inv)
}

/// What a generation on a user's character is asked for, beyond the prompts and sampler settings.
pub struct OnMesh<'a> {
    pub shape_feature: &'a [f32],
    pub nrig: &'a NormalizedRig,
    /// The character's rest vertices and triangles (mesh units), for the distortion fix.
    pub positions: &'a [Vec3],
    pub triangles: &'a [[u32; 3]],
    /// Regenerate one prompt keeping these handles of this take (mesh units) exactly.
    pub keep: Option<(&'a HandleMotion, &'a Keep)>,
    /// Run the distortion fix after sampling (never on kept handles).
    pub refine: bool,
    /// Keep planted feet from sliding (`motion::feet`: the root's path corrected, the body rigid),
    /// unless the root is kept.
    pub plant_feet: bool,
    /// Before planting them, make the feet step where the body travels (`motion::steps`: each foot
    /// stands while the body passes over it, the legs turned to reach); only with `plant_feet`.
    pub step_feet: bool,
}

/// A generation on a user's character, in the mesh's units: the chained prompts of [`generate`], or a
/// regeneration that keeps some handles of a take, then optionally the distortion fix and the planted
/// feet. The app's worker and `tapmo animate` both come here. Previews are in the networks' units.
pub fn generate_on_mesh(
    model: &MotionDiffusion,
    encoder: &dyn TextEncoder,
    job: &OnMesh<'_>,
    segments: &[Segment],
    options: &SampleOptions,
    cancel: &AtomicBool,
    mut on_step: impl FnMut(usize, StepPreview<'_>),
) -> Result<HandleMotion> {
    let rig = &job.nrig.rig;
    // Free shoulders the sampler sees in the closing it is given; chains only the full rig shows.
    let options = &SampleOptions {
        articulate: options.articulate.for_rig(!rig.chains.is_empty()),
        ..options.clone()
    };
    let rest = job.nrig.norm.apply(job.positions);
    // The sampler closes the joints of the rig the network knows; the chains come in at the end.
    let network_rig = crate::handles::chains::folded(rig);
    let articulation = (options.articulate != super::sample::Articulate::Off)
        .then(|| crate::handles::chains::network_closing(&rest, rig, &options.joints));
    let kept = job
        .keep
        .map(|(_, keep)| keep.handles(rig))
        .unwrap_or_default();
    // Each chain shares its tip's turn, and the joints close again over the chain: for every preview
    // and for the result.
    let fixed = handle_mask(rig.handle_count(), &kept);
    // Bends are held to the limit where the motion model made them, at its bodies' rest: after a rig's
    // rest turns (an arm hanging 45° below theirs), the same raise bends further from this rest.
    let turned = !rig.rest_turns.is_empty();
    let unlimited_if_turned = |a: Articulation| if turned { a.without_limits() } else { a };
    // A rig with twins closes its joints on the full rig too, after the twins copy their turns.
    let chained = (!rig.chains.is_empty() || !rig.twins.is_empty())
        .then(|| unlimited_if_turned(Articulation::configured(&rest, rig, &options.joints)));
    let closing = (turned && options.articulate != super::sample::Articulate::Off)
        .then(|| turn_closing(&rest, &network_rig, &options.joints));
    // A rig carrying the character's own skin closes at its skeleton's joints last, so the skeleton
    // can follow the motion the app shows.
    let skeletal = (options.articulate != super::sample::Articulate::Off)
        .then(|| Articulation::at_skeleton(&rest, rig, &options.joints))
        .flatten();
    let chain_pass = |m: &HandleMotion, keep: Option<&[bool]>| {
        let twinned = (!rig.twins.is_empty())
            .then(|| crate::motion::chains::copy_twins(&rig.twins, &rig.handles, m, &fixed));
        let m = twinned.as_ref().unwrap_or(m);
        let chained = match (&chained, &articulation) {
            (None, _) => None,
            (Some(a), Some(_)) => Some(a.project(m, keep)),
            (Some(_), None) => Some(crate::motion::chains::spread_motion(&rig.chains, m, &fixed)),
        };
        match (&skeletal, chained) {
            (Some(s), c) => Some(s.project(c.as_ref().unwrap_or(m), keep)),
            (None, c) => c.or(twinned),
        }
    };
    // A rig whose limbs rest otherwise than the motion data's turns them first (`RestTurn`), then
    // closes the joints that the turn opened.
    let turn_pass = |m: &HandleMotion, keep: Option<&[bool]>| {
        if rig.rest_turns.is_empty() {
            return chain_pass(m, keep);
        }
        let closed = turned_onto_rig(rig, m, closing.as_ref(), keep);
        Some(chain_pass(&closed, keep).unwrap_or(closed))
    };
    // The soles are found on the rest mesh under the skin the viewport shows; a kept root keeps its
    // path.
    let feet = (job.plant_feet && !fixed.first().copied().unwrap_or(false))
        .then(|| crate::motion::feet::Feet::new(&rest, rig))
        .flatten();
    let legs = (feet.as_ref())
        .filter(|_| job.step_feet)
        .and_then(|f| crate::motion::steps::Legs::new(&rest, rig, f));
    let plant = |m: &HandleMotion| {
        (feet.as_ref())
            .map(|f| crate::motion::steps::footwork(f, legs.as_ref(), &rest, rig, m, &fixed))
    };
    let mut on_step = |i: usize, p: StepPreview<'_>| {
        let turned = turn_pass(p.x0, None);
        let turned_x0 = turned.as_ref().unwrap_or(p.x0);
        match plant(turned_x0).or(turned) {
            Some(x0) => on_step(i, StepPreview { x0: &x0, ..p }),
            None => on_step(i, p),
        }
    };
    let motion = match job.keep {
        None => generate(
            model,
            encoder,
            job.shape_feature,
            &network_rig,
            articulation.as_ref(),
            segments,
            options,
            cancel,
            on_step,
        )?,
        Some((base, _)) => {
            let [seg] = segments else {
                return Err(Error::invalid(
                    "regenerate",
                    format!(
                        "a regeneration that keeps part of a take takes one prompt, not {}",
                        segments.len()
                    ),
                ));
            };
            if seg.prompt.trim().is_empty() {
                return Err(Error::invalid("prompt", "is empty"));
            }
            if kept.is_empty() {
                return Err(Error::invalid(
                    "regenerate",
                    "no handles are kept: pick some, or use a preset",
                ));
            }
            // The take as the motion model made it, before this rig's rest turns.
            let base = crate::motion::RestTurn::onto(
                &rig.rest_turns,
                &rig.handles,
                &to_network_units(base, &job.nrig.norm),
                true,
            );
            let text = encoder.encode(&seg.prompt)?;
            let opts = SampleOptions {
                frames: base.frame_count().min(model.meta.config.max_frames),
                ..options.clone()
            };
            let lock = Lock::handles(base, &kept);
            let cond = Condition {
                text: &text,
                shape: job.shape_feature,
                articulation: articulation.as_ref(),
            };
            sample(model, &cond, Some(&lock), &opts, cancel, |p| on_step(0, p))?
        }
    };
    // Kept handles keep their translations, as in the sampler's lock.
    let s = HandleMotion::stride(rig.handle_count());
    let keep: Option<Vec<bool>> = (!kept.is_empty()).then(|| {
        (0..motion.frame_count() * s)
            .map(|i| i % s < 3 * fixed.len() && fixed[(i % s) / 3])
            .collect()
    });
    let motion = turn_pass(&motion, keep.as_deref()).unwrap_or(motion);
    let motion = if job.refine {
        refine_on_mesh(&motion, job.nrig, job.positions, job.triangles, &fixed)
    } else {
        motion
    };
    let motion = plant(&motion).unwrap_or(motion);
    Ok(to_mesh_units(&motion, &job.nrig.norm))
}

/// `motion` (made for the motion data's rest) on a rig with rest turns (`HandleRig::rest_turns`):
/// turned, then the joints the turn opened closed again without the bend limit (the sampler held the
/// bends at the data's rest); `None` closing leaves the joints as the turn left them.
pub fn turned_onto_rig(
    rig: &HandleRig,
    motion: &HandleMotion,
    closing: Option<&Articulation>,
    keep: Option<&[bool]>,
) -> HandleMotion {
    let turned = crate::motion::RestTurn::onto(&rig.rest_turns, &rig.handles, motion, false);
    match closing {
        Some(a) => a.project(&turned, keep),
        None => turned,
    }
}

/// The closing [`turned_onto_rig`] wants for this rig: its joints, no bend limit.
pub fn turn_closing(
    rest: &[Vec3],
    rig: &HandleRig,
    joints: &crate::motion::articulate::JointOptions,
) -> Articulation {
    Articulation::configured(rest, rig, joints).without_limits()
}

/// A motion made in normalised space, in the mesh's units: translations scale back, rotations stay.
pub fn to_mesh_units(motion: &HandleMotion, norm: &Normalization) -> HandleMotion {
    let k = motion.handle_count;
    let s = HandleMotion::stride(k);
    let inv = 1.0 / norm.scale;
    let mut out = motion.clone();
    for f in 0..motion.frame_count() {
        let row = &mut out.data[f * s..(f + 1) * s];
        for c in 0..3 * k {
            row[c] *= inv;
        }
        for c in 9 * k..9 * k + 3 {
            row[c] *= inv;
        }
    }
    out
}

/// Handles whose rest centres lie in this band of a normalised body (height 1) around the vertical axis
/// are the torso: their rotation is where the body faces.
fn is_torso(h: Vec3) -> bool {
    h.x.abs() < 0.12 && (-0.05..0.2).contains(&h.y)
}

/// Where a frame's body stands and faces (yaw only, on the ground): what "where this clip begins"
/// means. The facing is the mass-weighted mean world rotation of the torso handles, not the global
/// transform's rotation: that is the best rigid fit of all handle centres and swings with the arms by
/// tens of degrees every step. Bodies without torso handles use all of them.
fn heading(frame: &HandleFrame, rig: &HandleRig) -> Rigid {
    let masses = crate::motion::canonical::handle_masses(rig);
    let world = frame.world_rigids(&rig.handles);
    let torso: Vec<usize> = (0..rig.handle_count())
        .filter(|&k| is_torso(rig.handles[k]) && masses[k] > 0.0)
        .collect();
    let chosen: Vec<usize> = if torso.is_empty() {
        (0..rig.handle_count()).collect()
    } else {
        torso
    };
    let (mut rot, mut pos, mut total) = (Mat3::ZERO, Vec3::ZERO, 0.0f32);
    for &k in &chosen {
        let m = masses[k].max(1e-6);
        rot += world[k].rotation * m;
        pos += world[k].apply(rig.handles[k]) * m;
        total += m;
    }
    let p = pos / total.max(1e-6);
    let fwd = rot * Vec3::Z;
    let r = Mat3::from_rotation_y(fwd.x.atan2(fwd.z));
    // Maps the rest body's ground point under the torso centre to where it stands now.
    let rest: Vec3 = chosen
        .iter()
        .map(|&k| rig.handles[k] * masses[k].max(1e-6))
        .sum::<Vec3>()
        / total.max(1e-6);
    Rigid {
        rotation: r,
        translation: Vec3::new(p.x, 0.0, p.z) - r * Vec3::new(rest.x, 0.0, rest.z),
    }
}

/// `frame` with `a ∘ G` as its global transform.
fn apply_global(a: &Rigid, frame: &HandleFrame, h0: Vec3) -> HandleFrame {
    let g = a.then_after(&frame.global(h0));
    HandleFrame {
        root_rotation: g.rotation,
        root_translation: g.apply(h0) - h0,
        ..frame.clone()
    }
}

/// Samples the segments one after the other and joins them; with `articulation` (the rig's joints),
/// as `options.articulate` says. `on_step(segment, preview)` sees x̂₀ of
/// every step of every segment (already joined to what came before).
#[allow(clippy::too_many_arguments)]
pub fn generate(
    model: &MotionDiffusion,
    encoder: &dyn TextEncoder,
    shape_feature: &[f32],
    rig: &HandleRig,
    articulation: Option<&Articulation>,
    segments: &[Segment],
    options: &SampleOptions,
    cancel: &AtomicBool,
    mut on_step: impl FnMut(usize, StepPreview<'_>),
) -> Result<HandleMotion> {
    if segments.is_empty() {
        return Err(Error::invalid("generate", "no prompt given"));
    }
    let k = rig.handle_count();
    let h0 = rig.handles[0];
    let max = model.meta.config.max_frames;
    let mut joined = HandleMotion::new(k, crate::rig::FPS);
    for (i, seg) in segments.iter().enumerate() {
        if seg.prompt.trim().is_empty() {
            return Err(Error::invalid(format!("prompt {}", i + 1), "is empty"));
        }
        let text = encoder.encode(&seg.prompt)?;
        let own = ((seg.seconds * crate::rig::FPS).round() as usize).clamp(1, max);
        let cond = Condition {
            text: &text,
            shape: shape_feature,
            articulation,
        };
        if joined.frame_count() == 0 {
            let opts = SampleOptions {
                frames: own,
                ..options.clone()
            };
            joined = sample(model, &cond, None, &opts, cancel, |p| on_step(i, p))?;
            continue;
        }
        // The overlap, moved so that it starts where a training clip starts (origin, facing +Z).
        let o = OVERLAP.min(joined.frame_count());
        let start = joined.frame_count() - o;
        let anchor = heading(&joined.frame(start), rig);
        let to_local = anchor.inverse();
        let mut base = HandleMotion::new(k, joined.fps);
        for f in start..joined.frame_count() {
            base.push_frame(&apply_global(&to_local, &joined.frame(f), h0));
        }
        let frames = (o + own).min(max);
        for _ in base.frame_count()..frames {
            base.push_frame(&HandleFrame::rest(k));
        }
        let lock = Lock::frames(base, |f| f < o);
        let opts = SampleOptions {
            frames,
            seed: options.seed.wrapping_add(i as u64),
            ..options.clone()
        };
        let prefix = joined.clone();
        let clip = sample(model, &cond, Some(&lock), &opts, cancel, |p| {
            let mut m = prefix.clone();
            append_moved(&mut m, p.x0, o, &anchor, h0);
            on_step(
                i,
                StepPreview {
                    step: p.step,
                    steps: p.steps,
                    x0: &m,
                },
            );
        })?;
        append_moved(&mut joined, &clip, o, &anchor, h0);
    }
    Ok(joined)
}

/// Appends the frames of `clip` after its first `skip`, moved back by `anchor`.
fn append_moved(to: &mut HandleMotion, clip: &HandleMotion, skip: usize, anchor: &Rigid, h0: Vec3) {
    for f in skip..clip.frame_count() {
        to.push_frame(&apply_global(anchor, &clip.frame(f), h0));
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn prompt_chains_split_on_then_with_optional_lengths() {
        let c = parse_chain("walk forward@4 then  wave@2.5 then sit down", 6.0).unwrap();
        let got: Vec<(&str, f32)> = c.iter().map(|s| (s.prompt.as_str(), s.seconds)).collect();
        assert_eq!(
            got,
            [("walk forward", 4.0), ("wave", 2.5), ("sit down", 6.0)]
        );
        // An '@' that is not a length stays in the prompt.
        assert_eq!(
            parse_chain("mail@home", 3.0).unwrap()[0].prompt,
            "mail@home"
        );
        for bad in ["walk then ", "walk@0", "run@-2", " then run", "jump@inf"] {
            let e = parse_chain(bad, 6.0).expect_err(bad).to_string();
            assert!(e.contains(bad), "{bad}: {e}");
        }
    }

    use super::*;

    use crate::motion::lock::three_handle_rig as rig;

    #[test]
    fn moving_a_frame_to_its_heading_and_back_is_the_identity() {
        let rig = rig();
        let h0 = rig.handles[0];
        let mut f = HandleFrame::rest(3);
        f.root_rotation = Mat3::from_rotation_y(1.1) * Mat3::from_rotation_x(0.2);
        f.root_translation = Vec3::new(2.0, 0.1, -3.0);
        let a = heading(&f, &rig);
        let local = apply_global(&a.inverse(), &f, h0);
        // Locally it stands where the rest pose stands (as a training clip starts), facing +Z.
        let again = heading(&local, &rig);
        assert!(again.translation.length() < 1e-5, "{}", again.translation);
        assert!((again.rotation - Mat3::IDENTITY).abs_diff_eq(Mat3::ZERO, 1e-5));
        let back = apply_global(&a, &local, h0);
        assert!((back.root_translation - f.root_translation).length() < 1e-5);
        assert!((back.root_rotation - f.root_rotation).abs_diff_eq(Mat3::ZERO, 1e-5));
    }

    #[test]
    fn the_heading_follows_the_torso_not_the_global_swing() {
        // The global transform turns 1 rad while the torso's locals turn back: the body faces +Z still.
        let rig = rig();
        let mut f = HandleFrame::rest(3);
        f.root_rotation = Mat3::from_rotation_y(1.0);
        f.local_rotation[0] = Mat3::from_rotation_y(-1.0);
        f.local_rotation[1] = Mat3::from_rotation_y(-1.0);
        let fwd = heading(&f, &rig).rotation * Vec3::Z;
        assert!(fwd.x.abs() < 1e-5 && fwd.z > 0.99, "{fwd}");
    }

    #[test]
    fn mesh_units_scale_translations_only() {
        let mut m = HandleMotion::new(2, 20.0);
        let mut f = HandleFrame::rest(2);
        f.local_translation[1] = Vec3::new(0.1, 0.2, 0.3);
        f.root_translation = Vec3::new(1.0, 0.0, 0.0);
        f.local_rotation[1] = Mat3::from_rotation_z(0.5);
        m.push_frame(&f);
        let norm = Normalization {
            center: Vec3::ZERO,
            scale: 0.5,
        };
        let out = to_mesh_units(&m, &norm).frame(0);
        assert!((out.local_translation[1] - Vec3::new(0.2, 0.4, 0.6)).length() < 1e-6);
        assert!((out.root_translation - Vec3::new(2.0, 0.0, 0.0)).length() < 1e-6);
        assert!((out.local_rotation[1] - f.local_rotation[1]).abs_diff_eq(Mat3::ZERO, 1e-6));
    }
}
