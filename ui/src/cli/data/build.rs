//! `tapmo data build`: Bandai takes and Quaternius clips → handle motions with captions, written as a
//! cache (`src/data/cache.rs` documents the format); prints the dataset report.

use anyhow::Context;
use std::path::PathBuf;
use std::sync::atomic::AtomicBool;

use tapmo::data::build::{BuildOptions, Progress, build};
use tapmo::data::cache::Cache;

#[derive(clap::Args)]
pub struct BuildArgs {
    /// The data folder (holding bandai/ and quaternius/).
    #[arg(long, env = "TAPMO_DATA")]
    pub data: PathBuf,
    /// The cache folder to write.
    #[arg(long)]
    pub out: PathBuf,
    /// Keep every n-th Bandai take only (1 = all), for a quick build.
    #[arg(long, default_value_t = 1)]
    pub take_every: usize,
    /// Leave out the Quaternius characters.
    #[arg(long)]
    pub no_quaternius: bool,
    /// Worker threads for fitting.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Handle predictor weights (default: the shipped assets/models/handles.bpk).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Block-coordinate refinement rounds of the fit after the per-handle rigid fit.
    #[arg(long, default_value_t = 2)]
    pub refine: usize,
    /// Weight of the handles' joints in the fit (0 = free: limbs may be reproduced by pulling handles
    /// apart, and a model trained on that learns torn motion).
    #[arg(long, default_value_t = tapmo::data::build::JOINT_WEIGHT)]
    pub joint_weight: f32,
    /// Power of the skinning weight in the per-handle rigid fit (1 = the paper's conversion).
    #[arg(long, default_value_t = 1.0)]
    pub rotation_power: f32,
    /// Rounds of the closed fit (`FitOptions::closed_rounds`): measured worse — the real raised hands
    /// fall further below the head (`docs/EVAL.md`, session 25) — so 0, the free fit.
    #[arg(long, default_value_t = 0)]
    pub closed_rounds: usize,
    /// Seeded template bodies of varied proportions; training takes play once on the slim or heavy
    /// body and once mirrored (captions' sides swapped) on one of these. 0 = every take on both.
    #[arg(long, default_value_t = tapmo::data::build::VARIED_BODIES)]
    pub varied_bodies: usize,
    /// Procedural humanoids (`tapmo data characters` humanoids of training seeds 0..n: clothes,
    /// props, segmented bodies, chibi heads, T- and relaxed rest poses) sharing those plays with the
    /// varied template bodies, each take retargeted onto the humanoid's own skeleton.
    #[arg(long, default_value_t = tapmo::data::build::PROCEDURAL_HUMANOIDS)]
    pub procedural_humanoids: usize,
    /// Rig the bodies as the app rigs a character: the limbs laid along the surface and left and right
    /// made one (`tapmo rig`'s default), so each window is fitted through crisp arm and leg handles
    /// instead of the network's own (the rig the shipped motion data was built with). The arms' turns
    /// to the data's rest are not kept: the template bodies rest in it, and a Quaternius clip plays on
    /// its own skeleton.
    #[arg(long)]
    pub limbs: bool,
}

pub fn run(a: BuildArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.rotation_power.is_finite() && a.rotation_power > 0.0,
        "--rotation-power {}: expected a positive power",
        a.rotation_power
    );
    let device = tapmo::compute::device(tapmo::compute::Backend::Cpu)?;
    let weights = a.weights.unwrap_or_else(tapmo::handles::default_weights);
    let mut predictor = tapmo::handles::HandlePredictor::load(&weights, &device)?;
    if a.limbs {
        predictor.set_skin(tapmo::handles::SkinOptions {
            limbs: true,
            ..predictor.skin()
        })?;
    }
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} clips [{elapsed} < {eta}] {msg}",
        )
        .context("progress style")?,
    );
    let progress = |p: Progress| match p {
        Progress::Stage(s) => bar.set_message(s),
        Progress::Clips { done, total } => {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    };
    let options = BuildOptions {
        data: a.data.clone(),
        out: a.out.clone(),
        take_every: a.take_every,
        quaternius: !a.no_quaternius,
        varied_bodies: a.varied_bodies,
        procedural_humanoids: a.procedural_humanoids,
        threads: a.threads,
        fit: tapmo::motion::FitOptions {
            refine_iterations: a.refine,
            joint_weight: a.joint_weight,
            rotation_power: a.rotation_power,
            closed_rounds: a.closed_rounds,
        },
        command: std::env::args().collect::<Vec<_>>().join(" "),
        handle_weights: weights.display().to_string(),
    };
    let report = build(&options, &predictor, &progress, &AtomicBool::new(false))?;
    bar.finish_and_clear();
    for (what, list) in [
        ("skipped", &report.skipped),
        ("unlabelled (skipped)", &report.unlabelled),
    ] {
        if !list.is_empty() {
            outln!(
                "{what}: {} clips, e.g. {}",
                list.len(),
                list[..list.len().min(3)].join("; ")
            );
        }
    }
    outln!(
        "{} short takes (1–2 s) hold their last pose to 2 s",
        report.padded
    );
    outln!("built {} in {:.1} s", a.out.display(), report.seconds);
    outln!(
        "{}",
        super::report::report_markdown(&Cache::open(&a.out)?).trim_end()
    );
    Ok(())
}
