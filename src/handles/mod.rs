//! The Mesh Handle Predictor (paper §3.1): any mesh → K handles, skinning weights and a shape feature.
//!
//! `model.rs` is the network, `graph.rs` the mesh graph (with a clustered proxy for large meshes),
//! `reach.rs` and `intrinsic.rs` what the network may see beyond a vertex's ring and position,
//! `semantics.rs` the canonical body parts, `data.rs` the training characters, `train.rs` the losses and
//! the training loop, `eval.rs` the validation metrics.

pub mod chains;
pub mod data;
pub mod eval;
pub mod four_legs;
pub mod graph;
pub mod intrinsic;
pub mod joint_parts;
pub mod limbs;
pub mod mirror;
pub mod model;
pub mod own_skin;
pub mod pieces;
pub mod reach;
pub mod rest_pose;
pub mod train;

pub use crate::rig::semantics;

use burn::prelude::*;
use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::mesh::{Mesh, Normalization, Topology};
use crate::motion::HandleRig;
use crate::rig::SkeletalRig;
use graph::{MAX_PROXY_VERTICES, MeshGraph, weights_to_mesh, weights_to_welded};
use model::{HandleNet, HandleNetConfig};

/// How far the skin spreads the predicted blend (normalised units: the mesh's height is 1). The
/// predictor's sharpened blend puts handle boundaries in bands a few edges wide, where real rotations
/// of a limb tear the mesh. Measured on 21 unseen Quaternius characters and the 7 bundled ones (their
/// own clips refitted through the rig, `docs/EVAL.md` session 12): mean vertex error 1.49 % of height
/// with the blend as the skin, 1.29 % at 0.2, 1.30 % at 0.3, 1.34 % at 0.45; the refit's torn edges
/// worst 9.1 → 6.0 % at 0.3, a generated 2 s walk's median 2.1 → 0.3 %. 0.3: within 1 % of the lowest
/// error, tearing less.
pub const DEFAULT_SKIN_SMOOTHING: f32 = 0.3;

/// How far the skin spreads the blend inside a laid limb instead ([`SkinOptions::limb_smoothing`]): by
/// default as far as elsewhere. The limbs are laid with their joints where the training humanoids'
/// are, in bands 4 % of the limb long, and smoothed over the torso's 0.3 heights an arm's parts run
/// into each other from shoulder to fingertips (the Adventurer's upper arm holds 0.2 of its own
/// weight, its hand half), so its arms bend like a noodle. Smoothed over 0.1 inside the limbs the
/// elbows and knees bend where they were laid, but today's generated motion then tears more: on the
/// 36 characters of `docs/EVAL.md` (session 35) torn median 0.8 → 1.1 %, the Casual 4.1 → 5.4 %,
/// most at the hands, whose generated turns the broad skin hides; at 0.15, 1.05 %. An artist's
/// choice for a character and a take, not the default.
pub const DEFAULT_LIMB_SMOOTHING: f32 = DEFAULT_SKIN_SMOOTHING;

/// How `predict` makes the skin from the network's blend: the two choices an artist may want to undo
/// for one character (a skirt that must follow both legs, a mesh that should stay as sharp as predicted).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SkinOptions {
    /// Bind each separate piece that one handle dominates at least this much to that handle (0: off).
    pub rigid_pieces: f32,
    /// Smooth the blend over this share of the height (0: off).
    pub smoothing: f32,
    /// Inside the laid limbs, smooth it over this share of the height instead (when less than
    /// `smoothing`; only with `limbs`).
    pub limb_smoothing: f32,
    /// Give each long part (a neck, a tail) that one handle holds a chain over unused handles
    /// ([`chains`]).
    pub chains: bool,
    /// When a rigged character is skinned with its own weights, each joint carried onto a handle
    /// ([`own_skin`], [`HandlePredictor::predict_character`]).
    pub own_skin: own_skin::OwnSkin,
    /// Lay the limb slots along the arms and legs of a body built like a humanoid, found along the
    /// surface ([`limbs`]), before anything else is made from the network's weights, and turn its
    /// arms to the motion data's rest (`HandleRig::rest_turns`). Off in [`SkinOptions::default`], the
    /// rig the motion data and the network's training see; on in [`SkinOptions::authoring`].
    pub limbs: bool,
    /// With `limbs`, on a rigged character where no limbs are found along the surface (a body of
    /// separate pieces, three-toed feet), lay them along the limbs its skeleton's joint names say
    /// ([`joint_parts`], [`HandlePredictor::predict_character`]); off in [`SkinOptions::default`], on
    /// in [`SkinOptions::authoring`].
    pub joint_parts: bool,
}

impl Default for SkinOptions {
    fn default() -> Self {
        Self {
            rigid_pieces: pieces::PieceOptions::default().min_dominance,
            smoothing: DEFAULT_SKIN_SMOOTHING,
            limb_smoothing: DEFAULT_LIMB_SMOOTHING,
            chains: true,
            own_skin: own_skin::OwnSkin::Segmented,
            limbs: false,
            joint_parts: false,
        }
    }
}

impl SkinOptions {
    /// What the app and the commands rig a character with: the default with the limbs laid. Since
    /// session 31 (`docs/EVAL.md`): a T-posed humanoid's arms no longer ride its chest and stay out
    /// while it walks, more hands rise above the head on unseen humanoids (9 | 6 → 12 | 7 of 36),
    /// and the 36 characters measured there tear within the goals (median 0.6 → 0.9 %, worst 3.6 →
    /// 4.1 %).
    pub fn authoring() -> Self {
        Self {
            limbs: true,
            joint_parts: true,
            ..Self::default()
        }
    }

    /// The skin is the blend as predicted: no piece bound, no smoothing, no chains, not the
    /// character's own, the limbs not laid, no parts from its joints.
    pub const BLEND: Self = Self {
        rigid_pieces: 0.0,
        smoothing: 0.0,
        limb_smoothing: 0.0,
        chains: false,
        own_skin: own_skin::OwnSkin::Never,
        limbs: false,
        joint_parts: false,
    };

    /// How pieces are bound, `None` when binding is off.
    pub fn pieces(&self) -> Option<pieces::PieceOptions> {
        (self.rigid_pieces > 0.0).then(|| pieces::PieceOptions {
            min_dominance: self.rigid_pieces,
            ..Default::default()
        })
    }

    /// Refuses values out of range, naming the setting.
    pub fn validate(&self) -> Result<()> {
        if !(0.0..=1.0).contains(&self.rigid_pieces) {
            return Err(Error::invalid(
                "rigid pieces",
                format!("{}: expected a share from 0 (off) to 1", self.rigid_pieces),
            ));
        }
        for (setting, radius) in [
            ("skin smoothing", self.smoothing),
            ("limb smoothing", self.limb_smoothing),
        ] {
            if !(0.0..=2.0).contains(&radius) {
                return Err(Error::invalid(
                    setting,
                    format!("{radius}: expected a distance from 0 (off) to 2 heights"),
                ));
            }
        }
        Ok(())
    }
}

pub const WEIGHTS_FILE: &str = "handles.bpk";
const REBUILD: &str = "retrain it with `tapmo train handles --data ../shared/data --out assets/models/handles.bpk` (assets/models/MANIFEST.md)";

/// Which axis is up in the input mesh.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum UpAxis {
    #[default]
    Y,
    Z,
}

impl UpAxis {
    /// Rotation taking the mesh into our +Y-up frame.
    pub fn to_y_up(self) -> Mat3 {
        match self {
            UpAxis::Y => Mat3::IDENTITY,
            // Z-up, −Y forward (Blender) → Y-up, +Z forward.
            UpAxis::Z => Mat3::from_rotation_x(-std::f32::consts::FRAC_PI_2),
        }
    }
}

/// A prediction for one mesh.
#[derive(Clone, Debug)]
pub struct Prediction {
    /// Handles in the mesh's own space, weights per source vertex.
    pub rig: HandleRig,
    pub shape_feature: Vec<f32>,
    /// Vertices the network ran on (the proxy's, for a large mesh).
    pub graph_vertices: usize,
    /// The separate pieces bound to one handle each.
    pub pieces: pieces::PieceReport,
    /// For a rigged character ([`HandlePredictor::predict_character`]): how its joints went onto the
    /// handles, or (`used` false) how rigid its skin is where it was not used.
    pub own_skin: Option<own_skin::OwnSkinReport>,
    /// The limbs laid along the surface ([`limbs`]).
    pub limbs: limbs::LimbReport,
}

pub struct HandlePredictor {
    pub net: HandleNet,
    pub config: HandleNetConfig,
    /// How `predict` makes the skin from the blend (set through [`HandlePredictor::set_skin`], which
    /// checks it).
    skin: SkinOptions,
    device: Device,
}

pub fn default_weights() -> PathBuf {
    crate::assets::models_dir().join(WEIGHTS_FILE)
}

/// The graph's neighbour tables for the network's units (by their reach), as index tensors.
fn unit_tensors(graph: &MeshGraph, reach: &[f32], device: &Device) -> Vec<Tensor<1, Int>> {
    let len = graph.vertex_count() * graph.max_neighbors;
    graph
        .unit_tables(reach)
        .iter()
        .map(|t| {
            let t: Vec<i64> = t.iter().map(|&i| i as i64).collect();
            Tensor::<1, Int>::from_data(TensorData::new(t, [len]), device)
        })
        .collect()
}

impl HandlePredictor {
    pub fn new(config: HandleNetConfig, device: &Device) -> Self {
        Self {
            net: config.init(device),
            config,
            skin: SkinOptions::default(),
            device: device.clone(),
        }
    }

    pub fn load_default(device: &Device) -> Result<Self> {
        Self::load(&default_weights(), device)
    }

    /// Loads weights written by [`HandlePredictor::save`]; the config sits beside them as `<file>.json`.
    pub fn load(path: &Path, device: &Device) -> Result<Self> {
        let build = |mut meta: serde_json::Value| {
            // Configs written before the head saw the shape feature, or before sharpening, lack the fields.
            if let Some(fields) = meta.as_object_mut() {
                fields
                    .entry("global_context")
                    .or_insert(serde_json::Value::Bool(false));
                fields.entry("sharpen").or_insert(serde_json::json!(1.0));
                fields.entry("reach").or_insert(serde_json::json!([]));
                fields.entry("intrinsic").or_insert(serde_json::json!(0));
            }
            let config: HandleNetConfig = serde_json::from_value(meta).map_err(|e| {
                crate::compute::meta_error(
                    path,
                    format!("not network config metadata: {e}"),
                    REBUILD,
                )
            })?;
            if !(config.sharpen.is_finite() && config.sharpen > 0.0) {
                return Err(crate::compute::meta_error(
                    path,
                    format!("sharpen {}: expected a positive power", config.sharpen),
                    REBUILD,
                ));
            }
            let units = config.widths.len();
            if !(config.reach.is_empty() || config.reach.len() == units)
                || config.reach.iter().any(|r| !(r.is_finite() && *r >= 0.0))
            {
                return Err(crate::compute::meta_error(
                    path,
                    format!(
                        "reach {:?}: expected none or {units} non-negative distances, one per unit",
                        config.reach
                    ),
                    REBUILD,
                ));
            }
            if config.intrinsic > intrinsic::INTRINSIC_FEATURES {
                return Err(crate::compute::meta_error(
                    path,
                    format!(
                        "intrinsic {}: expected at most {} features",
                        config.intrinsic,
                        intrinsic::INTRINSIC_FEATURES
                    ),
                    REBUILD,
                ));
            }
            Ok(Self::new(config, device))
        };
        crate::compute::load_with_meta(path, "network config", REBUILD, build, |p| &mut p.net)
    }

    /// Writes the weights (burnpack) and the config (`<file>.json`), each atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        crate::compute::save_with_meta(&self.net, &self.config, path, "handle predictor")
    }

    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Runs the network on a graph: `(V × K weights, shape feature)`.
    pub fn run_graph(&self, graph: &MeshGraph) -> (Vec<f32>, Vec<f32>) {
        let v = graph.vertex_count();
        let f = self.config.input_features();
        let feats = Tensor::<2>::from_data(
            TensorData::new(graph.features(self.config.intrinsic), [v, f]),
            &self.device,
        );
        let tables = unit_tensors(graph, &self.config.reach, &self.device);
        let out = self.net.forward(feats, &tables, graph.max_neighbors);
        let w = out
            .weights
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        let f = out
            .shape_feature
            .into_data()
            .try_to_vec::<f32>()
            .unwrap_or_default();
        (w, f)
    }

    /// The network's weights on a graph with the limbs laid when [`SkinOptions::limbs`] says:
    /// `(V × K weights, shape feature, what was laid)`. The shape feature is the network's own.
    pub fn graph_weights(&self, graph: &MeshGraph) -> (Vec<f32>, Vec<f32>, limbs::LimbReport) {
        let (mut w, f) = self.run_graph(graph);
        let report = self.laid_limbs(graph, &mut w);
        (w, f, report)
    }

    fn laid_limbs(&self, graph: &MeshGraph, w: &mut [f32]) -> limbs::LimbReport {
        if self.skin.limbs && w.iter().all(|x| x.is_finite()) {
            limbs::lay_limbs(graph, w, self.config.handles)
        } else {
            limbs::LimbReport::default()
        }
    }

    /// The network's weights with the limbs laid ([`HandlePredictor::graph_weights`]), or, where none
    /// are found along the surface and [`SkinOptions::joint_parts`] says, along the limbs `own`'s
    /// skeleton names ([`joint_parts`]); the report says why neither was laid.
    fn joint_weights(
        &self,
        graph: &MeshGraph,
        topo: &Topology,
        norm: &Normalization,
        rot: Mat3,
        own: &SkeletalRig,
    ) -> (Vec<f32>, Vec<f32>, limbs::LimbReport) {
        let (network, f) = self.run_graph(graph);
        let mut w = network.clone();
        let mut report = self.laid_limbs(graph, &mut w);
        // A body on four legs is no humanoid its joints could name better.
        if !self.skin.limbs || report.four_legs || !w.iter().all(|x| x.is_finite()) {
            return (w, f, report);
        }
        let mut named = network;
        let k = self.config.handles;
        let mut from_joints = joint_parts::lay(graph, topo, norm, rot, own, &mut named, k);
        if !report.limbs.is_empty() {
            // The surface's limbs are kept unless they miss most of what the artist's joints say
            // a limb is (mech Stan's legs found along the surface as their lower spikes alone).
            let covered = (from_joints.not_laid.is_none())
                .then(|| joint_parts::covered(&report, &from_joints))
                .flatten();
            report.joints_covered = covered;
            if covered.is_none_or(|c| c >= joint_parts::SURFACE_COVERS) {
                return (w, f, report);
            }
            from_joints.joints_covered = covered;
            return (named, f, from_joints);
        }
        if from_joints.not_laid.is_none() {
            return (named, f, from_joints);
        }
        report.joints_not_named = from_joints.not_laid;
        (w, f, report)
    }

    /// Makes the skin as `skin` says from now on.
    pub fn set_skin(&mut self, skin: SkinOptions) -> Result<()> {
        skin.validate()?;
        self.skin = skin;
        Ok(())
    }

    pub fn skin(&self) -> SkinOptions {
        self.skin
    }

    /// The smoothed skin over the welded vertices of `topo` from the network's output `gw` on `graph`
    /// (sharpened, diffused over [`SkinOptions::smoothing`], inside the limbs `limbs` laid over
    /// [`SkinOptions::limb_smoothing`], carried to the welded mesh); `None` when smoothing is off.
    pub fn smoothed_skin(
        &self,
        topo: &Topology,
        graph: &MeshGraph,
        gw: &[f32],
        limbs: &limbs::LimbReport,
    ) -> Option<Vec<f32>> {
        if self.skin.smoothing <= 0.0 {
            return None;
        }
        let k = self.config.handles;
        let sharp = HandleRig::sharpen_rows(gw, k, self.config.sharpen);
        let (radius, limb_radius) = (self.skin.smoothing, self.skin.limb_smoothing);
        let smooth = if limb_radius < radius {
            graph::smooth_skin_with_limbs(graph, &sharp, k, radius, limb_radius, &limbs.inside)
        } else {
            graph::smooth_skin(graph, &sharp, k, radius)
        };
        Some(weights_to_welded(topo, graph, &smooth, k, 2))
    }

    /// Handles, weights (the skin, with the blend it was made from) and shape feature for any mesh.
    pub fn predict(&self, mesh: &Mesh, up: UpAxis) -> Result<Prediction> {
        self.predict_from(mesh, None, up)
    }

    /// [`HandlePredictor::predict`], the limbs found from `own`'s skeleton where none are found along
    /// the surface and [`SkinOptions::joint_parts`] says.
    fn predict_from(
        &self,
        mesh: &Mesh,
        own: Option<&SkeletalRig>,
        up: UpAxis,
    ) -> Result<Prediction> {
        if mesh.vertex_count() == 0 {
            return Err(Error::invalid("rig", "the mesh has no vertices"));
        }
        crate::compute::check_memory("rig", mesh.vertex_count())?;
        let k = self.config.handles;
        let rot = up.to_y_up();
        let mut topo = Topology::build(mesh);
        topo.positions.iter_mut().for_each(|p| *p = rot * *p);
        topo.normals.iter_mut().for_each(|n| *n = rot * *n);
        let norm = Normalization::from_points(&topo.positions);
        let graph = MeshGraph::build(&topo, &norm, MAX_PROXY_VERTICES, self.config.max_neighbors);
        let (gw, shape_feature, limbs) =
            match own.filter(|_| self.skin.limbs && self.skin.joint_parts) {
                Some(own) => self.joint_weights(&graph, &topo, &norm, rot, own),
                None => self.graph_weights(&graph),
            };
        if gw.len() != graph.vertex_count() * k || gw.iter().any(|x| !x.is_finite()) {
            return Err(Error::invalid(
                "rig",
                "the network produced invalid weights",
            ));
        }
        let welded = weights_to_welded(&topo, &graph, &gw, k, 2);
        let weights = weights_to_mesh(mesh, &topo, &welded, k);
        let handles: Vec<Vec3> = HandleRig::centroids(&mesh.positions, &weights, k);
        // Slots are trained to mean canonical parts; the name says which, as a hint.
        let names: Vec<String> = (0..k)
            .map(|h| match (h, semantics::SLOT_NAMES.get(h)) {
                (0, _) => "h00.root".to_string(),
                (_, Some(s)) => format!("h{h:02}.{s}"),
                _ => format!("h{h:02}"),
            })
            .collect();
        // The arms' turns to the motion data's rest, in the mesh's space (`rot` is a rotation).
        let from_graph = |p: Vec3| rot.transpose() * norm.world_from_normalized(p);
        let rest_turns = (limbs.arm_turns.iter())
            .flat_map(|&(limb, turn, pivot)| {
                let turn = rot.transpose() * turn * rot;
                let pivot = from_graph(pivot);
                limb.slots().map(|handle| crate::motion::RestTurn {
                    handle,
                    turn,
                    pivot,
                })
            })
            .collect();
        let mut rig = HandleRig {
            names,
            handles,
            weights,
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns,
            twins: four_legs::front_leg_twins(&limbs),
        };
        if self.config.sharpen != 1.0 {
            rig = rig.sharpened(self.config.sharpen);
        }
        if let Some(skin) = self.smoothed_skin(&topo, &graph, &gw, &limbs) {
            // The skin, not the blend: the joints and the motion model keep the weights they learned.
            let skin = weights_to_mesh(mesh, &topo, &skin, k);
            rig.blend = Some(std::mem::replace(&mut rig.weights, skin));
        }
        if self.skin.chains {
            // Before binding pieces: a tail made its own piece is split, not bound whole.
            rig = chains::split_long_parts(&mesh.positions, rig, chains::ChainOptions::default());
            // A slot a chain took over is no longer its arm's.
            let chained: Vec<usize> = rig.chains.iter().flat_map(|c| c.handles.clone()).collect();
            rig.rest_turns.retain(|t| !chained.contains(&t.handle));
        }
        let mut pieces = pieces::PieceReport::default();
        if let Some(options) = self.skin.pieces() {
            (rig, pieces) = pieces::rigid_pieces(&topo, rig, options);
        }
        Ok(Prediction {
            rig,
            shape_feature,
            graph_vertices: graph.vertex_count(),
            pieces,
            own_skin: None,
            limbs,
        })
    }

    /// As [`HandlePredictor::predict`], and a rigged character (`own`: its skeleton and skin) is skinned
    /// with its own weights where [`SkinOptions::own_skin`] says: each joint goes to the handle that
    /// holds most of it and the motion closes at the skeleton's joints, so the artist's weights deform
    /// the mesh and its skeleton carries the motion out. [`Prediction::own_skin`] says what was done.
    pub fn predict_character(
        &self,
        mesh: &Mesh,
        own: Option<&SkeletalRig>,
        up: UpAxis,
    ) -> Result<Prediction> {
        let mut p = self.predict_from(mesh, own, up)?;
        let Some(own) = own else { return Ok(p) };
        let rigid = own_skin::rigid_share(&own.skin);
        if !self.skin.own_skin.takes(rigid) {
            p.own_skin = Some(own_skin::OwnSkinReport {
                rigid,
                ..Default::default()
            });
        } else if let Some(report) = own_skin::onto_handles(&mut p.rig, own) {
            // The artist's joints carry the limbs now, as they rest.
            p.rig.rest_turns.clear();
            p.limbs.arm_turns.clear();
            // Pieces are the artist's to bind: their own skin already says what is rigid.
            p.pieces = pieces::PieceReport::default();
            p.own_skin = Some(report);
        }
        Ok(p)
    }
}
