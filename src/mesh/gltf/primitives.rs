//! Every mesh primitive on the scene's nodes, in world space: positions, normals, uvs and indices as
//! triangles (one group per primitive; primitives sharing their attributes share vertices), with each
//! vertex's skin weights.

use glam::{Mat3, Vec2, Vec3};
use std::collections::HashMap;
use std::path::Path;

use super::scene::SceneGraph;
use super::{fmt_err, material, skin};
use crate::error::Result;
use crate::mesh::{Group, Mesh, unit_or_up};
use crate::rig::{Skeleton, SkinWeights};

pub(super) fn mesh(
    path: &Path,
    dir: Option<&Path>,
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
    graph: &SceneGraph,
    skeleton: &Skeleton,
    joint_of_node: &HashMap<usize, usize>,
) -> Result<(Mesh, SkinWeights)> {
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.as_slice());
    let (world, parent, order) = (&graph.world, &graph.parent, &graph.order);
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let has_skeleton = !skeleton.is_empty();
    let rest_world = skeleton.rest_world_from_joint();
    let mut mesh = Mesh::default();
    let mut skin_weights = SkinWeights::new();
    let mut material_index: HashMap<Option<usize>, usize> = HashMap::new();
    let mut shared_vertices: HashMap<(usize, Vec<(String, usize)>), u32> = HashMap::new();
    for &ni in order {
        let node = &nodes[ni];
        let Some(gmesh) = node.mesh() else { continue };
        // Joint matrices in the rest pose (skinned) or the rigid attachment (unskinned).
        let skin_info = skin::rest_joint_matrices(path, node, buffers, joint_of_node, &rest_world)?;
        let attach = if has_skeleton && skin_info.is_none() {
            skin::rigid_attachment(ni, parent, joint_of_node)
        } else {
            0
        };

        for prim in gmesh.primitives() {
            let element = format!(
                "mesh {} ('{}') primitive {}",
                gmesh.index(),
                gmesh.name().unwrap_or(""),
                prim.index()
            );
            let reader = prim.reader(get);
            let Some(pos) = reader.read_positions() else {
                return Err(fmt_err(path, &element, "has no POSITION attribute"));
            };
            let local_pos: Vec<Vec3> = pos.map(Vec3::from).collect();
            let n = local_pos.len();
            if let Some(i) = local_pos.iter().position(|p| !p.is_finite()) {
                return Err(fmt_err(
                    path,
                    format!("{element}, vertex {i}"),
                    "position is not a finite number",
                ));
            }
            let raw_indices: Vec<u32> = match reader.read_indices() {
                Some(ix) => ix.into_u32().collect(),
                None => (0..n as u32).collect(),
            };
            if let Some(bad) = raw_indices.iter().find(|&&i| i as usize >= n) {
                return Err(fmt_err(
                    path,
                    &element,
                    format!("index {bad} out of range: the primitive has {n} vertices"),
                ));
            }
            let tris = match triangulate(prim.mode(), &raw_indices) {
                Some(t) => t,
                None => {
                    tracing::warn!(
                        "{}: {element}: {:?} primitives are not surfaces; skipped",
                        path.display(),
                        prim.mode()
                    );
                    continue;
                }
            };
            let gmat = prim.material();
            let mat_slot = match material_index.get(&gmat.index()) {
                Some(&m) => m,
                None => {
                    let m = material::convert_material(path, dir, buffers, &gmat)?;
                    mesh.materials.push(m);
                    material_index.insert(gmat.index(), mesh.materials.len() - 1);
                    mesh.materials.len() - 1
                }
            };
            let group = Group {
                name: gmesh.name().unwrap_or("mesh").to_string(),
                triangles: 0..0,
                material: mat_slot,
            };
            // Primitives that share their vertex attributes (one per material, as we export) share vertices.
            let mut key: Vec<(String, usize)> = prim
                .attributes()
                .map(|(sem, a)| (format!("{sem:?}"), a.index()))
                .collect();
            key.sort();
            if let Some(&base) = shared_vertices.get(&(ni, key.clone())) {
                let t0 = mesh.triangles.len();
                mesh.triangles
                    .extend(tris.iter().map(|t| t.map(|i| i + base)));
                mesh.groups.push(Group {
                    triangles: t0..mesh.triangles.len(),
                    ..group
                });
                continue;
            }
            shared_vertices.insert((ni, key), mesh.positions.len() as u32);
            let local_normals: Option<Vec<Vec3>> =
                reader.read_normals().map(|it| it.map(Vec3::from).collect());
            let tex_set = gmat
                .pbr_metallic_roughness()
                .base_color_texture()
                .map(|t| t.tex_coord())
                .unwrap_or(0);
            let uvs: Option<Vec<Vec2>> = reader
                .read_tex_coords(tex_set)
                .map(|t| t.into_f32().map(Vec2::from).collect());

            let (influences, vertex_mats) = skin::influences(
                path,
                &element,
                &reader,
                n,
                world[ni],
                &skin_info,
                has_skeleton,
                attach,
            )?;

            let positions: Vec<Vec3> = local_pos
                .iter()
                .zip(&vertex_mats)
                .map(|(p, m)| m.transform_point3(*p))
                .collect();
            let normals = match &local_normals {
                Some(ns) if ns.len() == n => ns
                    .iter()
                    .zip(&vertex_mats)
                    .map(|(nrm, m)| unit_or_up(Mat3::from_mat4(*m).inverse().transpose() * *nrm))
                    .collect(),
                _ => Mesh::compute_normals(&positions, &tris),
            };
            let uvs = match uvs {
                Some(u) if u.len() == n => u,
                _ => Vec::new(),
            };
            let part = Mesh {
                positions,
                normals,
                uvs,
                triangles: tris.clone(),
                groups: vec![Group {
                    triangles: 0..tris.len(),
                    ..group
                }],
                materials: Vec::new(),
            };
            mesh.append_sharing_materials(part);
            for inf in influences {
                skin_weights.push(inf, attach as u32);
            }
        }
    }
    Ok((mesh, skin_weights))
}

fn triangulate(mode: gltf::mesh::Mode, ix: &[u32]) -> Option<Vec<[u32; 3]>> {
    use gltf::mesh::Mode;
    Some(match mode {
        Mode::Triangles => ix.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        Mode::TriangleStrip => (2..ix.len())
            .map(|i| {
                if i % 2 == 0 {
                    [ix[i - 2], ix[i - 1], ix[i]]
                } else {
                    [ix[i - 1], ix[i - 2], ix[i]]
                }
            })
            .collect(),
        Mode::TriangleFan => (2..ix.len()).map(|i| [ix[0], ix[i - 1], ix[i]]).collect(),
        _ => return None,
    })
}
