//! glTF/GLB writer: the mesh (materials and textures kept), a skin with one bone per handle in a named tree
//! under a root joint that carries the global motion (`bones.rs`), and one animation per take sampled at
//! the motion's frame rate.
//!
//! Joint 0 is the root, at `h_0`; joint k+1 is handle k's bone, at its head. No rest rotations, so the
//! inverse bind matrices are pure translations. Per frame the root has rotation `R_g` and translation
//! `G(h_0)`, and every bone the local transform that makes its world transform `G ∘ L_k ∘ T(head_k)`,
//! so `world_k · bind_k⁻¹ = G ∘ L_k` exactly.

mod bones;
mod glb;
mod mesh;
mod onto_skeleton;
mod read;
mod skeletal;
mod takes;

pub use bones::{BoneTree, bone_names};
pub use onto_skeleton::{SkeletonFit, clip_on_skeleton};
pub use read::{ReadTake, TakeSource, motion_from_export, take_from_export};
pub use skeletal::{export_skeletal_glb, skeletal_glb_bytes};
pub use takes::{TakesReport, export_takes};

use glam::{Mat3, Quat, Vec3};
use serde_json::{Value, json};
use std::path::Path;

use crate::error::{Result, write_atomic};
use crate::mesh::Mesh;
use crate::motion::{HandleMotion, HandleRig};
use glb::BinWriter;
use mesh::{InfluenceSet, write_mesh};

/// How many joint influences each vertex keeps.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Influences {
    /// 4, unless that moves a vertex by more than `1e-3 ×` height in some frame; then 8.
    #[default]
    Auto,
    Four,
    Eight,
}

#[derive(Clone, Debug, Default)]
pub struct ExportOptions {
    pub influences: Influences,
    pub animation_name: String,
}

/// What the export did, with the error of dropping weights (in units of the mesh height).
#[derive(Clone, Debug, Default)]
pub struct ExportReport {
    pub influences: usize,
    /// Mean and max vertex distance, top-4 weights against all K, over every frame, relative to height.
    pub top4_mean: f32,
    pub top4_max: f32,
    pub top8_mean: f32,
    pub top8_max: f32,
    pub bytes: usize,
}

/// One animation of an export: a take and the name Blender shows for its action.
#[derive(Clone, Copy, Debug)]
pub struct NamedMotion<'a> {
    pub name: &'a str,
    pub motion: &'a HandleMotion,
}

/// Writes a GLB atomically (a temporary file, then a rename).
pub fn export_glb(
    path: &Path,
    mesh: &Mesh,
    rig: &HandleRig,
    motion: &HandleMotion,
    options: &ExportOptions,
) -> Result<ExportReport> {
    let (bytes, report) = glb_bytes(mesh, rig, motion, options);
    write_atomic(path, &bytes)?;
    Ok(report)
}

/// Writes several takes into one GLB (one animation each, in order), atomically.
pub fn export_glb_takes(
    path: &Path,
    mesh: &Mesh,
    rig: &HandleRig,
    takes: &[NamedMotion<'_>],
    options: &ExportOptions,
) -> Result<ExportReport> {
    let (bytes, report) = glb_takes_bytes(mesh, rig, takes, options);
    write_atomic(path, &bytes)?;
    Ok(report)
}

/// The `n` largest weights of each vertex, renormalised: `(handle, weight)` with zero-weight slots last.
pub fn top_weights(row: &[f32], n: usize) -> Vec<(usize, f32)> {
    let mut idx: Vec<usize> = (0..row.len()).collect();
    idx.sort_by(|&a, &b| row[b].total_cmp(&row[a]).then(a.cmp(&b)));
    let mut top: Vec<(usize, f32)> = idx
        .into_iter()
        .take(n)
        .map(|h| (h, row[h].max(0.0)))
        .collect();
    let sum: f32 = top.iter().map(|x| x.1).sum();
    if sum > 0.0 {
        top.iter_mut().for_each(|x| x.1 /= sum);
    } else if let Some(first) = top.first_mut() {
        first.1 = 1.0;
    }
    top
}

/// A copy of the rig with every row cut to its top `n` weights.
pub fn truncate_rig(rig: &HandleRig, n: usize) -> HandleRig {
    let k = rig.handle_count();
    let mut weights = vec![0.0; rig.weights.len()];
    for v in 0..rig.vertex_count() {
        for (h, w) in top_weights(rig.row(v), n) {
            weights[v * k + h] = w;
        }
    }
    HandleRig {
        weights,
        ..rig.clone()
    }
}

/// At most this many frames of a take, evenly spaced, measure its truncation error: the error moves
/// smoothly from frame to frame, and every frame of a long take on a million-vertex mesh took 20 s.
pub const TRUNCATION_FRAMES: usize = 32;
/// And at most about this many vertices (every n-th of a larger mesh): neighbouring vertices of a blended
/// region carry nearly the same error.
pub const TRUNCATION_VERTICES: usize = 250_000;

/// Mean and max distance (relative to `height`) between driving with all weights and with the top 4, and
/// with the top 8: `[(mean4, max4), (mean8, max8)]`, over [`TRUNCATION_FRAMES`] evenly spaced frames
/// (every frame of a shorter take) and [`TRUNCATION_VERTICES`] vertices (every vertex of a smaller mesh). The gap at a vertex is `|Σ_k (s_k − s'_k) W_k(v)|`, so only the
/// weights that change are blended; both cuts share each `W_k(v)`.
pub fn truncation_errors(
    rest: &[Vec3],
    rig: &HandleRig,
    motion: &HandleMotion,
    height: f32,
) -> [(f32, f32); 2] {
    let k = rig.handle_count();
    // Per vertex, the handles whose weight changes under either cut, with both changes.
    type Changes = Vec<(usize, f32, f32)>;
    let mut diffs: Vec<(u32, Changes)> = Vec::new();
    let mut cut = [vec![0.0f32; k], vec![0.0f32; k]];
    let stride = rig.vertex_count().div_ceil(TRUNCATION_VERTICES).max(1);
    let vertices = rig.vertex_count().div_ceil(stride);
    for v in (0..rig.vertex_count()).step_by(stride) {
        let row = rig.row(v);
        for (c, n) in cut.iter_mut().zip([4, 8]) {
            c.fill(0.0);
            if n >= k {
                c.copy_from_slice(row);
            } else {
                for (h, w) in top_weights(row, n) {
                    c[h] = w;
                }
            }
        }
        let d: Vec<(usize, f32, f32)> = (0..k)
            .map(|h| (h, row[h] - cut[0][h], row[h] - cut[1][h]))
            .filter(|x| x.1.abs() > 1e-9 || x.2.abs() > 1e-9)
            .collect();
        if !d.is_empty() {
            diffs.push((v as u32, d));
        }
    }
    let n_frames = motion.frame_count();
    let measured: Vec<usize> = if n_frames <= TRUNCATION_FRAMES {
        (0..n_frames).collect()
    } else {
        (0..TRUNCATION_FRAMES)
            .map(|i| i * (n_frames - 1) / (TRUNCATION_FRAMES - 1))
            .collect()
    };
    // Frames are independent: one share of them per core.
    let parts = crate::parallel::split_over_cores(measured.len(), |share| {
        let mut acc = [(0.0f64, 0.0f32); 2];
        for &f in &measured[share] {
            let w = motion.frame(f).world_rigids(&rig.handles);
            for (v, d) in &diffs {
                let p = rest[*v as usize];
                let (mut g4, mut g8) = (Vec3::ZERO, Vec3::ZERO);
                for &(h, s4, s8) in d {
                    let q = w[h].apply(p);
                    g4 += q * s4;
                    g8 += q * s8;
                }
                for (a, g) in acc.iter_mut().zip([g4.length(), g8.length()]) {
                    a.0 += g as f64;
                    a.1 = a.1.max(g);
                }
            }
        }
        acc
    });
    let count = (measured.len() * vertices).max(1) as f64;
    let h = height.max(1e-12);
    let mut out = [(0.0f32, 0.0f32); 2];
    for (i, o) in out.iter_mut().enumerate() {
        let (sum, max) = parts
            .iter()
            .map(|r| r.as_ref().map_or((0.0, f32::INFINITY), |a| a[i]))
            .fold((0.0f64, 0.0f32), |(s, m), (a, b)| (s + a, m.max(b)));
        *o = ((sum / count) as f32 / h, max / h);
    }
    out
}

/// One take as a GLB, its animation named `options.animation_name` (or "motion").
pub fn glb_bytes(
    mesh: &Mesh,
    rig: &HandleRig,
    motion: &HandleMotion,
    options: &ExportOptions,
) -> (Vec<u8>, ExportReport) {
    let name = if options.animation_name.is_empty() {
        "motion"
    } else {
        &options.animation_name
    };
    glb_takes_bytes(mesh, rig, &[NamedMotion { name, motion }], options)
}

/// Takes as one GLB: the mesh, the bone tree, one animation per take (names made unique).
pub fn glb_takes_bytes(
    mesh: &Mesh,
    rig: &HandleRig,
    takes: &[NamedMotion<'_>],
    options: &ExportOptions,
) -> (Vec<u8>, ExportReport) {
    let k = rig.handle_count();
    let height = mesh.height();
    // The weights' truncation error over every take: frame-weighted means, the worst maximum.
    let (mut top4_mean, mut top4_max, mut top8_mean, mut top8_max) = (0.0, 0.0f32, 0.0, 0.0f32);
    let frames: usize = takes.iter().map(|t| t.motion.frame_count()).sum();
    for t in takes {
        let share = t.motion.frame_count() as f32 / frames.max(1) as f32;
        let [(m4, x4), (m8, x8)] = truncation_errors(&mesh.positions, rig, t.motion, height);
        top4_mean += m4 * share;
        top8_mean += m8 * share;
        top4_max = top4_max.max(x4);
        top8_max = top8_max.max(x8);
    }
    let influences = match options.influences {
        Influences::Four => 4,
        Influences::Eight => 8,
        Influences::Auto if top4_max <= 1e-3 || k <= 4 => 4,
        Influences::Auto => 8,
    };
    let mut bin = BinWriter::default();
    let mut accessors: Vec<Value> = Vec::new();

    let mut sets: Vec<InfluenceSet> = (0..influences / 4)
        .map(|_| InfluenceSet {
            joints: vec![0u16; mesh.vertex_count() * 4],
            weights: vec![0f32; mesh.vertex_count() * 4],
        })
        .collect();
    for v in 0..mesh.vertex_count() {
        let mut top = top_weights(rig.row(v), influences);
        // Make the f32 sum exactly 1 for strict validators.
        let sum: f32 = top.iter().map(|x| x.1).sum();
        if let Some(first) = top.first_mut() {
            first.1 += 1.0 - sum;
        }
        for (slot, (h, w)) in top.into_iter().enumerate() {
            if w > 0.0 {
                sets[slot / 4].joints[v * 4 + slot % 4] = h as u16 + 1;
                sets[slot / 4].weights[v * 4 + slot % 4] = w;
            }
        }
    }
    let parts = write_mesh(&mut bin, &mut accessors, mesh, k + 1, &sets);

    // Skeleton: the root (joint 0) and the bone tree.
    let tree = BoneTree::new(&mesh.positions, rig);
    let h0 = tree.root;
    let mut nodes = vec![json!({ "name": "mesh", "mesh": 0, "skin": 0 })];
    let children = |p: Option<usize>| -> Vec<usize> {
        (0..k)
            .filter(|&b| tree.parent[b] == p)
            .map(|b| b + 2)
            .collect()
    };
    nodes.push(json!({ "name": "root", "translation": h0.to_array(), "children": children(None) }));
    for (b, rest) in tree.rest_local().iter().enumerate() {
        let mut node = json!({ "name": tree.names[b], "translation": rest.to_array() });
        let c = children(Some(b));
        if !c.is_empty() {
            node["children"] = json!(c);
        }
        nodes.push(node);
    }
    let mut ibm: Vec<f32> = Vec::with_capacity((k + 1) * 16);
    for h in std::iter::once(&h0).chain(&tree.head) {
        ibm.extend(glam::Mat4::from_translation(-*h).to_cols_array());
    }
    let ibm_acc = bin.accessor_f32(&mut accessors, &ibm, "MAT4", None, None);

    // Animations, one per take.
    let mut animations = Vec::new();
    let take_names =
        bones::unique_among(&takes.iter().map(|t| t.name.to_string()).collect::<Vec<_>>());
    for (t, name) in takes.iter().zip(&take_names) {
        if let Some(a) = animation(&tree, rig, t.motion, name, &mut bin, &mut accessors) {
            animations.push(a);
        }
    }

    let mut root = json!({
        "asset": { "version": "2.0", "generator": concat!("TapMo-rs ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": nodes,
        "meshes": [{ "name": "mesh", "primitives": parts.primitives }],
        "skins": [{ "joints": (1..k + 2).collect::<Vec<_>>(), "inverseBindMatrices": ibm_acc, "skeleton": 1 }],
        "accessors": accessors,
    });
    parts.attach(&mut root);
    if !animations.is_empty() {
        root["animations"] = json!(animations);
    }
    let bytes = bin.finish(root);
    let report = ExportReport {
        influences,
        top4_mean,
        top4_max,
        top8_mean,
        top8_max,
        bytes: bytes.len(),
    };
    (bytes, report)
}

/// One take's animation (root joint + every bone, LINEAR, at the motion's frame rate); `None` when empty.
fn animation(
    tree: &BoneTree,
    rig: &HandleRig,
    motion: &HandleMotion,
    name: &str,
    bin: &mut BinWriter,
    accessors: &mut Vec<Value>,
) -> Option<Value> {
    let k = tree.len();
    let n = motion.frame_count();
    if n == 0 {
        return None;
    }
    let times: Vec<f32> = (0..n).map(|f| f as f32 / motion.fps).collect();
    let t_max = times.last().copied().unwrap_or(0.0);
    let input = bin.accessor_f32(
        accessors,
        &times,
        "SCALAR",
        Some((vec![0.0], vec![t_max])),
        None,
    );
    let mut root_t = Vec::with_capacity(n * 3);
    let mut root_r = Vec::with_capacity(n * 4);
    let mut loc_t = vec![Vec::with_capacity(n * 3); k];
    let mut loc_r = vec![Vec::with_capacity(n * 4); k];
    let mut prev_q: Vec<Quat> = vec![Quat::IDENTITY; k + 1];
    let mut quat = |slot: usize, m: Mat3| {
        // Keep consecutive quaternions in one hemisphere so LINEAR interpolation takes the short way.
        let mut q = Quat::from_mat3(&m).normalize();
        if q.dot(prev_q[slot]) < 0.0 {
            q = -q;
        }
        prev_q[slot] = q;
        q.to_array()
    };
    for f in 0..n {
        let (root, local) = tree.local(rig, &motion.frame(f));
        root_t.extend(root.translation.to_array());
        root_r.extend(quat(0, root.rotation));
        for (i, l) in local.iter().enumerate() {
            loc_t[i].extend(l.translation.to_array());
            loc_r[i].extend(quat(i + 1, l.rotation));
        }
    }
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut add = |node: usize, path: &str, data: &[f32], ty: &str| {
        let out = bin.accessor_f32(accessors, data, ty, None, None);
        samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
        channels.push(
            json!({ "sampler": samplers.len() - 1, "target": { "node": node, "path": path } }),
        );
    };
    add(1, "translation", &root_t, "VEC3");
    add(1, "rotation", &root_r, "VEC4");
    for i in 0..k {
        add(i + 2, "translation", &loc_t[i], "VEC3");
        add(i + 2, "rotation", &loc_r[i], "VEC4");
    }
    Some(json!({ "name": name, "samplers": samplers, "channels": channels }))
}
