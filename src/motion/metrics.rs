//! Geometry figures of a motion: ARAP loss over mesh edges, vertex and handle speeds.

use glam::Vec3;

/// The paper's ARAP loss: for each frame, `Σ_edges (|e_n| − |e_rest|)²`; averaged over frames.
pub fn arap_loss(edges: &[[u32; 2]], rest: &[Vec3], frames: &[Vec<Vec3>]) -> f32 {
    if frames.is_empty() {
        return 0.0;
    }
    let len = |p: &[Vec3], e: &[u32; 2]| (p[e[0] as usize] - p[e[1] as usize]).length();
    let rest_len: Vec<f32> = edges.iter().map(|e| len(rest, e)).collect();
    let total: f64 = frames
        .iter()
        .map(|f| {
            edges
                .iter()
                .zip(&rest_len)
                .map(|(e, r)| ((len(f, e) - r) as f64).powi(2))
                .sum::<f64>()
        })
        .sum();
    (total / frames.len() as f64) as f32
}

/// An edge is torn when its length is beyond this ratio of its rest length, or below its inverse.
pub const TORN_RATIO: f32 = 1.5;

/// The share of `edges` torn (length ratio to the rest pose beyond [`TORN_RATIO`] or below its
/// inverse), averaged over frames: 0–1 % for real skinned motion, tens of percent where limbs detach.
/// Edges of zero rest length are left out.
pub fn torn_edges(edges: &[[u32; 2]], rest: &[Vec3], frames: &[Vec<Vec3>]) -> f32 {
    let len = |p: &[Vec3], e: &[u32; 2]| (p[e[0] as usize] - p[e[1] as usize]).length();
    let rest_len: Vec<f32> = edges.iter().map(|e| len(rest, e)).collect();
    let counted = rest_len.iter().filter(|r| **r > 1e-9).count();
    if frames.is_empty() || counted == 0 {
        return 0.0;
    }
    let torn: usize = frames
        .iter()
        .map(|f| {
            edges
                .iter()
                .zip(&rest_len)
                .filter(|(e, r)| {
                    if **r <= 1e-9 {
                        return false;
                    }
                    let q = len(f, e) / **r;
                    !(1.0 / TORN_RATIO..=TORN_RATIO).contains(&q)
                })
                .count()
        })
        .sum();
    torn as f32 / (counted * frames.len()) as f32
}

/// Mean vertex speed (units per second) between consecutive frames; one value per frame gap.
pub fn vertex_speeds(frames: &[Vec<Vec3>], fps: f32) -> Vec<f32> {
    frames
        .windows(2)
        .map(|w| {
            let n = w[0].len().max(1) as f32;
            w[0].iter()
                .zip(&w[1])
                .map(|(a, b)| (*b - *a).length())
                .sum::<f32>()
                / n
                * fps
        })
        .collect()
}

/// Speed of each of a set of tracked points (handle centres, say): `speeds[f][k]`, one row per frame gap.
pub fn point_speeds(tracks: &[Vec<Vec3>], fps: f32) -> Vec<Vec<f32>> {
    tracks
        .windows(2)
        .map(|w| {
            w[0].iter()
                .zip(&w[1])
                .map(|(a, b)| (*b - *a).length() * fps)
                .collect()
        })
        .collect()
}

/// Mean vertex distance between two sequences of posed frames.
pub fn mean_vertex_distance(a: &[Vec<Vec3>], b: &[Vec<Vec3>]) -> f32 {
    let mut sum = 0.0f64;
    let mut n = 0usize;
    for (fa, fb) in a.iter().zip(b) {
        for (p, q) in fa.iter().zip(fb) {
            sum += (*p - *q).length() as f64;
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { (sum / n as f64) as f32 }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat3, Quat};

    #[test]
    fn rigid_motion_has_zero_arap_and_known_speed() {
        let rest = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let edges = [[0, 1], [1, 2], [0, 2]];
        let r = Mat3::from_quat(Quat::from_rotation_y(0.8));
        let frames: Vec<Vec<Vec3>> = (0..5)
            .map(|i| rest.iter().map(|p| r * *p + Vec3::Z * i as f32).collect())
            .collect();
        assert!(arap_loss(&edges, &rest, &frames) < 1e-10);
        let stretched = vec![vec![Vec3::ZERO, Vec3::X * 2.0, Vec3::Y]];
        // Edge 0–1 grows by 1, edge 1–2 from √2 to √5.
        let expect = 1.0 + (5f32.sqrt() - 2f32.sqrt()).powi(2);
        assert!((arap_loss(&edges, &rest, &stretched) - expect).abs() < 1e-5);
        let s = vertex_speeds(&frames, 20.0);
        assert_eq!(torn_edges(&edges, &rest, &frames), 0.0);
        // Edge 0–1 doubles (torn), 1–2 grows by √5/√2 ≈ 1.58 (torn), 0–2 stays: 2 of 3.
        assert!((torn_edges(&edges, &rest, &stretched) - 2.0 / 3.0).abs() < 1e-6);
        let shrunk = vec![vec![Vec3::ZERO, Vec3::X * 0.7, Vec3::Y]];
        // 0–1 at 0.7 is inside 1/1.5 ≈ 0.667; 1–2 at |(−0.7,1)|/√2 ≈ 0.86: none torn.
        assert_eq!(torn_edges(&edges, &rest, &shrunk), 0.0);
        assert!(s.iter().all(|v| (v - 20.0).abs() < 1e-4));
    }
}
