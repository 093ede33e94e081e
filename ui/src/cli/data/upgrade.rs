//! `tapmo data upgrade`: a version-1 cache converted in place to the current motion split.

use std::path::PathBuf;

#[derive(clap::Args)]
pub struct UpgradeArgs {
    pub cache: PathBuf,
}

pub fn run(a: UpgradeArgs) -> anyhow::Result<()> {
    let ix = tapmo::data::cache::Cache::upgrade(&a.cache)?;
    outln!(
        "{}: version {}, {} windows",
        a.cache.display(),
        ix.version,
        ix.items.len()
    );
    Ok(())
}
