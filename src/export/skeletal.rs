//! A character with its own skeleton as a GLB: the joint tree with its rest transforms and names, the skin
//! (its four strongest influences per vertex), materials and textures, and any number of clips.
//! Procedural characters are written with this, so Blender opens them as an armature that can be posed,
//! and so is a generated motion on a rigged character's own skeleton (`onto_skeleton.rs`).

use glam::{Mat4, Quat, Vec3};
use serde_json::{Value, json};
use std::path::Path;

use super::glb::BinWriter;
use super::mesh::{InfluenceSet, write_mesh};
use crate::error::{Error, Result, write_atomic};
use crate::mesh::Mesh;
use crate::rig::{Clip, SkeletalRig};

/// Writes `mesh` skinned to `rig`'s skeleton with `clips` (one animation each) atomically; returns the
/// bytes written.
pub fn export_skeletal_glb(
    path: &Path,
    mesh: &Mesh,
    rig: &SkeletalRig,
    clips: &[Clip],
) -> Result<usize> {
    let bytes = skeletal_glb_bytes(mesh, rig, clips)?;
    write_atomic(path, &bytes)?;
    Ok(bytes.len())
}

pub fn skeletal_glb_bytes(mesh: &Mesh, rig: &SkeletalRig, clips: &[Clip]) -> Result<Vec<u8>> {
    let sk = &rig.skeleton;
    let j = sk.len();
    if j == 0 || j > u16::MAX as usize {
        return Err(Error::invalid(
            "export",
            format!("a skeleton of {j} joints"),
        ));
    }
    if rig.skin.vertex_count() != mesh.vertex_count() {
        return Err(Error::invalid(
            "export",
            format!(
                "the skin has {} vertices, the mesh {}",
                rig.skin.vertex_count(),
                mesh.vertex_count()
            ),
        ));
    }
    let mut bin = BinWriter::default();
    let mut accessors: Vec<Value> = Vec::new();
    let mut set = InfluenceSet {
        joints: vec![0u16; mesh.vertex_count() * 4],
        weights: vec![0f32; mesh.vertex_count() * 4],
    };
    for v in 0..mesh.vertex_count() {
        let mut top: Vec<(u32, f32)> = rig.skin.influences(v).collect();
        top.sort_by(|a, b| b.1.total_cmp(&a.1));
        top.truncate(4);
        let sum: f32 = top.iter().map(|x| x.1).sum();
        for (slot, (jt, w)) in top.iter().enumerate() {
            set.joints[v * 4 + slot] = *jt as u16;
            set.weights[v * 4 + slot] = w / sum.max(1e-12);
        }
        // The f32 sum exactly 1 for strict validators.
        let s: f32 = set.weights[v * 4..v * 4 + 4].iter().sum();
        set.weights[v * 4] += 1.0 - s;
    }
    let parts = write_mesh(&mut bin, &mut accessors, mesh, j, &[set]);
    // Node 0 is the mesh; node i + 1 is joint i.
    let mut nodes = vec![json!({ "name": "mesh", "mesh": 0, "skin": 0 })];
    for i in 0..j {
        let t = &sk.rest_local[i];
        let mut n = json!({ "name": sk.names[i], "translation": t.translation.to_array() });
        if t.rotation != Quat::IDENTITY {
            n["rotation"] = json!(t.rotation.normalize().to_array());
        }
        if t.scale != Vec3::ONE {
            n["scale"] = json!(t.scale.to_array());
        }
        let children: Vec<usize> = sk.children(i).map(|c| c + 1).collect();
        if !children.is_empty() {
            n["children"] = json!(children);
        }
        nodes.push(n);
    }
    let roots: Vec<usize> = (0..j).filter(|&i| sk.parents[i].is_none()).collect();
    // Validators want the last row exactly (0, 0, 0, 1); an inverse of rotated joints rounds it.
    let ibm: Vec<f32> = sk
        .inverse_bind()
        .iter()
        .flat_map(|m: &Mat4| {
            let mut c = m.to_cols_array();
            c[3] = 0.0;
            c[7] = 0.0;
            c[11] = 0.0;
            c[15] = 1.0;
            c
        })
        .collect();
    let ibm_acc = bin.accessor_f32(&mut accessors, &ibm, "MAT4", None, None);
    let mut animations = Vec::new();
    let names =
        super::bones::unique_among(&clips.iter().map(|c| c.name.clone()).collect::<Vec<_>>());
    for (c, name) in clips
        .iter()
        .zip(&names)
        .filter(|(c, _)| c.frame_count() > 0)
    {
        let mut a = animation(&mut bin, &mut accessors, c, j)?;
        a["name"] = json!(name);
        animations.push(a);
    }
    let mut scene_nodes = vec![0];
    scene_nodes.extend(roots.iter().map(|r| r + 1));
    let mut root = json!({
        "asset": { "version": "2.0", "generator": concat!("TapMo-rs ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": scene_nodes }],
        "nodes": nodes,
        "meshes": [{ "name": "mesh", "primitives": parts.primitives }],
        "skins": [{ "joints": (1..=j).collect::<Vec<_>>(), "inverseBindMatrices": ibm_acc, "skeleton": roots.first().map(|r| r + 1).unwrap_or(1) }],
        "accessors": accessors,
    });
    parts.attach(&mut root);
    if !animations.is_empty() {
        root["animations"] = json!(animations);
    }
    Ok(bin.finish(root))
}

/// One clip as glTF channels: every joint's rotation, the roots' translations.
fn animation(
    bin: &mut BinWriter,
    accessors: &mut Vec<Value>,
    clip: &Clip,
    joints: usize,
) -> Result<Value> {
    let n = clip.frame_count();
    if clip.frames.iter().any(|f| f.len() != joints) {
        return Err(Error::invalid(
            format!("clip '{}'", clip.name),
            format!("expected {joints} joint transforms per frame"),
        ));
    }
    let times: Vec<f32> = (0..n).map(|f| f as f32 / clip.fps).collect();
    let t_max = times.last().copied().unwrap_or(0.0);
    let input = bin.accessor_f32(
        accessors,
        &times,
        "SCALAR",
        Some((vec![0.0], vec![t_max])),
        None,
    );
    let (mut samplers, mut channels) = (Vec::new(), Vec::new());
    for i in 0..joints {
        let mut prev = Quat::IDENTITY;
        let rot: Vec<f32> = clip
            .frames
            .iter()
            .flat_map(|f| {
                let mut q = f[i].rotation.normalize();
                if q.dot(prev) < 0.0 {
                    q = -q;
                }
                prev = q;
                q.to_array()
            })
            .collect();
        let trans: Vec<f32> = clip
            .frames
            .iter()
            .flat_map(|f| f[i].translation.to_array())
            .collect();
        for (path, data, ty) in [("rotation", rot, "VEC4"), ("translation", trans, "VEC3")] {
            let out = bin.accessor_f32(accessors, &data, ty, None, None);
            samplers.push(json!({ "input": input, "output": out, "interpolation": "LINEAR" }));
            channels.push(
                json!({ "sampler": samplers.len() - 1, "target": { "node": i + 1, "path": path } }),
            );
        }
    }
    Ok(json!({ "name": clip.name, "samplers": samplers, "channels": channels }))
}
