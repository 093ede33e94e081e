//! The one training loop of the four trainers (handle predictor, denoiser, δ head, evaluator), in the
//! manner of burn's learner. The loop owns the step count, the resume from a checkpoint folder, the
//! learning rate (warm-up, cosine decay), the `--minutes` deadline, the cadence of history points (with
//! their validation) and of checkpoints, the history and the progress reports; a [`Trainer`] brings only
//! what is its own: one step on a batch, a history point, its part of the checkpoint state.

use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::error::{Error, Result};

/// What one network's training brings to the loop.
pub trait Trainer {
    type Losses;
    type Point: Serialize + DeserializeOwned;
    /// The trainer's part of the checkpoint's `state.json` (its RNG, its options), written between the
    /// step and the history the loop keeps there.
    type State: Serialize + DeserializeOwned;
    /// Whether `state.json` keeps the seconds trained (the handle predictor's never did).
    const TIMED: bool = true;
    const WARMUP: Warmup = Warmup::None;
    /// Steps between history points; `None`: a point at every checkpoint.
    const POINT_EVERY: Option<usize> = None;
    /// A first point before the first step of a fresh run: the untrained network's validation.
    const POINT_AT_START: bool = false;
    /// A checkpoint before the point's validation too (which is slow).
    const CHECKPOINT_BEFORE_POINT: bool = false;

    /// One step: draws a batch and moves the network down its loss at `step.lr` (see [`descend`]).
    fn step(&mut self, step: Step, optim: &mut ModuleOptimizer) -> Result<Self::Losses>;
    /// The history point at `step` from the losses since the last point (none for the point before the
    /// first step), with the validation of the network as it stands.
    fn point(&mut self, step: usize, window: &[Self::Losses], seconds: f64) -> Result<Self::Point>;
    /// Writes the network as a checkpoint's `model.bpk` (and anything else of its own beside it) and
    /// gives the trainer's part of the state (a trainer that keeps its RNG as a seed draws it first).
    fn save(&mut self, path: &Path) -> Result<Self::State>;
    /// Reads the network of a checkpoint (`model.bpk`) in place of the fresh one, and its part of the state.
    fn load(&mut self, path: &Path, state: Self::State) -> Result<()>;
    /// Called once before the first step, the run `resumed` from a checkpoint or fresh.
    fn begin(&mut self, _resumed: bool) -> Result<()> {
        Ok(())
    }
}

/// One step as the loop hands it to the trainer.
#[derive(Clone, Copy, Debug)]
pub struct Step {
    /// Steps done before this one.
    pub index: usize,
    pub lr: f64,
    /// The warm-up's share of the peak rate (1 after it), for a second optimizer of the trainer's.
    pub warm: f64,
}

/// How the warm-up enters the rate: one schedule rounded two ways, each trainer keeping the rounding
/// its runs were trained with, so that resumed runs get bit-identical rates.
#[derive(Clone, Copy, Debug)]
pub enum Warmup {
    None,
    /// `rate × w × decay`, `w` rising linearly to 1 over this many steps.
    Rate(usize),
    /// `rate × (w × decay)`.
    Factor(usize),
}

/// A run's length, peak learning rate and checkpoint cadence (from the trainer's options).
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    /// Steps of the whole run: a resumed run continues to it, and the rate's decay follows it.
    pub steps: usize,
    pub learning_rate: f64,
    /// Steps between checkpoints (there is one at the last step too).
    pub checkpoint_every: usize,
}

impl Schedule {
    pub fn new(steps: usize, learning_rate: f64, checkpoint_every: usize) -> Self {
        Self {
            steps,
            learning_rate,
            checkpoint_every,
        }
    }

    /// The step after `index` steps: the warm-up, then cosine decay to 10 %.
    pub fn at(&self, index: usize, warmup: Warmup) -> Step {
        let decay = cosine_decay(index, self.steps);
        let warm = |n: usize| ((index + 1) as f64 / n as f64).min(1.0);
        let (lr, warm) = match warmup {
            Warmup::None => (self.learning_rate * decay, 1.0),
            Warmup::Rate(n) => (self.learning_rate * warm(n) * decay, warm(n)),
            Warmup::Factor(n) => (self.learning_rate * (warm(n) * decay), warm(n)),
        };
        Step { index, lr, warm }
    }
}

/// The learning-rate factor at `step` of `steps`: cosine decay from 1 to 10 %.
fn cosine_decay(step: usize, steps: usize) -> f64 {
    let frac = step as f64 / steps.max(1) as f64;
    0.1 + 0.9 * 0.5 * (1.0 + (std::f64::consts::PI * frac).cos())
}

/// A progress report, after every step.
pub struct Progress<'a, L, P> {
    pub step: usize,
    pub steps: usize,
    /// The losses of the steps since the point before this step, this step's last.
    pub window: &'a [L],
    pub history: &'a [P],
}

#[derive(Debug)]
pub struct Run<P> {
    /// Steps done, over every invocation.
    pub step: usize,
    pub history: Vec<P>,
    /// Seconds trained over every invocation, as of the last checkpoint.
    pub seconds: f64,
}

/// Moves `net` one step of `optim` at `lr` down the gradient of `loss`.
pub fn descend<M: burn::module::Module>(
    net: &mut M,
    loss: Tensor<1>,
    optim: &mut ModuleOptimizer,
    lr: f64,
) {
    let grads = GradientsParams::from_grads(loss.backward(), net);
    // burn's step takes the module by value; the clone shares its tensors.
    *net = optim.step(lr, net.clone(), grads);
}

/// Trains until `schedule.steps` or `deadline`, resuming from the checkpoint in `ckpt` when there is one,
/// and writes a checkpoint at the end, where a stopped run resumes. The caller writes the weights.
pub fn run<T: Trainer>(
    trainer: &mut T,
    schedule: &Schedule,
    ckpt: &Path,
    deadline: Option<Instant>,
    mut progress: impl FnMut(Progress<'_, T::Losses, T::Point>),
) -> Result<Run<T::Point>> {
    let mut optim: ModuleOptimizer = AdamConfig::new().init();
    let resumed = resume(ckpt, trainer, &mut optim)?;
    trainer.begin(resumed.is_some())?;
    let mut run = resumed.unwrap_or(Run {
        step: 0,
        history: Vec::new(),
        seconds: 0.0,
    });
    let (started, base_seconds) = (Instant::now(), run.seconds);
    if T::POINT_AT_START && run.history.is_empty() {
        run.history.push(trainer.point(0, &[], run.seconds)?);
    }
    let every = schedule.checkpoint_every.max(1);
    let mut window = Vec::new();
    while run.step < schedule.steps && deadline.is_none_or(|d| Instant::now() < d) {
        window.push(trainer.step(schedule.at(run.step, T::WARMUP), &mut optim)?);
        run.step += 1;
        let checkpoint = run.step % every == 0 || run.step == schedule.steps;
        if checkpoint {
            run.seconds = base_seconds + started.elapsed().as_secs_f64();
            if T::CHECKPOINT_BEFORE_POINT {
                write_checkpoint(ckpt, trainer, &optim, &run)?;
            }
        }
        let point = T::POINT_EVERY.map_or(checkpoint, |n| run.step % n == 0);
        if point {
            run.history
                .push(trainer.point(run.step, &window, run.seconds)?);
        }
        if checkpoint {
            write_checkpoint(ckpt, trainer, &optim, &run)?;
        }
        progress(Progress {
            step: run.step,
            steps: schedule.steps,
            window: &window,
            history: &run.history,
        });
        if point {
            window.clear();
        }
    }
    run.seconds = base_seconds + started.elapsed().as_secs_f64();
    write_checkpoint(ckpt, trainer, &optim, &run)?;
    Ok(run)
}

/// Where a training run keeps its checkpoint: `<out>.ckpt/` holding `model.bpk` (+ `.json`), `optim.bpk`
/// and `state.json`.
pub fn checkpoint_dir(out: &Path) -> PathBuf {
    let mut p = out.as_os_str().to_owned();
    p.push(".ckpt");
    PathBuf::from(p)
}

/// A checkpoint's `state.json`.
#[derive(Serialize, Deserialize)]
struct State<S, H> {
    step: usize,
    #[serde(flatten)]
    own: S,
    history: H,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    seconds: Option<f64>,
}

/// When `<ckpt>/state.json` exists: the state, then the network, then the optimizer state into `optim`,
/// and the run they stand at; `None` (and `optim` untouched) when there is no checkpoint.
fn resume<T: Trainer>(
    ckpt: &Path,
    trainer: &mut T,
    optim: &mut ModuleOptimizer,
) -> Result<Option<Run<T::Point>>> {
    let path = ckpt.join("state.json");
    if !path.is_file() {
        return Ok(None);
    }
    let state: State<T::State, Vec<T::Point>> =
        serde_json::from_slice(&crate::error::read_file(&path)?)
            .map_err(|e| Error::format(&path, "checkpoint", e.to_string()))?;
    trainer.load(&ckpt.join("model.bpk"), state.own)?;
    // burn's load consumes the optimizer; the one given is still fresh here, so its clone is cheap.
    *optim = load_optimizer(optim.clone(), &ckpt.join("optim.bpk"))?;
    tracing::info!("resumed from {} at step {}", ckpt.display(), state.step);
    Ok(Some(Run {
        step: state.step,
        history: state.history,
        seconds: state.seconds.unwrap_or(0.0),
    }))
}

/// Writes a checkpoint: the network, the optimizer, then the state — last, so a folder whose state is
/// readable holds a whole checkpoint. Each file is written through a temporary file and a rename.
fn write_checkpoint<T: Trainer>(
    ckpt: &Path,
    trainer: &mut T,
    optim: &ModuleOptimizer,
    run: &Run<T::Point>,
) -> Result<()> {
    std::fs::create_dir_all(ckpt).map_err(|e| Error::Write {
        path: ckpt.to_path_buf(),
        source: e,
    })?;
    let state = State {
        step: run.step,
        own: trainer.save(&ckpt.join("model.bpk"))?,
        history: &run.history,
        seconds: T::TIMED.then_some(run.seconds),
    };
    save_optimizer(optim, &ckpt.join("optim.bpk"))?;
    let json = serde_json::to_vec(&state)
        .map_err(|e| Error::invalid("saving the checkpoint state", e.to_string()))?;
    crate::error::write_atomic(&ckpt.join("state.json"), &json)
}

/// An optimizer state file loaded into `optim`.
pub fn load_optimizer(optim: ModuleOptimizer, path: &Path) -> Result<ModuleOptimizer> {
    optim
        .load(path)
        .map_err(|e| Error::format(path, "optimizer state", e.to_string()))
}

/// Writes an optimizer state file through a temporary file and a rename.
pub fn save_optimizer(optim: &ModuleOptimizer, path: &Path) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    optim
        .save(&tmp)
        .map_err(|e| Error::invalid("saving the optimizer", e.to_string()))?;
    std::fs::rename(&tmp, path).map_err(|e| Error::Write {
        path: path.to_path_buf(),
        source: e,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A trainer without a network: its "loss" is the step index, its RNG a counter; `SPARSE`, it takes
    /// a first point and one every 2 steps.
    struct Counter<const SPARSE: bool> {
        rng: u64,
        rates: Vec<(usize, f64)>,
        resumed: Option<bool>,
    }

    #[derive(Serialize, Deserialize)]
    struct CounterState {
        rng: u64,
    }

    impl<const SPARSE: bool> Trainer for Counter<SPARSE> {
        type Losses = f32;
        /// Step, sum and count of the window.
        type Point = (usize, f32, usize);
        type State = CounterState;
        const POINT_AT_START: bool = SPARSE;
        const POINT_EVERY: Option<usize> = if SPARSE { Some(2) } else { None };

        fn step(&mut self, step: Step, _: &mut ModuleOptimizer) -> Result<f32> {
            self.rng += 1;
            self.rates.push((step.index, step.lr));
            Ok(step.index as f32)
        }
        fn point(&mut self, step: usize, window: &[f32], _: f64) -> Result<Self::Point> {
            Ok((step, sum(window), window.len()))
        }
        fn save(&mut self, path: &Path) -> Result<CounterState> {
            crate::error::write_atomic(path, b"counter")?;
            Ok(CounterState { rng: self.rng })
        }
        fn load(&mut self, path: &Path, state: CounterState) -> Result<()> {
            self.rng = state.rng;
            crate::error::read_file(path).map(|_| ())
        }
        fn begin(&mut self, resumed: bool) -> Result<()> {
            self.resumed = Some(resumed);
            Ok(())
        }
    }

    fn sum(window: &[f32]) -> f32 {
        window.iter().fold(0.0, |s, l| s + l)
    }

    fn counter<const SPARSE: bool>() -> Counter<SPARSE> {
        Counter {
            rng: 0,
            rates: Vec::new(),
            resumed: None,
        }
    }

    fn state_json(ckpt: &Path) -> String {
        String::from_utf8(crate::error::read_file(&ckpt.join("state.json")).unwrap_or_default())
            .unwrap_or_default()
    }

    #[test]
    fn points_and_checkpoints_follow_their_cadence_and_a_run_resumes_where_it_stopped() {
        let dir = tempfile::tempdir().expect("tempdir");
        let ckpt = checkpoint_dir(&dir.path().join("c.bpk"));
        let schedule = Schedule::new(4, 1.0, 3);
        let mut reports = Vec::new();
        let mut first = counter::<false>();
        let run = run(&mut first, &schedule, &ckpt, None, |p| {
            reports.push((p.step, sum(p.window), p.history.len()))
        })
        .expect("run");
        // A point at every checkpoint and at the last step; the report after a point sees it and the
        // steps it took in.
        assert_eq!(run.history, vec![(3, 3.0, 3), (4, 3.0, 1)]);
        assert_eq!(
            reports,
            vec![(1, 0.0, 0), (2, 1.0, 0), (3, 3.0, 1), (4, 3.0, 2)]
        );
        assert_eq!(first.resumed, Some(false));
        let state = state_json(&ckpt);
        assert!(
            state.starts_with(r#"{"step":4,"rng":4,"history":[[3,3.0,3],[4,3.0,1]],"seconds":"#),
            "{state}"
        );
        // Asked for more steps, the run continues from its checkpoint, its decay stretched to the new count.
        let longer = Schedule::new(7, 1.0, 3);
        let mut second = counter::<false>();
        let run = super::run(&mut second, &longer, &ckpt, None, |_| {}).expect("resume");
        assert_eq!(second.resumed, Some(true));
        assert_eq!(second.rng, 7);
        assert_eq!(
            second.rates.iter().map(|r| r.0).collect::<Vec<_>>(),
            vec![4, 5, 6]
        );
        assert_eq!(second.rates[0].1, cosine_decay(4, 7));
        assert_eq!(run.step, 7);
        assert_eq!(
            run.history.iter().map(|p| p.0).collect::<Vec<_>>(),
            vec![3, 4, 6, 7]
        );
    }

    #[test]
    fn the_warm_up_rises_to_the_peak_then_the_rate_decays_to_a_tenth() {
        let s = Schedule::new(1000, 2e-4, 10);
        assert!((s.at(0, Warmup::None).lr - 2e-4).abs() < 1e-12);
        assert!((s.at(999, Warmup::None).lr - 2e-5).abs() < 1e-9);
        let a = s.at(9, Warmup::Rate(100));
        assert_eq!((a.warm, a.lr), (0.1, 2e-4 * 0.1 * cosine_decay(9, 1000)));
        let b = s.at(9, Warmup::Factor(200));
        assert_eq!(
            (b.warm, b.lr),
            (0.05, 2e-4 * (0.05 * cosine_decay(9, 1000)))
        );
        assert_eq!(s.at(500, Warmup::Factor(200)).warm, 1.0);
    }

    #[test]
    fn a_passed_deadline_still_checkpoints_and_a_first_point_comes_before_the_first_step() {
        let dir = tempfile::tempdir().expect("tempdir");
        let ckpt = checkpoint_dir(&dir.path().join("c.bpk"));
        let schedule = Schedule::new(5, 1.0, 10);
        let mut t = counter::<true>();
        let run = run(&mut t, &schedule, &ckpt, Some(Instant::now()), |_| {}).expect("run");
        assert_eq!((run.step, run.history), (0, vec![(0, 0.0, 0)]));
        assert!(state_json(&ckpt).starts_with(r#"{"step":0,"rng":0,"history":[[0,0.0,0]]"#));
        // Resumed, the first point is not taken again; points every 2 steps, none at the last.
        let run = super::run(&mut counter::<true>(), &schedule, &ckpt, None, |_| {}).expect("run");
        assert_eq!(
            run.history.iter().map(|p| p.0).collect::<Vec<_>>(),
            vec![0, 2, 4]
        );
    }
}
