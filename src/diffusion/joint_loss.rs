//! **L_j, the joint loss** (not in the paper): the two sides of every joint of the sampler's joint tree
//! land at the same place. For a joint of handles `a`, `b` with pivot `c` (`motion::articulate`), a frame
//! pays `|L_a(c) − L_b(c)|²`, `L_k(x) = R_k (x − h_k) + h_k + τ_k`, weighted by the joint's share of the
//! tree's overlap — the mean squared gap the sampler's closing would otherwise take out of the motion.
//!
//! Why a loss: the sampler closes the joints after the network, and where the network lifted a limb by
//! parting its handles instead of turning them, the closing takes the lift away (`docs/EVAL.md`, session
//! 25: hands above the head 29 of 48 open, 8 closed). A network trained to leave its joints closed has
//! nothing for the closing to take. Only the tree's joints count: the weak overlaps that close loops (a
//! hand near the thigh) are not joints of a real body, and the data itself leaves them open.
//!
//! Measured and not used by the shipped model (`docs/EVAL.md`, session 26): the data leaves the tree's
//! joints 5 % of the height open, and a fine-tune at ν_j = 300 closed them by moving less (bending down a
//! third, hands above the head on the training bodies 22 → 4 of 48).

use burn::prelude::*;
use glam::Vec3;

use super::losses::{BodyLossData, Stats, blend};
use crate::data::cache::BodyRig;
use crate::motion::articulate::JointOptions;

/// One joint of the tree, as L_j weighs it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TreeJoint {
    pub a: usize,
    pub b: usize,
    pub pivot: Vec3,
    /// The joint's share of the tree's overlap (the body's shares sum to 1).
    pub share: f32,
}

/// The joints of the tree the sampler closes on `body` (its default joint options, chains folded).
pub fn tree_joints(body: &BodyRig) -> Vec<TreeJoint> {
    let art = body.sampler_closing(&JointOptions::default()).tree_only();
    let total: f32 = art.joints().iter().map(|j| j.weight).sum();
    if total <= 0.0 {
        return Vec::new();
    }
    art.joints()
        .iter()
        .map(|j| TreeJoint {
            a: j.a,
            b: j.b,
            pivot: j.pivot,
            share: j.weight / total,
        })
        .collect()
}

/// L_j of x̂₀ `[B, N, F]` (normalised) with `mask` `[B, N]`: the mean over real frames of the
/// share-weighted squared joint gaps, in squared body heights (its square root is the RMS gap).
pub fn joint_loss(
    x0: Tensor<3>,
    mask: Tensor<2>,
    bodies: &[&BodyLossData],
    stats: &Stats,
) -> Tensor<1> {
    let device = x0.device();
    let [b, n, _] = x0.dims();
    let k = stats.handles();
    let j = bodies
        .iter()
        .map(|d| d.joints.len())
        .max()
        .unwrap_or(0)
        .max(1);
    // Per joint the row √share · ([c − h_a, 1] at a − [c − h_b, 1] at b): it drives to the gap.
    let mut a = vec![0.0f32; b * j * 4 * k];
    for (i, body) in bodies.iter().enumerate() {
        for (q, joint) in body.joints.iter().enumerate() {
            let row = &mut a[(i * j + q) * 4 * k..(i * j + q + 1) * 4 * k];
            // A joint to a handle the network has not got is no gap it can close.
            if joint.a >= k || joint.b >= k {
                continue;
            }
            let s = joint.share.sqrt();
            for (h, sign) in [(joint.a, s), (joint.b, -s)] {
                let o = (joint.pivot - body.handle(h)) * sign;
                row[4 * h] += o.x;
                row[4 * h + 1] += o.y;
                row[4 * h + 2] += o.z;
                row[4 * h + 3] += sign;
            }
        }
    }
    let a = Tensor::<3>::from_data(TensorData::new(a, [b, j, 4 * k]), &device);
    let gaps = blend(x0, a, bodies, stats);
    let per_frame = gaps.powi_scalar(2).sum_dim(3).sum_dim(2).reshape([b, n]) * mask.clone();
    per_frame.sum() / mask.sum().add_scalar(1e-6)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diffusion::losses::tests::{F, K, body, features};
    use crate::motion::HandleFrame;
    use crate::motion::articulate::Articulation;
    use glam::{Mat3, Quat};

    fn input(frames: &[HandleFrame], device: &Device) -> Tensor<3> {
        let n = frames.len();
        Tensor::from_data(TensorData::new(features(frames), [1, n, F]), device)
    }

    /// Every handle turned about the pivot it shares with its tree parent: a closed bend.
    fn bent(body: &BodyRig, turn: f32) -> HandleFrame {
        let art = body.sampler_closing(&JointOptions::default());
        let mut f = HandleFrame::rest(K);
        let q = Mat3::from_quat(Quat::from_rotation_z(turn));
        let tree = art.tree();
        // World transforms in the tree's order: a child turns by q more than its parent, about the pivot.
        let mut world: Vec<Option<(Mat3, Vec3)>> = vec![None; K];
        world[0] = Some((Mat3::IDENTITY, Vec3::ZERO));
        for _ in 0..K {
            for h in 0..K {
                if world[h].is_some() {
                    continue;
                }
                if let Some((p, c)) = tree[h]
                    && let Some((rp, tp)) = world[p]
                {
                    // x ↦ rp x + tp for the parent; the child: the parent's, then q about c.
                    let r = rp * q;
                    let t = rp * (c - q * c) + tp;
                    world[h] = Some((r, t));
                }
            }
        }
        for h in 0..K {
            let (r, t) = world[h].unwrap_or((Mat3::IDENTITY, Vec3::ZERO));
            let c = body.rig.handles[h];
            // L_h(x) = R (x − h) + h + τ = r x + t ⇒ R = r, τ = r h + t − h.
            f.local_rotation[h] = r;
            f.local_translation[h] = r * c + t - c;
        }
        f
    }

    #[test]
    fn a_closed_bend_costs_nothing_and_a_parted_joint_pays_its_gap() {
        let device = Device::flex();
        let body = body();
        let data = BodyLossData::new(&body);
        assert!(
            data.joints.len() >= K - 1,
            "a band rig's tree joins every handle: {} joints",
            data.joints.len()
        );
        let total: f32 = data.joints.iter().map(|j| j.share).sum();
        assert!((total - 1.0).abs() < 1e-4, "shares sum to 1: {total}");
        let stats = Stats::new(&[0.0; F], &[1.0; F], K, &device);
        let mask = Tensor::<2>::ones([1, 2], &device);
        let closed = vec![bent(&body, 0.3); 2];
        let art = Articulation::new(&body.rest, &body.rig).tree_only();
        assert!(art.gap(&closed[0]) < 1e-4, "the test's bend is closed");
        let l = crate::compute::scalar(&joint_loss(
            input(&closed, &device),
            mask.clone(),
            &[&data],
            &stats,
        ));
        assert!(l < 1e-8, "closed bend: {l}");
        // One handle moved by 0.05 parts its (one or two) tree joints by 0.05: L_j is their share × 0.05².
        let mut parted = closed.clone();
        parted
            .iter_mut()
            .for_each(|f| f.local_translation[8].y += 0.05);
        let want: f32 = data
            .joints
            .iter()
            .filter(|j| j.a == 8 || j.b == 8)
            .map(|j| j.share * 0.05 * 0.05)
            .sum();
        let got =
            crate::compute::scalar(&joint_loss(input(&parted, &device), mask, &[&data], &stats));
        assert!(want > 0.0);
        assert!((got - want).abs() < 1e-3 * want + 1e-9, "{got} vs {want}");
    }

    #[test]
    fn descending_the_joint_loss_closes_a_parted_joint() {
        let device = Device::flex().autodiff();
        let body = body();
        let data = BodyLossData::new(&body);
        let stats = Stats::new(&[0.0; F], &[1.0; F], K, &device);
        let mut parted = vec![bent(&body, 0.2); 3];
        parted
            .iter_mut()
            .for_each(|f| f.local_translation[5].x += 0.08);
        let mut x = features(&parted);
        let mask = Tensor::<2>::ones([1, 3], &device);
        let loss_of = |x: &[f32]| {
            let t = Tensor::<3>::from_data(TensorData::new(x.to_vec(), [1, 3, F]), &device)
                .require_grad();
            (joint_loss(t.clone(), mask.clone(), &[&data], &stats), t)
        };
        let first = crate::compute::scalar(&loss_of(&x).0);
        for _ in 0..200 {
            let (loss, t) = loss_of(&x);
            let grad = t.grad(&loss.backward()).expect("the features are a leaf");
            let g = grad.into_data().try_to_vec::<f32>().expect("f32 gradient");
            x.iter_mut().zip(g).for_each(|(v, g)| *v -= 2.0 * g);
        }
        let last = crate::compute::scalar(&loss_of(&x).0);
        assert!(first > 1e-5, "{first}");
        assert!(last < first / 20.0, "{first} → {last}");
    }
}
