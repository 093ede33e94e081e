//! The humanoid body: proportions from a small child to a giant, chibi heads, bellies, shoulders; T-, A-
//! or relaxed arms. Clothes and props are laid on by `outfit`.

use glam::Vec3;

use super::outfit::{Landmarks, dress};
use super::{Pieces, SKIN, chain};
use crate::characters::build::Blueprint;
use crate::characters::shape::Solid;
use crate::characters::{Pose, Style};
use crate::math::Rng;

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
    let landmarks = Landmarks {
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
    };
    dress(&mut bp, rng, &landmarks);
    bp
}
