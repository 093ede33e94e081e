//! The mesh part of every export: vertex attributes shared by one primitive per group, the skin's joint
//! and weight sets, materials and textures. Handle takes and characters on their own skeleton both
//! write their mesh through here, so both keep what the artist's file had.

use glam::Vec3;
use serde_json::{Value, json};

use super::glb::BinWriter;
use crate::mesh::{Mesh, unit_or_up};

/// One set of four influences per vertex: joint indices and weights (each `4 × V`).
pub struct InfluenceSet {
    pub joints: Vec<u16>,
    pub weights: Vec<f32>,
}

/// What [`write_mesh`] made: the primitives of mesh 0, and what the document's top level must list.
pub struct MeshParts {
    pub primitives: Vec<Value>,
    materials: Vec<Value>,
    images: Vec<Value>,
    textures: Vec<Value>,
}

impl MeshParts {
    /// Adds the materials, images, textures and sampler to the document.
    pub fn attach(self, root: &mut Value) {
        if !self.materials.is_empty() {
            root["materials"] = json!(self.materials);
        }
        if !self.images.is_empty() {
            root["images"] = json!(self.images);
            root["textures"] = json!(self.textures);
            root["samplers"] =
                json!([{ "magFilter": 9729, "minFilter": 9987, "wrapS": 10497, "wrapT": 10497 }]);
        }
    }
}

/// Writes `mesh` skinned by `sets` to a skeleton of `joint_count` joints.
pub fn write_mesh(
    bin: &mut BinWriter,
    accessors: &mut Vec<Value>,
    mesh: &Mesh,
    joint_count: usize,
    sets: &[InfluenceSet],
) -> MeshParts {
    let n = mesh.vertex_count();
    let (lo, hi) = mesh
        .positions
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let pos = bin.accessor_f32(
        accessors,
        bytemuck::cast_slice(&mesh.positions),
        "VEC3",
        Some((lo.to_array().to_vec(), hi.to_array().to_vec())),
        Some(34962),
    );
    let normals: Vec<Vec3> = if mesh.normals.len() == n {
        mesh.normals.iter().map(|v| unit_or_up(*v)).collect()
    } else {
        Mesh::compute_normals(&mesh.positions, &mesh.triangles)
    };
    let nrm = bin.accessor_f32(
        accessors,
        bytemuck::cast_slice(&normals),
        "VEC3",
        None,
        Some(34962),
    );
    let mut attributes = json!({ "POSITION": pos, "NORMAL": nrm });
    // UVs only matter to a texture; without one they are dead weight (and a validator notice).
    let textured = mesh
        .materials
        .iter()
        .any(|m| m.base_color_texture.is_some());
    if textured && mesh.uvs.len() == n {
        let uv = bin.accessor_f32(
            accessors,
            bytemuck::cast_slice(&mesh.uvs),
            "VEC2",
            None,
            Some(34962),
        );
        attributes["TEXCOORD_0"] = json!(uv);
    }
    for (s, set) in sets.iter().enumerate() {
        let j = if joint_count < 256 {
            let bytes: Vec<u8> = set.joints.iter().map(|&j| j as u8).collect();
            bin.accessor_raw(accessors, &bytes, 5121, "VEC4", n, Some(34962))
        } else {
            let bytes: &[u8] = bytemuck::cast_slice(&set.joints);
            bin.accessor_raw(accessors, bytes, 5123, "VEC4", n, Some(34962))
        };
        let w = bin.accessor_f32(accessors, &set.weights, "VEC4", None, Some(34962));
        attributes[format!("JOINTS_{s}")] = json!(j);
        attributes[format!("WEIGHTS_{s}")] = json!(w);
    }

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
        let tris = &mesh.triangles[g.triangles.clone()];
        if tris.is_empty() {
            continue;
        }
        let idx: Vec<u32> = tris.iter().flatten().copied().collect();
        let indices = if n <= 65535 {
            let short: Vec<u16> = idx.iter().map(|&i| i as u16).collect();
            bin.accessor_raw(
                accessors,
                bytemuck::cast_slice(&short),
                5123,
                "SCALAR",
                idx.len(),
                Some(34963),
            )
        } else {
            bin.accessor_raw(
                accessors,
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
    MeshParts {
        primitives,
        materials,
        images,
        textures,
    }
}
