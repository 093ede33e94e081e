//! The shape-aware denoiser: a transformer decoder whose self-attention runs over patches of frames and
//! whose cross-attention memory is `[shape token f_φ, timestep token, text tokens…]` (paper §3.2). It
//! predicts x̂₀ (normalised features, not noise) and, from a second head, the adaptation δ (local handle
//! translations, `K × 3` per frame).

use burn::module::Param;
use burn::nn::transformer::{
    TransformerDecoder, TransformerDecoderConfig, TransformerDecoderInput,
};
use burn::nn::{Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::gelu;

#[derive(Config, Debug)]
pub struct DenoiserConfig {
    /// Handles K; a frame has `9K + 9` features.
    #[config(default = 30)]
    pub handles: usize,
    #[config(default = 128)]
    pub d_model: usize,
    #[config(default = 4)]
    pub layers: usize,
    #[config(default = 4)]
    pub heads: usize,
    #[config(default = 512)]
    pub d_ff: usize,
    /// Frames per self-attention token.
    #[config(default = 4)]
    pub patch: usize,
    #[config(default = 196)]
    pub max_frames: usize,
    /// Width of the text encoder's token features.
    #[config(default = 384)]
    pub text_dim: usize,
    /// Width of the handle predictor's shape feature.
    #[config(default = 256)]
    pub shape_dim: usize,
    #[config(default = 0.1)]
    pub dropout: f64,
}

impl DenoiserConfig {
    pub fn features(&self) -> usize {
        9 * self.handles + 9
    }

    pub fn max_tokens(&self) -> usize {
        self.max_frames.div_ceil(self.patch)
    }

    pub fn init(&self, device: &Device) -> Denoiser {
        let d = self.d_model;
        let f = self.features();
        let p = self.patch;
        Denoiser {
            patch_in: LinearConfig::new(p * f, d).init(device),
            position: Param::from_tensor(Tensor::zeros([self.max_tokens(), d], device)),
            time_1: LinearConfig::new(d, d).init(device),
            time_2: LinearConfig::new(d, d).init(device),
            text_in: LinearConfig::new(self.text_dim, d).init(device),
            shape_in: LinearConfig::new(self.shape_dim, d).init(device),
            decoder: TransformerDecoderConfig::new(d, self.d_ff, self.heads, self.layers)
                .with_dropout(self.dropout)
                .with_norm_first(true)
                .init(device),
            out_x: LinearConfig::new(d, p * f).init(device),
            out_delta: LinearConfig::new(d, p * 3 * self.handles).init(device),
            d_model: d,
            patch: p,
            features: f,
            handles: self.handles,
        }
    }
}

#[derive(Module, Debug)]
pub struct Denoiser {
    patch_in: Linear,
    /// Learned position of each frame token (added to a sinusoid so untrained positions still differ).
    position: Param<Tensor<2>>,
    time_1: Linear,
    time_2: Linear,
    text_in: Linear,
    shape_in: Linear,
    decoder: TransformerDecoder,
    out_x: Linear,
    out_delta: Linear,
    #[module(skip)]
    d_model: usize,
    #[module(skip)]
    patch: usize,
    #[module(skip)]
    features: usize,
    #[module(skip)]
    handles: usize,
}

/// One batch of denoiser inputs.
pub struct DenoiserInput {
    /// `[B, N, F]` noisy normalised motion; `N` a multiple of the patch size.
    pub x_t: Tensor<3>,
    /// `B` diffusion steps (0 … T−1).
    pub t: Vec<f32>,
    /// `[B, L, text_dim]` text token features.
    pub text: Tensor<3>,
    /// `[B, L]`, true where a text token is padding (or dropped for the unconditional pass).
    pub text_pad: Tensor<2, Bool>,
    /// `[B, shape_dim]` shape features (zeros for the unconditional pass).
    pub shape: Tensor<2>,
    /// `[B, N / patch]`, true where a frame token is padding.
    pub frame_pad: Tensor<2, Bool>,
}

/// The δ head's output unit, in body heights: its targets are centimetre-scale on a 1.7 m body.
pub const DELTA_UNIT: f32 = 0.01;

pub struct DenoiserOutput {
    /// `[B, N, F]`.
    pub x0: Tensor<3>,
    /// `[B, N, 3K]`, in units of [`DELTA_UNIT`].
    pub delta: Tensor<3>,
}

/// `[n, d]` sinusoidal embeddings of `positions`.
pub fn sinusoid(positions: &[f32], d: usize, device: &Device) -> Tensor<2> {
    let half = d / 2;
    let mut v = vec![0.0f32; positions.len() * d];
    for (i, &p) in positions.iter().enumerate() {
        for k in 0..half {
            let freq = (-(10_000f32.ln()) * k as f32 / half as f32).exp();
            v[i * d + k] = (p * freq).sin();
            v[i * d + half + k] = (p * freq).cos();
        }
    }
    Tensor::from_data(TensorData::new(v, [positions.len(), d]), device)
}

impl Denoiser {
    pub fn patch(&self) -> usize {
        self.patch
    }

    pub fn features(&self) -> usize {
        self.features
    }

    pub fn handles(&self) -> usize {
        self.handles
    }

    pub fn forward(&self, input: DenoiserInput) -> DenoiserOutput {
        let [b, n, _] = input.x_t.dims();
        self.heads(self.hidden(input), b, n)
    }

    /// The decoder's output, `[B, N / patch, d]`: what both heads read.
    pub fn hidden(&self, input: DenoiserInput) -> Tensor<3> {
        let [b, n, f] = input.x_t.dims();
        let device = input.x_t.device();
        let (p, d) = (self.patch, self.d_model);
        let tokens = n / p;
        let x = input.x_t.reshape([b, tokens, p * f]);
        let pos_ids: Vec<f32> = (0..tokens).map(|i| i as f32).collect();
        let pos = self.position.val().slice([0..tokens, 0..d]) + sinusoid(&pos_ids, d, &device);
        let h = self.patch_in.forward(x) + pos.unsqueeze_dim::<3>(0);
        // Timestep token: sinusoid → MLP.
        let temb = sinusoid(&input.t, d, &device);
        let temb = self.time_2.forward(gelu(self.time_1.forward(temb)));
        let shape = self.shape_in.forward(input.shape);
        let text = self.text_in.forward(input.text);
        let memory = Tensor::cat(
            vec![
                shape.unsqueeze_dim::<3>(1),
                temb.unsqueeze_dim::<3>(1),
                text,
            ],
            1,
        );
        let always =
            Tensor::<2, Bool>::from_data(TensorData::new(vec![false; b * 2], [b, 2]), &device);
        let memory_pad = Tensor::cat(vec![always, input.text_pad], 1);
        self.decoder.forward(
            TransformerDecoderInput::new(h, memory)
                .memory_mask_pad(memory_pad)
                .target_mask_pad(input.frame_pad),
        )
    }

    /// x̂₀ and δ (in units of [`DELTA_UNIT`]) of `b` motions of `n` frames from their hidden tokens.
    pub fn heads(&self, hidden: Tensor<3>, b: usize, n: usize) -> DenoiserOutput {
        let x0 = self
            .out_x
            .forward(hidden.clone())
            .reshape([b, n, self.features]);
        DenoiserOutput {
            x0,
            delta: self.delta_head(hidden, b, n),
        }
    }

    /// δ alone (the adaptation fine-tune trains only this head).
    pub fn delta_head(&self, hidden: Tensor<3>, b: usize, n: usize) -> Tensor<3> {
        self.out_delta
            .forward(hidden)
            .reshape([b, n, 3 * self.handles])
    }
}
