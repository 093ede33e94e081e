//! What the gltf crate leaves unchecked or checks too late (it indexes or unwraps first; fuzzing found
//! each, `tests/broken/` keeps them): the header, the indices the JSON refers to, every accessor inside its
//! view and buffer, and each accessor's type where the reader assumes one.

use std::path::Path;

use super::fmt_err;
use crate::error::Result;

/// The parsed document, after the checks its own validation needs before it runs.
pub(super) fn parse(path: &Path, bytes: &[u8]) -> Result<gltf::Gltf> {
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
    Ok(gltf::Gltf {
        document: gltf::Document::from_json(json).map_err(invalid)?,
        blob: raw.blob,
    })
}

/// Every accessor must lie inside its buffer view and every view inside its buffer: the reader trusts them.
pub(super) fn check_accessors(
    path: &Path,
    doc: &gltf::Document,
    buffers: &[Vec<u8>],
) -> Result<()> {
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
pub(super) fn check_accessor_types(path: &Path, doc: &gltf::Document) -> Result<()> {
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
