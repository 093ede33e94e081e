//! `tapmo data …`: build and inspect the handle-motion datasets, one file per command.

use clap::Subcommand;

mod body;
mod build;
mod characters;
mod fitting;
mod recaption;
mod report;
mod upgrade;

#[derive(Subcommand)]
pub enum DataCommand {
    /// Turn every Bandai take (on the slim and heavy template bodies) and every Quaternius clip into handle
    /// motions with the shipped Handle Predictor, and write the cache (index.json, motions.f32, bodies/).
    Build(build::BuildArgs),
    /// Print the report of a built cache: clips and hours per source and split, captions, fit error.
    Report(report::ReportArgs),
    /// Convert a version-1 cache in place to the current motion split (no refitting; ≈ 1 min).
    Upgrade(upgrade::UpgradeArgs),
    /// Rewrite a cache's Bandai captions as `tapmo data build` makes them now (phrasings, rewordings,
    /// mirrored windows' sides swapped), without refitting (seconds).
    Recaption(recaption::RecaptionArgs),
    /// Seeded procedural characters (humanoids of every proportion with clothes and props, animals,
    /// birds, fish, snakes, tentacled and many-legged bodies) as skinned GLB files with a contact sheet.
    Characters(characters::CharactersArgs),
    /// Fit Bandai takes through a predicted rig with each joint weight, then close their joints the
    /// sampler's ways: fit error, joint gap and torn edges (how the build's joint weight was chosen).
    Fitting(fitting::FittingArgs),
    /// Build a template body: print its figures, write a picture of its skin, or a GLB of it playing a take.
    Body(body::BodyArgs),
}

pub fn run(command: DataCommand) -> anyhow::Result<()> {
    match command {
        DataCommand::Build(a) => build::run(a),
        DataCommand::Report(a) => report::run(a),
        DataCommand::Upgrade(a) => upgrade::run(a),
        DataCommand::Recaption(a) => recaption::run(a),
        DataCommand::Characters(a) => characters::run(a),
        DataCommand::Fitting(a) => fitting::run(a),
        DataCommand::Body(a) => body::run(a),
    }
}
