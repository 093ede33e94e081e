//! glTF 2.0 (.gltf with its buffers, or .glb): every mesh primitive of the default scene with node transforms
//! applied; a skinned character keeps its skeleton (joints and their ancestors), skin and clips.
//!
//! The rest mesh is the skin evaluated in the rest pose, in world space; our inverse bind matrices are then
//! the inverse rest world transforms, so posing with our skeleton reproduces glTF's skinning. An unskinned mesh
//! below a skeleton node is bound rigidly to that node; any other unskinned mesh to the first root.

use base64::Engine;
use glam::{Mat3, Mat4, Quat, Vec2, Vec3};
use gltf::animation::util::ReadOutputs;
use std::collections::HashMap;
use std::path::Path;

use super::{Character, Group, Material, Mesh, Texture, unit_or_up};
use crate::error::{Error, Result, read_file};
use crate::math::Transform;
use crate::rig::{
    Channel, ChannelValues, FPS, Interpolation, SkeletalRig, Skeleton, SkinWeights, sample_clip,
};

pub fn load_gltf(path: &Path) -> Result<Character> {
    let bytes = read_file(path)?;
    let dir = path.parent().map(Path::to_path_buf);
    guarded(path, || load_gltf_impl(path, &bytes, dir.as_deref()))
}

/// Parses a GLB or self-contained glTF; `path` only names the source in errors. External files are refused.
pub fn load_gltf_bytes(path: &Path, bytes: &[u8]) -> Result<Character> {
    guarded(path, || load_gltf_impl(path, bytes, None))
}

/// The gltf crate unwraps some values its validation does not check (fuzzing found an animation path);
/// we check those we know of, and turn any other panic inside the reader into an error.
fn guarded(path: &Path, load: impl FnOnce() -> Result<Character>) -> Result<Character> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(load)).unwrap_or_else(|_| {
        Err(fmt_err(
            path,
            "glTF",
            "malformed: the glTF reader rejected the file",
        ))
    })
}

fn fmt_err(path: &Path, element: impl Into<String>, message: impl Into<String>) -> Error {
    Error::format(path, element, message)
}

fn resolve_uri(path: &Path, dir: Option<&Path>, uri: &str, element: &str) -> Result<Vec<u8>> {
    if let Some(rest) = uri.strip_prefix("data:") {
        let data = rest.split_once(',').map(|x| x.1).unwrap_or("");
        return base64::engine::general_purpose::STANDARD
            .decode(data)
            .map_err(|e| fmt_err(path, element, format!("data URI is not valid base64: {e}")));
    }
    let Some(dir) = dir else {
        return Err(fmt_err(
            path,
            element,
            format!("refers to external file '{uri}', which cannot be read here"),
        ));
    };
    let p = dir.join(uri.replace("%20", " "));
    std::fs::read(&p)
        .map_err(|e| fmt_err(path, element, format!("cannot read '{}': {e}", p.display())))
}

fn load_gltf_impl(path: &Path, bytes: &[u8], dir: Option<&Path>) -> Result<Character> {
    if bytes.is_empty() {
        return Err(fmt_err(
            path,
            "file",
            "is empty: expected a glTF or GLB file",
        ));
    }
    if bytes.starts_with(b"glTF") {
        let declared = bytes
            .get(8..12)
            .map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
        match declared {
            None => {
                return Err(fmt_err(
                    path,
                    "GLB header",
                    format!("truncated: {} bytes, a header is 12", bytes.len()),
                ));
            }
            Some(d) if d > bytes.len() => {
                return Err(fmt_err(
                    path,
                    "GLB header",
                    format!(
                        "truncated: the header declares {d} bytes but the file has {}",
                        bytes.len()
                    ),
                ));
            }
            _ => {}
        }
    }
    if bytes.len() >= 4
        && &bytes[0..4] != b"glTF"
        && bytes.first() != Some(&b'{')
        && !bytes.starts_with(b"\xEF\xBB\xBF")
    {
        return Err(fmt_err(
            path,
            "header",
            "not a glTF file: expected the 'glTF' magic (GLB) or a JSON object",
        ));
    }
    let invalid = |e: gltf::Error| {
        let text = e.to_string();
        if text.contains("KHR_draco_mesh_compression") {
            fmt_err(
                path,
                "extensionsRequired",
                "the meshes are Draco-compressed (KHR_draco_mesh_compression), which TapMo cannot decode: re-export without compression (in Blender: glTF export → Data → Compression off)",
            )
        } else {
            fmt_err(path, "glTF", format!("invalid: {text}"))
        }
    };
    // gltf-json's validation indexes the POSITION accessor before checking the index (found by fuzzing):
    // check attribute indices ourselves, then validate.
    let raw = gltf::Gltf::from_slice_without_validation(bytes).map_err(invalid)?;
    let json = raw.document.into_json();
    for (mi, m) in json.meshes.iter().enumerate() {
        for (pi, p) in m.primitives.iter().enumerate() {
            let bad = p
                .attributes
                .values()
                .chain(p.indices.iter())
                .find(|a| a.value() >= json.accessors.len());
            if let Some(a) = bad {
                return Err(fmt_err(
                    path,
                    format!("mesh {mi} primitive {pi}"),
                    format!(
                        "refers to accessor {} of {}",
                        a.value(),
                        json.accessors.len()
                    ),
                ));
            }
        }
    }
    // Nor does it check an animation channel's node and sampler, which `gltf` then unwraps (fuzzing).
    for (ai, a) in json.animations.iter().enumerate() {
        for (ci, ch) in a.channels.iter().enumerate() {
            let (node, sampler) = (ch.target.node.value(), ch.sampler.value());
            let problem = if node >= json.nodes.len() {
                Some(format!("targets node {node} of {}", json.nodes.len()))
            } else if sampler >= a.samplers.len() {
                Some(format!("uses sampler {sampler} of {}", a.samplers.len()))
            } else {
                None
            };
            if let Some(problem) = problem {
                return Err(fmt_err(
                    path,
                    format!("animation {ai} channel {ci}"),
                    problem,
                ));
            }
        }
    }
    let gltf = gltf::Gltf {
        document: gltf::Document::from_json(json).map_err(invalid)?,
        blob: raw.blob,
    };
    let doc = &gltf.document;

    let mut buffers = Vec::new();
    for b in doc.buffers() {
        let element = format!("buffer {}", b.index());
        let data = match b.source() {
            gltf::buffer::Source::Bin => gltf.blob.clone().ok_or_else(|| {
                fmt_err(
                    path,
                    &element,
                    "refers to the GLB binary chunk, which is missing",
                )
            })?,
            gltf::buffer::Source::Uri(uri) => resolve_uri(path, dir, uri, &element)?,
        };
        if data.len() < b.length() {
            return Err(fmt_err(
                path,
                &element,
                format!(
                    "declares {} bytes but only {} are present (truncated file?)",
                    b.length(),
                    data.len()
                ),
            ));
        }
        buffers.push(data);
    }
    check_accessors(path, doc, &buffers)?;
    check_accessor_types(path, doc)?;
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.as_slice());

    // Scene graph: world transforms and parents of every node reachable from the scene.
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            let children: std::collections::HashSet<usize> = doc
                .nodes()
                .flat_map(|n| n.children().map(|c| c.index()).collect::<Vec<_>>())
                .collect();
            doc.nodes()
                .filter(|n| !children.contains(&n.index()))
                .collect()
        }
    };
    let node_count = doc.nodes().len();
    let mut world = vec![Mat4::IDENTITY; node_count];
    let mut parent: Vec<Option<usize>> = vec![None; node_count];
    let mut order = Vec::new(); // depth-first, parents first
    let mut seen = vec![false; node_count];
    let mut stack: Vec<(gltf::Node, Option<usize>)> =
        roots.iter().rev().map(|n| (n.clone(), None)).collect();
    while let Some((node, p)) = stack.pop() {
        let i = node.index();
        if seen[i] {
            return Err(fmt_err(
                path,
                format!("node {i}"),
                "appears twice in the scene graph: expected a tree",
            ));
        }
        seen[i] = true;
        parent[i] = p;
        world[i] = p.map(|p| world[p]).unwrap_or(Mat4::IDENTITY)
            * Mat4::from_cols_array_2d(&node.transform().matrix());
        order.push(i);
        for c in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((c, Some(i)));
        }
    }

    // Skeleton = every joint of a skin used in the scene, plus their ancestors.
    let mut in_skeleton = vec![false; node_count];
    for &i in &order {
        if let Some(skin) = doc.nodes().nth(i).and_then(|n| n.skin()) {
            for j in skin.joints() {
                let mut k = Some(j.index());
                while let Some(x) = k {
                    if !seen[x] {
                        return Err(fmt_err(
                            path,
                            format!("skin {}", skin.index()),
                            format!("joint node {x} is not in the scene"),
                        ));
                    }
                    if in_skeleton[x] {
                        break;
                    }
                    in_skeleton[x] = true;
                    k = parent[x];
                }
            }
        }
    }
    let skel_nodes: Vec<usize> = order.iter().copied().filter(|&i| in_skeleton[i]).collect();
    let joint_of_node: HashMap<usize, usize> = skel_nodes
        .iter()
        .enumerate()
        .map(|(j, &n)| (n, j))
        .collect();
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let skeleton = Skeleton {
        names: skel_nodes
            .iter()
            .map(|&n| {
                nodes[n]
                    .name()
                    .map(str::to_string)
                    .unwrap_or_else(|| format!("node{n}"))
            })
            .collect(),
        parents: skel_nodes
            .iter()
            .map(|&n| parent[n].and_then(|p| joint_of_node.get(&p).copied()))
            .collect(),
        rest_local: skel_nodes
            .iter()
            .map(|&n| {
                let (t, r, s) = nodes[n].transform().decomposed();
                Transform {
                    translation: t.into(),
                    rotation: Quat::from_array(r).normalize(),
                    scale: s.into(),
                }
            })
            .collect(),
    };
    let has_skeleton = !skeleton.is_empty();
    let rest_world = skeleton.rest_world_from_joint();

    let mut mesh = Mesh::default();
    let mut skin_weights = SkinWeights::new();
    let mut material_index: HashMap<Option<usize>, usize> = HashMap::new();
    let mut shared_vertices: HashMap<(usize, Vec<(String, usize)>), u32> = HashMap::new();
    for &ni in &order {
        let node = &nodes[ni];
        let Some(gmesh) = node.mesh() else { continue };
        // Joint matrices in the rest pose (skinned) or the rigid attachment (unskinned).
        let skin_info = match node.skin() {
            Some(skin) => {
                let ibms: Vec<Mat4> = match skin.reader(get).read_inverse_bind_matrices() {
                    Some(it) => it.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                    None => vec![Mat4::IDENTITY; skin.joints().len()],
                };
                let joints: Vec<usize> = skin.joints().map(|j| joint_of_node[&j.index()]).collect();
                if ibms.len() < joints.len() {
                    return Err(fmt_err(
                        path,
                        format!("skin {}", skin.index()),
                        "fewer inverse bind matrices than joints",
                    ));
                }
                let mats: Vec<Mat4> = joints
                    .iter()
                    .zip(&ibms)
                    .map(|(&j, ib)| rest_world[j] * *ib)
                    .collect();
                Some((joints, mats))
            }
            None => None,
        };
        let attach = if has_skeleton && skin_info.is_none() {
            let mut k = Some(ni);
            let mut found = 0;
            while let Some(x) = k {
                if let Some(&j) = joint_of_node.get(&x) {
                    found = j;
                    break;
                }
                k = parent[x];
            }
            found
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
                    let m = convert_material(path, dir, &buffers, &gmat)?;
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

            // Per-vertex influences in skeleton joints, and the rest-pose matrix of each vertex.
            let mut influences: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
            let mut vertex_mats: Vec<Mat4> = vec![world[ni]; n];
            if let Some((joints, mats)) = &skin_info {
                let mut set = 0;
                while let (Some(js), Some(ws)) = (reader.read_joints(set), reader.read_weights(set))
                {
                    for (v, (j, w)) in js.into_u16().zip(ws.into_f32()).enumerate().take(n) {
                        for (jj, ww) in j.iter().zip(w) {
                            if ww > 0.0 {
                                let Some(&sj) = joints.get(*jj as usize) else {
                                    return Err(fmt_err(
                                        path,
                                        format!("{element}, JOINTS_{set} vertex {v}"),
                                        format!(
                                            "joint {jj} out of range: the skin has {} joints",
                                            joints.len()
                                        ),
                                    ));
                                };
                                influences[v].push((sj as u32, ww));
                            }
                        }
                    }
                    set += 1;
                }
                if set == 0 {
                    return Err(fmt_err(
                        path,
                        &element,
                        "skinned but has no JOINTS_0/WEIGHTS_0",
                    ));
                }
                let skin_index: HashMap<usize, usize> =
                    joints.iter().enumerate().map(|(i, &j)| (j, i)).collect();
                for v in 0..n {
                    let sum: f32 = influences[v].iter().map(|x| x.1).sum();
                    if sum > 0.0 {
                        vertex_mats[v] = influences[v].iter().fold(Mat4::ZERO, |acc, (j, w)| {
                            acc + mats[skin_index[&(*j as usize)]] * (*w / sum)
                        });
                    }
                }
            } else if has_skeleton {
                influences
                    .iter_mut()
                    .for_each(|i| i.push((attach as u32, 1.0)));
            }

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
    mesh.validate(path)?;

    let rig = if has_skeleton {
        let mut clips = Vec::new();
        for anim in doc.animations() {
            let name = anim
                .name()
                .map(str::to_string)
                .unwrap_or_else(|| format!("animation{}", anim.index()));
            let mut channels = Vec::new();
            for ch in anim.channels() {
                let Some(&joint) = joint_of_node.get(&ch.target().node().index()) else {
                    continue;
                };
                let element = format!("animation '{name}' channel {}", ch.index());
                let r = ch.reader(get);
                let times: Vec<f32> = r.read_inputs().map(|i| i.collect()).unwrap_or_default();
                if times.iter().any(|t| !t.is_finite()) || times.windows(2).any(|w| w[1] < w[0]) {
                    return Err(fmt_err(
                        path,
                        &element,
                        "key times must be finite and increasing",
                    ));
                }
                let interpolation = match ch.sampler().interpolation() {
                    gltf::animation::Interpolation::Step => Interpolation::Step,
                    gltf::animation::Interpolation::Linear => Interpolation::Linear,
                    gltf::animation::Interpolation::CubicSpline => Interpolation::CubicSpline,
                };
                let values = match r.read_outputs() {
                    Some(ReadOutputs::Translations(it)) => {
                        ChannelValues::Translation(it.map(Vec3::from).collect())
                    }
                    Some(ReadOutputs::Scales(it)) => {
                        ChannelValues::Scale(it.map(Vec3::from).collect())
                    }
                    Some(ReadOutputs::Rotations(it)) => {
                        ChannelValues::Rotation(it.into_f32().map(Quat::from_array).collect())
                    }
                    _ => continue,
                };
                let count = match &values {
                    ChannelValues::Translation(v) | ChannelValues::Scale(v) => v.len(),
                    ChannelValues::Rotation(v) => v.len(),
                };
                if count != Channel::expected_values(interpolation, times.len()) {
                    return Err(fmt_err(
                        path,
                        &element,
                        format!(
                            "{count} values for {} keys with {interpolation:?}",
                            times.len()
                        ),
                    ));
                }
                channels.push(Channel {
                    joint,
                    times,
                    values,
                    interpolation,
                });
            }
            if !channels.is_empty() {
                clips.push(sample_clip(&name, &skeleton, &channels, FPS));
            }
        }
        skeleton.validate(&path.display().to_string())?;
        Some(SkeletalRig {
            skeleton,
            skin: skin_weights,
            clips,
        })
    } else {
        None
    };
    Ok(Character { mesh, rig })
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

/// Every accessor must lie inside its buffer view and every view inside its buffer: the reader trusts them.
fn check_accessors(path: &Path, doc: &gltf::Document, buffers: &[Vec<u8>]) -> Result<()> {
    for v in doc.views() {
        let end = v.offset().checked_add(v.length());
        if end.is_none_or(|e| e > buffers[v.buffer().index()].len()) {
            return Err(fmt_err(
                path,
                format!("bufferView {}", v.index()),
                "extends past the end of its buffer",
            ));
        }
    }
    for a in doc.accessors() {
        let element = format!("accessor {}", a.index());
        if a.sparse().is_some() {
            return Err(fmt_err(
                path,
                &element,
                "sparse accessors are not supported",
            ));
        }
        let Some(view) = a.view() else { continue };
        let elem = a.size();
        let stride = view.stride().unwrap_or(elem);
        let need = if a.count() == 0 {
            Some(0)
        } else {
            (a.count() - 1)
                .checked_mul(stride)
                .and_then(|x| x.checked_add(elem))
                .and_then(|x| x.checked_add(a.offset()))
        };
        if need.is_none_or(|n| n > view.length()) || stride < elem {
            return Err(fmt_err(
                path,
                &element,
                format!(
                    "{} elements of {elem} bytes do not fit in bufferView {} ({} bytes)",
                    a.count(),
                    view.index(),
                    view.length()
                ),
            ));
        }
    }
    Ok(())
}

/// The reader assumes each semantic has a legal type (and panics otherwise): check them first.
fn check_accessor_types(path: &Path, doc: &gltf::Document) -> Result<()> {
    use gltf::accessor::{DataType as D, Dimensions as T};
    use gltf::mesh::Semantic as S;
    let check = |a: &gltf::Accessor, what: &str, dims: &[T], types: &[D]| -> Result<()> {
        if dims.contains(&a.dimensions()) && types.contains(&a.data_type()) {
            Ok(())
        } else {
            Err(fmt_err(
                path,
                format!("accessor {} ({what})", a.index()),
                format!(
                    "has type {:?} {:?}, which glTF does not allow there",
                    a.dimensions(),
                    a.data_type()
                ),
            ))
        }
    };
    for mesh in doc.meshes() {
        for prim in mesh.primitives() {
            if let Some(ix) = prim.indices() {
                check(&ix, "indices", &[T::Scalar], &[D::U8, D::U16, D::U32])?;
            }
            for (sem, a) in prim.attributes() {
                match sem {
                    S::Positions | S::Normals => {
                        check(&a, "POSITION/NORMAL", &[T::Vec3], &[D::F32])?
                    }
                    S::TexCoords(_) => check(&a, "TEXCOORD", &[T::Vec2], &[D::F32, D::U8, D::U16])?,
                    S::Joints(_) => check(&a, "JOINTS", &[T::Vec4], &[D::U8, D::U16])?,
                    S::Weights(_) => check(&a, "WEIGHTS", &[T::Vec4], &[D::F32, D::U8, D::U16])?,
                    S::Colors(_) => {
                        check(&a, "COLOR", &[T::Vec3, T::Vec4], &[D::F32, D::U8, D::U16])?
                    }
                    S::Tangents => check(&a, "TANGENT", &[T::Vec4], &[D::F32])?,
                }
            }
        }
    }
    for skin in doc.skins() {
        if let Some(a) = skin.inverse_bind_matrices() {
            check(&a, "inverseBindMatrices", &[T::Mat4], &[D::F32])?;
        }
    }
    use gltf::json::validation::Checked;
    for (ai, anim) in doc.as_json().animations.iter().enumerate() {
        for (ci, ch) in anim.channels.iter().enumerate() {
            if !matches!(ch.target.path, Checked::Valid(_)) {
                return Err(fmt_err(
                    path,
                    format!("animation {ai} channel {ci}"),
                    "target path is not translation, rotation, scale or weights",
                ));
            }
        }
        for (si, s) in anim.samplers.iter().enumerate() {
            if !matches!(s.interpolation, Checked::Valid(_)) {
                return Err(fmt_err(
                    path,
                    format!("animation {ai} sampler {si}"),
                    "interpolation is not LINEAR, STEP or CUBICSPLINE",
                ));
            }
        }
    }
    for anim in doc.animations() {
        for ch in anim.channels() {
            let s = ch.sampler();
            check(&s.input(), "animation input", &[T::Scalar], &[D::F32])?;
            let out = s.output();
            match ch.target().property() {
                gltf::animation::Property::Translation | gltf::animation::Property::Scale => {
                    check(&out, "animation output", &[T::Vec3], &[D::F32])?
                }
                gltf::animation::Property::Rotation => check(
                    &out,
                    "animation output",
                    &[T::Vec4],
                    &[D::F32, D::I8, D::U8, D::I16, D::U16],
                )?,
                gltf::animation::Property::MorphTargetWeights => {}
            }
        }
    }
    Ok(())
}

fn convert_material(
    path: &Path,
    dir: Option<&Path>,
    buffers: &[Vec<u8>],
    m: &gltf::Material,
) -> Result<Material> {
    let pbr = m.pbr_metallic_roughness();
    let texture = match pbr.base_color_texture() {
        None => None,
        Some(info) => {
            let img = info.texture().source();
            let element = format!("image {}", img.index());
            match img.source() {
                gltf::image::Source::View { view, mime_type } => {
                    let b = &buffers[view.buffer().index()];
                    Some(Texture {
                        mime_type: mime_type.to_string(),
                        bytes: b[view.offset()..view.offset() + view.length()].to_vec(),
                    })
                }
                gltf::image::Source::Uri { uri, mime_type } => {
                    let mime = mime_type.map(str::to_string).or_else(|| {
                        let u = uri.to_ascii_lowercase();
                        if u.ends_with(".png") || u.starts_with("data:image/png") {
                            Some("image/png".into())
                        } else if u.ends_with(".jpg")
                            || u.ends_with(".jpeg")
                            || u.starts_with("data:image/jpeg")
                        {
                            Some("image/jpeg".into())
                        } else {
                            None
                        }
                    });
                    match (mime, resolve_uri(path, dir, uri, &element)) {
                        (Some(mime_type), Ok(bytes)) => Some(Texture { mime_type, bytes }),
                        (_, Err(e)) => {
                            tracing::warn!("{e}; the texture is dropped");
                            None
                        }
                        (None, _) => None,
                    }
                }
            }
        }
    };
    Ok(Material {
        name: m.name().unwrap_or("material").to_string(),
        base_color: pbr.base_color_factor(),
        base_color_texture: texture,
        double_sided: m.double_sided(),
    })
}
