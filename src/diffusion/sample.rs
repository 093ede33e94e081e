//! Sampling: DDIM or DDPM over a subset of the training steps, classifier-free guidance, locks (parts of a
//! base motion written into x̂₀ at every step, paper appendix), a callback with x̂₀ at every step, cancel.

use burn::prelude::*;
use std::sync::atomic::{AtomicBool, Ordering};

use super::MotionDiffusion;
use super::model::DenoiserInput;
use super::schedule::{Normal, Schedule, TRAIN_STEPS};
use crate::error::{Error, Result};
use crate::motion::{Articulation, HandleMotion};
use crate::text::TextFeatures;

/// Where the sampler closes the joints between handles that share vertices (`motion::articulate`), when
/// a request gives its rig's [`Articulation`].
///
/// `EveryStep` is the default by measurement (`tapmo tearing`, `docs/EVAL.md`, session 11): unseen
/// characters' median torn edges 15.0 % open, 10.8 % final, 7.9 % every step with the shipped rig and
/// denoiser (bundled 6.3 % final, 4.2 % every step); the session-9 pair also drops to 7.9 % every step.
/// With the session-7 rig and model every step had been the worst (17 % against 14 % final).
///
/// `Auto` (the default since session 19) is every step, except on a rig with chains (a neck or tail that
/// one handle holds in the network's rig, [`crate::handles::chains`]): there the closing at every step
/// runs away — a long part turned about its middle needs translations far outside any the network
/// learned to stay attached, it builds on them, and the Apatosaurus spins and stands up (9.2 % torn;
/// closed at the end, 2.9 %). Measured over three seeds on the 8 unseen characters with chains: mean
/// torn 2.37 → 1.37 %, worst 8.2 → 3.0 % (`docs/EVAL.md`, session 19).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Articulate {
    /// Never: the motion as the network makes it.
    Off,
    /// On the finished motion (after the temporal filter) and on each streamed preview.
    Final,
    /// On x̂₀ at every denoising step, so later steps build on closed joints, and on the finished motion.
    EveryStep,
    /// [`Articulate::EveryStep`], or [`Articulate::Final`] for a rig with chains ([`Articulate::for_rig`])
    /// or free shoulders ([`Articulate::every_step_for`], by the request's closing).
    #[default]
    Auto,
}

impl Articulate {
    /// The mode for a rig: [`Articulate::Auto`] is [`Articulate::Final`] on a rig with chains (which
    /// the sampler's folded rig no longer shows); elsewhere it stays `Auto`, for the sampler to resolve
    /// per request by its closing ([`Articulate::every_step_for`]).
    pub fn for_rig(self, has_chains: bool) -> Self {
        match self {
            Self::Auto if has_chains => Self::Final,
            other => other,
        }
    }

    /// Whether x̂₀ is closed at every step (an unresolved `Auto` counts as every step: the sampler's own
    /// rigs, the motion data's bodies, carry no chains).
    fn every_step(self) -> bool {
        matches!(self, Self::EveryStep | Self::Auto)
    }

    /// Whether a request closed by `articulation` is closed at every step: `Auto` closes at the end
    /// only where the shoulders are looser than the other joints ([`Articulation::frees_shoulders`]).
    /// There a hand raised freely off a chest whose other joints are held at every step lays the body
    /// down: on the denoiser's own training bodies 44 of 48 left-hand raises fell (the torso past 45°),
    /// none closed at the end, with more hands above the head (16 | 15 → 23 | 20 of 48) and faster
    /// walks and runs (`docs/EVAL.md`, session 29).
    pub fn every_step_for(self, articulation: Option<&Articulation>) -> bool {
        match self {
            Self::Auto => !articulation.is_some_and(Articulation::frees_shoulders),
            other => other.every_step(),
        }
    }
}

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
    /// The noise levels (shares of the training steps, low to high) where [`SampleOptions::guidance`]
    /// applies; elsewhere the conditional prediction alone (guidance 1) is used. `[0, 1]`: everywhere.
    pub guidance_interval: [f32; 2],
    pub seed: u64,
    pub sampler: Sampler,
    /// σ in frames of the temporal filter applied to the result (`motion::smooth`; locked features are
    /// kept exactly); 0 turns it off.
    pub smoothing: f32,
    /// Adds the δ head's adaptation (paper §3.2) to the unlocked handles, when the model has a trained
    /// one (`DiffusionMeta::adaptation`). Off by default: with the shipped head it lowers ARAP a little
    /// but costs most of the text–motion quality (`docs/EVAL.md`).
    pub adaptation: bool,
    /// Closing the joints between handles (needs the request's articulation).
    pub articulate: Articulate,
    /// How the joints are closed: anchor, closing, bend limit.
    pub joints: crate::motion::articulate::JointOptions,
}

impl Default for SampleOptions {
    fn default() -> Self {
        Self {
            frames: 120,
            steps: 50,
            guidance: crate::project::DEFAULT_GUIDANCE,
            guidance_interval: [0.0, 1.0],
            seed: 1,
            sampler: Sampler::Ddim,
            smoothing: crate::motion::smooth::DEFAULT_SIGMA,
            adaptation: false,
            articulate: Articulate::default(),
            joints: Default::default(),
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
    /// The joints of the rig the motion is for (in the networks' units).
    pub articulation: Option<&'a Articulation>,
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
    let request = Request {
        text: cond.text,
        shape: cond.shape,
        lock,
        frames: options.frames,
        seed: options.seed,
        articulation: cond.articulation,
    };
    let mut out = sample_batch(model, &[request], options, cancel, Some(&mut on_step))?;
    out.pop()
        .ok_or_else(|| Error::invalid("generate", "the sampler returned nothing"))
}

/// One motion of a batch: its conditions, optional lock, length and seed.
pub struct Request<'a> {
    pub text: &'a TextFeatures,
    pub shape: &'a [f32],
    pub lock: Option<&'a Lock>,
    pub frames: usize,
    pub seed: u64,
    /// The joints of the rig the motion is for (in the networks' units); `None` leaves them open.
    pub articulation: Option<&'a Articulation>,
}

/// Samples several motions in one batch (evaluation makes thousands); `options.frames` and `options.seed`
/// are ignored, each request has its own. Each request draws its noise from its own seed, so a motion does
/// not depend on what else is in the batch. `on_step` previews request 0.
pub fn sample_batch(
    model: &MotionDiffusion,
    requests: &[Request],
    options: &SampleOptions,
    cancel: &AtomicBool,
    on_step: Option<&mut dyn FnMut(StepPreview<'_>)>,
) -> Result<Vec<HandleMotion>> {
    let raw = sample_raw(model, requests, options, cancel, on_step)?;
    Ok(requests
        .iter()
        .zip(raw)
        .map(|(r, s)| {
            let f = s.motion.data.len();
            let keep = r.lock.map(|l| &l.mask[..f]);
            let mut m = s.motion;
            if options.adaptation
                && let Some(delta) = &s.delta
            {
                add_delta(&mut m, delta, keep);
            }
            let m = crate::motion::smooth::smooth(&m, options.smoothing, keep);
            match r.articulation {
                Some(a) if options.articulate != Articulate::Off => a.project(&m, keep),
                _ => m,
            }
        })
        .collect())
}

/// A sampled motion before the adaptation and the temporal filter.
pub struct Sampled {
    /// Locked features hold the base's values exactly.
    pub motion: HandleMotion,
    /// The δ head's output at the last step (frames × K, body heights), when the model has a trained one.
    pub delta: Option<Vec<glam::Vec3>>,
}

/// δ added to the local translations, except where a lock keeps the translation.
pub fn add_delta(motion: &mut HandleMotion, delta: &[glam::Vec3], keep: Option<&[bool]>) {
    let s = HandleMotion::stride(motion.handle_count);
    crate::motion::adapt::apply_delta_where(motion, delta, |f, h| {
        keep.is_some_and(|m| m.get(f * s + 3 * h).copied().unwrap_or(false))
    });
}

/// [`sample_batch`] without the finishing touches: the motions as the sampler ends them, and δ apart.
pub fn sample_raw(
    model: &MotionDiffusion,
    requests: &[Request],
    options: &SampleOptions,
    cancel: &AtomicBool,
    mut on_step: Option<&mut dyn FnMut(StepPreview<'_>)>,
) -> Result<Vec<Sampled>> {
    let cfg = &model.meta.config;
    let f = cfg.features();
    let p = cfg.patch;
    let mut locks: Vec<NormalizedLock> = Vec::with_capacity(requests.len());
    for r in requests {
        check_request(model, r)?;
        locks.push(r.lock.map(|l| {
            (
                model.normalize(&l.base.data[..r.frames * f]),
                &l.mask[..r.frames * f],
                &l.base.data[..r.frames * f],
            )
        }));
    }
    let b = requests.len();
    if b == 0 {
        return Ok(Vec::new());
    }
    let device = model.device().clone();
    let schedule = Schedule::cosine(TRAIN_STEPS);
    let ts = schedule.timesteps(options.steps);
    let n = requests
        .iter()
        .map(|r| r.frames)
        .max()
        .unwrap_or(1)
        .div_ceil(p)
        * p;
    let tokens = n / p;
    let mut rngs: Vec<Normal> = requests.iter().map(|r| Normal::new(r.seed)).collect();
    // Each motion's state is its own padded length: the same numbers as when sampled alone.
    let mut xs: Vec<Vec<f32>> = requests
        .iter()
        .zip(&mut rngs)
        .map(|(r, rng)| {
            let mut x = vec![0.0f32; r.frames.div_ceil(p) * p * f];
            rng.fill(&mut x);
            x
        })
        .collect();
    let l = requests
        .iter()
        .map(|r| r.text.len.min(model.meta.max_text_tokens))
        .max()
        .unwrap_or(1)
        .max(1);
    // Rows 0..b conditional, b..2b unconditional (text masked, shape zero).
    let mut text = vec![0.0f32; 2 * b * l * cfg.text_dim];
    let mut text_pad = vec![true; 2 * b * l];
    let mut shape = vec![0.0f32; 2 * b * cfg.shape_dim];
    let mut frame_pad = vec![true; 2 * b * tokens];
    for (i, r) in requests.iter().enumerate() {
        let (tok, pad) = r.text.padded(l);
        text[i * l * cfg.text_dim..(i + 1) * l * cfg.text_dim].copy_from_slice(&tok);
        text_pad[i * l..(i + 1) * l].copy_from_slice(&pad);
        shape[i * cfg.shape_dim..(i + 1) * cfg.shape_dim].copy_from_slice(r.shape);
        for half in 0..2 {
            let row = (half * b + i) * tokens;
            frame_pad[row..row + r.frames.div_ceil(p)].fill(false);
        }
    }
    let text_t = Tensor::<3>::from_data(TensorData::new(text, [2 * b, l, cfg.text_dim]), &device);
    let text_pad_t = Tensor::<2, Bool>::from_data(TensorData::new(text_pad, [2 * b, l]), &device);
    let shape_t = Tensor::<2>::from_data(TensorData::new(shape, [2 * b, cfg.shape_dim]), &device);
    let frame_pad_t =
        Tensor::<2, Bool>::from_data(TensorData::new(frame_pad, [2 * b, tokens]), &device);
    // Where the bend limits hold on the finished motion only, the steps close without them; a motion
    // closed at the end only (its streamed preview too) is closed as the result will be.
    let every_step: Vec<bool> = requests
        .iter()
        .map(|r| options.articulate.every_step_for(r.articulation))
        .collect();
    let step_closings: Vec<Option<Articulation>> = requests
        .iter()
        .zip(&every_step)
        .map(|(r, &every)| {
            (r.articulation)
                .filter(|_| every)
                .and_then(Articulation::step_closing)
        })
        .collect();
    let mut preview = HandleMotion::new(cfg.handles, crate::rig::FPS);
    let mut input = vec![0.0f32; 2 * b * n * f];
    let mut deltas: Option<Vec<f32>> = None;
    for (step, &t) in ts.iter().enumerate() {
        if cancel.load(Ordering::Relaxed) {
            return Err(Error::invalid("generate", "cancelled"));
        }
        for (i, x) in xs.iter().enumerate() {
            input[i * n * f..i * n * f + x.len()].copy_from_slice(x);
            input[(b + i) * n * f..(b + i) * n * f + x.len()].copy_from_slice(x);
        }
        let last = step + 1 == ts.len();
        let out = model.net.forward(DenoiserInput {
            x_t: Tensor::from_data(TensorData::new(input.clone(), [2 * b, n, f]), &device),
            t: vec![t as f32; 2 * b],
            text: text_t.clone(),
            text_pad: text_pad_t.clone(),
            shape: shape_t.clone(),
            frame_pad: frame_pad_t.clone(),
        });
        if last && model.meta.adaptation.is_some() {
            let d: Vec<f32> = out
                .delta
                .clone()
                .into_data()
                .try_to_vec()
                .map_err(|e| Error::invalid("generate", format!("{e:?}")))?;
            deltas = Some(d);
        }
        let v: Vec<f32> = out
            .x0
            .into_data()
            .try_to_vec()
            .map_err(|e| Error::invalid("generate", format!("{e:?}")))?;
        let prev = ts.get(step + 1).copied();
        let level = t as f32 / TRAIN_STEPS as f32;
        let [lo, hi] = options.guidance_interval;
        let guidance = if (lo..=hi).contains(&level) {
            options.guidance
        } else {
            1.0
        };
        for (i, r) in requests.iter().enumerate() {
            let x = &mut xs[i];
            let c = &v[i * n * f..i * n * f + x.len()];
            let u = &v[(b + i) * n * f..(b + i) * n * f + x.len()];
            let mut x0: Vec<f32> = c
                .iter()
                .zip(u)
                .map(|(c, u)| u + guidance * (c - u))
                .collect();
            if let Some((base, mask, _)) = &locks[i] {
                for (j, m) in mask.iter().enumerate() {
                    if *m {
                        x0[j] = base[j];
                    }
                }
            }
            let articulation = (step_closings[i].as_ref().or(r.articulation))
                .filter(|_| options.articulate != Articulate::Off);
            // x̂₀ with closed joints, in motion units; `None` when this step leaves x̂₀ as it is.
            let mut closed: Option<Vec<f32>> = None;
            if let Some(a) = articulation
                && (every_step[i] || (i == 0 && on_step.is_some()))
            {
                let mut m = HandleMotion {
                    handle_count: cfg.handles,
                    fps: crate::rig::FPS,
                    data: model.denormalize(&x0[..r.frames * f]),
                };
                keep_locked(&mut m.data, &locks[i]);
                let mask = locks[i].as_ref().map(|(_, mask, _)| *mask);
                let m = a.project(&m, mask);
                if every_step[i] {
                    x0[..r.frames * f].copy_from_slice(&model.normalize(&m.data));
                }
                closed = Some(m.data);
            }
            match options.sampler {
                Sampler::Ddim => schedule.ddim_step(t, prev, x, &x0),
                Sampler::Ddpm => {
                    let mut noise = vec![0.0f32; x.len()];
                    rngs[i].fill(&mut noise);
                    schedule.ddpm_step(t, prev, x, &x0, &noise);
                }
            }
            if i == 0
                && let Some(cb) = on_step.as_mut()
            {
                preview.data = match closed.take() {
                    Some(d) => d,
                    None => {
                        let mut d = model.denormalize(&x0[..r.frames * f]);
                        keep_locked(&mut d, &locks[0]);
                        d
                    }
                };
                cb(StepPreview {
                    step: step + 1,
                    steps: ts.len(),
                    x0: &preview,
                });
            }
        }
    }
    let k = cfg.handles;
    Ok(requests
        .iter()
        .enumerate()
        .zip(&xs)
        .zip(&locks)
        .map(|(((i, r), x), lock)| {
            let mut data = model.denormalize(&x[..r.frames * f]);
            keep_locked(&mut data, lock);
            // Conditional rows only: the unconditional pass never saw the shape.
            let delta = deltas.as_ref().map(|d| {
                let row = &d[i * n * 3 * k..(i * n + r.frames) * 3 * k];
                row.chunks_exact(3)
                    .map(|c| glam::Vec3::new(c[0], c[1], c[2]) * super::model::DELTA_UNIT)
                    .collect()
            });
            Sampled {
                motion: HandleMotion {
                    handle_count: k,
                    fps: crate::rig::FPS,
                    data,
                },
                delta,
            }
        })
        .collect())
}

fn check_request(model: &MotionDiffusion, r: &Request) -> Result<()> {
    let cfg = &model.meta.config;
    if r.frames == 0 || r.frames > cfg.max_frames {
        return Err(Error::invalid(
            "generate",
            format!(
                "{} frames asked, the model makes 1–{} (chain clips for longer motions)",
                r.frames, cfg.max_frames
            ),
        ));
    }
    if r.shape.len() != cfg.shape_dim || r.text.dim != cfg.text_dim {
        return Err(Error::invalid(
            "generate",
            format!(
                "conditions of width {} (shape) and {} (text), the model takes {} and {}",
                r.shape.len(),
                r.text.dim,
                cfg.shape_dim,
                cfg.text_dim
            ),
        ));
    }
    if let Some(l) = r.lock
        && (l.base.handle_count != cfg.handles || l.base.frame_count() < r.frames)
    {
        return Err(Error::invalid(
            "locked regeneration",
            format!(
                "the base motion has {} frames of {} handles, the request needs {} of {}",
                l.base.frame_count(),
                l.base.handle_count,
                r.frames,
                cfg.handles
            ),
        ));
    }
    Ok(())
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

#[cfg(test)]
mod tests {
    use super::Articulate;

    #[test]
    fn auto_closes_every_step_unless_the_shoulders_are_free() {
        // Without an articulation (nothing to free), `Auto` is every step; the fixed modes are
        // what they say. A rig with free shoulders: `motion::articulate`'s shoulder test.
        assert!(Articulate::Auto.every_step_for(None));
        assert!(Articulate::EveryStep.every_step_for(None));
        assert!(!Articulate::Final.every_step_for(None));
        assert!(!Articulate::Off.every_step_for(None));
    }
}
