//! `tapmo train …`: the networks' trainers.

pub mod diffusion;
pub mod handles;
