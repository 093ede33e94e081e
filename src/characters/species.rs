//! Parametric bodies: each builder draws its proportions from the seed's generator and lays out bones
//! (named so `rig::semantics` finds their canonical slots) with solids on them. +Y up, facing +Z, the
//! character's left at +X, standing on y = 0.

use glam::{Mat3, Vec3};

use super::build::Blueprint;
use super::shape::Solid;
use super::{Pose, Style};
use crate::math::Rng;

const SKIN: [[f32; 4]; 5] = [
    [0.86, 0.70, 0.58, 1.0],
    [0.62, 0.45, 0.33, 1.0],
    [0.95, 0.80, 0.70, 1.0],
    [0.55, 0.68, 0.80, 1.0],
    [0.60, 0.78, 0.55, 1.0],
];

fn colour(rng: &mut Rng) -> [f32; 4] {
    [
        rng.range(0.15, 0.95),
        rng.range(0.15, 0.95),
        rng.range(0.15, 0.95),
        1.0,
    ]
}

/// The body's component, or (segmented style) a new closed piece for this bone.
struct Pieces {
    body: usize,
    segmented: bool,
    blend: f32,
    colour: [f32; 4],
}

impl Pieces {
    fn new(bp: &mut Blueprint, style: Style, blend: f32, colour: [f32; 4]) -> Self {
        let segmented = style == Style::Segmented;
        let body = bp.component("body", colour, if segmented { 0.0 } else { blend });
        Self {
            body,
            segmented,
            blend,
            colour,
        }
    }

    /// The component a solid of `joint` goes into.
    fn of(&self, bp: &mut Blueprint, joint: usize) -> usize {
        if !self.segmented {
            return self.body;
        }
        let name = format!("piece {}", bp.bones[joint].name);
        if let Some(c) = bp.components.iter().position(|c| c.name == name) {
            return c;
        }
        let shade = 0.8 + 0.2 * ((joint * 7 % 5) as f32 / 4.0);
        let [r, g, b, a] = self.colour;
        bp.component(name, [r * shade, g * shade, b * shade, a], self.blend * 0.3)
    }

    fn limb(&self, bp: &mut Blueprint, joint: usize, to: glam::Vec3, ra: f32, rb: f32) {
        let c = self.of(bp, joint);
        bp.limb(joint, c, to, ra, rb);
    }

    fn solid(&self, bp: &mut Blueprint, joint: usize, solid: Solid) {
        let c = self.of(bp, joint);
        bp.add(joint, c, solid);
    }
}

/// A chain of `n` bones from `from` to `to` (the last bone ends at `to`), radii tapering `r0 → r1`.
#[allow(clippy::too_many_arguments)]
fn chain(
    bp: &mut Blueprint,
    pieces: &Pieces,
    name: &str,
    parent: usize,
    points: &[Vec3],
    r0: f32,
    r1: f32,
    flat: Option<(f32, Vec3)>,
) -> Vec<usize> {
    let mut out = Vec::new();
    let mut prev = parent;
    let n = points.len() - 1;
    for i in 0..n {
        let j = bp.bone(format!("{name}{}", i + 1), Some(prev), points[i]);
        let t0 = i as f32 / n as f32;
        let t1 = (i + 1) as f32 / n as f32;
        let mut s = Solid::cone(
            points[i],
            points[i + 1],
            r0 + (r1 - r0) * t0,
            r0 + (r1 - r0) * t1,
        );
        if let Some((d, axis)) = flat {
            s = s.flattened(d, axis);
        }
        pieces.solid(bp, j, s);
        out.push(j);
        prev = j;
    }
    out
}

fn boxed(centre: Vec3, half: Vec3, round: f32) -> Solid {
    Solid::Box {
        centre,
        axes: Mat3::IDENTITY,
        half,
        round,
    }
}

/// A person: height from a small child to a giant, head from 0.5× to 2.5× (chibi), legs, limbs, belly
/// and shoulders varied; clothes and props as separate pieces.
pub fn humanoid(rng: &mut Rng, style: Style, pose: Pose) -> Blueprint {
    let mut bp = Blueprint::default();
    let b = rng.range(0.9, 2.4);
    let head_scale = match rng.below(10) {
        0 => rng.range(0.5, 0.8),
        1 | 2 => rng.range(1.6, 2.5),
        _ => rng.range(0.85, 1.3),
    };
    let head_r = b / 15.0 * head_scale;
    let leg = b * rng.range(0.36, 0.52) / head_scale.sqrt();
    let neck = b * 0.03;
    let torso = (b - leg - 2.0 * head_r - neck).max(b * 0.2);
    let thick = rng.range(0.7, 1.5);
    let girth = rng.range(0.8, 1.6);
    let shoulder = b * rng.range(0.09, 0.15) * if rng.chance(0.2) { 1.35 } else { 1.0 };
    let arm = b * rng.range(0.28, 0.4);
    let pieces = Pieces::new(&mut bp, style, 0.02 * b, SKIN[rng.below(SKIN.len())]);
    let ankle = 0.04 * b;
    let hips = bp.bone("Hips", None, Vec3::new(0.0, leg, 0.0));
    let spine = bp.bone("Spine", Some(hips), Vec3::new(0.0, leg + 0.3 * torso, 0.0));
    let chest = bp.bone(
        "Chest",
        Some(spine),
        Vec3::new(0.0, leg + 0.62 * torso, 0.0),
    );
    let neck_j = bp.bone("Neck", Some(chest), Vec3::new(0.0, leg + torso, 0.0));
    let head = bp.bone(
        "Head",
        Some(neck_j),
        Vec3::new(0.0, leg + torso + neck, 0.0),
    );
    let depth = 0.72;
    let r_t = 0.07 * b * girth;
    for (j, to, ra, rb) in [
        (hips, leg + 0.3 * torso, r_t, r_t * 0.92),
        (spine, leg + 0.62 * torso, r_t * 0.92, r_t),
        (chest, leg + torso, r_t, r_t * 0.55),
    ] {
        let a = bp.bones[j].head;
        pieces.solid(
            &mut bp,
            j,
            Solid::cone(a, Vec3::new(0.0, to, 0.0), ra, rb).flattened(depth, Vec3::Z),
        );
    }
    let top = bp.bones[head].head;
    pieces.limb(
        &mut bp,
        neck_j,
        top,
        0.025 * b * thick.sqrt(),
        0.025 * b * thick.sqrt(),
    );
    let head_centre = top + Vec3::Y * head_r * 0.95;
    pieces.solid(
        &mut bp,
        head,
        Solid::cone(
            head_centre,
            head_centre + Vec3::new(0.0, head_r * 0.25, 0.02 * b),
            head_r,
            head_r * 0.95,
        ),
    );
    if rng.chance(0.3) {
        // A belly, on the spine.
        let s = bp.bones[spine].head;
        pieces.solid(
            &mut bp,
            spine,
            Solid::cone(
                s + Vec3::new(0.0, -0.03 * b, 0.04 * b),
                s + Vec3::new(0.0, 0.03 * b, 0.04 * b),
                r_t * 1.25,
                r_t * 1.15,
            ),
        );
    }
    // Arms: T-pose (horizontal), A-pose (45° down) or relaxed (about 75° down, elbows a little bent).
    let down = match pose {
        Pose::T => 0.0f32,
        Pose::A => 45f32.to_radians(),
        Pose::Relaxed => rng.range(68.0, 80.0).to_radians(),
    };
    let r_arm = 0.024 * b * thick;
    let r_leg = 0.04 * b * thick;
    let mut hands = [0usize; 2];
    let mut forearms = [0usize; 2];
    let mut feet = [0usize; 2];
    let mut shins = [0usize; 2];
    let mut thighs = [0usize; 2];
    for (i, (side, sx)) in [("L", 1.0f32), ("R", -1.0f32)].into_iter().enumerate() {
        let sh_y = leg + 0.92 * torso;
        let clav = bp.bone(
            format!("Shoulder_{side}"),
            Some(chest),
            Vec3::new(sx * shoulder * 0.3, sh_y, 0.0),
        );
        let upper_at = Vec3::new(sx * shoulder, sh_y - 0.01 * b, 0.0);
        let ua = bp.bone(format!("UpperArm_{side}"), Some(clav), upper_at);
        let dir = Vec3::new(sx * down.cos(), -down.sin(), 0.0);
        let bend = if pose == Pose::Relaxed {
            Vec3::Z * 0.15
        } else {
            Vec3::ZERO
        };
        let elbow = upper_at + dir * arm * 0.45;
        let la = bp.bone(format!("LowerArm_{side}"), Some(ua), elbow);
        let wrist = elbow + (dir + bend).normalize() * arm * 0.4;
        let hand = bp.bone(format!("Hand_{side}"), Some(la), wrist);
        pieces.limb(&mut bp, clav, upper_at, r_t * 0.6, r_arm * 1.3);
        pieces.limb(&mut bp, ua, elbow, r_arm * 1.2, r_arm);
        pieces.limb(&mut bp, la, wrist, r_arm, r_arm * 0.8);
        let fingertips = wrist + (dir + bend).normalize() * arm * 0.18;
        pieces.solid(
            &mut bp,
            hand,
            Solid::cone(wrist, fingertips, r_arm * 0.95, r_arm * 0.7)
                .flattened(0.55, Vec3::Y.cross(dir).normalize_or(Vec3::Z)),
        );
        // Legs, slightly apart.
        let hx = sx * (0.05 * b * girth.sqrt()).max(r_leg * 1.1);
        let hip_at = Vec3::new(hx, leg - 0.02 * b, 0.0);
        let thigh = bp.bone(format!("UpperLeg_{side}"), Some(hips), hip_at);
        let knee = Vec3::new(hx * 1.05, 0.52 * leg, 0.01 * b);
        let shin = bp.bone(format!("LowerLeg_{side}"), Some(thigh), knee);
        let ankle_at = Vec3::new(hx * 1.1, ankle, 0.0);
        let foot = bp.bone(format!("Foot_{side}"), Some(shin), ankle_at);
        let toe_at = Vec3::new(hx * 1.1, 0.02 * b, 0.08 * b);
        let toes = bp.bone(format!("Toes_{side}"), Some(foot), toe_at);
        pieces.limb(&mut bp, thigh, knee, r_leg * 1.25, r_leg * 0.9);
        pieces.limb(&mut bp, shin, ankle_at, r_leg * 0.85, r_leg * 0.6);
        pieces.limb(&mut bp, foot, toe_at, r_leg * 0.6, r_leg * 0.5);
        pieces.limb(
            &mut bp,
            toes,
            toe_at + Vec3::Z * 0.04 * b,
            r_leg * 0.5,
            r_leg * 0.45,
        );
        hands[i] = hand;
        forearms[i] = la;
        feet[i] = foot;
        shins[i] = shin;
        thighs[i] = thigh;
    }
    // Pelvis across the hips.
    let (l, r) = (bp.bones[thighs[0]].head, bp.bones[thighs[1]].head);
    pieces.solid(&mut bp, hips, Solid::cone(l, r, r_leg * 1.3, r_leg * 1.3));
    if rng.chance(0.15) {
        let base = bp.bones[hips].head + Vec3::new(0.0, 0.0, -r_t * 0.8);
        let pts: Vec<Vec3> = (0..4)
            .map(|i| base + Vec3::new(0.0, -0.1 * b * i as f32 * 0.5, -0.12 * b * i as f32))
            .collect();
        chain(
            &mut bp,
            &pieces,
            "Tail",
            hips,
            &pts,
            r_t * 0.35,
            r_t * 0.12,
            None,
        );
    }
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
                &mut bp,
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
                &mut bp,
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
                &mut bp,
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
                &mut bp,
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
            &mut bp,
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
            &mut bp,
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
            &mut bp,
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
            &mut bp,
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
                &mut bp,
                "glove",
                h,
                Solid::cone(a, tip, r_arm * 1.25, r_arm * 1.1),
                rng,
            );
        }
    }
    bp
}

/// Four legs, a body, neck and head, a tail; sometimes a long neck or wings.
pub fn quadruped(rng: &mut Rng, style: Style) -> Blueprint {
    let mut bp = Blueprint::default();
    let s = rng.range(0.5, 2.5);
    let length = s * rng.range(0.8, 1.4);
    let leg = s * rng.range(0.35, 0.7);
    let girth = s * rng.range(0.12, 0.22);
    let pieces = Pieces::new(&mut bp, style, 0.04 * s, colour(rng));
    let y = leg + girth * 0.5;
    let hips = bp.bone("Hips", None, Vec3::new(0.0, y, -length * 0.5));
    let spine = bp.bone("Spine", Some(hips), Vec3::new(0.0, y, 0.0));
    let chest = bp.bone(
        "Chest",
        Some(spine),
        Vec3::new(0.0, y + 0.03 * s, length * 0.45),
    );
    pieces.limb(&mut bp, hips, Vec3::new(0.0, y, 0.0), girth, girth * 1.05);
    let ch = bp.bones[chest].head;
    pieces.limb(&mut bp, spine, ch, girth * 1.05, girth);
    let long_neck = rng.chance(0.25);
    let neck_len = s * if long_neck {
        rng.range(0.6, 1.2)
    } else {
        rng.range(0.2, 0.4)
    };
    let neck_end = ch + Vec3::new(0.0, neck_len * 0.8, neck_len * 0.6);
    let neck_pts = [ch, ch.lerp(neck_end, 0.5), neck_end];
    let necks = chain(
        &mut bp,
        &pieces,
        "Neck",
        chest,
        &neck_pts,
        girth * 0.6,
        girth * 0.4,
        None,
    );
    let head = bp.bone("Head", necks.last().copied(), neck_end);
    let head_len = s * rng.range(0.15, 0.35);
    pieces.limb(
        &mut bp,
        head,
        neck_end + Vec3::new(0.0, -head_len * 0.3, head_len),
        girth * 0.5,
        girth * 0.3,
    );
    pieces.limb(
        &mut bp,
        chest,
        ch + Vec3::Z * girth * 0.4,
        girth,
        girth * 0.8,
    );
    for (side, sx) in [("L", 1.0f32), ("R", -1.0f32)] {
        for (front, at, names) in [
            (true, ch, ["UpperArm", "LowerArm", "Hand"]),
            (false, bp.bones[hips].head, ["UpperLeg", "LowerLeg", "Foot"]),
        ] {
            let top = at + Vec3::new(sx * girth * 0.6, -girth * 0.3, 0.0);
            let knee = Vec3::new(
                top.x,
                leg * 0.5,
                top.z + if front { -0.03 * s } else { 0.05 * s },
            );
            let ankle = Vec3::new(top.x, 0.06 * leg, top.z);
            let parent = if front { chest } else { hips };
            let a = bp.bone(format!("{}_{side}", names[0]), Some(parent), top);
            let b = bp.bone(format!("{}_{side}", names[1]), Some(a), knee);
            let c = bp.bone(format!("{}_{side}", names[2]), Some(b), ankle);
            let r = girth * rng.range(0.25, 0.4);
            pieces.limb(&mut bp, a, knee, r * 1.3, r);
            pieces.limb(&mut bp, b, ankle, r, r * 0.75);
            pieces.limb(
                &mut bp,
                c,
                ankle + Vec3::new(0.0, -0.04 * leg, 0.04 * s),
                r * 0.8,
                r * 0.7,
            );
        }
    }
    let tail_len = s * rng.range(0.2, 0.9);
    let h = bp.bones[hips].head;
    let pts: Vec<Vec3> = (0..5)
        .map(|i| {
            h + Vec3::new(
                0.0,
                -(i as f32) * tail_len * 0.08,
                -(i as f32) * tail_len * 0.25,
            )
        })
        .collect();
    chain(
        &mut bp,
        &pieces,
        "Tail",
        hips,
        &pts,
        girth * 0.35,
        girth * 0.1,
        None,
    );
    if rng.chance(0.2) {
        wings(
            &mut bp,
            &pieces,
            chest,
            girth,
            s * rng.range(0.6, 1.2),
            false,
        );
    }
    bp
}

/// A pair of wings on `parent`: chains with wide, thin solids, named as arms (`as_arms`, a bird's) or
/// as parts without a canonical slot (a winged quadruped's, whose front legs are its arms).
fn wings(bp: &mut Blueprint, pieces: &Pieces, parent: usize, girth: f32, span: f32, as_arms: bool) {
    let at = bp.bones[parent].head + Vec3::Y * girth * 0.6;
    for (side, sx) in [("L", 1.0f32), ("R", -1.0f32)] {
        let pts = [
            at + Vec3::X * sx * girth * 0.5,
            at + Vec3::new(sx * span * 0.35, span * 0.1, -0.05 * span),
            at + Vec3::new(sx * span * 0.7, span * 0.05, -0.1 * span),
            at + Vec3::new(sx * span, 0.0, -0.15 * span),
        ];
        let names = if as_arms {
            ["UpperArm", "LowerArm", "Hand"]
        } else {
            ["1", "2", "3"]
        };
        let mut prev = parent;
        for i in 0..3 {
            let j = bp.bone(format!("Wing{}_{side}", names[i]), Some(prev), pts[i]);
            let w = span * (0.22 - 0.05 * i as f32);
            pieces.solid(
                bp,
                j,
                Solid::cone(pts[i], pts[i + 1], w, w * 0.8).flattened(0.08, Vec3::Y),
            );
            prev = j;
        }
    }
}

/// Two legs, a round body, a neck with a beaked head, wings and a tail fan.
pub fn bird(rng: &mut Rng, style: Style) -> Blueprint {
    let mut bp = Blueprint::default();
    let s = rng.range(0.3, 2.0);
    let leg = s * rng.range(0.25, 0.6);
    let girth = s * rng.range(0.15, 0.25);
    let pieces = Pieces::new(&mut bp, style, 0.03 * s, colour(rng));
    let y = leg + girth;
    let hips = bp.bone("Hips", None, Vec3::new(0.0, y, -girth * 0.3));
    let chest = bp.bone(
        "Chest",
        Some(hips),
        Vec3::new(0.0, y + girth * 0.3, girth * 0.5),
    );
    let ch = bp.bones[chest].head;
    pieces.limb(&mut bp, hips, ch, girth, girth * 0.9);
    let neck_end = ch + Vec3::new(0.0, s * rng.range(0.15, 0.5), girth * 0.4);
    let necks = chain(
        &mut bp,
        &pieces,
        "Neck",
        chest,
        &[ch, ch.lerp(neck_end, 0.5), neck_end],
        girth * 0.45,
        girth * 0.3,
        None,
    );
    let head = bp.bone("Head", necks.last().copied(), neck_end);
    pieces.solid(
        &mut bp,
        head,
        Solid::cone(
            neck_end,
            neck_end + Vec3::new(0.0, 0.0, girth * 0.3),
            girth * 0.42,
            girth * 0.38,
        ),
    );
    pieces.solid(
        &mut bp,
        head,
        Solid::cone(
            neck_end + Vec3::Z * girth * 0.5,
            neck_end + Vec3::new(0.0, -girth * 0.1, girth * rng.range(0.8, 1.6)),
            girth * 0.15,
            girth * 0.02,
        ),
    );
    for (side, sx) in [("L", 1.0f32), ("R", -1.0f32)] {
        let top = bp.bones[hips].head + Vec3::new(sx * girth * 0.5, -girth * 0.5, 0.0);
        let knee = Vec3::new(top.x, leg * 0.55, top.z + girth * 0.2);
        let ankle = Vec3::new(top.x, 0.04 * s, top.z);
        let a = bp.bone(format!("UpperLeg_{side}"), Some(hips), top);
        let b = bp.bone(format!("LowerLeg_{side}"), Some(a), knee);
        let c = bp.bone(format!("Foot_{side}"), Some(b), ankle);
        let r = girth * 0.12;
        pieces.limb(&mut bp, a, knee, r * 1.8, r);
        pieces.limb(&mut bp, b, ankle, r, r * 0.8);
        pieces.limb(
            &mut bp,
            c,
            ankle + Vec3::new(0.0, -0.03 * s, girth * 0.5),
            r,
            r * 0.6,
        );
    }
    wings(
        &mut bp,
        &pieces,
        chest,
        girth,
        s * rng.range(0.5, 1.3),
        true,
    );
    let h = bp.bones[hips].head;
    let tail = bp.bone("Tail", Some(hips), h - Vec3::Z * girth * 0.8);
    pieces.solid(
        &mut bp,
        tail,
        boxed(
            h - Vec3::Z * girth * 1.4,
            Vec3::new(girth * 0.6, girth * 0.05, girth * 0.6),
            girth * 0.03,
        ),
    );
    bp
}

/// A fish swimming along +Z: a chain of flattened spine solids, fins, a tail fin.
pub fn fish(rng: &mut Rng, style: Style) -> Blueprint {
    let mut bp = Blueprint::default();
    let length = rng.range(0.4, 3.0);
    let tall = length * rng.range(0.15, 0.4);
    let pieces = Pieces::new(&mut bp, style, 0.03 * length, colour(rng));
    let y = tall * 1.2;
    let n = 4;
    let pts: Vec<Vec3> = (0..=n)
        .map(|i| Vec3::new(0.0, y, length * (0.5 - i as f32 / n as f32)))
        .collect();
    let root = bp.bone("Hips", None, pts[0] - Vec3::Z * 0.01 * length);
    let spine = chain(
        &mut bp,
        &pieces,
        "Spine",
        root,
        &pts,
        tall * 0.5,
        tall * 0.12,
        Some((rng.range(0.3, 0.7), Vec3::X)),
    );
    let head = bp.bone("Head", Some(root), pts[0]);
    pieces.solid(
        &mut bp,
        head,
        Solid::cone(
            pts[0],
            pts[0] + Vec3::Z * length * 0.12,
            tall * 0.45,
            tall * 0.25,
        )
        .flattened(0.6, Vec3::X),
    );
    let last = *spine.last().unwrap_or(&root);
    let end = pts[n];
    let tail = bp.bone("Tail", Some(last), end);
    pieces.solid(
        &mut bp,
        tail,
        boxed(
            end - Vec3::Z * tall * 0.35,
            Vec3::new(0.01 * length, tall * 0.7, tall * 0.35),
            0.005 * length,
        ),
    );
    let mid = spine[n / 2];
    let m = bp.bones[mid].head;
    pieces.solid(
        &mut bp,
        mid,
        boxed(
            m + Vec3::Y * tall * 0.45,
            Vec3::new(0.01 * length, tall * 0.3, length * 0.12),
            0.005 * length,
        ),
    );
    for sx in [1.0f32, -1.0] {
        let p = bp.bones[spine[0]].head;
        pieces.solid(
            &mut bp,
            spine[0],
            Solid::cone(
                p + Vec3::X * sx * tall * 0.2,
                p + Vec3::new(sx * tall * 0.6, -tall * 0.2, -tall * 0.3),
                tall * 0.15,
                tall * 0.05,
            )
            .flattened(0.2, Vec3::Y),
        );
    }
    bp
}

/// A snake on the ground, or a creature hanging on tentacles.
pub fn serpent(rng: &mut Rng, style: Style) -> Blueprint {
    let mut bp = Blueprint::default();
    let pieces = Pieces::new(&mut bp, style, 0.03, colour(rng));
    if rng.chance(0.5) {
        let length = rng.range(1.0, 5.0);
        let r = length * rng.range(0.02, 0.05);
        let n = 10 + rng.below(7);
        let wave = rng.range(0.0, 0.15) * length;
        let pts: Vec<Vec3> = (0..=n)
            .map(|i| {
                let t = i as f32 / n as f32;
                Vec3::new(wave * (t * 9.0).sin(), r, length * (0.5 - t))
            })
            .collect();
        let root = bp.bone("Hips", None, pts[n / 3]);
        let head = bp.bone("Head", Some(root), pts[0]);
        pieces.solid(
            &mut bp,
            head,
            Solid::cone(pts[0], pts[0] + Vec3::Z * r * 2.5, r * 1.3, r * 0.7)
                .flattened(0.7, Vec3::Y),
        );
        chain(&mut bp, &pieces, "Tail", root, &pts[..], r, r * 0.25, None);
    } else {
        let s = rng.range(0.4, 2.0);
        let arms = 4 + rng.below(5);
        let body_y = s * rng.range(0.6, 1.0);
        let root = bp.bone("Hips", None, Vec3::new(0.0, body_y, 0.0));
        let head = bp.bone("Head", Some(root), Vec3::new(0.0, body_y + 0.25 * s, 0.0));
        pieces.solid(
            &mut bp,
            root,
            Solid::cone(
                Vec3::new(0.0, body_y, 0.0),
                Vec3::new(0.0, body_y + 0.3 * s, 0.0),
                0.28 * s,
                0.22 * s,
            ),
        );
        pieces.solid(
            &mut bp,
            head,
            Solid::cone(
                Vec3::new(0.0, body_y + 0.3 * s, 0.0),
                Vec3::new(0.0, body_y + 0.45 * s, 0.0),
                0.22 * s,
                0.1 * s,
            ),
        );
        for k in 0..arms {
            let a = k as f32 / arms as f32 * std::f32::consts::TAU;
            let out = Vec3::new(a.sin(), 0.0, a.cos());
            let pts: Vec<Vec3> = (0..5)
                .map(|i| {
                    let t = i as f32 / 4.0;
                    Vec3::new(0.0, body_y * (1.0 - t) + 0.03 * s * t, 0.0)
                        + out * (0.2 * s + 0.3 * s * t)
                })
                .collect();
            chain(
                &mut bp,
                &pieces,
                &format!("Tentacle{}_", k + 1),
                root,
                &pts,
                0.06 * s,
                0.015 * s,
                None,
            );
        }
    }
    bp
}

/// Six or eight legs on a segmented body: insects, spiders, crabs.
pub fn crawler(rng: &mut Rng, style: Style) -> Blueprint {
    let mut bp = Blueprint::default();
    let s = rng.range(0.3, 2.0);
    let pairs = 3 + rng.below(2);
    let body_y = s * rng.range(0.25, 0.5);
    let pieces = Pieces::new(&mut bp, style, 0.03 * s, colour(rng));
    let root = bp.bone("Hips", None, Vec3::new(0.0, body_y, 0.0));
    let chest = bp.bone("Chest", Some(root), Vec3::new(0.0, body_y, 0.3 * s));
    let head = bp.bone("Head", Some(chest), Vec3::new(0.0, body_y, 0.5 * s));
    pieces.solid(
        &mut bp,
        root,
        Solid::cone(
            Vec3::new(0.0, body_y, -0.35 * s),
            Vec3::new(0.0, body_y, 0.1 * s),
            0.25 * s,
            0.18 * s,
        )
        .flattened(0.6, Vec3::Y),
    );
    pieces.solid(
        &mut bp,
        chest,
        Solid::cone(
            Vec3::new(0.0, body_y, 0.15 * s),
            Vec3::new(0.0, body_y, 0.45 * s),
            0.15 * s,
            0.12 * s,
        )
        .flattened(0.7, Vec3::Y),
    );
    pieces.solid(
        &mut bp,
        head,
        Solid::cone(
            Vec3::new(0.0, body_y, 0.5 * s),
            Vec3::new(0.0, body_y, 0.62 * s),
            0.1 * s,
            0.07 * s,
        ),
    );
    for p in 0..pairs {
        let z = s * (0.35 - 0.25 * p as f32);
        for (side, sx) in [("L", 1.0f32), ("R", -1.0f32)] {
            let top = Vec3::new(sx * 0.12 * s, body_y, z);
            let knee = top + Vec3::new(sx * 0.3 * s, 0.25 * s, 0.0);
            let foot = Vec3::new(sx * 0.6 * s, 0.02 * s, z * 1.3);
            let pts = [top, knee, foot];
            chain(
                &mut bp,
                &pieces,
                &format!("Limb{}_{side}_", p + 1),
                if p == 0 { chest } else { root },
                &pts,
                0.035 * s,
                0.015 * s,
                None,
            );
        }
    }
    bp
}
