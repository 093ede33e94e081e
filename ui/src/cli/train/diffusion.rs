//! `tapmo train diffusion`: the denoiser on a handle-motion cache built by `tapmo data build`;
//! `tapmo train adaptation`: its δ head on ARAP pseudo-labels.

use anyhow::Context;
use std::path::PathBuf;
use std::time::Instant;

use tapmo::data::cache::Cache;
use tapmo::diffusion::DenoiserConfig;
use tapmo::diffusion::train::{TrainData, TrainOptions, train};
use tapmo::text::{MiniLm, TextEncoder};

pub struct TrainArgs {
    pub cache: PathBuf,
    pub out: PathBuf,
    pub steps: usize,
    pub minutes: Option<f64>,
    pub batch: usize,
    pub d_model: usize,
    pub layers: usize,
    pub patch: usize,
    pub seed: u64,
    pub backend: tapmo::compute::Backend,
    pub losses: tapmo::diffusion::losses::LossWeights,
    pub init: Option<PathBuf>,
    pub init_from_other_cache: bool,
    pub learning_rate: f64,
}

pub fn train_diffusion(a: TrainArgs) -> anyhow::Result<()> {
    let device = tapmo::compute::device(a.backend)?;
    let t0 = Instant::now();
    let (cache, encoder, data) = load_training(&a.cache)?;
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
        losses: a.losses,
        init: a.init.clone(),
        init_from_other_cache: a.init_from_other_cache,
        learning_rate: a.learning_rate,
        ..Default::default()
    };
    if a.losses.spring > 0.0
        && let Some(floor) = tapmo::diffusion::train::spring_of_data(&data)
    {
        eprintln!("L_h of the validation windows' own motions: {floor:.4}");
    }
    let deadline = crate::cli::progress::deadline(a.minutes);
    let bar = crate::cli::progress::bar(a.steps as u64, "");
    let history = train(&data, config, options, &a.out, deadline, &device, |p| {
        bar.set_position(p.step as u64);
        let val = p
            .history
            .last()
            .and_then(|h| h.validation)
            .map(|v| format!(", validation {v:.4}"))
            .unwrap_or_default();
        bar.set_message(format!("L_m {:.4}{val}", p.loss));
    })?;
    bar.finish();
    let mut report = String::from(
        "# Diffusion training history\n\n| step | train L_m | validation L_m | hours | train L_h | L_a (denoiser) | L_a (discriminator) |\n|---:|---:|---:|---:|---:|---:|---:|\n",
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
            "| {} | {:.4} | {} | {:.2} | {} | {} | {} |\n",
            h.step,
            h.train,
            opt(h.validation),
            h.seconds / 3600.0,
            opt(h.spring),
            opt(h.adversarial),
            opt(h.discriminator),
        );
    }
    crate::cli::progress::publish_history(&a.out, &report)?;
    Ok(())
}

/// The cache, the text encoder and the training windows with their captions encoded: where both
/// trainers start.
fn load_training(path: &std::path::Path) -> anyhow::Result<(Cache, MiniLm, TrainData)> {
    let cache = Cache::open(path)?;
    let encoder = MiniLm::load_default(&burn::prelude::Device::flex())?;
    let data = TrainData::load(&cache, &encoder, |m| eprint!("\r{m}   "))?;
    Ok((cache, encoder, data))
}

pub struct AdaptArgs {
    pub cache: PathBuf,
    pub base: PathBuf,
    pub out: PathBuf,
    pub steps: usize,
    pub minutes: Option<f64>,
    pub batch: usize,
    pub backend: tapmo::compute::Backend,
}

pub fn train_adaptation(a: AdaptArgs) -> anyhow::Result<()> {
    use tapmo::diffusion::adapt_train::{AdaptBodies, AdaptTrainOptions, train_adaptation};
    let device = tapmo::compute::device(a.backend)?;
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
    let deadline = crate::cli::progress::deadline(a.minutes);
    let bar = crate::cli::progress::bar(a.steps as u64, "");
    let record = train_adaptation(
        &base,
        &data,
        &bodies,
        options,
        &a.out,
        deadline,
        &device,
        |p| {
            bar.set_position(p.step as u64);
            bar.set_message(format!("label MSE {:.4}", p.loss));
        },
    )?;
    bar.finish();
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
