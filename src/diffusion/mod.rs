//! Shape-aware motion diffusion (paper §3.2): the denoiser, the noise schedule and samplers, and training
//! on the handle-motion cache.
//!
//! Status: the denoiser, schedule, DDIM/DDPM sampling with classifier-free guidance, locks and presets,
//! chained prompts, L_m training and `tapmo animate` exist. Still to come (see the diffusion issue): L_h,
//! L_a and the δ fine-tune (the δ head is in the network but untrained, so it is not applied yet).

pub mod animate;
pub mod model;
pub mod sample;
pub mod schedule;
pub mod train;

use burn::prelude::*;
use burn::store::{BurnpackStore, ModuleSnapshot};
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use model::{Denoiser, DenoiserConfig};

use crate::error::{Error, Result};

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
}

pub struct MotionDiffusion {
    pub net: Denoiser,
    pub meta: DiffusionMeta,
    device: Device,
}

fn asset_error(path: &Path, problem: impl std::fmt::Display) -> Error {
    Error::Asset {
        path: path.to_path_buf(),
        problem: problem.to_string(),
        rebuild: REBUILD.into(),
    }
}

impl MotionDiffusion {
    pub fn new(meta: DiffusionMeta, device: &Device) -> Result<Self> {
        let f = meta.config.features();
        if meta.mean.len() != f || meta.std.len() != f {
            return Err(Error::invalid(
                "motion diffusion",
                format!(
                    "statistics have {} / {} values, the config's frames have {f}",
                    meta.mean.len(),
                    meta.std.len()
                ),
            ));
        }
        Ok(Self {
            net: meta.config.init(device),
            meta,
            device: device.clone(),
        })
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Loads `<file>.bpk` and its `<file>.json` metadata.
    pub fn load(path: &Path, device: &Device) -> Result<Self> {
        let meta_path = path.with_extension("json");
        let text = std::fs::read_to_string(&meta_path)
            .map_err(|e| asset_error(&meta_path, format!("cannot read: {e}")))?;
        let meta: DiffusionMeta = serde_json::from_str(&text)
            .map_err(|e| asset_error(&meta_path, format!("not diffusion metadata: {e}")))?;
        let mut m = Self::new(meta, device)?;
        crate::compute::load_burnpack(&mut m.net, path, None, REBUILD)?;
        Ok(m)
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        let mut store = BurnpackStore::from_bytes(None);
        self.net
            .save_into(&mut store)
            .map_err(|e| Error::invalid("saving the diffusion model", e.to_string()))?;
        let bytes = store
            .get_bytes()
            .map_err(|e| Error::invalid("saving the diffusion model", e.to_string()))?;
        crate::error::write_atomic(path, &bytes)?;
        let meta = serde_json::to_vec_pretty(&self.meta)
            .map_err(|e| Error::invalid("saving the diffusion model", e.to_string()))?;
        crate::error::write_atomic(&path.with_extension("json"), &meta)
    }

    pub fn normalize(&self, raw: &[f32]) -> Vec<f32> {
        let f = self.meta.mean.len();
        raw.iter()
            .enumerate()
            .map(|(i, x)| (x - self.meta.mean[i % f]) / self.meta.std[i % f])
            .collect()
    }

    pub fn denormalize(&self, x: &[f32]) -> Vec<f32> {
        let f = self.meta.mean.len();
        x.iter()
            .enumerate()
            .map(|(i, x)| x * self.meta.std[i % f] + self.meta.mean[i % f])
            .collect()
    }
}
