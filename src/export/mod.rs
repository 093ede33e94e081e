//! glTF/GLB writer: the mesh (materials and textures kept), a skin with one joint per handle under a root
//! joint that carries the global motion, and one animation sampled at the motion's frame rate.
//!
//! Joint 0 is the root; joint k+1 is handle k, a child of the root. Rest pose: the root at `h_0`, handle k at
//! `h_k`, no rotations, so the inverse bind matrices are pure translations. Per frame the root has
//! rotation `R_g` and translation `h_0 + t_g`, handle k rotation `R_k` and translation `h_k + τ_k − h_0`,
//! which makes `world_k · bind_k⁻¹ = G ∘ L_k` exactly.

mod glb;
mod read;
mod skeletal;

pub use read::motion_from_export;
pub use skeletal::{export_skeletal_glb, skeletal_glb_bytes};

use glam::{Mat3, Quat, Vec3};
use serde_json::{Value, json};
use std::path::Path;

use crate::error::{Result, write_atomic};
use crate::mesh::{Mesh, unit_or_up};
use crate::motion::{HandleMotion, HandleRig};
use glb::BinWriter;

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

/// Mean and max distance (relative to `height`) between driving with all weights and with the top `n`.
/// The gap at a vertex is `|Σ_k (s_k − s'_k) W_k(v)|`, so only the weights that change are blended.
pub fn truncation_error(
    rest: &[Vec3],
    rig: &HandleRig,
    motion: &HandleMotion,
    n: usize,
    height: f32,
) -> (f32, f32) {
    let k = rig.handle_count();
    if n >= k {
        return (0.0, 0.0);
    }
    // Per vertex, the non-zero weight differences.
    let mut diffs: Vec<(u32, Vec<(usize, f32)>)> = Vec::new();
    for v in 0..rig.vertex_count() {
        let row = rig.row(v);
        let mut cut = vec![0.0f32; k];
        for (h, w) in top_weights(row, n) {
            cut[h] = w;
        }
        let d: Vec<(usize, f32)> = (0..k)
            .map(|h| (h, row[h] - cut[h]))
            .filter(|x| x.1.abs() > 1e-9)
            .collect();
        if !d.is_empty() {
            diffs.push((v as u32, d));
        }
    }
    let (mut sum, mut max) = (0.0f64, 0.0f32);
    for f in 0..motion.frame_count() {
        let w = motion.frame(f).world_rigids(&rig.handles);
        for (v, d) in &diffs {
            let p = rest[*v as usize];
            let gap: Vec3 = d.iter().map(|(h, s)| w[*h].apply(p) * *s).sum();
            let g = gap.length();
            sum += g as f64;
            max = max.max(g);
        }
    }
    let count = (motion.frame_count() * rig.vertex_count()).max(1);
    let h = height.max(1e-12);
    ((sum / count as f64) as f32 / h, max / h)
}

pub fn glb_bytes(
    mesh: &Mesh,
    rig: &HandleRig,
    motion: &HandleMotion,
    options: &ExportOptions,
) -> (Vec<u8>, ExportReport) {
    let k = rig.handle_count();
    let height = mesh.height();
    let (top4_mean, top4_max) = truncation_error(&mesh.positions, rig, motion, 4, height);
    let (top8_mean, top8_max) = truncation_error(&mesh.positions, rig, motion, 8, height);
    let influences = match options.influences {
        Influences::Four => 4,
        Influences::Eight => 8,
        Influences::Auto if top4_max <= 1e-3 || k <= 4 => 4,
        Influences::Auto => 8,
    };
    let mut bin = BinWriter::default();
    let mut accessors: Vec<Value> = Vec::new();

    // Vertex attributes, shared by every primitive.
    let positions = mesh.positions.clone();
    let (lo, hi) = positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let pos = bin.accessor_f32(
        &mut accessors,
        bytemuck::cast_slice(&positions),
        "VEC3",
        Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
        Some(34962),
    );
    let normals: Vec<Vec3> = mesh.normals.iter().map(|n| unit_or_up(*n)).collect();
    let nrm = bin.accessor_f32(
        &mut accessors,
        bytemuck::cast_slice(&normals),
        "VEC3",
        None,
        Some(34962),
    );
    // UVs only matter to a texture; without one they are dead weight (and a validator notice).
    let textured = mesh
        .materials
        .iter()
        .any(|m| m.base_color_texture.is_some());
    let uv = (textured && !mesh.uvs.is_empty()).then(|| {
        bin.accessor_f32(
            &mut accessors,
            bytemuck::cast_slice(&mesh.uvs),
            "VEC2",
            None,
            Some(34962),
        )
    });
    let mut attributes = json!({ "POSITION": pos, "NORMAL": nrm });
    if let Some(uv) = uv {
        attributes["TEXCOORD_0"] = json!(uv);
    }
    let sets = influences / 4;
    let mut joints = vec![vec![0u16; mesh.vertex_count() * 4]; sets];
    let mut weights = vec![vec![0f32; mesh.vertex_count() * 4]; sets];
    for v in 0..mesh.vertex_count() {
        let mut top = top_weights(rig.row(v), influences);
        // Make the f32 sum exactly 1 for strict validators.
        let sum: f32 = top.iter().map(|x| x.1).sum();
        if let Some(first) = top.first_mut() {
            first.1 += 1.0 - sum;
        }
        for (slot, (h, w)) in top.into_iter().enumerate() {
            if w > 0.0 {
                joints[slot / 4][v * 4 + slot % 4] = h as u16 + 1;
                weights[slot / 4][v * 4 + slot % 4] = w;
            }
        }
    }
    for s in 0..sets {
        let j = if k < 256 {
            let bytes: Vec<u8> = joints[s].iter().map(|&j| j as u8).collect();
            bin.accessor_raw(
                &mut accessors,
                &bytes,
                5121,
                "VEC4",
                mesh.vertex_count(),
                Some(34962),
            )
        } else {
            bin.accessor_raw(
                &mut accessors,
                bytemuck::cast_slice(&joints[s]),
                5123,
                "VEC4",
                mesh.vertex_count(),
                Some(34962),
            )
        };
        let w = bin.accessor_f32(
            &mut accessors,
            bytemuck::cast_slice(&weights[s]),
            "VEC4",
            None,
            Some(34962),
        );
        attributes[format!("JOINTS_{s}")] = json!(j);
        attributes[format!("WEIGHTS_{s}")] = json!(w);
    }

    // Primitives (one per group) with their materials and textures.
    let mut images = Vec::new();
    let mut textures = Vec::new();
    let materials: Vec<Value> = mesh
        .materials
        .iter()
        .map(|m| {
            let mut pbr = json!({ "baseColorFactor": m.base_color, "metallicFactor": 0.0, "roughnessFactor": 0.8 });
            if let Some(t) = &m.base_color_texture {
                let view = bin.view(&t.bytes, None);
                images.push(json!({ "bufferView": view, "mimeType": t.mime_type }));
                textures.push(json!({ "source": images.len() - 1, "sampler": 0 }));
                pbr["baseColorTexture"] = json!({ "index": textures.len() - 1 });
            }
            json!({ "name": m.name, "pbrMetallicRoughness": pbr, "doubleSided": m.double_sided })
        })
        .collect();
    let mut primitives = Vec::new();
    let groups = if mesh.groups.is_empty() {
        vec![crate::mesh::Group {
            name: "mesh".into(),
            triangles: 0..mesh.triangles.len(),
            material: 0,
        }]
    } else {
        mesh.groups.clone()
    };
    for g in &groups {
        let tris = &mesh.triangles[g.triangles.clone()];
        if tris.is_empty() {
            continue;
        }
        let idx: Vec<u32> = tris.iter().flatten().copied().collect();
        let indices = if mesh.vertex_count() <= 65535 {
            let short: Vec<u16> = idx.iter().map(|&i| i as u16).collect();
            bin.accessor_raw(
                &mut accessors,
                bytemuck::cast_slice(&short),
                5123,
                "SCALAR",
                idx.len(),
                Some(34963),
            )
        } else {
            bin.accessor_raw(
                &mut accessors,
                bytemuck::cast_slice(&idx),
                5125,
                "SCALAR",
                idx.len(),
                Some(34963),
            )
        };
        let mut p = json!({ "attributes": attributes.clone(), "indices": indices, "mode": 4 });
        if g.material < materials.len() {
            p["material"] = json!(g.material);
        }
        primitives.push(p);
    }

    // Skeleton: root (joint 0) and one joint per handle.
    let h0 = rig.handles[0];
    let mut nodes = vec![json!({ "name": "mesh", "mesh": 0, "skin": 0 })];
    nodes.push(json!({ "name": "root", "translation": h0.to_array(), "children": (0..k).map(|i| i + 2).collect::<Vec<_>>() }));
    let names = unique_names(&rig.names);
    for (i, h) in rig.handles.iter().enumerate() {
        nodes.push(json!({ "name": names[i], "translation": (*h - h0).to_array() }));
    }
    let mut ibm: Vec<f32> = Vec::with_capacity((k + 1) * 16);
    for h in std::iter::once(&h0).chain(&rig.handles) {
        ibm.extend(glam::Mat4::from_translation(-*h).to_cols_array());
    }
    let ibm_acc = bin.accessor_f32(&mut accessors, &ibm, "MAT4", None, None);

    // Animation.
    let n = motion.frame_count();
    let times: Vec<f32> = (0..n).map(|f| f as f32 / motion.fps).collect();
    let t_max = times.last().copied().unwrap_or(0.0);
    let input = bin.accessor_f32(
        &mut accessors,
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
        let fr = motion.frame(f);
        root_t.extend((h0 + fr.root_translation).to_array());
        root_r.extend(quat(0, fr.root_rotation));
        for i in 0..k {
            loc_t[i].extend((rig.handles[i] + fr.local_translation[i] - h0).to_array());
            loc_r[i].extend(quat(i + 1, fr.local_rotation[i]));
        }
    }
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    let mut add = |node: usize,
                   path: &str,
                   data: &[f32],
                   ty: &str,
                   bin: &mut BinWriter,
                   accessors: &mut Vec<Value>| {
        let out = bin.accessor_f32(accessors, data, ty, None, None);
        samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
        channels.push(
            json!({ "sampler": samplers.len() - 1, "target": { "node": node, "path": path } }),
        );
    };
    if n > 0 {
        add(1, "translation", &root_t, "VEC3", &mut bin, &mut accessors);
        add(1, "rotation", &root_r, "VEC4", &mut bin, &mut accessors);
        for i in 0..k {
            add(
                i + 2,
                "translation",
                &loc_t[i],
                "VEC3",
                &mut bin,
                &mut accessors,
            );
            add(
                i + 2,
                "rotation",
                &loc_r[i],
                "VEC4",
                &mut bin,
                &mut accessors,
            );
        }
    }

    let mut root = json!({
        "asset": { "version": "2.0", "generator": concat!("TapMo-rs ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": [0, 1] }],
        "nodes": nodes,
        "meshes": [{ "name": "mesh", "primitives": primitives }],
        "skins": [{ "joints": (1..k + 2).collect::<Vec<_>>(), "inverseBindMatrices": ibm_acc, "skeleton": 1 }],
        "accessors": accessors,
    });
    if !materials.is_empty() {
        root["materials"] = json!(materials);
    }
    if !images.is_empty() {
        root["images"] = json!(images);
        root["textures"] = json!(textures);
        root["samplers"] =
            json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }]);
    }
    if n > 0 {
        let name = if options.animation_name.is_empty() {
            "motion"
        } else {
            &options.animation_name
        };
        root["animations"] = json!([{ "name": name, "samplers": samplers, "channels": channels }]);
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

fn unique_names(names: &[String]) -> Vec<String> {
    let mut seen = std::collections::HashSet::new();
    seen.insert("root".to_string());
    seen.insert("mesh".to_string());
    names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let base = if n.is_empty() {
                format!("handle{i}")
            } else {
                n.clone()
            };
            let mut name = base.clone();
            let mut c = 1;
            while !seen.insert(name.clone()) {
                name = format!("{base}.{c:03}");
                c += 1;
            }
            name
        })
        .collect()
}
