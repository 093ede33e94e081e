//! `tapmo train evaluator` and `tapmo eval`: the text–motion evaluator and the benchmark tables.

use std::path::PathBuf;
use std::time::Instant;

use tapmo::data::cache::Cache;
use tapmo::eval::bench::{BenchData, BenchOptions, report, run};
use tapmo::eval::train::{TrainData, TrainOptions, train};
use tapmo::eval::{Evaluator, EvaluatorConfig};
use tapmo::text::{MiniLm, TextEncoder};

pub struct TrainArgs {
    pub cache: PathBuf,
    pub out: PathBuf,
    pub steps: usize,
    pub minutes: Option<f64>,
    pub batch: usize,
    pub seed: u64,
    pub backend: tapmo::compute::Backend,
}

pub fn train_evaluator(a: TrainArgs) -> anyhow::Result<()> {
    let device = tapmo::compute::device(a.backend)?;
    let t0 = Instant::now();
    let cache = Cache::open(&a.cache)?;
    let encoder = MiniLm::load_default(&burn::prelude::Device::flex())?;
    let config = EvaluatorConfig::new()
        .with_handles(cache.index.handle_count)
        .with_text_dim(encoder.dim());
    let data = TrainData::load(&cache, &encoder, config.max_frames, |m| eprint!("\r{m}   "))?;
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
    let deadline = crate::cli::progress::deadline(a.minutes);
    let bar = crate::cli::progress::bar(a.steps as u64, "");
    let history = train(&data, config, options, &a.out, deadline, &device, |p| {
        bar.set_position(p.step as u64);
        let val = p
            .history
            .last()
            .map(|h| format!(", validation R@1 {:.3} R@3 {:.3}", h.top1, h.top3))
            .unwrap_or_default();
        bar.set_message(format!("loss {:.4}{val}", p.loss));
    })?;
    bar.finish();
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

pub struct EvalArgs {
    pub cache: PathBuf,
    pub prompts: usize,
    pub prompts_only: bool,
    pub options: BenchOptions,
    pub weights: Option<PathBuf>,
    pub evaluator: Option<PathBuf>,
    pub out: PathBuf,
}

pub fn eval(a: EvalArgs) -> anyhow::Result<()> {
    let device = burn::prelude::Device::flex();
    let t0 = Instant::now();
    let cache = Cache::open(&a.cache)?;
    let model = tapmo::diffusion::MotionDiffusion::load(
        &a.weights
            .clone()
            .unwrap_or_else(tapmo::diffusion::default_weights),
        &device,
    )?;
    let encoder = MiniLm::load_default(&device)?;
    let mut md = String::new();
    if !a.prompts_only {
        let evaluator = Evaluator::load(
            &a.evaluator
                .clone()
                .unwrap_or_else(tapmo::eval::default_weights),
            &device,
        )?;
        // An evaluator learns one cache's handles and bodies: on another it would score noise.
        anyhow::ensure!(
            tapmo::compute::same_statistics(
                &evaluator.meta.mean,
                &evaluator.meta.std,
                &cache.index.mean,
                &cache.index.std
            ),
            "the evaluator was trained on another cache (its feature statistics differ from {}'s): train one on this cache with `tapmo train evaluator --cache {} --out E.bpk` and pass `--evaluator E.bpk`, or use `--prompts-only`",
            a.cache.display(),
            a.cache.display()
        );
        let data = BenchData::load(&cache, &encoder, &a.options)?;
        eprintln!(
            "{} windows of the {} split, {:.0} s to load",
            data.len(),
            a.options.split.name(),
            t0.elapsed().as_secs_f64()
        );
        let bar = crate::cli::progress::bar(0, " motions");
        let scores = run(
            &data,
            &model,
            &evaluator,
            &cache,
            &a.options,
            |done, total| {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            },
        )?;
        bar.finish();
        md += &report(&scores, &a.options, data.len());
    }
    if a.prompts > 0 {
        let options = tapmo::diffusion::sample::SampleOptions {
            joint_anchor: a.options.joint_anchor,
            joint_closing: a.options.joint_closing,
            ..tapmo::eval::prompts::default_options(
                a.options.steps,
                a.options.guidance,
                a.options.seed,
            )
        };
        use tapmo::eval::prompts::Phrasing;
        for (phrasing, title) in [
            (Phrasing::TestCaptions, "test-clip captions"),
            (
                Phrasing::HeldOut,
                "held-out phrasings no training caption uses",
            ),
        ] {
            let rows =
                tapmo::eval::prompts::run(&cache, &model, &encoder, a.prompts, phrasing, &options)?;
            md +=
                &format!("\n### Per-prompt checks ({title}; characters kept out of training)\n\n");
            md += &tapmo::eval::prompts::report(&rows, &options);
        }
    }
    md += &format!(
        "\n{:.1} min on this machine. Command: `{}`\n",
        t0.elapsed().as_secs_f64() / 60.0,
        std::env::args().collect::<Vec<_>>().join(" ")
    );
    outln!("{md}");
    tapmo::error::write_atomic(&a.out, md.as_bytes())?;
    eprintln!("tables in {}", a.out.display());
    Ok(())
}
