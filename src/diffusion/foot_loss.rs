//! **L_f, the foot loss** (not in the paper; after MDM's foot-contact and velocity terms): the soles
//! of x̂₀ move against the body as the data's do. Per window, up to [`SOLE_POINTS`] sole vertices of the
//! body's feet (`motion::feet`) are driven by x̂₀ and by the data in the root's frame; a frame pays the
//! squared difference of their velocities, and pays it again where the data's sole stands on the
//! ground (within 3 % of the height of it, slower than 0.5 heights/s in the world): there a foot
//! must move back under the body as fast as the body goes forward. Each window pays in proportion to
//! its noise level's ᾱ_t (the signal's share): at high noise x̂₀ can only be an average over the
//! gait's phases.
//!
//! In the root's frame, because in the world the root's path dominates: it is stored as positions
//! (σ 1.35 heights along the walk), so an error L_m hardly sees, independent from frame to frame,
//! is metres a second of velocity — the shipped denoiser's world-space L_f was about 17 h²/s², 50×
//! its L_m, nearly all of it the path's shake. Where the body goes is L_m's (and the planted feet's)
//! business; which foot stands is this loss's.
//!
//! Why: the shipped denoiser's walks shuffle — both feet move forward together, on its own training
//! bodies as on unseen ones (stepping 0.38 against the real walks' 0.98, `tapmo eval --prompts-only`,
//! whatever the guidance, steps or closing). L_m weighs every feature alike, and which foot stands is
//! decided by a few of its 279.

use burn::prelude::*;

use super::losses::{BodyLossData, Stats, blend, columns};

/// Sole vertices followed per window, spread evenly over up to four feet.
pub const SOLE_POINTS: usize = 16;
const MAX_FEET: usize = 4;
/// A data sole this close to the ground (share of the height) and…
const CONTACT_HEIGHT: f32 = 0.03;
/// …slower than this along it (heights/s) stands.
const CONTACT_SPEED: f32 = 0.5;

/// L_f of x̂₀ against the data `x0` (both normalised `[B, N, F]`) with `mask` `[B, N]` (1 on real
/// frames) at `fps`, each window's part times its `signal` (ᾱ_t): in squared heights per second.
/// Zero for a batch without feet.
pub fn foot_loss(
    x0_hat: Tensor<3>,
    x0: Tensor<3>,
    mask: Tensor<2>,
    signal: &[f32],
    bodies: &[&BodyLossData],
    stats: &Stats,
    fps: f32,
) -> Tensor<1> {
    let device = x0.device();
    let [b, n, _] = x0.dims();
    let (k, s) = (stats.handles(), SOLE_POINTS);
    if n < 2 {
        return Tensor::zeros([1], &device);
    }
    // Per window the rows `[w (v − h_k), w]` of its sole points (as `losses::sample_vertices`), which
    // of them are real, the body's ground, root centre and 1 / height.
    let mut a = vec![0.0f32; b * s * 4 * k];
    let mut used = vec![0.0f32; b * s];
    let (mut ground, mut inv_height, mut root) =
        (vec![0.0f32; b], vec![1.0f32; b], vec![0.0; b * 3]);
    for (i, body) in bodies.iter().enumerate() {
        let Some(feet) = body.feet.as_ref() else {
            continue;
        };
        let soles = &feet.soles()[..feet.soles().len().min(MAX_FEET)];
        let (g, h) = feet.ground_and_height();
        (ground[i], inv_height[i]) = (g, 1.0 / h.max(1e-6));
        root[3 * i..3 * i + 3].copy_from_slice(&body.handle(0).to_array());
        let per = s / soles.len().max(1);
        let mut j = 0;
        for sole in soles {
            for q in 0..per.min(sole.len()) {
                let v = sole[q * sole.len() / per] as usize;
                let row = &mut a[(i * s + j) * 4 * k..(i * s + j + 1) * 4 * k];
                body.row_of(v, k, row);
                used[i * s + j] = 1.0;
                j += 1;
            }
        }
    }
    let a = Tensor::<3>::from_data(TensorData::new(a, [b, s, 4 * k]), &device);
    let root = Tensor::<4>::from_data(TensorData::new(root, [b, 1, 1, 3]), &device);
    let scale = Tensor::<4>::from_data(TensorData::new(inv_height, [b, 1, 1, 1]), &device);
    let local = |x: Tensor<3>| blend(x, a.clone(), bodies, stats) * scale.clone();
    let world = |x: Tensor<3>| -> Tensor<4> {
        let raw = stats.raw(x.clone());
        let local = blend(x, a.clone(), bodies, stats);
        let t = raw.clone().narrow(2, 9 * k, 3).reshape([b, n, 1, 3]);
        let [g1, g2, g3] = columns(raw.narrow(2, 9 * k + 3, 6).reshape([b, n, 1, 6]));
        let d = local - root.clone();
        g1 * d.clone().narrow(3, 0, 1)
            + g2 * d.clone().narrow(3, 1, 1)
            + g3 * d.narrow(3, 2, 1)
            + root.clone()
            + t
    };
    let velocity = |p: Tensor<4>| (p.clone().narrow(1, 1, n - 1) - p.narrow(1, 0, n - 1)) * fps;
    let (v_hat, v) = (velocity(local(x0_hat)), velocity(local(x0.clone())));
    // Where the data's soles stand: in the world.
    let p = world(x0) * scale.clone();
    let v_world = velocity(p.clone());
    // Weights `[B, N − 1, S]`: both frames real, the point real.
    let used = Tensor::<3>::from_data(TensorData::new(used, [b, 1, s]), &device);
    let pair = (mask.clone().narrow(1, 1, n - 1) * mask.narrow(1, 0, n - 1)).reshape([b, n - 1, 1]);
    let w = pair * used;
    let along = |v: Tensor<4>| {
        (v.clone().narrow(3, 0, 1).powi_scalar(2) + v.narrow(3, 2, 1).powi_scalar(2)).reshape([
            b,
            n - 1,
            s,
        ])
    };
    let ground = Tensor::<3>::from_data(TensorData::new(ground, [b, 1, 1]), &device)
        * scale.reshape([b, 1, 1]);
    let low = (p.narrow(1, 0, n - 1).narrow(3, 1, 1).reshape([b, n - 1, s]) - ground)
        .lower_elem(CONTACT_HEIGHT)
        .float();
    let slow = along(v_world)
        .lower_elem(CONTACT_SPEED * CONTACT_SPEED)
        .float();
    let stands = w.clone() * low * slow;
    let diff = (v_hat.clone() - v)
        .powi_scalar(2)
        .sum_dim(3)
        .reshape([b, n - 1, s]);
    let signal: Vec<f32> = (0..b)
        .map(|i| signal.get(i).copied().unwrap_or(1.0))
        .collect();
    let signal = Tensor::<3>::from_data(TensorData::new(signal, [b, 1, 1]), &device);
    let matched = (diff.clone() * w.clone() * signal.clone()).sum() / w.sum().add_scalar(1e-6);
    let standing = (diff * stands.clone() * signal).sum() / stands.sum().add_scalar(1e-6);
    matched + standing
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::data::cache::BodyRig;
    use glam::Vec3;

    /// `motion::feet`'s test body: a body (handle 0, its top at height 1) on two square feet.
    fn biped() -> BodyRig {
        let (rest, rig) = crate::motion::feet::tests::biped();
        BodyRig {
            rest,
            triangles: Vec::new(),
            rig,
        }
    }

    /// Raw features of `n` frames at rest with the root at `root(f)` and both feet moved by `feet(f)`.
    fn frames(
        n: usize,
        root: impl Fn(usize) -> Vec3,
        feet: impl Fn(usize) -> Vec3,
        device: &Device,
    ) -> Tensor<3> {
        let mut x = Vec::new();
        for f in 0..n {
            x.extend([0.0; 3]);
            x.extend(feet(f).to_array());
            x.extend(feet(f).to_array());
            for _ in 0..3 {
                x.extend([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
            }
            x.extend(root(f).to_array());
            x.extend([1.0, 0.0, 0.0, 0.0, 1.0, 0.0]);
        }
        Tensor::from_data(TensorData::new(x, [1, n, 36]), device)
    }

    #[test]
    fn soles_moving_as_the_data_cost_nothing_and_feet_sliding_under_a_standing_body_pay_twice() {
        let device = Device::flex();
        let body = BodyLossData::new(&biped());
        let stats = Stats::new(&[0.0; 36], &[1.0; 36], 3, &device);
        let mask = Tensor::<2>::ones([1, 12], &device);
        let still = |_| Vec3::ZERO;
        let stand = frames(12, still, still, &device);
        let loss = |x0_hat: &Tensor<3>, signal: f32| {
            let (g, s, m) = (x0_hat.clone(), stand.clone(), mask.clone());
            crate::compute::scalar(&foot_loss(g, s, m, &[signal], &[&body], &stats, 20.0))
        };
        assert!(loss(&stand, 1.0).abs() < 1e-6);
        // Both feet sliding at 0.5 heights/s where the data's stand: their velocities differ by 0.5
        // and the data's soles stand, 0.25 + 0.25.
        let slide = frames(
            12,
            still,
            |f| Vec3::new(0.0, 0.0, 0.025 * f as f32),
            &device,
        );
        assert!(
            (loss(&slide, 1.0) - 0.5).abs() < 1e-3,
            "{}",
            loss(&slide, 1.0)
        );
        // At a noise level that leaves 30 % of the signal, 30 % of it; nothing at pure noise.
        assert!((loss(&slide, 0.3) - 0.15).abs() < 1e-3 && loss(&slide, 0.0).abs() < 1e-6);
        // The whole body gliding with its feet: where it goes is not this loss's.
        let glide = frames(
            12,
            |f| Vec3::new(0.0, 0.0, 0.025 * f as f32),
            still,
            &device,
        );
        assert!(loss(&glide, 1.0).abs() < 1e-6);
    }
}
