//! The Mesh Handle Predictor network: three EdgeConv units over the mesh graph, a per-vertex head with a
//! softmax over K handles, and the shape feature f_φ (max-pool of the last unit). Each unit has its own
//! neighbour table: the mesh's ring, or vertices further along the surface (`reach`, `handles::reach`).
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
    /// Each unit's reach along the surface, in heights (`handles::reach`): its neighbours come from the
    /// geodesic shell `r / 2 … r`, 0 for the mesh's own ring. Empty (configs written before): every unit
    /// on the ring.
    #[config(default = "vec![]")]
    pub reach: Vec<f32>,
    /// How many of the features that change little as the body bends each vertex also gets, the first
    /// N of `handles::intrinsic`'s (distance along the surface from the body's middle, scaled and in
    /// heights; average distance; distance from the ground). 0 in configs written before.
    #[config(default = 0)]
    pub intrinsic: usize,
}

#[derive(Module, Debug)]
pub struct EdgeConv {
    center: Linear,
    neighbor: Linear,
    norm: LayerNorm,
}

impl EdgeConv {
    /// `x`: `[V, C]`; `slots[s]`: `[V]`, each vertex's neighbour in slot `s`. Returns `[V, W]`.
    fn forward(&self, x: Tensor<2>, slots: &[Tensor<1, Int>]) -> Tensor<2> {
        let a = self.center.forward(x.clone());
        let b = self.neighbor.forward(x);
        // max_j relu(a_i + b_j) = relu(a_i + max_j b_j) (both are monotone), so the V × M × W tensor of
        // edges is never made: one V × W gather per neighbour slot, folded by maximum, written
        // max(m, y) = y + relu(m − y) (exact where m ≤ y, else within the rounding of m − y): burn-flex's
        // `max_pair` and `max_dim` over the middle axis are each 6–7× slower than these three plain
        // element-wise passes; with the M-fold gather they were a third of the rig's time.
        let mut bj = b.clone().select(0, slots[0].clone());
        for slot in &slots[1..] {
            let y = b.clone().select(0, slot.clone());
            bj = y.clone() + relu(bj - y);
        }
        self.norm.forward(relu(a + bj))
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
        let mut c = self.input_features();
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

    /// Features per vertex the network reads ([`super::graph::MeshGraph::features`]).
    pub fn input_features(&self) -> usize {
        6 + self.intrinsic
    }

    pub fn shape_feature_dim(&self) -> usize {
        self.widths.last().copied().unwrap_or(0)
    }
}

impl HandleNet {
    /// The same network reading `extra` more features per vertex, which it starts by ignoring (their
    /// input weights zero): a run can begin from weights trained without them.
    pub fn with_more_inputs(mut self, extra: usize) -> Self {
        if extra == 0 {
            return self;
        }
        let widen = |lin: &mut Linear| {
            let w = lin.weight.val();
            let [_, out] = w.dims();
            let zeros = Tensor::<2>::zeros([extra, out], &w.device());
            // A leaf of its own: on a training device the concatenation is a node of the graph.
            lin.weight = burn::module::Param::from_tensor(Tensor::cat(vec![w, zeros], 0).detach());
        };
        if let Some(first) = self.convs.first_mut() {
            widen(&mut first.center);
            widen(&mut first.neighbor);
        }
        self
    }

    /// Features per vertex the first unit reads.
    pub fn input_features(&self) -> usize {
        self.convs
            .first()
            .map(|c| c.center.weight.val().dims()[0])
            .unwrap_or(0)
    }

    /// `features`: `[V, F]` normalised positions and normals, then any intrinsic features; `tables`:
    /// each `[V·M]`, one per unit, or one that every unit shares.
    pub fn forward(
        &self,
        features: Tensor<2>,
        tables: &[Tensor<1, Int>],
        m: usize,
    ) -> HandleNetOutput {
        let mut x = features;
        let v = x.dims()[0];
        let slots_of = |t: &Tensor<1, Int>| -> Vec<Tensor<1, Int>> {
            let by_slot = t.clone().reshape([v, m]).swap_dims(0, 1);
            (0..m)
                .map(|s| by_slot.clone().slice([s..s + 1, 0..v]).reshape([v]))
                .collect()
        };
        let slots: Vec<Vec<Tensor<1, Int>>> = tables.iter().map(slots_of).collect();
        let mut levels = Vec::new();
        for (i, conv) in self.convs.iter().enumerate() {
            x = conv.forward(x, &slots[i.min(slots.len() - 1)]);
            levels.push(x.clone());
        }
        let f = x.dims()[1];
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The edge convolution as the paper writes it: every edge's ReLU, then the maximum over the edges.
    fn by_edges(conv: &EdgeConv, x: Tensor<2>, neighbors: Tensor<1, Int>, m: usize) -> Tensor<2> {
        let [v, _] = x.dims();
        let a = conv.center.forward(x.clone());
        let b = conv.neighbor.forward(x);
        let w = a.dims()[1];
        let e = relu(a.unsqueeze_dim::<3>(1) + b.select(0, neighbors).reshape([v, m, w]));
        conv.norm.forward(e.max_dim(1).reshape([v, w]))
    }

    #[test]
    fn the_folded_edge_convolution_is_the_maximum_over_edges() {
        let device = Device::flex();
        let net = HandleNetConfig::new().init(&device);
        let (v, m) = (300usize, 12usize);
        let x = Tensor::<2>::random(
            [v, 6],
            burn::tensor::Distribution::Normal(0.0, 1.0),
            &device,
        );
        // Rows as the graph pads them: self first, then neighbours, short rows repeating self; one
        // table per unit, as units of different reach have.
        let table = |salt: usize| {
            let nb: Vec<i64> = (0..v * m)
                .map(|i| {
                    let (row, slot) = (i / m, i % m);
                    if slot == 0 || slot > 1 + (row + salt) % 9 {
                        row as i64
                    } else {
                        ((row * (31 + salt) + slot * 17) % v) as i64
                    }
                })
                .collect();
            Tensor::<1, Int>::from_data(TensorData::new(nb, [v * m]), &device)
        };
        let tables: Vec<Tensor<1, Int>> = (0..net.convs.len()).map(|u| table(7 * u)).collect();
        let out = net.forward(x.clone(), &tables, m);
        let mut levels = vec![x];
        for (conv, nb) in net.convs.iter().zip(&tables) {
            let next = by_edges(conv, levels[levels.len() - 1].clone(), nb.clone(), m);
            levels.push(next);
        }
        let mut h = Tensor::cat(levels[1..].to_vec(), 1);
        for lin in &net.head {
            h = relu(lin.forward(h));
        }
        let want = softmax(net.out.forward(h), 1)
            .into_data()
            .try_to_vec::<f32>();
        let got = out.weights.into_data().try_to_vec::<f32>();
        let (want, got) = (want.unwrap_or_default(), got.unwrap_or_default());
        assert_eq!(want.len(), v * 30);
        assert_eq!(got.len(), want.len());
        let worst = want
            .iter()
            .zip(&got)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        assert!(worst < 1e-5, "weights differ by {worst}");
    }
}
