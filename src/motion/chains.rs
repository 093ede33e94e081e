//! Chains: a long part (a neck, a tail, a tentacle) moved by a run of handles that share its bend.
//!
//! The predictor gives a sauropod's whole neck to one handle, so any turn the motion model asks of it
//! happens at the neck's base, and the blend there tears (`docs/EVAL.md`, session 17). A rigger gives such a
//! part a chain of bones and spreads the turn along it. `handles::chains` splits the handle into a
//! chain over handles nobody uses; here each frame spreads the turn the network gave the chain's tip
//! (the predicted handle) evenly over the chain, so the tip ends where the network put it and each
//! joint on the way bends a share.

use glam::{Mat3, Quat};
use serde::{Deserialize, Serialize};

use super::handle_motion::{HandleFrame, HandleMotion};
use super::rotation::rot6_from_mat3;

/// A run of handles from the base of a long part to its tip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Chain {
    /// The handle the chain hangs from (the body at the part's base).
    pub parent: usize,
    /// Base to tip; the tip is the predicted handle, whose motion the chain spreads.
    pub handles: Vec<usize>,
}

/// Spreads each chain's turn in `frame`: the tip's rotation relative to the parent's, held to `limit`
/// radians when given, and each handle `i` of `n` turned `(i + 1) / n` of the way there from the parent.
/// Handles with `fixed[h]` (locked ones) keep their rotation. Whether any rotation changed.
pub fn spread_turns(
    chains: &[Chain],
    frame: &mut HandleFrame,
    fixed: &[bool],
    limit: Option<f32>,
) -> bool {
    let k = frame.local_rotation.len();
    let is_fixed = |h: usize| fixed.get(h).copied().unwrap_or(false);
    let mut changed = false;
    for chain in chains {
        let (Some(&tip), true) = (
            chain.handles.last(),
            chain.parent < k && chain.handles.iter().all(|&h| h < k),
        ) else {
            continue;
        };
        let parent = frame.local_rotation[chain.parent];
        let mut turn =
            Quat::from_mat3(&(parent.transpose() * frame.local_rotation[tip])).normalize();
        let mut held = false;
        if let Some(limit) = limit {
            let angle = turn.angle_between(Quat::IDENTITY);
            if angle > limit {
                turn = Quat::IDENTITY.slerp(turn, limit / angle);
                held = true;
            }
        }
        let n = chain.handles.len();
        for (i, &h) in chain.handles.iter().enumerate() {
            // The tip keeps the network's exact rotation unless the limit turned it back.
            if is_fixed(h) || (i + 1 == n && !held) {
                continue;
            }
            let r = parent * Mat3::from_quat(Quat::IDENTITY.slerp(turn, (i + 1) as f32 / n as f32));
            if !r.abs_diff_eq(frame.local_rotation[h], 1e-6) {
                frame.local_rotation[h] = r;
                changed = true;
            }
        }
    }
    changed
}

/// Every frame of `motion` with its chains' turns spread ([`spread_turns`], no limit): for motions
/// whose joints are not closed (`--articulate off`), where the chain's free handles would otherwise
/// keep whatever the network made of them.
pub fn spread_motion(chains: &[Chain], motion: &HandleMotion, fixed: &[bool]) -> HandleMotion {
    if chains.is_empty() {
        return motion.clone();
    }
    let k = motion.handle_count;
    let s = HandleMotion::stride(k);
    let mut out = motion.clone();
    for f in 0..motion.frame_count() {
        let mut frame = motion.frame(f);
        if spread_turns(chains, &mut frame, fixed, None) {
            // Only the chains' rotations: everything else keeps its exact values.
            for &h in chains.iter().flat_map(|c| &c.handles).filter(|&&h| h < k) {
                let at = f * s + 3 * k + 6 * h;
                out.data[at..at + 6].copy_from_slice(&rot6_from_mat3(frame.local_rotation[h]));
            }
        }
    }
    out
}

/// `motion` with each twin moving as the handle it copies (`HandleRig::twins`): its rotation that
/// handle's, its translation what moves its centre where the copied handle's transform takes it —
/// `τ_t = τ_o + (R_o − I)(h_t − h_o)`, the rest centres `handles` — so the twin's part moves exactly as it
/// did when both parts were one handle's; the joints are closed after. Twins in `fixed` (locked ones)
/// keep their motion.
pub fn copy_twins(
    twins: &[super::Twin],
    handles: &[glam::Vec3],
    motion: &HandleMotion,
    fixed: &[bool],
) -> HandleMotion {
    let k = motion.handle_count;
    let twins: Vec<&super::Twin> = (twins.iter())
        .filter(|t| t.handle < k && t.of < k && t.handle < handles.len() && t.of < handles.len())
        .filter(|t| !fixed.get(t.handle).copied().unwrap_or(false))
        .collect();
    if twins.is_empty() {
        return motion.clone();
    }
    let s = HandleMotion::stride(k);
    let mut out = motion.clone();
    for f in 0..motion.frame_count() {
        let frame = motion.frame(f);
        for t in &twins {
            let r = frame.local_rotation[t.of];
            let tau = frame.local_translation[t.of]
                + (r - Mat3::IDENTITY) * (handles[t.handle] - handles[t.of]);
            let row = &mut out.data[f * s..(f + 1) * s];
            row[3 * t.handle..3 * t.handle + 3].copy_from_slice(&tau.to_array());
            let at = 3 * k + 6 * t.handle;
            row[at..at + 6].copy_from_slice(&rot6_from_mat3(r));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame(rotations: Vec<Mat3>) -> HandleFrame {
        HandleFrame {
            local_rotation: rotations.clone(),
            ..HandleFrame::rest(rotations.len())
        }
    }

    #[test]
    fn a_twin_moves_its_part_as_the_one_handle_that_held_both_parts_did() {
        // Handle 1 held a hind and a front foot; the front one is handle 2's now, the twin of 1.
        let handles = [
            glam::Vec3::ZERO,
            glam::Vec3::new(-0.2, 0.3, -1.0),
            glam::Vec3::new(0.2, 0.3, 1.0),
        ];
        let mut m = HandleMotion::new(3, 20.0);
        let mut f = HandleFrame::rest(3);
        f.local_rotation[1] = Mat3::from_rotation_x(0.7) * Mat3::from_rotation_y(0.3);
        f.local_translation[1] = glam::Vec3::new(0.1, 0.2, 0.3);
        f.local_rotation[2] = Mat3::from_rotation_z(1.2);
        m.push_frame(&f);
        let twins = [crate::motion::Twin { handle: 2, of: 1 }];
        let out = copy_twins(&twins, &handles, &m, &[]);
        let w = out.frame(0).world_rigids(&handles);
        for p in [handles[2], glam::Vec3::new(0.5, 0.0, 1.2), glam::Vec3::ONE] {
            assert!(w[2].apply(p).abs_diff_eq(w[1].apply(p), 1e-5), "{p}");
        }
        assert_eq!(out.frame(0).local_rotation[0], Mat3::IDENTITY);
        // A locked twin keeps its own motion.
        assert_eq!(
            copy_twins(&twins, &handles, &m, &[false, false, true]).data,
            m.data
        );
    }

    #[test]
    fn a_chain_shares_its_tips_turn_and_the_tip_ends_where_the_network_put_it() {
        // Parent 0 turned 30° about Y; the tip (handle 3) a further 90° about X; handles 1 and 2 are
        // the chain's free handles with whatever rotation.
        let parent = Mat3::from_rotation_y(0.5);
        let tip = parent * Mat3::from_rotation_x(std::f32::consts::FRAC_PI_2);
        let mut f = frame(vec![
            parent,
            Mat3::from_rotation_z(2.0),
            Mat3::IDENTITY,
            tip,
        ]);
        let chains = [Chain {
            parent: 0,
            handles: vec![1, 2, 3],
        }];
        assert!(spread_turns(&chains, &mut f, &[], None));
        for (i, h) in [1, 2, 3].into_iter().enumerate() {
            let expect =
                parent * Mat3::from_rotation_x(std::f32::consts::FRAC_PI_2 * (i + 1) as f32 / 3.0);
            assert!(
                f.local_rotation[h].abs_diff_eq(expect, 1e-5),
                "handle {h} turns {} of the way",
                i + 1
            );
        }
        assert!(
            f.local_rotation[0].abs_diff_eq(parent, 0.0),
            "the parent is untouched"
        );
        // Spreading again changes nothing; a limit of 45° holds the whole chain to it; a fixed handle keeps
        // its own rotation.
        let spread = f.clone();
        assert!(!spread_turns(&chains, &mut f, &[], None));
        assert_eq!(f, spread);
        let mut limited = f.clone();
        spread_turns(
            &chains,
            &mut limited,
            &[],
            Some(std::f32::consts::FRAC_PI_4),
        );
        let expect = parent * Mat3::from_rotation_x(std::f32::consts::FRAC_PI_4);
        assert!(limited.local_rotation[3].abs_diff_eq(expect, 1e-5));
        let mut locked = frame(vec![
            parent,
            Mat3::from_rotation_z(2.0),
            Mat3::IDENTITY,
            tip,
        ]);
        spread_turns(&chains, &mut locked, &[false, true], None);
        assert!(locked.local_rotation[1].abs_diff_eq(Mat3::from_rotation_z(2.0), 0.0));
        // A chain naming a handle the frame does not have is skipped, not a panic.
        let bad = [Chain {
            parent: 0,
            handles: vec![1, 9],
        }];
        assert!(!spread_turns(&bad, &mut f, &[], None));
    }

    #[test]
    fn a_whole_motion_is_spread_and_only_the_chains_rotations_change() {
        let tip = Mat3::from_rotation_x(1.2);
        let mut motion = HandleMotion::new(4, 20.0);
        let mut f = frame(vec![
            Mat3::IDENTITY,
            Mat3::from_rotation_z(2.0),
            Mat3::IDENTITY,
            tip,
        ]);
        f.local_translation[1] = glam::Vec3::X;
        motion.push_frame(&f);
        motion.push_frame(&frame(vec![Mat3::IDENTITY; 4]));
        let chains = [Chain {
            parent: 0,
            handles: vec![1, 3],
        }];
        let spread = spread_motion(&chains, &motion, &[]);
        let first = spread.frame(0);
        assert!(first.local_rotation[1].abs_diff_eq(Mat3::from_rotation_x(0.6), 1e-5));
        assert_eq!(
            first.local_translation[1],
            glam::Vec3::X,
            "translations are the closing's"
        );
        assert_eq!(
            spread.frame_slice(1),
            motion.frame_slice(1),
            "a frame at rest stays exact"
        );
        let k = 4;
        let rot = |m: &HandleMotion, h: usize| {
            m.frame_slice(0)[3 * k + 6 * h..3 * k + 6 * h + 6].to_vec()
        };
        for h in [0, 2, 3] {
            assert_eq!(
                rot(&spread, h),
                rot(&motion, h),
                "handle {h} keeps its exact values"
            );
        }
    }
}
