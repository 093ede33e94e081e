//! `tapmo convert …`: rebuild a shipped asset from its upstream files.

use clap::Subcommand;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum ConvertCommand {
    /// all-MiniLM-L6-v2 from its Hugging Face folder (model.safetensors, tokenizer.json) to an f16 burnpack.
    TextEncoder(TextEncoderArgs),
}

#[derive(clap::Args)]
pub struct TextEncoderArgs {
    /// The folder holding model.safetensors and tokenizer.json.
    #[arg(long)]
    pub from: PathBuf,
    /// Where to write minilm-l6-v2.f16.bpk and tokenizer.json.
    #[arg(long, default_value = "assets/models/text")]
    pub out: PathBuf,
}

pub fn run(command: ConvertCommand) -> anyhow::Result<()> {
    match command {
        ConvertCommand::TextEncoder(a) => {
            tapmo::text::MiniLm::convert(&a.from, &a.out)?;
            outln!("wrote {}", a.out.display());
            Ok(())
        }
    }
}
