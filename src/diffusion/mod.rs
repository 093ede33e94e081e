//! Shape-aware motion diffusion (paper §3.2): the denoiser, the noise schedule and samplers, and training
//! on the handle-motion cache.
//!
//! Status: the denoiser, schedule, DDIM/DDPM sampling with classifier-free guidance (one motion or a
//! batch), locks and presets, a temporal filter on the result (`motion::smooth`), chained prompts, L_m
//! training with the optional spring and adversarial losses L_h and L_a (`losses`), the δ head's ARAP
//! pseudo-label fine-tune (`adapt_train`) and `tapmo animate` exist; `eval` measures them.

pub mod adapt_train;
pub mod animate;
pub mod foot_loss;
pub mod joint_loss;
pub mod losses;
pub mod model;
pub mod sample;
pub mod schedule;
pub mod train;

use burn::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use model::{Denoiser, DenoiserConfig};

use crate::error::Result;

/// The shipped weights, `assets/models/diffusion.bpk`.
pub fn default_weights() -> std::path::PathBuf {
    crate::assets::models_dir().join("diffusion.bpk")
}

const REBUILD: &str = "retrain it with `tapmo train diffusion` (see assets/models/MANIFEST.md)";

/// What a trained model needs beside its weights: the network's config and the dataset's feature
/// statistics (the model works on `(x − mean) / std`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DiffusionMeta {
    pub config: DenoiserConfig,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    /// The text encoder whose token features the model was trained on.
    pub text_encoder: String,
    pub max_text_tokens: usize,
    /// How the δ head was fine-tuned (`tapmo train adaptation`); `None` while it is untrained, and then it
    /// is never applied.
    #[serde(default)]
    pub adaptation: Option<adapt_train::AdaptationRecord>,
}

pub struct MotionDiffusion {
    pub net: Denoiser,
    pub meta: DiffusionMeta,
    device: Device,
}

impl MotionDiffusion {
    pub fn new(meta: DiffusionMeta, device: &Device) -> Result<Self> {
        crate::compute::check_statistics(
            "motion diffusion",
            &meta.mean,
            &meta.std,
            meta.config.features(),
        )?;
        Ok(Self {
            net: meta.config.init(device),
            meta,
            device: device.clone(),
        })
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The network without its autodiff graph, for the CPU: what validation reads and training writes.
    pub(crate) fn for_inference(&self) -> Self {
        Self {
            net: self.net.valid(),
            meta: self.meta.clone(),
            device: Device::flex(),
        }
    }

    /// Loads `<file>.bpk` and its `<file>.json` metadata.
    pub fn load(path: &Path, device: &Device) -> Result<Self> {
        let build = |meta| Self::new(meta, device);
        crate::compute::load_with_meta(path, "diffusion", REBUILD, build, |m: &mut Self| &mut m.net)
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        crate::compute::save_with_meta(&self.net, &self.meta, path, "diffusion model")
    }

    pub fn normalize(&self, raw: &[f32]) -> Vec<f32> {
        crate::compute::normalize(raw, &self.meta.mean, &self.meta.std)
    }

    pub fn denormalize(&self, x: &[f32]) -> Vec<f32> {
        let f = self.meta.mean.len();
        x.iter()
            .enumerate()
            .map(|(i, x)| x * self.meta.std[i % f] + self.meta.mean[i % f])
            .collect()
    }
}
