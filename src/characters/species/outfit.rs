//! Clothes and props on a humanoid, each its own closed piece: hats, helmets, hair, hoods, swords,
//! shields, backpacks, armour, skirts, long coats, capes, boots and gloves.

use glam::{Mat3, Vec3};

use super::{boxed, colour};
use crate::characters::build::Blueprint;
use crate::characters::shape::Solid;
use crate::math::Rng;

/// Where the body's parts are, for dressing it.
pub(super) struct Landmarks {
    pub b: f32,
    pub head: usize,
    pub head_centre: Vec3,
    pub head_r: f32,
    pub hands: [usize; 2],
    pub forearms: [usize; 2],
    pub chest: usize,
    pub spine: usize,
    pub hips: usize,
    pub r_t: f32,
    pub depth: f32,
    pub thighs: [usize; 2],
    pub r_leg: f32,
    pub leg: f32,
    pub torso: f32,
    pub shoulder: f32,
    pub feet: [usize; 2],
    pub shins: [usize; 2],
    pub r_arm: f32,
}

pub(super) fn dress(bp: &mut Blueprint, rng: &mut Rng, l: &Landmarks) {
    let Landmarks {
        b,
        head,
        head_centre,
        head_r,
        hands,
        forearms,
        chest,
        spine,
        hips,
        r_t,
        depth,
        thighs,
        r_leg,
        leg,
        torso,
        shoulder,
        feet,
        shins,
        r_arm,
    } = *l;
    // Clothes and props, each its own closed piece.
    let prop = |bp: &mut Blueprint, name: &str, joint: usize, solid: Solid, rng: &mut Rng| {
        let c = bp.component(name, colour(rng), 0.0);
        bp.add(joint, c, solid);
        c
    };
    let crown = head_centre + Vec3::Y * head_r;
    match rng.below(5) {
        0 => {
            prop(
                bp,
                "hat",
                head,
                Solid::cone(
                    crown - Vec3::Y * head_r * 0.3,
                    crown + Vec3::Y * head_r * 0.6,
                    head_r * 1.05,
                    head_r * 0.8,
                ),
                rng,
            );
            prop(
                bp,
                "hat brim",
                head,
                Solid::cone(
                    crown - Vec3::Y * head_r * 0.3,
                    crown - Vec3::Y * head_r * 0.25,
                    head_r * 1.6,
                    head_r * 1.6,
                ),
                rng,
            );
        }
        1 => {
            prop(
                bp,
                "helmet",
                head,
                Solid::cone(
                    head_centre + Vec3::Y * head_r * 0.1,
                    head_centre + Vec3::Y * head_r * 0.35,
                    head_r * 1.12,
                    head_r * 1.08,
                ),
                rng,
            );
        }
        2 => {
            prop(
                bp,
                "hair",
                head,
                Solid::cone(
                    head_centre + Vec3::new(0.0, head_r * 0.4, -head_r * 0.3),
                    head_centre + Vec3::new(0.0, -head_r * 0.8, -head_r * 0.6),
                    head_r * 0.9,
                    head_r * 0.5,
                ),
                rng,
            );
        }
        3 => {
            let c = bp.component("hood", colour(rng), 0.0);
            bp.add(
                head,
                c,
                Solid::cone(
                    head_centre + Vec3::new(0.0, head_r * 0.2, -head_r * 0.25),
                    head_centre + Vec3::new(0.0, -head_r * 0.2, -head_r * 0.35),
                    head_r * 1.15,
                    head_r * 1.1,
                ),
            );
        }
        _ => {}
    }
    if rng.chance(0.3) {
        let w = bp.bones[hands[1]].head;
        let blade = Vec3::new(0.0, -0.02 * b, 1.0).normalize();
        let len = b * rng.range(0.3, 0.6);
        prop(
            bp,
            "sword",
            hands[1],
            Solid::Box {
                centre: w + blade * len * 0.5 + Vec3::Y * -0.01 * b,
                axes: Mat3::from_cols(Vec3::X, blade.cross(Vec3::X).normalize(), blade),
                half: Vec3::new(0.006 * b, 0.025 * b, len * 0.5),
                round: 0.002 * b,
            },
            rng,
        );
    }
    if rng.chance(0.25) {
        let f = bp.bones[forearms[0]]
            .head
            .lerp(bp.bones[hands[0]].head, 0.5);
        prop(
            bp,
            "shield",
            forearms[0],
            Solid::cone(
                f + Vec3::new(0.02 * b, 0.0, 0.03 * b),
                f + Vec3::new(0.03 * b, 0.0, 0.035 * b),
                0.12 * b,
                0.12 * b,
            ),
            rng,
        );
    }
    if rng.chance(0.25) {
        let c = bp.bones[chest].head;
        prop(
            bp,
            "backpack",
            chest,
            boxed(
                c + Vec3::new(0.0, 0.0, -r_t * depth - 0.05 * b),
                Vec3::new(0.1 * b, 0.13 * b, 0.05 * b),
                0.015 * b,
            ),
            rng,
        );
    }
    if rng.chance(0.2) {
        let c = bp.bones[chest].head;
        prop(
            bp,
            "armour",
            chest,
            boxed(
                c + Vec3::new(0.0, 0.0, r_t * depth + 0.005 * b),
                Vec3::new(r_t * 0.9, r_t * 1.1, 0.015 * b),
                0.01 * b,
            ),
            rng,
        );
    }
    match rng.below(6) {
        0 => {
            // A skirt: panels on the hips and both thighs, one closed piece.
            let c = bp.component("skirt", colour(rng), 0.01 * b);
            let h = bp.bones[hips].head;
            bp.add(
                hips,
                c,
                Solid::cone(
                    h + Vec3::Y * 0.02 * b,
                    h - Vec3::Y * 0.12 * b,
                    r_t * 1.1,
                    r_t * 1.35,
                ),
            );
            for &t in &thighs {
                let a = bp.bones[t].head;
                bp.add(
                    t,
                    c,
                    Solid::cone(
                        a - Vec3::Y * 0.05 * b,
                        a - Vec3::Y * 0.2 * b,
                        r_leg * 1.6,
                        r_leg * 1.9,
                    ),
                );
            }
        }
        1 => {
            // A long coat to the shins.
            let c = bp.component("coat", colour(rng), 0.015 * b);
            for &j in &[chest, spine] {
                let a = bp.bones[j].head;
                bp.add(
                    j,
                    c,
                    Solid::cone(a, a - Vec3::Y * 0.15 * b, r_t * 1.12, r_t * 1.12)
                        .flattened(depth * 1.05, Vec3::Z),
                );
            }
            for &t in &thighs {
                let a = bp.bones[t].head;
                bp.add(
                    t,
                    c,
                    Solid::cone(a, a - Vec3::Y * 0.45 * leg, r_leg * 1.5, r_leg * 1.8),
                );
            }
        }
        2 => {
            // A cape from the shoulders down the back.
            let c = bp.component("cape", colour(rng), 0.0);
            let top = bp.bones[chest].head + Vec3::new(0.0, 0.08 * torso, -r_t * depth - 0.01 * b);
            bp.add(
                chest,
                c,
                boxed(
                    top - Vec3::Y * 0.2 * torso,
                    Vec3::new(shoulder * 0.9, 0.22 * torso, 0.006 * b),
                    0.003 * b,
                ),
            );
            let low = bp.bones[hips].head + Vec3::new(0.0, -0.2 * leg, -r_t * depth - 0.02 * b);
            bp.add(
                hips,
                c,
                boxed(
                    low,
                    Vec3::new(shoulder * 0.95, 0.25 * leg, 0.006 * b),
                    0.003 * b,
                ),
            );
        }
        _ => {}
    }
    if rng.chance(0.25) {
        for (&f, &s) in feet.iter().zip(&shins) {
            let a = bp.bones[f].head;
            let c = bp.component("boot", colour(rng), 0.01 * b);
            bp.add(
                s,
                c,
                Solid::cone(a + Vec3::Y * 0.12 * b, a, r_leg * 0.95, r_leg * 0.85),
            );
            bp.add(
                f,
                c,
                Solid::cone(
                    a,
                    a + Vec3::new(0.0, -0.015 * b, 0.11 * b),
                    r_leg * 0.8,
                    r_leg * 0.7,
                ),
            );
        }
    }
    if rng.chance(0.2) {
        for &h in &hands {
            let a = bp.bones[h].head;
            let elbow = bp.bones[bp.bones[h].parent.unwrap_or(h)].head;
            let tip = a + (a - elbow).normalize_or(Vec3::NEG_Y) * 0.05 * b;
            prop(
                bp,
                "glove",
                h,
                Solid::cone(a, tip, r_arm * 1.25, r_arm * 1.1),
                rng,
            );
        }
    }
}
