//! A rigged humanoid's limbs found from its skeleton where none are found along its surface: the
//! vertices its joints named for an arm's or a leg's parts (`UpperArm.R`, `LowerLeg.L`, `Hand.L`, and
//! what hangs from them: fingers, a sword) carry are that limb, and the network's limb slots are laid
//! along it as along the limbs found on an unrigged mesh's surface ([`super::limbs`]).
//!
//! The surface fails where the artist already said. On the held-out cyberpunk Character (66
//! separate pieces) no limb is found along the surface and the network gives its sword arm to the
//! right thigh's handle (27 % of its vertices), so "raise the right hand" lifts nothing; mech
//! George's three-toed feet make six legs (`docs/EVAL.md`, session 38). Their skeletons name every
//! limb. Only which vertices are which limb, and the line along it from where it meets the body,
//! come from the skeleton: the elbows and knees are laid where the motion data's bodies have them,
//! as on any mesh — laid at the artist's joints instead, the motion model's forearms slid along the
//! arms it learned and the bundled Adventurer's raised arm tore. Where the surface does find limbs
//! it is kept: taken from the skeleton there too, the motion model's own template bodies and the
//! Casual tore more (session 38).

use glam::{Mat3, Vec3};

use super::graph::MeshGraph;
use super::limbs::{Branch, FOOT_HEIGHT, LIMB_SLOTS, Limb, LimbReport, lay_limbs_found, paired};
use super::own_skin::{ancestors, limb_side};
use crate::mesh::{Normalization, Topology};
use crate::rig::SkeletalRig;
use crate::rig::semantics::{self, HIPS, SLOT_NAMES};

/// A graph vertex is a limb's when at least this share of its skin is on that limb's joints.
const ON_LIMB: f32 = 0.5;

/// Lays the limb slots of `weights` (graph rows, `V × k`) along the limbs `own`'s skeleton names,
/// where it names a humanoid's; `norm` and `rot` take its joints (mesh space) to the graph's space.
/// The report says what was laid (with [`LimbReport::from_joints`] the joints that named the limbs),
/// or why nothing was (the weights then untouched).
pub fn lay(
    graph: &MeshGraph,
    topo: &Topology,
    norm: &Normalization,
    rot: Mat3,
    own: &SkeletalRig,
    weights: &mut [f32],
    k: usize,
) -> LimbReport {
    let not_laid = |why: String| LimbReport {
        not_laid: Some(why),
        ..Default::default()
    };
    let long = super::limbs::depth(graph);
    if long > super::limbs::MOST_DEPTH {
        return not_laid(format!("{long:.1} heights long front to back: not upright"));
    }
    if let Err(e) = own.skeleton.validate("skeleton") {
        return not_laid(e.to_string());
    }
    let slot_of_joint = match slots_of_joints(own, topo.welded_from_vertex.len(), k) {
        Ok(s) => s,
        Err(why) => return not_laid(why),
    };
    let shares = slot_shares(graph, topo, own, &slot_of_joint);
    let skinned = skinned_joints(own);
    // Each graph vertex's limb: the one with the most of its skin, if that is at least half (a
    // crotch vertex skinned half to each thigh goes to the first).
    let limbs = [Limb::ArmL, Limb::ArmR, Limb::LegL, Limb::LegR];
    let limb_of: Vec<Option<Limb>> = (shares.iter())
        .map(|row| {
            let on = |l: &Limb| l.slots().iter().map(|&s| row[s]).sum::<f32>();
            let (_, best) = (limbs.iter().enumerate())
                .max_by(|(i, a), (j, b)| on(a).total_cmp(&on(b)).then(j.cmp(i)))?;
            (on(best) >= ON_LIMB).then_some(*best)
        })
        .collect();
    let bind = own.skeleton.rest_world_from_joint();
    let joint_at = |j: usize| norm.normalized_from_world(rot * bind[j].w_axis.truncate());
    // A limb's joints, from its upper part's down the chain of joints of its slots that are no
    // clavicle, finger or toe: mech George's leg runs UpperLeg, MidLeg, LowerLeg, FootBack (its Foot,
    // hung from the root for its IK, is on no chain).
    let parents = &own.skeleton.parents;
    // Skinned joints only: an IK target or pole named for a leg carries no vertex.
    let part = |j: usize, slots: &[usize; 3]| {
        skinned[j]
            && slot_of_joint[j].is_some_and(|s| slots.contains(&s))
            && !semantics::borders_its_slot(&own.skeleton.names[j])
    };
    let below = |j: usize, above: usize| ancestors(parents, j).any(|p| p == above);
    let chain_of = |limb: Limb| {
        let slots = limb.slots();
        let first = (0..own.skeleton.len())
            .find(|&j| slot_of_joint[j] == Some(slots[0]) && part(j, &slots));
        let mut chain: Vec<usize> = first.into_iter().collect();
        // Down the branch that goes on furthest: a twist bone beside the elbow is a leaf.
        let depth_below = |j: usize| {
            (j + 1..own.skeleton.len())
                .filter(|&d| part(d, &slots) && below(d, j))
                .count()
        };
        while let Some(&last) = chain.last() {
            let next = (last + 1..own.skeleton.len())
                .filter(|&j| part(j, &slots) && below(j, last))
                .max_by(|&a, &b| depth_below(a).cmp(&depth_below(b)).then(b.cmp(&a)));
            match next {
                Some(next) => chain.push(next),
                None => break,
            }
        }
        chain
    };
    // Each limb's vertices are measured along its joints from where it meets the body (its upper
    // part's joint) to its tip: along the surface from the body's middle, a body of separate pieces
    // reaches an arm across the gap to the sword in its hand.
    let mut distance = vec![0.0f32; graph.vertex_count()];
    let mut found: Vec<(Limb, Option<Branch>)> = Vec::new();
    for limb in limbs {
        let vertices: Vec<u32> = (0..graph.vertex_count())
            .filter(|&g| limb_of[g] == Some(limb))
            .map(|g| g as u32)
            .collect();
        let chain: Vec<Vec3> = chain_of(limb).into_iter().map(joint_at).collect();
        let branch = (chain.len() >= 2 && !vertices.is_empty()).then(|| {
            // On past the last joint to the tip: a leg's lowest vertex, an arm's farthest beyond it.
            let last = chain[chain.len() - 1];
            let onward = (last - chain[chain.len() - 2]).normalize_or_zero();
            let points = vertices.iter().map(|&v| graph.positions[v as usize]);
            let end = match limb {
                Limb::LegL | Limb::LegR => points.min_by(|a, b| a.y.total_cmp(&b.y)),
                Limb::ArmL | Limb::ArmR => points
                    .max_by(|a, b| (*a - last).dot(onward).total_cmp(&(*b - last).dot(onward))),
            }
            .unwrap_or(last);
            let mut line = chain.clone();
            line.push(end);
            for &v in &vertices {
                distance[v as usize] = along_line(&line, graph.positions[v as usize]);
            }
            let d = |v: u32| distance[v as usize];
            let tip = (vertices.iter().copied())
                .max_by(|&a, &b| d(a).total_cmp(&d(b)))
                .unwrap_or(vertices[0]);
            let tip_distance = distance[tip as usize];
            Branch {
                tip,
                tip_distance,
                root_distance: 0.0,
                span: tip_distance,
                vertices,
            }
        });
        found.push((limb, branch.filter(|b| b.length() > 0.0)));
    }
    let limbs = match humanoid_pairs(graph, &found) {
        Ok(limbs) => limbs,
        Err(why) => return not_laid(why),
    };
    // What the artist bound to a hand or a foot (a sword, a boot) lies past the wrist or ankle
    // wherever it reaches: a sword held across the body lies beside the shoulder, and laid by the
    // way along the arm it was split over chest, arm and hand and stretched as they turned.
    for (limb, branch) in &limbs {
        let [_, wrist] = limb.joints();
        let past = (wrist + 0.1).min(1.0) * branch.span + branch.root_distance;
        let last = limb.slots()[2];
        for &v in &branch.vertices {
            if shares[v as usize][last] >= ON_LIMB {
                distance[v as usize] = distance[v as usize].max(past);
            }
        }
    }
    let mut report = lay_limbs_found(graph, weights, k, &distance, true, |_| Ok((limbs, false)));
    if report.not_laid.is_none() {
        let on_limbs = |j: usize| slot_of_joint[j].is_some_and(|s| LIMB_SLOTS.contains(&s));
        report.from_joints = (0..own.skeleton.len())
            .filter(|&j| skinned[j] && on_limbs(j))
            .count();
    }
    report
}

/// The share of a limb's vertices by its joints that the surface's limb must hold for the surface's
/// limbs to be kept. Measured in session 41 (`docs/EVAL.md`, `tapmo rig` prints it): where the
/// surface finds a humanoid's limbs as its artist made them (18 of the Quaternius humanoids, the
/// Knight, the template bodies) the least share over the four limbs is 0.66–0.87; where it does not
/// it is 0.00–0.43 — mech Stan's legs found as their lower spikes (0.03), the modular Soldier's arms
/// as its hands (0.00), the platformer Character's arms turned 247° (0.00), legs found only below a
/// belt, a skirt or a dress (Swat 0.35, Witch 0.43, procedural humanoid 1,000,008 0.42).
pub const SURFACE_COVERS: f32 = 0.5;

/// The least share, over the limbs `joints` laid, of the graph vertices that the joints name for a
/// limb that `surface`'s limb of the same name holds; `None` where either lacks a limb the other has.
pub fn covered(surface: &LimbReport, joints: &LimbReport) -> Option<f32> {
    let mut least: Option<f32> = None;
    for (limb, by_joints) in &joints.limbs {
        let (_, by_surface) = surface.limbs.iter().find(|(l, _)| l == limb)?;
        let mut on_surface = by_surface.vertices.clone();
        on_surface.sort_unstable();
        let held = (by_joints.vertices.iter())
            .filter(|v| on_surface.binary_search(v).is_ok())
            .count();
        let share = held as f32 / by_joints.vertices.len().max(1) as f32;
        least = Some(least.map_or(share, |l| l.min(share)));
    }
    least
}

/// The four limbs `found` paired as a humanoid's (each pair laid over the shorter one's length), or
/// why they are not: a limb missing, legs that do not end on the ground or arms that do.
fn humanoid_pairs(
    graph: &MeshGraph,
    found: &[(Limb, Option<Branch>)],
) -> Result<Vec<(Limb, Branch)>, String> {
    let missing: Vec<String> = (found.iter())
        .filter(|(_, b)| b.is_none())
        .map(|(l, _)| format!("{l:?}"))
        .collect();
    let (arms, ll, lr) = match found {
        [(_, Some(al)), (_, Some(ar)), (_, Some(ll)), (_, Some(lr))] => (Some((al, ar)), ll, lr),
        // No arms at all ([`slots_of_joints`] let only an armless walker through).
        [(_, None), (_, None), (_, Some(ll)), (_, Some(lr))] => (None, ll, lr),
        _ => {
            return Err(format!(
                "its skeleton names no joints or skin of {}",
                missing.join(", ")
            ));
        }
    };
    // A humanoid's: feet on the ground, hands off it (a dinosaur's named arms are front legs).
    let lowest = (graph.positions.iter())
        .map(|p| p.y)
        .fold(f32::INFINITY, f32::min);
    let tip_height = |b: &Branch| graph.positions[b.tip as usize].y - lowest;
    let mut limbs = vec![("LegL", ll, true), ("LegR", lr, true)];
    if let Some((al, ar)) = arms {
        limbs.extend([("ArmL", al, false), ("ArmR", ar, false)]);
    }
    let wrong: Vec<String> = limbs
        .into_iter()
        .filter(|&(_, b, leg)| (tip_height(b) <= FOOT_HEIGHT) != leg)
        .map(|(name, b, _)| format!("{name} ends {:.2} h above the ground", tip_height(b)))
        .collect();
    if !wrong.is_empty() {
        return Err(format!(
            "not a humanoid's limbs (legs end within {FOOT_HEIGHT} h of the ground, arms above): {}",
            wrong.join(", ")
        ));
    }
    let (ll, lr) = paired(ll, lr);
    let legs = [(Limb::LegL, ll), (Limb::LegR, lr)];
    let Some((al, ar)) = arms else {
        return Ok(legs.to_vec());
    };
    let (al, ar) = paired(al, ar);
    Ok([(Limb::ArmL, al), (Limb::ArmR, ar)]
        .into_iter()
        .chain(legs)
        .collect())
}

/// How far along the polyline `line` (from its first point) the point of it nearest `p` lies.
fn along_line(line: &[Vec3], p: Vec3) -> f32 {
    let (mut best, mut best_d2, mut walked) = (0.0f32, f32::INFINITY, 0.0f32);
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        let ab = b - a;
        let len2 = ab.length_squared();
        let t = if len2 > 0.0 {
            ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d2 = (a + ab * t - p).length_squared();
        if d2 < best_d2 {
            best_d2 = d2;
            best = walked + t * len2.sqrt();
        }
        walked += len2.sqrt();
    }
    best
}

/// Each joint's slot: its name's, on the side of the limb it hangs from (the Knight's left hand has
/// a thumb named `Thumb.R`); a joint its name does not place follows the nearest joint above it that
/// has one, and the joints above all of them (`Root`, `Body`) the hips. An error says why the
/// skeleton is not a humanoid's by its names.
pub fn slots_of_joints(
    own: &SkeletalRig,
    vertex_count: usize,
    k: usize,
) -> Result<Vec<Option<usize>>, String> {
    let (skeleton, skin) = (&own.skeleton, &own.skin);
    if k < SLOT_NAMES.len() {
        return Err(format!(
            "a network of {k} handles, not the {} canonical slots",
            SLOT_NAMES.len()
        ));
    }
    if skin.vertex_count() != vertex_count {
        return Err(format!(
            "its skin has {} vertices, the mesh {vertex_count}",
            skin.vertex_count()
        ));
    }
    let n = skeleton.len();
    if (0..vertex_count).any(|v| skin.influences(v).any(|(j, _)| j as usize >= n)) {
        return Err("its skin names joints its skeleton lacks".into());
    }
    let Some(named) = semantics::skeleton_slots(&skeleton.names) else {
        return Err("its joints' names do not name a head, a torso and a pair of limbs".into());
    };
    // Only joints that carry skin count towards the parts a body has.
    let skinned = skinned_joints(own);
    let mut slot: Vec<Option<usize>> = vec![None; n];
    // Parents come before children in a loaded skeleton; a parent listed after is no parent.
    for j in 0..n {
        let parent = skeleton.parents[j].filter(|&p| p < j);
        let inherited = parent.and_then(|p| slot[p]);
        // A shoulder (clavicle) is the trunk's, as the training labels have it: given to the upper
        // arm it carried the top of the chest with the arm, and the Adventurer's chest tore.
        let named_j = named[j].filter(|_| !is_clavicle(&skeleton.names[j]));
        slot[j] = match (named_j, inherited) {
            (Some(s), Some(up)) => Some(on_side_of(s, up)),
            (Some(s), None) => Some(s),
            (None, up) => up,
        };
    }
    let mut has = [false; SLOT_NAMES.len()];
    for j in 0..n {
        if let (true, Some(s)) = (skinned[j], slot[j]) {
            has[s] = true;
        }
    }
    let pair = |l: usize, r: usize| has[l] && has[r];
    // A walker with no arms at all (mech Leela: a head on two legs) has its legs laid alone; one
    // with a leg chain more per side than a biped's is no walker (a quadruped named leg for leg).
    let upper_legs = |s: usize| {
        (0..n)
            .filter(|&j| skinned[j] && slot[j] == Some(s))
            .filter(|&j| skeleton.parents[j].is_none_or(|p| slot[p] != Some(s)))
            .count()
    };
    let armless = !has[5..=10].iter().any(|&h| h) && upper_legs(11) <= 1 && upper_legs(14) <= 1;
    let missing: Vec<&str> = [
        ("a head", has[4]),
        ("two upper arms", pair(5, 8) || armless),
        ("two legs", pair(11, 14) || pair(12, 15)),
    ]
    .iter()
    .filter(|(_, ok)| !ok)
    .map(|(what, _)| *what)
    .collect();
    if !missing.is_empty() {
        return Err(format!(
            "its skinned joints name no {}",
            missing.join(", no ")
        ));
    }
    Ok((0..n).map(|j| slot[j].or(Some(HIPS))).collect())
}

/// Per joint of `own`'s skeleton, whether its skin moves any vertex (its skin's joints checked
/// against the skeleton first).
fn skinned_joints(own: &SkeletalRig) -> Vec<bool> {
    let mut skinned = vec![false; own.skeleton.len()];
    for v in 0..own.skin.vertex_count() {
        (own.skin.influences(v))
            .filter(|&(_, w)| w > 0.0)
            .for_each(|(j, _)| skinned[j as usize] = true);
    }
    skinned
}

/// A shoulder or clavicle joint: it borders the upper arm's slot from the torso.
fn is_clavicle(name: &str) -> bool {
    let n = name.to_ascii_lowercase();
    n.contains("shoulder") || n.contains("clavicle")
}

/// `s` moved to the side of `up` when both are limb slots of opposite sides (a thumb named for the
/// other hand); otherwise `s`.
fn on_side_of(s: usize, up: usize) -> usize {
    match (limb_side(s), limb_side(up)) {
        (1, 2) => s + 3,
        (2, 1) => s - 3,
        _ => s,
    }
}

/// Per graph vertex, the share of its mesh vertices' skin on each canonical slot's joints.
fn slot_shares(
    graph: &MeshGraph,
    topo: &Topology,
    own: &SkeletalRig,
    slot_of_joint: &[Option<usize>],
) -> Vec<[f32; SLOT_NAMES.len()]> {
    let mut sums = vec![([0.0f32; SLOT_NAMES.len()], 0.0f32); graph.vertex_count()];
    for (v, &w) in topo.welded_from_vertex.iter().enumerate() {
        let (slots, total) = &mut sums[graph.graph_from_welded[w as usize] as usize];
        for (j, s) in own.skin.influences(v) {
            *total += s;
            if let Some(slot) = slot_of_joint[j as usize] {
                slots[slot] += s;
            }
        }
    }
    sums.into_iter()
        .map(|(slots, total)| slots.map(|x| x / total.max(1e-9)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Transform;
    use crate::rig::{Skeleton, SkinWeights};

    /// A skeleton of `joints` (name, parent), each joint skinning one vertex of its own.
    fn rig(joints: &[(&str, Option<usize>)]) -> SkeletalRig {
        let mut skin = SkinWeights::new();
        for j in 0..joints.len() {
            skin.push(vec![(j as u32, 1.0)], 0);
        }
        SkeletalRig {
            skeleton: Skeleton {
                names: joints.iter().map(|(n, _)| n.to_string()).collect(),
                parents: joints.iter().map(|(_, p)| *p).collect(),
                rest_local: vec![Transform::IDENTITY; joints.len()],
            },
            skin,
            clips: Vec::new(),
        }
    }

    #[test]
    fn joints_take_their_names_slots_on_the_side_they_hang_from_and_the_rest_follow_above() {
        let own = rig(&[
            ("Root", None),           // 0: above everything: the hips
            ("Hips", Some(0)),        // 1
            ("Chest", Some(1)),       // 2
            ("Head", Some(2)),        // 3
            ("Shoulder.L", Some(2)),  // 4: the trunk's, not the arm's
            ("UpperArm.L", Some(4)),  // 5
            ("LowerArm.L", Some(5)),  // 6
            ("Thumb.R", Some(6)),     // 7: misnamed, under the left forearm: left hand
            ("UpperArm.R", Some(2)),  // 8
            ("LowerArm.R", Some(8)),  // 9
            ("Hand.R", Some(9)),      // 10
            ("Weapon", Some(10)),     // 11: what the hand holds is the hand's
            ("UpperLeg.L", Some(1)),  // 12
            ("LowerLeg.L", Some(12)), // 13
            ("UpperLeg.R", Some(1)),  // 14
            ("LowerLeg.R", Some(14)), // 15
        ]);
        let slots = slots_of_joints(&own, 16, 30).expect("a humanoid's names");
        let expect = [0, 0, 2, 4, 2, 5, 6, 7, 8, 9, 10, 10, 11, 12, 14, 15];
        assert_eq!(slots, expect.map(Some).to_vec());
        // A walker with no arms at all has its legs (mech Leela); one arm, or a leg chain more per
        // side than a biped's (a quadruped named leg for leg), is no humanoid's.
        let legs_only = rig(&[
            ("Hips", None),
            ("Head", Some(0)),
            ("UpperLeg.L", Some(0)),
            ("UpperLeg.R", Some(0)),
        ]);
        let slots = slots_of_joints(&legs_only, 4, 30).expect("a walker's names");
        assert_eq!(slots, [0, 4, 11, 14].map(Some).to_vec());
        let one_arm = rig(&[
            ("Hips", None),
            ("Head", Some(0)),
            ("UpperArm.L", Some(0)),
            ("UpperLeg.L", Some(0)),
            ("UpperLeg.R", Some(0)),
        ]);
        let why = slots_of_joints(&one_arm, 5, 30).expect_err("one arm");
        assert!(why.contains("upper arms"), "{why}");
        let four_legs = rig(&[
            ("Hips", None),
            ("Head", Some(0)),
            ("UpperLeg.L", Some(0)),
            ("UpperLeg.R", Some(0)),
            ("FrontUpperLeg.L", Some(0)),
            ("FrontUpperLeg.R", Some(0)),
        ]);
        let why = slots_of_joints(&four_legs, 6, 30).expect_err("four legs");
        assert!(why.contains("upper arms"), "{why}");
        assert!(
            slots_of_joints(&own, 15, 30).is_err(),
            "a skin for another mesh"
        );
        assert!(
            slots_of_joints(&own, 16, 12).is_err(),
            "a network without the slots"
        );
    }

    #[test]
    fn a_segmented_humanoids_limbs_are_laid_along_its_named_limbs() {
        // A procedural humanoid made of separate pieces, its skeleton named for its parts.
        let options = crate::characters::Options {
            kind: Some(crate::characters::Kind::Humanoid),
            vertices: Some(3000),
        };
        let p = (0..40)
            .filter_map(|seed| crate::characters::generate(seed, &options).ok())
            .find(|p| p.style == crate::characters::Style::Segmented)
            .expect("a segmented humanoid among 40 seeds");
        let own = p.character.rig.as_ref().expect("rigged");
        let mesh = &p.character.mesh;
        let topo = Topology::build(mesh);
        let norm = Normalization::from_points(&topo.positions);
        let graph = MeshGraph::build(&topo, &norm, super::super::graph::MAX_PROXY_VERTICES, 12);
        let (k, n) = (30, graph.vertex_count());
        // The network put everything on the chest and a free handle (where it put the cyberpunk
        // Character's sword).
        let mut w = vec![0.0f32; n * k];
        (0..n).for_each(|g| {
            w[g * k + 2] = 0.5;
            w[g * k + 20] = 0.5;
        });
        let report = lay(&graph, &topo, &norm, Mat3::IDENTITY, own, &mut w, k);
        assert!(report.not_laid.is_none(), "{report:?}");
        assert!(report.from_joints > 0 && report.limbs.len() == 4);
        // Every graph vertex its skin puts on a limb now lies on that limb's slots, and the parts
        // along it are all used: elbows and knees laid.
        let slot_of_joint = slots_of_joints(own, topo.welded_from_vertex.len(), k).expect("named");
        let shares = slot_shares(&graph, &topo, own, &slot_of_joint);
        let mirror = |l: Limb| match l {
            Limb::ArmL => Limb::ArmR,
            Limb::ArmR => Limb::ArmL,
            Limb::LegL => Limb::LegR,
            Limb::LegR => Limb::LegL,
        };
        for limb in [Limb::ArmL, Limb::ArmR, Limb::LegL, Limb::LegR] {
            let slots = limb.slots();
            let on: Vec<usize> = (0..n)
                .filter(|&g| slots.iter().map(|&s| shares[g][s]).sum::<f32>() > 0.99)
                .collect();
            assert!(on.len() > 10, "{limb:?}: {} vertices", on.len());
            let mut used = [0usize; 3];
            let mut own_share = 0.0f32;
            for &g in &on {
                let row = &w[g * k..(g + 1) * k];
                assert!((row.iter().sum::<f32>() - 1.0).abs() < 1e-4);
                assert_eq!(row[20], 0.0, "{limb:?}: vertex {g} keeps the free handle");
                // Nothing on another limb (down the middle left and right are made one, so a leg's
                // inner side may hold the other leg's slots too).
                let other: f32 = (5..=16)
                    .filter(|s| !slots.contains(s) && !mirror(limb).slots().contains(s))
                    .map(|s| row[s])
                    .sum();
                assert!(
                    other < 0.01,
                    "{limb:?}: vertex {g} {other} on other limbs; seed {}",
                    p.seed
                );
                own_share += slots.iter().map(|&s| row[s]).sum::<f32>();
                let best = (0..k)
                    .max_by(|&a, &b| row[a].total_cmp(&row[b]))
                    .unwrap_or(0);
                if let Some(i) = slots.iter().position(|&s| s == best) {
                    used[i] += 1;
                }
            }
            assert!(
                own_share / on.len() as f32 > 0.7,
                "{limb:?}: {own_share} over {}",
                on.len()
            );
            assert!(used.iter().all(|&u| u > 0), "{limb:?}: parts used {used:?}");
        }
    }
}
