//! A rigged character's own skin carried onto its handles: each of its joints is given to the handle
//! that holds most of that joint's vertices, a vertex follows its joints' handles with the artist's
//! weights, and the motion closes at the skeleton's joints.
//!
//! The predicted weights blend across space, so a mech's body in one piece is shared by four handles
//! and bends where the artist made it rigid, and its own skeleton, fitted to that on export, cannot
//! follow (the cyberpunk enemies' fits missed the handle motion by 3–7 % of their height). With the
//! artist's weights every part the skeleton holds rigid moves rigidly and every bend is at a joint the
//! artist placed. The predicted blend stays in the rig ([`HandleRig::blend`]): the joints between
//! handles and the motion model keep what they learned.
//!
//! A joint that no handle holds a clear majority of follows the part it hangs on: taken by its
//! leaning alone, an enemy's eye spread over four handles took a thigh's motion and swung out of its
//! socket.
//!
//! By default ([`OwnSkin::Segmented`]) only where the character is made of rigid parts. Measured on the
//! 28 characters of `docs/EVAL.md` (session 20, `tapmo tearing`, 4 prompts × 6 s): on the ten whose
//! skin binds ≥ 85 % of the vertices to one joint alone (mechs, robots) torn edges 0.0–1.8 → 0.0–0.1 %
//! and the exported skeleton follows the motion to 0.0–1.2 % of height (from 0.8–6.6 %), the meshes
//! bending as much as before; on every character (`--own-skin always`) torn median 0.7 → 0.1 %, worst
//! 3.6 → 1.3 %, but the motion stiffens (mean distance from a rigid pose 8.0 → 5.0 % of height, real
//! clips 6.8 %): Casual barely walks, so smoothly skinned characters keep the predicted blend.

use crate::motion::{HandleRig, SkeletonJoint};
use crate::rig::SkeletalRig;

/// When a rigged character is skinned with its own weights.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum OwnSkin {
    /// Where its skin binds at least [`SEGMENTED`] of the vertices to one joint alone.
    #[default]
    Segmented,
    Always,
    Never,
}

/// The share of vertices bound to one joint alone above which a character counts as made of rigid
/// parts (the mechs and robots of our set: 90–100 %; the next, the Crab, 77 %).
pub const SEGMENTED: f32 = 0.85;

impl OwnSkin {
    /// Whether a skin of which `rigid` of the vertices follow one joint alone is used.
    pub fn takes(self, rigid: f32) -> bool {
        match self {
            OwnSkin::Segmented => rigid >= SEGMENTED,
            OwnSkin::Always => true,
            OwnSkin::Never => false,
        }
    }
}

/// The share of the vertices that `skin` binds to one joint alone (≥ 99 %).
pub fn rigid_share(skin: &crate::rig::SkinWeights) -> f32 {
    let n = skin.vertex_count();
    let rigid = (0..n)
        .filter(|&v| skin.influences(v).any(|(_, w)| w >= 0.99))
        .count();
    rigid as f32 / n.max(1) as f32
}

/// The share of a joint's skin that its handle must hold in the prediction for the joint to take it.
const CLEAR_MAJORITY: f64 = 0.5;

/// What [`onto_handles`] did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct OwnSkinReport {
    /// Whether the rig took the character's own skin.
    pub used: bool,
    /// Joints that carry skin.
    pub joints: usize,
    /// Handles that got at least one joint.
    pub handles: usize,
    /// The share of the vertices that the character's skin binds to one joint alone (≥ 99 %).
    pub rigid: f32,
}

/// The rig with `own`'s skin (per vertex of the same mesh) as its skin: joint j's weight goes to the
/// handle with the largest share of j's skin under the rig's current skin, and every joint of the
/// skeleton between two such handles becomes one of the rig's [`HandleRig::skeleton_joints`]. `None`,
/// the rig untouched, when the skin is for another mesh or names joints the skeleton lacks.
pub fn onto_handles(rig: &mut HandleRig, own: &SkeletalRig) -> Option<OwnSkinReport> {
    let (skin, skeleton) = (&own.skin, &own.skeleton);
    let k = rig.handle_count();
    let v_count = rig.vertex_count();
    let joint_count = skeleton.len();
    let named = (0..skin.vertex_count())
        .all(|v| skin.influences(v).all(|(j, _)| (j as usize) < joint_count));
    if skin.vertex_count() != v_count || k == 0 || !named {
        return None;
    }
    // Each joint's skin over the handles.
    let mut mass = vec![0.0f64; joint_count * k];
    for v in 0..v_count {
        let row = rig.row(v);
        for (j, s) in skin.influences(v) {
            let m = &mut mass[j as usize * k..(j as usize + 1) * k];
            for (x, &w) in m.iter_mut().zip(row) {
                *x += (s * w) as f64;
            }
        }
    }
    let mut handle_of: Vec<Option<usize>> = mass
        .chunks(k)
        .map(|m| {
            m.iter()
                .enumerate()
                .filter(|(_, x)| **x > 0.0)
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(h, _)| h)
        })
        .collect();
    // A joint that no handle holds a clear majority of (an eye the prediction spreads over four
    // handles) would take the motion of whichever part it leans to and swing out of its socket: it
    // follows the part it hangs on instead — the nearest joint above with a handle, or, under an
    // unskinned root, the heaviest of the topmost joints.
    let total = |j: usize| mass[j * k..(j + 1) * k].iter().sum::<f64>();
    let share = |j: usize, h: usize| mass[j * k + h] / total(j).max(1e-12);
    let above = |handle_of: &[Option<usize>], j: usize| {
        ancestors(&skeleton.parents, j).find(|&p| handle_of[p].is_some())
    };
    let heaviest_top = (0..joint_count)
        .filter(|&j| handle_of[j].is_some() && above(&handle_of, j).is_none())
        .max_by(|&a, &b| total(a).total_cmp(&total(b)));
    for j in 0..joint_count {
        let Some(h) = handle_of[j] else { continue };
        if share(j, h) >= CLEAR_MAJORITY {
            continue;
        }
        let host = above(&handle_of, j).or(heaviest_top.filter(|&t| t != j));
        if let Some(host) = host {
            handle_of[j] = handle_of[host];
        }
    }
    sides_alike(&mut handle_of, &skeleton.names, &share);
    trunk_off_the_limbs(&mut handle_of, &skeleton.parents, k);
    let mut weights = vec![0.0f32; v_count * k];
    for v in 0..v_count {
        let out = &mut weights[v * k..(v + 1) * k];
        for (j, s) in skin.influences(v) {
            if let Some(h) = handle_of[j as usize] {
                out[h] += s;
            }
        }
        let sum: f32 = out.iter().sum();
        if sum > 0.0 {
            out.iter_mut().for_each(|w| *w /= sum);
        } else {
            out.copy_from_slice(rig.row(v));
        }
    }
    // A joint meets the nearest joint above it that has a handle (joints between without skin follow
    // it rigidly) at its bind position; a limb hung beside the trunk from a joint without skin meets
    // the trunk.
    let bind = skeleton.rest_world_from_joint();
    let mut skeleton_joints = Vec::new();
    for j in 0..joint_count {
        let Some(child) = handle_of[j] else { continue };
        let parent = above(&handle_of, j)
            .and_then(|p| handle_of[p])
            .or_else(|| trunk_beside(&handle_of, &skeleton.parents, &mass, k, j));
        let Some(parent) = parent else {
            continue;
        };
        if parent != child {
            skeleton_joints.push(SkeletonJoint {
                parent,
                child,
                pivot: bind[j].w_axis.truncate(),
            });
        }
    }
    let mut used = vec![false; k];
    handle_of.iter().flatten().for_each(|&h| used[h] = true);
    let report = OwnSkinReport {
        used: true,
        joints: handle_of.iter().filter(|h| h.is_some()).count(),
        handles: used.iter().filter(|&&u| u).count(),
        rigid: rigid_share(skin),
    };
    let blend = std::mem::replace(&mut rig.weights, weights);
    rig.blend.get_or_insert(blend);
    rig.skeleton_joints = skeleton_joints;
    Some(report)
}

/// The joints above `j` in `parents`, nearest first; a parent listed after its child ends the walk,
/// so a malformed skeleton cannot loop.
pub(super) fn ancestors(parents: &[Option<usize>], j: usize) -> impl Iterator<Item = usize> + '_ {
    std::iter::successors(parents[j].filter(|&p| p < j), |&p| {
        parents[p].filter(|&q| q < p)
    })
}

/// The trunk's handle for limb joint `j` that hangs with no skinned joint above it from the same joint
/// as the trunk does: the Quaternius mechs hang their thighs and their torso side by side from an
/// unskinned `Body`, so nothing joined their hips to the trunk and the steps found no legs on them
/// (`docs/EVAL.md`, session 41). Only for a joint on a limb's first part (a thigh, an upper arm): a
/// foot hung there is an IK control (the Knight's `Foot.L` beside its `Body`), no joint with the
/// trunk. The heaviest such trunk joint.
fn trunk_beside(
    handle_of: &[Option<usize>],
    parents: &[Option<usize>],
    mass: &[f64],
    k: usize,
    j: usize,
) -> Option<usize> {
    use super::limbs::Limb;
    let child = handle_of[j]?;
    let hung_from = parents[j].filter(|&p| handle_of[p].is_none())?;
    let first_part = [Limb::ArmL, Limb::ArmR, Limb::LegL, Limb::LegR]
        .iter()
        .any(|l| l.slots()[0] == child);
    if !first_part || k <= Limb::LegR.slots()[2] {
        return None;
    }
    if ancestors(parents, j).any(|p| handle_of[p].is_some()) {
        return None;
    }
    let total = |t: usize| mass[t * k..(t + 1) * k].iter().sum::<f64>();
    (0..handle_of.len())
        .filter(|&t| t != j && parents[t] == Some(hung_from))
        .filter(|&t| handle_of[t].is_some_and(|h| limb_side(h) == 0 && h != child))
        .max_by(|&a, &b| total(a).total_cmp(&total(b)))
        .and_then(|t| handle_of[t])
}

/// A joint and its mirror image by name (`LowerLeg.L`, `LowerLeg.R`) on limb slots of either side
/// go to the same part of their limbs: the one that holds more of the two together. A limb laid at
/// the motion data's shares of its length splits a joint that straddles a share by a hair, one side
/// each way: mech Leela's right lower leg went to its foot's handle, its left to its shin's, and the
/// left foot, on the ground under its shin, was no foot the steps could lift.
fn sides_alike(
    handle_of: &mut [Option<usize>],
    names: &[String],
    share: &impl Fn(usize, usize) -> f64,
) {
    use super::mirror::other_side;
    let index: std::collections::HashMap<&str, usize> = (names.iter().enumerate())
        .map(|(j, n)| (n.as_str(), j))
        .collect();
    for j in 0..names.len() {
        let Some(m) = mirrored_name(&names[j]).and_then(|n| index.get(n.as_str()).copied()) else {
            continue;
        };
        let (Some(a), Some(b)) = (handle_of[j], handle_of.get(m).copied().flatten()) else {
            continue;
        };
        let sides = (limb_side(a), limb_side(b));
        if m <= j || sides.0 == 0 || sides.1 == 0 || sides.0 == sides.1 || other_side(a) == b {
            continue;
        }
        let together = |s: usize| share(j, s) + share(m, other_side(s));
        let s = if together(a) >= together(other_side(b)) {
            a
        } else {
            other_side(b)
        };
        handle_of[j] = Some(s);
        handle_of[m] = Some(other_side(s));
    }
}

/// `name` with its side swapped (`.L` ↔ `.R`, `_l` ↔ `_r`, `Left` ↔ `Right`), or `None` where it
/// names none.
fn mirrored_name(name: &str) -> Option<String> {
    for (l, r) in [(".L", ".R"), ("_L", "_R"), (".l", ".r"), ("_l", "_r")] {
        for (from, to) in [(l, r), (r, l)] {
            if let Some(stem) = name.strip_suffix(from) {
                return Some(format!("{stem}{to}"));
            }
        }
    }
    for (from, to) in [
        ("Left", "Right"),
        ("Right", "Left"),
        ("left", "right"),
        ("right", "left"),
    ] {
        if name.contains(from) {
            return Some(name.replacen(from, to, 1));
        }
    }
    None
}

/// The side (1 left, 2 right) of a canonical limb slot, 0 for any other slot.
pub(super) fn limb_side(h: usize) -> u8 {
    use super::limbs::Limb;
    let holds = |limbs: [Limb; 2]| limbs.iter().any(|l| l.slots().contains(&h));
    if holds([Limb::ArmL, Limb::LegL]) {
        1
    } else if holds([Limb::ArmR, Limb::LegR]) {
        2
    } else {
        0
    }
}

/// A joint with limbs of both sides below it is the trunk, whatever the prediction leans it to: mech
/// George's pelvis went to its left thigh's handle, so every swing of that thigh swung the pelvis and
/// the other leg with it, and a raised hand tipped it over (`docs/EVAL.md`, session 36). Such a joint
/// takes the handle of the nearest joint above it that is no limb's, or the hips' slot.
fn trunk_off_the_limbs(handle_of: &mut [Option<usize>], parents: &[Option<usize>], k: usize) {
    // A network without the canonical slots (up to foot.R's) has no limbs to tell.
    if k <= super::limbs::Limb::LegR.slots()[2] {
        return;
    }
    let mut below = vec![0u8; handle_of.len()];
    for j in 0..handle_of.len() {
        let side = handle_of[j].map_or(0, limb_side);
        if side != 0 {
            ancestors(parents, j).for_each(|p| below[p] |= side);
        }
    }
    // Top down, so that a trunk joint under another one finds it already moved.
    for j in 0..handle_of.len() {
        let Some(h) = handle_of[j] else { continue };
        if limb_side(h) == 0 || below[j] != 3 {
            continue;
        }
        let trunk = ancestors(parents, j).find_map(|p| handle_of[p].filter(|&h| limb_side(h) == 0));
        handle_of[j] = Some(trunk.unwrap_or(crate::rig::semantics::HIPS));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Transform;
    use crate::rig::{Skeleton, SkinWeights};
    use glam::Vec3;

    /// Four vertices in a row along +X; the predicted rig blends two handles smoothly, the own skin has
    /// joints `root` (no skin) → `left` → `mid` (no skin) → `right`, cut between the middle vertices.
    fn setup() -> (HandleRig, SkeletalRig) {
        let rig = HandleRig {
            names: vec!["a".into(), "b".into(), "c".into()],
            handles: vec![Vec3::ZERO, Vec3::X, Vec3::Y],
            weights: vec![
                0.9, 0.1, 0.0, //
                0.6, 0.4, 0.0, //
                0.4, 0.6, 0.0, //
                0.1, 0.9, 0.0,
            ],
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        };
        let at = |x: f32| Transform {
            translation: Vec3::new(x, 0.0, 0.0),
            ..Transform::IDENTITY
        };
        let skeleton = Skeleton {
            names: ["root", "left", "mid", "right"].map(String::from).to_vec(),
            parents: vec![None, Some(0), Some(1), Some(2)],
            rest_local: vec![at(0.0), at(0.5), at(0.5), at(0.5)],
        };
        let mut skin = SkinWeights::new();
        for v in 0..4 {
            skin.push([(if v < 2 { 1 } else { 3 }, 1.0)], 0);
        }
        (
            rig,
            SkeletalRig {
                skeleton,
                skin,
                clips: Vec::new(),
            },
        )
    }

    /// `skeleton` with a skin of one vertex per joint, each on that joint alone.
    fn one_vertex_each(skeleton: Skeleton) -> SkeletalRig {
        let mut skin = SkinWeights::new();
        for j in 0..skeleton.len() as u32 {
            skin.push([(j, 1.0)], 0);
        }
        SkeletalRig {
            skeleton,
            skin,
            clips: Vec::new(),
        }
    }

    #[test]
    fn each_joint_goes_whole_to_the_handle_holding_most_of_it_and_meets_its_parent_at_its_head() {
        let (mut rig, own) = setup();
        let predicted = rig.weights.clone();
        let report = onto_handles(&mut rig, &own).expect("same mesh");
        assert_eq!(
            rig.weights,
            vec![1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0]
        );
        assert_eq!(rig.blend.as_deref(), Some(&predicted[..]));
        assert_eq!((report.joints, report.handles), (2, 2));
        assert!(report.used && report.rigid == 1.0, "{report:?}");
        // `right` meets `left` across the skinless `mid`, at its own head (x = 1.5).
        assert_eq!(
            rig.skeleton_joints,
            vec![SkeletonJoint {
                parent: 0,
                child: 1,
                pivot: Vec3::new(1.5, 0.0, 0.0)
            }]
        );
    }

    #[test]
    fn a_joint_no_handle_holds_a_majority_of_follows_the_joint_above_it() {
        let (mut rig, own) = setup();
        // The right half leans to handle 2 (0.45) but no handle holds half of it.
        rig.weights[6..].copy_from_slice(&[0.3, 0.25, 0.45, 0.3, 0.25, 0.45]);
        onto_handles(&mut rig, &own).expect("same mesh");
        assert!(
            rig.weights.chunks(3).all(|w| w == [1.0, 0.0, 0.0]),
            "{:?}",
            rig.weights
        );
        assert!(
            rig.skeleton_joints.is_empty(),
            "one handle, no joint between two"
        );
    }

    #[test]
    fn the_rig_checks_its_skeleton_joints() {
        let (mut rig, own) = setup();
        onto_handles(&mut rig, &own).expect("same mesh");
        rig.validate("test", 4).expect("a valid rig");
        rig.skeleton_joints[0].child = 3;
        let e = rig
            .validate("test", 4)
            .expect_err("handle 3 of 3")
            .to_string();
        assert!(e.contains("skeleton joint 0"), "{e}");
    }

    #[test]
    fn the_motion_closes_at_the_skeletons_joint() {
        use crate::motion::{Articulation, HandleFrame};
        let (mut rig, own) = setup();
        onto_handles(&mut rig, &own).expect("same mesh");
        let rest: Vec<Vec3> = (0..4).map(|i| Vec3::new(i as f32, 0.0, 0.0)).collect();
        let a = Articulation::at_skeleton(&rest, &rig, &Default::default()).expect("one joint");
        let mut f = HandleFrame::rest(3);
        f.local_rotation[1] = glam::Mat3::from_rotation_z(0.7);
        f.local_translation[1] = Vec3::new(0.2, -0.3, 0.1);
        let closed = a.project_frame(&f, &[]);
        let at = |h: usize| {
            let c = rig.handles[h];
            closed.local_rotation[h] * (Vec3::new(1.5, 0.0, 0.0) - c)
                + c
                + closed.local_translation[h]
        };
        assert!((at(0) - at(1)).length() < 1e-3, "{} vs {}", at(0), at(1));
        assert_eq!(
            closed.local_rotation, f.local_rotation,
            "rotations are kept"
        );
    }

    #[test]
    fn a_joint_above_both_legs_goes_to_the_trunk_not_the_thigh_it_leans_to() {
        // 18 canonical handles; pelvis → thigh L, thigh R, one vertex each, the pelvis's leaning to
        // the left thigh's slot (11) as the network leans mech George's.
        let k = 18;
        let mut weights = vec![0.0; 3 * k];
        weights[11] = 0.8; // the pelvis's vertex
        weights[k + 11] = 1.0;
        weights[2 * k + 14] = 1.0;
        weights[0] = 0.2;
        let names = (0..k).map(|h| format!("h{h}")).collect();
        let mut rig = HandleRig::skinned(names, vec![Vec3::ZERO; k], weights);
        let own = one_vertex_each(Skeleton {
            names: ["pelvis", "thigh.L", "thigh.R"].map(String::from).to_vec(),
            parents: vec![None, Some(0), Some(0)],
            rest_local: vec![Transform::IDENTITY; 3],
        });
        onto_handles(&mut rig, &own).expect("same mesh");
        assert_eq!([0, 1, 2].map(|v| rig.dominant(v)), [0, 11, 14]);
        let mut joints: Vec<_> = rig
            .skeleton_joints
            .iter()
            .map(|j| (j.parent, j.child))
            .collect();
        joints.sort();
        assert_eq!(
            joints,
            vec![(0, 11), (0, 14)],
            "both thighs hang on the hips"
        );
    }

    #[test]
    fn a_thigh_hung_beside_the_trunk_from_an_unskinned_joint_meets_the_trunk_an_ik_foot_does_not() {
        // armature → body (no skin) → torso, thigh.L, foot.L (an IK control beside them, as the
        // Knight's); armature → foot.R (as George's): one vertex per skinned joint.
        let k = 18;
        let skinned = [(2, 0), (3, 11), (4, 13), (5, 16)];
        let mut weights = vec![0.0; skinned.len() * k];
        for (v, (_, h)) in skinned.iter().enumerate() {
            weights[v * k + h] = 1.0;
        }
        let names = (0..k).map(|h| format!("h{h}")).collect();
        let mut rig = HandleRig::skinned(names, vec![Vec3::ZERO; k], weights);
        let at = |y: f32| Transform {
            translation: Vec3::new(0.0, y, 0.0),
            ..Transform::IDENTITY
        };
        let skeleton = Skeleton {
            names: ["armature", "body", "torso", "thigh.L", "foot.L", "foot.R"]
                .map(String::from)
                .to_vec(),
            parents: vec![None, Some(0), Some(1), Some(1), Some(1), Some(0)],
            rest_local: vec![at(0.0), at(1.0), at(0.1), at(-0.1), at(-0.9), at(0.1)],
        };
        let mut skin = SkinWeights::new();
        for (j, _) in skinned {
            skin.push([(j as u32, 1.0)], 0);
        }
        let own = SkeletalRig {
            skeleton,
            skin,
            clips: Vec::new(),
        };
        onto_handles(&mut rig, &own).expect("same mesh");
        assert_eq!(
            rig.skeleton_joints,
            vec![SkeletonJoint {
                parent: 0,
                child: 11,
                pivot: Vec3::new(0.0, 0.9, 0.0)
            }],
            "the hip at the thigh's head; the feet hang from nothing"
        );
    }

    #[test]
    fn mirrored_joints_go_to_the_same_part_of_their_limbs() {
        // LowerLeg.L leans to the left shin (0.55), LowerLeg.R to the right foot (0.52): together
        // they are more the shins' (0.55 + 0.48 against 0.45 + 0.52).
        let k = 18;
        let mut weights = vec![0.0; 2 * k];
        (weights[12], weights[13]) = (0.55, 0.45);
        (weights[k + 15], weights[k + 16]) = (0.48, 0.52);
        let names = (0..k).map(|h| format!("h{h}")).collect();
        let mut rig = HandleRig::skinned(names, vec![Vec3::ZERO; k], weights);
        let own = one_vertex_each(Skeleton {
            names: ["LowerLeg.L", "LowerLeg.R"].map(String::from).to_vec(),
            parents: vec![None, None],
            rest_local: vec![Transform::IDENTITY; 2],
        });
        onto_handles(&mut rig, &own).expect("same mesh");
        assert_eq!([0, 1].map(|v| rig.dominant(v)), [12, 15]);
        assert_eq!(mirrored_name("Hand_l").as_deref(), Some("Hand_r"));
        assert_eq!(mirrored_name("RightArm").as_deref(), Some("LeftArm"));
        assert_eq!(mirrored_name("Head"), None);
    }

    #[test]
    fn a_skin_of_another_mesh_is_refused() {
        let (rig, mut own) = setup();
        own.skin = SkinWeights::new();
        own.skin.push([(0, 1.0)], 0);
        let mut untouched = rig.clone();
        assert!(onto_handles(&mut untouched, &own).is_none());
        assert_eq!(untouched, rig);
    }
}
