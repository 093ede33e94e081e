//! Rest poses the training characters do not come in. Nearly every rigged character the predictor
//! learns from stands in a T- or A-pose, so a mesh modelled with its arms hanging along the body (the
//! Knight) puts its arms where the training bodies had hips and thighs, and the network gives them to the
//! thigh handles. Re-binding a humanoid with its arms lowered (`data::Character::rebound`) shows the network
//! arms in that place.

use glam::{Quat, Vec3};

use crate::math::{Rng, Transform};
use crate::rig::{Skeleton, semantics};

/// Slots of the upper arm, forearm and hand of each side.
const ARMS: [[usize; 3]; 2] = [[5, 6, 7], [8, 9, 10]];

/// The highest joint of a slot: one of that slot whose parent is of another slot.
fn top_of(slots: &[Option<usize>], parents: &[Option<usize>], slot: usize) -> Option<usize> {
    (0..slots.len())
        .find(|&j| slots[j] == Some(slot) && parents[j].is_none_or(|p| slots[p] != Some(slot)))
}

/// The rest pose with both arms swung down towards the body by `amount` (0 keeps the pose, 1 hangs
/// them straight down, a little away from the sides), each shoulder joint turned in the plane of the arm
/// and the body's up axis; `None` when the skeleton does not name both arms and a head.
pub fn arms_lowered(skeleton: &Skeleton, amount: f32) -> Option<Vec<Transform>> {
    let slots = semantics::skeleton_slots(&skeleton.names)?;
    let world = skeleton.rest_world_from_joint();
    let at = |j: usize| world[j].w_axis.truncate();
    let head = top_of(&slots, &skeleton.parents, 4)?;
    let base = top_of(&slots, &skeleton.parents, 0)
        .or_else(|| (0..skeleton.len()).find(|&j| skeleton.parents[j].is_none()))?;
    let up = (at(head) - at(base)).try_normalize().unwrap_or(Vec3::Y);
    let mut local = skeleton.rest_local.clone();
    for [upper, fore, hand] in ARMS {
        // The shoulder of the arm is the joint the forearm hangs from (a clavicle shares its slot).
        let elbow = top_of(&slots, &skeleton.parents, fore)?;
        let shoulder = skeleton.parents[elbow].filter(|&p| slots[p] == Some(upper))?;
        let tip = top_of(&slots, &skeleton.parents, hand).unwrap_or(elbow);
        let arm = (at(tip) - at(shoulder)).try_normalize()?;
        let outward = (arm - up * arm.dot(up)).try_normalize()?;
        let hanging = (-up + outward * 0.15).normalize();
        let turn = Quat::IDENTITY.slerp(
            Quat::from_rotation_arc(arm, hanging),
            amount.clamp(0.0, 1.0),
        );
        // The turn is in world space; the joint's local rotation sits under its parent's.
        let parent_rotation = skeleton.parents[shoulder]
            .map(|p| world[p].to_scale_rotation_translation().1)
            .unwrap_or(Quat::IDENTITY);
        let l = &mut local[shoulder];
        l.rotation = (parent_rotation.inverse() * turn * parent_rotation * l.rotation).normalize();
    }
    Some(local)
}

/// How far a training or validation variant lowers the arms: from an A-pose to hanging, by seed.
pub fn lowering_of(name: &str) -> f32 {
    let seed = name
        .bytes()
        .fold(0xA5_u64, |h, b| h.rotate_left(5) ^ b as u64);
    Rng(seed ^ 0x10_4E_12).range(0.35, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::characters::{Kind, Options, generate};

    #[test]
    fn lowered_arms_hang_down_and_the_legs_stay() {
        let options = Options {
            kind: Some(Kind::Humanoid),
            vertices: Some(1200),
        };
        let rig = generate(3, &options)
            .unwrap()
            .character
            .rig
            .expect("a skeleton");
        let sk = &rig.skeleton;
        let local = arms_lowered(sk, 1.0).expect("both arms named");
        let (before, after) = (sk.rest_world_from_joint(), sk.world_from_joint(&local));
        let slots = semantics::skeleton_slots(&sk.names).unwrap();
        let hand = top_of(&slots, &sk.parents, 7).unwrap();
        let shoulder = sk.parents[top_of(&slots, &sk.parents, 6).unwrap()].unwrap();
        let arm = |w: &[glam::Mat4]| (w[hand].w_axis - w[shoulder].w_axis).truncate().normalize();
        assert!(
            arm(&after).y < -0.95,
            "lowered arm direction {}",
            arm(&after)
        );
        let foot = top_of(&slots, &sk.parents, 13).unwrap();
        assert!((before[foot].w_axis - after[foot].w_axis).length() < 1e-5);
        assert!(
            (arms_lowered(sk, 0.0).unwrap()[shoulder]
                .rotation
                .dot(sk.rest_local[shoulder].rotation))
            .abs()
                > 0.9999
        );
    }
}
