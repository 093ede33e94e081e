//! Fine-tuning the δ head on ARAP pseudo-labels (paper Eq. 13–14). For a training window noised to a
//! small step t, the frozen network's x̂₀ is driven on that window's body; `motion::adapt` finds the
//! per-frame handle translations that make the mesh as rigid as possible (damped towards zero, so the label
//! is a function of x̂₀ alone), and the δ head alone learns to predict them. Half of each batch comes from
//! non-template bodies (animals, robots, creatures), where distortion is worst. Resumable from
//! `<out>.adapt.ckpt/`.

use burn::optim::ModuleOptimizer;
use burn::prelude::*;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

use super::MotionDiffusion;
use super::model::DELTA_UNIT;
use super::schedule::{Normal, Schedule, TRAIN_STEPS};
use super::train::{Example, TrainData, make_batch, noisy_input};
use crate::data::cache::Cache;
use crate::error::{Error, Result};
use crate::motion::adapt::{AdaptOptions, Adapter, edges_of};
use crate::motion::{HandleFrame, HandleMotion};
use crate::train_loop::{self, Progress, Step, Trainer, descend};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AdaptTrainOptions {
    pub steps: usize,
    pub batch: usize,
    pub learning_rate: f64,
    /// x̂₀ comes from steps below this: δ is read at the sampler's last steps.
    pub max_t: usize,
    /// Every n-th frame of a window gets a label (labels cost a Gauss–Newton solve each).
    pub frame_stride: usize,
    pub checkpoint_every: usize,
    pub seed: u64,
    pub arap: AdaptOptions,
}

impl Default for AdaptTrainOptions {
    fn default() -> Self {
        Self {
            steps: 400,
            batch: 8,
            learning_rate: 1e-3,
            max_t: 200,
            frame_stride: 4,
            checkpoint_every: 25,
            seed: 11,
            arap: AdaptOptions {
                iterations: 3,
                max_edges: 3000,
                ..AdaptOptions::default()
            },
        }
    }
}

/// Mean ARAP energy per frame on the validation windows' x̂₀ (t = 100, fixed noise).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct AdaptValidation {
    pub without_delta: f64,
    pub with_head: f64,
    pub with_label: f64,
    pub windows: usize,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AdaptPoint {
    pub step: usize,
    /// Mean squared error to the labels since the last point, in units of `DELTA_UNIT`² (none before
    /// the first step).
    pub train: Option<f32>,
    pub validation: Option<AdaptValidation>,
    pub seconds: f64,
}

/// What `DiffusionMeta::adaptation` records: the fine-tune that made the δ head.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AdaptationRecord {
    pub steps: usize,
    pub seconds: f64,
    pub options: AdaptTrainOptions,
    pub history: Vec<AdaptPoint>,
}

/// The trainer's part of a checkpoint.
#[derive(Serialize, Deserialize)]
struct CheckpointState {
    seed_state: u64,
}

pub fn checkpoint_dir(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".adapt.ckpt");
    PathBuf::from(p)
}

/// One adapter per body the training and validation windows use.
pub struct AdaptBodies {
    adapters: HashMap<String, Adapter>,
}

impl AdaptBodies {
    pub fn load(cache: &Cache, data: &TrainData, options: AdaptOptions) -> Result<Self> {
        let mut adapters = HashMap::new();
        for e in data.train.iter().chain(&data.validation) {
            if adapters.contains_key(&e.body) {
                continue;
            }
            let (_, body) = cache.body(&e.body)?;
            let edges = edges_of(&body.triangles);
            adapters.insert(
                e.body.clone(),
                Adapter::new(&body.rest, &edges, &body.rig, options),
            );
        }
        Ok(Self { adapters })
    }

    fn get(&self, body: &str) -> Result<&Adapter> {
        self.adapters
            .get(body)
            .ok_or_else(|| Error::invalid("adaptation", format!("body {body} was not loaded")))
    }
}

/// x̂₀ of each example (frames in the body's space) and the network's δ, from a forward pass whose
/// decoder output is cut from the graph: only the δ head learns.
struct Forward {
    motions: Vec<HandleMotion>,
    delta: Tensor<3>,
    n: usize,
}

fn forward(
    model: &MotionDiffusion,
    data: &TrainData,
    examples: &[&Example],
    captions: &[usize],
    t: &[usize],
    noise_seed: u64,
) -> Result<Forward> {
    let b = examples.len();
    let schedule = Schedule::cosine(TRAIN_STEPS);
    let batch = make_batch(data, examples, captions, &vec![false; b], model.net.patch());
    let mut noise = vec![0.0; batch.x0.len()];
    Normal::new(noise_seed).fill(&mut noise);
    let input = noisy_input(
        &schedule,
        &batch,
        t,
        &noise,
        model.net.patch(),
        model.device(),
    );
    let n = batch.n;
    let hidden = model.net.hidden(input).detach();
    let out = model.net.heads(hidden.clone(), b, n);
    let x0: Vec<f32> = out
        .x0
        .into_data()
        .try_to_vec()
        .map_err(|e| Error::invalid("adaptation", format!("{e:?}")))?;
    let f = model.meta.config.features();
    let motions = examples
        .iter()
        .enumerate()
        .map(|(i, e)| HandleMotion {
            handle_count: model.meta.config.handles,
            fps: crate::rig::FPS,
            data: model.denormalize(&x0[i * n * f..(i * n + e.frames) * f]),
        })
        .collect();
    Ok(Forward {
        motions,
        delta: model.net.delta_head(hidden, b, n),
        n,
    })
}

/// Labelled frames of each example and their pseudo-labels (K vectors per labelled frame).
type Labels = Vec<Vec<(usize, Vec<Vec3>)>>;

fn pseudo_labels(
    bodies: &AdaptBodies,
    examples: &[&Example],
    motions: &[HandleMotion],
    stride: usize,
) -> Result<Labels> {
    let k = motions.first().map_or(0, |m| m.handle_count);
    let zero = vec![Vec3::ZERO; k];
    let adapters: Vec<&Adapter> = examples
        .iter()
        .map(|e| bodies.get(&e.body))
        .collect::<Result<_>>()?;
    // Examples are independent: spread them over the cores.
    Ok(std::thread::scope(|s| {
        let jobs: Vec<_> = motions
            .iter()
            .zip(&adapters)
            .map(|(m, a)| {
                let zero = &zero;
                s.spawn(move || {
                    (0..m.frame_count())
                        .step_by(stride.max(1))
                        .map(|f| (f, a.frame_delta(&m.frame(f), zero, &[])))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        jobs.into_iter()
            .map(|j| j.join().unwrap_or_default())
            .collect()
    }))
}

/// Mean squared error of the head to the labels, in `DELTA_UNIT`² per component.
fn label_loss(fwd: &Forward, labels: &Labels, k: usize, device: &Device) -> Tensor<1> {
    let b = labels.len();
    let n = fwd.n;
    let mut target = vec![0.0f32; b * n * 3 * k];
    let mut mask = vec![0.0f32; b * n];
    let mut count = 0.0f32;
    for (i, frames) in labels.iter().enumerate() {
        for (f, d) in frames {
            mask[i * n + f] = 1.0;
            count += 1.0;
            for (h, v) in d.iter().enumerate() {
                for c in 0..3 {
                    target[(i * n + f) * 3 * k + 3 * h + c] = v[c] / DELTA_UNIT;
                }
            }
        }
    }
    let target = Tensor::<3>::from_data(TensorData::new(target, [b, n, 3 * k]), device);
    let mask = Tensor::<2>::from_data(TensorData::new(mask, [b, n]), device);
    let err = (fwd.delta.clone() - target)
        .powi_scalar(2)
        .sum_dim(2)
        .reshape([b, n])
        * mask;
    err.sum() / (count.max(1.0) * 3.0 * k as f32)
}

fn frame_with(frame: &HandleFrame, delta: &[Vec3]) -> HandleFrame {
    let mut f = frame.clone();
    for (t, d) in f.local_translation.iter_mut().zip(delta) {
        *t += *d;
    }
    f
}

/// ARAP of the validation windows' x̂₀ without δ, with the head's δ and with the labels.
pub fn validate(
    model: &MotionDiffusion,
    data: &TrainData,
    bodies: &AdaptBodies,
    options: &AdaptTrainOptions,
) -> Result<Option<AdaptValidation>> {
    if data.validation.is_empty() {
        return Ok(None);
    }
    let ex: Vec<&Example> = data
        .validation
        .iter()
        .step_by((data.validation.len() / 24).max(1))
        .take(24)
        .collect();
    let k = model.meta.config.handles;
    let mut v = AdaptValidation::default();
    let mut frames = 0usize;
    for chunk in ex.chunks(8) {
        let caps: Vec<usize> = chunk.iter().map(|e| e.captions[0]).collect();
        let fwd = forward(model, data, chunk, &caps, &vec![100; chunk.len()], 100)?;
        let labels = pseudo_labels(bodies, chunk, &fwd.motions, options.frame_stride)?;
        let head: Vec<f32> = fwd
            .delta
            .clone()
            .into_data()
            .try_to_vec()
            .map_err(|e| Error::invalid("adaptation", format!("{e:?}")))?;
        for (i, e) in chunk.iter().enumerate() {
            let a = bodies.get(&e.body)?;
            for (f, label) in &labels[i] {
                let frame = fwd.motions[i].frame(*f);
                let row = &head[(i * fwd.n + f) * 3 * k..(i * fwd.n + f + 1) * 3 * k];
                let d: Vec<Vec3> = row
                    .chunks_exact(3)
                    .map(|c| Vec3::new(c[0], c[1], c[2]) * DELTA_UNIT)
                    .collect();
                v.without_delta += a.energy(&frame, &vec![Vec3::ZERO; k]);
                v.with_head += a.energy(&frame_with(&frame, &d), &vec![Vec3::ZERO; k]);
                v.with_label += a.energy(&frame_with(&frame, label), &vec![Vec3::ZERO; k]);
                frames += 1;
            }
        }
    }
    let n = frames.max(1) as f64;
    v.without_delta /= n;
    v.with_head /= n;
    v.with_label /= n;
    v.windows = ex.len();
    Ok(Some(v))
}

/// The δ head's part of the training loop.
struct AdaptTrainer<'a> {
    model: MotionDiffusion,
    rng: Normal,
    data: &'a TrainData,
    bodies: &'a AdaptBodies,
    options: &'a AdaptTrainOptions,
    templates: Vec<&'a Example>,
    /// Non-template bodies, half of each batch.
    others: Vec<&'a Example>,
    device: Device,
}

impl Trainer for AdaptTrainer<'_> {
    type Losses = f32;
    type Point = AdaptPoint;
    type State = CheckpointState;
    const POINT_AT_START: bool = true;

    fn step(&mut self, step: Step, optim: &mut ModuleOptimizer) -> Result<f32> {
        let (options, rng) = (self.options, &mut self.rng);
        let pick = |rng: &mut Normal, from: &[&'_ Example]| -> usize {
            (rng.uniform() * from.len() as f64) as usize % from.len().max(1)
        };
        let ex: Vec<&Example> = (0..options.batch.max(1))
            .map(|i| {
                let from = if i % 2 == 1 && !self.others.is_empty() {
                    &self.others
                } else {
                    &self.templates
                };
                let from = if from.is_empty() { &self.others } else { from };
                from[pick(rng, from)]
            })
            .collect();
        let caps: Vec<usize> = ex
            .iter()
            .map(|e| {
                e.captions[(rng.uniform() * e.captions.len() as f64) as usize % e.captions.len()]
            })
            .collect();
        let t: Vec<usize> = ex
            .iter()
            .map(|_| ((rng.uniform() * options.max_t as f64) as usize).min(TRAIN_STEPS - 1))
            .collect();
        let noise_seed = rng.uniform().to_bits();
        let fwd = forward(&self.model, self.data, &ex, &caps, &t, noise_seed)?;
        let labels = pseudo_labels(self.bodies, &ex, &fwd.motions, options.frame_stride)?;
        let k = self.model.meta.config.handles;
        let loss = label_loss(&fwd, &labels, k, &self.device);
        let value = crate::compute::scalar(&loss);
        descend(&mut self.model.net, loss, optim, step.lr);
        Ok(value)
    }

    fn point(&mut self, step: usize, window: &[f32], seconds: f64) -> Result<AdaptPoint> {
        let validation = validate(
            &self.model.for_inference(),
            self.data,
            self.bodies,
            self.options,
        )?;
        Ok(AdaptPoint {
            step,
            train: (!window.is_empty())
                .then(|| window.iter().fold(0.0f32, |s, l| s + l) / window.len() as f32),
            validation,
            seconds,
        })
    }

    fn save(&mut self, path: &Path) -> Result<CheckpointState> {
        let seed_state = self.rng.uniform().to_bits();
        self.model.save(path)?;
        Ok(CheckpointState { seed_state })
    }

    fn load(&mut self, path: &Path, state: CheckpointState) -> Result<()> {
        self.model = MotionDiffusion::load(path, &self.device)?;
        self.rng = Normal::new(state.seed_state);
        Ok(())
    }
}

/// Fine-tunes the δ head of the model at `base` and writes it, with its record, to `out`.
#[allow(clippy::too_many_arguments)]
pub fn train_adaptation(
    base: &Path,
    data: &TrainData,
    bodies: &AdaptBodies,
    options: AdaptTrainOptions,
    out: &Path,
    deadline: Option<std::time::Instant>,
    device: &Device,
    progress: impl FnMut(Progress<'_, f32, AdaptPoint>),
) -> Result<AdaptationRecord> {
    let ad = device.clone().autodiff();
    let (templates, others) = data
        .train
        .iter()
        .partition(|e| e.body.starts_with("template"));
    let mut trainer = AdaptTrainer {
        model: MotionDiffusion::load(base, &ad)?,
        rng: Normal::new(options.seed),
        data,
        bodies,
        options: &options,
        templates,
        others,
        device: ad,
    };
    let (steps, every) = (options.steps, options.checkpoint_every);
    let schedule = train_loop::Schedule::new(steps, options.learning_rate, every);
    let ckpt = checkpoint_dir(out);
    let run = train_loop::run(&mut trainer, &schedule, &ckpt, deadline, progress)?;
    let mut finished = trainer.model.for_inference();
    let record = AdaptationRecord {
        steps: run.step,
        seconds: run.seconds,
        options,
        history: run.history,
    };
    finished.meta.adaptation = Some(record.clone());
    finished.save(out)?;
    Ok(record)
}
