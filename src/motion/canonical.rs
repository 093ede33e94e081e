//! One well-conditioned way to split handle transforms into global and local parts.
//!
//! `fit` gives each handle's world transform `W_k`; any global transform `G` splits them exactly as
//! `W_k = G ∘ L_k`. Taking `G` from the root handle alone (as the fit's own split does) is fragile: a root
//! with few vertices gets a poorly determined rotation, and every local term then carries the body's whole
//! travel in a spinning frame. Here `G` is the mass-weighted best rigid motion of all handle centres (the
//! body as a whole), so the global terms carry the travel and turn and the local terms stay small; handles
//! that hold almost no vertices follow `G` exactly (their motion is not determined by the mesh).

use glam::{Mat3, Vec3};

use super::handle_motion::{HandleFrame, HandleMotion, HandleRig};
use super::rotation::best_fit_rigid;
use crate::math::Rigid;

/// Handles holding less than this fraction of the total skin weight follow the global transform.
pub const MIN_MASS: f32 = 1e-3;

/// Each handle's share of the total (blended) weight.
pub fn handle_masses(rig: &HandleRig) -> Vec<f32> {
    let k = rig.handle_count();
    let mut m = vec![0.0f64; k];
    for v in 0..rig.vertex_count() {
        for (h, w) in rig.blend_row(v).iter().enumerate() {
            m[h] += *w as f64;
        }
    }
    let total: f64 = m.iter().sum::<f64>().max(1e-12);
    m.iter().map(|x| (x / total) as f32).collect()
}

/// The canonical split of world transforms `world` (one per handle).
pub fn canonical_frame(world: &[Rigid], handles: &[Vec3], masses: &[f32]) -> HandleFrame {
    let posed: Vec<Vec3> = world
        .iter()
        .zip(handles)
        .map(|(w, h)| w.apply(*h))
        .collect();
    let g = best_fit_rigid(handles, &posed, masses, None);
    let h0 = handles[0];
    let gi = g.inverse();
    let (mut local_rotation, mut local_translation) = (Vec::new(), Vec::new());
    for ((w, h), m) in world.iter().zip(handles).zip(masses) {
        if *m < MIN_MASS {
            local_rotation.push(Mat3::IDENTITY);
            local_translation.push(Vec3::ZERO);
        } else {
            let l = gi.then_after(w);
            local_rotation.push(l.rotation);
            local_translation.push(l.apply(*h) - *h);
        }
    }
    HandleFrame {
        local_translation,
        local_rotation,
        root_translation: g.apply(h0) - h0,
        root_rotation: g.rotation,
    }
}

/// A motion re-split canonically (the driven mesh is unchanged up to the handles under [`MIN_MASS`]).
pub fn canonicalize(motion: &HandleMotion, rig: &HandleRig) -> HandleMotion {
    let masses = handle_masses(rig);
    let mut out = HandleMotion::new(motion.handle_count, motion.fps);
    for f in 0..motion.frame_count() {
        let w = motion.frame(f).world_rigids(&rig.handles);
        out.push_frame(&canonical_frame(&w, &rig.handles, &masses));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::drive_motion;

    #[test]
    fn the_canonical_split_drives_the_same_mesh_and_keeps_local_terms_small() {
        // A banded rig whose root band is tiny, walking 3 units along +Z while turning.
        let rest: Vec<Vec3> = (0..200)
            .map(|i| {
                Vec3::new(
                    (i % 7) as f32 * 0.05,
                    i as f32 / 200.0,
                    (i % 5) as f32 * 0.05,
                )
            })
            .collect();
        let rig = HandleRig::banded(&rest, 5, 6.0);
        let mut m = HandleMotion::new(5, 20.0);
        for f in 0..10 {
            let mut fr = HandleFrame::rest(5);
            fr.root_rotation = Mat3::from_rotation_y(0.1 * f as f32);
            fr.root_translation = Vec3::new(0.0, 0.0, 0.3 * f as f32);
            fr.local_rotation[2] = Mat3::from_rotation_x(0.2);
            m.push_frame(&fr);
        }
        let c = canonicalize(&m, &rig);
        let (a, b) = (drive_motion(&rest, &rig, &m), drive_motion(&rest, &rig, &c));
        for (fa, fb) in a.iter().zip(&b) {
            for (p, q) in fa.iter().zip(fb) {
                assert!((*p - *q).length() < 1e-4, "{p} vs {q}");
            }
        }
        let last = c.frame(9);
        assert!(
            (last.root_translation.z - 2.7).abs() < 0.2,
            "{}",
            last.root_translation
        );
        assert!(last.local_translation.iter().all(|t| t.length() < 0.2));
    }
}
