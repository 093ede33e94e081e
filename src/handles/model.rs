//! The Mesh Handle Predictor network: three EdgeConv units over the mesh graph, a per-vertex head with a
//! softmax over K handles, and the shape feature f_φ (max-pool of the last unit).
//!
//! EdgeConv's `MLP([x_i, x_j − x_i]) = W₁x_i + W₂(x_j − x_i) + b` is computed as `A x_i + B x_j + b` with
//! `A = W₁ − W₂`, `B = W₂`, so the linear maps run once per vertex instead of once per edge. Each unit is
//! Linear → ReLU → max over neighbours → LayerNorm (LayerNorm, not BatchNorm: a "batch" here is the
//! vertices of one mesh, whose statistics differ between meshes).

use burn::nn::{LayerNorm, LayerNormConfig, Linear, LinearConfig};
use burn::prelude::*;
use burn::tensor::activation::{relu, softmax};

#[derive(Config, Debug)]
pub struct HandleNetConfig {
    /// K, the number of handles (handle 0 is the root).
    #[config(default = 30)]
    pub handles: usize,
    #[config(default = "vec![64, 128, 256]")]
    pub widths: Vec<usize>,
    #[config(default = "vec![256, 128]")]
    pub head: Vec<usize>,
    /// Neighbour slots per vertex in the graph (itself included).
    #[config(default = 12)]
    pub max_neighbors: usize,
    /// Whether the head also sees the shape feature (DGCNN's segmentation head): three EdgeConv units
    /// over mesh edges see only a few rings around a vertex, so without it an arm and a chest that sit
    /// at the same normalised place on two bodies cannot be told apart. Off in configs written before.
    #[config(default = false)]
    pub global_context: bool,
    /// Each predicted weight row raised to this power and renormalised, handle centres kept
    /// (`HandleRig::sharpened`), in `predict`: everything that rigs through these weights (the dataset
    /// build, `tapmo animate`, the app) sees the same rig. 1 in configs written before.
    #[config(default = 1.0)]
    pub sharpen: f32,
}

#[derive(Module, Debug)]
pub struct EdgeConv {
    center: Linear,
    neighbor: Linear,
    norm: LayerNorm,
}

impl EdgeConv {
    /// `x`: `[V, C]`; `neighbors`: `[V·M]` flat indices. Returns `[V, W]`.
    fn forward(&self, x: Tensor<2>, neighbors: Tensor<1, Int>, m: usize) -> Tensor<2> {
        let [v, _] = x.dims();
        let a = self.center.forward(x.clone());
        let b = self.neighbor.forward(x);
        let w = a.dims()[1];
        let bj = b.select(0, neighbors).reshape([v, m, w]);
        let e = relu(a.unsqueeze_dim::<3>(1) + bj);
        self.norm.forward(e.max_dim(1).reshape([v, w]))
    }
}

#[derive(Module, Debug)]
pub struct HandleNet {
    convs: Vec<EdgeConv>,
    head: Vec<Linear>,
    out: Linear,
    global_context: bool,
}

/// What the network gives for one graph.
pub struct HandleNetOutput {
    /// `[V, K]` skinning weights (rows sum to 1).
    pub weights: Tensor<2>,
    /// `[F]` shape feature.
    pub shape_feature: Tensor<1>,
}

impl HandleNetConfig {
    pub fn init(&self, device: &Device) -> HandleNet {
        let mut c = 6;
        let mut convs = Vec::new();
        for &w in &self.widths {
            convs.push(EdgeConv {
                center: LinearConfig::new(c, w).init(device),
                neighbor: LinearConfig::new(c, w).with_bias(false).init(device),
                norm: LayerNormConfig::new(w).init(device),
            });
            c = w;
        }
        let mut d: usize = self.widths.iter().sum();
        if self.global_context {
            d += self.shape_feature_dim();
        }
        let mut head = Vec::new();
        for &w in &self.head {
            head.push(LinearConfig::new(d, w).init(device));
            d = w;
        }
        HandleNet {
            convs,
            head,
            out: LinearConfig::new(d, self.handles).init(device),
            global_context: self.global_context,
        }
    }

    pub fn shape_feature_dim(&self) -> usize {
        self.widths.last().copied().unwrap_or(0)
    }
}

impl HandleNet {
    /// `features`: `[V, 6]` normalised positions and normals; `neighbors`: `[V·M]`.
    pub fn forward(
        &self,
        features: Tensor<2>,
        neighbors: Tensor<1, Int>,
        m: usize,
    ) -> HandleNetOutput {
        let mut x = features;
        let mut levels = Vec::new();
        for conv in &self.convs {
            x = conv.forward(x, neighbors.clone(), m);
            levels.push(x.clone());
        }
        let [v, f] = x.dims();
        let pooled = x.max_dim(0);
        if self.global_context {
            levels.push(pooled.clone().expand([v, f]));
        }
        let shape_feature = pooled.reshape([f]);
        let mut h = Tensor::cat(levels, 1);
        for lin in &self.head {
            h = relu(lin.forward(h));
        }
        HandleNetOutput {
            weights: softmax(self.out.forward(h), 1),
            shape_feature,
        }
    }
}
