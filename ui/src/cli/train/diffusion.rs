//! `tapmo train diffusion`: the denoiser on a handle-motion cache built by `tapmo data build`.

use anyhow::Context;
use std::path::PathBuf;
use std::time::Instant;

use crate::cli::args::DeviceArg;
use tapmo::data::cache::Cache;
use tapmo::diffusion::DenoiserConfig;
use tapmo::diffusion::train::{TrainData, TrainOptions, train};
use tapmo::text::{MiniLm, TextEncoder};

#[derive(clap::Args)]
pub struct DiffusionArgs {
    #[arg(long)]
    pub cache: PathBuf,
    #[arg(long, default_value = "assets/models/diffusion.bpk")]
    pub out: PathBuf,
    /// Total steps of the run (a resumed run continues to this count; the learning rate follows it).
    #[arg(long, default_value_t = 20000)]
    pub steps: usize,
    /// Stop (with a checkpoint) after this many minutes of this invocation.
    #[arg(long)]
    pub minutes: Option<f64>,
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    #[arg(long, default_value_t = 128)]
    pub d_model: usize,
    #[arg(long, default_value_t = 4)]
    pub layers: usize,
    /// Frames per transformer token.
    #[arg(long, default_value_t = 4)]
    pub patch: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
    pub device: DeviceArg,
    /// Weight ν_h of the spring loss L_h on adjacent limb handles (0: off; the paper uses 0.001).
    #[arg(long, default_value_t = 0.0)]
    pub spring_weight: f32,
    /// Weight ν_j of the joint loss L_j: the two sides of each joint of the sampler's joint tree land
    /// together (0: off; L_j is in squared body heights, so a gap of 1 % of height costs ν_j · 1e-4).
    #[arg(long, default_value_t = 0.0)]
    pub joint_weight: f32,
    /// Weight ν_f of the foot loss L_f: the soles' velocities as the data's, and still where the
    /// data's stand (0: off; in squared heights per second).
    #[arg(long, default_value_t = 0.0)]
    pub foot_weight: f32,
    /// Weight ν_a of the adversarial loss L_a on driven arm vertices (0: off; the paper uses 0.1).
    #[arg(long, default_value_t = 0.0)]
    pub adversarial_weight: f32,
    /// Start a new run from these weights (a fine-tune); a run with a checkpoint resumes instead.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Let `--init` weights trained on another cache (another rig, other bodies) start the run: the
    /// network learns this cache's feature statistics from there, instead of being refused.
    #[arg(long, requires = "init")]
    pub init_from_other_cache: bool,
    /// Normalise this cache's windows with the `--init` weights' own feature statistics, so that a
    /// fine-tune starts exactly where those weights are (a cache rebuilt by the same command has
    /// statistics a little apart, which `--init-from-other-cache` would make the network learn anew).
    #[arg(long, requires = "init", conflicts_with = "init_from_other_cache")]
    pub init_statistics: bool,
    /// Peak learning rate (Adam; warm-up over 200 steps, then cosine decay to 10 %).
    #[arg(long, default_value_t = 2e-4)]
    pub learning_rate: f64,
    /// Close every window's joints as the sampler does (its default joint options) before training:
    /// the network learns motions whose handles meet, as sampling will make them.
    #[arg(long)]
    pub closed_targets: bool,
}

pub fn run(a: DiffusionArgs) -> anyhow::Result<()> {
    let device = tapmo::compute::device(a.device.into())?;
    let losses = tapmo::diffusion::losses::LossWeights {
        spring: a.spring_weight,
        adversarial: a.adversarial_weight,
        joint: a.joint_weight,
        feet: a.foot_weight,
    };
    let t0 = Instant::now();
    let (cache, encoder, mut data) = load_training(&a.cache)?;
    if a.init_statistics
        && let Some(init) = &a.init
    {
        let from = tapmo::diffusion::MotionDiffusion::load(init, &device)?;
        data.renormalise(&from.meta.mean, &from.meta.std)
            .with_context(|| {
                format!("normalising {} with {}", a.cache.display(), init.display())
            })?;
    }
    if a.closed_targets {
        let changed =
            data.close_joints(&cache, &tapmo::motion::articulate::JointOptions::default())?;
        eprintln!("\njoints closed on {changed} windows");
    }
    eprintln!(
        "\n{} training windows, {:.0} s to load and encode captions",
        data.train_len(),
        t0.elapsed().as_secs_f64()
    );
    let config = DenoiserConfig::new()
        .with_handles(cache.index.handle_count)
        .with_d_model(a.d_model)
        .with_layers(a.layers)
        .with_d_ff(4 * a.d_model)
        .with_patch(a.patch)
        .with_text_dim(encoder.dim());
    let options = TrainOptions {
        steps: a.steps,
        batch: a.batch,
        seed: a.seed,
        losses,
        init: a.init.clone(),
        init_from_other_cache: a.init_from_other_cache,
        learning_rate: a.learning_rate,
        closed_targets: a.closed_targets,
        ..Default::default()
    };
    if losses.spring > 0.0
        && let Some(floor) = tapmo::diffusion::train::spring_of_data(&data)
    {
        eprintln!("L_h of the validation windows' own motions: {floor:.4}");
    }
    if losses.joint > 0.0
        && let Some(floor) = tapmo::diffusion::train::joint_of_data(&data)
    {
        eprintln!(
            "L_j of the validation windows' own motions: {floor:.3e} (RMS gap {:.2} % of height)",
            100.0 * floor.sqrt()
        );
    }
    let history = crate::cli::progress::train(
        a.steps,
        a.minutes,
        |deadline, report| train(&data, config, options, &a.out, deadline, &device, report),
        |p| {
            let val = p.history.last().and_then(|h| h.validation);
            let val = val.map(|v| format!(", validation {v:.4}"));
            let motion = tapmo::diffusion::train::mean(p.window, |l| l.motion);
            let joint = tapmo::diffusion::train::mean(p.window, |l| l.joint);
            let joint = (joint > 0.0).then(|| format!(", L_j {joint:.3e}"));
            let feet = tapmo::diffusion::train::mean(p.window, |l| l.feet);
            let feet = (feet > 0.0).then(|| format!(", L_f {feet:.4}"));
            Some(format!(
                "L_m {motion:.4}{}{}{}",
                val.unwrap_or_default(),
                joint.unwrap_or_default(),
                feet.unwrap_or_default()
            ))
        },
    )?;
    let mut report = String::from(
        "# Diffusion training history\n\n| step | train L_m | validation L_m | hours | train L_h | train L_j | train L_f | L_a (denoiser) | L_a (discriminator) |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let every = (history.len() / 30).max(1);
    let rows = history
        .iter()
        .enumerate()
        .filter(|(i, _)| i % every == 0 || *i + 1 == history.len())
        .map(|(_, h)| h);
    for h in rows {
        let opt = |v: Option<f32>| v.map(|v| format!("{v:.4}")).unwrap_or("–".into());
        report += &format!(
            "| {} | {:.4} | {} | {:.2} | {} | {} | {} | {} | {} |\n",
            h.step,
            h.train,
            opt(h.validation),
            h.seconds / 3600.0,
            opt(h.spring),
            h.joint.map(|v| format!("{v:.3e}")).unwrap_or("–".into()),
            opt(h.feet),
            opt(h.adversarial),
            opt(h.discriminator),
        );
    }
    crate::cli::progress::publish_history(&a.out, &report)?;
    Ok(())
}

/// The cache, the text encoder and the training windows with their captions encoded: where both
/// trainers start.
pub(super) fn load_training(path: &std::path::Path) -> anyhow::Result<(Cache, MiniLm, TrainData)> {
    let cache = Cache::open(path)?;
    let encoder = MiniLm::load_default(&burn::prelude::Device::flex())?;
    let data = TrainData::load(&cache, &encoder, |m| eprint!("\r{m}   "))?;
    Ok((cache, encoder, data))
}
