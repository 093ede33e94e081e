//! Neighbour tables that reach further along the surface than a vertex's own ring.
//!
//! Three edge convolutions over the mesh's edges see three rings around a vertex — on a 5,000-vertex
//! body a few hundredths of its height — so the network tells the parts apart mostly by where a vertex
//! sits in the normalised box, not by the shape around it: an arm hanging beside the body sits where
//! training bodies have thighs, and becomes thigh. A unit with reach `r` takes its neighbours from the
//! geodesic shell between `r / 2` and `r` (shortest paths over the mesh's edges, so a hanging hand does
//! not see the thigh it touches in space), spread apart by farthest-point picking: the same `M` slots,
//! the same cost per unit, and a receptive field of `r₁ + r₂ + …` of the height. (Session 22's candidate
//! with it did not fix the Knight's hanging arms: `docs/EVAL.md`.)

use glam::Vec3;
use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::graph::MeshGraph;

/// The `V × M` table of the graph's vertices' neighbours at geodesic distance `radius / 2 … radius`
/// (normalised units: the body's height is 1): slot 0 the vertex itself, then up to `M − 1` vertices of
/// the shell picked far apart, short rows repeating the vertex. A vertex whose piece ends before the
/// shell takes the farthest vertices it reaches; `radius ≤ 0` gives the graph's own ring table.
///
/// The search runs on patches a quarter of the reach wide (the vertices of one grid cell joined by edges
/// inside it, so a patch never spans two pieces that touch), and every vertex of a patch shares its
/// shell: a 5,000-vertex graph's tables then cost milliseconds, not a Dijkstra search per vertex.
pub fn reach_table(graph: &MeshGraph, radius: f32) -> Vec<u32> {
    if radius <= 0.0 || !radius.is_finite() {
        return graph.neighbors.clone();
    }
    let (n, m) = (graph.vertex_count(), graph.max_neighbors);
    let patches = Patches::of(graph, radius / 4.0);
    let shells = crate::parallel::split_over_cores(patches.count(), |range| {
        let mut search = Search::new(patches.count());
        range
            .map(|c| search.shell_of(&patches, c, radius, m - 1))
            .collect::<Vec<_>>()
    });
    let mut shell_of_patch = Vec::with_capacity(patches.count());
    for part in shells {
        shell_of_patch.extend(part.unwrap_or_else(|e| std::panic::resume_unwind(e)));
    }
    let mut table = Vec::with_capacity(n * m);
    for v in 0..n {
        let start = table.len();
        table.push(v as u32);
        table.extend(
            shell_of_patch[patches.of_vertex[v] as usize]
                .iter()
                .map(|&c| patches.representative[c as usize])
                .filter(|&u| u as usize != v),
        );
        table.resize(start + m, v as u32);
    }
    table
}

/// The graph's vertices grouped into small connected patches, with the patches' own graph.
struct Patches {
    of_vertex: Vec<u32>,
    centre: Vec<Vec3>,
    /// Each patch's member nearest its centre: where a shell's slot points.
    representative: Vec<u32>,
    /// CSR adjacency of the patches.
    offsets: Vec<u32>,
    adjacent: Vec<u32>,
}

impl Patches {
    fn of(graph: &MeshGraph, cell: f32) -> Self {
        let (n, m) = (graph.vertex_count(), graph.max_neighbors);
        let p = &graph.positions;
        let key = |v: usize| (p[v] / cell).floor().as_ivec3();
        // Patches: the components of the edges inside one cell.
        let inside: Vec<[u32; 2]> = (0..n)
            .flat_map(|v| {
                graph.neighbors[v * m + 1..(v + 1) * m]
                    .iter()
                    .filter(move |&&u| u as usize != v && key(u as usize) == key(v))
                    .map(move |&u| [v as u32, u])
            })
            .collect();
        let (of_vertex, c) = crate::mesh::components(n, &inside);
        let mut sum = vec![Vec3::ZERO; c];
        let mut size = vec![0u32; c];
        for v in 0..n {
            sum[of_vertex[v] as usize] += p[v];
            size[of_vertex[v] as usize] += 1;
        }
        let centre: Vec<Vec3> = sum.iter().zip(&size).map(|(s, &k)| *s / k as f32).collect();
        let mut representative = vec![u32::MAX; c];
        let mut nearest = vec![f32::INFINITY; c];
        for v in 0..n {
            let k = of_vertex[v] as usize;
            let d = (p[v] - centre[k]).length_squared();
            if d < nearest[k] {
                (nearest[k], representative[k]) = (d, v as u32);
            }
        }
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for v in 0..n {
            for &u in &graph.neighbors[v * m + 1..(v + 1) * m] {
                let (a, b) = (of_vertex[v], of_vertex[u as usize]);
                if a != b {
                    pairs.push((a, b));
                }
            }
        }
        pairs.sort_unstable();
        pairs.dedup();
        let (offsets, adjacent) = crate::mesh::bucketed(c, || pairs.iter().copied());
        Self {
            of_vertex,
            centre,
            representative,
            offsets,
            adjacent,
        }
    }

    fn count(&self) -> usize {
        self.centre.len()
    }
}

/// One thread's reusable Dijkstra state over the patches.
struct Search {
    dist: Vec<f32>,
    touched: Vec<u32>,
    heap: BinaryHeap<Reverse<(u32, u32)>>,
    settled: Vec<(u32, f32)>,
}

impl Search {
    fn new(n: usize) -> Self {
        Self {
            dist: vec![f32::INFINITY; n],
            touched: Vec::new(),
            heap: BinaryHeap::new(),
            settled: Vec::new(),
        }
    }

    /// Up to `count` patches of patch `c`'s shell, far apart.
    fn shell_of(&mut self, patches: &Patches, c: usize, radius: f32, count: usize) -> Vec<u32> {
        self.settled.clear();
        self.dist[c] = 0.0;
        self.touched.push(c as u32);
        // Non-negative floats order as their bit patterns do.
        self.heap.push(Reverse((0f32.to_bits(), c as u32)));
        while let Some(Reverse((bits, u))) = self.heap.pop() {
            let d = f32::from_bits(bits);
            if d > self.dist[u as usize] {
                continue;
            }
            self.settled.push((u, d));
            let u = u as usize;
            let (lo, hi) = (patches.offsets[u] as usize, patches.offsets[u + 1] as usize);
            for &w in &patches.adjacent[lo..hi] {
                let nd = d + (patches.centre[u] - patches.centre[w as usize]).length();
                if nd <= radius && nd < self.dist[w as usize] {
                    if self.dist[w as usize].is_infinite() {
                        self.touched.push(w);
                    }
                    self.dist[w as usize] = nd;
                    self.heap.push(Reverse((nd.to_bits(), w)));
                }
            }
        }
        for &t in &self.touched {
            self.dist[t as usize] = f32::INFINITY;
        }
        self.touched.clear();
        let mut candidates: Vec<(u32, f32)> = self
            .settled
            .iter()
            .copied()
            .filter(|&(u, d)| u as usize != c && d >= 0.5 * radius)
            .collect();
        if candidates.is_empty() {
            candidates = self
                .settled
                .iter()
                .copied()
                .filter(|&(u, _)| u as usize != c)
                .collect();
        }
        let mut out = Vec::with_capacity(count);
        pick_apart(&patches.centre, &mut candidates, count, &mut out);
        out
    }
}

/// Farthest-point picking of up to `count` candidates (points `p`, Euclidean), from the geodesically
/// farthest.
fn pick_apart(p: &[Vec3], candidates: &mut [(u32, f32)], count: usize, out: &mut Vec<u32>) {
    if candidates.is_empty() || count == 0 {
        return;
    }
    let first = (0..candidates.len())
        .max_by(|&a, &b| candidates[a].1.total_cmp(&candidates[b].1).then(b.cmp(&a)))
        .unwrap_or(0);
    // From here the second field holds each candidate's distance to the picked set.
    let mut at = first;
    for c in candidates.iter_mut() {
        c.1 = f32::INFINITY;
    }
    for _ in 0..count.min(candidates.len()) {
        let chosen = candidates[at].0;
        out.push(chosen);
        let q = p[chosen as usize];
        let mut best = (f32::NEG_INFINITY, usize::MAX);
        for (i, c) in candidates.iter_mut().enumerate() {
            c.1 = c.1.min((p[c.0 as usize] - q).length_squared());
            if c.1 > best.0 {
                best = (c.1, i);
            }
        }
        if best.0 <= 0.0 || best.1 == usize::MAX {
            break;
        }
        at = best.1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mesh::{Normalization, Topology, shapes};

    #[test]
    fn far_neighbours_lie_in_the_geodesic_shell_and_stay_on_their_piece() {
        // Two separate capsules side by side: no shell crosses the gap between them.
        let mut mesh = shapes::capsule(24, 16);
        let mut other = shapes::capsule(24, 16);
        other
            .positions
            .iter_mut()
            .for_each(|p| *p += Vec3::new(0.7, 0.0, 0.0));
        mesh.append(other);
        let topo = Topology::build(&mesh);
        let norm = Normalization::from_points(&topo.positions);
        let graph = MeshGraph::build(&topo, &norm, usize::MAX, 12);
        let radius = 0.3;
        let table = reach_table(&graph, radius);
        let (n, m) = (graph.vertex_count(), graph.max_neighbors);
        assert_eq!(table.len(), n * m);
        let side = |v: usize| graph.positions[v].x > 0.0;
        let mut filled = 0;
        for v in 0..n {
            let row = &table[v * m..(v + 1) * m];
            assert_eq!(row[0] as usize, v);
            for &u in &row[1..] {
                let u = u as usize;
                assert_eq!(
                    side(u),
                    side(v),
                    "vertex {v}'s shell crossed to the other piece"
                );
                if u != v {
                    filled += 1;
                    // A chord is never longer than the path along the surface, which the patches
                    // (cells a quarter of the reach wide) measure between their centres.
                    let chord = (graph.positions[u] - graph.positions[v]).length();
                    assert!(chord <= radius * 1.9, "neighbour {u} of {v} at {chord}");
                }
            }
        }
        assert!(
            filled > n * (m - 1) * 9 / 10,
            "shells mostly full: {filled}"
        );
        // Reach 0 is the ring table itself.
        assert_eq!(reach_table(&graph, 0.0), graph.neighbors);
    }
}
