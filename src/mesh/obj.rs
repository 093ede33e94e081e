//! Wavefront OBJ through tobj: every object and group, polygons triangulated, normals computed when missing,
//! UVs kept, MTL diffuse colour and texture when the library file is beside the OBJ.

use glam::{Vec2, Vec3};
use std::io::BufReader;
use std::path::Path;

use super::{Group, Material, Mesh, Texture};
use crate::error::{Error, Result, read_file};

pub fn load_obj(path: &Path) -> Result<Mesh> {
    let bytes = read_file(path)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    load_obj_with(
        path,
        &bytes,
        |mtl| {
            let p = dir.join(mtl);
            let f = std::fs::File::open(&p).map_err(|_| tobj::LoadError::OpenFileFailed)?;
            tobj::load_mtl_buf(&mut BufReader::new(f))
        },
        Some(&dir),
    )
}

/// Parses OBJ text; `path` only names the source in errors. Material libraries are not resolved.
pub fn load_obj_bytes(path: &Path, bytes: &[u8]) -> Result<Mesh> {
    load_obj_with(path, bytes, |_| Err(tobj::LoadError::OpenFileFailed), None)
}

fn load_obj_with(
    path: &Path,
    bytes: &[u8],
    mtl_loader: impl Fn(&Path) -> tobj::MTLLoadResult,
    dir: Option<&Path>,
) -> Result<Mesh> {
    let options = tobj::LoadOptions {
        triangulate: true,
        single_index: true,
        ..Default::default()
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let line = bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1;
        Error::format(
            path,
            format!("line {line}"),
            "not text: an OBJ file is UTF-8/ASCII text",
        )
    })?;
    let (models, materials) = tobj::load_obj_buf(&mut BufReader::new(bytes), &options, mtl_loader)
        .map_err(|e| match locate_problem(text) {
            Some((line, msg)) => Error::format(path, format!("line {line}"), msg),
            None => Error::format(path, "OBJ", format!("cannot parse: {e}")),
        })?;
    let materials = match materials {
        Ok(m) => m,
        Err(e) => {
            tracing::warn!(
                "{}: material library not loaded ({e}); using grey",
                path.display()
            );
            Vec::new()
        }
    };

    let mut mesh = Mesh {
        materials: materials.iter().map(|m| convert_material(m, dir)).collect(),
        ..Default::default()
    };
    let default_material = mesh.materials.len();
    let mut need_default = false;
    let any_uvs = models.iter().any(|m| !m.mesh.texcoords.is_empty());

    for (mi, model) in models.iter().enumerate() {
        let m = &model.mesh;
        let element = || format!("object '{}' (#{mi})", model.name);
        if m.positions.len() % 3 != 0 {
            return Err(Error::format(
                path,
                element(),
                "position count is not a multiple of 3",
            ));
        }
        let n = m.positions.len() / 3;
        let v0 = mesh.positions.len() as u32;
        let t0 = mesh.triangles.len();
        let positions: Vec<Vec3> = m
            .positions
            .chunks_exact(3)
            .map(|c| Vec3::new(c[0], c[1], c[2]))
            .collect();
        if let Some(i) = positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::format(
                path,
                format!("{}, vertex {i}", element()),
                "position is not a finite number",
            ));
        }
        if m.indices.len() % 3 != 0 {
            return Err(Error::format(
                path,
                element(),
                "face indices do not form triangles",
            ));
        }
        let tris: Vec<[u32; 3]> = m
            .indices
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2]])
            .collect();
        if let Some(bad) = tris.iter().flatten().find(|&&i| i as usize >= n) {
            return Err(Error::format(
                path,
                element(),
                format!("vertex index {} out of range: {n} vertices", bad + 1),
            ));
        }
        let normals = if m.normals.len() == m.positions.len() {
            m.normals
                .chunks_exact(3)
                .map(|c| super::unit_or_up(Vec3::new(c[0], c[1], c[2])))
                .collect()
        } else {
            Mesh::compute_normals(&positions, &tris)
        };
        if any_uvs {
            if m.texcoords.len() == n * 2 {
                // OBJ's v runs up; glTF's runs down.
                mesh.uvs.extend(
                    m.texcoords
                        .chunks_exact(2)
                        .map(|c| Vec2::new(c[0], 1.0 - c[1])),
                );
            } else {
                mesh.uvs.extend(std::iter::repeat_n(Vec2::ZERO, n));
            }
        }
        mesh.positions.extend(positions);
        mesh.normals.extend(normals);
        mesh.triangles
            .extend(tris.iter().map(|t| t.map(|i| i + v0)));
        let material = match m.material_id {
            Some(id) if id < default_material => id,
            _ => {
                need_default = true;
                default_material
            }
        };
        if mesh.triangles.len() > t0 {
            mesh.groups.push(Group {
                name: model.name.clone(),
                triangles: t0..mesh.triangles.len(),
                material,
            });
        }
    }
    if need_default {
        mesh.materials.push(Material::default());
    }
    mesh.validate(path)?;
    Ok(mesh)
}

fn convert_material(m: &tobj::Material, dir: Option<&Path>) -> Material {
    let d = m.diffuse.unwrap_or([0.8, 0.8, 0.8]);
    let alpha = m.dissolve.unwrap_or(1.0);
    let texture = match (dir, &m.diffuse_texture) {
        (Some(dir), Some(name)) => {
            let p = dir.join(name);
            let mime = match p
                .extension()
                .map(|e| e.to_string_lossy().to_ascii_lowercase())
                .as_deref()
            {
                Some("png") => Some("image/png"),
                Some("jpg" | "jpeg") => Some("image/jpeg"),
                _ => None,
            };
            match (mime, std::fs::read(&p)) {
                (Some(mime), Ok(bytes)) => Some(Texture {
                    mime_type: mime.into(),
                    bytes,
                }),
                _ => {
                    tracing::warn!(
                        "{}: texture not loaded (missing, or not PNG/JPEG)",
                        p.display()
                    );
                    None
                }
            }
        }
        _ => None,
    };
    Material {
        name: m.name.clone(),
        base_color: [d[0], d[1], d[2], alpha],
        base_color_texture: texture,
        double_sided: false,
    }
}

/// tobj reports what went wrong but not where: find the first line that is wrong, with a message to match.
fn locate_problem(text: &str) -> Option<(usize, String)> {
    let mut counts = [0i64; 3]; // v, vt, vn
    for (i, line) in text.lines().enumerate() {
        let mut it = line.split_whitespace();
        let Some(tag) = it.next() else { continue };
        let rest: Vec<&str> = it.collect();
        let slot = match tag {
            "v" => Some(0),
            "vt" => Some(1),
            "vn" => Some(2),
            _ => None,
        };
        if let Some(slot) = slot {
            let need = if slot == 1 { 1 } else { 3 };
            if rest.len() < need || rest.iter().take(need).any(|x| x.parse::<f32>().is_err()) {
                return Some((
                    i + 1,
                    format!("'{}': expected {need} numbers after '{tag}'", line.trim()),
                ));
            }
            counts[slot] += 1;
        } else if tag == "f" {
            if rest.len() < 3 {
                return Some((
                    i + 1,
                    format!("'{}': a face needs at least 3 vertices", line.trim()),
                ));
            }
            for corner in &rest {
                for (slot, part) in corner.split('/').enumerate().take(3) {
                    if part.is_empty() && slot > 0 {
                        continue;
                    }
                    let Ok(ix) = part.parse::<i64>() else {
                        return Some((
                            i + 1,
                            format!("'{}': '{corner}' is not a vertex reference", line.trim()),
                        ));
                    };
                    let n = counts[[0, 1, 2][slot]];
                    let resolved = if ix < 0 { n + ix + 1 } else { ix };
                    if resolved < 1 || resolved > n {
                        return Some((
                            i + 1,
                            format!(
                                "'{}': index {ix} out of range: {n} defined so far",
                                line.trim()
                            ),
                        ));
                    }
                }
            }
        }
    }
    None
}
