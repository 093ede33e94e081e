//! glTF 2.0 (.gltf with its buffers, or .glb): every mesh primitive of the default scene with node transforms
//! applied; a skinned character keeps its skeleton (joints and their ancestors), skin and clips.
//!
//! The rest mesh is the skin evaluated in the rest pose, in world space; our inverse bind matrices are then
//! the inverse rest world transforms, so posing with our skeleton reproduces glTF's skinning. An unskinned mesh
//! below a skeleton node is bound rigidly to that node; any other unskinned mesh to the first root.
//!
//! Split by concern, as bevy_gltf splits its loader: this file reads the bytes and buffers and puts the
//! character together; `validate.rs` (what the gltf crate leaves unchecked), `scene.rs` (node transforms,
//! the skeleton), `primitives.rs` (positions, normals, uvs, indices), `skin.rs` (joint matrices,
//! influences), `animation.rs` (clips), `material.rs` (materials and textures).

mod animation;
mod material;
mod primitives;
mod scene;
mod skin;
mod validate;

use base64::Engine;
use std::path::Path;

use super::Character;
use crate::error::{Error, Result, read_file};
use crate::rig::SkeletalRig;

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
    let gltf = validate::parse(path, bytes)?;
    let doc = &gltf.document;
    let buffers = read_buffers(path, dir, &gltf)?;
    validate::check_accessors(path, doc, &buffers)?;
    validate::check_accessor_types(path, doc)?;

    let graph = scene::scene_graph(path, doc)?;
    let (skeleton, joint_of_node) = scene::skeleton(path, doc, &graph)?;
    let (mesh, skin_weights) =
        primitives::mesh(path, dir, doc, &buffers, &graph, &skeleton, &joint_of_node)?;
    mesh.validate(path)?;

    let rig = if !skeleton.is_empty() {
        let clips = animation::clips(path, doc, &buffers, &skeleton, &joint_of_node)?;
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

/// Every buffer's bytes (the GLB chunk, a data URI or a file beside the glTF), each as long as declared.
fn read_buffers(path: &Path, dir: Option<&Path>, gltf: &gltf::Gltf) -> Result<Vec<Vec<u8>>> {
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
    Ok(buffers)
}
