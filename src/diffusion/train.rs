//! Training the denoiser on the handle-motion cache: `L_m`, the masked MSE of x̂₀ in normalised feature
//! space, with text and shape dropped together 10 % of the time (classifier-free guidance), plus — each
//! behind its weight — the spring loss L_h and the adversarial loss L_a of `losses`, and the joint loss
//! L_j of `joint_loss`. Resumable from
//! `<out>.ckpt/` (the discriminator and its optimizer too); a validation loss at fixed noise levels is
//! recorded at every checkpoint. A run may start from other weights (`init`), for fine-tunes.

use burn::optim::{AdamConfig, ModuleOptimizer};
use burn::prelude::*;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::Path;

use super::losses::{self, BodyLossData, DiscriminatorConfig, LossWeights};
use super::model::{DenoiserConfig, DenoiserInput};
use super::schedule::{Normal, Schedule, TRAIN_STEPS};
use super::{DiffusionMeta, MotionDiffusion};
use super::{foot_loss, joint_loss};
use crate::data::cache::{Cache, Split};
use crate::error::{Error, Result};
use crate::text::{TextEncoder, TextFeatures};
use crate::train_loop::{
    self, Progress, Step, Trainer, Warmup, checkpoint_dir, descend, load_optimizer, save_optimizer,
};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainOptions {
    pub steps: usize,
    pub batch: usize,
    pub learning_rate: f64,
    /// Probability of dropping text and shape together.
    pub cond_drop: f32,
    pub checkpoint_every: usize,
    pub seed: u64,
    /// Weights of L_h, L_j and L_a (zero: off).
    #[serde(default)]
    pub losses: LossWeights,
    /// Start from these weights instead of a fresh network (a fine-tune); ignored when resuming.
    #[serde(default)]
    pub init: Option<std::path::PathBuf>,
    /// `init` may come from another cache (other statistics): a fine-tune onto a rebuilt cache.
    #[serde(default)]
    pub init_from_other_cache: bool,
    /// The windows' joints were closed before training ([`TrainData::close_joints`]); recorded, the
    /// caller does the closing.
    #[serde(default)]
    pub closed_targets: bool,
    /// Peak learning rate of L_a's discriminator: it must keep up with a denoiser that is already
    /// trained, so it does not follow the denoiser's (fine-tune) rate.
    #[serde(default = "default_discriminator_rate")]
    pub discriminator_learning_rate: f64,
}

fn default_discriminator_rate() -> f64 {
    1e-3
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            steps: 20_000,
            batch: 32,
            learning_rate: 2e-4,
            cond_drop: 0.1,
            checkpoint_every: 250,
            seed: 1,
            losses: LossWeights::default(),
            init: None,
            init_from_other_cache: false,
            closed_targets: false,
            discriminator_learning_rate: default_discriminator_rate(),
        }
    }
}

/// A window's normalised features `x0` back in the cache's units.
fn raw_motion(x0: &[f32], mean: &[f32], std: &[f32], cache: &Cache) -> crate::motion::HandleMotion {
    let f = mean.len().max(1);
    crate::motion::HandleMotion {
        handle_count: cache.index.handle_count,
        fps: cache.index.fps,
        data: (x0.iter().enumerate())
            .map(|(i, x)| x * std[i % f] + mean[i % f])
            .collect(),
    }
}

/// One training example in memory: normalised frames, captions (indices into the text table), shape.
pub(super) struct Example {
    pub(super) x0: Vec<f32>,
    pub(super) frames: usize,
    pub(super) captions: Vec<usize>,
    pub(super) shape: Vec<f32>,
    /// The body's id in the cache.
    pub(super) body: String,
}

pub struct TrainData {
    pub(super) train: Vec<Example>,
    pub(super) validation: Vec<Example>,
    text: Vec<TextFeatures>,
    text_dim: usize,
    max_tokens: usize,
    features: usize,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    /// The rigs of the windows' bodies, for L_h, L_j, L_f and L_a.
    bodies: HashMap<String, BodyLossData>,
    /// Frames per second of the windows, for L_f's velocities.
    fps: f32,
}

impl TrainData {
    /// Reads the training and validation items and encodes every caption once.
    pub fn load(
        cache: &Cache,
        encoder: &dyn TextEncoder,
        mut progress: impl FnMut(&str),
    ) -> Result<Self> {
        let ix = &cache.index;
        let shapes: HashMap<&str, &Vec<f32>> = ix
            .bodies
            .iter()
            .map(|b| (b.id.as_str(), &b.shape_feature))
            .collect();
        let mut table = crate::data::cache::CaptionTable::default();
        let f = ix.stride;
        let mut make = |split: Split| -> Result<Vec<Example>> {
            cache
                .items(split)
                .map(|it| {
                    let m = cache.motion(it);
                    let x0 = crate::compute::normalize(&m.data, &ix.mean, &ix.std);
                    let caps = table.ids(&it.captions);
                    let shape = shapes
                        .get(it.body.as_str())
                        .map(|s| (*s).clone())
                        .ok_or_else(|| {
                            Error::invalid(
                                "dataset cache",
                                format!("item {} names no known body", it.id),
                            )
                        })?;
                    Ok(Example {
                        x0,
                        frames: it.frames,
                        captions: caps,
                        shape,
                        body: it.body.clone(),
                    })
                })
                .collect()
        };
        let train = make(Split::Train)?;
        let validation = make(Split::Validation)?;
        if train.is_empty() {
            return Err(Error::invalid(
                "train diffusion",
                "the cache has no training items",
            ));
        }
        let mut bodies = HashMap::new();
        for e in train.iter().chain(&validation) {
            if !bodies.contains_key(&e.body) {
                let (_, rig) = cache.body(&e.body)?;
                bodies.insert(e.body.clone(), BodyLossData::new(&rig));
            }
        }
        let captions = table.captions;
        let mut text = Vec::with_capacity(captions.len());
        for (i, chunk) in captions.chunks(64).enumerate() {
            progress(&format!("encoding captions {}/{}", i * 64, captions.len()));
            let refs: Vec<&str> = chunk.iter().map(String::as_str).collect();
            text.extend(encoder.encode_batch(&refs)?);
        }
        Ok(Self {
            train,
            validation,
            text,
            text_dim: encoder.dim(),
            max_tokens: encoder.max_tokens(),
            features: f,
            mean: ix.mean.clone(),
            std: ix.std.clone(),
            bodies,
            fps: ix.fps,
        })
    }

    /// Every window normalised with `mean` and `std` instead of the cache's statistics (a fine-tune
    /// that starts where weights normalised so are).
    pub fn renormalise(&mut self, mean: &[f32], std: &[f32]) -> Result<()> {
        let f = self.mean.len();
        if mean.len() != f || std.len() != f || std.iter().any(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(Error::invalid(
                "feature statistics",
                format!(
                    "expected {f} means and {f} positive deviations, got {} and {}",
                    mean.len(),
                    std.len()
                ),
            ));
        }
        for e in self.train.iter_mut().chain(self.validation.iter_mut()) {
            for (i, x) in e.x0.iter_mut().enumerate() {
                let c = i % f;
                *x = (*x * self.std[c] + self.mean[c] - mean[c]) / std[c];
            }
        }
        self.mean = mean.to_vec();
        self.std = std.to_vec();
        Ok(())
    }

    pub fn train_len(&self) -> usize {
        self.train.len()
    }

    /// Training window `i` in the cache's units (not normalised), if there is one.
    pub fn train_motion(&self, i: usize, cache: &Cache) -> Option<crate::motion::HandleMotion> {
        let e = self.train.get(i)?;
        Some(raw_motion(&e.x0, &self.mean, &self.std, cache))
    }

    /// Every window's joints closed as the sampler closes them on its body's rig
    /// ([`BodyRig::sampler_closing`](crate::data::cache::BodyRig::sampler_closing)), so the network learns motions whose handles already meet: fitted freely, a
    /// raised arm is lifted partly by handles parting, and the sampler's closing takes that lift away
    /// (`docs/EVAL.md`, session 25). Returns how many windows changed.
    pub fn close_joints(
        &mut self,
        cache: &Cache,
        joints: &crate::motion::articulate::JointOptions,
    ) -> Result<usize> {
        let mut closings = HashMap::new();
        let mut changed = 0;
        for e in self.train.iter_mut().chain(self.validation.iter_mut()) {
            if !closings.contains_key(&e.body) {
                let (_, rig) = cache.body(&e.body)?;
                closings.insert(e.body.clone(), rig.sampler_closing(joints));
            }
            let art = &closings[&e.body];
            let motion = raw_motion(&e.x0, &self.mean, &self.std, cache);
            let closed = art.project(&motion, None);
            if closed.data != motion.data {
                changed += 1;
            }
            e.x0 = crate::compute::normalize(&closed.data, &self.mean, &self.std);
        }
        Ok(changed)
    }
}

/// A batch on the host.
pub(super) struct Batch {
    pub(super) x0: Vec<f32>,
    pub(super) mask: Vec<f32>,
    pub(super) token_pad: Vec<bool>,
    pub(super) text: Vec<f32>,
    pub(super) text_pad: Vec<bool>,
    pub(super) shape: Vec<f32>,
    pub(super) n: usize,
    pub(super) l: usize,
}

pub(super) fn make_batch(
    data: &TrainData,
    examples: &[&Example],
    captions: &[usize],
    dropped: &[bool],
    patch: usize,
) -> Batch {
    let b = examples.len();
    let f = data.features;
    let n = examples
        .iter()
        .map(|e| e.frames)
        .max()
        .unwrap_or(patch)
        .div_ceil(patch)
        * patch;
    let l = captions
        .iter()
        .map(|&c| data.text[c].len.min(data.max_tokens))
        .max()
        .unwrap_or(1)
        .max(1);
    let mut batch = Batch {
        x0: vec![0.0; b * n * f],
        mask: vec![0.0; b * n],
        token_pad: vec![true; b * (n / patch)],
        text: vec![0.0; b * l * data.text_dim],
        text_pad: vec![true; b * l],
        shape: vec![0.0; b * examples.first().map(|e| e.shape.len()).unwrap_or(0)],
        n,
        l,
    };
    let sd = batch.shape.len() / b.max(1);
    for (i, e) in examples.iter().enumerate() {
        batch.x0[i * n * f..i * n * f + e.frames * f].copy_from_slice(&e.x0);
        for fr in 0..e.frames {
            batch.mask[i * n + fr] = 1.0;
            batch.token_pad[i * (n / patch) + fr / patch] = false;
        }
        if !dropped[i] {
            let (tok, pad) = data.text[captions[i]].padded(l);
            batch.text[i * l * data.text_dim..(i + 1) * l * data.text_dim].copy_from_slice(&tok);
            batch.text_pad[i * l..(i + 1) * l].copy_from_slice(&pad);
            batch.shape[i * sd..(i + 1) * sd].copy_from_slice(&e.shape);
        }
    }
    batch
}

/// The denoiser's input for a batch noised to steps `t`.
pub(super) fn noisy_input(
    schedule: &Schedule,
    batch: &Batch,
    t: &[usize],
    noise: &[f32],
    patch: usize,
    device: &Device,
) -> DenoiserInput {
    let b = t.len();
    let (n, f, l) = (batch.n, batch.x0.len() / (b * batch.n), batch.l);
    let mut x_t = vec![0.0f32; batch.x0.len()];
    for i in 0..b {
        let r = i * n * f..(i + 1) * n * f;
        schedule.add_noise(t[i], &batch.x0[r.clone()], &noise[r.clone()], &mut x_t[r]);
    }
    let td = batch.text.len() / (b * l);
    let sd = batch.shape.len() / b;
    DenoiserInput {
        x_t: Tensor::from_data(TensorData::new(x_t, [b, n, f]), device),
        t: t.iter().map(|&t| t as f32).collect(),
        text: Tensor::from_data(TensorData::new(batch.text.clone(), [b, l, td]), device),
        text_pad: Tensor::from_data(TensorData::new(batch.text_pad.clone(), [b, l]), device),
        shape: Tensor::from_data(TensorData::new(batch.shape.clone(), [b, sd]), device),
        frame_pad: Tensor::from_data(
            TensorData::new(batch.token_pad.clone(), [b, n / patch]),
            device,
        ),
    }
}

/// Masked x₀ MSE of one batch at diffusion steps `t` with `noise`.
fn batch_loss(
    net: &super::Denoiser,
    schedule: &Schedule,
    batch: &Batch,
    t: &[usize],
    noise: &[f32],
    device: &Device,
) -> Tensor<1> {
    let out = net.forward(noisy_input(schedule, batch, t, noise, net.patch(), device));
    motion_loss(out.x0, batch, device)
}

/// L_m: the masked MSE of a batch's x̂₀.
fn motion_loss(x0_hat: Tensor<3>, batch: &Batch, device: &Device) -> Tensor<1> {
    let [b, n, f] = x0_hat.dims();
    let err = (x0_hat - batch_x0(batch, device))
        .powi_scalar(2)
        .sum_dim(2)
        .reshape([b, n])
        * batch_mask(batch, device);
    let frames: f32 = batch.mask.iter().sum();
    err.sum() / (frames.max(1.0) * f as f32)
}

fn batch_x0(batch: &Batch, device: &Device) -> Tensor<3> {
    let b = batch.mask.len() / batch.n;
    let f = batch.x0.len() / batch.mask.len();
    Tensor::from_data(TensorData::new(batch.x0.clone(), [b, batch.n, f]), device)
}

fn batch_mask(batch: &Batch, device: &Device) -> Tensor<2> {
    let b = batch.mask.len() / batch.n;
    Tensor::from_data(TensorData::new(batch.mask.clone(), [b, batch.n]), device)
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct HistoryPoint {
    pub step: usize,
    /// Mean training L_m over the steps since the last point.
    pub train: f32,
    /// Validation L_m at t ∈ {50, 250, 500, 750}, fixed noise.
    pub validation: Option<f32>,
    pub seconds: f64,
    /// Mean training L_h since the last point (when it is on; unweighted).
    #[serde(default)]
    pub spring: Option<f32>,
    /// Mean training L_j since the last point (when it is on; unweighted, squared body heights). Left
    /// out of the file while off, so histories written before it read and write back the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint: Option<f32>,
    /// Mean training L_f since the last point (when it is on; unweighted, squared heights per
    /// second), left out while off as L_j is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feet: Option<f32>,
    /// Mean generator term of L_a and the discriminator's loss since the last point (when on).
    #[serde(default)]
    pub adversarial: Option<f32>,
    #[serde(default)]
    pub discriminator: Option<f32>,
}

/// The trainer's part of a checkpoint.
#[derive(Serialize, Deserialize)]
struct CheckpointState {
    seed_state: u64,
    options: TrainOptions,
}

/// Up to 64 validation windows spread evenly over the split (the same ones every time).
fn validation_sample(data: &TrainData) -> Vec<&Example> {
    data.validation
        .iter()
        .step_by((data.validation.len() / 64).max(1))
        .take(64)
        .collect()
}

/// Validation L_m at fixed noise levels on up to 64 validation items (CPU, no dropout).
pub fn validation_loss(model: &MotionDiffusion, data: &TrainData) -> Option<f32> {
    if data.validation.is_empty() {
        return None;
    }
    let schedule = Schedule::cosine(TRAIN_STEPS);
    let ex = validation_sample(data);
    let mut total = 0.0;
    let ts = [50usize, 250, 500, 750];
    for &t in &ts {
        let mut sum = 0.0;
        for chunk in ex.chunks(16) {
            let caps: Vec<usize> = chunk.iter().map(|e| e.captions[0]).collect();
            let batch = make_batch(
                data,
                chunk,
                &caps,
                &vec![false; chunk.len()],
                model.net.patch(),
            );
            let mut noise = vec![0.0; batch.x0.len()];
            Normal::new(t as u64).fill(&mut noise);
            let l = batch_loss(
                &model.net,
                &schedule,
                &batch,
                &vec![t; chunk.len()],
                &noise,
                model.device(),
            );
            sum += l.into_data().try_to_vec::<f32>().ok()?.first().copied()? * chunk.len() as f32;
        }
        total += sum / ex.len() as f32;
    }
    Some(total / ts.len() as f32)
}

/// L_h of the validation windows' own motions (up to 64, weighted by window): what the spring loss
/// measures on data, the level below which it pushes generated motion away from real motion.
pub fn spring_of_data(data: &TrainData) -> Option<f32> {
    loss_of_data(data, losses::spring_loss)
}

/// L_j of the validation windows' own motions, as [`spring_of_data`]: how open the data leaves the joints.
pub fn joint_of_data(data: &TrainData) -> Option<f32> {
    loss_of_data(data, joint_loss::joint_loss)
}

type BodyLoss = fn(Tensor<3>, Tensor<2>, &[&BodyLossData], &losses::Stats) -> Tensor<1>;

fn loss_of_data(data: &TrainData, loss: BodyLoss) -> Option<f32> {
    let device = Device::flex();
    let k = (data.features - 9) / 9;
    let stats = losses::Stats::new(&data.mean, &data.std, k, &device);
    let ex = validation_sample(data);
    let (mut sum, mut n) = (0.0, 0usize);
    for chunk in ex.chunks(16) {
        let bodies: Vec<&BodyLossData> = chunk
            .iter()
            .map(|e| data.bodies.get(&e.body))
            .collect::<Option<_>>()?;
        let caps: Vec<usize> = chunk.iter().map(|e| e.captions[0]).collect();
        let batch = make_batch(data, chunk, &caps, &vec![false; chunk.len()], 1);
        let l = loss(
            batch_x0(&batch, &device),
            batch_mask(&batch, &device),
            &bodies,
            &stats,
        );
        sum += crate::compute::scalar(&l) * chunk.len() as f32;
        n += chunk.len();
    }
    (n > 0).then(|| sum / n as f32)
}

/// Number of arm vertices per window the discriminator of L_a sees (the paper: 100).
const ADVERSARIAL_VERTICES: usize = 32;

/// The discriminator of L_a with its optimizer (present only while L_a is on).
struct Adversary {
    net: losses::Discriminator,
    optim: ModuleOptimizer,
}

const DISC_FILE: &str = "discriminator.bpk";
const DISC_OPTIM_FILE: &str = "discriminator-optim.bpk";

impl Adversary {
    fn new(config: &DenoiserConfig, ckpt: &Path, resume: bool, device: &Device) -> Result<Self> {
        let mut net = DiscriminatorConfig::new()
            .with_shape_dim(config.shape_dim)
            .init(device);
        let mut optim: ModuleOptimizer = AdamConfig::new().init();
        let file = ckpt.join(DISC_FILE);
        // A run that turns L_a on part-way starts a fresh discriminator.
        if resume && file.is_file() {
            crate::compute::load_burnpack(&mut net, &file, None, "delete the checkpoint folder")?;
            optim = load_optimizer(optim, &ckpt.join(DISC_OPTIM_FILE))?;
        }
        Ok(Self { net, optim })
    }

    fn save(&self, ckpt: &Path) -> Result<()> {
        crate::compute::save_with_meta(
            &self.net,
            &"L_a discriminator",
            &ckpt.join(DISC_FILE),
            "discriminator",
        )?;
        save_optimizer(&self.optim, &ckpt.join(DISC_OPTIM_FILE))
    }
}

/// One step's losses (L_h's, L_j's and L_a's zero while off).
#[derive(Clone, Copy, Debug, Default)]
pub struct StepLosses {
    pub motion: f32,
    pub spring: f32,
    pub joint: f32,
    pub feet: f32,
    pub adversarial: f32,
    pub discriminator: f32,
}

/// The denoiser's part of the training loop.
struct DenoiserTrainer<'a> {
    model: MotionDiffusion,
    rng: Normal,
    data: &'a TrainData,
    options: &'a TrainOptions,
    /// Present while L_a is on.
    adversary: Option<Adversary>,
    stats: losses::Stats,
    schedule: Schedule,
    ckpt: &'a Path,
    device: Device,
}

impl Trainer for DenoiserTrainer<'_> {
    type Losses = StepLosses;
    type Point = HistoryPoint;
    type State = CheckpointState;
    // Short warm-up, then cosine decay to 10 %.
    const WARMUP: Warmup = Warmup::Factor(200);
    const CHECKPOINT_BEFORE_POINT: bool = true;

    fn step(&mut self, step: Step, optim: &mut ModuleOptimizer) -> Result<StepLosses> {
        let (data, options, rng, ad) = (self.data, self.options, &mut self.rng, &self.device);
        let config = &self.model.meta.config;
        let b = options.batch.max(1);
        let ex: Vec<&Example> = (0..b)
            .map(|_| {
                &data.train[(rng.uniform() * data.train.len() as f64) as usize % data.train.len()]
            })
            .collect();
        let caps: Vec<usize> = ex
            .iter()
            .map(|e| {
                e.captions[(rng.uniform() * e.captions.len() as f64) as usize % e.captions.len()]
            })
            .collect();
        let dropped: Vec<bool> = (0..b)
            .map(|_| rng.uniform() < options.cond_drop as f64)
            .collect();
        let t: Vec<usize> = (0..b)
            .map(|_| ((rng.uniform() * TRAIN_STEPS as f64) as usize).min(TRAIN_STEPS - 1))
            .collect();
        let patch = self.model.net.patch();
        let batch = make_batch(data, &ex, &caps, &dropped, patch);
        let mut noise = vec![0.0; batch.x0.len()];
        rng.fill(&mut noise);
        let input = noisy_input(&self.schedule, &batch, &t, &noise, patch, ad);
        let out = self.model.net.forward(input);
        let motion = motion_loss(out.x0.clone(), &batch, ad);
        let mut parts = StepLosses {
            motion: crate::compute::scalar(&motion),
            ..Default::default()
        };
        let mut loss = motion;
        let on = options.losses;
        let bodies: Vec<&BodyLossData> =
            if on.spring > 0.0 || on.joint > 0.0 || on.feet > 0.0 || on.adversarial > 0.0 {
                ex.iter()
                    .map(|e| {
                        data.bodies.get(&e.body).ok_or_else(|| {
                            Error::invalid("train diffusion", format!("body {} not loaded", e.body))
                        })
                    })
                    .collect::<Result<_>>()?
            } else {
                Vec::new()
            };
        let stats = &self.stats;
        if on.spring > 0.0 {
            let spring =
                losses::spring_loss(out.x0.clone(), batch_mask(&batch, ad), &bodies, stats);
            parts.spring = crate::compute::scalar(&spring);
            loss = loss + spring * on.spring;
        }
        if on.joint > 0.0 {
            let joint =
                joint_loss::joint_loss(out.x0.clone(), batch_mask(&batch, ad), &bodies, stats);
            parts.joint = crate::compute::scalar(&joint);
            loss = loss + joint * on.joint;
        }
        if on.feet > 0.0 {
            let signal: Vec<f32> = t
                .iter()
                .map(|&t| self.schedule.alpha_bar[t] as f32)
                .collect();
            let feet = foot_loss::foot_loss(
                out.x0.clone(),
                batch_x0(&batch, ad),
                batch_mask(&batch, ad),
                &signal,
                &bodies,
                stats,
                data.fps,
            );
            parts.feet = crate::compute::scalar(&feet);
            loss = loss + feet * on.feet;
        }
        if let Some(adv) = self.adversary.as_mut() {
            let sample =
                losses::sample_vertices(&bodies, config.handles, ADVERSARIAL_VERTICES, rng, ad);
            let shape: Vec<f32> = ex.iter().flat_map(|e| e.shape.iter().copied()).collect();
            let shape = Tensor::<2>::from_data(TensorData::new(shape, [b, config.shape_dim]), ad);
            let mask = batch_mask(&batch, ad);
            let real = losses::drive_sample(batch_x0(&batch, ad), &sample, &bodies, stats);
            let fake = losses::drive_sample(out.x0.clone(), &sample, &bodies, stats);
            // The discriminator's step, on a detached fake.
            let d_loss = losses::discriminator_loss(
                adv.net.forward(real, &sample, mask.clone(), shape.clone()),
                adv.net
                    .forward(fake.clone().detach(), &sample, mask.clone(), shape.clone()),
            );
            parts.discriminator = crate::compute::scalar(&d_loss);
            let lr = options.discriminator_learning_rate * step.warm;
            descend(&mut adv.net, d_loss, &mut adv.optim, lr);
            let g_loss = losses::generator_loss(adv.net.forward(fake, &sample, mask, shape));
            parts.adversarial = crate::compute::scalar(&g_loss);
            loss = loss + g_loss * on.adversarial;
        }
        descend(&mut self.model.net, loss, optim, step.lr);
        Ok(parts)
    }

    fn point(&mut self, step: usize, window: &[StepLosses], seconds: f64) -> Result<HistoryPoint> {
        let on = self.options.losses;
        Ok(HistoryPoint {
            step,
            train: mean(window, |l| l.motion),
            validation: validation_loss(&self.model.for_inference(), self.data),
            seconds,
            spring: (on.spring > 0.0).then(|| mean(window, |l| l.spring)),
            joint: (on.joint > 0.0).then(|| mean(window, |l| l.joint)),
            feet: (on.feet > 0.0).then(|| mean(window, |l| l.feet)),
            adversarial: (on.adversarial > 0.0).then(|| mean(window, |l| l.adversarial)),
            discriminator: (on.adversarial > 0.0).then(|| mean(window, |l| l.discriminator)),
        })
    }

    fn save(&mut self, path: &Path) -> Result<CheckpointState> {
        let seed_state = self.rng.uniform().to_bits();
        if let Some(a) = &self.adversary {
            a.save(self.ckpt)?;
        }
        self.model.save(path)?;
        let options = self.options.clone();
        Ok(CheckpointState {
            seed_state,
            options,
        })
    }

    fn load(&mut self, path: &Path, state: CheckpointState) -> Result<()> {
        // Resumed on other targets, the run would change what it learns half-way without a word.
        if state.options.closed_targets != self.options.closed_targets {
            return Err(Error::invalid(
                path.display().to_string(),
                format!(
                    "the run started {} --closed-targets: resume it {} the flag",
                    if state.options.closed_targets {
                        "with"
                    } else {
                        "without"
                    },
                    if state.options.closed_targets {
                        "with"
                    } else {
                        "without"
                    },
                ),
            ));
        }
        self.model = MotionDiffusion::load(path, &self.device)?;
        self.rng = Normal::new(state.seed_state);
        Ok(())
    }

    fn begin(&mut self, resumed: bool) -> Result<()> {
        if !resumed && let Some(init) = &self.options.init {
            let (meta, ad) = (&self.model.meta, &self.device);
            let from = MotionDiffusion::load(init, ad)?;
            if format!("{:?}", from.meta.config) != format!("{:?}", meta.config) {
                return Err(Error::invalid(
                    init.display().to_string(),
                    format!(
                        "has another network size ({:?}); train with its --d-model, --layers and --patch",
                        from.meta.config
                    ),
                ));
            }
            if !self.options.init_from_other_cache
                && !crate::compute::same_statistics(
                    &from.meta.mean,
                    &from.meta.std,
                    &meta.mean,
                    &meta.std,
                )
            {
                return Err(Error::invalid(
                    init.display().to_string(),
                    "was trained on another cache (its feature statistics differ): pass --init-from-other-cache to fine-tune it onto this one",
                ));
            }
            self.model.net = from.net;
            tracing::info!("fine-tuning from {}", init.display());
        }
        if self.options.losses.adversarial > 0.0 {
            let config = &self.model.meta.config;
            self.adversary = Some(Adversary::new(config, self.ckpt, resumed, &self.device)?);
        }
        Ok(())
    }
}

/// The mean of one loss over some steps, summed in f64.
pub fn mean(window: &[StepLosses], loss: fn(&StepLosses) -> f32) -> f32 {
    let sum = window.iter().fold(0.0f64, |s, l| s + loss(l) as f64);
    (sum / window.len().max(1) as f64) as f32
}

/// Trains until `options.steps` or `deadline`, resuming from `<out>.ckpt/`; writes `out` at the end.
pub fn train(
    data: &TrainData,
    config: DenoiserConfig,
    options: TrainOptions,
    out: &Path,
    deadline: Option<std::time::Instant>,
    device: &Device,
    progress: impl FnMut(Progress<'_, StepLosses, HistoryPoint>),
) -> Result<Vec<HistoryPoint>> {
    let meta = DiffusionMeta {
        config,
        mean: data.mean.clone(),
        std: data.std.clone(),
        text_encoder: "all-MiniLM-L6-v2".into(),
        max_text_tokens: data.max_tokens,
        adaptation: None,
    };
    let ad = device.clone().autodiff();
    let ckpt = checkpoint_dir(out);
    let mut trainer = DenoiserTrainer {
        stats: losses::Stats::new(&data.mean, &data.std, meta.config.handles, &ad),
        model: MotionDiffusion::new(meta, &ad)?,
        rng: Normal::new(options.seed),
        data,
        options: &options,
        adversary: None,
        schedule: Schedule::cosine(TRAIN_STEPS),
        ckpt: &ckpt,
        device: ad,
    };
    let (steps, every) = (options.steps, options.checkpoint_every);
    let schedule = train_loop::Schedule::new(steps, options.learning_rate, every);
    let run = train_loop::run(&mut trainer, &schedule, &ckpt, deadline, progress)?;
    trainer.model.for_inference().save(out)?;
    Ok(run.history)
}
