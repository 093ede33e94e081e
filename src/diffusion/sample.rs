//! Sampling: DDIM or DDPM over a subset of the training steps, classifier-free guidance, locks (parts of a
//! base motion written into x̂₀ at every step, paper appendix), a callback with x̂₀ at every step, cancel.

use burn::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use super::MotionDiffusion;
use super::model::DenoiserInput;
use super::schedule::{Normal, Schedule, TRAIN_STEPS};
use crate::error::{Error, Result};
use crate::motion::HandleMotion;
use crate::text::TextFeatures;

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Sampler {
    Ddim,
    Ddpm,
}

#[derive(Clone, Debug)]
pub struct SampleOptions {
    pub frames: usize,
    pub steps: usize,
    pub guidance: f32,
    pub seed: u64,
    pub sampler: Sampler,
}

impl Default for SampleOptions {
    fn default() -> Self {
        Self {
            frames: 120,
            steps: 50,
            guidance: 2.5,
            seed: 1,
            sampler: Sampler::Ddim,
        }
    }
}

/// Parts of a base motion kept as they are: `mask[f * F + c]` locks feature `c` of frame `f`.
#[derive(Clone, Debug)]
pub struct Lock {
    pub base: HandleMotion,
    pub mask: Vec<bool>,
}

impl Lock {
    /// Locks every feature of the given handles (their τ and r) on every frame; handle 0 also keeps the
    /// root's global translation and rotation.
    pub fn handles(base: HandleMotion, handles: &[usize]) -> Self {
        let k = base.handle_count;
        let s = HandleMotion::stride(k);
        let n = base.frame_count();
        let mut mask = vec![false; n * s];
        for f in 0..n {
            for &h in handles.iter().filter(|h| **h < k) {
                for c in 0..3 {
                    mask[f * s + 3 * h + c] = true;
                }
                for c in 0..6 {
                    mask[f * s + 3 * k + 6 * h + c] = true;
                }
                if h == 0 {
                    for c in 9 * k..s {
                        mask[f * s + c] = true;
                    }
                }
            }
        }
        Self { base, mask }
    }

    /// Locks whole frames (in-betweening: lock the first and last frames, generate the middle).
    pub fn frames(base: HandleMotion, frames: impl Fn(usize) -> bool) -> Self {
        let s = HandleMotion::stride(base.handle_count);
        let n = base.frame_count();
        let mask = (0..n * s).map(|i| frames(i / s)).collect();
        Self { base, mask }
    }
}

/// What the sampler conditions on.
pub struct Condition<'a> {
    pub text: &'a TextFeatures,
    pub shape: &'a [f32],
}

/// One step's preview: x̂₀ as a motion, with the step number.
pub struct StepPreview<'a> {
    pub step: usize,
    pub steps: usize,
    pub x0: &'a HandleMotion,
}

/// Samples a motion of `options.frames` frames. `on_step` sees x̂₀ after every step; `cancel` stops the
/// sampler between steps with an error.
pub fn sample(
    model: &MotionDiffusion,
    cond: &Condition,
    lock: Option<&Lock>,
    options: &SampleOptions,
    cancel: &AtomicBool,
    mut on_step: impl FnMut(StepPreview<'_>),
) -> Result<HandleMotion> {
    let cfg = &model.meta.config;
    let f = cfg.features();
    let p = cfg.patch;
    if options.frames == 0 || options.frames > cfg.max_frames {
        return Err(Error::invalid(
            "generate",
            format!(
                "{} frames asked, the model makes 1–{} (chain clips for longer motions)",
                options.frames, cfg.max_frames
            ),
        ));
    }
    if cond.shape.len() != cfg.shape_dim || cond.text.dim != cfg.text_dim {
        return Err(Error::invalid(
            "generate",
            format!(
                "conditions of width {} (shape) and {} (text), the model takes {} and {}",
                cond.shape.len(),
                cond.text.dim,
                cfg.shape_dim,
                cfg.text_dim
            ),
        ));
    }
    let n = options.frames.div_ceil(p) * p;
    let frames = options.frames;
    let lock_norm: NormalizedLock = match lock {
        Some(l) => {
            if l.base.handle_count != cfg.handles || l.base.frame_count() < frames {
                return Err(Error::invalid(
                    "locked regeneration",
                    format!(
                        "the base motion has {} frames of {} handles, the request needs {frames} of {}",
                        l.base.frame_count(),
                        l.base.handle_count,
                        cfg.handles
                    ),
                ));
            }
            Some((
                model.normalize(&l.base.data[..frames * f]),
                &l.mask[..frames * f],
                &l.base.data[..frames * f],
            ))
        }
        None => None,
    };
    let device = model.device().clone();
    let schedule = Schedule::cosine(TRAIN_STEPS);
    let ts = schedule.timesteps(options.steps);
    let mut rng = Normal::new(options.seed);
    let mut x = vec![0.0f32; n * f];
    rng.fill(&mut x);
    let l = cond.text.len.min(model.meta.max_text_tokens).max(1);
    let (tok, pad) = cond.text.padded(l);
    // Batch of two: conditional, then unconditional (text masked, shape zero).
    let mut text = tok.clone();
    text.extend(vec![0.0; tok.len()]);
    let mut text_pad = pad.clone();
    text_pad.extend(vec![true; l]);
    let mut shape = cond.shape.to_vec();
    shape.extend(vec![0.0; cond.shape.len()]);
    let tokens = n / p;
    let valid_tokens = frames.div_ceil(p);
    let frame_pad: Vec<bool> = (0..2)
        .flat_map(|_| (0..tokens).map(move |i| i >= valid_tokens))
        .collect();
    let text_t = Tensor::<3>::from_data(TensorData::new(text, [2, l, cfg.text_dim]), &device);
    let text_pad_t = Tensor::<2, Bool>::from_data(TensorData::new(text_pad, [2, l]), &device);
    let shape_t = Tensor::<2>::from_data(TensorData::new(shape, [2, cfg.shape_dim]), &device);
    let frame_pad_t =
        Tensor::<2, Bool>::from_data(TensorData::new(frame_pad, [2, tokens]), &device);
    let mut noise = vec![0.0f32; n * f];
    let mut preview = HandleMotion::new(cfg.handles, crate::rig::FPS);
    for (i, &t) in ts.iter().enumerate() {
        if cancel.load(Ordering::Relaxed) {
            return Err(Error::invalid("generate", "cancelled"));
        }
        let mut both = x.clone();
        both.extend_from_slice(&x);
        let out = model.net.forward(DenoiserInput {
            x_t: Tensor::from_data(TensorData::new(both, [2, n, f]), &device),
            t: vec![t as f32; 2],
            text: text_t.clone(),
            text_pad: text_pad_t.clone(),
            shape: shape_t.clone(),
            frame_pad: frame_pad_t.clone(),
        });
        let v: Vec<f32> = out
            .x0
            .into_data()
            .try_to_vec()
            .map_err(|e| Error::invalid("generate", format!("{e:?}")))?;
        let (c, u) = v.split_at(n * f);
        let mut x0: Vec<f32> = c
            .iter()
            .zip(u)
            .map(|(c, u)| u + options.guidance * (c - u))
            .collect();
        if let Some((base, mask, _)) = &lock_norm {
            for (j, m) in mask.iter().enumerate() {
                if *m {
                    x0[j] = base[j];
                }
            }
        }
        let prev = ts.get(i + 1).copied();
        match options.sampler {
            Sampler::Ddim => schedule.ddim_step(t, prev, &mut x, &x0),
            Sampler::Ddpm => {
                rng.fill(&mut noise);
                schedule.ddpm_step(t, prev, &mut x, &x0, &noise);
            }
        }
        preview.data = model.denormalize(&x0[..frames * f]);
        keep_locked(&mut preview.data, &lock_norm);
        on_step(StepPreview {
            step: i + 1,
            steps: ts.len(),
            x0: &preview,
        });
    }
    let mut data = model.denormalize(&x[..frames * f]);
    keep_locked(&mut data, &lock_norm);
    Ok(HandleMotion {
        handle_count: cfg.handles,
        fps: crate::rig::FPS,
        data,
    })
}

type NormalizedLock<'a> = Option<(Vec<f32>, &'a [bool], &'a [f32])>;

/// Locked features exactly as the base has them (not through normalise → denormalise round-off).
fn keep_locked(data: &mut [f32], lock: &NormalizedLock) {
    if let Some((_, mask, raw)) = lock {
        for (j, m) in mask.iter().enumerate() {
            if *m {
                data[j] = raw[j];
            }
        }
    }
}
