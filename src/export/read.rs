//! A take read back from a GLB as a handle motion, so an exported take can be the base of a locked
//! regeneration. A take on TapMo's handle bones ([`super::export_glb`]) inverts exactly whatever the bone
//! layout (the named tree of today, or the flat row of handles under `root` that earlier versions wrote):
//! the root joint's world transform is `G ∘ T(h_0)`, and every handle's skinning matrix
//! `world_k · bind_k⁻¹` is its rigid motion `G ∘ L_k`, from which `R_k` and `τ_k` follow. A take on the
//! character's own skeleton (the default export of a rigged character, or the artist's own clip of the
//! same mesh) cannot be inverted: its mesh is posed through its skin and fitted with the rig's handles,
//! as `tapmo bake --rig predicted` does, and the fit error says how much of it the handles hold.

use std::path::Path;

use super::bones::{BoneTree, unique};
use crate::error::{Error, Result};
use crate::math::Rigid;
use crate::mesh::Character;
use crate::motion::{FitOptions, HandleFrame, HandleMotion, HandleRig};
use glam::Mat3;

/// A take read back, and how.
pub struct ReadTake {
    pub motion: HandleMotion,
    pub source: TakeSource,
}

pub enum TakeSource {
    /// TapMo's handle bones: the motion exactly as it was exported.
    HandleBones,
    /// Another skeleton of the same mesh, refitted through the rig: mean and worst-frame vertex
    /// distance between the take and its handle motion, relative to the mesh height.
    Refitted {
        clip: String,
        joints: usize,
        mean_error: f32,
        worst_frame_error: f32,
    },
}

/// The handle motion of a take (`character`, loaded from `path`) for `rig` over the character's rest
/// vertices `rest`: exact from TapMo's handle bones of this rig, else refitted from any skinned, animated
/// GLB of the same mesh (the same vertices at the same rest positions), a take on an older rig's handle
/// bones included.
pub fn take_from_export(
    path: &Path,
    character: &Character,
    rest: &[glam::Vec3],
    rig: &HandleRig,
) -> Result<ReadTake> {
    let exact = match motion_from_export(path, character, rest, rig) {
        Ok(motion) => {
            return Ok(ReadTake {
                motion,
                source: TakeSource::HandleBones,
            });
        }
        Err(e) => e,
    };
    let file = path.display().to_string();
    let Some(srig) = character.rig.as_ref() else {
        return Err(exact);
    };
    let Some(clip) = srig.clips.first() else {
        return Err(exact);
    };
    let positions = &character.mesh.positions;
    if positions.len() != rest.len() {
        return Err(Error::invalid(
            format!("{file}: mesh"),
            format!(
                "has {} vertices, the character {}: expected a take exported from this character (the same mesh, on its own skeleton or TapMo's handle bones)",
                positions.len(),
                rest.len()
            ),
        ));
    }
    let height = character.mesh.height().max(1e-12);
    if let Some(v) = (0..rest.len()).find(|&v| (positions[v] - rest[v]).length() > 1e-3 * height) {
        return Err(Error::invalid(
            format!("{file}: mesh vertex {v}"),
            format!(
                "rests at {:?}, the character's at {:?}: expected a take exported from this character",
                positions[v], rest[v]
            ),
        ));
    }
    let refit = crate::bake::refit(character, clip, rig, FitOptions::default())?;
    // Split the way the motion data (and so the sampler's lock) expects: the fit's own split hangs the
    // body's travel on the root handle's frame, which a locked regeneration reads as wild local motion.
    Ok(ReadTake {
        motion: crate::motion::canonical::canonicalize(&refit.motion, rig),
        source: TakeSource::Refitted {
            clip: clip.name.clone(),
            joints: srig.skeleton.len(),
            mean_error: refit.mean_error,
            worst_frame_error: refit.worst_frame_error,
        },
    })
}

/// The handle motion of `character` (loaded from `path`), checked against `rig` over its rest vertices
/// `rest`: the take must have been exported from this rig (the same bones, by name and rest position).
pub fn motion_from_export(
    path: &Path,
    character: &Character,
    rest: &[glam::Vec3],
    rig: &HandleRig,
) -> Result<HandleMotion> {
    let file = path.display().to_string();
    let bad =
        |element: &str, message: String| Error::invalid(format!("{file}: {element}"), message);
    let srig = character.rig.as_ref().ok_or_else(|| {
        bad(
            "skin",
            "none: expected a GLB exported by TapMo (a skinned, animated take)".into(),
        )
    })?;
    let clip = srig
        .clips
        .first()
        .ok_or_else(|| bad("animations", "none: the file holds no take".into()))?;
    let sk = &srig.skeleton;
    let root = sk.find("root").ok_or_else(|| {
        bad(
            "joint 'root'",
            "missing: not a take on TapMo's handle bones".into(),
        )
    })?;
    let rest_world = sk.rest_world_from_joint();
    let rest_at = |j: usize| rest_world[j].w_axis.truncate();
    let scale = rig
        .handles
        .iter()
        .map(|h| (*h - rig.handles[0]).length())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let near = |a: glam::Vec3, b: glam::Vec3| (a - b).length() <= 1e-3 * scale;
    let h0 = rig.handles.first().copied().unwrap_or_default();
    if !near(rest_at(root), h0) {
        return Err(bad(
            "joint 'root'",
            "rests elsewhere than this rig's root handle: the take was exported from another rig"
                .into(),
        ));
    }
    // Today's bones rest at the tree's heads; earlier exports' at the handle centres.
    let tree = BoneTree::new(rest, rig);
    let flat = unique(&rig.names);
    let mut joints = Vec::with_capacity(tree.len());
    for k in 0..tree.len() {
        let found = [(&tree.names[k], tree.head[k]), (&flat[k], rig.handles[k])]
            .into_iter()
            .find_map(|(name, rest)| sk.find(name).map(|j| (name, j, rest)));
        let Some((name, j, rest)) = found else {
            return Err(bad(
                &format!("joint '{}'", tree.names[k]),
                format!(
                    "missing: the take has {} joints, this character's rig {} handles (was it exported from another rig?)",
                    sk.len(),
                    rig.handle_count()
                ),
            ));
        };
        if !near(rest_at(j), rest) {
            return Err(bad(
                &format!("joint '{name}'"),
                "rests elsewhere than this rig's handle: the take was exported from another rig"
                    .into(),
            ));
        }
        joints.push(j);
    }
    let inverse_bind = sk.inverse_bind();
    let k = rig.handle_count();
    let mut motion = HandleMotion::new(k, clip.fps);
    for (f, pose) in clip.frames.iter().enumerate() {
        if pose.len() < sk.len() {
            return Err(bad(
                &format!("animation frame {f}"),
                "has fewer joints than the skin".into(),
            ));
        }
        let world = sk.world_from_joint(pose);
        let skinning = sk.skinning_matrices(pose, &inverse_bind);
        let (_, root_rotation, root_at) = world[root].to_scale_rotation_translation();
        let mut frame = HandleFrame::rest(k);
        frame.root_rotation = Mat3::from_quat(root_rotation.normalize());
        frame.root_translation = root_at - h0;
        let g = frame.global(h0).inverse();
        for (h, &j) in joints.iter().enumerate() {
            // L_k = G⁻¹ ∘ W_k, and L_k's translation is h_k + τ_k − R_k h_k.
            let (_, r, t) = skinning[j].to_scale_rotation_translation();
            let w = Rigid {
                rotation: Mat3::from_quat(r.normalize()),
                translation: t,
            };
            let l = g.then_after(&w);
            frame.local_rotation[h] = l.rotation;
            frame.local_translation[h] =
                l.translation - rig.handles[h] + l.rotation * rig.handles[h];
        }
        motion.push_frame(&frame);
    }
    Ok(motion)
}
