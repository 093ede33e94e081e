//! A take read back from a GLB that [`super::export_glb`] wrote, as the handle motion it came from (so an
//! exported take can be the base of a locked regeneration). The export's joints invert exactly: the root
//! joint's rotation is `R_g` and its translation `h_0 + t_g`; handle k's joint has rotation `R_k` and
//! translation `h_k + τ_k − h_0`.

use std::path::Path;

use super::unique_names;
use crate::error::{Error, Result};
use crate::mesh::Character;
use crate::motion::{HandleFrame, HandleMotion, HandleRig};

/// The handle motion of `character` (loaded from `path`), checked against `rig`: the take must have been
/// exported from this rig (the same handles, by name and rest position).
pub fn motion_from_export(
    path: &Path,
    character: &Character,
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
        .ok_or_else(|| bad("joint 'root'", "missing: not a TapMo export".into()))?;
    let names = unique_names(&rig.names);
    let h0 = sk.rest_local[root].translation;
    let scale = rig
        .handles
        .iter()
        .map(|h| (*h - rig.handles[0]).length())
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let mut joints = Vec::with_capacity(names.len());
    for (k, name) in names.iter().enumerate() {
        let j = sk.find(name).ok_or_else(|| {
            bad(
                &format!("joint '{name}'"),
                format!(
                    "missing: the take has {} joints, this character's rig {} handles (was it exported from another rig?)",
                    sk.len(),
                    rig.handle_count()
                ),
            )
        })?;
        let rest = sk.rest_local[j].translation;
        let expected = rig.handles[k] - rig.handles[0];
        if sk.parents[j] != Some(root) || (rest - expected).length() > 1e-3 * scale {
            return Err(bad(
                &format!("joint '{name}'"),
                "rests elsewhere than this rig's handle: the take was exported from another rig"
                    .into(),
            ));
        }
        joints.push(j);
    }
    if (h0 - rig.handles[0]).length() > 1e-3 * scale {
        return Err(bad(
            "joint 'root'",
            "rests elsewhere than this rig's root handle: the take was exported from another rig"
                .into(),
        ));
    }
    let k = rig.handle_count();
    let mut motion = HandleMotion::new(k, clip.fps);
    for (f, pose) in clip.frames.iter().enumerate() {
        let get = |j: usize| {
            pose.get(j).ok_or_else(|| {
                bad(
                    &format!("animation frame {f}"),
                    "has fewer joints than the skin".into(),
                )
            })
        };
        let r = get(root)?;
        let mut frame = HandleFrame::rest(k);
        frame.root_rotation = glam::Mat3::from_quat(r.rotation.normalize());
        frame.root_translation = r.translation - h0;
        for (h, &j) in joints.iter().enumerate() {
            let t = get(j)?;
            frame.local_rotation[h] = glam::Mat3::from_quat(t.rotation.normalize());
            frame.local_translation[h] = t.translation - sk.rest_local[j].translation;
        }
        motion.push_frame(&frame);
    }
    Ok(motion)
}
