//! The text–motion evaluator (after Guo et al. 2022 and TMR): a motion encoder over normalised
//! [`HandleMotion`](crate::motion::HandleMotion) frames and a text head over the sentence embedding of the
//! frozen text encoder, both ending in L2-normalised vectors of one joint space.

use burn::nn::transformer::{
    TransformerEncoder, TransformerEncoderConfig, TransformerEncoderInput,
};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::gelu;

use crate::diffusion::model::sinusoid;

#[derive(Config, Debug)]
pub struct EvaluatorConfig {
    /// Handles K; a frame has `9K + 9` features.
    #[config(default = 30)]
    pub handles: usize,
    #[config(default = 128)]
    pub d_model: usize,
    #[config(default = 2)]
    pub layers: usize,
    #[config(default = 4)]
    pub heads: usize,
    /// Frames per attention token.
    #[config(default = 4)]
    pub patch: usize,
    #[config(default = 196)]
    pub max_frames: usize,
    /// Width of the text encoder's sentence embedding.
    #[config(default = 384)]
    pub text_dim: usize,
    /// Width of the joint embedding space.
    #[config(default = 256)]
    pub embed: usize,
    #[config(default = 0.1)]
    pub dropout: f64,
}

impl EvaluatorConfig {
    pub fn features(&self) -> usize {
        9 * self.handles + 9
    }

    pub fn init(&self, device: &Device) -> EvaluatorNet {
        let (d, f, p) = (self.d_model, self.features(), self.patch);
        EvaluatorNet {
            patch_in: LinearConfig::new(p * f, d).init(device),
            encoder: TransformerEncoderConfig::new(d, 4 * d, self.heads, self.layers)
                .with_dropout(self.dropout)
                .with_norm_first(true)
                .init(device),
            motion_out: LinearConfig::new(d, self.embed).init(device),
            text_1: LinearConfig::new(self.text_dim, d).init(device),
            text_2: LinearConfig::new(d, self.embed).init(device),
            patch: p,
            features: f,
            d_model: d,
        }
    }
}

#[derive(Module, Debug)]
pub struct EvaluatorNet {
    patch_in: Linear,
    encoder: TransformerEncoder,
    motion_out: Linear,
    text_1: Linear,
    text_2: Linear,
    #[module(skip)]
    patch: usize,
    #[module(skip)]
    features: usize,
    #[module(skip)]
    d_model: usize,
}

fn l2_normalize(x: Tensor<2>) -> Tensor<2> {
    let norm = x.clone().powi_scalar(2).sum_dim(1).sqrt().clamp_min(1e-6);
    x / norm
}

impl EvaluatorNet {
    pub fn patch(&self) -> usize {
        self.patch
    }

    pub fn features(&self) -> usize {
        self.features
    }

    /// `motion` `[B, N, F]` normalised frames (`N` a multiple of the patch), `valid` `[B, N / patch]`
    /// 1 where a token holds frames, 0 for padding → `[B, embed]` unit vectors.
    pub fn encode_motion(&self, motion: Tensor<3>, valid: Tensor<2>) -> Tensor<2> {
        let [b, n, f] = motion.dims();
        let device = motion.device();
        let tokens = n / self.patch;
        let x = motion.reshape([b, tokens, self.patch * f]);
        let pos_ids: Vec<f32> = (0..tokens).map(|i| i as f32).collect();
        let pos = sinusoid(&pos_ids, self.d_model, &device);
        let h = self.patch_in.forward(x) + pos.unsqueeze_dim::<3>(0);
        let pad = valid.clone().lower_elem(0.5);
        let h = self
            .encoder
            .forward(TransformerEncoderInput::new(h).mask_pad(pad));
        // Mean over the valid tokens only.
        let w = valid.clone().unsqueeze_dim::<3>(2);
        let pooled =
            (h * w).sum_dim(1).reshape([b, self.d_model]) / valid.sum_dim(1).clamp_min(1.0);
        l2_normalize(self.motion_out.forward(pooled))
    }

    /// `text` `[B, text_dim]` sentence embeddings → `[B, embed]` unit vectors.
    pub fn encode_text(&self, text: Tensor<2>) -> Tensor<2> {
        l2_normalize(self.text_2.forward(gelu(self.text_1.forward(text))))
    }
}
