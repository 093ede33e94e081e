//! Left and right made one: a body that is its own mirror image gets the same weights on both sides.
//!
//! The network reads each side on its own, so the two sides of a symmetric body come out rigged
//! differently (on the held-out humanoids its left foot slot holds 0.82 of the left foot, its right
//! 0.71: `docs/EVAL.md`, session 34), and the same motion bends one leg otherwise than the other.
//! Where a vertex has a mirror image across the body's middle plane, its canonical slots' weights
//! become the mean of its own and its image's with left and right swapped, as an artist mirrors vertex
//! groups in Blender. Free handles (a prop, hair) keep theirs: they have no side to swap.

use glam::Vec3;

/// A vertex's image lies within this distance (heights) of another vertex, or it has none.
const TOLERANCE: f32 = 0.015;
/// The canonical slots (hips … foot R) that are mirrored.
const SLOTS: usize = 17;

/// The slot on the other side: upper arm, forearm and hand L ↔ R, thigh, shin and foot L ↔ R.
pub fn other_side(slot: usize) -> usize {
    match slot {
        5..=7 => slot + 3,
        8..=10 => slot - 3,
        11..=13 => slot + 3,
        14..=16 => slot - 3,
        _ => slot,
    }
}

/// For every vertex, the vertex nearest its image through the plane `x = middle`, if within
/// [`TOLERANCE`].
pub fn images(positions: &[Vec3], middle: f32) -> Vec<Option<u32>> {
    let cell = |p: Vec3| (p / TOLERANCE).floor().as_ivec3();
    let mut grid: std::collections::HashMap<glam::IVec3, Vec<u32>> = Default::default();
    for (i, &p) in positions.iter().enumerate() {
        grid.entry(cell(p)).or_default().push(i as u32);
    }
    positions
        .iter()
        .map(|&p| {
            let image = Vec3::new(2.0 * middle - p.x, p.y, p.z);
            let c = cell(image);
            let mut best: Option<(f32, u32)> = None;
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        let Some(near) = grid.get(&(c + glam::IVec3::new(dx, dy, dz))) else {
                            continue;
                        };
                        for &j in near {
                            let d = positions[j as usize].distance(image);
                            if d <= TOLERANCE && best.is_none_or(|(b, _)| d < b) {
                                best = Some((d, j));
                            }
                        }
                    }
                }
            }
            best.map(|(_, j)| j)
        })
        .collect()
}

/// A body is its own mirror image when at least this share of its vertices has an image. At 0.8 the
/// mechs George and Enemy_Flying (81–85 %) were made one, their own skins' joints went onto other
/// handles, and they fell over more (`docs/EVAL.md`, session 34).
pub const SYMMETRIC: f32 = 0.9;

/// The plane `x = middle` through which the most of `positions` have an image, of the box's middle,
/// the mean and the median `x`, with those images; `None` when none gives [`SYMMETRIC`] of them one.
pub fn plane(positions: &[Vec3]) -> Option<(f32, Vec<Option<u32>>)> {
    if positions.is_empty() {
        return None;
    }
    let (lo, hi) =
        (positions.iter()).fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.x), b.max(p.x)));
    let mut x: Vec<f32> = positions.iter().map(|p| p.x).collect();
    x.sort_by(f32::total_cmp);
    let mean = x.iter().sum::<f32>() / x.len() as f32;
    [0.5 * (lo + hi), mean, x[x.len() / 2]]
        .into_iter()
        .map(|m| (m, images(positions, m)))
        .filter(|(_, i)| share(i) >= SYMMETRIC)
        .max_by(|a, b| share(&a.1).total_cmp(&share(&b.1)))
}

/// The share of the vertices that have an image.
fn share(images: &[Option<u32>]) -> f32 {
    images.iter().filter(|i| i.is_some()).count() as f32 / images.len().max(1) as f32
}

/// Mirrors the canonical slots' weights in `weights` (`V × k`) onto each vertex's image (`images`, of
/// [`images`] or [`plane`]); each row keeps its sum and its free handles' weights. Returns the share of
/// the vertices that have an image and the weight moved (unnormalised); nothing changes below
/// [`SYMMETRIC`] or on a network of fewer handles than the canonical slots.
pub fn symmetrize(weights: &mut [f32], k: usize, images: &[Option<u32>]) -> (f32, f64) {
    let n = images.len();
    if k < SLOTS || weights.len() != n * k || n == 0 {
        return (0.0, 0.0);
    }
    let share = share(images);
    // An image here and there on a body that is no mirror image is a coincidence, not its other side.
    if share < SYMMETRIC {
        return (share, 0.0);
    }
    let before = weights.to_vec();
    let mut moved = 0.0f64;
    for (v, image) in images.iter().enumerate() {
        let Some(m) = image.map(|m| m as usize) else {
            continue;
        };
        let own = &before[v * k..v * k + SLOTS];
        let theirs = &before[m * k..m * k + SLOTS];
        let (own_sum, their_sum) = (own.iter().sum::<f32>(), theirs.iter().sum::<f32>());
        if own_sum <= 0.0 || their_sum <= 0.0 {
            continue;
        }
        // Both as shares of the row's canonical weight, so a vertex keeps what its free handles hold.
        let row = &mut weights[v * k..v * k + SLOTS];
        for (s, w) in row.iter_mut().enumerate() {
            *w = 0.5 * own_sum * (own[s] / own_sum + theirs[other_side(s)] / their_sum);
            moved += 0.5 * (*w - own[s]).abs() as f64;
        }
    }
    (share, moved)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mirrored_vertices_get_one_rig_with_sides_swapped_and_free_handles_kept() {
        let k = 20;
        // Five pairs of mirror images through x = 0.1, then one vertex with none.
        let mut positions: Vec<Vec3> = (0..5)
            .flat_map(|i| {
                let y = 0.1 * i as f32;
                [Vec3::new(0.3, y, 0.0), Vec3::new(-0.1, y, 0.0)]
            })
            .collect();
        positions.push(Vec3::new(0.25, -0.3, 0.1));
        let found = images(&positions, 0.1);
        assert_eq!(&found[..2], [Some(1), Some(0)]);
        assert_eq!(found[10], None);
        assert!(plane(&positions).is_some_and(|(m, _)| (m - 0.1).abs() < 1e-5));
        let mut w = vec![0.0; positions.len() * k];
        for v in 0..positions.len() {
            w[v * k] = 1.0;
        }
        // Left: mostly hand L, a little forearm L; right: all hand R, and a free handle.
        w[0] = 0.0;
        w[7] = 0.8;
        w[6] = 0.2;
        w[k] = 0.0;
        w[k + 10] = 0.5;
        w[k + 18] = 0.5;
        let without = w.clone();
        let (share, moved) = symmetrize(&mut w, k, &found);
        assert!((share - 10.0 / 11.0).abs() < 1e-6);
        // 0.1 went from forearm to hand on the left, 0.05 from hand to forearm on the right.
        assert!((moved - 0.15).abs() < 1e-6, "{moved}");
        let near = |a: f32, b: f32| (a - b).abs() < 1e-6;
        assert!(near(w[7], 0.9) && near(w[6], 0.1), "{:?}", &w[..k]);
        assert!(near(w[k + 10], 0.45) && near(w[k + 9], 0.05));
        assert!(near(w[k + 18], 0.5), "the free handle keeps its weight");
        assert_eq!(
            &w[2 * k..],
            &without[2 * k..],
            "the same on both sides: no change"
        );
        for v in 0..positions.len() {
            let sum = |x: &[f32]| x[v * k..(v + 1) * k].iter().sum::<f32>();
            assert!(near(sum(&w), sum(&without)));
        }
        let swapped: Vec<usize> = (0..17).map(|s| other_side(other_side(s))).collect();
        assert_eq!(swapped, (0..17).collect::<Vec<_>>());
    }

    #[test]
    fn a_body_that_is_no_mirror_image_keeps_its_weights() {
        let k = 18;
        // Two of five vertices have an image: a coincidence.
        let positions = [
            Vec3::new(0.2, 0.0, 0.0),
            Vec3::new(-0.2, 0.0, 0.0),
            Vec3::new(0.4, 0.3, 0.0),
            Vec3::new(0.1, 0.6, 0.2),
            Vec3::new(0.3, 0.9, -0.1),
        ];
        assert!(plane(&positions).is_none());
        let mut w: Vec<f32> = (0..positions.len() * k).map(|i| (i % 7) as f32).collect();
        let without = w.clone();
        let (share, moved) = symmetrize(&mut w, k, &images(&positions, 0.0));
        assert!(share < SYMMETRIC && moved == 0.0);
        assert_eq!(w, without);
    }
}
