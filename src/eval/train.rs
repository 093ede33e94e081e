//! Contrastive training of the evaluator on the training split (symmetric InfoNCE as in TMR): each batch
//! holds one window per take, a random caption each; negatives whose captions mean nearly the same thing
//! (sentence cosine > 0.9) are masked out. Resumable from `<out>.ckpt/`; validation R-Precision recorded
//! at every checkpoint.

use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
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
        mut progress: impl FnMut(&str),
    ) -> Result<Self> {
        let ix = &cache.index;
        let f = ix.stride;
        let mut caption_ids: HashMap<String, usize> = HashMap::new();
        let mut captions: Vec<String> = Vec::new();
        let mut takes: HashMap<String, usize> = HashMap::new();
        let mut make = |split: Split| -> Vec<Example> {
            cache
                .items(split)
                .filter(|it| !it.captions.is_empty())
                .map(|it| {
                    let m = cache.motion(it);
                    let frames = m.frame_count().min(max_frames);
                    let x = crate::compute::normalize(&m.data[..frames * f], &ix.mean, &ix.std);
                    let next = takes.len();
                    let take = *takes.entry(it.take.clone()).or_insert(next);
                    let captions = it
                        .captions
                        .iter()
                        .map(|c| {
                            *caption_ids.entry(c.clone()).or_insert_with(|| {
                                captions.push(c.clone());
                                captions.len() - 1
                            })
                        })
                        .collect();
                    Example { x, take, captions }
                })
                .collect()
        };
        let train = make(Split::Train);
        let validation = make(Split::Validation);
        if train.is_empty() {
            return Err(Error::invalid(
                "train evaluator",
                "the cache has no captioned training items",
            ));
        }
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

#[derive(Serialize, Deserialize)]
struct CheckpointState {
    step: usize,
    rng: u64,
    options: TrainOptions,
    history: Vec<HistoryPoint>,
    seconds: f64,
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

pub struct Progress<'a> {
    pub step: usize,
    pub steps: usize,
    pub loss: f32,
    pub history: &'a [HistoryPoint],
}

/// Trains until `options.steps` or `deadline`, resuming from `<out>.ckpt/`; writes `out` at the end.
pub fn train(
    data: &TrainData,
    config: EvaluatorConfig,
    options: TrainOptions,
    out: &Path,
    deadline: Option<std::time::Instant>,
    device: &Device,
    mut progress: impl FnMut(Progress<'_>),
) -> Result<Vec<HistoryPoint>> {
    let meta = EvaluatorMeta {
        config,
        mean: data.mean.clone(),
        std: data.std.clone(),
        text_encoder: "all-MiniLM-L6-v2".into(),
    };
    let ad = device.clone().autodiff();
    let ckpt = crate::compute::checkpoint_dir(out);
    let mut model = Evaluator::new(meta, &ad)?;
    let mut optim: ModuleOptimizer = AdamConfig::new().init();
    let mut rng = Normal::new(options.seed);
    let (mut step, mut history, mut seconds) = (0usize, Vec::new(), 0.0f64);
    let load = |p: &Path| Evaluator::load(p, &ad);
    if let Some((st, m)) =
        crate::compute::resume(&ckpt, load, &mut optim, |s: &CheckpointState| s.step)?
    {
        model = m;
        (step, history, seconds) = (st.step, st.history, st.seconds);
        rng = Normal::new(st.rng);
    }
    let started = std::time::Instant::now();
    let base_seconds = seconds;
    let cpu = Device::flex();
    let valid_model = |model: &Evaluator| Evaluator {
        net: model.net.valid(),
        meta: model.meta.clone(),
        device: cpu.clone(),
    };
    let save = |model: &Evaluator, optim: &ModuleOptimizer, st: &CheckpointState| -> Result<()> {
        crate::compute::write_checkpoint(&ckpt, |p| model.save(p), optim, st)
    };
    let (mut window, mut window_n) = (0.0f32, 0usize);
    let takes = data
        .train
        .iter()
        .map(|e| e.take)
        .collect::<HashSet<_>>()
        .len();
    let b = options.batch.clamp(2, takes.max(2));
    while step < options.steps {
        if crate::compute::past(deadline) {
            break;
        }
        let mut seen = HashSet::new();
        let mut ex: Vec<&Example> = Vec::with_capacity(b);
        while ex.len() < b && seen.len() < takes {
            let e = &data.train[rng.index(data.train.len())];
            if seen.insert(e.take) {
                ex.push(e);
            }
        }
        let caps: Vec<usize> = ex
            .iter()
            .map(|e| e.captions[rng.index(e.captions.len())])
            .collect();
        let loss = batch_loss(&model.net, data, &ex, &caps, options.temperature, &ad);
        let value = crate::compute::scalar(&loss);
        let grads = GradientsParams::from_grads(loss.backward(), &model.net);
        let warm = ((step + 1) as f64 / 100.0).min(1.0);
        let lr = options.learning_rate * warm * crate::compute::cosine_decay(step, options.steps);
        model.net = optim.step(lr, model.net, grads);
        step += 1;
        window += value;
        window_n += 1;
        if step % options.checkpoint_every.max(1) == 0 || step == options.steps {
            seconds = base_seconds + started.elapsed().as_secs_f64();
            let (top1, top3) = validation_precision(&valid_model(&model), data)?;
            history.push(HistoryPoint {
                step,
                train: window / window_n.max(1) as f32,
                top1,
                top3,
                seconds,
            });
            (window, window_n) = (0.0, 0);
            let st = CheckpointState {
                step,
                rng: rng.uniform().to_bits(),
                options: options.clone(),
                history: history.clone(),
                seconds,
            };
            save(&model, &optim, &st)?;
            rng = Normal::new(st.rng);
        }
        progress(Progress {
            step,
            steps: options.steps,
            loss: value,
            history: &history,
        });
    }
    let st = CheckpointState {
        step,
        rng: rng.uniform().to_bits(),
        options: options.clone(),
        history: history.clone(),
        seconds: base_seconds + started.elapsed().as_secs_f64(),
    };
    save(&model, &optim, &st)?;
    valid_model(&model).save(out)?;
    Ok(history)
}
