//! Triangle meshes: the loaders (OBJ, glTF/GLB), topology on a welded copy, and normalisation for the networks.

mod gltf;
mod normalize;
mod obj;
pub mod shapes;
mod topology;

pub use self::gltf::{load_gltf, load_gltf_bytes};
pub use normalize::Normalization;
pub use obj::{load_obj, load_obj_bytes};
pub use topology::Topology;
// For the handle network's patches (`handles::reach`).
#[cfg(feature = "ml")]
pub(crate) use topology::{bucketed, components};

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use std::ops::Range;
use std::path::Path;

use crate::error::{Error, Result};
use crate::math::Aabb;
use crate::rig::SkeletalRig;

/// A texture as stored in the source file (encoded bytes, never decoded by the engine).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Texture {
    pub mime_type: String,
    #[serde(with = "serde_bytes_b64")]
    pub bytes: Vec<u8>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub name: String,
    pub base_color: [f32; 4],
    pub base_color_texture: Option<Texture>,
    pub double_sided: bool,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            name: "default".into(),
            base_color: [0.8, 0.8, 0.8, 1.0],
            base_color_texture: None,
            double_sided: false,
        }
    }
}

/// A run of triangles drawn with one material (one glTF primitive or one OBJ group).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Group {
    pub name: String,
    pub triangles: Range<usize>,
    pub material: usize,
}

/// A render mesh in world space (metres, +Y up, facing +Z). Vertices are not welded: a UV or normal seam keeps
/// its duplicates; [`Topology`] works on a welded copy.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// One per vertex, or empty when the source had none.
    pub uvs: Vec<Vec2>,
    pub triangles: Vec<[u32; 3]>,
    pub groups: Vec<Group>,
    pub materials: Vec<Material>,
}

/// What a file holds: a mesh and, for rigged characters, its skeleton, skin and clips.
#[derive(Clone, Debug)]
pub struct Character {
    pub mesh: Mesh,
    pub rig: Option<SkeletalRig>,
}

/// Loads OBJ, glTF or GLB by extension.
pub fn load(path: &Path) -> Result<Character> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    match ext.as_str() {
        "obj" => Ok(Character {
            mesh: load_obj(path)?,
            rig: None,
        }),
        "glb" | "gltf" => load_gltf(path),
        _ => Err(Error::format(
            path,
            "file name",
            format!("unsupported extension '.{ext}': expected .obj, .gltf or .glb"),
        )),
    }
}

impl Mesh {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    pub fn bounds(&self) -> Option<Aabb> {
        Aabb::from_points(&self.positions)
    }

    /// Height along +Y (the unit every relative error in the project is measured in).
    pub fn height(&self) -> f32 {
        self.bounds().map(|b| b.size().y).unwrap_or(0.0)
    }

    /// Checks the invariants every loader guarantees; `path` names the source in the error.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let n = self.positions.len();
        if n == 0 || self.triangles.is_empty() {
            return Err(Error::format(
                path,
                "mesh",
                "no triangles: expected at least one face",
            ));
        }
        if let Some(i) = self.positions.iter().position(|p| !p.is_finite()) {
            return Err(Error::format(
                path,
                format!("vertex {i}"),
                format!(
                    "position {:?} is not finite: expected real numbers",
                    self.positions[i]
                ),
            ));
        }
        if self.normals.len() != n || (!self.uvs.is_empty() && self.uvs.len() != n) {
            return Err(Error::format(
                path,
                "mesh",
                "attribute counts differ from the vertex count",
            ));
        }
        if let Some((t, tri)) = self
            .triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(Error::format(
                path,
                format!("triangle {t}"),
                format!("index in {tri:?} out of range: the mesh has {n} vertices"),
            ));
        }
        Ok(())
    }

    /// Area-weighted vertex normals from the triangles (unwelded: seams stay hard).
    pub fn compute_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
        let mut normals = vec![Vec3::ZERO; positions.len()];
        for t in triangles {
            let [a, b, c] = t.map(|i| positions[i as usize]);
            // The cross product's length is twice the area: area weighting for free.
            let n = (b - a).cross(c - a);
            for &i in t {
                normals[i as usize] += n;
            }
        }
        normals.iter().map(|n| unit_or_up(*n)).collect()
    }

    /// Appends another mesh (its groups and materials follow).
    pub fn append(&mut self, other: Mesh) {
        let m0 = self.materials.len();
        let mut other = other;
        other.groups.iter_mut().for_each(|g| g.material += m0);
        self.append_sharing_materials(other);
    }

    /// Appends another mesh whose groups already index this mesh's materials (its own list is appended too).
    pub fn append_sharing_materials(&mut self, other: Mesh) {
        let v0 = self.positions.len() as u32;
        let t0 = self.triangles.len();
        let had_uvs = !self.uvs.is_empty() || self.positions.is_empty();
        if !other.uvs.is_empty() && !had_uvs {
            self.uvs.resize(self.positions.len(), Vec2::ZERO);
        }
        if other.uvs.is_empty() && !self.uvs.is_empty() {
            self.uvs
                .extend(std::iter::repeat_n(Vec2::ZERO, other.positions.len()));
        } else {
            self.uvs.extend(other.uvs);
        }
        self.positions.extend(other.positions);
        self.normals.extend(other.normals);
        self.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + v0)));
        self.materials.extend(other.materials);
        self.groups.extend(other.groups.into_iter().map(|g| Group {
            name: g.name,
            triangles: g.triangles.start + t0..g.triangles.end + t0,
            material: g.material,
        }));
    }
}

/// Normalises `n`, or gives +Y for a zero or non-finite vector (a degenerate face must not poison a normal).
pub fn unit_or_up(n: Vec3) -> Vec3 {
    let len = n.length();
    if len > 1e-20 && len.is_finite() {
        n / len
    } else {
        Vec3::Y
    }
}

mod serde_bytes_b64 {
    use base64::Engine;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(bytes: &[u8], s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&base64::engine::general_purpose::STANDARD.encode(bytes))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vec<u8>, D::Error> {
        let s = String::deserialize(d)?;
        base64::engine::general_purpose::STANDARD
            .decode(s)
            .map_err(serde::de::Error::custom)
    }
}
