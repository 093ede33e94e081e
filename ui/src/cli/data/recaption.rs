//! `tapmo data recaption`: a built cache's Bandai captions rewritten as the build makes them now.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct RecaptionArgs {
    pub cache: PathBuf,
}

pub fn run(a: RecaptionArgs) -> anyhow::Result<()> {
    let (n, distinct) = tapmo::data::build::recaption(&a.cache)?;
    outln!(
        "{}: {n} windows recaptioned, {distinct} distinct captions",
        a.cache.display()
    );
    Ok(())
}
