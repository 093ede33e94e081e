//! A blueprint (bones with rest positions, solids on them, grouped into closed pieces) → a skinned mesh:
//! each piece polygonised by surface nets at one cell size chosen for the vertex count asked for, each
//! vertex skinned to the joints of its own piece by a soft minimum over their solids' distances (top 4,
//! smoothed over the mesh), optionally unwelded for flat shading.

use glam::Vec3;

use super::shape::{Shape, Solid, union_distance};
use crate::data::body::{keep_top, smooth_over_mesh, surface_nets};
use crate::error::{Error, Result};
use crate::math::Transform;
use crate::mesh::{Character, Group, Material, Mesh};
use crate::rig::{SkeletalRig, Skeleton, SkinWeights};

#[derive(Clone, Debug)]
pub struct Bone {
    pub name: String,
    pub parent: Option<usize>,
    /// Where the joint sits in the rest pose (world).
    pub head: Vec3,
}

/// A closed piece of the mesh: the body, a prop, a garment, or one limb segment.
#[derive(Clone, Debug)]
pub struct Component {
    pub name: String,
    pub colour: [f32; 4],
    /// Blend radius of the smooth union of its solids (0: a plain union).
    pub blend: f32,
}

#[derive(Clone, Debug, Default)]
pub struct Blueprint {
    pub bones: Vec<Bone>,
    pub shapes: Vec<Shape>,
    pub components: Vec<Component>,
}

impl Blueprint {
    pub fn bone(&mut self, name: impl Into<String>, parent: Option<usize>, head: Vec3) -> usize {
        self.bones.push(Bone {
            name: name.into(),
            parent,
            head,
        });
        self.bones.len() - 1
    }

    pub fn component(&mut self, name: impl Into<String>, colour: [f32; 4], blend: f32) -> usize {
        self.components.push(Component {
            name: name.into(),
            colour,
            blend,
        });
        self.components.len() - 1
    }

    pub fn add(&mut self, joint: usize, component: usize, solid: Solid) {
        self.shapes.push(Shape {
            joint,
            component,
            solid,
        });
    }

    /// A round cone along the bone from `joint`'s head to `to`.
    pub fn limb(&mut self, joint: usize, component: usize, to: Vec3, ra: f32, rb: f32) {
        let a = self.bones[joint].head;
        self.add(joint, component, Solid::cone(a, to, ra, rb));
    }
}

/// How finely the surface is cut.
#[derive(Clone, Copy, Debug)]
pub struct Tessellation {
    pub target_vertices: usize,
    /// One normal per triangle (vertices split), as low-poly assets are shaded.
    pub flat: bool,
}

/// The skinned character of a blueprint.
pub fn build(bp: &Blueprint, tess: &Tessellation) -> Result<Character> {
    if bp.bones.is_empty() || bp.shapes.is_empty() {
        return Err(Error::invalid(
            "procedural character",
            "no bones or no solids",
        ));
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for s in &bp.shapes {
        let (a, b) = s.solid.bounds();
        lo = lo.min(a);
        hi = hi.max(b);
    }
    let height = (hi.y - lo.y).max(1e-3);
    let pieces: Vec<Vec<&Shape>> = (0..bp.components.len())
        .map(|c| bp.shapes.iter().filter(|s| s.component == c).collect())
        .collect();
    let welded_target = if tess.flat {
        tess.target_vertices / 6
    } else {
        tess.target_vertices
    }
    .max(200);
    // Vertex count grows with the inverse square of the cell: one coarse trial sets it.
    let trial = height / 40.0;
    let count = |cell: f32| -> usize {
        pieces
            .iter()
            .enumerate()
            .map(|(c, p)| {
                polygonise(p, bp.components[c].blend, piece_cell(p, cell))
                    .0
                    .len()
            })
            .sum()
    };
    let cell = trial
        * (count(trial) as f32 / welded_target as f32)
            .sqrt()
            .clamp(0.05, 20.0);
    let mut positions = Vec::new();
    let mut normals = Vec::new();
    let mut triangles = Vec::new();
    let mut groups = Vec::new();
    let mut component_of = Vec::new();
    for (c, piece) in pieces.iter().enumerate() {
        if piece.is_empty() {
            continue;
        }
        let blend = bp.components[c].blend;
        let cell = piece_cell(piece, cell);
        let (p, t) = polygonise(piece, blend, cell);
        let base = positions.len() as u32;
        let eps = cell * 0.25;
        let f = |q: Vec3| union_distance(piece, q, blend);
        normals.extend(p.iter().map(|&q| {
            let d = |o: Vec3| f(q + o) - f(q - o);
            Vec3::new(d(Vec3::X * eps), d(Vec3::Y * eps), d(Vec3::Z * eps)).normalize_or(Vec3::Y)
        }));
        component_of.extend(std::iter::repeat_n(c, p.len()));
        positions.extend(p);
        let start = triangles.len();
        triangles.extend(t.iter().map(|t| t.map(|i| i + base)));
        groups.push(Group {
            name: bp.components[c].name.clone(),
            triangles: start..triangles.len(),
            material: c,
        });
    }
    if positions.is_empty() {
        return Err(Error::invalid(
            "procedural character",
            "the solids made no surface",
        ));
    }
    let softness = 0.008 * height;
    let skin = skin(bp, &pieces, &positions, &triangles, &component_of, softness);
    let materials = bp
        .components
        .iter()
        .map(|c| Material {
            name: c.name.clone(),
            base_color: c.colour,
            ..Default::default()
        })
        .collect();
    let mut mesh = Mesh {
        positions,
        normals,
        uvs: Vec::new(),
        triangles,
        groups,
        materials,
    };
    let skin = if tess.flat {
        unweld(&mut mesh, &skin)
    } else {
        skin
    };
    let skeleton = Skeleton {
        names: bp.bones.iter().map(|b| b.name.clone()).collect(),
        parents: bp.bones.iter().map(|b| b.parent).collect(),
        rest_local: bp
            .bones
            .iter()
            .map(|b| Transform {
                translation: b.head - b.parent.map(|p| bp.bones[p].head).unwrap_or(Vec3::ZERO),
                ..Transform::IDENTITY
            })
            .collect(),
    };
    skeleton.validate("procedural character")?;
    Ok(Character {
        mesh,
        rig: Some(SkeletalRig {
            skeleton,
            skin,
            clips: Vec::new(),
        }),
    })
}

/// The cell for one piece: the character's, finer where the piece has solids thinner than it (legs of a
/// bird, a sword's blade), so thin parts are not lost; at most 8× finer, which bounds the cost.
fn piece_cell(piece: &[&Shape], cell: f32) -> f32 {
    let thinnest = piece
        .iter()
        .map(|s| s.solid.thickness())
        .fold(f32::INFINITY, f32::min);
    cell.min(1.2 * thinnest).max(cell / 8.0)
}

fn polygonise(piece: &[&Shape], blend: f32, cell: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    if piece.is_empty() {
        return (Vec::new(), Vec::new());
    }
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for s in piece {
        let (a, b) = s.solid.bounds();
        lo = lo.min(a);
        hi = hi.max(b);
    }
    let pad = Vec3::splat(2.0 * cell + blend);
    surface_nets(
        &|q| union_distance(piece, q, blend),
        lo - pad,
        hi + pad,
        cell,
    )
}

/// Soft minimum over the distances to each joint's solids of the vertex's own piece (top 4), smoothed
/// three times over the mesh's edges, top 4 again.
fn skin(
    bp: &Blueprint,
    pieces: &[Vec<&Shape>],
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    component_of: &[usize],
    softness: f32,
) -> SkinWeights {
    let j = bp.bones.len();
    let n = positions.len();
    let mut dense = vec![0.0f32; n * j];
    let mut best = vec![f32::INFINITY; j];
    for (v, &q) in positions.iter().enumerate() {
        best.fill(f32::INFINITY);
        for s in &pieces[component_of[v]] {
            best[s.joint] = best[s.joint].min(s.solid.distance(q));
        }
        let dmin = best.iter().copied().fold(f32::INFINITY, f32::min);
        let row = &mut dense[v * j..(v + 1) * j];
        for (w, d) in row.iter_mut().zip(&best) {
            *w = if d.is_finite() {
                (-(d - dmin) / softness).exp()
            } else {
                0.0
            };
        }
        keep_top(row, 4);
    }
    smooth_over_mesh(&mut dense, j, triangles, 3);
    let mut skin = SkinWeights::new();
    for v in 0..n {
        let row = &mut dense[v * j..(v + 1) * j];
        keep_top(row, 4);
        let fallback = pieces[component_of[v]]
            .first()
            .map(|s| s.joint)
            .unwrap_or(0) as u32;
        skin.push(
            row.iter()
                .enumerate()
                .filter(|(_, w)| **w > 0.0)
                .map(|(k, w)| (k as u32, *w)),
            fallback,
        );
    }
    skin
}

/// Three vertices per triangle with the face's normal; the skin follows its vertices.
fn unweld(mesh: &mut Mesh, skin: &SkinWeights) -> SkinWeights {
    let mut positions = Vec::with_capacity(mesh.triangles.len() * 3);
    let mut normals = Vec::with_capacity(mesh.triangles.len() * 3);
    let mut out = SkinWeights::new();
    for (i, t) in mesh.triangles.iter_mut().enumerate() {
        let p = t.map(|v| mesh.positions[v as usize]);
        let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Y);
        for (c, v) in t.iter_mut().enumerate() {
            out.push(skin.influences(*v as usize).collect::<Vec<_>>(), 0);
            positions.push(p[c]);
            normals.push(n);
            *v = (3 * i + c) as u32;
        }
    }
    mesh.positions = positions;
    mesh.normals = normals;
    out
}
