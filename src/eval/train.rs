//! Contrastive training of the evaluator on the training split (symmetric InfoNCE as in TMR): each batch
//! holds one window per take, a random caption each; negatives whose captions mean nearly the same thing
//! (sentence cosine > 0.9) are masked out. Resumable from `<out>.ckpt/`; validation R-Precision recorded
//! at every checkpoint.

use burn::optim::ModuleOptimizer;
use burn::prelude::*;
use burn::tensor::activation::log_softmax;
use serde::{Deserialize, Serialize};
use std::collections::{HashMap, HashSet};
use std::path::Path;

use super::metrics::r_precision;
use super::{Evaluator, EvaluatorConfig, EvaluatorMeta, motion_batch};
use crate::data::cache::{Cache, Split};
use crate::diffusion::schedule::Normal;
use crate::error::{Error, Result};
use crate::text::{TextEncoder, cosine};
use crate::train_loop::{Progress, Schedule, Step, Trainer, Warmup, checkpoint_dir, descend};

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainOptions {
    pub steps: usize,
    pub batch: usize,
    pub learning_rate: f64,
    /// Softmax temperature of the similarity logits.
    pub temperature: f32,
    pub checkpoint_every: usize,
    pub seed: u64,
}

impl Default for TrainOptions {
    fn default() -> Self {
        Self {
            steps: 3000,
            batch: 64,
            learning_rate: 3e-4,
            temperature: 0.1,
            checkpoint_every: 250,
            seed: 1,
        }
    }
}

/// One window: normalised frames, its take (for distinct-take batches) and caption ids.
pub struct Example {
    pub x: Vec<f32>,
    pub take: usize,
    pub captions: Vec<usize>,
}

pub struct TrainData {
    pub train: Vec<Example>,
    pub validation: Vec<Example>,
    /// Sentence embedding of every caption.
    pub text: Vec<Vec<f32>>,
    pub text_dim: usize,
    pub features: usize,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
}

impl TrainData {
    pub fn load(
        cache: &Cache,
        encoder: &dyn TextEncoder,
        max_frames: usize,
        progress: impl FnMut(&str),
    ) -> Result<Self> {
        Self::load_with(cache, encoder, max_frames, None, progress)
    }

    /// As [`TrainData::load`], and with `closed`, every window a second time with its joints closed on
    /// its body as the sampler's joint options close a finished motion (`Articulation::configured`,
    /// then `project`): the shipped model's motions are closed, and an evaluator that learned open
    /// motions only reads the closing as another motion (the real test motions closed: R-Precision
    /// 0.969 → 0.781, `docs/EVAL.md`, session 33). Both copies share their take, so a batch holds one.
    pub fn load_with(
        cache: &Cache,
        encoder: &dyn TextEncoder,
        max_frames: usize,
        closed: Option<&crate::motion::articulate::JointOptions>,
        mut progress: impl FnMut(&str),
    ) -> Result<Self> {
        let ix = &cache.index;
        let f = ix.stride;
        let mut table = crate::data::cache::CaptionTable::default();
        let mut takes: HashMap<String, usize> = HashMap::new();
        let mut closings: HashMap<String, crate::motion::Articulation> = HashMap::new();
        let mut make = |split: Split, progress: &mut dyn FnMut(&str)| -> Result<Vec<Example>> {
            let mut out = Vec::new();
            for it in cache.items(split).filter(|it| !it.captions.is_empty()) {
                let m = cache.motion(it);
                let frames = m.frame_count().min(max_frames);
                let next = takes.len();
                let take = *takes.entry(it.take.clone()).or_insert(next);
                let captions = table.ids(&it.captions);
                let mut motions = vec![m];
                if let Some(joints) = closed {
                    if !closings.contains_key(&it.body) {
                        progress(&format!("closing the joints on body {}", it.body));
                        let (_, rig) = cache.body(&it.body)?;
                        let a =
                            crate::motion::Articulation::configured(&rig.rest, &rig.rig, joints);
                        closings.insert(it.body.clone(), a);
                    }
                    let closing = &closings[&it.body];
                    motions.push(closing.project(&motions[0], None));
                }
                for m in motions {
                    let x = crate::compute::normalize(&m.data[..frames * f], &ix.mean, &ix.std);
                    out.push(Example {
                        x,
                        take,
                        captions: captions.clone(),
                    });
                }
            }
            Ok(out)
        };
        let train = make(Split::Train, &mut progress)?;
        let validation = make(Split::Validation, &mut progress)?;
        if train.is_empty() {
            return Err(Error::invalid(
                "train evaluator",
                "the cache has no captioned training items",
            ));
        }
        let captions = table.captions;
        let mut text = Vec::with_capacity(captions.len());
        for (i, chunk) in captions.chunks(64).enumerate() {
            progress(&format!("encoding captions {}/{}", i * 64, captions.len()));
            let refs: Vec<&str> = chunk.iter().map(String::as_str).collect();
            text.extend(encoder.encode_batch(&refs)?.into_iter().map(|t| t.pooled));
        }
        Ok(Self {
            train,
            validation,
            text,
            text_dim: encoder.dim(),
            features: f,
            mean: ix.mean.clone(),
            std: ix.std.clone(),
        })
    }
}

/// Symmetric InfoNCE of one batch; `blocked[i * b + j]` masks pair (i, j) out of the negatives.
fn batch_loss(
    net: &super::EvaluatorNet,
    data: &TrainData,
    ex: &[&Example],
    captions: &[usize],
    temperature: f32,
    device: &Device,
) -> Tensor<1> {
    let b = ex.len();
    let motions: Vec<&[f32]> = ex.iter().map(|e| e.x.as_slice()).collect();
    let (x, valid) = motion_batch(&motions, data.features, net.patch(), device);
    let m = net.encode_motion(x, valid);
    let flat: Vec<f32> = captions
        .iter()
        .flat_map(|&c| data.text[c].iter().copied())
        .collect();
    let t = net.encode_text(Tensor::from_data(
        TensorData::new(flat, [b, data.text_dim]),
        device,
    ));
    let mut bias = vec![0.0f32; b * b];
    let mut eye = vec![0.0f32; b * b];
    for i in 0..b {
        eye[i * b + i] = 1.0;
        for j in 0..b {
            if i != j && cosine(&data.text[captions[i]], &data.text[captions[j]]) > 0.9 {
                bias[i * b + j] = -1e4;
            }
        }
    }
    let bias = Tensor::<2>::from_data(TensorData::new(bias, [b, b]), device);
    let eye = Tensor::<2>::from_data(TensorData::new(eye, [b, b]), device);
    let logits = m.matmul(t.transpose()) / temperature + bias;
    let rows = log_softmax(logits.clone(), 1) * eye.clone();
    let cols = log_softmax(logits, 0) * eye;
    (rows.sum() + cols.sum()) * (-0.5 / b as f32)
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct HistoryPoint {
    pub step: usize,
    pub train: f32,
    /// Validation R-Precision top-1 / top-3 over 32 candidates (first caption of each window).
    pub top1: f32,
    pub top3: f32,
    pub seconds: f64,
}

/// The trainer's part of a checkpoint.
#[derive(Serialize, Deserialize)]
struct CheckpointState {
    rng: u64,
    options: TrainOptions,
}

/// Validation R-Precision (top-1, top-3) with each window's first caption.
pub fn validation_precision(ev: &Evaluator, data: &TrainData) -> Result<(f32, f32)> {
    let ex = &data.validation;
    if ex.len() < 32 {
        return Ok((f32::NAN, f32::NAN));
    }
    let motions: Vec<&[f32]> = ex.iter().map(|e| e.x.as_slice()).collect();
    let mut m = Vec::new();
    for chunk in motions.chunks(64) {
        let (x, valid) = motion_batch(chunk, data.features, ev.net.patch(), &ev.device);
        m.extend(super::to_rows(ev.net.encode_motion(x, valid))?);
    }
    let pooled: Vec<&[f32]> = ex
        .iter()
        .map(|e| data.text[e.captions[0]].as_slice())
        .collect();
    let t = ev.embed_texts(&pooled)?;
    let groups: Vec<usize> = ex.iter().map(|e| e.take).collect();
    let r = r_precision(&m, &t, &groups, 32, 7);
    Ok((r[0], r[2]))
}

/// The evaluator's part of the training loop.
struct EvaluatorTrainer<'a> {
    model: Evaluator,
    rng: Normal,
    data: &'a TrainData,
    options: &'a TrainOptions,
    /// Distinct takes of the training split, and the batch (one window per take).
    takes: usize,
    batch: usize,
    device: Device,
}

impl Trainer for EvaluatorTrainer<'_> {
    type Losses = f32;
    type Point = HistoryPoint;
    type State = CheckpointState;
    const WARMUP: Warmup = Warmup::Rate(100);

    fn step(&mut self, step: Step, optim: &mut ModuleOptimizer) -> Result<f32> {
        let (data, rng) = (self.data, &mut self.rng);
        let mut seen = HashSet::new();
        let mut ex: Vec<&Example> = Vec::with_capacity(self.batch);
        while ex.len() < self.batch && seen.len() < self.takes {
            let e = &data.train[rng.index(data.train.len())];
            if seen.insert(e.take) {
                ex.push(e);
            }
        }
        let caps: Vec<usize> = ex
            .iter()
            .map(|e| e.captions[rng.index(e.captions.len())])
            .collect();
        let t = self.options.temperature;
        let loss = batch_loss(&self.model.net, data, &ex, &caps, t, &self.device);
        let value = crate::compute::scalar(&loss);
        descend(&mut self.model.net, loss, optim, step.lr);
        Ok(value)
    }

    fn point(&mut self, step: usize, window: &[f32], seconds: f64) -> Result<HistoryPoint> {
        let (top1, top3) = validation_precision(&self.model.for_inference(), self.data)?;
        Ok(HistoryPoint {
            step,
            train: window.iter().fold(0.0f32, |s, l| s + l) / window.len().max(1) as f32,
            top1,
            top3,
            seconds,
        })
    }

    fn save(&mut self, path: &Path) -> Result<CheckpointState> {
        let rng = self.rng.uniform().to_bits();
        // Reseeded from what the checkpoint keeps: a resumed run draws what a straight one does.
        self.rng = Normal::new(rng);
        self.model.save(path)?;
        let options = self.options.clone();
        Ok(CheckpointState { rng, options })
    }

    fn load(&mut self, path: &Path, state: CheckpointState) -> Result<()> {
        self.model = Evaluator::load(path, &self.device)?;
        self.rng = Normal::new(state.rng);
        Ok(())
    }
}

/// Trains until `options.steps` or `deadline`, resuming from `<out>.ckpt/`; writes `out` at the end.
pub fn train(
    data: &TrainData,
    config: EvaluatorConfig,
    options: TrainOptions,
    out: &Path,
    deadline: Option<std::time::Instant>,
    device: &Device,
    progress: impl FnMut(Progress<'_, f32, HistoryPoint>),
) -> Result<Vec<HistoryPoint>> {
    let meta = EvaluatorMeta {
        config,
        mean: data.mean.clone(),
        std: data.std.clone(),
        text_encoder: "all-MiniLM-L6-v2".into(),
    };
    let ad = device.clone().autodiff();
    let takes = data
        .train
        .iter()
        .map(|e| e.take)
        .collect::<HashSet<_>>()
        .len();
    let mut trainer = EvaluatorTrainer {
        model: Evaluator::new(meta, &ad)?,
        rng: Normal::new(options.seed),
        data,
        options: &options,
        takes,
        batch: options.batch.clamp(2, takes.max(2)),
        device: ad,
    };
    let (steps, every) = (options.steps, options.checkpoint_every);
    let schedule = Schedule::new(steps, options.learning_rate, every);
    let ckpt = checkpoint_dir(out);
    let run = crate::train_loop::run(&mut trainer, &schedule, &ckpt, deadline, progress)?;
    trainer.model.for_inference().save(out)?;
    Ok(run.history)
}
