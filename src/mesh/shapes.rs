//! Procedural meshes for tests and benchmarks.

use glam::{Vec2, Vec3};

use super::{Group, Material, Mesh};

/// A capsule-like body of `rings × segments` vertices, 1 unit tall along +Y, standing on y = 0.
pub fn capsule(rings: usize, segments: usize) -> Mesh {
    let rings = rings.max(3);
    let segments = segments.max(3);
    let mut positions = Vec::with_capacity(rings * segments);
    let mut uvs = Vec::with_capacity(rings * segments);
    for r in 0..rings {
        let v = r as f32 / (rings - 1) as f32;
        let theta = v * std::f32::consts::PI;
        let radius = 0.05 + 0.2 * theta.sin();
        for s in 0..segments {
            let u = s as f32 / segments as f32;
            let phi = u * std::f32::consts::TAU;
            positions.push(Vec3::new(radius * phi.cos(), 1.0 - v, radius * phi.sin()));
            uvs.push(Vec2::new(u, v));
        }
    }
    let mut triangles = Vec::with_capacity((rings - 1) * segments * 2);
    for r in 0..rings - 1 {
        for s in 0..segments {
            let a = (r * segments + s) as u32;
            let b = (r * segments + (s + 1) % segments) as u32;
            let c = a + segments as u32;
            let d = b + segments as u32;
            triangles.push([a, b, c]);
            triangles.push([b, d, c]);
        }
    }
    let normals = Mesh::compute_normals(&positions, &triangles);
    let n = triangles.len();
    Mesh {
        positions,
        normals,
        uvs,
        triangles,
        groups: vec![Group {
            name: "body".into(),
            triangles: 0..n,
            material: 0,
        }],
        materials: vec![Material::default()],
    }
}

/// A [`capsule`] of radius up to `r` from `a` (its top) to `b`: a limb or a torso of a test body, a
/// piece of its own.
pub fn capsule_between(a: Vec3, b: Vec3, r: f32) -> Mesh {
    let mut piece = capsule(16, 12);
    let axis = b - a;
    let side = axis.normalize().any_orthonormal_vector();
    let front = axis.normalize().cross(side);
    // The capsule stands from y = 1 (its top) down to y = 0, radius up to 0.25.
    for q in &mut piece.positions {
        *q = a + axis * (1.0 - q.y) + (side * q.x + front * q.z) * (r / 0.25);
    }
    piece.normals = Mesh::compute_normals(&piece.positions, &piece.triangles);
    piece
}

/// A figure of [`capsule_between`] pieces that touch, standing on y = 0, 1.15 tall: a torso, a head, two
/// legs to the ground and two arms hanging close beside the torso (where the training bodies have their
/// hips).
pub fn hanging_arms_figure() -> Mesh {
    let mut mesh = capsule_between(Vec3::new(0.0, 0.95, 0.0), Vec3::new(0.0, 0.5, 0.0), 0.12);
    mesh.append(capsule_between(
        Vec3::new(0.0, 1.15, 0.0),
        Vec3::new(0.0, 0.96, 0.0),
        0.09,
    ));
    for side in [1.0, -1.0] {
        mesh.append(capsule_between(
            Vec3::new(side * 0.07, 0.52, 0.0),
            Vec3::new(side * 0.07, 0.0, 0.0),
            0.05,
        ));
        mesh.append(capsule_between(
            Vec3::new(side * 0.13, 0.88, 0.0),
            Vec3::new(side * 0.2, 0.35, 0.0),
            0.04,
        ));
    }
    mesh
}

/// Writes a mesh as OBJ text (positions, UVs, normals, faces).
pub fn to_obj(mesh: &Mesh) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(mesh.positions.len() * 80);
    for p in &mesh.positions {
        let _ = writeln!(s, "v {} {} {}", p.x, p.y, p.z);
    }
    for t in &mesh.uvs {
        let _ = writeln!(s, "vt {} {}", t.x, 1.0 - t.y);
    }
    for n in &mesh.normals {
        let _ = writeln!(s, "vn {} {} {}", n.x, n.y, n.z);
    }
    let uv = !mesh.uvs.is_empty();
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| i + 1);
        if uv {
            let _ = writeln!(s, "f {a}/{a}/{a} {b}/{b}/{b} {c}/{c}/{c}");
        } else {
            let _ = writeln!(s, "f {a}//{a} {b}//{b} {c}//{c}");
        }
    }
    s
}
