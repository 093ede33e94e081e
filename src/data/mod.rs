//! Datasets from the public sources in `../shared/data` (Motion data issue): the Bandai Namco archives,
//! captions, clip normalisation and windows, template bodies, takes retargeted onto procedural humanoids, and the handle-motion cache built by
//! `tapmo data build`.

pub mod bandai;
pub mod body;
#[cfg(feature = "ml")]
pub mod build;
pub mod cache;
pub mod captions;
pub mod clips;
#[cfg(feature = "ml")]
pub mod reach;
pub mod retarget;
