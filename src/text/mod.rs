//! Text encoders: per-token features and a pooled sentence embedding for the diffusion model's conditioning.
//! [`TextEncoder`] is the seam where CLIP or a larger encoder can be plugged in; [`CachedEncoder`] serves
//! repeated prompts from memory.

pub mod bert;
pub mod minilm;

pub use minilm::MiniLm;

use std::collections::VecDeque;
use std::sync::Mutex;

use crate::error::Result;

/// One prompt's features.
#[derive(Clone, Debug, PartialEq)]
pub struct TextFeatures {
    /// Last hidden state of every token (`[CLS]` … `[SEP]`), row-major `len × dim`.
    pub tokens: Vec<f32>,
    pub len: usize,
    pub dim: usize,
    /// Mean of the token states, L2-normalised.
    pub pooled: Vec<f32>,
}

impl TextFeatures {
    pub fn token(&self, i: usize) -> &[f32] {
        &self.tokens[i * self.dim..(i + 1) * self.dim]
    }

    /// The token states padded (with zeros) or cut to `max_tokens`, and the padding mask (true = padding).
    pub fn padded(&self, max_tokens: usize) -> (Vec<f32>, Vec<bool>) {
        let mut out = vec![0.0; max_tokens * self.dim];
        let n = self.len.min(max_tokens);
        out[..n * self.dim].copy_from_slice(&self.tokens[..n * self.dim]);
        (out, (0..max_tokens).map(|i| i >= n).collect())
    }
}

pub trait TextEncoder: Send + Sync {
    /// Width of a token feature.
    fn dim(&self) -> usize;
    /// Most tokens per prompt (including the special tokens); longer prompts are cut.
    fn max_tokens(&self) -> usize;
    fn encode_batch(&self, prompts: &[&str]) -> Result<Vec<TextFeatures>>;

    fn encode(&self, prompt: &str) -> Result<TextFeatures> {
        Ok(self.encode_batch(&[prompt])?.remove(0))
    }
}

/// Cosine similarity of two vectors.
pub fn cosine(a: &[f32], b: &[f32]) -> f32 {
    let dot: f64 = a.iter().zip(b).map(|(x, y)| *x as f64 * *y as f64).sum();
    let na: f64 = a.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    let nb: f64 = b.iter().map(|x| (*x as f64).powi(2)).sum::<f64>().sqrt();
    if na == 0.0 || nb == 0.0 {
        0.0
    } else {
        (dot / (na * nb)) as f32
    }
}

/// Wraps an encoder with a small least-recently-used cache keyed by the exact prompt.
pub struct CachedEncoder<E> {
    inner: E,
    capacity: usize,
    cache: Mutex<VecDeque<(String, TextFeatures)>>,
}

impl<E: TextEncoder> CachedEncoder<E> {
    pub fn new(inner: E, capacity: usize) -> Self {
        Self {
            inner,
            capacity: capacity.max(1),
            cache: Mutex::new(VecDeque::new()),
        }
    }

    pub fn inner(&self) -> &E {
        &self.inner
    }

    pub fn cached(&self) -> usize {
        self.cache.lock().map(|c| c.len()).unwrap_or(0)
    }
}

impl<E: TextEncoder> TextEncoder for CachedEncoder<E> {
    fn dim(&self) -> usize {
        self.inner.dim()
    }

    fn max_tokens(&self) -> usize {
        self.inner.max_tokens()
    }

    fn encode_batch(&self, prompts: &[&str]) -> Result<Vec<TextFeatures>> {
        let mut found: Vec<Option<TextFeatures>> = Vec::with_capacity(prompts.len());
        if let Ok(mut cache) = self.cache.lock() {
            for p in prompts {
                let hit = cache
                    .iter()
                    .position(|(k, _)| k == p)
                    .and_then(|i| cache.remove(i));
                found.push(hit.as_ref().map(|(_, f)| f.clone()));
                if let Some(entry) = hit {
                    cache.push_back(entry);
                }
            }
        } else {
            found.resize(prompts.len(), None);
        }
        let missing: Vec<&str> = prompts
            .iter()
            .zip(&found)
            .filter(|(_, f)| f.is_none())
            .map(|(p, _)| *p)
            .collect();
        let mut fresh = if missing.is_empty() {
            Vec::new()
        } else {
            self.inner.encode_batch(&missing)?
        }
        .into_iter();
        let out: Vec<TextFeatures> = found
            .into_iter()
            .map(|f| f.or_else(|| fresh.next()))
            .collect::<Option<_>>()
            .ok_or_else(|| {
                crate::Error::invalid("text encoder", "returned fewer features than prompts")
            })?;
        if let Ok(mut cache) = self.cache.lock() {
            for (p, f) in prompts.iter().zip(&out) {
                if !cache.iter().any(|(k, _)| k == p) {
                    cache.push_back((p.to_string(), f.clone()));
                }
            }
            while cache.len() > self.capacity {
                cache.pop_front();
            }
        }
        Ok(out)
    }
}
