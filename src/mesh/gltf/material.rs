//! Materials: base colour, double-sidedness and the base-colour texture (from a buffer view, a data URI or
//! a file beside the glTF; one that cannot be read is dropped with a warning).

use std::path::Path;

use super::resolve_uri;
use crate::error::Result;
use crate::mesh::{Material, Texture};

pub(super) fn convert_material(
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
