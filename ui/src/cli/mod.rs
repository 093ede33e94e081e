//! Headless subcommands: the same engine as the app. Each command's file owns its clap arguments (their
//! doc comments are its `--help`) and its `run`; a group (`train …`, `data …`, `convert …`) is a
//! sub-enum in its own file.

use clap::{Parser, Subcommand};

mod animate;
mod args;
mod bake;
pub(crate) mod bench;
mod convert;
mod data;
mod eval;
mod inspect;
mod progress;
mod rig;
mod tearing;
mod train;

#[derive(Parser)]
#[command(
    name = "tapmo",
    version,
    about = "Animate rigless 3D characters from text. With no subcommand, opens the app.",
    args_conflicts_with_subcommands = true
)]
pub struct Args {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// A character (.obj, .gltf, .glb) or a project (.tapmo) for the app to open, instead of the
    /// last one it had open
    #[arg(value_name = "FILE")]
    pub open: Option<std::path::PathBuf>,
}

#[derive(Subcommand)]
pub enum Command {
    /// Print what a mesh file holds: vertices, faces, components, bounds, skeleton and clips.
    Inspect(inspect::InspectArgs),
    /// Convert a rigged character's clip to handles + a handle motion and export it as a skinned GLB.
    Bake(bake::BakeArgs),
    /// Predict control handles and skinning weights for any mesh (no rig needed).
    Rig(rig::RigArgs),
    /// Animate any mesh from text: predict handles, sample the motion, export a skinned, animated GLB.
    Animate(animate::AnimateArgs),
    /// Train a network.
    #[command(subcommand)]
    Train(train::TrainCommand),
    /// Build and inspect the handle-motion datasets.
    #[command(subcommand)]
    Data(data::DataCommand),
    /// Rebuild a shipped asset from its upstream files (see README: Rebuilding assets).
    #[command(subcommand)]
    Convert(convert::ConvertCommand),
    /// Score the diffusion model and its baselines on a split of the cache (the paper's Tables 1 and 2).
    Eval(eval::EvalArgs),
    /// Animate every mesh of a folder with a few prompts and print the share of torn edges per
    /// character and way of closing the joints, beside real skinned motion where the file has a clip.
    Tearing(tearing::TearingArgs),
    /// Measure the engine's speed and print medians.
    Bench(bench::BenchArgs),
}

pub fn run(command: Command) -> anyhow::Result<()> {
    match command {
        Command::Inspect(a) => inspect::run(a),
        Command::Bake(a) => bake::run(a),
        Command::Rig(a) => rig::run(a),
        Command::Animate(a) => animate::run(a),
        Command::Train(c) => train::run(c),
        Command::Data(c) => data::run(c),
        Command::Convert(c) => convert::run(c),
        Command::Eval(a) => eval::run(a),
        Command::Tearing(a) => tearing::run(a),
        Command::Bench(a) => bench::run(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_file_alone_opens_the_app_on_it_and_a_subcommand_takes_its_own_arguments() {
        let app = Args::try_parse_from(["tapmo", "horse.glb"]).expect("a file to open");
        assert!(app.command.is_none());
        assert_eq!(app.open.as_deref(), Some(std::path::Path::new("horse.glb")));
        let rig = Args::try_parse_from(["tapmo", "rig", "horse.glb"]).expect("the rig command");
        assert!(matches!(rig.command, Some(Command::Rig(_))) && rig.open.is_none());
        assert!(Args::try_parse_from(["tapmo", "a.glb", "b.glb"]).is_err());
    }
}
