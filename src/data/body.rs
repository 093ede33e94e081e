//! Template bodies for the Bandai skeleton: a smooth, watertight, skinned surface built around the
//! skeleton in an A-pose, in two shapes (slim and heavy) and any number of seeded [`Proportions`] (leg,
//! arm, torso and neck lengths, shoulder width, girth, head size, belly). They turn skeletal motion into
//! handle motion on many body shapes and give Handle-FID two clearly different bodies.
//!
//! The surface is the zero set of a smooth union of round cones along the bones (plus a head, hands, feet
//! and, for the heavy body, a belly), polygonised with surface nets at a cell size chosen for ≈ 5k vertices.
//! Each vertex is skinned to the bones nearest to it (soft-min over the per-bone distances, top 4, then
//! smoothed over the mesh).

use glam::{Quat, Vec3};
use std::collections::HashMap;

use super::clips::normalize_clip;
use crate::error::{Error, Result};
use crate::math::Transform;
use crate::mesh::{Character, Group, Material, Mesh};
use crate::rig::{Clip, SkeletalRig, Skeleton, SkinWeights};

/// The Bandai joints, in the archives' order.
pub const BANDAI_JOINTS: [&str; 22] = [
    "joint_Root",
    "Hips",
    "Spine",
    "Chest",
    "Neck",
    "Head",
    "Shoulder_L",
    "UpperArm_L",
    "LowerArm_L",
    "Hand_L",
    "Shoulder_R",
    "UpperArm_R",
    "LowerArm_R",
    "Hand_R",
    "UpperLeg_L",
    "LowerLeg_L",
    "Foot_L",
    "Toes_L",
    "UpperLeg_R",
    "LowerLeg_R",
    "Foot_R",
    "Toes_R",
];

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum BodyShape {
    Slim,
    Heavy,
}

impl BodyShape {
    pub const ALL: [BodyShape; 2] = [BodyShape::Slim, BodyShape::Heavy];

    pub fn id(self) -> &'static str {
        match self {
            BodyShape::Slim => "template-slim",
            BodyShape::Heavy => "template-heavy",
        }
    }

    pub fn proportions(self) -> Proportions {
        let base = Proportions {
            id: self.id().to_string(),
            torso: 1.0,
            limbs: 1.0,
            depth: 0.72,
            belly: 0.0,
            head: 1.0,
            leg: 1.0,
            arm: 1.0,
            spine: 1.0,
            neck: 1.0,
            shoulder: 1.0,
            hips: 1.0,
            colour: [0.62, 0.71, 0.82, 1.0],
        };
        match self {
            BodyShape::Slim => base,
            BodyShape::Heavy => Proportions {
                torso: 1.5,
                limbs: 1.4,
                depth: 0.95,
                belly: 1.0,
                colour: [0.82, 0.68, 0.58, 1.0],
                ..base
            },
        }
    }
}

/// How a template body departs from the reference actor: radius factors, bone-length factors (the
/// skeleton's own offsets scaled, so retargeted takes keep this body's proportions) and colour.
#[derive(Clone, Debug, PartialEq)]
pub struct Proportions {
    pub id: String,
    /// Radius factors of the torso and of the limbs.
    pub torso: f32,
    pub limbs: f32,
    /// The torso's front-to-back depth relative to its width.
    pub depth: f32,
    /// 0 = none, 1 = the heavy body's belly.
    pub belly: f32,
    /// Head radius factor (large = chibi).
    pub head: f32,
    /// Bone-length factors: thigh and shin, upper arm and forearm, the spine's three bones, the neck, and
    /// the shoulders' width.
    pub leg: f32,
    pub arm: f32,
    pub spine: f32,
    pub neck: f32,
    pub shoulder: f32,
    /// The hip joints' spacing.
    pub hips: f32,
    pub colour: [f32; 4],
}

impl Proportions {
    /// A body drawn from `seed`: lengths within ±20–25 % of the actor's, girth from slender to stout.
    pub fn seeded(seed: u64) -> Self {
        let mut r = crate::math::Rng(seed ^ 0x7a11_b0d1_e5ee_d5ed);
        let torso = r.range(0.85, 1.5);
        Proportions {
            id: format!("template-s{seed}"),
            torso,
            limbs: (torso * r.range(0.75, 1.05)).clamp(0.8, 1.55),
            depth: r.range(0.65, 1.0),
            belly: if r.chance(0.3) {
                r.range(0.4, 0.9)
            } else {
                0.0
            },
            head: r.range(0.85, 1.6),
            leg: r.range(0.8, 1.25),
            arm: r.range(0.82, 1.2),
            spine: r.range(0.85, 1.2),
            neck: r.range(0.7, 1.5),
            shoulder: r.range(0.85, 1.25),
            hips: torso.sqrt(),
            colour: [r.range(0.4, 0.9), r.range(0.4, 0.9), r.range(0.4, 0.9), 1.0],
        }
    }
}

/// Vertex count the polygoniser aims at.
pub const TARGET_VERTICES: usize = 5000;

/// A skeleton with joints found by name.
struct Joints<'a> {
    skeleton: &'a Skeleton,
}

impl Joints<'_> {
    fn get(&self, name: &str) -> Result<usize> {
        self.skeleton.find(name).ok_or_else(|| {
            Error::invalid(
                "template body",
                format!("the skeleton has no joint '{name}': expected the Bandai Namco skeleton"),
            )
        })
    }
}

/// The bind pose: `reference` (a standing frame) facing +Z on the ground, arms lowered to 45° (A-pose) and
/// legs straightened slightly apart, so that no limb touches the body.
pub fn bind_pose(skeleton: &Skeleton, reference: &[Transform]) -> Result<Vec<Transform>> {
    let j = Joints { skeleton };
    let (hips, ul, ur) = (j.get("Hips")?, j.get("UpperLeg_L")?, j.get("UpperLeg_R")?);
    let clip = Clip {
        name: "bind".into(),
        fps: 20.0,
        frames: vec![reference.to_vec()],
    };
    let mut pose = normalize_clip(skeleton, &clip, hips, ul, ur)
        .frames
        .swap_remove(0);
    let a45 = std::f32::consts::FRAC_PI_4;
    let leg = 0.06f32;
    for (joint, end, target) in [
        (
            "UpperArm_L",
            "Hand_L",
            Vec3::new(a45.sin(), -a45.cos(), 0.0),
        ),
        (
            "UpperArm_R",
            "Hand_R",
            Vec3::new(-a45.sin(), -a45.cos(), 0.0),
        ),
        (
            "UpperLeg_L",
            "Foot_L",
            Vec3::new(leg.sin(), -leg.cos(), 0.0),
        ),
        (
            "UpperLeg_R",
            "Foot_R",
            Vec3::new(-leg.sin(), -leg.cos(), 0.0),
        ),
    ] {
        let (a, b) = (j.get(joint)?, j.get(end)?);
        let world = skeleton.world_from_joint(&pose);
        let d = (world[b].w_axis - world[a].w_axis)
            .truncate()
            .normalize_or(target);
        let delta = Quat::from_rotation_arc(d, target);
        let parent_rot = skeleton.parents[a]
            .map(|p| Quat::from_mat4(&world[p]).normalize())
            .unwrap_or(Quat::IDENTITY);
        pose[a].rotation =
            (parent_rot.inverse() * delta * parent_rot * pose[a].rotation).normalize();
    }
    // Feet flat: straightening the legs tilts them; put the lowest joint back on the ground.
    ground(skeleton, &mut pose);
    Ok(pose)
}

/// Lifts or lowers the roots so that the lowest joint is [`FOOT_CLEARANCE`] above the ground.
fn ground(skeleton: &Skeleton, pose: &mut [Transform]) {
    let world = skeleton.world_from_joint(pose);
    let lowest = world
        .iter()
        .map(|m| m.w_axis.y)
        .fold(f32::INFINITY, f32::min);
    for (jn, p) in skeleton.parents.iter().enumerate() {
        if p.is_none() {
            pose[jn].translation.y -= lowest - FOOT_CLEARANCE;
        }
    }
}

/// The bind pose with the bones of `p` lengthened or shortened (each joint's offset from its parent).
fn proportioned(
    skeleton: &Skeleton,
    bind: &[Transform],
    p: &Proportions,
) -> Result<Vec<Transform>> {
    let j = Joints { skeleton };
    let mut pose = bind.to_vec();
    let mut scale = |name: &str, f: f32| -> Result<()> {
        pose[j.get(name)?].translation *= f;
        Ok(())
    };
    for s in ["L", "R"] {
        scale(&format!("LowerLeg_{s}"), p.leg)?;
        scale(&format!("Foot_{s}"), p.leg)?;
        scale(&format!("LowerArm_{s}"), p.arm)?;
        scale(&format!("Hand_{s}"), p.arm)?;
        scale(&format!("Shoulder_{s}"), p.shoulder)?;
        scale(&format!("UpperArm_{s}"), p.shoulder)?;
        scale(&format!("UpperLeg_{s}"), p.hips)?;
    }
    for n in ["Spine", "Chest", "Neck"] {
        scale(n, p.spine)?;
    }
    scale("Head", p.neck)?;
    ground(skeleton, &mut pose);
    Ok(pose)
}

/// Height of the ankle-level joints' lowest point above the ground in the bind pose: the foot's round cone
/// then touches y ≈ 0.
const FOOT_CLEARANCE: f32 = 0.035;

/// One round cone from `a` (radius `ra`) to `b` (radius `rb`), moved by `joint`; `depth` < 1 flattens it
/// front to back (along Z).
#[derive(Clone, Copy, Debug)]
struct Primitive {
    joint: usize,
    a: Vec3,
    b: Vec3,
    ra: f32,
    rb: f32,
    depth: f32,
}

impl Primitive {
    fn distance(&self, q: Vec3) -> f32 {
        let s = Vec3::new(1.0, 1.0, 1.0 / self.depth);
        let (q, a, b) = (q * s, self.a * s, self.b * s);
        let ab = b - a;
        let t = ((q - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
        (q - (a + ab * t)).length() - (self.ra + (self.rb - self.ra) * t)
    }
}

fn primitives(
    skeleton: &Skeleton,
    bind: &[Transform],
    shape: &Proportions,
) -> Result<Vec<Primitive>> {
    let j = Joints { skeleton };
    let world = skeleton.world_from_joint(bind);
    let p = |n: &str| -> Result<(usize, Vec3)> {
        let i = j.get(n)?;
        Ok((i, world[i].w_axis.truncate()))
    };
    let (ft, fl, depth) = (shape.torso, shape.limbs, shape.depth);
    let mut out = Vec::new();
    let bone = |from: &str, to: &str, ra: f32, rb: f32, torso: bool| -> Result<Primitive> {
        let ((i, a), (_, b)) = (p(from)?, p(to)?);
        let f = if torso { ft } else { fl };
        Ok(Primitive {
            joint: i,
            a,
            b,
            ra: ra * f,
            rb: rb * f,
            depth: if torso { depth } else { 1.0 },
        })
    };
    // Torso and neck.
    out.push(bone("Hips", "Spine", 0.125, 0.115, true)?);
    out.push(bone("Spine", "Chest", 0.115, 0.12, true)?);
    out.push(bone("Chest", "Neck", 0.125, 0.07, true)?);
    out.push(bone("Neck", "Head", 0.05, 0.05, false)?);
    for s in ["L", "R"] {
        let n = |b: &str| format!("{b}_{s}");
        out.push(bone(&n("Shoulder"), &n("UpperArm"), 0.055, 0.05, false)?);
        out.push(bone(&n("UpperArm"), &n("LowerArm"), 0.045, 0.037, false)?);
        out.push(bone(&n("LowerArm"), &n("Hand"), 0.035, 0.027, false)?);
        out.push(bone(&n("UpperLeg"), &n("LowerLeg"), 0.08, 0.052, false)?);
        out.push(bone(&n("LowerLeg"), &n("Foot"), 0.048, 0.036, false)?);
        out.push(bone(&n("Foot"), &n("Toes"), 0.036, 0.03, false)?);
        // Chest across to the shoulder: the upper torso is as wide as the shoulders.
        let ((chest, c), (_, sh)) = (p("Chest")?, p(&n("Shoulder"))?);
        out.push(Primitive {
            joint: chest,
            a: c.lerp(sh, 0.3) + Vec3::Y * 0.06,
            b: sh,
            ra: 0.085 * ft,
            rb: 0.06 * ft,
            depth,
        });
        // Hand and toes continue past their joints, along the last bone.
        for (prev, end, len, r) in [
            ("LowerArm", "Hand", 0.085, 0.026),
            ("Foot", "Toes", 0.055, 0.028),
        ] {
            let ((_, a), (i, b)) = (p(&n(prev))?, p(&n(end))?);
            let dir = (b - a).normalize_or(Vec3::NEG_Y);
            out.push(Primitive {
                joint: i,
                a: b,
                b: b + dir * len,
                ra: r * fl.sqrt(),
                rb: r * 0.85 * fl.sqrt(),
                depth: 1.0,
            });
        }
    }
    // Pelvis across the hip joints.
    let ((hips, _), (_, l), (_, r)) = (p("Hips")?, p("UpperLeg_L")?, p("UpperLeg_R")?);
    out.push(Primitive {
        joint: hips,
        a: l,
        b: r,
        ra: 0.085 * ft,
        rb: 0.085 * ft,
        depth: 1.0,
    });
    // Head: along the neck's direction, above the head joint.
    let ((_, neck), (head, h)) = (p("Neck")?, p("Head")?);
    let up = (h - neck).normalize_or(Vec3::Y);
    out.push(Primitive {
        joint: head,
        a: h + up * 0.07 * shape.head,
        b: h + up * 0.12 * shape.head + Vec3::Z * 0.01,
        ra: 0.085 * shape.head,
        rb: 0.09 * shape.head,
        depth: 1.0,
    });
    if shape.belly > 0.0 {
        let (spine, s) = p("Spine")?;
        let b = shape.belly;
        out.push(Primitive {
            joint: spine,
            a: s + Vec3::new(0.0, -0.04, 0.05 * b),
            b: s + Vec3::new(0.0, 0.05, 0.05 * b),
            ra: 0.16 * b.sqrt(),
            rb: 0.15 * b.sqrt(),
            depth: 1.0,
        });
    }
    Ok(out)
}

/// Polynomial smooth minimum (blend radius `k`).
fn smin(a: f32, b: f32, k: f32) -> f32 {
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

const BLEND: f32 = 0.03;

fn sdf(prims: &[Primitive], q: Vec3) -> f32 {
    prims
        .iter()
        .map(|p| p.distance(q))
        .fold(f32::INFINITY, |acc, d| {
            if acc.is_infinite() {
                d
            } else {
                smin(acc, d, BLEND)
            }
        })
}

/// Surface nets over `f` on a grid of `cell` spacing covering `lo..hi`: vertices and triangles, wound
/// counter-clockwise seen from outside (where `f > 0`).
pub fn surface_nets(
    f: &dyn Fn(Vec3) -> f32,
    lo: Vec3,
    hi: Vec3,
    cell: f32,
) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let dims = ((hi - lo) / cell).ceil().as_uvec3() + glam::UVec3::ONE;
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    let at = |i: usize, j: usize, k: usize| lo + Vec3::new(i as f32, j as f32, k as f32) * cell;
    let idx = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
    let mut values = vec![0.0f32; nx * ny * nz];
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                values[idx(i, j, k)] = f(at(i, j, k));
            }
        }
    }
    // One vertex per cube that the surface crosses: the mean of its edges' crossings.
    let mut vertex_of_cube: HashMap<(usize, usize, usize), u32> = HashMap::new();
    let mut positions = Vec::new();
    const CORNERS: [(usize, usize, usize); 8] = [
        (0, 0, 0),
        (1, 0, 0),
        (0, 1, 0),
        (1, 1, 0),
        (0, 0, 1),
        (1, 0, 1),
        (0, 1, 1),
        (1, 1, 1),
    ];
    for k in 0..nz - 1 {
        for j in 0..ny - 1 {
            for i in 0..nx - 1 {
                let v: Vec<f32> = CORNERS
                    .iter()
                    .map(|&(a, b, c)| values[idx(i + a, j + b, k + c)])
                    .collect();
                let inside = v.iter().filter(|x| **x < 0.0).count();
                if inside == 0 || inside == 8 {
                    continue;
                }
                let mut sum = Vec3::ZERO;
                let mut n = 0;
                for a in 0..8 {
                    for b in a + 1..8 {
                        let (ca, cb) = (CORNERS[a], CORNERS[b]);
                        let manhattan =
                            ca.0.abs_diff(cb.0) + ca.1.abs_diff(cb.1) + ca.2.abs_diff(cb.2);
                        if manhattan != 1 || (v[a] < 0.0) == (v[b] < 0.0) {
                            continue;
                        }
                        let t = v[a] / (v[a] - v[b]);
                        let pa = at(i + ca.0, j + ca.1, k + ca.2);
                        let pb = at(i + cb.0, j + cb.1, k + cb.2);
                        sum += pa.lerp(pb, t);
                        n += 1;
                    }
                }
                vertex_of_cube.insert((i, j, k), positions.len() as u32);
                positions.push(sum / n as f32);
            }
        }
    }
    // One quad per grid edge that the surface crosses, joining the four cubes around it.
    let mut triangles = Vec::new();
    for k in 0..nz {
        for j in 0..ny {
            for i in 0..nx {
                let v0 = values[idx(i, j, k)];
                for axis in 0..3 {
                    let (di, dj, dk) = [(1, 0, 0), (0, 1, 0), (0, 0, 1)][axis];
                    let (i1, j1, k1) = (i + di, j + dj, k + dk);
                    if i1 >= nx || j1 >= ny || k1 >= nz {
                        continue;
                    }
                    let v1 = values[idx(i1, j1, k1)];
                    if (v0 < 0.0) == (v1 < 0.0) {
                        continue;
                    }
                    // The two other axes, and the four cubes (by min corner) sharing this edge.
                    let (u, w) = [(1, 2), (2, 0), (0, 1)][axis];
                    let base = [i, j, k];
                    let mut quad = [0u32; 4];
                    let mut ok = true;
                    for (q, (du, dw)) in [(0, 0), (1, 0), (1, 1), (0, 1)].iter().enumerate() {
                        let mut c = base;
                        if c[u] < *du || c[w] < *dw {
                            ok = false;
                            break;
                        }
                        c[u] -= du;
                        c[w] -= dw;
                        match vertex_of_cube.get(&(c[0], c[1], c[2])) {
                            Some(&vi) => quad[q] = vi,
                            None => {
                                ok = false;
                                break;
                            }
                        }
                    }
                    if !ok {
                        continue;
                    }
                    // Outward is along +axis when the edge goes from inside to outside.
                    let mut n_out = Vec3::ZERO;
                    n_out[axis] = if v0 < 0.0 { 1.0 } else { -1.0 };
                    let [a, b, c, d] = quad;
                    let p = |x: u32| positions[x as usize];
                    let normal = (p(b) - p(a)).cross(p(c) - p(a));
                    if normal.dot(n_out) >= 0.0 {
                        triangles.push([a, b, c]);
                        triangles.push([a, c, d]);
                    } else {
                        triangles.push([a, c, b]);
                        triangles.push([a, d, c]);
                    }
                }
            }
        }
    }
    (positions, triangles)
}

/// Builds a template body around `skeleton` posed by `reference` (a standing frame of a Bandai take).
pub fn template_body(
    skeleton: &Skeleton,
    reference: &[Transform],
    shape: BodyShape,
) -> Result<Character> {
    proportioned_body(skeleton, reference, &shape.proportions())
}

/// Builds a body of any [`Proportions`] around `skeleton` posed by `reference`.
pub fn proportioned_body(
    skeleton: &Skeleton,
    reference: &[Transform],
    shape: &Proportions,
) -> Result<Character> {
    for n in BANDAI_JOINTS {
        Joints { skeleton }.get(n)?;
    }
    let bind = proportioned(skeleton, &bind_pose(skeleton, reference)?, shape)?;
    let prims = primitives(skeleton, &bind, shape)?;
    let (mut lo, mut hi) = (Vec3::splat(f32::MAX), Vec3::splat(f32::MIN));
    for p in &prims {
        let r = p.ra.max(p.rb) + BLEND;
        lo = lo.min(p.a.min(p.b) - Vec3::splat(r));
        hi = hi.max(p.a.max(p.b) + Vec3::splat(r));
    }
    let f = |q: Vec3| sdf(&prims, q);
    // Vertex count grows with the inverse square of the cell size: one trial run sets it.
    let trial = 0.025f32;
    let (pos, _) = surface_nets(&f, lo - trial, hi + trial, trial);
    let cell = trial * (pos.len() as f32 / TARGET_VERTICES as f32).sqrt();
    let (positions, triangles) = surface_nets(&f, lo - 2.0 * cell, hi + 2.0 * cell, cell);
    let eps = cell * 0.25;
    let normals: Vec<Vec3> = positions
        .iter()
        .map(|&q| {
            let d = |o: Vec3| f(q + o) - f(q - o);
            Vec3::new(d(Vec3::X * eps), d(Vec3::Y * eps), d(Vec3::Z * eps)).normalize_or(Vec3::Y)
        })
        .collect();
    let skin = skin_weights(skeleton.len(), &prims, &positions, &triangles);
    let mesh = Mesh {
        groups: vec![Group {
            name: shape.id.clone(),
            triangles: 0..triangles.len(),
            material: 0,
        }],
        materials: vec![Material {
            name: shape.id.clone(),
            base_color: shape.colour,
            ..Default::default()
        }],
        positions,
        normals,
        uvs: Vec::new(),
        triangles,
    };
    let mut bind_skeleton = skeleton.clone();
    bind_skeleton.rest_local = bind;
    Ok(Character {
        mesh,
        rig: Some(SkeletalRig {
            skeleton: bind_skeleton,
            skin,
            clips: Vec::new(),
        }),
    })
}

/// Soft-min over the bones' distances (top 4), smoothed three times over the mesh's edges.
fn skin_weights(
    joint_count: usize,
    prims: &[Primitive],
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> SkinWeights {
    const SOFTNESS: f32 = 0.012;
    let n = positions.len();
    let mut dense = vec![0.0f32; n * joint_count];
    for (v, &q) in positions.iter().enumerate() {
        let mut best = vec![f32::INFINITY; joint_count];
        for p in prims {
            best[p.joint] = best[p.joint].min(p.distance(q));
        }
        let dmin = best.iter().copied().fold(f32::INFINITY, f32::min);
        let row = &mut dense[v * joint_count..(v + 1) * joint_count];
        for (w, d) in row.iter_mut().zip(&best) {
            *w = (-(d - dmin) / SOFTNESS).exp();
        }
        keep_top(row, 4);
    }
    smooth_over_mesh(&mut dense, joint_count, triangles, 3);
    let mut skin = SkinWeights::new();
    for v in 0..n {
        let row = &mut dense[v * joint_count..(v + 1) * joint_count];
        keep_top(row, 4);
        skin.push(
            row.iter()
                .enumerate()
                .filter(|(_, w)| **w > 0.0)
                .map(|(j, w)| (j as u32, *w)),
            prims[0].joint as u32,
        );
    }
    skin
}

/// `rounds` times, each row of `dense` (`n × width`) becomes half itself and half the mean of its mesh
/// neighbours' rows (vertices without neighbours keep theirs).
pub(crate) fn smooth_over_mesh(
    dense: &mut [f32],
    width: usize,
    triangles: &[[u32; 3]],
    rounds: usize,
) {
    let n = dense.len() / width.max(1);
    let mut neighbours = vec![Vec::new(); n];
    for t in triangles {
        for e in 0..3 {
            let (a, b) = (t[e] as usize, t[(e + 1) % 3] as usize);
            neighbours[a].push(b);
            neighbours[b].push(a);
        }
    }
    for _ in 0..rounds {
        let prev = dense.to_vec();
        for v in 0..n {
            if neighbours[v].is_empty() {
                continue;
            }
            let inv = 0.5 / neighbours[v].len() as f32;
            for j in 0..width {
                let mean: f32 = neighbours[v].iter().map(|&u| prev[u * width + j]).sum();
                dense[v * width + j] = 0.5 * prev[v * width + j] + inv * mean;
            }
        }
    }
}

/// Zeroes all but the `k` largest entries and renormalises to sum 1.
pub(crate) fn keep_top(row: &mut [f32], k: usize) {
    let mut order: Vec<usize> = (0..row.len()).collect();
    order.sort_by(|a, b| row[*b].total_cmp(&row[*a]));
    for &i in &order[k.min(row.len())..] {
        row[i] = 0.0;
    }
    let s: f32 = row.iter().sum();
    if s > 0.0 {
        row.iter_mut().for_each(|w| *w /= s);
    }
}

/// Skinning matrices that pose the body with a take's local pose, keeping the body's own bone lengths: the
/// take gives every joint's rotation and the roots' and hips' translations (the path), scaled by
/// `path_scale` (the body's leg length over the actor's, so that longer legs take longer strides).
pub fn retarget_pose(
    body: &Skeleton,
    take: &[Transform],
    hips: usize,
    path_scale: f32,
) -> Vec<Transform> {
    body.rest_local
        .iter()
        .zip(take)
        .enumerate()
        .map(|(j, (rest, t))| Transform {
            translation: if body.parents[j].is_none() || j == hips {
                t.translation * path_scale
            } else {
                rest.translation
            },
            rotation: t.rotation,
            scale: Vec3::ONE,
        })
        .collect()
}

/// A take's clip (or a window of it) on a template body: retargeted to the body's bone lengths, facing +Z
/// and starting above the origin.
pub fn retargeted_clip(body: &Skeleton, clip: &Clip) -> Result<Clip> {
    let j = Joints { skeleton: body };
    let (hips, l, r) = (j.get("Hips")?, j.get("UpperLeg_L")?, j.get("UpperLeg_R")?);
    if clip.frames.iter().any(|f| f.len() != body.len()) {
        return Err(Error::invalid(
            format!("clip '{}'", clip.name),
            format!(
                "expected {} joints per frame (the Bandai skeleton)",
                body.len()
            ),
        ));
    }
    // The legs' length from the hip joint to the ankle, in the body and in the take (its own offsets).
    let (shin, foot) = (j.get("LowerLeg_L")?, j.get("Foot_L")?);
    let leg =
        |pose: &[Transform]| pose[shin].translation.length() + pose[foot].translation.length();
    let path_scale = match clip.frames.first() {
        Some(f) if leg(f) > 1e-6 => leg(&body.rest_local) / leg(f),
        _ => 1.0,
    };
    let frames = clip
        .frames
        .iter()
        .map(|p| retarget_pose(body, p, hips, path_scale))
        .collect();
    let c = Clip {
        name: clip.name.clone(),
        fps: clip.fps,
        frames,
    };
    Ok(normalize_clip(body, &c, hips, l, r))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn surface_nets_close_a_sphere() {
        let f = |q: Vec3| q.length() - 1.0;
        let (p, t) = surface_nets(&f, Vec3::splat(-1.3), Vec3::splat(1.3), 0.1);
        assert!(p.len() > 500, "{} vertices", p.len());
        for q in &p {
            assert!(
                (q.length() - 1.0).abs() < 0.02,
                "vertex off the sphere: {q}"
            );
        }
        // Closed and outward: the signed volume is the sphere's.
        let vol: f32 = t
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| p[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum();
        let exact = 4.0 / 3.0 * std::f32::consts::PI;
        assert!(
            (vol - exact).abs() / exact < 0.03,
            "volume {vol} vs {exact}"
        );
        // Every edge is shared by exactly two triangles.
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &t {
            for e in 0..3 {
                let (a, b) = (t[e], t[(e + 1) % 3]);
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert!(edges.values().all(|&c| c == 2));
    }

    #[test]
    fn top_weights_sum_to_one() {
        let mut r = [0.1, 0.5, 0.05, 0.2, 0.3, 0.01];
        keep_top(&mut r, 4);
        assert_eq!(r.iter().filter(|w| **w > 0.0).count(), 4);
        assert!((r.iter().sum::<f32>() - 1.0).abs() < 1e-6);
        assert_eq!(r[2], 0.0);
    }
}
