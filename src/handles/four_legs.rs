//! The legs of a body on four — a horse, a triceratops, a sauropod — found along the surface as a
//! humanoid's limbs are ([`super::limbs`]), each laid on slots of its own.
//!
//! The predictor learned humanoids: on a quadruped it gives both legs of a side, front and hind, to the
//! same thigh, shin and foot slots (the bundled Horse: `h12.shin.L` holds the lower half of both), so a
//! leg cannot move without its neighbour and no pass can make the legs take turns. Here each of the four
//! limbs that end on the ground gets three slots along it by the share of the way from where it meets
//! the body: the hind legs the legs' slots, the front legs the arms' — the names Blender's Rigify gives a
//! quadruped's front legs (upper arm, forearm, hand). The whole of a vertex's weight past the leg's root
//! goes to the leg: the network spreads a quadruped's legs over free handles too. The front legs turn
//! as the hind legs on their side ([`front_leg_twins`]). A body on two legs keeps the network's legs
//! (the Trex and the Velociraptor: laid, their own clips refit worse and the Velociraptor's legs no
//! longer step, `docs/EVAL.md`, session 33).

use super::graph::MeshGraph;
use super::limbs::{Branch, FOOT_HEIGHT, Limb, MIN_LIMB, MIN_LIMB_SHARE};

/// Toes, claws and hooves shorter than this (heights) are part of the leg they end: a dinosaur's toes
/// would otherwise each be a limb on the ground, and its leg the torso above where they meet.
const MIN_TOE: f32 = 0.15;
/// A leg on the ground (its tip within [`FOOT_HEIGHT`] of the lowest vertex, as long and as large as a
/// humanoid's limb: [`MIN_LIMB`], [`MIN_LIMB_SHARE`]) is at least this share of the longest: a tail's
/// tip or a trunk's may reach the ground too.
const LEG_LENGTH_SHARE: f32 = 0.6;
/// A body on four legs stands on a front pair and a hind pair at least this far apart (heights,
/// between the pairs' feet): the toes of a mech's two feet (Leela's) are no four legs.
const MIN_STANCE: f32 = 0.25;
/// Where the knee (a horse's carpus or hock) and the ankle (its fetlock) fall along a leg that
/// starts where it meets the body (the chest's underside between the front legs): a quadruped's upper
/// leg lies mostly inside the body's outline, so the knee comes halfway.
pub const JOINTS: [f32; 2] = [0.45, 0.85];

/// The four legs of a body, the front pair as [`Limb::ArmL`] and [`Limb::ArmR`], or why it has none to
/// lay. `distance`: from the body's middle along the surface ([`super::limbs::distance_from_middle`]).
/// Left is +x, front +z.
pub fn legs(graph: &MeshGraph, distance: &[f32]) -> Result<Vec<(Limb, Branch)>, String> {
    let p = &graph.positions;
    let lowest = p.iter().map(|q| q.y).fold(f32::INFINITY, f32::min);
    let surface = graph.surface();
    let least = MIN_LIMB_SHARE * graph.vertex_count() as f32;
    let tip = |b: &Branch| p[b.tip as usize];
    let mut on_ground: Vec<Branch> =
        super::limbs::branches_past(distance, |v| surface.adjacent(v), MIN_TOE)
            .into_iter()
            .filter(|b| {
                b.length() >= MIN_LIMB
                    && tip(b).y <= lowest + FOOT_HEIGHT
                    && b.vertices.len() as f32 >= least
            })
            .collect();
    on_ground.sort_by(|a, b| b.length().total_cmp(&a.length()));
    let longest = on_ground.first().map_or(0.0, Branch::length);
    on_ground.retain(|b| b.length() >= LEG_LENGTH_SHARE * longest);
    let pair = |mut two: Vec<Branch>| -> Result<(Branch, Branch), String> {
        two.sort_by(|a, b| tip(b).x.total_cmp(&tip(a).x));
        let [l, r] = <[Branch; 2]>::try_from(two).map_err(|_| "not a pair".to_string())?;
        // One on either side of the body's middle (the plane halfway across: x = 0, normalised).
        if tip(&l).x <= 0.0 || tip(&r).x >= 0.0 {
            return Err(format!(
                "two legs on one side (their feet at x {:.2} and {:.2})",
                tip(&l).x,
                tip(&r).x
            ));
        }
        let span = l.length().min(r.length());
        Ok((Branch { span, ..l }, Branch { span, ..r }))
    };
    if on_ground.len() != 4 {
        return Err(format!(
            "{} limbs end on the ground at least {:.0} % as long as the longest, not four",
            on_ground.len(),
            100.0 * LEG_LENGTH_SHARE
        ));
    }
    on_ground.sort_by(|a, b| tip(b).z.total_cmp(&tip(a).z));
    let stance = tip(&on_ground[1]).z - tip(&on_ground[2]).z;
    if stance < MIN_STANCE {
        return Err(format!(
            "four limbs on the ground, but no front and hind pair ({stance:.2} h apart, at least \
             {MIN_STANCE} h)"
        ));
    }
    let hind = on_ground.split_off(2);
    let (fl, fr) = pair(on_ground)?;
    let (hl, hr) = pair(hind)?;
    Ok(vec![
        (Limb::ArmL, fl),
        (Limb::ArmR, fr),
        (Limb::LegL, hl),
        (Limb::LegR, hr),
    ])
}

/// Each front leg's slot turns as the hind leg's on its side (`HandleRig::twins`): the motion model
/// learned quadrupeds whose legs of a side were one set of leg slots, and makes human arm motions for
/// the arm slots (without twins a raised hand lifts the Horse's foreleg across its chest, torn).
/// Nothing where the legs were not laid on four.
pub fn front_leg_twins(report: &super::limbs::LimbReport) -> Vec<crate::motion::Twin> {
    if !report.four_legs || report.limbs.len() != 4 {
        return Vec::new();
    }
    [(Limb::ArmL, Limb::LegL), (Limb::ArmR, Limb::LegR)]
        .into_iter()
        .flat_map(|(arm, leg)| arm.slots().into_iter().zip(leg.slots()))
        .map(|(handle, of)| crate::motion::Twin { handle, of })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::handles::limbs::distance_from_middle;
    use crate::mesh::shapes::capsule_between as piece;
    use glam::Vec3;

    /// A body along z on four legs (front +z) with a head and a tail that hangs towards the ground.
    pub(crate) fn quadruped() -> crate::mesh::Mesh {
        let mut body = piece(Vec3::new(0.0, 1.1, -1.0), Vec3::new(0.0, 1.1, 1.0), 0.35);
        body.append(piece(
            Vec3::new(0.0, 1.3, 1.1),
            Vec3::new(0.0, 1.8, 1.6),
            0.15,
        ));
        body.append(piece(
            Vec3::new(0.0, 1.0, -1.3),
            Vec3::new(0.0, 0.6, -1.6),
            0.06,
        ));
        for (x, z) in [(0.25, 0.8), (-0.25, 0.8), (0.25, -0.8), (-0.25, -0.8)] {
            body.append(piece(Vec3::new(x, 1.0, z), Vec3::new(x, 0.0, z), 0.12));
        }
        body
    }

    #[test]
    fn a_quadruped_has_four_legs_front_on_the_arm_slots_and_a_tail_is_no_leg() {
        let (g, _) = MeshGraph::of_test_mesh(&quadruped());
        let legs = legs(&g, &distance_from_middle(&g)).expect("four legs");
        let at = |limb: Limb| {
            let b = &legs.iter().find(|(l, _)| *l == limb).expect("each limb").1;
            g.positions[b.tip as usize]
        };
        assert_eq!(legs.len(), 4);
        assert!(at(Limb::ArmL).z > 0.0 && at(Limb::ArmL).x > 0.0);
        assert!(at(Limb::ArmR).z > 0.0 && at(Limb::ArmR).x < 0.0);
        assert!(at(Limb::LegL).z < 0.0 && at(Limb::LegL).x > 0.0);
        assert!(at(Limb::LegR).z < 0.0 && at(Limb::LegR).x < 0.0);
    }
}
