//! A humanoid's arms and legs found along the surface, and the network's limb slots laid along them.
//!
//! The network reads where a vertex sits in the normalised box, so a body of other proportions has its
//! parts where the training bodies had others: the Knight's hanging hands sit where thighs were and come
//! out thigh, its arms torso (arm slots 0.01 in every run of sessions 22–23, `docs/EVAL.md`). Along the
//! surface a body's branches do not depend on proportions or pose. Sweeping the distance from the body's
//! middle from the far ends inwards (the merge tree of that distance), each limb is a branch that grows
//! from its tip until it meets another. An upright body with two long branches ending on the ground and
//! a pair on either side above them is built like a humanoid. Along each of those four limbs, the share
//! of the way from where the branch meets the body to its tip says upper arm, forearm or hand (thigh,
//! shin or foot), and the weights the network gave the limbs' slots there go to that slot; past the
//! limb's root the torso's slots go too. An arm that rests otherwise than the motion data's bodies'
//! (hanging, or held out in a T-pose) gets the turn to their rest ([`LimbReport::arm_turns`], carried
//! by the rig as `HandleRig::rest_turns`). A body on four legs gets its legs laid instead
//! ([`super::four_legs`]); anything else (a body on two that is no humanoid, a skirt to the ground, one
//! arm) is left as the network made it.

use glam::Vec3;

use super::graph::MeshGraph;
use super::intrinsic::INTRINSIC_FEATURES;

/// A branch shorter than this (heights, from its tip to where it meets another) is a bump on the one it
/// meets: a finger, a nose, a boot's heel.
const MIN_BRANCH: f32 = 0.06;
/// A limb is at least this long (heights).
pub(super) const MIN_LIMB: f32 = 0.1;
/// And holds at least this share of the body's vertices: on a body of separate pieces joined across
/// their gaps, a plate or a gun barrel makes a branch as long as a limb (the cyberpunk Character's
/// "legs": 12 of its 3,932 graph vertices each, mech Mike's 14 of 3,158); a humanoid's leg under a
/// long coat holds 0.9 % (procedural humanoid 1,000,008's), its arms 3–10 %.
pub(super) const MIN_LIMB_SHARE: f32 = 0.005;
/// A body deeper (front to back) than this many heights lies along its length: a dinosaur's or a
/// quadruped's, whatever pairs of branches it has.
pub(super) const MOST_DEPTH: f32 = 1.0;
/// A foot's tip is this close to the lowest vertex (heights).
pub(super) const FOOT_HEIGHT: f32 = 0.1;
/// Two limbs are a pair when they meet the body this close to the same distance from its middle
/// (heights); a sword in one hand makes that arm's branch longer, not its root further.
const ROOT_MATCH: f32 = 0.08;
/// Or when one's tip mirrored through the middle between the feet is this close to the other's.
const MIRROR: f32 = 0.2;
/// The torso's slots give way to the limb's from this share of the way along it to this one: the root
/// of a branch lies on the body (a shoulder's top, a buttock), its tip well past the joint.
const TRUNK_GIVES: [f32; 2] = [0.05, 0.2];
/// Half the width of the blend between two slots of a limb (share of its length).
const BLEND: f32 = 0.04;

/// One of the four limbs whose slots are laid along a branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Limb {
    ArmL,
    ArmR,
    LegL,
    LegR,
}

impl Limb {
    /// The limb's three canonical slots (`semantics::SLOT_NAMES`), root to tip.
    pub fn slots(self) -> [usize; 3] {
        match self {
            Limb::ArmL => [5, 6, 7],
            Limb::ArmR => [8, 9, 10],
            Limb::LegL => [11, 12, 13],
            Limb::LegR => [14, 15, 16],
        }
    }

    /// Whether what the network gave the limb's own slots stays as it split it. On the 23 humanoids of
    /// the validation set (`docs/EVAL.md`, session 24) the network splits a leg it found better than
    /// the shares of the way do (shins 0.91 against 0.83 of their parts), an arm worse (hands 0.49
    /// against 0.80): its arm slots sit where its training bodies had arms.
    fn keeps_own(self) -> bool {
        matches!(self, Limb::LegL | Limb::LegR)
    }

    /// Where the elbow and wrist (knee and ankle) fall, as shares of the way from the branch's root
    /// to its tip: where the ground-truth parts of the training humanoids cross over along the limbs
    /// this module finds (`tapmo train handles --limb-profile --procedural 60 --template-bodies 16`:
    /// limbs found on 57 of its 68 humanoids). An arm's branch starts inside the chest and ends at the
    /// fingertips, so the elbow comes early.
    pub(super) fn joints(self) -> [f32; 2] {
        match self {
            Limb::ArmL | Limb::ArmR => [0.24, 0.67],
            Limb::LegL | Limb::LegR => [0.23, 0.77],
        }
    }
}

/// The first and last slot a limb takes weight from: the four limbs' (upper arm L … foot R).
pub(super) const LIMB_SLOTS: std::ops::RangeInclusive<usize> = 5..=16;
/// The torso's slots (hips, spine, chest, neck, head).
const TRUNK_SLOTS: std::ops::RangeInclusive<usize> = 0..=4;

/// A branch of the distance from the middle: the vertices from its tip to where it met another branch.
#[derive(Clone, Debug)]
pub struct Branch {
    pub tip: u32,
    /// Distance from the middle at the tip and where the branch met another (heights).
    pub tip_distance: f32,
    pub root_distance: f32,
    /// The length the limb's slots are laid over: the shorter of a pair's, so a prop that makes one
    /// branch longer (a sword in a hand) is laid as the end of that limb.
    pub span: f32,
    pub vertices: Vec<u32>,
}

impl Branch {
    pub fn length(&self) -> f32 {
        self.tip_distance - self.root_distance
    }

    /// The height (normalised) of the ring where the branch meets the body: its vertices within 0.02
    /// heights of its root, by `distance` from the middle.
    pub fn root_height(&self, graph: &MeshGraph, distance: &[f32]) -> f32 {
        let ring: Vec<f32> = self
            .vertices
            .iter()
            .filter(|&&v| distance[v as usize] <= self.root_distance + 0.02)
            .map(|&v| graph.positions[v as usize].y)
            .collect();
        ring.iter().sum::<f32>() / ring.len().max(1) as f32
    }

    /// Which way the limb points at rest (unit, normalised space): from the ring where it meets the
    /// body to the ring at its wrist (ankle), by `distance` from the middle.
    pub fn direction(&self, limb: Limb, graph: &MeshGraph, distance: &[f32]) -> Vec3 {
        let wrist = limb.joints()[1];
        let ring = |lo, hi| self.ring(graph, distance, lo, hi);
        match (ring(0.0, 0.1), ring(wrist - 0.05, wrist + 0.05)) {
            (Some(root), Some(end)) => (end - root).normalize_or(Vec3::NEG_Y),
            _ => Vec3::NEG_Y,
        }
    }

    /// The centroid of the branch's vertices from `lo` to `hi` of the way along it.
    fn ring(&self, graph: &MeshGraph, distance: &[f32], lo: f32, hi: f32) -> Option<Vec3> {
        let (mut sum, mut n) = (Vec3::ZERO, 0);
        for &v in &self.vertices {
            if (lo..=hi).contains(&self.along(distance[v as usize])) {
                sum += graph.positions[v as usize];
                n += 1;
            }
        }
        (n > 0).then(|| sum / n as f32)
    }

    /// The share of the way from the branch's root to its tip at distance `d` from the middle.
    fn along(&self, d: f32) -> f32 {
        ((d - self.root_distance) / self.span.max(1e-6)).clamp(0.0, 1.0)
    }
}

/// What [`lay_limbs`] found and moved.
#[derive(Clone, Debug, Default)]
pub struct LimbReport {
    /// The four limbs with their branches; empty when the body is not built like a humanoid.
    pub limbs: Vec<(Limb, Branch)>,
    /// Share of the graph's weight that went to another slot.
    pub moved: f32,
    /// Why no limbs were laid, when none were.
    pub not_laid: Option<String>,
    /// Each arm's turn from its rest to the motion data's ([`ARM_REST`]) and the point it turns about
    /// (where the arm meets the body), normalised space.
    pub arm_turns: Vec<(Limb, glam::Mat3, Vec3)>,
    /// The limbs are the legs of a body on four ([`super::four_legs`]): its front legs on the arm
    /// slots.
    pub four_legs: bool,
    /// The share of the graph's vertices with a mirror image across the body's middle (0: no plane
    /// found); at [`super::mirror::SYMMETRIC`] and above their canonical slots were made the same on
    /// both sides ([`super::mirror`]).
    pub mirrored: f32,
    /// Per graph vertex, how far it lies inside a laid limb: 0 on the torso (and everywhere when none
    /// was laid), rising to 1 where the torso's slots have given way to the limb's
    /// ([`TRUNK_GIVES`]). The skin smooths a limb over its own, shorter radius there
    /// (`SkinOptions::limb_smoothing`), so its joints stay where they were laid.
    pub inside: Vec<f32>,
    /// How many of a rigged character's joints said which vertices are which limb
    /// ([`super::joint_parts`]); 0 when the limbs were found along the surface.
    pub from_joints: usize,
    /// Why a rigged character's skeleton gave no parts, when it was asked to.
    pub joints_not_named: Option<String>,
    /// On a rigged character whose surface shows limbs, the least share over its four limbs of the
    /// vertices its joints name for a limb that the surface's limb holds ([`super::joint_parts::covered`]);
    /// below [`super::joint_parts::SURFACE_COVERS`] the joints' limbs were laid instead.
    pub joints_covered: Option<f32>,
}

/// Which way the motion data's bodies' arms point at rest (left, right; normalised space, measured as
/// [`Branch::direction`] does): the template bodies hold them 45° down from the shoulder to the hand
/// (`data::body::bind_pose`); measured over 16 of them by `tapmo train handles --limb-profile
/// --template-bodies 16`, mirrored and averaged.
pub const ARM_REST: [Vec3; 2] = [
    Vec3::new(0.647, -0.753, 0.118),
    Vec3::new(-0.647, -0.753, 0.118),
];

/// Arms within this angle of the data's rest (radians) are not turned.
pub(super) const TURN_BELOW: f32 = 0.09;

const TRUNK: u32 = u32::MAX;

/// The branches of `distance` over a graph whose vertex `v` is linked to `adjacent(v)`: sweeping the
/// vertices from the farthest, each far end starts a branch, a vertex joining one branch belongs to it,
/// and two branches that have grown [`MIN_BRANCH`] both end where they meet (what joins them from then
/// on is the torso); a shorter one is part of the one it meets. Branches in the order their tips were
/// reached.
pub fn branches<'a>(distance: &[f32], adjacent: impl Fn(usize) -> &'a [u32]) -> Vec<Branch> {
    branches_past(distance, adjacent, MIN_BRANCH)
}

/// [`branches`], a branch shorter than `min_branch` (heights) a bump on the one it meets.
pub fn branches_past<'a>(
    distance: &[f32],
    adjacent: impl Fn(usize) -> &'a [u32],
    min_branch: f32,
) -> Vec<Branch> {
    struct Record {
        tip: u32,
        tip_distance: f32,
        root_distance: Option<f32>,
        /// Where a short branch's vertices went: the label of the branch it met.
        absorbed: Option<u32>,
    }
    /// A connected set of swept vertices: its farthest vertex's distance, and what vertices joining it
    /// become (a branch's label, or `TRUNK` once two grown branches met in it).
    struct Set {
        peak: f32,
        label: u32,
    }
    fn find(parent: &mut [u32], mut v: u32) -> u32 {
        while parent[v as usize] != v {
            let up = parent[parent[v as usize] as usize];
            parent[v as usize] = up;
            v = up;
        }
        v
    }
    let n = distance.len();
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by(|&a, &b| {
        distance[b as usize]
            .total_cmp(&distance[a as usize])
            .then(a.cmp(&b))
    });
    let mut parent: Vec<u32> = (0..n as u32).collect();
    let mut swept = vec![false; n];
    let mut set_of_root: Vec<Option<Set>> = (0..n).map(|_| None).collect();
    let mut label = vec![TRUNK; n];
    let mut records: Vec<Record> = Vec::new();
    let mut roots: Vec<u32> = Vec::new();
    for &v in &order {
        let level = distance[v as usize];
        roots.clear();
        for &u in adjacent(v as usize) {
            if swept[u as usize] {
                roots.push(find(&mut parent, u));
            }
        }
        roots.sort_unstable();
        roots.dedup();
        swept[v as usize] = true;
        let Some(&elder) = roots.iter().max_by(|&&a, &&b| {
            let (pa, pb) = (&set_of_root[a as usize], &set_of_root[b as usize]);
            let peak = |s: &Option<Set>| s.as_ref().map_or(f32::MIN, |s| s.peak);
            peak(pa).total_cmp(&peak(pb)).then(b.cmp(&a))
        }) else {
            records.push(Record {
                tip: v,
                tip_distance: level,
                root_distance: None,
                absorbed: None,
            });
            let id = records.len() as u32 - 1;
            set_of_root[v as usize] = Some(Set {
                peak: level,
                label: id,
            });
            label[v as usize] = id;
            continue;
        };
        let elder_label = set_of_root[elder as usize]
            .as_ref()
            .map_or(TRUNK, |s| s.label);
        let peak = roots
            .iter()
            .filter_map(|&r| set_of_root[r as usize].as_ref().map(|s| s.peak))
            .fold(level, f32::max);
        let grown = |s: &Set| s.label == TRUNK || s.peak - level >= min_branch;
        let meets_grown = roots
            .iter()
            .any(|&r| r != elder && set_of_root[r as usize].as_ref().is_some_and(grown));
        // Two grown branches meet here: both end, and what joins them from now on is the torso.
        let into = if meets_grown || elder_label == TRUNK {
            TRUNK
        } else {
            elder_label
        };
        for &r in &roots {
            // Every set met joins the elder's, the torso's too.
            parent[r as usize] = elder;
            let Some(set) = set_of_root[r as usize].take() else {
                continue;
            };
            if set.label == TRUNK {
                continue;
            }
            let record = &mut records[set.label as usize];
            if r == elder || grown(&set) {
                if into == TRUNK {
                    record.root_distance = Some(level);
                }
            } else {
                record.absorbed = Some(into);
            }
        }
        parent[v as usize] = elder;
        set_of_root[elder as usize] = Some(Set { peak, label: into });
        label[v as usize] = into;
    }
    // A short branch's vertices go where it went (its label can itself have gone on).
    let resolve = |mut l: u32| {
        while l != TRUNK {
            match records[l as usize].absorbed {
                Some(next) => l = next,
                None => break,
            }
        }
        l
    };
    let mut vertices: Vec<Vec<u32>> = vec![Vec::new(); records.len()];
    for v in 0..n {
        let l = resolve(label[v]);
        if l != TRUNK {
            vertices[l as usize].push(v as u32);
        }
    }
    records
        .iter()
        .zip(vertices)
        .filter_map(|(r, vertices)| {
            let root = r.root_distance?;
            (r.absorbed.is_none() && r.tip_distance - root >= min_branch).then_some(Branch {
                tip: r.tip,
                tip_distance: r.tip_distance,
                root_distance: root,
                span: r.tip_distance - root,
                vertices,
            })
        })
        .collect()
}

/// Distance along the surface (heights) from the body's middle: the vertex of least average distance
/// among those on the plane halfway across the body (the median x), so that both arms (legs) start
/// as far from it; a middle off to one side would start one arm inside the chest.
pub fn distance_from_middle(graph: &MeshGraph) -> Vec<f32> {
    let n = graph.vertex_count();
    if n == 0 {
        return Vec::new();
    }
    let p = &graph.positions;
    let own = graph.intrinsic();
    let average = |v: usize| own[v * INTRINSIC_FEATURES + 1];
    let mut xs: Vec<f32> = p.iter().map(|q| q.x).collect();
    xs.sort_by(f32::total_cmp);
    let halfway = xs.get(n / 2).copied().unwrap_or(0.0);
    let least = |on_plane: bool| {
        (0..n)
            .filter(|&v| !on_plane || (p[v].x - halfway).abs() <= MIDDLE_PLANE)
            .min_by(|&a, &b| average(a).total_cmp(&average(b)))
    };
    let middle = least(true).or_else(|| least(false)).unwrap_or(0);
    graph.surface().distances_from(&[middle as u32])
}

/// How far from the plane halfway across the body the middle may lie (heights).
const MIDDLE_PLANE: f32 = 0.02;

/// The four limbs of a body built like a humanoid (see the module's note), or why it is not.
pub fn humanoid_limbs(graph: &MeshGraph) -> Result<Vec<(Limb, Branch)>, String> {
    limbs_of(graph, &distance_from_middle(graph))
}

fn limbs_of(graph: &MeshGraph, distance: &[f32]) -> Result<Vec<(Limb, Branch)>, String> {
    if graph.vertex_count() == 0 {
        return Err("no vertices".into());
    }
    let p = &graph.positions;
    let lowest = p.iter().map(|q| q.y).fold(f32::INFINITY, f32::min);
    let long = depth(graph);
    if long > MOST_DEPTH {
        return Err(format!("{long:.1} heights long front to back: not upright"));
    }
    let surface = graph.surface();
    let all = branches(distance, |v| surface.adjacent(v));
    let tip = |b: &Branch| p[b.tip as usize];
    let (feet, rest): (Vec<Branch>, Vec<Branch>) = all
        .into_iter()
        .filter(|b| b.length() >= MIN_LIMB)
        .partition(|b| tip(b).y <= lowest + FOOT_HEIGHT);
    // The legs: the two longest limbs ending on the ground; a skirt's or coat's hem may end there too,
    // shorter. A third limb on the ground nearly as long as the shorter leg makes a body of four legs
    // (or six).
    let lengths = || {
        feet.iter()
            .map(|b| format!("{:.2}", b.length()))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let mut by_length: Vec<&Branch> = feet.iter().collect();
    by_length.sort_by(|x, y| y.length().total_cmp(&x.length()));
    let [a, b, others @ ..] = by_length.as_slice() else {
        return Err(format!(
            "{} limbs end on the ground ({} h long), not two",
            feet.len(),
            lengths()
        ));
    };
    if others
        .first()
        .is_some_and(|c| c.length() >= 0.7 * b.length())
    {
        return Err(format!(
            "{} limbs end on the ground ({} h long): more than two legs",
            feet.len(),
            lengths()
        ));
    }
    let (a, b) = if tip(a).x >= tip(b).x {
        (*a, *b)
    } else {
        (*b, *a)
    };
    // Left is +x (the slots' convention, the body facing +Z); the arms are off the middle between the
    // feet.
    let middle = 0.5 * (tip(a).x + tip(b).x);
    let mirrored = |q: Vec3| Vec3::new(2.0 * middle - q.x, q.y, q.z);
    // A stance may put one foot forward: the legs only need a side each.
    let (leg_l, leg_r) = (a, b);
    // The arms: a pair off the middle, one on either side, whose tips are mirror images or that meet the
    // body at the same distance from its middle; of several, the closest to both.
    let mut best: Option<(f32, usize, usize)> = None;
    for (i, l) in rest.iter().enumerate() {
        for (j, r) in rest.iter().enumerate() {
            let (tl, tr) = (tip(l), tip(r));
            if tl.x - middle < 0.5 * MIN_LIMB || middle - tr.x < 0.5 * MIN_LIMB {
                continue;
            }
            let roots = (l.root_distance - r.root_distance).abs();
            let tips = (mirrored(tl) - tr).length();
            let score = roots / ROOT_MATCH + tips / MIRROR;
            if (roots <= ROOT_MATCH || tips <= MIRROR) && best.is_none_or(|(g, _, _)| score < g) {
                best = Some((score, i, j));
            }
        }
    }
    let Some((_, i, j)) = best else {
        return Err(format!(
            "two legs, and no pair of arms among the {} limbs above them",
            rest.len()
        ));
    };
    let (arm_l, arm_r) = paired(&rest[i], &rest[j]);
    let (leg_l, leg_r) = paired(leg_l, leg_r);
    let found = [
        (Limb::ArmL, arm_l),
        (Limb::ArmR, arm_r),
        (Limb::LegL, leg_l),
        (Limb::LegR, leg_r),
    ];
    if let Some(why) = pieces_not_limbs(&found, graph.vertex_count()) {
        return Err(why);
    }
    Ok(found.to_vec())
}

/// A pair of limbs laid over the shorter one's length: a sword in one hand is that arm's end.
pub(super) fn paired(a: &Branch, b: &Branch) -> (Branch, Branch) {
    let span = a.length().min(b.length());
    let with_span = |x: &Branch| Branch { span, ..x.clone() };
    (with_span(a), with_span(b))
}

/// Why limbs found on a graph of `vertex_count` vertices are not limbs, if any holds less than
/// [`MIN_LIMB_SHARE`] of them.
fn pieces_not_limbs(limbs: &[(Limb, Branch)], vertex_count: usize) -> Option<String> {
    let least = MIN_LIMB_SHARE * vertex_count as f32;
    let small: Vec<String> = (limbs.iter())
        .filter(|(_, b)| (b.vertices.len() as f32) < least)
        .map(|(limb, b)| format!("{limb:?} {} vertices", b.vertices.len()))
        .collect();
    (!small.is_empty()).then(|| {
        format!(
            "the limbs found are pieces, not limbs: {} of {vertex_count} (a limb holds ≥ {:.1} %)",
            small.join(", "),
            100.0 * MIN_LIMB_SHARE
        )
    })
}

fn smoothstep(lo: f32, hi: f32, x: f32) -> f32 {
    let t = ((x - lo) / (hi - lo)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// Lays the limbs' slots along a humanoid's limbs in the network's graph weights `weights` (`V × k`,
/// rows kept summing to what they summed to); a body not built like one, or a network of fewer than the
/// canonical slots, is left as it was. Then, on a body that is its own mirror image, left and right are
/// made one ([`super::mirror`]).
pub fn lay_limbs(graph: &MeshGraph, weights: &mut [f32], k: usize) -> LimbReport {
    let distance = distance_from_middle(graph);
    lay_limbs_found(graph, weights, k, &distance, false, |distance| {
        match limbs_of(graph, distance) {
            Ok(limbs) => Ok((limbs, false)),
            // A body on four legs gets its legs laid.
            Err(why) => match super::four_legs::legs(graph, distance) {
                Ok(legs) => Ok((legs, true)),
                Err(legs_why) if depth(graph) > MOST_DEPTH => {
                    Err(format!("{why}; nor four legs: {legs_why}"))
                }
                Err(_) => Err(why),
            },
        }
    })
}

/// [`lay_limbs`] with the limbs `find` finds, their branches measured by `distance` (per graph
/// vertex, heights; the distance from the body's middle for limbs found along the surface): `(limbs,
/// whether they are four legs)`, or why there are none. `whole`: a humanoid's limbs take all the free
/// handles' weight on them too (limbs a skeleton names: a sword the network gave a free handle is
/// the hand's), not only the limb and torso slots'.
pub(super) fn lay_limbs_found(
    graph: &MeshGraph,
    weights: &mut [f32],
    k: usize,
    distance: &[f32],
    whole: bool,
    find: impl FnOnce(&[f32]) -> Result<(Vec<(Limb, Branch)>, bool), String>,
) -> LimbReport {
    let mut report = lay(graph, weights, k, distance, whole, find);
    // Made one across the middle between the feet, or where none were found, across the plane that
    // gives the most vertices an image: a sword in one hand moves the box's middle, not the body's.
    let laid = !report.limbs.is_empty();
    let images = if laid {
        let feet: Vec<f32> = (report.limbs.iter())
            .filter(|(l, _)| report.four_legs || matches!(l, Limb::LegL | Limb::LegR))
            .map(|(_, b)| graph.positions[b.tip as usize].x)
            .collect();
        let middle = feet.iter().sum::<f32>() / feet.len().max(1) as f32;
        Some(super::mirror::images(&graph.positions, middle))
    } else {
        super::mirror::plane(&graph.positions).map(|(_, images)| images)
    };
    if let Some(images) = images {
        let (share, moved) = super::mirror::symmetrize(weights, k, &images);
        report.mirrored = share;
        if laid {
            let total: f64 = weights.iter().map(|&w| w as f64).sum();
            report.moved += (moved / total.max(1e-9)) as f32;
        }
    }
    report
}

fn lay(
    graph: &MeshGraph,
    weights: &mut [f32],
    k: usize,
    distance: &[f32],
    whole: bool,
    find: impl FnOnce(&[f32]) -> Result<(Vec<(Limb, Branch)>, bool), String>,
) -> LimbReport {
    let not_laid = |why: String| LimbReport {
        not_laid: Some(why),
        ..Default::default()
    };
    if k <= *LIMB_SLOTS.end() {
        return not_laid(format!(
            "a network of {k} handles, not the {} canonical slots and more",
            *LIMB_SLOTS.end() + 1
        ));
    }
    if weights.len() != graph.vertex_count() * k {
        return not_laid(format!(
            "{} weights for {} vertices of {k} handles",
            weights.len(),
            graph.vertex_count()
        ));
    }
    if distance.len() != graph.vertex_count() {
        return not_laid(format!(
            "{} distances for {} vertices",
            distance.len(),
            graph.vertex_count()
        ));
    }
    let (limbs, four_legs) = match find(distance) {
        Ok(found) => found,
        Err(why) => return not_laid(why),
    };
    let mut moved = 0.0f64;
    if four_legs {
        moved += slots_off_the_legs(graph, weights, k, distance, &limbs);
    }
    let mut inside = vec![0.0f32; graph.vertex_count()];
    for (limb, branch) in &limbs {
        let slots = limb.slots();
        let [elbow, wrist] = if four_legs {
            super::four_legs::JOINTS
        } else {
            limb.joints()
        };
        for &v in &branch.vertices {
            let v = v as usize;
            let t = branch.along(distance[v]);
            let gives = smoothstep(TRUNK_GIVES[0], TRUNK_GIVES[1], t);
            inside[v] = inside[v].max(gives);
            let row = &mut weights[v * k..(v + 1) * k];
            let before = row.to_vec();
            let own: [f32; 3] = if limb.keeps_own() && !four_legs {
                slots.map(|s| row[s])
            } else {
                [0.0; 3]
            };
            let mut mass: f32;
            if four_legs {
                // The network spreads a quadruped's legs over any handles: the leg takes them all.
                mass = gives * row.iter().sum::<f32>();
                row.iter_mut().for_each(|w| *w *= 1.0 - gives);
            } else {
                mass = row[LIMB_SLOTS].iter().sum::<f32>() - own.iter().sum::<f32>();
                for w in &mut row[TRUNK_SLOTS] {
                    mass += gives * *w;
                    *w *= 1.0 - gives;
                }
                if whole {
                    // All of it, even where the limb meets the body: given way as the torso's slots
                    // are, the cyberpunk Character's sword hand came off its forearm in most frames.
                    for w in &mut row[*LIMB_SLOTS.end() + 1..] {
                        mass += *w;
                        *w = 0.0;
                    }
                }
            }
            // A humanoid's limb slots hold only what is laid on them (or the leg's own split).
            if !four_legs {
                row[LIMB_SLOTS].fill(0.0);
                for (s, w) in slots.into_iter().zip(own) {
                    row[s] = w;
                }
            }
            let past_elbow = smoothstep(elbow - BLEND, elbow + BLEND, t);
            let past_wrist = smoothstep(wrist - BLEND, wrist + BLEND, t);
            for (slot, share) in
                slots
                    .into_iter()
                    .zip([1.0 - past_elbow, past_elbow - past_wrist, past_wrist])
            {
                row[slot] += mass * share;
            }
            moved += row
                .iter()
                .zip(&before)
                .map(|(a, b)| (a - b).abs() as f64)
                .sum::<f64>()
                * 0.5;
        }
    }
    let total: f64 = weights.iter().map(|&w| w as f64).sum();
    let arm_turns = limbs
        .iter()
        .filter(|_| !four_legs)
        .filter_map(|(limb, branch)| {
            let rest = match limb {
                Limb::ArmL => ARM_REST[0],
                Limb::ArmR => ARM_REST[1],
                _ => return None,
            }
            .normalize();
            let d = branch.direction(*limb, graph, distance);
            let pivot = branch.ring(graph, distance, 0.0, 0.1)?;
            (d.angle_between(rest) > TURN_BELOW).then(|| {
                let turn = glam::Mat3::from_quat(glam::Quat::from_rotation_arc(d, rest));
                (*limb, turn, pivot)
            })
        })
        .collect();
    LimbReport {
        limbs,
        moved: (moved / total.max(1e-9)) as f32,
        not_laid: None,
        arm_turns,
        four_legs,
        mirrored: 0.0,
        inside,
        ..Default::default()
    }
}

/// Front to back, in heights.
pub(super) fn depth(graph: &MeshGraph) -> f32 {
    let p = &graph.positions;
    let range = |f: fn(&Vec3) -> f32| {
        p.iter()
            .map(f)
            .fold((f32::MAX, f32::MIN), |(a, b), x| (a.min(x), b.max(x)))
    };
    let ((back, front), (low, high)) = (range(|q| q.z), range(|q| q.y));
    (front - back) / (high - low).max(1e-6)
}

/// On a body whose four legs are laid, what the network gave the slots now laid (a horse's thigh slot
/// over its front shoulder too) goes, where no leg was found, to the upper slot of the leg that meets
/// the body nearest: a shoulder moves with its own leg. The share of the weight moved, unnormalised.
fn slots_off_the_legs(
    graph: &MeshGraph,
    weights: &mut [f32],
    k: usize,
    distance: &[f32],
    legs: &[(Limb, Branch)],
) -> f64 {
    let on_legs: std::collections::HashSet<u32> = legs
        .iter()
        .flat_map(|(_, b)| b.vertices.iter().copied())
        .collect();
    let taken: Vec<usize> = legs.iter().flat_map(|(l, _)| l.slots()).collect();
    // Where each leg meets the body: the first tenth of the way along it.
    let roots: Vec<(usize, Vec3)> = (legs.iter())
        .filter_map(|(l, b)| Some((l.slots()[0], b.ring(graph, distance, 0.0, 0.1)?)))
        .collect();
    let mut moved = 0.0f64;
    for v in 0..graph.vertex_count() {
        if on_legs.contains(&(v as u32)) {
            continue;
        }
        let row = &mut weights[v * k..(v + 1) * k];
        let mass: f32 = taken.iter().map(|&s| row[s]).sum();
        if mass <= 0.0 {
            continue;
        }
        let p = graph.positions[v];
        let Some(&(upper, _)) = roots.iter().min_by(|a, b| {
            (a.1 - p)
                .length_squared()
                .total_cmp(&(b.1 - p).length_squared())
        }) else {
            continue;
        };
        moved += (mass - row[upper]) as f64;
        for &s in &taken {
            row[s] = 0.0;
        }
        row[upper] = mass;
    }
    moved
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::{self, capsule_between as piece};

    #[test]
    fn a_bump_is_part_of_the_branch_it_meets_and_two_grown_branches_end_where_they_meet() {
        // A star: chains of 10 and 8 vertices from vertex 0, 0.02 apart, with a bump of 2 more off the
        // 10-chain's 5th vertex.
        let mut adjacent: Vec<Vec<u32>> = vec![Vec::new()];
        let mut distance = vec![0.0f32];
        let mut chain = |from: u32, start: f32, length: usize, adjacent: &mut Vec<Vec<u32>>| {
            let mut previous = from;
            let mut out = Vec::new();
            for i in 1..=length {
                let v = adjacent.len() as u32;
                adjacent.push(vec![previous]);
                adjacent[previous as usize].push(v);
                distance.push(start + 0.02 * i as f32);
                out.push(v);
                previous = v;
            }
            out
        };
        let long = chain(0, 0.0, 10, &mut adjacent);
        chain(0, 0.0, 8, &mut adjacent);
        chain(long[4], 0.1, 2, &mut adjacent);
        let found = branches(&distance, |v| &adjacent[v]);
        assert_eq!(found.len(), 2, "{found:?}");
        let mut lengths: Vec<usize> = found.iter().map(|b| b.vertices.len()).collect();
        lengths.sort_unstable();
        assert_eq!(lengths, [8, 12], "the bump is the long branch's");
        for b in &found {
            assert_eq!(b.root_distance, 0.0);
            assert!(!b.vertices.contains(&0), "the middle is the torso's");
        }
    }

    #[test]
    fn limbs_of_a_handful_of_vertices_are_pieces() {
        let branch = |n: u32| Branch {
            tip: 0,
            tip_distance: 1.0,
            root_distance: 0.5,
            span: 0.5,
            vertices: (0..n).collect(),
        };
        let limbs = |arm: u32| {
            [
                (Limb::ArmL, branch(arm)),
                (Limb::ArmR, branch(60)),
                (Limb::LegL, branch(80)),
                (Limb::LegR, branch(80)),
            ]
        };
        assert_eq!(pieces_not_limbs(&limbs(20), 4000), None);
        let why = pieces_not_limbs(&limbs(12), 4000).expect("12 of 4,000 is a piece");
        assert!(why.contains("ArmL 12 vertices of 4000"), "{why}");
        assert!(!why.contains("ArmR"), "{why}");
    }

    #[test]
    fn a_humanoid_gets_its_limb_slots_along_its_limbs_and_a_quadruped_its_legs() {
        // Arms hanging close beside the torso, where training bodies have their hips.
        let (graph, norm) = MeshGraph::of_test_mesh(&shapes::hanging_arms_figure());
        let limbs = humanoid_limbs(&graph).expect("a humanoid");
        let kinds: Vec<Limb> = limbs.iter().map(|(l, _)| *l).collect();
        assert_eq!(kinds, [Limb::ArmL, Limb::ArmR, Limb::LegL, Limb::LegR]);
        let k = 30;
        let n = graph.vertex_count();
        // The network put each side on its upper arm.
        let left = |v: usize| graph.positions[v].x > 0.0;
        let mut w = vec![0.0f32; n * k];
        (0..n).for_each(|v| w[v * k + if left(v) { 5 } else { 8 }] = 1.0);
        let report = lay_limbs(&graph, &mut w, k);
        assert!(
            report.not_laid.is_none() && report.moved > 0.5,
            "{report:?}"
        );
        let slot_at = |p: Vec3| {
            let v = graph.nearest(norm.apply(&[p])[0]);
            let row = &w[v * k..(v + 1) * k];
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            (0..k)
                .max_by(|&a, &b| row[a].total_cmp(&row[b]))
                .unwrap_or(0)
        };
        assert_eq!(slot_at(Vec3::new(0.2, 0.36, 0.0)), 7, "left hand");
        assert_eq!(slot_at(Vec3::new(-0.2, 0.36, 0.0)), 10, "right hand");
        assert_eq!(slot_at(Vec3::new(0.19, 0.7, 0.0)), 6, "left forearm");
        assert_eq!(slot_at(Vec3::new(-0.07, 0.02, 0.0)), 16, "right foot");
        assert_eq!(slot_at(Vec3::new(0.07, 0.3, 0.0)), 12, "left shin");
        // The torso keeps what the network gave it.
        assert_eq!(slot_at(Vec3::new(0.05, 1.15, 0.0)), 5, "head");
        assert_eq!(slot_at(Vec3::new(-0.05, 1.15, 0.0)), 8, "head");
        // A leg keeps the network's split of its own slots.
        let mut w = vec![0.0f32; n * k];
        (0..n).for_each(|v| w[v * k + if left(v) { 11 } else { 14 }] = 1.0);
        lay_limbs(&graph, &mut w, k);
        let shin = graph.nearest(norm.apply(&[Vec3::new(0.07, 0.3, 0.0)])[0]);
        assert!((w[shin * k + 11] - 1.0).abs() < 1e-5);
        // Left and right are made one: a network that gave one side's shin to its thigh.
        let mut w = vec![0.0f32; n * k];
        (0..n).for_each(|v| w[v * k + if left(v) { 11 } else { 15 }] = 1.0);
        let report = lay_limbs(&graph, &mut w, k);
        assert!(report.mirrored > 0.9, "{}", report.mirrored);
        let image = graph.nearest(norm.apply(&[Vec3::new(-0.07, 0.3, 0.0)])[0]);
        assert!((w[shin * k + 11] - 0.5).abs() < 0.05 && (w[shin * k + 12] - 0.5).abs() < 0.05);
        assert!((w[image * k + 14] - 0.5).abs() < 0.05 && (w[image * k + 15] - 0.5).abs() < 0.05);

        // Four legs under a body shorter than it is tall (so that it is the legs that say so): not a
        // humanoid but a body on four, laid as `four_legs` lays a quadruped's — the front pair on the
        // arm slots, the hind pair on the legs'; the torso keeps what the network gave it, and a leg
        // slot the network put on the body over a front leg goes to that leg.
        let mut four = piece(
            Vec3::new(0.0, 0.55, 0.22),
            Vec3::new(0.0, 0.55, -0.22),
            0.15,
        );
        four.append(piece(
            Vec3::new(0.0, 0.8, 0.3),
            Vec3::new(0.0, 0.6, 0.22),
            0.08,
        ));
        for (x, z) in [(0.08, 0.15), (-0.08, 0.15), (0.08, -0.15), (-0.08, -0.15)] {
            four.append(piece(Vec3::new(x, 0.5, z), Vec3::new(x, 0.0, z), 0.05));
        }
        let (graph, norm) = MeshGraph::of_test_mesh(&four);
        let n = graph.vertex_count();
        let mut w = vec![0.0f32; n * k];
        (0..n).for_each(|v| w[v * k + 1] = 1.0);
        let vertex = |p: Vec3| graph.nearest(norm.apply(&[p])[0]);
        let shoulder = vertex(Vec3::new(0.1, 0.62, 0.15));
        w[shoulder * k + 1] = 0.0;
        w[shoulder * k + 11] = 1.0;
        let report = lay_limbs(&graph, &mut w, k);
        assert!(report.four_legs && report.not_laid.is_none(), "{report:?}");
        let kinds: Vec<Limb> = report.limbs.iter().map(|(l, _)| *l).collect();
        assert_eq!(kinds, [Limb::ArmL, Limb::ArmR, Limb::LegL, Limb::LegR]);
        assert!(
            report.arm_turns.is_empty(),
            "front legs are not arms to turn"
        );
        let slot_at = |v: usize| {
            let row = &w[v * k..(v + 1) * k];
            assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            (0..k)
                .max_by(|&a, &b| row[a].total_cmp(&row[b]))
                .unwrap_or(0)
        };
        assert_eq!(
            slot_at(vertex(Vec3::new(0.08, 0.02, 0.15))),
            7,
            "front left foot"
        );
        assert_eq!(
            slot_at(vertex(Vec3::new(-0.08, 0.25, 0.15))),
            9,
            "front right shin"
        );
        assert_eq!(
            slot_at(vertex(Vec3::new(-0.08, 0.02, -0.15))),
            16,
            "hind right foot"
        );
        assert_eq!(slot_at(vertex(Vec3::new(0.0, 0.7, 0.0))), 1, "the torso");
        assert_eq!(slot_at(shoulder), 5, "the body over the front left leg");
        // Stretched to three times its length, it lies along it.
        let mut long = four.clone();
        long.positions.iter_mut().for_each(|q| q.z *= 3.0);
        let why = humanoid_limbs(&MeshGraph::of_test_mesh(&long).0).expect_err("not a humanoid");
        assert!(why.contains("not upright"), "{why}");
    }
}
