//! Headless subcommands: the same engine as the app.

use anyhow::Context;
use clap::{Parser, Subcommand, ValueEnum};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use tapmo::bake::{BakeOptions, bake};
use tapmo::export::{ExportOptions, Influences, export_glb};
use tapmo::mesh::{Character, Topology};

pub mod animate;
pub mod bench;
pub mod data;
pub mod eval;
pub mod progress;
pub mod tearing;
pub mod train;

#[derive(Parser)]
#[command(
    name = "tapmo",
    version,
    about = "Animate rigless 3D characters from text. With no subcommand, opens the app."
)]
pub struct Args {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Subcommand)]
pub enum Command {
    /// Print what a mesh file holds: vertices, faces, components, bounds, skeleton and clips.
    Inspect {
        /// An .obj, .gltf or .glb file.
        file: PathBuf,
    },
    /// Convert a rigged character's clip to handles + a handle motion and export it as a skinned GLB.
    Bake {
        /// A rigged, animated .glb or .gltf.
        input: PathBuf,
        /// The clip to bake (as `tapmo inspect` lists it; the part after '|' is enough). May be left
        /// out when the file has one clip.
        #[arg(long)]
        clip: Option<String>,
        /// Where to write the GLB (written atomically).
        #[arg(long)]
        out: PathBuf,
        /// At most this many handles (joints merge into their parents until they fit).
        #[arg(long, default_value_t = 30)]
        handles: usize,
        /// Joint influences per vertex in the file.
        #[arg(long, value_enum, default_value_t = InfluencesArg::Auto)]
        influences: InfluencesArg,
        /// Handles from the character's own skin (`skin`), or from the handle predictor as for an
        /// unrigged mesh (`predicted`: a check of the predicted rig on real poses; prints its fit error
        /// and torn edges beside the clip's own).
        #[arg(long, value_enum, default_value_t = RigArg::Skin)]
        rig: RigArg,
    },
    /// Predict control handles and skinning weights for any mesh (no rig needed).
    Rig {
        /// An .obj, .gltf or .glb file.
        mesh: PathBuf,
        /// Write handles, weights and the shape feature as JSON.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write a picture of the mesh coloured by handle, with handle dots (root in red).
        #[arg(long)]
        png: Option<PathBuf>,
        /// The mesh's up axis (glTF is Y-up; many OBJ exports are Z-up).
        #[arg(long, value_enum, default_value_t = UpArg::Y)]
        up: UpArg,
        /// Network weights (default: the shipped assets/models/handles.bpk).
        #[arg(long)]
        weights: Option<PathBuf>,
    },
    /// Animate any mesh from text: predict handles, sample the motion, export a skinned, animated GLB.
    Animate {
        /// An .obj, .gltf or .glb file.
        #[arg(long)]
        mesh: PathBuf,
        /// What it should do. Repeat for a sequence; "PROMPT@SECONDS" sets one clip's length.
        #[arg(long, required = true)]
        prompt: Vec<String>,
        /// Length of each clip without an @SECONDS (at most 9.8 s; chain prompts for longer).
        #[arg(long, default_value_t = 6.0)]
        seconds: f32,
        /// Denoising steps.
        #[arg(long, default_value_t = 50)]
        steps: usize,
        /// Classifier-free guidance scale.
        #[arg(long, default_value_t = 2.5)]
        guidance: f32,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_enum, default_value_t = SamplerArg::Ddim)]
        sampler: SamplerArg,
        /// σ in frames of the temporal filter on the result (0: the raw sample).
        #[arg(long, default_value_t = tapmo::motion::smooth::DEFAULT_SIGMA)]
        smooth: f32,
        /// Optimise the mesh's distortion away after sampling (ARAP refinement on this mesh): removes
        /// tearing, at some cost in motion fidelity (docs/EVAL.md).
        #[arg(long)]
        fix_distortion: bool,
        /// Where the joints between handles that share vertices are closed: on the finished motion
        /// (default), at every denoising step as well, or never (the network's raw translations).
        #[arg(long, value_enum, default_value_t = crate::cli::tearing::ArticulateArg::Final)]
        articulate: crate::cli::tearing::ArticulateArg,
        /// Pull of the joint closing towards the network's own translations (small: joints closed hard).
        #[arg(long, default_value_t = tapmo::motion::articulate::DEFAULT_ANCHOR)]
        joint_anchor: f64,
        /// Keep these handles of --base and regenerate the rest.
        #[arg(long, value_enum)]
        lock: Option<LockArg>,
        /// The take to edit: a GLB exported by TapMo from this character with `--bones handles`, or a
        /// motion written by --save-motion.
        #[arg(long)]
        base: Option<PathBuf>,
        /// The GLB to write (atomically).
        #[arg(long)]
        out: PathBuf,
        /// The bones the GLB carries: the character's own skeleton, skin and names when it has them
        /// (the motion fitted onto its joints; the fit error is printed), or TapMo's handle bones (a
        /// tree named after body parts, exactly the motion shown).
        #[arg(long, value_enum, default_value_t = crate::cli::animate::Bones::Auto)]
        bones: crate::cli::animate::Bones,
        /// Also write the take as BVH (metres), on the same bones as the GLB.
        #[arg(long)]
        bvh: Option<PathBuf>,
        /// A contact sheet of 8 frames.
        #[arg(long)]
        preview: Option<PathBuf>,
        /// Also write the handle motion as JSON (to edit it later with --lock/--base).
        #[arg(long)]
        save_motion: Option<PathBuf>,
        /// Diffusion weights (default: the shipped assets/models/diffusion.bpk).
        #[arg(long)]
        weights: Option<PathBuf>,
    },
    /// Train a network.
    Train {
        #[command(subcommand)]
        what: TrainWhat,
    },
    /// Build and inspect the handle-motion datasets.
    Data {
        #[command(subcommand)]
        what: DataWhat,
    },
    /// Rebuild a shipped asset from its upstream files (see README: Rebuilding assets).
    Convert {
        #[command(subcommand)]
        what: ConvertWhat,
    },
    /// Score the diffusion model and its baselines on a split of the cache (the paper's Tables 1 and 2).
    Eval {
        #[arg(long)]
        cache: PathBuf,
        #[arg(long, value_enum, default_value_t = SplitArg::Test)]
        split: SplitArg,
        #[arg(long, default_value_t = 5)]
        repeats: usize,
        /// DDIM steps per sample.
        #[arg(long, default_value_t = 50)]
        steps: usize,
        #[arg(long, default_value_t = 2.5)]
        guidance: f32,
        /// Use at most this many windows of the split (spread evenly).
        #[arg(long)]
        limit: Option<usize>,
        /// Texts for MModality (20 samples each).
        #[arg(long, default_value_t = 8)]
        mmodality_texts: usize,
        /// Motions per sampler batch.
        #[arg(long, default_value_t = 32)]
        batch: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Damping of the ARAP refinement row (relative; larger keeps the motion closer to the sample).
        #[arg(long, default_value_t = tapmo::motion::adapt::AdaptOptions::default().damping)]
        refine_damping: f32,
        /// Edge length change (fraction of rest) the ARAP refinement leaves alone.
        #[arg(long, default_value_t = tapmo::motion::adapt::AdaptOptions::default().tolerance)]
        refine_tolerance: f32,
        /// Pull of the joint closing towards the network's own translations, per unit of handle mass
        /// against per unit of overlap (small: joints closed hard).
        #[arg(long, default_value_t = tapmo::motion::articulate::DEFAULT_ANCHOR)]
        joint_anchor: f64,
        /// How the joints are closed: re-solving translations, or swinging each handle about its joint.
        #[arg(long, value_enum, default_value_t = crate::cli::tearing::ClosingArg::Translations)]
        closing: crate::cli::tearing::ClosingArg,
        /// Prompts per check in the per-prompt table (0: skip it).
        #[arg(long, default_value_t = 6)]
        prompts: usize,
        /// Only the per-prompt checks, not Tables 1 and 2.
        #[arg(long)]
        prompts_only: bool,
        /// Diffusion weights (default: the shipped assets/models/diffusion.bpk).
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Evaluator weights (default: the shipped assets/models/evaluator.bpk).
        #[arg(long)]
        evaluator: Option<PathBuf>,
        /// Where the Markdown tables go.
        #[arg(long, default_value = "eval.md")]
        out: PathBuf,
    },
    /// Animate every mesh of a folder with a few prompts and print the share of torn edges per
    /// character and way of closing the joints, beside real skinned motion where the file has a clip.
    Tearing(crate::cli::tearing::TearingArgs),
    /// Measure the engine's speed and print medians.
    Bench {
        #[arg(value_enum, default_value_t = crate::cli::bench::Which::All)]
        which: crate::cli::bench::Which,
        /// Repetitions per measurement.
        #[arg(long, default_value_t = 7)]
        repeats: usize,
        /// With `ui`: drive the app through heatmap, generation and a locked regeneration, saving
        /// screenshots in this folder.
        #[arg(long)]
        shots: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
pub enum DeviceArg {
    Cpu,
    Wgpu,
}

impl From<DeviceArg> for tapmo::compute::Backend {
    fn from(d: DeviceArg) -> Self {
        match d {
            DeviceArg::Cpu => tapmo::compute::Backend::Cpu,
            DeviceArg::Wgpu => tapmo::compute::Backend::Wgpu,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RigArg {
    Skin,
    Predicted,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum UpArg {
    Y,
    Z,
}

#[derive(Subcommand)]
pub enum TrainWhat {
    /// The Mesh Handle Predictor, on the rigged Quaternius characters (resumes from `<out>.ckpt/`).
    Handles {
        /// The data folder (holding quaternius/).
        #[arg(long, env = "TAPMO_DATA")]
        data: PathBuf,
        #[arg(long, default_value = "assets/models/handles.bpk")]
        out: PathBuf,
        /// Total steps of the run (a resumed run continues to this count).
        #[arg(long, default_value_t = 6000)]
        steps: usize,
        /// Stop (with a checkpoint) after this many minutes of this invocation.
        #[arg(long)]
        minutes: Option<f64>,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Train without the semantic-consistency term (for the ablation).
        #[arg(long)]
        no_semantic: bool,
        /// Where the network trains: `cpu` (flex), or `wgpu` (GPU; needs a build with `--features wgpu`).
        #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
        device: DeviceArg,
        /// Do not train: evaluate these weights on the validation characters and print the table.
        #[arg(long)]
        eval_only: Option<PathBuf>,
        /// Also train on this many procedural characters (seeds 1…N; `tapmo data characters`).
        #[arg(long, default_value_t = 0)]
        procedural: usize,
        /// Also validate on this many procedural characters of seeds never trained on (from 1,000,000).
        #[arg(long, default_value_t = 0)]
        procedural_validation: usize,
        /// Also train on the motion data's template bodies (needs bandai/): slim, heavy and this many
        /// seeded bodies of varied proportions (seeds 1…N, the cache's), posed by real Bandai frames.
        #[arg(long, default_value_t = 0)]
        template_bodies: usize,
        /// Also validate on this many template bodies of seeds never trained on (from 1,000,000).
        #[arg(long, default_value_t = 0)]
        template_validation: usize,
    },
    /// The shape-aware motion diffusion model, on a cache from `tapmo data build` (resumes from `<out>.ckpt/`).
    Diffusion {
        #[arg(long)]
        cache: PathBuf,
        #[arg(long, default_value = "assets/models/diffusion.bpk")]
        out: PathBuf,
        /// Total steps of the run (a resumed run continues to this count; the learning rate follows it).
        #[arg(long, default_value_t = 20000)]
        steps: usize,
        /// Stop (with a checkpoint) after this many minutes of this invocation.
        #[arg(long)]
        minutes: Option<f64>,
        #[arg(long, default_value_t = 32)]
        batch: usize,
        #[arg(long, default_value_t = 128)]
        d_model: usize,
        #[arg(long, default_value_t = 4)]
        layers: usize,
        /// Frames per transformer token.
        #[arg(long, default_value_t = 4)]
        patch: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
        device: DeviceArg,
        /// Weight ν_h of the spring loss L_h on adjacent limb handles (0: off; the paper uses 0.001).
        #[arg(long, default_value_t = 0.0)]
        spring_weight: f32,
        /// Weight ν_a of the adversarial loss L_a on driven arm vertices (0: off; the paper uses 0.1).
        #[arg(long, default_value_t = 0.0)]
        adversarial_weight: f32,
        /// Start a new run from these weights (a fine-tune); a run with a checkpoint resumes instead.
        #[arg(long)]
        init: Option<PathBuf>,
        /// Let `--init` weights trained on another cache (another rig, other bodies) start the run: the
        /// network learns this cache's feature statistics from there, instead of being refused.
        #[arg(long, requires = "init")]
        init_from_other_cache: bool,
        /// Peak learning rate (Adam; warm-up over 200 steps, then cosine decay to 10 %).
        #[arg(long, default_value_t = 2e-4)]
        learning_rate: f64,
    },
    /// The δ head of a trained diffusion model, on ARAP pseudo-labels (paper Eq. 13–14; resumes from
    /// `<out>.adapt.ckpt/`). Only the δ head changes.
    Adaptation {
        #[arg(long)]
        cache: PathBuf,
        /// The trained diffusion model to fine-tune.
        #[arg(long, default_value = "assets/models/diffusion.bpk")]
        base: PathBuf,
        #[arg(long, default_value = "assets/models/diffusion.bpk")]
        out: PathBuf,
        #[arg(long, default_value_t = 400)]
        steps: usize,
        /// Stop (with a checkpoint) after this many minutes of this invocation.
        #[arg(long)]
        minutes: Option<f64>,
        #[arg(long, default_value_t = 8)]
        batch: usize,
        #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
        device: DeviceArg,
    },
    /// The text–motion evaluator of `tapmo eval`, contrastively on the cache's training split (resumes
    /// from `<out>.ckpt/`).
    Evaluator {
        #[arg(long)]
        cache: PathBuf,
        #[arg(long, default_value = "assets/models/evaluator.bpk")]
        out: PathBuf,
        #[arg(long, default_value_t = 3000)]
        steps: usize,
        /// Stop (with a checkpoint) after this many minutes of this invocation.
        #[arg(long)]
        minutes: Option<f64>,
        #[arg(long, default_value_t = 64)]
        batch: usize,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
        device: DeviceArg,
    },
}

#[derive(Subcommand)]
pub enum DataWhat {
    /// Turn every Bandai take (on the slim and heavy template bodies) and every Quaternius clip into handle
    /// motions with the shipped Handle Predictor, and write the cache (index.json, motions.f32, bodies/).
    Build {
        /// The data folder (holding bandai/ and quaternius/).
        #[arg(long, env = "TAPMO_DATA")]
        data: PathBuf,
        /// The cache folder to write.
        #[arg(long)]
        out: PathBuf,
        /// Keep every n-th Bandai take only (1 = all), for a quick build.
        #[arg(long, default_value_t = 1)]
        take_every: usize,
        /// Leave out the Quaternius characters.
        #[arg(long)]
        no_quaternius: bool,
        /// Worker threads for fitting.
        #[arg(long, default_value_t = 2)]
        threads: usize,
        /// Handle predictor weights (default: the shipped assets/models/handles.bpk).
        #[arg(long)]
        weights: Option<PathBuf>,
        /// Block-coordinate refinement rounds of the fit after the per-handle rigid fit.
        #[arg(long, default_value_t = 2)]
        refine: usize,
        /// Weight of the handles' joints in the fit (0 = free: limbs may be reproduced by pulling handles
        /// apart, and a model trained on that learns torn motion).
        #[arg(long, default_value_t = tapmo::data::build::JOINT_WEIGHT)]
        joint_weight: f32,
        /// Seeded template bodies of varied proportions; training takes play once on the slim or heavy
        /// body and once mirrored (captions' sides swapped) on one of these. 0 = every take on both.
        #[arg(long, default_value_t = tapmo::data::build::VARIED_BODIES)]
        varied_bodies: usize,
    },
    /// Print the report of a built cache: clips and hours per source and split, captions, fit error.
    Report { cache: PathBuf },
    /// Convert a version-1 cache in place to the current motion split (no refitting; ≈ 1 min).
    Upgrade { cache: PathBuf },
    /// Rewrite a cache's Bandai captions as `tapmo data build` makes them now (phrasings, rewordings,
    /// mirrored windows' sides swapped), without refitting (seconds).
    Recaption { cache: PathBuf },
    /// Seeded procedural characters (humanoids of every proportion with clothes and props, animals,
    /// birds, fish, snakes, tentacled and many-legged bodies) as skinned GLB files with a contact sheet.
    Characters(crate::cli::data::characters::CharactersArgs),
    /// Fit Bandai takes through a predicted rig with each joint weight, then close their joints the
    /// sampler's ways: fit error, joint gap and torn edges (how the build's joint weight was chosen).
    Fitting(crate::cli::data::fitting::FittingArgs),
    /// Build a template body: print its figures, write a picture of its skin, or a GLB of it playing a take.
    Body {
        #[arg(long, env = "TAPMO_DATA")]
        data: PathBuf,
        #[arg(long, value_enum, default_value_t = ShapeArg::Slim)]
        shape: ShapeArg,
        /// A seeded body of varied proportions (as `tapmo data build --varied-bodies` makes) instead.
        #[arg(long)]
        seed: Option<u64>,
        /// The Bandai take the GLB plays.
        #[arg(long, default_value = "dataset-2_walk_normal_001")]
        take: String,
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        png: Option<PathBuf>,
    },
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SplitArg {
    Validation,
    Test,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SamplerArg {
    Ddim,
    Ddpm,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum LockArg {
    LowerBody,
    UpperBody,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum ShapeArg {
    Slim,
    Heavy,
}

#[derive(Subcommand)]
pub enum ConvertWhat {
    /// all-MiniLM-L6-v2 from its Hugging Face folder (model.safetensors, tokenizer.json) to an f16 burnpack.
    TextEncoder {
        /// The folder holding model.safetensors and tokenizer.json.
        #[arg(long)]
        from: PathBuf,
        /// Where to write minilm-l6-v2.f16.bpk and tokenizer.json.
        #[arg(long, default_value = "assets/models/text")]
        out: PathBuf,
    },
}

#[derive(Clone, Copy, ValueEnum)]
pub enum InfluencesArg {
    /// 4, or 8 where 4 would move a vertex by more than 0.1 % of the height.
    Auto,
    #[value(name = "4")]
    Four,
    #[value(name = "8")]
    Eight,
}

pub fn run(cmd: Command) -> anyhow::Result<()> {
    match cmd {
        Command::Inspect { file } => {
            let c = tapmo::mesh::load(&file)?;
            outln!("{}", describe(&file, &c).trim_end());
            Ok(())
        }
        Command::Bake {
            input,
            clip,
            out,
            handles,
            influences,
            rig,
        } => bake_cmd(&input, clip.as_deref(), &out, handles, influences, rig),
        Command::Rig {
            mesh,
            out,
            png,
            up,
            weights,
        } => {
            let up = match up {
                UpArg::Y => tapmo::handles::UpAxis::Y,
                UpArg::Z => tapmo::handles::UpAxis::Z,
            };
            crate::cli::train::handles::rig(
                &mesh,
                out.as_deref(),
                png.as_deref(),
                up,
                weights.as_deref(),
            )
        }
        Command::Train {
            what:
                TrainWhat::Handles {
                    data,
                    out,
                    steps,
                    minutes,
                    seed,
                    no_semantic,
                    device,
                    eval_only,
                    procedural,
                    procedural_validation,
                    template_bodies,
                    template_validation,
                },
        } => {
            let backend = device.into();
            crate::cli::train::handles::train_handles(crate::cli::train::handles::TrainArgs {
                data,
                out,
                steps,
                minutes,
                seed,
                no_semantic,
                backend,
                eval_only,
                procedural,
                procedural_validation,
                template_bodies,
                template_validation,
            })
        }
        Command::Train {
            what:
                TrainWhat::Diffusion {
                    cache,
                    out,
                    steps,
                    minutes,
                    batch,
                    d_model,
                    layers,
                    patch,
                    seed,
                    device,
                    spring_weight,
                    adversarial_weight,
                    init,
                    init_from_other_cache,
                    learning_rate,
                },
        } => {
            crate::cli::train::diffusion::train_diffusion(crate::cli::train::diffusion::TrainArgs {
                cache,
                out,
                steps,
                minutes,
                batch,
                d_model,
                layers,
                patch,
                seed,
                backend: device.into(),
                losses: tapmo::diffusion::losses::LossWeights {
                    spring: spring_weight,
                    adversarial: adversarial_weight,
                },
                init,
                init_from_other_cache,
                learning_rate,
            })
        }
        Command::Train {
            what:
                TrainWhat::Adaptation {
                    cache,
                    base,
                    out,
                    steps,
                    minutes,
                    batch,
                    device,
                },
        } => crate::cli::train::diffusion::train_adaptation(
            crate::cli::train::diffusion::AdaptArgs {
                cache,
                base,
                out,
                steps,
                minutes,
                batch,
                backend: device.into(),
            },
        ),
        Command::Train {
            what:
                TrainWhat::Evaluator {
                    cache,
                    out,
                    steps,
                    minutes,
                    batch,
                    seed,
                    device,
                },
        } => crate::cli::eval::train_evaluator(crate::cli::eval::TrainArgs {
            cache,
            out,
            steps,
            minutes,
            batch,
            seed,
            backend: device.into(),
        }),
        Command::Eval {
            cache,
            split,
            repeats,
            steps,
            guidance,
            limit,
            mmodality_texts,
            batch,
            seed,
            refine_damping,
            refine_tolerance,
            joint_anchor,
            closing,
            prompts,
            prompts_only,
            weights,
            evaluator,
            out,
        } => crate::cli::eval::eval(crate::cli::eval::EvalArgs {
            cache,
            prompts,
            prompts_only,
            options: tapmo::eval::bench::BenchOptions {
                split: match split {
                    SplitArg::Validation => tapmo::data::cache::Split::Validation,
                    SplitArg::Test => tapmo::data::cache::Split::Test,
                },
                repeats: repeats.max(1),
                steps,
                guidance,
                mmodality_texts,
                mmodality_samples: 20,
                limit,
                batch,
                seed,
                refine: tapmo::motion::adapt::AdaptOptions {
                    damping: refine_damping,
                    tolerance: refine_tolerance,
                    ..Default::default()
                },
                joint_anchor,
                joint_closing: closing.into(),
            },
            weights,
            evaluator,
            out,
        }),
        Command::Animate {
            mesh,
            prompt,
            seconds,
            steps,
            guidance,
            seed,
            sampler,
            smooth,
            fix_distortion,
            articulate,
            joint_anchor,
            lock,
            base,
            out,
            bones,
            bvh,
            preview,
            save_motion,
            weights,
        } => crate::cli::animate::animate(crate::cli::animate::AnimateArgs {
            smoothing: smooth,
            fix_distortion,
            articulate: articulate.into(),
            joint_anchor,
            mesh,
            prompts: prompt,
            seconds,
            steps,
            guidance,
            seed,
            sampler: match sampler {
                SamplerArg::Ddim => tapmo::diffusion::sample::Sampler::Ddim,
                SamplerArg::Ddpm => tapmo::diffusion::sample::Sampler::Ddpm,
            },
            lock: lock.map(|l| match l {
                LockArg::LowerBody => tapmo::diffusion::animate::BodyPreset::LowerBody,
                LockArg::UpperBody => tapmo::diffusion::animate::BodyPreset::UpperBody,
            }),
            base,
            out,
            bones,
            bvh,
            preview,
            save_motion,
            weights,
        }),
        Command::Data { what } => match what {
            DataWhat::Build {
                data,
                out,
                take_every,
                no_quaternius,
                threads,
                weights,
                refine,
                joint_weight,
                varied_bodies,
            } => crate::cli::data::report::build_cmd(crate::cli::data::report::BuildArgs {
                data,
                out,
                take_every,
                no_quaternius,
                threads,
                weights,
                refine,
                joint_weight,
                varied_bodies,
            }),
            DataWhat::Report { cache } => crate::cli::data::report::report_cmd(&cache),
            DataWhat::Upgrade { cache } => {
                let ix = tapmo::data::cache::Cache::upgrade(&cache)?;
                outln!(
                    "{}: version {}, {} windows",
                    cache.display(),
                    ix.version,
                    ix.items.len()
                );
                Ok(())
            }
            DataWhat::Recaption { cache } => {
                let (n, distinct) = tapmo::data::build::recaption(&cache)?;
                outln!(
                    "{}: {n} windows recaptioned, {distinct} distinct captions",
                    cache.display()
                );
                Ok(())
            }
            DataWhat::Characters(args) => crate::cli::data::characters::run(args),
            DataWhat::Fitting(args) => crate::cli::data::fitting::run(args),
            DataWhat::Body {
                data,
                shape,
                seed,
                take,
                out,
                png,
            } => {
                let shape = match (seed, shape) {
                    (Some(s), _) => tapmo::data::body::Proportions::seeded(s),
                    (None, ShapeArg::Slim) => tapmo::data::body::BodyShape::Slim.proportions(),
                    (None, ShapeArg::Heavy) => tapmo::data::body::BodyShape::Heavy.proportions(),
                };
                crate::cli::data::report::body_cmd(
                    &data,
                    shape,
                    &take,
                    out.as_deref(),
                    png.as_deref(),
                )
            }
        },
        Command::Convert {
            what: ConvertWhat::TextEncoder { from, out },
        } => {
            tapmo::text::MiniLm::convert(&from, &out)?;
            outln!("wrote {}", out.display());
            Ok(())
        }
        Command::Tearing(args) => crate::cli::tearing::run(args),
        Command::Bench {
            which,
            repeats,
            shots,
        } => crate::cli::bench::run(which, repeats, shots),
    }
}

fn bake_cmd(
    input: &Path,
    clip: Option<&str>,
    out: &Path,
    handles: usize,
    influences: InfluencesArg,
    rig: RigArg,
) -> anyhow::Result<()> {
    anyhow::ensure!(handles >= 1, "--handles must be at least 1");
    let c = tapmo::mesh::load(input)?;
    let clip = tapmo::bake::find_clip(&c, clip)
        .with_context(|| format!("baking {}", input.display()))?
        .name
        .clone();
    let influences = match influences {
        InfluencesArg::Auto => Influences::Auto,
        InfluencesArg::Four => Influences::Four,
        InfluencesArg::Eight => Influences::Eight,
    };
    let name = clip.rsplit('|').next().unwrap_or(&clip).to_string();
    if rig == RigArg::Predicted {
        return bake_predicted(input, &c, &clip, out, influences, name);
    }
    let t0 = std::time::Instant::now();
    let baked = bake(
        &c,
        &clip,
        &BakeOptions {
            max_handles: handles,
            ..Default::default()
        },
    )
    .with_context(|| format!("baking {}", input.display()))?;
    let report = export_glb(
        out,
        &c.mesh,
        &baked.rig,
        &baked.motion,
        &ExportOptions {
            influences,
            animation_name: name,
        },
    )?;
    outln!(
        "baked '{clip}' of {}: {} frames, {} handles ({} joints), {:.1} s",
        input.display(),
        baked.motion.frame_count(),
        baked.rig.handle_count(),
        baked.groups.handle_of_joint.len(),
        t0.elapsed().as_secs_f32()
    );
    outln!(
        "fit error vs the skeleton: mean {:.3} % of height, worst frame {:.3} %",
        baked.mean_error * 100.0,
        baked.worst_frame_error * 100.0
    );
    report_onto_skeleton(&c, &baked.rig, &baked.motion, &clip)?;
    outln!(
        "weights: {} per vertex; top-4 vs all: mean {:.4} % max {:.4} %; top-8: mean {:.4} % max {:.4} %",
        report.influences,
        report.top4_mean * 100.0,
        report.top4_max * 100.0,
        report.top8_mean * 100.0,
        report.top8_max * 100.0
    );
    outln!("wrote {} ({} bytes)", out.display(), report.bytes);
    Ok(())
}

/// `tapmo bake --rig predicted`: the clip through the handle predictor's rig.
fn bake_predicted(
    input: &Path,
    c: &Character,
    clip: &str,
    out: &Path,
    influences: Influences,
    name: String,
) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let device = burn::prelude::Device::flex();
    let pred = tapmo::handles::HandlePredictor::load_default(&device)?
        .predict(&c.mesh, tapmo::handles::UpAxis::Y)
        .with_context(|| format!("rigging {}", input.display()))?;
    let clip_ref = tapmo::bake::find_clip(c, Some(clip))?;
    let r = tapmo::bake::refit(c, clip_ref, &pred.rig, Default::default())
        .with_context(|| format!("refitting {}", input.display()))?;
    let report = export_glb(
        out,
        &c.mesh,
        &pred.rig,
        &r.motion,
        &ExportOptions {
            influences,
            animation_name: name,
        },
    )?;
    outln!(
        "refitted '{clip}' of {} through the predicted rig: {} frames, {} handles, {:.1} s",
        input.display(),
        r.motion.frame_count(),
        pred.rig.handle_count(),
        t0.elapsed().as_secs_f32()
    );
    outln!(
        "fit error vs the skeleton: mean {:.3} % of height, worst frame {:.3} %",
        r.mean_error * 100.0,
        r.worst_frame_error * 100.0
    );
    outln!(
        "torn edges (length beyond ×1.5 or ÷1.5 of rest, mean over frames): the clip {:.2} %, the refit {:.2} %",
        r.torn_reference * 100.0,
        r.torn_fit * 100.0
    );
    report_onto_skeleton(c, &pred.rig, &r.motion, clip)?;
    outln!("wrote {} ({} bytes)", out.display(), report.bytes);
    Ok(())
}

/// The handle motion written back onto the character's own skeleton (what an export of a rigged
/// character does), and how far its skin then is from the handle-driven mesh.
fn report_onto_skeleton(
    c: &Character,
    rig: &tapmo::motion::HandleRig,
    motion: &tapmo::motion::HandleMotion,
    clip: &str,
) -> anyhow::Result<()> {
    let Some(skeletal) = c.rig.as_ref() else {
        return Ok(());
    };
    let (_, fit) = tapmo::export::clip_on_skeleton(&c.mesh.positions, skeletal, rig, motion, clip)?;
    outln!(
        "back onto its own {} joints: mean {:.3} % of height, max {:.3} %",
        skeletal.skeleton.len(),
        fit.mean * 100.0,
        fit.max * 100.0
    );
    Ok(())
}

/// The text `tapmo inspect` prints (also shown by the app).
pub fn describe(path: &Path, c: &Character) -> String {
    let m = &c.mesh;
    let topo = Topology::build(m);
    let mut s = String::new();
    let _ = writeln!(s, "{}", path.display());
    let _ = writeln!(
        s,
        "vertices   {} ({} welded)",
        m.vertex_count(),
        topo.vertex_count()
    );
    let _ = writeln!(s, "faces      {}", m.triangles.len());
    let _ = writeln!(s, "edges      {}", topo.edges.len());
    let _ = writeln!(s, "components {}", topo.component_count);
    if let Some(b) = m.bounds() {
        let _ = writeln!(
            s,
            "bounds     min {:.3?} max {:.3?} (height {:.3})",
            b.min.to_array(),
            b.max.to_array(),
            b.size().y
        );
    }
    let _ = writeln!(
        s,
        "uvs        {}",
        if m.uvs.is_empty() { "no" } else { "yes" }
    );
    let _ = writeln!(s, "materials  {}", m.materials.len());
    for (i, mat) in m.materials.iter().enumerate() {
        let tex = mat
            .base_color_texture
            .as_ref()
            .map(|t| format!(", texture {} ({} bytes)", t.mime_type, t.bytes.len()))
            .unwrap_or_default();
        let _ = writeln!(s, "  {i}: {} colour {:.2?}{tex}", mat.name, mat.base_color);
    }
    match &c.rig {
        None => {
            let _ = writeln!(s, "skeleton   none");
        }
        Some(rig) => {
            let sk = &rig.skeleton;
            let _ = writeln!(
                s,
                "skeleton   {} joints, up to {} influences per vertex",
                sk.len(),
                rig.skin.max_influences()
            );
            let depth = sk.depths();
            let totals = rig.skin.joint_totals(sk.len());
            for j in 0..sk.len() {
                let _ = writeln!(
                    s,
                    "  {:indent$}{} (weight {:.1})",
                    "",
                    sk.names[j],
                    totals[j],
                    indent = depth[j] * 2
                );
            }
            let _ = writeln!(s, "clips      {}", rig.clips.len());
            for clip in &rig.clips {
                let _ = writeln!(
                    s,
                    "  {} — {} frames, {:.2} s",
                    clip.name,
                    clip.frame_count(),
                    clip.duration()
                );
            }
        }
    }
    s
}
