//! `tapmo eval`: the benchmark tables (the paper's Tables 1 and 2) and the per-prompt checks.

use clap::ValueEnum;
use std::path::PathBuf;
use std::time::Instant;

use crate::cli::args::ArticulateArg;
use tapmo::data::cache::{Cache, Split};
use tapmo::eval::Evaluator;
use tapmo::eval::bench::{BenchData, BenchOptions, report};
use tapmo::text::MiniLm;

#[derive(clap::Args)]
pub struct EvalArgs {
    #[arg(long)]
    pub cache: PathBuf,
    #[arg(long, value_enum, default_value_t = SplitArg::Test)]
    pub split: SplitArg,
    #[arg(long, default_value_t = 5)]
    pub repeats: usize,
    /// DDIM steps per sample.
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    #[command(flatten)]
    pub guidance: crate::cli::args::GuidanceArgs,
    /// The per-prompt checks' sampler (Tables 1–2 sample with DDIM).
    #[arg(long, value_enum, default_value_t = crate::cli::animate::SamplerArg::Ddim)]
    pub sampler: crate::cli::animate::SamplerArg,
    /// σ in frames of the temporal filter on the per-prompt checks' motions (0: off).
    #[arg(long, default_value_t = tapmo::motion::smooth::DEFAULT_SIGMA)]
    pub smoothing: f32,
    /// Use at most this many windows of the split (spread evenly).
    #[arg(long)]
    pub limit: Option<usize>,
    /// Texts for MModality (20 samples each).
    #[arg(long, default_value_t = 8)]
    pub mmodality_texts: usize,
    /// Motions per sampler batch.
    #[arg(long, default_value_t = 32)]
    pub batch: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Damping of the ARAP refinement row (relative; larger keeps the motion closer to the sample).
    #[arg(long, default_value_t = tapmo::motion::adapt::AdaptOptions::default().damping)]
    pub refine_damping: f32,
    /// Edge length change (fraction of rest) the ARAP refinement leaves alone.
    #[arg(long, default_value_t = tapmo::motion::adapt::AdaptOptions::default().tolerance)]
    pub refine_tolerance: f32,
    #[command(flatten)]
    pub joints: crate::cli::args::JointArgs,
    /// The prompt checks' motions with their feet left sliding (Tables 1–2 show both).
    #[command(flatten)]
    pub feet: crate::cli::args::FeetArgs,
    /// Where the joints between handles are closed: on the finished motion, or at every denoising step too.
    #[arg(long, value_enum, default_value_t = ArticulateArg::default_mode())]
    pub articulate: ArticulateArg,
    /// Prompts per check in the per-prompt table (0: skip it).
    #[arg(long, default_value_t = 6)]
    pub prompts: usize,
    /// Only the per-prompt checks, not Tables 1 and 2.
    #[arg(long)]
    pub prompts_only: bool,
    /// Rig the per-prompt checks' characters again as `tapmo rig` does (the skin the blend itself):
    /// the limbs laid along those found on its surface, or, where none are and its file is under
    /// --data, along those its skeleton's joint names say; the arms turned to the motion data's rest —
    /// instead of the rigs their cache was built with.
    #[arg(long)]
    pub limbs: bool,
    /// With --limbs, never take limbs from a skeleton's names (what the predictor alone makes of each
    /// character, as of an unrigged mesh).
    #[arg(long)]
    pub predicted_parts: bool,
    /// With --limbs, skin the checks' characters as the app does (a rigged character made of rigid
    /// parts on its own skin, the motion then closed at its skeleton's joints; separate pieces bound;
    /// the blend smoothed; no chains) instead of with the predicted blend, as the cache's bodies are
    #[arg(long, requires = "limbs")]
    pub app_skin: bool,
    /// The training data, where --limbs reads the Quaternius characters' own files (their skeletons).
    #[arg(long, env = "TAPMO_DATA")]
    pub data: Option<std::path::PathBuf>,
    /// The per-prompt checks' characters: cache body ids, comma-separated (the `bodies` of the
    /// cache's `index.json`; default: three humanoids kept out of training). A template body shows what the model does
    /// on bodies like those it trained on.
    #[arg(long, value_delimiter = ',')]
    pub characters: Vec<String>,
    /// Diffusion weights (default: the shipped assets/models/diffusion.bpk).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Evaluator weights (default: the shipped assets/models/evaluator.bpk).
    #[arg(long)]
    pub evaluator: Option<PathBuf>,
    /// Where the Markdown tables go.
    #[arg(long, default_value = "eval.md")]
    pub out: PathBuf,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SplitArg {
    Validation,
    Test,
}

impl From<SplitArg> for Split {
    fn from(s: SplitArg) -> Self {
        match s {
            SplitArg::Validation => Self::Validation,
            SplitArg::Test => Self::Test,
        }
    }
}

pub fn run(a: EvalArgs) -> anyhow::Result<()> {
    let (guidance, guidance_interval) = a.guidance.options()?;
    let bench = BenchOptions {
        split: a.split.into(),
        repeats: a.repeats.max(1),
        steps: a.steps,
        guidance,
        guidance_interval,
        mmodality_texts: a.mmodality_texts,
        mmodality_samples: 20,
        limit: a.limit,
        batch: a.batch,
        seed: a.seed,
        refine: tapmo::motion::adapt::AdaptOptions {
            damping: a.refine_damping,
            tolerance: a.refine_tolerance,
            ..Default::default()
        },
        joints: a.joints.options(),
        articulate: a.articulate.into(),
    };
    let device = burn::prelude::Device::flex();
    let t0 = Instant::now();
    let cache = Cache::open(&a.cache)?;
    let weights = (a.weights.clone()).unwrap_or_else(tapmo::diffusion::default_weights);
    let model = tapmo::diffusion::MotionDiffusion::load(&weights, &device)?;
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
        let data = BenchData::load(&cache, &encoder, &bench)?;
        eprintln!(
            "{} windows of the {} split, {:.0} s to load",
            data.len(),
            bench.split.name(),
            t0.elapsed().as_secs_f64()
        );
        let bar = crate::cli::progress::bar(0, " motions");
        let scores =
            tapmo::eval::bench::run(&data, &model, &evaluator, &cache, &bench, |done, total| {
                bar.set_length(total as u64);
                bar.set_position(done as u64);
            })?;
        bar.finish();
        // "Ours" is the denoiser this run loaded, the shipped one or `--weights`.
        md += &format!("\"Ours\": `{}`.\n\n", weights.display());
        md += &report(&scores, &bench, data.len());
    }
    if a.prompts > 0 {
        // `--limbs`: the characters rigged again with their limbs laid, as the cache's bodies were
        // rigged without (no chains, no pieces bound, the blend as the skin, as the cache's); with
        // `--app-skin`, skinned as the app skins them.
        let rerig = if a.limbs {
            let mut p =
                tapmo::handles::HandlePredictor::load_default(&burn::prelude::Device::flex())?;
            let skin = if a.app_skin {
                tapmo::handles::SkinOptions {
                    chains: false,
                    ..tapmo::handles::SkinOptions::authoring()
                }
            } else {
                tapmo::handles::SkinOptions::BLEND
            };
            p.set_skin(tapmo::handles::SkinOptions {
                limbs: true,
                joint_parts: !a.predicted_parts,
                ..skin
            })?;
            Some(p)
        } else {
            None
        };
        let options = tapmo::diffusion::sample::SampleOptions {
            joints: bench.joints,
            articulate: bench.articulate,
            sampler: a.sampler.into(),
            smoothing: a.smoothing,
            guidance_interval: bench.guidance_interval,
            ..tapmo::eval::prompts::default_options(bench.steps, bench.guidance, bench.seed)
        };
        use tapmo::eval::prompts::Phrasing;
        let characters: Vec<&str> = if a.characters.is_empty() {
            tapmo::eval::prompts::CHARACTERS.to_vec()
        } else {
            a.characters.iter().map(String::as_str).collect()
        };
        let whose = if a.characters.is_empty() {
            "characters kept out of training"
        } else {
            "characters chosen by --characters"
        };
        for (phrasing, title) in [
            (Phrasing::TestCaptions, "test-clip captions"),
            (
                Phrasing::HeldOut,
                "held-out phrasings no training caption uses",
            ),
        ] {
            let rerig = rerig.as_ref().map(|predictor| tapmo::eval::prompts::Rerig {
                predictor,
                data: a.data.as_deref(),
            });
            let rows = tapmo::eval::prompts::run(
                &cache,
                &characters,
                &model,
                &encoder,
                a.prompts,
                phrasing,
                &options,
                rerig.as_ref(),
                !a.feet.free_feet,
                !a.feet.no_steps,
            )?;
            md += &format!(
                "\n### Per-prompt checks ({title}; {whose}; feet {})\n\n",
                match (a.feet.free_feet, a.feet.no_steps) {
                    (true, _) => "left sliding",
                    (false, true) => "planted, legs as the network moves them",
                    (false, false) => "stepping and planted",
                }
            );
            md += &tapmo::eval::prompts::report(&rows, &characters, &options);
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
