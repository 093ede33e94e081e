//! Features of a vertex that change little when the body bends: how far along the surface it lies from
//! the body's middle, how far on average from everywhere else, how far from the ground. (The distance in
//! heights scales with the posed body's height, and the ground moves when a foot lifts or the body
//! kneels; the rest are distances along the surface, which bending keeps.)
//!
//! Positions and normals say where a vertex sits in the normalised box, and three edge convolutions see
//! only its neighbourhood, so an arm hanging beside the body, where the training bodies have hips and
//! thighs, becomes thigh (the Knight's arm handles held 0 % of its vertices, `docs/EVAL.md` session 22).
//! Along the surface a hanging hand is as far from the chest as a raised one: the distance runs through
//! the shoulder; and it is far from the ground, which a thigh beside it is not (the path runs up the arm
//! and down the leg). Separate pieces (a helmet, a sleeve, a mech's plates) are joined to the nearest other
//! piece by the gap between them, so every vertex has a finite distance.

use glam::Vec3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::graph::MeshGraph;

/// Features per vertex: distance from the middle over the largest such distance, the average distance
/// over its mean minus 1, the distance from the middle in heights, and the distance from the ground (the
/// lowest vertices) over the largest such distance.
pub const INTRINSIC_FEATURES: usize = 4;

/// Vertices this close to the lowest one (in heights) are the ground the last feature starts from.
const GROUND: f32 = 0.02;

/// Sources of the average distance, picked far apart: the average over 16 is within a few per cent of
/// the average over all vertices on our bodies, at 16 shortest-path searches.
const SOURCES: usize = 16;

/// `V × INTRINSIC_FEATURES`, row-major (see [`INTRINSIC_FEATURES`]).
pub fn intrinsic_features(graph: &MeshGraph) -> Vec<f32> {
    let n = graph.vertex_count();
    if n == 0 {
        return Vec::new();
    }
    let surface = graph.surface();
    let sources = spread_sources(&graph.positions, SOURCES.min(n));
    let runs = crate::parallel::split_over_cores(sources.len(), |range| {
        range
            .map(|i| surface.distances_from(&sources[i..i + 1]))
            .collect::<Vec<_>>()
    });
    let mut average = vec![0.0f64; n];
    for part in runs {
        for d in part.unwrap_or_else(|e| std::panic::resume_unwind(e)) {
            average
                .iter_mut()
                .zip(&d)
                .for_each(|(a, d)| *a += *d as f64);
        }
    }
    average.iter_mut().for_each(|a| *a /= sources.len() as f64);
    let middle = (0..n)
        .min_by(|&a, &b| average[a].total_cmp(&average[b]))
        .unwrap_or(0);
    let from_middle = surface.distances_from(&[middle as u32]);
    let farthest = from_middle.iter().copied().fold(0.0f32, f32::max).max(1e-6);
    let lowest = graph
        .positions
        .iter()
        .map(|p| p.y)
        .fold(f32::INFINITY, f32::min);
    let ground: Vec<u32> = (0..n as u32)
        .filter(|&v| graph.positions[v as usize].y <= lowest + GROUND)
        .collect();
    let from_ground = surface.distances_from(&ground);
    let highest = from_ground.iter().copied().fold(0.0f32, f32::max).max(1e-6);
    let mean = (average.iter().sum::<f64>() / n as f64).max(1e-9);
    (0..n)
        .flat_map(|v| {
            [
                from_middle[v] / farthest,
                (average[v] / mean - 1.0) as f32,
                from_middle[v],
                from_ground[v] / highest,
            ]
        })
        .collect()
}

/// `count` vertices picked far apart in space (farthest-point sampling from the lowest-numbered
/// vertex): only where the averages come from, so space is good enough and costs no search.
fn spread_sources(p: &[Vec3], count: usize) -> Vec<u32> {
    let mut picked = vec![0u32];
    let mut nearest: Vec<f32> = p.iter().map(|q| (*q - p[0]).length_squared()).collect();
    while picked.len() < count {
        let (next, _) = nearest
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        picked.push(next as u32);
        for (d, q) in nearest.iter_mut().zip(p) {
            *d = d.min((*q - p[next]).length_squared());
        }
    }
    picked
}

/// The graph's edges with their lengths (CSR), and the links that join its separate pieces.
#[derive(Debug)]
pub struct Surface {
    offsets: Vec<u32>,
    adjacent: Vec<u32>,
    length: Vec<f32>,
}

impl Surface {
    pub(super) fn of(graph: &MeshGraph) -> Self {
        let (n, m) = (graph.vertex_count(), graph.max_neighbors);
        let p = &graph.positions;
        let mut edges: Vec<[u32; 2]> = (0..n)
            .flat_map(|v| {
                graph.neighbors[v * m + 1..(v + 1) * m]
                    .iter()
                    .filter(move |&&u| u as usize != v)
                    .map(move |&u| [v as u32, u])
            })
            .collect();
        edges.extend(joining_links(p, &edges));
        // Both directions, once each: the padded table keeps only the nearest of a fan's neighbours.
        let mut pairs: Vec<(u32, u32)> =
            edges.iter().flat_map(|&[a, b]| [(a, b), (b, a)]).collect();
        pairs.sort_unstable();
        pairs.dedup();
        let (offsets, adjacent) = crate::mesh::bucketed(n, || pairs.iter().copied());
        let mut length = Vec::with_capacity(adjacent.len());
        for v in 0..n {
            for &u in &adjacent[offsets[v] as usize..offsets[v + 1] as usize] {
                length.push((p[u as usize] - p[v]).length());
            }
        }
        Self {
            offsets,
            adjacent,
            length,
        }
    }

    /// The vertices `v` is linked to: its edges, and the links across gaps.
    pub fn adjacent(&self, v: usize) -> &[u32] {
        &self.adjacent[self.offsets[v] as usize..self.offsets[v + 1] as usize]
    }

    /// Shortest-path distances from the nearest of `sources` (every vertex is reached: the pieces are
    /// joined).
    pub fn distances_from(&self, sources: &[u32]) -> Vec<f32> {
        let n = self.offsets.len() - 1;
        let mut dist = vec![f32::INFINITY; n];
        let mut heap = BinaryHeap::new();
        for &s in sources {
            dist[s as usize] = 0.0;
            // Non-negative floats order as their bits.
            heap.push(Reverse((0u32, s)));
        }
        while let Some(Reverse((bits, v))) = heap.pop() {
            let d = f32::from_bits(bits);
            if d > dist[v as usize] {
                continue;
            }
            let (lo, hi) = (
                self.offsets[v as usize] as usize,
                self.offsets[v as usize + 1] as usize,
            );
            for (&u, &l) in self.adjacent[lo..hi].iter().zip(&self.length[lo..hi]) {
                let next = d + l;
                if next < dist[u as usize] {
                    dist[u as usize] = next;
                    heap.push(Reverse((next.to_bits(), u)));
                }
            }
        }
        dist.iter_mut()
            .filter(|d| !d.is_finite())
            .for_each(|d| *d = 0.0);
        dist
    }
}

/// Links that make one piece of the graph (Borůvka's rounds: each group of joined pieces but the largest
/// linked by its shortest gap to another group, until one group is left; the largest is reached from the
/// others, and its vertices, most of the graph, are never searched from).
fn joining_links(p: &[Vec3], edges: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let n = p.len();
    let mut links: Vec<[u32; 2]> = Vec::new();
    loop {
        let all: Vec<[u32; 2]> = edges.iter().chain(&links).copied().collect();
        let (group, count) = crate::mesh::components(n, &all);
        if count <= 1 {
            return links;
        }
        let mut size = vec![0usize; count];
        group.iter().for_each(|&g| size[g as usize] += 1);
        let largest = (0..count).max_by_key(|&g| size[g]).unwrap_or(0) as u32;
        // Each vertex's nearest vertex of another group, split over the cores.
        let nearest = crate::parallel::split_over_cores(n, |range| {
            range
                .map(|v| {
                    let mut best = (f32::INFINITY, u32::MAX);
                    if group[v] == largest {
                        return best;
                    }
                    for (u, q) in p.iter().enumerate() {
                        if group[u] != group[v] {
                            let d = (*q - p[v]).length_squared();
                            if d < best.0 {
                                best = (d, u as u32);
                            }
                        }
                    }
                    best
                })
                .collect::<Vec<_>>()
        });
        let mut shortest = vec![(f32::INFINITY, [0u32; 2]); count];
        let mut v = 0usize;
        for part in nearest {
            for (d, u) in part.unwrap_or_else(|e| std::panic::resume_unwind(e)) {
                let g = group[v] as usize;
                if d < shortest[g].0 {
                    shortest[g] = (d, [v as u32, u]);
                }
                v += 1;
            }
        }
        let before = links.len();
        links.extend(
            shortest
                .iter()
                .filter(|(d, _)| d.is_finite())
                .map(|&(_, l)| l),
        );
        if links.len() == before {
            // No gap was measurable (coordinates that overflow): the pieces stay apart.
            return links;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::shapes::capsule_between as piece;

    #[test]
    fn a_hanging_hand_is_far_from_the_middle_and_pieces_are_joined() {
        // A torso, a shoulder and an arm hanging beside the torso, each its own piece touching the
        // next, and a separate ball under the torso that touches nothing.
        let mut mesh = piece(Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.0, 0.2, 0.0), 0.15);
        for (a, b, r) in [
            (Vec3::new(0.0, 0.95, 0.0), Vec3::new(0.3, 0.95, 0.0), 0.05),
            (Vec3::new(0.3, 0.95, 0.0), Vec3::new(0.3, 0.3, 0.0), 0.05),
            (Vec3::new(0.0, 0.1, 0.0), Vec3::new(0.0, 0.05, 0.0), 0.03),
        ] {
            mesh.append(piece(a, b, r));
        }
        let (graph, norm) = MeshGraph::of_test_mesh(&mesh);
        let f = intrinsic_features(&graph);
        assert_eq!(f.len(), graph.vertex_count() * INTRINSIC_FEATURES);
        assert!(f.iter().all(|x| x.is_finite()));
        // Every vertex is reached (an unreached one would read 0 from the middle): one piece at last.
        let at_zero = (0..graph.vertex_count())
            .filter(|&v| f[v * INTRINSIC_FEATURES] == 0.0)
            .count();
        assert_eq!(at_zero, 1, "only the middle is at distance 0");
        let at = |p: Vec3, column: usize| {
            let v = graph.nearest(norm.apply(&[p])[0]);
            f[v * INTRINSIC_FEATURES + column]
        };
        let (hand, hip, chest) = (
            Vec3::new(0.3, 0.25, 0.0),
            Vec3::new(0.15, 0.35, 0.0),
            Vec3::new(0.15, 0.7, 0.0),
        );
        // The hand is beside the hip in space; along the surface it is the far end of the body.
        assert!(at(hand, 0) > 0.8, "hand {}", at(hand, 0));
        assert!(at(hip, 0) < 0.6 * at(hand, 0), "hip {}", at(hip, 0));
        // The separate ball is reached through its gap.
        let ball = at(Vec3::new(0.0, 0.02, 0.0), 2);
        assert!(ball > 0.05 && ball.is_finite(), "ball {ball}");
        // The average distance is highest at the ends.
        assert!(
            at(hand, 1) > at(chest, 1) + 0.2,
            "{} vs {}",
            at(hand, 1),
            at(chest, 1)
        );
        // From the ground (the ball's bottom), the hand is past the hip: up the torso and down the arm.
        assert!(
            at(hand, 3) > at(hip, 3) + 0.3,
            "{} vs {}",
            at(hand, 3),
            at(hip, 3)
        );
    }
}
