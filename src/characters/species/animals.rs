//! Bodies other than people: quadrupeds (some long-necked or winged), birds, fish, snakes and tentacled
//! creatures, many-legged crawlers.

use glam::Vec3;

use super::{Pieces, boxed, chain, colour};
use crate::characters::Style;
use crate::characters::build::Blueprint;
use crate::characters::shape::Solid;
use crate::math::Rng;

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
        let r = girth * 0.16;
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
    let root = bp.bone("Hips", None, pts[2]);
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
