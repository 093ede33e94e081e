//! Weakly supervised training of the handle predictor (paper §3.1 + semantic consistency).
//!
//! Losses per step (one character, `poses` random poses):
//! - `L_s` (weight 1): symmetric KL between the skinning rows of random vertex pairs; pairs in one
//!   ground-truth part are pulled together, pairs in different parts pushed past a margin.
//! - `L_p` (weight 1): the mesh posed by its own skeleton; each handle's rigid motion is fitted to the
//!   current weights in closed form (treated as constant, an EM-like step), the mesh is driven by Eq. 4
//!   without the global terms, and the squared distance to the skeleton-posed mesh is the loss, in units
//!   of (0.1 × height)².
//! - `L_r` (weight 0.5; the paper uses 0.1, our units differ): handle 0's centroid near the root joint
//!   (the hips where a bone is named so), same units.
//! - `L_sup` (weight 0.5, our addition; `StepLosses::semantic`): direct supervision by the ground-truth
//!   skin, cross-entropy of the weights against each vertex's skin summed per part, every part taken to
//!   one handle: a part whose joints name a canonical slot to that slot's handle (so handle k is the same
//!   part on every body), the root part to handle 0, and every other part (tails, props, clothes, limbs
//!   of unmapped skeletons) to the free handle that already holds most of it, so no part is left without
//!   a handle of its own.

use burn::optim::ModuleOptimizer;
use burn::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

use super::HandlePredictor;
use super::data::{Character, Rng};
use super::model::{HandleNet, HandleNetConfig};
use crate::error::{Error, Result};
use crate::motion::best_fit_rigid;
use crate::train_loop::{Progress, Schedule, Step, Trainer, checkpoint_dir, descend};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LossWeights {
    pub skinning: f32,
    pub pose: f32,
    pub root: f32,
    pub semantic: f32,
}

impl Default for LossWeights {
    fn default() -> Self {
        Self {
            skinning: 1.0,
            pose: 1.0,
            root: 0.5,
            semantic: 0.5,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainOptions {
    pub steps: usize,
    pub learning_rate: f64,
    pub seed: u64,
    pub poses_per_step: usize,
    pub pairs_per_step: usize,
    pub kl_margin: f32,
    pub checkpoint_every: usize,
    pub weights: LossWeights,
    /// Share of steps drawn from the real (non-procedural) characters when both kinds are given.
    #[serde(default = "default_real_fraction")]
    pub real_fraction: f32,
    /// Each step's input positions stretched per axis by up to this share and moved up or down by up
    /// to half of it (heights; the normals left as they are), the losses kept on the true ones: where a vertex sits in the box then says less
    /// about its part, so the network leans on the shape (0: off, as in runs before).
    #[serde(default)]
    pub position_jitter: f32,
}

fn default_real_fraction() -> f32 {
    0.35
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            steps: 6000,
            learning_rate: 1e-3,
            seed: 1,
            poses_per_step: 2,
            pairs_per_step: 2048,
            kl_margin: 2.0,
            checkpoint_every: 200,
            weights: LossWeights::default(),
            real_fraction: default_real_fraction(),
            position_jitter: 0.0,
        }
    }
}

/// The parts of one step's loss (weighted as they enter the total).
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct StepLosses {
    pub total: f32,
    pub skinning: f32,
    pub pose: f32,
    pub root: f32,
    pub semantic: f32,
}

impl std::ops::AddAssign for StepLosses {
    fn add_assign(&mut self, o: Self) {
        self.total += o.total;
        self.skinning += o.skinning;
        self.pose += o.pose;
        self.root += o.root;
        self.semantic += o.semantic;
    }
}

impl StepLosses {
    pub fn scaled(self, s: f32) -> Self {
        Self {
            total: self.total * s,
            skinning: self.skinning * s,
            pose: self.pose * s,
            root: self.root * s,
            semantic: self.semantic * s,
        }
    }
}

/// The loss of the network on one character (a scalar tensor that can be differentiated).
pub fn character_loss(
    net: &HandleNet,
    config: &HandleNetConfig,
    c: &Character,
    rng: &mut Rng,
    options: &TrainOptions,
    device: &Device,
) -> (Tensor<1>, StepLosses) {
    let g = &c.graph;
    let v = g.vertex_count();
    let k = config.handles;
    let f = config.input_features();
    let mut input = g.features(config.intrinsic);
    let j = options.position_jitter;
    if j > 0.0 {
        // Drawn apart from the step's own stream: the pairs and poses stay those of an unstretched run.
        let mut jr = Rng(rng.0 ^ 0xD1B5_4A32_D192_ED03);
        let scale: [f32; 3] = std::array::from_fn(|_| 1.0 + jr.range(-j, j));
        // Up and down only: left and right are the sign of x about the centred body's midline.
        let lift = jr.range(-j, j) * 0.5;
        for row in input.chunks_exact_mut(f) {
            for a in 0..3 {
                row[a] *= scale[a];
            }
            row[1] += lift;
        }
    }
    let feats = Tensor::<2>::from_data(TensorData::new(input, [v, f]), device);
    let tables = super::unit_tensors(g, &config.reach, device);
    let w = net.forward(feats, &tables, g.max_neighbors).weights;
    let lw = &options.weights;
    let eps = 1e-6;
    let log_w = w.clone().clamp_min(eps).log();

    // L_s over random pairs.
    let p = options.pairs_per_step;
    let (mut ia, mut ib, mut same) = (
        Vec::with_capacity(p),
        Vec::with_capacity(p),
        Vec::with_capacity(p),
    );
    for _ in 0..p {
        let a = rng.below(v);
        // Half the pairs are mesh neighbours, which are mostly in one part: both kinds of pair stay common.
        let b = if rng.f32() < 0.5 {
            g.neighbors[a * g.max_neighbors + 1 + rng.below(g.max_neighbors - 1)] as usize
        } else {
            rng.below(v)
        };
        ia.push(a as i64);
        ib.push(b as i64);
        same.push(if c.parts[a] == c.parts[b] {
            1.0f32
        } else {
            0.0
        });
    }
    let ia = Tensor::<1, Int>::from_data(TensorData::new(ia, [p]), device);
    let ib = Tensor::<1, Int>::from_data(TensorData::new(ib, [p]), device);
    let same = Tensor::<1>::from_data(TensorData::new(same, [p]), device);
    let (wa, wb) = (
        w.clone().select(0, ia.clone()),
        w.clone().select(0, ib.clone()),
    );
    let (la, lb) = (log_w.clone().select(0, ia), log_w.clone().select(0, ib));
    let kl = ((wa - wb) * (la - lb)).sum_dim(1).reshape([p]);
    let diff = same.clone().neg() + 1.0;
    let pull = (kl.clone() * same.clone()).sum() / (same.sum() + 1.0);
    let push = ((kl.neg() + options.kl_margin as f64).clamp_min(0.0) * diff.clone()).sum()
        / (diff.sum() + 1.0);
    let l_s = (pull + push) * lw.skinning as f64;

    // L_p: closed-form rigid fits to the current weights, blended.
    let w_host: Vec<f32> = w.clone().into_data().try_to_vec().unwrap_or_default();
    let handle_of_part = match_parts(c, &w_host, k);
    let mut l_p = Tensor::<1>::zeros([1], device);
    let rest = &g.positions;
    for _ in 0..options.poses_per_step {
        let posed = c.pose(&c.random_pose(rng));
        let mut t = vec![0.0f32; v * k * 3];
        for h in 0..k {
            let col: Vec<f32> = (0..v).map(|i| w_host[i * k + h]).collect();
            let r = best_fit_rigid(rest, &posed, &col, None);
            for i in 0..v {
                let q = r.apply(rest[i]);
                t[(i * k + h) * 3..(i * k + h) * 3 + 3].copy_from_slice(&q.to_array());
            }
        }
        let t = Tensor::<3>::from_data(TensorData::new(t, [v, k, 3]), device);
        let target: Vec<f32> = posed.iter().flat_map(|p| p.to_array()).collect();
        let target = Tensor::<2>::from_data(TensorData::new(target, [v, 3]), device);
        let pred = (w.clone().unsqueeze_dim::<3>(2) * t)
            .sum_dim(1)
            .reshape([v, 3]);
        let d = (pred - target).powi_scalar(2).sum_dim(1).mean() * 100.0;
        l_p = l_p + d;
    }
    let l_p = l_p / options.poses_per_step.max(1) as f64 * lw.pose as f64;

    // L_r: root handle centroid.
    let pos: Vec<f32> = rest.iter().flat_map(|p| p.to_array()).collect();
    let pos = Tensor::<2>::from_data(TensorData::new(pos, [v, 3]), device);
    let w0 = w.clone().narrow(1, 0, 1);
    let h0 = (w0.clone() * pos).sum_dim(0) / (w0.sum().reshape([1, 1]) + eps);
    let root = Tensor::<2>::from_data(TensorData::new(c.root.to_array().to_vec(), [1, 3]), device);
    let l_r = (h0 - root).powi_scalar(2).sum() * 100.0 * lw.root as f64;

    // L_sup: cross-entropy to the ground-truth skin, parts taken to their handles.
    let l_sem = if lw.semantic > 0.0 {
        let mut target = vec![0.0f32; v * k];
        for (i, acc) in c.part_weights.iter().enumerate() {
            for &(part, wt) in acc {
                target[i * k + handle_of_part[part as usize]] += wt;
            }
        }
        let target = Tensor::<2>::from_data(TensorData::new(target, [v, k]), device);
        (log_w * target).sum().neg() / (v.max(1) as f64) * lw.semantic as f64
    } else {
        Tensor::<1>::zeros([1], device)
    };
    let total = l_s.clone() + l_p.clone() + l_r.clone() + l_sem.clone();
    let parts = StepLosses {
        total: crate::compute::scalar(&total),
        skinning: crate::compute::scalar(&l_s),
        pose: crate::compute::scalar(&l_p),
        root: crate::compute::scalar(&l_r),
        semantic: crate::compute::scalar(&l_sem),
    };
    (total, parts)
}

/// The handle each ground-truth part is trained towards: the root part to handle 0, parts with a
/// canonical slot to that slot, the rest (heaviest first) to the unclaimed handle that holds most of
/// the part under the current weights `w` (`[V, K]`), past the slots on a mapped body.
pub fn match_parts(c: &Character, w: &[f32], k: usize) -> Vec<usize> {
    let parts = c.part_count;
    let mut mass = vec![0.0f32; parts * k];
    let mut size = vec![0.0f32; parts];
    if w.len() == c.part_weights.len() * k {
        for (i, acc) in c.part_weights.iter().enumerate() {
            for &(p, pw) in acc {
                size[p as usize] += pw;
                for h in 0..k {
                    mass[p as usize * k + h] += pw * w[i * k + h];
                }
            }
        }
    }
    let mut out = vec![usize::MAX; parts];
    let mut claimed = vec![false; k];
    claimed[0] = true;
    out[0] = 0;
    for p in 1..parts {
        if let Some(s) = c.part_slots[p].map(|s| s as usize).filter(|&s| s < k) {
            out[p] = s;
            claimed[s] = true;
        }
    }
    let first_free = if c.slots.is_some() {
        super::semantics::SLOT_NAMES.len().min(k)
    } else {
        1
    };
    let mut rest: Vec<usize> = (1..parts).filter(|&p| out[p] == usize::MAX).collect();
    rest.sort_by(|&a, &b| size[b].total_cmp(&size[a]));
    for p in rest {
        let pick = |lo: usize| {
            (lo..k)
                .filter(|&h| !claimed[h])
                .max_by(|&a, &b| mass[p * k + a].total_cmp(&mass[p * k + b]))
        };
        // When the handles run out, the part shares the one that holds most of it.
        let h = pick(first_free).or_else(|| pick(1)).unwrap_or_else(|| {
            (0..k)
                .max_by(|&a, &b| mass[p * k + a].total_cmp(&mass[p * k + b]))
                .unwrap_or(0)
        });
        out[p] = h;
        claimed[h] = true;
    }
    out
}

/// The trainer's part of a checkpoint.
#[derive(Serialize, Deserialize)]
struct CheckpointState {
    rng: u64,
    options: TrainOptions,
    /// For reading only (the network's own config sits beside its weights): checkpoints of older
    /// configs must still resume.
    #[serde(default)]
    config: serde_json::Value,
}

/// The handle predictor's part of the training loop.
struct HandleTrainer<'a> {
    predictor: HandlePredictor,
    rng: Rng,
    characters: &'a [Character],
    made: Vec<&'a Character>,
    real: Vec<&'a Character>,
    options: &'a TrainOptions,
    device: Device,
}

impl Trainer for HandleTrainer<'_> {
    type Losses = StepLosses;
    type Point = (usize, StepLosses);
    type State = CheckpointState;
    const TIMED: bool = false;
    const POINT_EVERY: Option<usize> = Some(50);

    fn step(&mut self, step: Step, optim: &mut ModuleOptimizer) -> Result<StepLosses> {
        let rng = &mut self.rng;
        let c = if !self.real.is_empty() && !self.made.is_empty() {
            if rng.f32() < self.options.real_fraction {
                self.real[rng.below(self.real.len())]
            } else {
                self.made[rng.below(self.made.len())]
            }
        } else {
            &self.characters[rng.below(self.characters.len())]
        };
        let p = &mut self.predictor;
        let (loss, parts) = character_loss(&p.net, &p.config, c, rng, self.options, &self.device);
        descend(&mut p.net, loss, optim, step.lr);
        Ok(parts)
    }

    fn point(&mut self, step: usize, window: &[StepLosses], _: f64) -> Result<Self::Point> {
        let mut sum = StepLosses::default();
        window.iter().for_each(|l| sum += *l);
        Ok((step, sum.scaled(1.0 / window.len() as f32)))
    }

    fn save(&mut self, path: &Path) -> Result<CheckpointState> {
        self.predictor.save(path)?;
        Ok(CheckpointState {
            rng: self.rng.0,
            options: self.options.clone(),
            config: serde_json::to_value(&self.predictor.config).unwrap_or_default(),
        })
    }

    fn load(&mut self, path: &Path, state: CheckpointState) -> Result<()> {
        self.predictor = HandlePredictor::load(path, &self.device)?;
        self.rng = Rng(state.rng);
        Ok(())
    }
}

/// Where a run's network starts (a resumed run starts from its checkpoint either way).
pub enum Start<'a> {
    /// A random network of this config.
    Fresh(HandleNetConfig),
    /// The weights of another run under this config: only what the weights do not hold may differ
    /// (the units' reach, the sharpening at prediction), and the config may add the intrinsic
    /// features, which the network starts by ignoring ([`HandleNet::with_more_inputs`]).
    Init {
        weights: &'a Path,
        config: HandleNetConfig,
    },
}

/// Trains (resuming from `<out>.ckpt/` when it exists) until `options.steps` or `deadline`, writing a
/// checkpoint every `checkpoint_every` steps and at the end; the history holds the mean losses of every
/// 50 steps.
pub fn train(
    characters: &[Character],
    start: Start<'_>,
    options: TrainOptions,
    out: &Path,
    deadline: Option<std::time::Instant>,
    device: &Device,
    progress: impl FnMut(Progress<'_, StepLosses, (usize, StepLosses)>),
) -> Result<TrainResult> {
    if characters.is_empty() {
        return Err(Error::invalid("train handles", "no training characters"));
    }
    let (made, real) = characters
        .iter()
        .partition(|c| c.pack == "procedural" || c.pack == "template");
    let most = super::intrinsic::INTRINSIC_FEATURES;
    if let Start::Fresh(c) | Start::Init { config: c, .. } = &start
        && c.intrinsic > most
    {
        return Err(Error::invalid(
            "train handles",
            format!(
                "intrinsic {}: expected at most {most} features",
                c.intrinsic
            ),
        ));
    }
    let device = device.clone().autodiff();
    let predictor = match start {
        Start::Init { weights, config } => {
            let mut p = HandlePredictor::load(weights, &device)?;
            let layers = |c: &HandleNetConfig| {
                (
                    c.handles,
                    c.widths.clone(),
                    c.head.clone(),
                    c.max_neighbors,
                    c.global_context,
                )
            };
            if layers(&p.config) != layers(&config) {
                return Err(Error::invalid(
                    weights.display().to_string(),
                    "--init: its network's layers differ from the run's (handles, widths, head, \
                     neighbours, global context)",
                ));
            }
            let extra = config
                .input_features()
                .checked_sub(p.config.input_features());
            let Some(extra) = extra else {
                return Err(Error::invalid(
                    weights.display().to_string(),
                    format!(
                        "--init: its network reads {} intrinsic features, the run's would read {}",
                        p.config.intrinsic, config.intrinsic
                    ),
                ));
            };
            p.net = p.net.with_more_inputs(extra);
            p.config = config;
            p
        }
        Start::Fresh(config) => HandlePredictor::new(config, &device),
    };
    let mut trainer = HandleTrainer {
        predictor,
        rng: Rng(options.seed),
        characters,
        made,
        real,
        options: &options,
        device,
    };
    let (steps, every) = (options.steps, options.checkpoint_every);
    let schedule = Schedule::new(steps, options.learning_rate, every);
    let ckpt = checkpoint_dir(out);
    let run = crate::train_loop::run(&mut trainer, &schedule, &ckpt, deadline, progress)?;
    trainer.predictor.save(out)?;
    Ok(TrainResult {
        predictor: HandlePredictor::load(out, &Device::flex())?,
        history: run.history,
        steps_done: run.step,
    })
}

pub struct TrainResult {
    /// The trained network, on the CPU device.
    pub predictor: HandlePredictor,
    /// Mean losses of every 50 steps, over all runs of this checkpoint.
    pub history: Vec<(usize, StepLosses)>,
    pub steps_done: usize,
}
