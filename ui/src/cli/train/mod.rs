//! `tapmo train …`: the networks' trainers, one file each.

use clap::Subcommand;

mod adaptation;
mod diffusion;
mod evaluator;
mod handles;

#[derive(Subcommand)]
pub enum TrainCommand {
    /// The Mesh Handle Predictor, on the rigged Quaternius characters (resumes from `<out>.ckpt/`).
    Handles(handles::HandlesArgs),
    /// The shape-aware motion diffusion model, on a cache from `tapmo data build` (resumes from `<out>.ckpt/`).
    Diffusion(diffusion::DiffusionArgs),
    /// The δ head of a trained diffusion model, on ARAP pseudo-labels (paper Eq. 13–14; resumes from
    /// `<out>.adapt.ckpt/`). Only the δ head changes.
    Adaptation(adaptation::AdaptationArgs),
    /// The text–motion evaluator of `tapmo eval`, contrastively on the cache's training split (resumes
    /// from `<out>.ckpt/`).
    Evaluator(evaluator::EvaluatorArgs),
}

pub fn run(command: TrainCommand) -> anyhow::Result<()> {
    match command {
        TrainCommand::Handles(a) => handles::run(a),
        TrainCommand::Diffusion(a) => diffusion::run(a),
        TrainCommand::Adaptation(a) => adaptation::run(a),
        TrainCommand::Evaluator(a) => evaluator::run(a),
    }
}
