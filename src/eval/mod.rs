//! Evaluation (paper §4): the text–motion evaluator (`model.rs`, trained contrastively by `train.rs`), the
//! metrics (`metrics.rs`: R-Precision, FID, MM-Dist, Diversity, MModality, ARAP, Handle-FID, foot sliding,
//! jitter), the benchmark that scores the shipped model against its baselines (`bench.rs`) and the
//! per-prompt checks (`prompts.rs`).

pub mod bench;
pub mod metrics;
pub mod model;
pub mod prompts;
pub mod train;

use burn::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use model::{EvaluatorConfig, EvaluatorNet};

use crate::error::{Error, Result};
use crate::motion::HandleMotion;

const REBUILD: &str = "retrain it with `tapmo train evaluator` (see assets/models/MANIFEST.md)";
pub const WEIGHTS_FILE: &str = "evaluator.bpk";

pub fn default_weights() -> PathBuf {
    crate::assets::models_dir().join(WEIGHTS_FILE)
}

/// The evaluator's config and the motion statistics it normalises with (those of the dataset cache).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EvaluatorMeta {
    pub config: EvaluatorConfig,
    pub mean: Vec<f32>,
    pub std: Vec<f32>,
    /// The text encoder whose sentence embeddings the text head reads.
    pub text_encoder: String,
}

pub struct Evaluator {
    pub net: EvaluatorNet,
    pub meta: EvaluatorMeta,
    device: Device,
}

/// Motions per forward pass when embedding.
const CHUNK: usize = 64;

impl Evaluator {
    pub fn new(meta: EvaluatorMeta, device: &Device) -> Result<Self> {
        crate::compute::check_statistics(
            "evaluator",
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

    /// The network without its autodiff graph, for the CPU: what validation reads and training writes.
    pub(crate) fn for_inference(&self) -> Self {
        Self {
            net: self.net.valid(),
            meta: self.meta.clone(),
            device: Device::flex(),
        }
    }

    pub fn load(path: &Path, device: &Device) -> Result<Self> {
        let build = |meta| Self::new(meta, device);
        crate::compute::load_with_meta(path, "evaluator", REBUILD, build, |e: &mut Self| &mut e.net)
    }

    pub fn save(&self, path: &Path) -> Result<()> {
        crate::compute::save_with_meta(&self.net, &self.meta, path, "evaluator")
    }

    /// Unit embeddings of motions in raw units (normalised body space), longer ones cut to the config's
    /// `max_frames`.
    pub fn embed_motions(&self, motions: &[&HandleMotion]) -> Result<Vec<Vec<f32>>> {
        let f = self.meta.config.features();
        let mut out = Vec::with_capacity(motions.len());
        for chunk in motions.chunks(CHUNK) {
            for m in chunk {
                if m.handle_count != self.meta.config.handles {
                    return Err(Error::invalid(
                        "evaluator",
                        format!(
                            "a motion of {} handles, the evaluator reads {}",
                            m.handle_count, self.meta.config.handles
                        ),
                    ));
                }
            }
            let normalized: Vec<Vec<f32>> = chunk
                .iter()
                .map(|m| {
                    let frames = m.frame_count().min(self.meta.config.max_frames);
                    crate::compute::normalize(
                        &m.data[..frames * f],
                        &self.meta.mean,
                        &self.meta.std,
                    )
                })
                .collect();
            let refs: Vec<&[f32]> = normalized.iter().map(Vec::as_slice).collect();
            let (x, valid) = motion_batch(&refs, f, self.net.patch(), &self.device);
            out.extend(to_rows(self.net.encode_motion(x, valid))?);
        }
        Ok(out)
    }

    /// Unit embeddings of sentence embeddings (the text encoder's pooled output).
    pub fn embed_texts(&self, pooled: &[&[f32]]) -> Result<Vec<Vec<f32>>> {
        let d = self.meta.config.text_dim;
        let mut out = Vec::with_capacity(pooled.len());
        for chunk in pooled.chunks(CHUNK) {
            if let Some(p) = chunk.iter().find(|p| p.len() != d) {
                return Err(Error::invalid(
                    "evaluator",
                    format!(
                        "a text feature of width {}, the evaluator reads {d}",
                        p.len()
                    ),
                ));
            }
            let flat: Vec<f32> = chunk.iter().flat_map(|p| p.iter().copied()).collect();
            let t = Tensor::<2>::from_data(TensorData::new(flat, [chunk.len(), d]), &self.device);
            out.extend(to_rows(self.net.encode_text(t))?);
        }
        Ok(out)
    }
}

/// Pads normalised motions (`frames × f` each) to one length, a multiple of `patch`: `[B, N, F]` and the
/// `[B, N / patch]` token validity (1 = holds frames).
pub fn motion_batch(
    motions: &[&[f32]],
    f: usize,
    patch: usize,
    device: &Device,
) -> (Tensor<3>, Tensor<2>) {
    let b = motions.len();
    let frames = |m: &[f32]| m.len() / f;
    let n = motions
        .iter()
        .map(|m| frames(m))
        .max()
        .unwrap_or(1)
        .max(1)
        .div_ceil(patch)
        * patch;
    let tokens = n / patch;
    let mut x = vec![0.0f32; b * n * f];
    let mut valid = vec![0.0f32; b * tokens];
    for (i, m) in motions.iter().enumerate() {
        x[i * n * f..i * n * f + m.len()].copy_from_slice(m);
        valid[i * tokens..i * tokens + frames(m).div_ceil(patch)].fill(1.0);
    }
    (
        Tensor::from_data(TensorData::new(x, [b, n, f]), device),
        Tensor::from_data(TensorData::new(valid, [b, tokens]), device),
    )
}

fn to_rows(t: Tensor<2>) -> Result<Vec<Vec<f32>>> {
    let [_, d] = t.dims();
    let v: Vec<f32> = t
        .into_data()
        .try_to_vec()
        .map_err(|e| Error::invalid("evaluator", format!("{e:?}")))?;
    Ok(v.chunks(d.max(1)).map(<[f32]>::to_vec).collect())
}
