//! A take read back from a GLB that [`super::export_glb`] wrote, as the handle motion it came from (so an
//! exported take can be the base of a locked regeneration). The export inverts exactly whatever the bone
//! layout (the named tree of today, or the flat row of handles under `root` that earlier versions wrote):
//! the root joint's world transform is `G ∘ T(h_0)`, and every handle's skinning matrix
//! `world_k · bind_k⁻¹` is its rigid motion `G ∘ L_k`, from which `R_k` and `τ_k` follow.

use std::path::Path;

use super::bones::{BoneTree, unique};
use crate::error::{Error, Result};
use crate::math::Rigid;
use crate::mesh::Character;
use crate::motion::{HandleFrame, HandleMotion, HandleRig};
use glam::Mat3;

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
    let root = sk
        .find("root")
        .ok_or_else(|| {
            bad(
                "joint 'root'",
                "missing: not a take on TapMo's handle bones (a take written onto the character's own skeleton cannot be read back; export with --bones handles, or keep the --save-motion JSON)".into(),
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
