//! A BERT encoder in burn (the architecture of all-MiniLM-L6-v2): per-token last hidden states.
//!
//! Field names follow Hugging Face's state dict so a checkpoint loads with two renames
//! (`attention.self.` → `attention.self_attn.`, `LayerNorm` → `layer_norm`).

use burn::nn::{Embedding, EmbeddingConfig, LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{gelu, softmax};

#[derive(Config, Debug)]
pub struct BertConfig {
    #[config(default = 30522)]
    pub vocab_size: usize,
    #[config(default = 384)]
    pub hidden_size: usize,
    #[config(default = 6)]
    pub num_hidden_layers: usize,
    #[config(default = 12)]
    pub num_attention_heads: usize,
    #[config(default = 1536)]
    pub intermediate_size: usize,
    #[config(default = 512)]
    pub max_position_embeddings: usize,
    #[config(default = 2)]
    pub type_vocab_size: usize,
    #[config(default = 1e-12)]
    pub layer_norm_eps: f64,
}

#[derive(Module, Debug)]
pub struct Embeddings {
    pub word_embeddings: Embedding,
    pub position_embeddings: Embedding,
    pub token_type_embeddings: Embedding,
    pub layer_norm: LayerNorm,
}

#[derive(Module, Debug)]
pub struct SelfAttention {
    pub query: Linear,
    pub key: Linear,
    pub value: Linear,
}

#[derive(Module, Debug)]
pub struct DenseNorm {
    pub dense: Linear,
    pub layer_norm: LayerNorm,
}

#[derive(Module, Debug)]
pub struct Attention {
    pub self_attn: SelfAttention,
    pub output: DenseNorm,
}

#[derive(Module, Debug)]
pub struct Dense {
    pub dense: Linear,
}

#[derive(Module, Debug)]
pub struct Layer {
    pub attention: Attention,
    pub intermediate: Dense,
    pub output: DenseNorm,
}

#[derive(Module, Debug)]
pub struct Encoder {
    pub layer: Vec<Layer>,
}

#[derive(Module, Debug)]
pub struct Bert {
    pub embeddings: Embeddings,
    pub encoder: Encoder,
    #[module(skip)]
    heads: usize,
}

impl BertConfig {
    pub fn init(&self, device: &Device) -> Bert {
        let ln = || {
            LayerNormConfig::new(self.hidden_size)
                .with_epsilon(self.layer_norm_eps)
                .init(device)
        };
        let lin = |i, o| LinearConfig::new(i, o).init(device);
        let h = self.hidden_size;
        Bert {
            embeddings: Embeddings {
                word_embeddings: EmbeddingConfig::new(self.vocab_size, h).init(device),
                position_embeddings: EmbeddingConfig::new(self.max_position_embeddings, h)
                    .init(device),
                token_type_embeddings: EmbeddingConfig::new(self.type_vocab_size, h).init(device),
                layer_norm: ln(),
            },
            encoder: Encoder {
                layer: (0..self.num_hidden_layers)
                    .map(|_| Layer {
                        attention: Attention {
                            self_attn: SelfAttention {
                                query: lin(h, h),
                                key: lin(h, h),
                                value: lin(h, h),
                            },
                            output: DenseNorm {
                                dense: lin(h, h),
                                layer_norm: ln(),
                            },
                        },
                        intermediate: Dense {
                            dense: lin(h, self.intermediate_size),
                        },
                        output: DenseNorm {
                            dense: lin(self.intermediate_size, h),
                            layer_norm: ln(),
                        },
                    })
                    .collect(),
            },
            heads: self.num_attention_heads,
        }
    }
}

impl Bert {
    /// `ids`: `[batch, len]` token ids; `mask`: `[batch, len]`, true where a token is padding.
    /// Returns the last hidden states `[batch, len, hidden]`.
    pub fn forward(&self, ids: Tensor<2, Int>, mask: Tensor<2, Bool>) -> Tensor<3> {
        let [b, l] = ids.dims();
        let device = ids.device();
        let positions = Tensor::<1, Int>::arange(0..l as i64, &device)
            .unsqueeze_dim::<2>(0)
            .repeat_dim(0, b);
        let types = Tensor::<2, Int>::zeros([b, l], &device);
        let e = &self.embeddings;
        let x = e.word_embeddings.forward(ids)
            + e.position_embeddings.forward(positions)
            + e.token_type_embeddings.forward(types);
        let mut x = e.layer_norm.forward(x);
        // Padding keys get a large negative score (Hugging Face uses the dtype's minimum).
        let key_bias = Tensor::<2>::zeros([b, l], &device)
            .mask_fill(mask, -1e9)
            .reshape([b, 1, 1, l]);
        for layer in &self.encoder.layer {
            x = layer.forward(x, key_bias.clone(), self.heads);
        }
        x
    }
}

impl Layer {
    fn forward(&self, x: Tensor<3>, key_bias: Tensor<4>, heads: usize) -> Tensor<3> {
        let [b, l, d] = x.dims();
        let dh = d / heads;
        let split = |t: Tensor<3>| t.reshape([b, l, heads, dh]).swap_dims(1, 2);
        let a = &self.attention.self_attn;
        let q = split(a.query.forward(x.clone()));
        let k = split(a.key.forward(x.clone()));
        let v = split(a.value.forward(x.clone()));
        let scores = q.matmul(k.swap_dims(2, 3)) / (dh as f64).sqrt() + key_bias;
        let ctx = softmax(scores, 3)
            .matmul(v)
            .swap_dims(1, 2)
            .reshape([b, l, d]);
        let o = &self.attention.output;
        let x = o.layer_norm.forward(o.dense.forward(ctx) + x);
        let h = gelu(self.intermediate.dense.forward(x.clone()));
        self.output
            .layer_norm
            .forward(self.output.dense.forward(h) + x)
    }
}
