//! `tapmo train evaluator`: the text–motion evaluator of `tapmo eval`.

use std::path::PathBuf;
use std::time::Instant;

use crate::cli::args::DeviceArg;
use tapmo::data::cache::Cache;
use tapmo::eval::EvaluatorConfig;
use tapmo::eval::train::{TrainData, TrainOptions, train};
use tapmo::text::{MiniLm, TextEncoder};

#[derive(clap::Args)]
pub struct EvaluatorArgs {
    #[arg(long)]
    pub cache: PathBuf,
    #[arg(long, default_value = "assets/models/evaluator.bpk")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 3000)]
    pub steps: usize,
    /// Stop (with a checkpoint) after this many minutes of this invocation.
    #[arg(long)]
    pub minutes: Option<f64>,
    #[arg(long, default_value_t = 64)]
    pub batch: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
    pub device: DeviceArg,
    /// Also learn every window with its joints closed as the sampler closes a finished motion (the
    /// default joint options): the shipped model's motions are closed.
    #[arg(long)]
    pub closed: bool,
}

pub fn run(a: EvaluatorArgs) -> anyhow::Result<()> {
    let device = tapmo::compute::device(a.device.into())?;
    let t0 = Instant::now();
    let cache = Cache::open(&a.cache)?;
    let encoder = MiniLm::load_default(&burn::prelude::Device::flex())?;
    let config = EvaluatorConfig::new()
        .with_handles(cache.index.handle_count)
        .with_text_dim(encoder.dim());
    let joints = tapmo::motion::articulate::JointOptions::default();
    let data = TrainData::load_with(
        &cache,
        &encoder,
        config.max_frames,
        a.closed.then_some(&joints),
        |m| eprint!("\r{m}   "),
    )?;
    eprintln!(
        "\n{} training windows, {:.0} s to load and encode captions",
        data.train.len(),
        t0.elapsed().as_secs_f64()
    );
    let options = TrainOptions {
        steps: a.steps,
        batch: a.batch,
        seed: a.seed,
        ..Default::default()
    };
    let history = crate::cli::progress::train(
        a.steps,
        a.minutes,
        |deadline, report| train(&data, config, options, &a.out, deadline, &device, report),
        |p| {
            let val = p.history.last();
            let val = val.map(|h| format!(", validation R@1 {:.3} R@3 {:.3}", h.top1, h.top3));
            let loss = p.window.last()?;
            Some(format!("loss {loss:.4}{}", val.unwrap_or_default()))
        },
    )?;
    let mut md = String::from(
        "# Evaluator training history\n\nValidation R-Precision over 32 candidates (first caption of each window).\n\n| step | train InfoNCE | val top-1 | val top-3 | hours |\n|---:|---:|---:|---:|---:|\n",
    );
    for h in &history {
        md += &format!(
            "| {} | {:.4} | {:.3} | {:.3} | {:.2} |\n",
            h.step,
            h.train,
            h.top1,
            h.top3,
            h.seconds / 3600.0
        );
    }
    crate::cli::progress::publish_history(&a.out, &md)?;
    Ok(())
}
