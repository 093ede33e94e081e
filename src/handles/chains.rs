//! Chains for long parts: a neck, a tail or a tentacle that the network gave to one handle is split
//! along its length over handles that hold nothing, so it can bend along its length.
//!
//! The predictor learned humanoids: a sauropod's neck and head become one `head` handle, its tail one
//! free handle, and 13 of its 30 handles hold nothing. One handle per long part turns the whole part
//! about its base; the blend there tears, and the character's own clip refitted through the rig cannot
//! curl its tail. Here each handle whose vertices lie along a line much longer than thick (and than a
//! share of the character) gets a chain: its weight is shared out along its length between a few
//! segments (linear hats, so each vertex's weights still sum to what the handle had), the tip keeping
//! the handle's index, name and motion, the others taking unused handles. `motion::chains` spreads the
//! tip's turn over the chain in every frame.
//!
//! Limbs and torso of the humanoid slots are never split: an arm that one handle holds from shoulder to
//! hand is a rig error that a chain would turn into a hose, and a torso does not bend like a tail. Nor
//! is a part that does not hang off the body (both its ends near the rest of it).

use glam::{DMat3, DVec3, Vec3};
use std::borrow::Cow;

use crate::motion::{Chain, HandleRig};
use crate::rig::semantics::SLOT_NAMES;

/// Which handles get a chain, and how long its segments are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainOptions {
    /// The part's length (along its main axis, 2nd to 98th percentile of its vertices), as a share of
    /// the character's largest extent.
    pub min_length: f32,
    /// Length over thickness (twice the RMS distance of its vertices from the axis).
    pub min_elongation: f32,
    /// Each segment's length, as a share of the largest extent.
    pub segment: f32,
    /// Most segments per chain (the tip included).
    pub max_segments: usize,
}

impl Default for ChainOptions {
    fn default() -> Self {
        Self {
            min_length: 0.2,
            min_elongation: 3.0,
            segment: 0.08,
            max_segments: 5,
        }
    }
}

/// The humanoid limb slots (arms and legs): never split.
fn is_limb_slot(h: usize) -> bool {
    (5..=16).contains(&h)
}

/// The torso slots (hips, spine, chest): never split either — a body that bends along its length like
/// a tail is not what a torso does.
fn is_torso_slot(h: usize) -> bool {
    h <= 2
}

/// A part hangs off the body: its tip lies at least this many times farther from the rest of the body
/// than its base. A rod through the torso (a mech's spine column) lies across the body, both ends
/// near it, and is left alone.
const MIN_REACH: f32 = 2.0;

/// A handle holds nothing: no vertex follows it most, and its blended mass is below this share of
/// the vertices.
const UNUSED_MASS: f64 = 0.002;

/// `rig` with a chain for every long part (see the module). `rest`: the vertices the rig's rows
/// belong to. Rigs without long parts, or without unused handles, come back as they were.
pub fn split_long_parts(rest: &[Vec3], mut rig: HandleRig, options: ChainOptions) -> HandleRig {
    let k = rig.handle_count();
    let n = rig.vertex_count().min(rest.len());
    if k < 2 || n == 0 || options.max_segments < 2 {
        return rig;
    }
    let (lo, hi) = rest[..n]
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let extent = (hi - lo).max_element();
    if extent <= 0.0 {
        return rig;
    }
    let label: Vec<usize> = (0..n).map(|v| rig.dominant(v)).collect();
    let mut count = vec![0usize; k];
    let mut mass = vec![0.0f64; k];
    for v in 0..n {
        count[label[v]] += 1;
        for (h, &w) in rig.blend_row(v).iter().enumerate() {
            mass[h] += w as f64;
        }
    }
    // Free slots first; then canonical slots the character has no part for (a dinosaur's arms).
    let mut unused: Vec<usize> = (1..k)
        .filter(|&h| count[h] == 0 && mass[h] < UNUSED_MASS * n as f64)
        .collect();
    unused.sort_by_key(|&h| (h < SLOT_NAMES.len(), h));
    unused.reverse();
    // Longest parts first: they need the most segments.
    let mut parts: Vec<(usize, Part)> = (1..k)
        .filter(|&h| !is_limb_slot(h) && !is_torso_slot(h) && count[h] >= 8)
        .filter_map(|h| {
            let points: Vec<Vec3> = (0..n).filter(|&v| label[v] == h).map(|v| rest[v]).collect();
            let rest_of_body = body_centre(rest, &label, h);
            Part::along(&points, rest_of_body).map(|p| (h, p))
        })
        .filter(|(_, p)| {
            p.length >= options.min_length * extent
                && p.length >= options.min_elongation * p.thickness
                && p.reach >= MIN_REACH
        })
        .collect();
    parts.sort_by(|a, b| b.1.length.total_cmp(&a.1.length));
    for (tip, part) in parts {
        let wanted = ((part.length / (options.segment * extent)).round() as usize)
            .clamp(2, options.max_segments);
        let segments = wanted.min(unused.len() + 1);
        if segments < 2 {
            break;
        }
        // A part that hangs off another chain (a neck handle beside a head handle that holds the neck
        // already) would fight it for the same bend.
        let attached = strongest_neighbour(&rig, tip, &[tip]);
        if rig.chains.iter().any(|c| c.handles.contains(&attached)) {
            continue;
        }
        let mut handles: Vec<usize> = (0..segments - 1).filter_map(|_| unused.pop()).collect();
        handles.push(tip);
        split(rest, &mut rig, &part, &handles);
        let slot = rig.names[tip]
            .split_once('.')
            .map_or_else(|| rig.names[tip].clone(), |(_, s)| s.to_string());
        for (i, &h) in handles[..segments - 1].iter().enumerate() {
            rig.names[h] = format!("h{h:02}.{slot}_{}", i + 1);
        }
        let parent = strongest_neighbour(&rig, handles[0], &handles);
        rig.chains.push(Chain { parent, handles });
    }
    rig
}

/// The joints the sampler closes on `rig` over its rest vertices `rest` (network units): the rig as
/// the motion model knows it ([`folded`]), its limbs at the motion data's rest
/// ([`crate::motion::turned_rest`]: the sampler's rotations are made for that rest), closed as
/// `joints` say (its denoising steps by [`crate::motion::Articulation::step_closing`]).
pub fn network_closing(
    rest: &[Vec3],
    rig: &HandleRig,
    joints: &crate::motion::articulate::JointOptions,
) -> crate::motion::Articulation {
    let network = folded(rig);
    let rest = crate::motion::turned_rest(&network.rest_turns, &network, rest);
    crate::motion::Articulation::configured(&rest, &network, joints)
}

/// `rig` as the motion model knows it: each chain folded back into its tip (the chain's weights summed
/// into the tip's column, skin and blend; the tip kept its centre), each twin into the handle it
/// copies, no chains or twins. Sampling
/// closes the joints of this rig, so a chain changes how the mesh bends, not what the network makes;
/// measured on the eight chained characters of `docs/EVAL.md` (session 17), closing the chained rig at
/// every step instead changed the sampled motions and tore more.
pub fn folded(rig: &HandleRig) -> Cow<'_, HandleRig> {
    if rig.chains.is_empty() && rig.twins.is_empty() {
        // Most rigs: no copy of a large mesh's weights on every generation.
        return Cow::Borrowed(rig);
    }
    let k = rig.handle_count();
    let mut out = rig.clone();
    out.chains.clear();
    out.twins.clear();
    let fold = |weights: &mut [f32]| {
        for row in weights.chunks_exact_mut(k) {
            for chain in &rig.chains {
                let Some((&tip, segments)) = chain.handles.split_last() else {
                    continue;
                };
                for &h in segments.iter().filter(|&&h| h < k && tip < k) {
                    row[tip] += row[h];
                    row[h] = 0.0;
                }
            }
            // A twin into the handle it copies: a quadruped's legs of a side on one set of slots.
            for t in rig.twins.iter().filter(|t| t.handle < k && t.of < k) {
                row[t.of] += row[t.handle];
                row[t.handle] = 0.0;
            }
        }
    };
    fold(&mut out.weights);
    if let Some(blend) = out.blend.as_mut() {
        fold(blend);
    }
    Cow::Owned(out)
}

/// Mean rest position of the vertices that follow another handle most.
fn body_centre(rest: &[Vec3], label: &[usize], h: usize) -> Vec3 {
    let (sum, count) = label
        .iter()
        .zip(rest)
        .filter(|(l, _)| **l != h)
        .fold((DVec3::ZERO, 0usize), |(s, c), (_, p)| {
            (s + p.as_dvec3(), c + 1)
        });
    (sum / count.max(1) as f64).as_vec3()
}

/// A part's main axis, from its base (the end nearer the rest of the body) to its tip.
#[derive(Clone, Copy, Debug)]
struct Part {
    base: Vec3,
    /// Unit direction base → tip.
    axis: Vec3,
    length: f32,
    thickness: f32,
    /// How many times farther the tip lies from the rest of the body than the base.
    reach: f32,
}

impl Part {
    fn along(points: &[Vec3], body: Vec3) -> Option<Self> {
        if points.len() < 3 {
            return None;
        }
        let mean = points.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / points.len() as f64;
        let mut cov = DMat3::ZERO;
        for p in points {
            let d = p.as_dvec3() - mean;
            cov += DMat3::from_cols(d * d.x, d * d.y, d * d.z);
        }
        // Power iteration from the widest coordinate axis: the covariance is 3 × 3 and symmetric.
        let diag = DVec3::new(cov.x_axis.x, cov.y_axis.y, cov.z_axis.z);
        let mut axis = DVec3::ZERO;
        axis[(0..3)
            .max_by(|&a, &b| diag[a].total_cmp(&diag[b]))
            .unwrap_or(0)] = 1.0;
        for _ in 0..64 {
            let next = cov * axis;
            if next.length() < 1e-18 {
                return None;
            }
            axis = next.normalize();
        }
        let mut t: Vec<f64> = points
            .iter()
            .map(|p| (p.as_dvec3() - mean).dot(axis))
            .collect();
        t.sort_by(f64::total_cmp);
        let at = |q: f64| t[((t.len() - 1) as f64 * q).round() as usize];
        let (t_lo, t_hi) = (at(0.02), at(0.98));
        let radial = points
            .iter()
            .map(|p| {
                let d = p.as_dvec3() - mean;
                (d - axis * d.dot(axis)).length_squared()
            })
            .sum::<f64>()
            / points.len() as f64;
        let (lo_end, hi_end) = (mean + axis * t_lo, mean + axis * t_hi);
        let body = body.as_dvec3();
        let (near, far) = (lo_end.distance(body), hi_end.distance(body));
        let (base, axis) = if near <= far {
            (lo_end, axis)
        } else {
            (hi_end, -axis)
        };
        let reach = (near.max(far) / near.min(far).max(1e-12)) as f32;
        Some(Self {
            base: base.as_vec3(),
            axis: axis.as_vec3(),
            length: (t_hi - t_lo) as f32,
            thickness: (2.0 * radial.sqrt()) as f32,
            reach,
        })
    }

    /// Where `p` lies along the part, 0 at the base, 1 at the tip (clamped).
    fn position(&self, p: Vec3) -> f32 {
        ((p - self.base).dot(self.axis) / self.length.max(1e-9)).clamp(0.0, 1.0)
    }
}

/// Shares the tip handle's weight (skin and blend) out along `part` between `handles` (base to tip),
/// after clearing what the unused ones held; the segments' centres are their new centroids.
fn split(rest: &[Vec3], rig: &mut HandleRig, part: &Part, handles: &[usize]) {
    let k = rig.handle_count();
    let tip = handles[handles.len() - 1];
    let segments = handles.len();
    let share = |weights: &mut [f32]| {
        for (v, row) in weights.chunks_exact_mut(k).enumerate().take(rest.len()) {
            for &h in &handles[..segments - 1] {
                row[h] = 0.0;
            }
            let w = row[tip];
            // Linear hats centred on each segment's middle: a partition of unity along the part.
            let u = part.position(rest[v]) * segments as f32 - 0.5;
            let i = u.floor().clamp(0.0, (segments - 1) as f32) as usize;
            let a = if i + 1 < segments {
                (u - i as f32).clamp(0.0, 1.0)
            } else {
                0.0
            };
            row[tip] = 0.0;
            row[handles[i]] += w * (1.0 - a);
            if i + 1 < segments {
                row[handles[i + 1]] += w * a;
            }
            let s: f32 = row.iter().sum();
            if s > 0.0 {
                row.iter_mut().for_each(|x| *x /= s);
            }
        }
    };
    share(&mut rig.weights);
    if let Some(blend) = rig.blend.as_mut() {
        share(blend);
    }
    // New centres for the segments only: the tip keeps the centre the network's motion was made
    // about, so that the rig folded back is the one sampling knows (`folded`).
    let source = rig.blend.as_deref().unwrap_or(&rig.weights);
    let centres = HandleRig::centroids(rest, source, k);
    for &h in &handles[..segments - 1] {
        rig.handles[h] = centres[h];
    }
}

/// The handle outside `chain` that shares most weight with `h` in the blend, a body handle before a
/// limb's (a tail that touches the thigh hangs from the hips, not from the swinging leg); handle 0 if
/// none.
fn strongest_neighbour(rig: &HandleRig, h: usize, chain: &[usize]) -> usize {
    let k = rig.handle_count();
    let mut shared = vec![0.0f64; k];
    for v in 0..rig.vertex_count() {
        let row = rig.blend_row(v);
        for (o, &w) in row.iter().enumerate() {
            shared[o] += (row[h] * w) as f64;
        }
    }
    let best = |limbs: bool| {
        (0..k)
            .filter(|&o| !chain.contains(&o) && is_limb_slot(o) == limbs && shared[o] > 0.0)
            .max_by(|&a, &b| shared[a].total_cmp(&shared[b]))
    };
    best(false).or_else(|| best(true)).unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A box body (x in −1..1) with a thin tail along +x from 1 to 5, handle 0 the body, handle 3 (the
    /// neck slot, one that may be split) the tail, blended over x in 0.8..1.2; handles 1, 2, 4 and 5
    /// hold nothing.
    fn tailed() -> (Vec<Vec3>, HandleRig) {
        let mut rest = Vec::new();
        for i in 0..=20 {
            for j in 0..=4 {
                for l in 0..=4 {
                    rest.push(Vec3::new(
                        -1.0 + 0.1 * i as f32,
                        -0.5 + 0.25 * j as f32,
                        -0.5 + 0.25 * l as f32,
                    ));
                }
            }
        }
        for i in 1..=40 {
            for (y, z) in [(0.1, 0.0), (-0.1, 0.0), (0.0, 0.1), (0.0, -0.1)] {
                rest.push(Vec3::new(1.0 + 0.1 * i as f32, y, z));
            }
        }
        let k = 6;
        let mut weights = vec![0.0f32; rest.len() * k];
        for (v, p) in rest.iter().enumerate() {
            let tail = ((p.x - 0.8) / 0.4).clamp(0.0, 1.0);
            weights[v * k] = 1.0 - tail;
            weights[v * k + 3] = tail;
        }
        let rig = HandleRig::skinned(
            (0..k).map(|h| format!("h{h:02}")).collect(),
            HandleRig::centroids(&rest, &weights, k),
            weights,
        );
        (rest, rig)
    }

    #[test]
    fn a_long_tail_becomes_a_chain_over_unused_handles() {
        let (rest, rig) = tailed();
        let split = split_long_parts(&rest, rig.clone(), ChainOptions::default());
        // Length 4 of extent 6: 4 / (0.08 × 6) ≈ 8 segments, held to 5 — and 4 unused handles are there,
        // taken lowest first.
        assert_eq!(
            split.chains,
            vec![Chain {
                parent: 0,
                handles: vec![1, 2, 4, 5, 3]
            }]
        );
        assert_eq!(split.names[3], "h03", "the tip keeps its name");
        assert_eq!(split.names[1], "h01.h03_1");
        // Rows still sum to one; the body's weight is untouched; along the tail the segments take over
        // from base to tip.
        for v in 0..rest.len() {
            let row = split.row(v);
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            assert!((row[0] - rig.row(v)[0]).abs() < 1e-6);
        }
        let near_base = rest.iter().position(|p| p.x > 1.3).expect("tail vertex");
        let near_tip = rest.iter().rposition(|p| p.x > 4.8).expect("tail vertex");
        assert!(
            split.row(near_base)[1] > 0.5,
            "the first segment holds the tail's base"
        );
        assert!(
            split.row(near_tip)[3] > 0.99,
            "the tip handle holds the tip"
        );
        let x: Vec<f32> = [1, 2, 4, 5].iter().map(|&h| split.handles[h].x).collect();
        assert!(
            x.windows(2).all(|w| w[0] < w[1]),
            "segments base to tip: {x:?}"
        );
        assert_eq!(split.handles[3], rig.handles[3], "the tip keeps its centre");
        // Too few unused handles for a chain, or a part too short: unchanged.
        let short = ChainOptions {
            min_length: 0.9,
            ..Default::default()
        };
        assert_eq!(split_long_parts(&rest, rig.clone(), short), rig);
        // Folded back, the chain is the one tail handle again, weights as before.
        let back = folded(&split);
        assert!(back.chains.is_empty());
        for (a, b) in back.weights.iter().zip(&rig.weights) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn limb_slots_and_thick_parts_are_left_alone() {
        let (rest, rig) = tailed();
        // The same tail held by slot 6 (forearm.L), handles 1–5 and 7 unused: a hose is worse than a
        // stiff arm.
        let k = rig.handle_count();
        let weights: Vec<f32> = rig
            .weights
            .chunks(k)
            .flat_map(|r| {
                let mut o = vec![0.0; 8];
                o[0] = r[0];
                o[6] = r[3];
                o
            })
            .collect();
        let arm = HandleRig::skinned(
            (0..8).map(|h| format!("h{h:02}")).collect(),
            HandleRig::centroids(&rest, &weights, 8),
            weights,
        );
        assert!(is_limb_slot(6));
        assert_eq!(
            split_long_parts(&rest, arm.clone(), ChainOptions::default()),
            arm
        );
        // A part not thin enough for the asked elongation.
        let thick = ChainOptions {
            min_elongation: 1e6,
            ..Default::default()
        };
        assert_eq!(split_long_parts(&rest, rig.clone(), thick), rig);
    }
}
