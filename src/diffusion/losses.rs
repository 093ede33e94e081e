//! The weakly supervised losses of paper §3.2, each behind its own weight so the ablation can be measured:
//! - **L_h, the spring loss** (Eq. 10): adjacent limb handles (chest → upper arm → forearm → hand, hips →
//!   thigh → shin → foot) are springs whose rest length is the distance of their rest centres. A frame pays
//!   `e^{−(d⁰ + σ)} (dⁿ − d⁰)²` for stretching one and `(dⁿ − dⁿ⁻¹)²` for changing its length between
//!   frames. Handle centres are `h_k + τ_k` in the root frame, so the loss is a function of x̂₀ alone.
//! - **L_a, the adversarial loss** (Eq. 11): a small discriminator, conditioned on the shape feature f_φ,
//!   tells the root-frame motion of sampled arm vertices driven by the data's handle motion from the same
//!   vertices driven by x̂₀; the denoiser is trained to fool it (non-saturating form).
//!
//! Both drive only the body a window was cut from (its rig is in the cache), on the host the constant parts
//! are built once per batch: rest offsets and spring coefficients, and for L_a one matrix `A` per window
//! (`S × 4K`: the sampled vertices' weights times their offsets from each handle's centre) so that driving
//! is one batched matmul with the per-frame handle matrices.

use burn::nn::conv::{Conv1d, Conv1dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig1d};
use burn::prelude::*;
use burn::tensor::activation::{gelu, log_sigmoid};
use glam::Vec3;

use super::schedule::Normal;
use crate::data::cache::BodyRig;

/// Adjacent limb handles (canonical slots, `rig::semantics::SLOT_NAMES`).
pub const LIMB_PAIRS: [(usize, usize); 12] = [
    (2, 5),
    (5, 6),
    (6, 7),
    (2, 8),
    (8, 9),
    (9, 10),
    (0, 11),
    (11, 12),
    (12, 13),
    (0, 14),
    (14, 15),
    (15, 16),
];

/// The slots whose vertices L_a samples (both arms).
const ARM_SLOTS: std::ops::RangeInclusive<usize> = 5..=10;

/// σ of the adaptive spring coefficient `e^{−(d⁰ + σ)}` (positions are in body heights).
const SPRING_SIGMA: f32 = 0.0;

/// Weights of the extra losses; zero turns one off (and costs nothing).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LossWeights {
    /// ν_h of L_h (the paper: 0.001).
    #[serde(default)]
    pub spring: f32,
    /// ν_a of L_a (the paper: 0.1).
    #[serde(default)]
    pub adversarial: f32,
    /// ν_j of L_j, the joint loss (`joint_loss`; not in the paper). Left out of a run's options while
    /// off, so checkpoints written before it read and write back the same.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub joint: f32,
    /// ν_f of L_f, the foot loss (`foot_loss`; not in the paper), left out while off as ν_j is.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub feet: f32,
}

fn is_zero(x: &f32) -> bool {
    *x == 0.0
}

/// What the losses need of one body, prepared once.
pub struct BodyLossData {
    /// Rest centres of the handles.
    handles: Vec<Vec3>,
    /// The limb pairs this body has (both handles dominate some vertex).
    present: [bool; LIMB_PAIRS.len()],
    /// Vertices L_a samples from: the arms', or every vertex for a body without arms.
    candidates: Vec<usize>,
    rest: Vec<Vec3>,
    weights: Vec<f32>,
    /// The joints of the sampler's joint tree, for L_j.
    pub(super) joints: Vec<super::joint_loss::TreeJoint>,
    /// The soles L_f follows, where the body stands on two feet or more.
    pub(super) feet: Option<crate::motion::feet::Feet>,
}

impl BodyLossData {
    /// Rest centre of handle `h` (the origin past the rig's handles).
    pub(super) fn handle(&self, h: usize) -> Vec3 {
        self.handles.get(h).copied().unwrap_or(Vec3::ZERO)
    }

    /// Vertex `v`'s row of a blend matrix over `k` handles (`blend`): per handle `[w (v − h), w]`.
    pub(super) fn row_of(&self, v: usize, k: usize, row: &mut [f32]) {
        let p = self.rest[v];
        for h in 0..k.min(self.handles.len()) {
            let w = self.weights[v * self.handles.len() + h];
            let o = (p - self.handles[h]) * w;
            row[4 * h..4 * h + 4].copy_from_slice(&[o.x, o.y, o.z, w]);
        }
    }

    pub fn new(body: &BodyRig) -> Self {
        let k = body.rig.handle_count();
        let mut dominant = vec![false; k];
        let mut arms = Vec::new();
        for v in 0..body.rig.vertex_count() {
            let row = body.rig.row(v);
            let (best, w) = row
                .iter()
                .enumerate()
                .fold((0, f32::MIN), |a, (h, &w)| if w > a.1 { (h, w) } else { a });
            if w > 0.0 {
                dominant[best] = true;
            }
            if ARM_SLOTS.contains(&best) {
                arms.push(v);
            }
        }
        let present = LIMB_PAIRS.map(|(i, j)| {
            dominant.get(i).copied().unwrap_or(false) && dominant.get(j).copied().unwrap_or(false)
        });
        let candidates = if arms.len() >= 16 {
            arms
        } else {
            (0..body.rest.len()).collect()
        };
        Self {
            handles: body.rig.handles.clone(),
            present,
            candidates,
            rest: body.rest.clone(),
            weights: body.rig.weights.clone(),
            joints: super::joint_loss::tree_joints(body),
            feet: crate::motion::feet::Feet::new(&body.rest, &body.rig),
        }
    }
}

/// The feature statistics as broadcastable tensors, and K.
pub struct Stats {
    mean: Tensor<3>,
    std: Tensor<3>,
    handles: usize,
}

impl Stats {
    pub fn new(mean: &[f32], std: &[f32], handles: usize, device: &Device) -> Self {
        let f = mean.len();
        let t = |v: &[f32]| Tensor::<3>::from_data(TensorData::new(v.to_vec(), [1, 1, f]), device);
        Self {
            mean: t(mean),
            std: t(std),
            handles,
        }
    }

    pub(super) fn handles(&self) -> usize {
        self.handles
    }

    /// `[B, N, F]` in the data's units.
    pub(super) fn raw(&self, x0: Tensor<3>) -> Tensor<3> {
        x0 * self.std.clone() + self.mean.clone()
    }
}

/// Handle centres `h_k + τ_k` (root frame) `[B, N, K, 3]` from raw features and rest centres `[B, 1, K, 3]`.
fn centres(raw: Tensor<3>, rest: Tensor<4>, k: usize) -> Tensor<4> {
    let [b, n, _] = raw.dims();
    raw.narrow(2, 0, 3 * k).reshape([b, n, k, 3]) + rest
}

/// Rest centres of the batch's bodies, `[B, 1, K, 3]`.
fn rest_centres(bodies: &[&BodyLossData], k: usize, device: &Device) -> Tensor<4> {
    let mut v = Vec::with_capacity(bodies.len() * k * 3);
    for b in bodies {
        for h in 0..k {
            v.extend(b.handles.get(h).copied().unwrap_or(Vec3::ZERO).to_array());
        }
    }
    Tensor::from_data(TensorData::new(v, [bodies.len(), 1, k, 3]), device)
}

/// L_h of x̂₀ `[B, N, F]` (normalised) with `mask` `[B, N]` (1 on real frames): the mean over present
/// springs and frames of Eq. 10's two terms.
pub fn spring_loss(
    x0: Tensor<3>,
    mask: Tensor<2>,
    bodies: &[&BodyLossData],
    stats: &Stats,
) -> Tensor<1> {
    let device = x0.device();
    let [b, n, _] = x0.dims();
    let k = stats.handles;
    let p = LIMB_PAIRS.len();
    let c = centres(stats.raw(x0), rest_centres(bodies, k, &device), k);
    let idx = |f: fn(&(usize, usize)) -> usize| {
        let v: Vec<i64> = LIMB_PAIRS.iter().map(|q| f(q).min(k - 1) as i64).collect();
        Tensor::<1, Int>::from_data(TensorData::new(v, [p]), &device)
    };
    let d = (c.clone().select(2, idx(|q| q.0)) - c.select(2, idx(|q| q.1)))
        .powi_scalar(2)
        .sum_dim(3)
        .add_scalar(1e-10)
        .sqrt()
        .reshape([b, n, p]);
    let (mut rest_len, mut coef) = (Vec::with_capacity(b * p), Vec::with_capacity(b * p));
    for body in bodies {
        for (q, &(i, j)) in LIMB_PAIRS.iter().enumerate() {
            let get = |h: usize| body.handles.get(h).copied().unwrap_or(Vec3::ZERO);
            let d0 = get(i).distance(get(j));
            rest_len.push(d0);
            coef.push(if body.present[q] {
                (-(d0 + SPRING_SIGMA)).exp()
            } else {
                0.0
            });
        }
    }
    let present: Vec<f32> = coef.iter().map(|&c| f32::from(c > 0.0)).collect();
    let t3 = |v: Vec<f32>| Tensor::<3>::from_data(TensorData::new(v, [b, 1, p]), &device);
    let (d0, coef, present) = (t3(rest_len), t3(coef), t3(present));
    let m = mask.reshape([b, n, 1]);
    let stretch = (d.clone() - d0).powi_scalar(2) * coef * m.clone();
    let change = (d.clone().narrow(1, 1, n - 1) - d.narrow(1, 0, n - 1)).powi_scalar(2)
        * present.clone()
        * m.clone().narrow(1, 1, n - 1)
        * m.clone().narrow(1, 0, n - 1);
    let count = (m * present).sum().add_scalar(1e-6);
    (stretch.sum() + change.sum()) / count
}

/// Vertices sampled for L_a in one batch: per window, `A` (`S × 4K`) and the rest positions (`S × 3`).
pub struct DrivenSample {
    a: Tensor<3>,
    rest: Tensor<4>,
    /// The vertex of each `(window, j)`, window-major.
    pub vertices: Vec<usize>,
}

/// Samples `s` of each body's candidate vertices (with replacement, so small bodies work too).
pub fn sample_vertices(
    bodies: &[&BodyLossData],
    k: usize,
    s: usize,
    rng: &mut Normal,
    device: &Device,
) -> DrivenSample {
    let b = bodies.len();
    let mut a = vec![0.0f32; b * s * 4 * k];
    let mut rest = Vec::with_capacity(b * s * 3);
    let mut vertices = Vec::with_capacity(b * s);
    for (i, body) in bodies.iter().enumerate() {
        for j in 0..s {
            let pick = (rng.uniform() * body.candidates.len() as f64) as usize;
            let v = body.candidates[pick.min(body.candidates.len() - 1)];
            vertices.push(v);
            rest.extend(body.rest[v].to_array());
            body.row_of(v, k, &mut a[(i * s + j) * 4 * k..(i * s + j + 1) * 4 * k]);
        }
    }
    DrivenSample {
        a: Tensor::from_data(TensorData::new(a, [b, s, 4 * k]), device),
        rest: Tensor::from_data(TensorData::new(rest, [b, 1, s, 3]), device),
        vertices,
    }
}

/// Unit-length rows of `[…, 3]`.
fn unit(t: Tensor<4>) -> Tensor<4> {
    let len = t.clone().powi_scalar(2).sum_dim(3).add_scalar(1e-12).sqrt();
    t / len
}

/// The rotation matrices' columns of 6D rotations `[…, 6]` (Gram–Schmidt, as
/// `motion::rotation::mat3_from_rot6`): `R x = x.x b1 + x.y b2 + x.z b3`.
pub(super) fn columns(r6: Tensor<4>) -> [Tensor<4>; 3] {
    let b1 = unit(r6.clone().narrow(3, 0, 3));
    let a2 = r6.narrow(3, 3, 3);
    let b2 = unit(a2.clone() - b1.clone() * (b1.clone() * a2).sum_dim(3));
    let comp = |t: &Tensor<4>, i: usize| t.clone().narrow(3, i, 1);
    let b3 = Tensor::cat(
        vec![
            comp(&b1, 1) * comp(&b2, 2) - comp(&b1, 2) * comp(&b2, 1),
            comp(&b1, 2) * comp(&b2, 0) - comp(&b1, 0) * comp(&b2, 2),
            comp(&b1, 0) * comp(&b2, 1) - comp(&b1, 1) * comp(&b2, 0),
        ],
        3,
    );
    [b1, b2, b3]
}

/// The sampled vertices driven by x̂₀ (normalised `[B, N, F]`) in the root frame: `[B, N, S, 3]`,
/// `v' = Σ_k w_k (R_k (v − h_k) + h_k + τ_k)` (the 6D rotations through Gram–Schmidt, as
/// `motion::rotation::mat3_from_rot6`).
pub fn drive_sample(
    x0: Tensor<3>,
    sample: &DrivenSample,
    bodies: &[&BodyLossData],
    stats: &Stats,
) -> Tensor<4> {
    blend(x0, sample.a.clone(), bodies, stats)
}

/// `A · M` for per-window rows `a` `[B, S, 4K]` (per handle `[w (v − h_k), w]`): each row's blend of the
/// handle transforms of x̂₀, `[B, N, S, 3]`. Linear in the rows, so a difference of two rows drives to
/// the difference of their points (the joint loss's gaps).
pub(super) fn blend(
    x0: Tensor<3>,
    a: Tensor<3>,
    bodies: &[&BodyLossData],
    stats: &Stats,
) -> Tensor<4> {
    let device = x0.device();
    let [b, n, _] = x0.dims();
    let k = stats.handles;
    let raw = stats.raw(x0);
    let c = centres(raw.clone(), rest_centres(bodies, k, &device), k);
    let [b1, b2, b3] = columns(raw.narrow(2, 3 * k, 6 * k).reshape([b, n, k, 6]));
    // Per handle the rows [b1; b2; b3; centre]: `A · M` is the blend above.
    let m = Tensor::cat(
        vec![
            b1.unsqueeze_dim::<5>(3),
            b2.unsqueeze_dim::<5>(3),
            b3.unsqueeze_dim::<5>(3),
            c.unsqueeze_dim::<5>(3),
        ],
        3,
    )
    .reshape([b, n, 4 * k, 3])
    .swap_dims(1, 2)
    .reshape([b, 4 * k, n * 3]);
    let s = a.dims()[1];
    a.matmul(m).reshape([b, s, n, 3]).swap_dims(1, 2)
}

const INPUT_SCALE: f32 = 5.0;

#[derive(Config, Debug)]
pub struct DiscriminatorConfig {
    #[config(default = 32)]
    pub hidden: usize,
    #[config(default = 256)]
    pub shape_dim: usize,
}

impl DiscriminatorConfig {
    pub fn init(&self, device: &Device) -> Discriminator {
        let h = self.hidden;
        Discriminator {
            point_in: LinearConfig::new(3, h).init(device),
            point_rest: LinearConfig::new(3, h).init(device),
            point_out: LinearConfig::new(h, h).init(device),
            time: Conv1dConfig::new(h, h, 5)
                .with_padding(PaddingConfig1d::Explicit(2, 2))
                .init(device),
            shape_in: LinearConfig::new(self.shape_dim, h).init(device),
            out_1: LinearConfig::new(2 * h, h).init(device),
            out_2: LinearConfig::new(h, 1).init(device),
        }
    }
}

/// Vertex trajectories → "driven by a skeleton" logit: a point network per frame (max over the sampled
/// vertices, positions relative to their centroid, with their rest positions), a temporal convolution,
/// the mean over real frames, and the shape feature.
#[derive(Module, Debug)]
pub struct Discriminator {
    point_in: Linear,
    point_rest: Linear,
    point_out: Linear,
    time: Conv1d,
    shape_in: Linear,
    out_1: Linear,
    out_2: Linear,
}

impl Discriminator {
    /// `driven` `[B, N, S, 3]`, `mask` `[B, N]`, `shape` `[B, shape_dim]` → logits `[B]`.
    pub fn forward(
        &self,
        driven: Tensor<4>,
        sample: &DrivenSample,
        mask: Tensor<2>,
        shape: Tensor<2>,
    ) -> Tensor<1> {
        let [b, n, _, _] = driven.dims();
        // Offsets from the centroid are tenths of the body height: scaled to about unit size.
        let centred = (driven.clone() - driven.mean_dim(2)) * INPUT_SCALE;
        let rest = (sample.rest.clone() - sample.rest.clone().mean_dim(2)) * INPUT_SCALE;
        let h = gelu(self.point_in.forward(centred) + self.point_rest.forward(rest));
        let h = self.point_out.forward(h).max_dim(2);
        let width = h.dims()[3];
        let h = gelu(self.time.forward(h.reshape([b, n, width]).swap_dims(1, 2)));
        let m = mask.reshape([b, 1, n]);
        let pooled = (h * m.clone()).sum_dim(2) / m.sum_dim(2).add_scalar(1e-6);
        let s = gelu(self.shape_in.forward(shape));
        let z = Tensor::cat(vec![pooled.reshape([b, width]), s], 1);
        self.out_2.forward(gelu(self.out_1.forward(z))).reshape([b])
    }
}

/// The discriminator's loss: `−log D(real) − log(1 − D(fake))`, batch mean.
pub fn discriminator_loss(real: Tensor<1>, fake: Tensor<1>) -> Tensor<1> {
    (log_sigmoid(real).neg() - log_sigmoid(fake.neg())).mean()
}

/// The denoiser's side (non-saturating): `−log D(fake)`, batch mean.
pub fn generator_loss(fake: Tensor<1>) -> Tensor<1> {
    log_sigmoid(fake).neg().mean()
}

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::motion::rotation::rot6_from_mat3;
    use crate::motion::{HandleFrame, HandleRig, drive};
    use burn::optim::{AdamConfig, GradientsParams};
    use glam::{Mat3, Quat};

    pub(in crate::diffusion) const K: usize = 17;
    pub(in crate::diffusion) const F: usize = 9 * K + 9;

    /// A column of points along Y with 17 handles in bands (slot 0 at the top).
    pub(in crate::diffusion) fn body() -> BodyRig {
        let rest: Vec<Vec3> = (0..60)
            .map(|i| {
                Vec3::new(
                    (i % 3) as f32 * 0.05,
                    i as f32 / 60.0,
                    (i % 2) as f32 * 0.03,
                )
            })
            .collect();
        let rig = HandleRig::banded(&rest, K, 6.0);
        BodyRig {
            rest,
            triangles: Vec::new(),
            rig,
        }
    }

    /// Flat raw features of frames (root at rest).
    pub(in crate::diffusion) fn features(frames: &[HandleFrame]) -> Vec<f32> {
        let mut x = Vec::new();
        for fr in frames {
            fr.local_translation
                .iter()
                .for_each(|t| x.extend(t.to_array()));
            fr.local_rotation
                .iter()
                .for_each(|r| x.extend(rot6_from_mat3(*r)));
            x.extend([0.0; 3]);
            x.extend(rot6_from_mat3(Mat3::IDENTITY));
        }
        x
    }

    fn identity_stats(device: &Device) -> Stats {
        Stats::new(&[0.0; F], &[1.0; F], K, device)
    }

    fn tensor(x: Vec<f32>, b: usize, device: &Device) -> Tensor<3> {
        let n = x.len() / (b * F);
        Tensor::from_data(TensorData::new(x, [b, n, F]), device)
    }

    fn value(t: Tensor<1>) -> f32 {
        crate::compute::scalar(&t)
    }

    #[test]
    fn springs_cost_nothing_at_rest_and_pay_for_stretching_and_changing() {
        let device = Device::flex();
        let data = BodyLossData::new(&body());
        assert!(
            data.present.iter().all(|&p| p),
            "every slot dominates a band"
        );
        let stats = identity_stats(&device);
        let rest = vec![HandleFrame::rest(K); 4];
        let mask = Tensor::<2>::ones([1, 4], &device);
        let at_rest = spring_loss(
            tensor(features(&rest), 1, &device),
            mask.clone(),
            &[&data],
            &stats,
        );
        assert!(value(at_rest) < 1e-8);
        // The left forearm pulled 0.1 away in every frame: two springs stretched, no change over time.
        let mut pulled = rest.clone();
        pulled
            .iter_mut()
            .for_each(|f| f.local_translation[6].x = 0.1);
        let stretched = value(spring_loss(
            tensor(features(&pulled), 1, &device),
            mask.clone(),
            &[&data],
            &stats,
        ));
        assert!(stretched > 1e-4, "{stretched}");
        // Pulled in one frame only: the change terms add to the stretch of that frame.
        let mut once = rest.clone();
        once[1].local_translation[6].x = 0.1;
        let changed = value(spring_loss(
            tensor(features(&once), 1, &device),
            mask,
            &[&data],
            &stats,
        ));
        assert!(changed > stretched / 4.0 * 1.5, "{changed} vs {stretched}");
        // Padding frames are free.
        let only_first = Tensor::<2>::from_data(
            TensorData::new(vec![1.0f32, 0.0, 0.0, 0.0], [1, 4]),
            &device,
        );
        let padded = value(spring_loss(
            tensor(features(&once), 1, &device),
            only_first,
            &[&data],
            &stats,
        ));
        assert!(padded < 1e-8, "{padded}");
    }

    #[test]
    fn driving_in_tensors_matches_the_reference_blend() {
        let device = Device::flex();
        let b = body();
        let data = BodyLossData::new(&b);
        let frames: Vec<HandleFrame> = (0..3)
            .map(|n| {
                let mut f = HandleFrame::rest(K);
                for h in 0..K {
                    let a = 0.3 * (h as f32 + 1.0) * (n as f32 + 1.0);
                    f.local_rotation[h] = Mat3::from_quat(Quat::from_euler(
                        glam::EulerRot::XYZ,
                        a.sin(),
                        0.5 * a.cos(),
                        0.2 * a,
                    ));
                    f.local_translation[h] = Vec3::new(0.01 * h as f32, -0.02 * n as f32, 0.03);
                }
                f
            })
            .collect();
        let mut rng = Normal::new(3);
        let sample = sample_vertices(&[&data], K, 20, &mut rng, &device);
        let driven = drive_sample(
            tensor(features(&frames), 1, &device),
            &sample,
            &[&data],
            &identity_stats(&device),
        );
        let got = driven.into_data().try_to_vec::<f32>().unwrap();
        let mut worst = 0.0f32;
        for (n, f) in frames.iter().enumerate() {
            let want = drive(&b.rest, &b.rig, f);
            for (j, &v) in sample.vertices.iter().enumerate() {
                let g = Vec3::from_slice(&got[(n * 20 + j) * 3..(n * 20 + j) * 3 + 3]);
                worst = worst.max(g.distance(want[v]));
            }
        }
        assert!(worst < 1e-4, "largest difference {worst}");
    }

    #[test]
    fn the_discriminator_learns_to_tell_rigid_motion_from_torn_motion() {
        let device = Device::flex().autodiff();
        let data = BodyLossData::new(&body());
        let stats = identity_stats(&device);
        let mut net = DiscriminatorConfig::new().with_shape_dim(4).init(&device);
        let mut optim = AdamConfig::new().init();
        let mut rng = Normal::new(1);
        let n = 8;
        let mut first = None;
        let mut last = 0.0;
        for step in 0..120 {
            // Real: the whole body turns rigidly. Fake: every handle turns its own way.
            let (mut real, mut fake) = (Vec::new(), Vec::new());
            for _ in 0..4 {
                let (mut r, mut f) = (Vec::new(), Vec::new());
                for _ in 0..n {
                    let q = Quat::from_rotation_z(rng.sample() * 0.5);
                    let mut rigid = HandleFrame::rest(K);
                    let mut torn = HandleFrame::rest(K);
                    for h in 0..K {
                        let c = data.handles[h];
                        rigid.local_rotation[h] = Mat3::from_quat(q);
                        rigid.local_translation[h] = q * c - c;
                        torn.local_rotation[h] =
                            Mat3::from_quat(Quat::from_rotation_z(rng.sample() * 0.5));
                    }
                    r.push(rigid);
                    f.push(torn);
                }
                real.extend(features(&r));
                fake.extend(features(&f));
            }
            let bodies = [&data, &data, &data, &data];
            let sample = sample_vertices(&bodies, K, 16, &mut rng, &device);
            let mask = Tensor::<2>::ones([4, n], &device);
            let shape = Tensor::<2>::zeros([4, 4], &device);
            let dr = drive_sample(tensor(real, 4, &device), &sample, &bodies, &stats);
            let df = drive_sample(tensor(fake, 4, &device), &sample, &bodies, &stats);
            let loss = discriminator_loss(
                net.forward(dr, &sample, mask.clone(), shape.clone()),
                net.forward(df, &sample, mask, shape),
            );
            let v = value(loss.clone());
            first.get_or_insert(v);
            last = if step >= 110 { last + v / 10.0 } else { 0.0 };
            let grads = GradientsParams::from_grads(loss.backward(), &net);
            net = optim.step(2e-3, net, grads);
        }
        let first = first.unwrap();
        assert!(
            (first - 2.0f32.ln() * 2.0).abs() < 0.3,
            "starts near chance: {first}"
        );
        assert!(last < 0.5, "separates them: {first} → {last}");
    }
}
