//! `tapmo train adaptation`: the δ head of a trained diffusion model on ARAP pseudo-labels.

use anyhow::Context;
use std::path::PathBuf;
use std::time::Instant;

use super::diffusion::load_training;
use crate::cli::args::DeviceArg;

#[derive(clap::Args)]
pub struct AdaptationArgs {
    #[arg(long)]
    pub cache: PathBuf,
    /// The trained diffusion model to fine-tune.
    #[arg(long, default_value = "assets/models/diffusion.bpk")]
    pub base: PathBuf,
    #[arg(long, default_value = "assets/models/diffusion.bpk")]
    pub out: PathBuf,
    #[arg(long, default_value_t = 400)]
    pub steps: usize,
    /// Stop (with a checkpoint) after this many minutes of this invocation.
    #[arg(long)]
    pub minutes: Option<f64>,
    #[arg(long, default_value_t = 8)]
    pub batch: usize,
    #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
    pub device: DeviceArg,
}

pub fn run(a: AdaptationArgs) -> anyhow::Result<()> {
    use tapmo::diffusion::adapt_train::{AdaptBodies, AdaptTrainOptions, train_adaptation};
    let device = tapmo::compute::device(a.device.into())?;
    let t0 = Instant::now();
    let (cache, _, data) = load_training(&a.cache)?;
    let options = AdaptTrainOptions {
        steps: a.steps,
        batch: a.batch,
        ..Default::default()
    };
    let bodies = AdaptBodies::load(&cache, &data, options.arap)?;
    eprintln!(
        "\n{} training windows, {:.0} s to load, encode captions and prepare the bodies",
        data.train_len(),
        t0.elapsed().as_secs_f64()
    );
    // Fine-tuning the shipped file in place: read it once into a temporary copy, so a resumed run
    // still starts from the same base.
    let base = if a.base == a.out {
        let copy = tapmo::diffusion::adapt_train::checkpoint_dir(&a.out).join("base.bpk");
        if copy.is_file() {
            // A resumed fine-tune must not bring back an old base over a retrained one.
            let meta: tapmo::diffusion::DiffusionMeta =
                serde_json::from_slice(&std::fs::read(a.out.with_extension("json")).with_context(
                    || format!("reading {}", a.out.with_extension("json").display()),
                )?)
                .with_context(|| format!("{}: not diffusion metadata", a.out.display()))?;
            let same = std::fs::read(&a.out)? == std::fs::read(&copy)?;
            anyhow::ensure!(
                meta.adaptation.is_some() || same,
                "{} was retrained since the δ fine-tune in {} began: delete that folder to fine-tune the new model",
                a.out.display(),
                copy.parent()
                    .map(|p| p.display().to_string())
                    .unwrap_or_default()
            );
        } else {
            std::fs::create_dir_all(copy.parent().unwrap_or(std::path::Path::new(".")))?;
            std::fs::copy(&a.base, &copy)?;
            std::fs::copy(a.base.with_extension("json"), copy.with_extension("json"))?;
        }
        copy
    } else {
        a.base.clone()
    };
    let record = crate::cli::progress::train(
        a.steps,
        a.minutes,
        |deadline, report| {
            train_adaptation(
                &base, &data, &bodies, options, &a.out, deadline, &device, report,
            )
        },
        |p| Some(format!("label MSE {:.4}", p.window.last()?)),
    )?;
    let mut report = String::from(
        "# δ head fine-tune (ARAP pseudo-labels)\n\nARAP energy per frame of validation x̂₀ (t = 100) without δ, \
         with the head's δ and with the pseudo-labels.\n\n\
         | step | train MSE (0.01 h)² | ARAP without δ | with head | with labels | hours |\n|---:|---:|---:|---:|---:|---:|\n",
    );
    for h in &record.history {
        let v = h.validation.clone().unwrap_or_default();
        report += &format!(
            "| {} | {} | {:.4} | {:.4} | {:.4} | {:.2} |\n",
            h.step,
            h.train.map_or("–".into(), |t| format!("{t:.4}")),
            v.without_delta,
            v.with_head,
            v.with_label,
            h.seconds / 3600.0
        );
    }
    outln!("{report}");
    let history = a.out.with_extension("adaptation.md");
    tapmo::error::write_atomic(&history, report.as_bytes())?;
    eprintln!(
        "weights (δ head fine-tuned) in {}, history in {}",
        a.out.display(),
        history.display()
    );
    Ok(())
}
