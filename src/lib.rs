//! TapMo engine: load a mesh, rig it with control handles, drive it with a handle motion, export glTF.
//! See `ARCHITECTURE.md` for the map of parts. No GUI or GPU-surface types live here.

pub mod assets;
pub mod bake;
pub mod characters;
#[cfg(feature = "ml")]
pub mod compute;
pub mod data;
#[cfg(feature = "ml")]
pub mod diffusion;
pub mod error;
#[cfg(feature = "ml")]
pub mod eval;
pub mod export;
#[cfg(feature = "ml")]
pub mod handles;
pub mod math;
pub mod mesh;
pub mod motion;
pub mod parallel;
pub mod project;
pub mod render;
pub mod rig;
#[cfg(feature = "ml")]
pub mod text;
#[cfg(feature = "ml")]
pub mod train_loop;

pub use error::{Error, Result};
