//! A character with its own skeleton as a GLB: the joint tree with its rest transforms and names, the skin
//! (four influences, as the skin holds them), materials by colour, and optionally one clip. Procedural
//! characters are written with this, so Blender opens them as an armature that can be posed.

use glam::{Mat4, Quat, Vec3};
use serde_json::{Value, json};
use std::path::Path;

use super::glb::BinWriter;
use crate::error::{Error, Result, write_atomic};
use crate::mesh::{Mesh, unit_or_up};
use crate::rig::{Clip, SkeletalRig};

/// Writes `mesh` skinned to `rig`'s skeleton (and `clip`, if given) atomically; returns the bytes written.
pub fn export_skeletal_glb(
    path: &Path,
    mesh: &Mesh,
    rig: &SkeletalRig,
    clip: Option<&Clip>,
) -> Result<usize> {
    let bytes = skeletal_glb_bytes(mesh, rig, clip)?;
    write_atomic(path, &bytes)?;
    Ok(bytes.len())
}

pub fn skeletal_glb_bytes(mesh: &Mesh, rig: &SkeletalRig, clip: Option<&Clip>) -> Result<Vec<u8>> {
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
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let pos = bin.accessor_f32(
        &mut accessors,
        bytemuck::cast_slice(&mesh.positions),
        "VEC3",
        Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
        Some(34962),
    );
    let normals: Vec<Vec3> = if mesh.normals.len() == mesh.vertex_count() {
        mesh.normals.iter().map(|n| unit_or_up(*n)).collect()
    } else {
        Mesh::compute_normals(&mesh.positions, &mesh.triangles)
    };
    let nrm = bin.accessor_f32(
        &mut accessors,
        bytemuck::cast_slice(&normals),
        "VEC3",
        None,
        Some(34962),
    );
    let mut joints = vec![0u16; mesh.vertex_count() * 4];
    let mut weights = vec![0f32; mesh.vertex_count() * 4];
    for v in 0..mesh.vertex_count() {
        let mut top: Vec<(u32, f32)> = rig.skin.influences(v).collect();
        top.sort_by(|a, b| b.1.total_cmp(&a.1));
        top.truncate(4);
        let sum: f32 = top.iter().map(|x| x.1).sum();
        for (slot, (jt, w)) in top.iter().enumerate() {
            joints[v * 4 + slot] = *jt as u16;
            weights[v * 4 + slot] = w / sum.max(1e-12);
        }
        // The f32 sum exactly 1 for strict validators.
        let s: f32 = weights[v * 4..v * 4 + 4].iter().sum();
        weights[v * 4] += 1.0 - s;
    }
    let jnt = if j < 256 {
        let bytes: Vec<u8> = joints.iter().map(|&x| x as u8).collect();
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
            bytemuck::cast_slice(&joints),
            5123,
            "VEC4",
            mesh.vertex_count(),
            Some(34962),
        )
    };
    let wgt = bin.accessor_f32(&mut accessors, &weights, "VEC4", None, Some(34962));
    let attributes = json!({ "POSITION": pos, "NORMAL": nrm, "JOINTS_0": jnt, "WEIGHTS_0": wgt });
    let materials: Vec<Value> = mesh
        .materials
        .iter()
        .map(|m| {
            json!({ "name": m.name, "pbrMetallicRoughness": { "baseColorFactor": m.base_color, "metallicFactor": 0.0, "roughnessFactor": 0.8 }, "doubleSided": m.double_sided })
        })
        .collect();
    let groups = if mesh.groups.is_empty() {
        vec![crate::mesh::Group {
            name: "mesh".into(),
            triangles: 0..mesh.triangles.len(),
            material: 0,
        }]
    } else {
        mesh.groups.clone()
    };
    let mut primitives = Vec::new();
    for g in &groups {
        let idx: Vec<u32> = mesh.triangles[g.triangles.clone()]
            .iter()
            .flatten()
            .copied()
            .collect();
        if idx.is_empty() {
            continue;
        }
        let indices = bin.accessor_raw(
            &mut accessors,
            bytemuck::cast_slice(&idx),
            5125,
            "SCALAR",
            idx.len(),
            Some(34963),
        );
        let mut p = json!({ "attributes": attributes.clone(), "indices": indices, "mode": 4 });
        if g.material < materials.len() {
            p["material"] = json!(g.material);
        }
        primitives.push(p);
    }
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
    let ibm: Vec<f32> = sk
        .inverse_bind()
        .iter()
        .flat_map(|m: &Mat4| m.to_cols_array())
        .collect();
    let ibm_acc = bin.accessor_f32(&mut accessors, &ibm, "MAT4", None, None);
    let anim = match clip.filter(|c| c.frame_count() > 0) {
        Some(c) => Some(animation(&mut bin, &mut accessors, c, j)?),
        None => None,
    };
    let mut scene_nodes = vec![0];
    scene_nodes.extend(roots.iter().map(|r| r + 1));
    let mut root = json!({
        "asset": { "version": "2.0", "generator": concat!("TapMo-rs ", env!("CARGO_PKG_VERSION")) },
        "scene": 0,
        "scenes": [{ "nodes": scene_nodes }],
        "nodes": nodes,
        "meshes": [{ "name": "mesh", "primitives": primitives }],
        "skins": [{ "joints": (1..=j).collect::<Vec<_>>(), "inverseBindMatrices": ibm_acc, "skeleton": roots.first().map(|r| r + 1).unwrap_or(1) }],
        "accessors": accessors,
    });
    if !materials.is_empty() {
        root["materials"] = json!(materials);
    }
    if let Some(a) = anim {
        root["animations"] = json!([a]);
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
