//! `tapmo data …`: build and inspect the handle-motion datasets.

pub mod characters;
pub mod fitting;
pub mod report;
