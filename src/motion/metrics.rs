//! Geometry figures of a motion: ARAP loss over mesh edges, torn edges, pieces that part, vertex and
//! handle speeds.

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
    fn contacts_see_pieces_come_apart_and_ignore_one_piece() {
        // Two pieces touching at x = 1 (a forearm and its hand), and a far piece that touches nothing.
        let rest = vec![
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 0.0),
            Vec3::new(1.005, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(9.0, 0.0, 0.0),
        ];
        let piece = [0, 0, 1, 1, 2];
        let c = Contacts::new(&rest, &piece, 0.01);
        assert_eq!(c.len(), 2, "vertex 1 with 2 and back");
        let mut moved = rest.clone();
        assert_eq!(c.parted(std::slice::from_ref(&moved), 0.05), 0.0);
        moved[2].y += 0.2;
        moved[3].y += 0.2;
        assert_eq!(c.parted(&[rest.clone(), moved], 0.05), 0.5);
        assert!(Contacts::new(&rest, &[0; 5], 0.01).is_empty());
    }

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

/// Where separate pieces of a mesh touch in the rest pose: one pair per vertex, its nearest vertex of
/// another piece within the radius. Torn edges cannot see a hand that comes off its forearm when the
/// two are separate pieces; these pairs can.
#[derive(Clone, Debug, Default)]
pub struct Contacts {
    pairs: Vec<[u32; 2]>,
}

impl Contacts {
    /// `piece` gives each vertex of `rest` its piece (connected component).
    pub fn new(rest: &[Vec3], piece: &[u32], radius: f32) -> Self {
        let mut pairs = Vec::new();
        if radius <= 0.0 || !radius.is_finite() || rest.len() != piece.len() {
            return Self { pairs };
        }
        let cell = |p: Vec3| (p / radius).floor().as_ivec3();
        let mut grid: std::collections::HashMap<glam::IVec3, Vec<u32>> = Default::default();
        for (v, p) in rest.iter().enumerate() {
            grid.entry(cell(*p)).or_default().push(v as u32);
        }
        for (v, p) in rest.iter().enumerate() {
            let c = cell(*p);
            let mut best: Option<(f32, u32)> = None;
            for dz in -1..=1 {
                for dy in -1..=1 {
                    for dx in -1..=1 {
                        for &u in grid
                            .get(&(c + glam::IVec3::new(dx, dy, dz)))
                            .into_iter()
                            .flatten()
                        {
                            if piece[u as usize] == piece[v] {
                                continue;
                            }
                            let d = (rest[u as usize] - *p).length();
                            if d <= radius && best.is_none_or(|(b, _)| d < b) {
                                best = Some((d, u));
                            }
                        }
                    }
                }
            }
            if let Some((_, u)) = best {
                pairs.push([v as u32, u]);
            }
        }
        Self { pairs }
    }

    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// `[vertex, its nearest vertex of another piece]`.
    pub fn pairs(&self) -> &[[u32; 2]] {
        &self.pairs
    }

    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// The share of contacts that end more than `gap` apart (mean over frames): pieces come apart.
    pub fn parted(&self, frames: &[Vec<Vec3>], gap: f32) -> f32 {
        if self.pairs.is_empty() || frames.is_empty() {
            return 0.0;
        }
        let apart: usize = frames
            .iter()
            .map(|f| {
                self.pairs
                    .iter()
                    .filter(|[a, b]| (f[*a as usize] - f[*b as usize]).length() > gap)
                    .count()
            })
            .sum();
        apart as f32 / (self.pairs.len() * frames.len()) as f32
    }
}
