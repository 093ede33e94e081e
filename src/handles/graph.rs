//! The graph the handle network runs on: a welded, normalised mesh (or a simplified proxy of a large one),
//! with per-vertex features and a padded neighbour table (self first, then up to M−1 mesh neighbours).

use glam::Vec3;
use std::sync::{Arc, OnceLock};

use crate::mesh::{Mesh, Normalization, Topology, unit_or_up};

/// Most vertices the network sees; larger meshes run on a vertex-clustered proxy.
pub const MAX_PROXY_VERTICES: usize = 5000;

#[derive(Clone, Debug)]
pub struct MeshGraph {
    /// Normalised positions (centred, height 1) of the graph's vertices.
    pub positions: Vec<Vec3>,
    pub normals: Vec<Vec3>,
    /// `V × M` neighbour indices, row-major; slot 0 is the vertex itself, short rows repeat it.
    pub neighbors: Vec<u32>,
    pub max_neighbors: usize,
    /// For every welded vertex of the source mesh, its graph vertex.
    pub graph_from_welded: Vec<u32>,
    /// The network units' neighbour tables for one list of reaches, made on first use: a training
    /// character's graph serves thousands of steps.
    tables: OnceLock<(Vec<f32>, UnitTables)>,
    /// [`super::intrinsic::intrinsic_features`], made on first use.
    intrinsic: OnceLock<Arc<Vec<f32>>>,
    /// The graph's edges with the links that join its pieces, made on first use.
    surface: OnceLock<Arc<super::intrinsic::Surface>>,
}

/// One `V × M` neighbour table per network unit.
pub type UnitTables = Arc<Vec<Vec<u32>>>;

impl MeshGraph {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// One `V × M` neighbour table per network unit, by its reach ([`super::reach::reach_table`]; an
    /// empty list: every unit on the mesh's rings).
    pub fn unit_tables(&self, reach: &[f32]) -> UnitTables {
        let make = || {
            let tables = if reach.is_empty() {
                vec![self.neighbors.clone()]
            } else {
                reach
                    .iter()
                    .map(|&r| super::reach::reach_table(self, r))
                    .collect()
            };
            (reach.to_vec(), Arc::new(tables))
        };
        let (key, tables) = self.tables.get_or_init(make);
        if key.as_slice() == reach {
            tables.clone()
        } else {
            make().1
        }
    }

    /// [`super::intrinsic::intrinsic_features`] (`V × INTRINSIC_FEATURES`), made on first use.
    pub fn intrinsic(&self) -> Arc<Vec<f32>> {
        self.intrinsic
            .get_or_init(|| Arc::new(super::intrinsic::intrinsic_features(self)))
            .clone()
    }

    /// The graph's edges with their lengths and the links that join its separate pieces, made on
    /// first use.
    pub fn surface(&self) -> Arc<super::intrinsic::Surface> {
        self.surface
            .get_or_init(|| Arc::new(super::intrinsic::Surface::of(self)))
            .clone()
    }

    /// Per-vertex input features `[x, y, z, nx, ny, nz]`, then the first `intrinsic` of the
    /// features that change little as the body bends ([`super::intrinsic`]); row-major.
    pub fn features(&self, intrinsic: usize) -> Vec<f32> {
        let k = super::intrinsic::INTRINSIC_FEATURES;
        // Configs are checked where they are loaded and trained.
        debug_assert!(
            intrinsic <= k,
            "{intrinsic} intrinsic features asked, {k} exist"
        );
        let intrinsic = intrinsic.min(k);
        let own = (intrinsic > 0).then(|| self.intrinsic());
        let mut out = Vec::with_capacity(self.positions.len() * (6 + intrinsic));
        for (v, (p, n)) in self.positions.iter().zip(&self.normals).enumerate() {
            out.extend([p.x, p.y, p.z, n.x, n.y, n.z]);
            if let Some(own) = &own {
                out.extend_from_slice(&own[v * k..v * k + intrinsic]);
            }
        }
        out
    }

    /// Builds the graph of a welded mesh, clustering it first when it has more than `max_vertices`.
    pub fn build(
        topo: &Topology,
        norm: &Normalization,
        max_vertices: usize,
        max_neighbors: usize,
    ) -> Self {
        let positions: Vec<Vec3> = norm.apply(&topo.positions);
        if topo.vertex_count() <= max_vertices {
            let adjacency: Vec<Vec<u32>> = (0..topo.vertex_count())
                .map(|v| topo.neighbors(v).to_vec())
                .collect();
            return Self::from_parts(
                positions,
                topo.normals.clone(),
                &adjacency,
                max_neighbors,
                (0..topo.vertex_count() as u32).collect(),
            );
        }
        let (cluster, count) = cluster_vertices(&positions, max_vertices);
        let mut sum = vec![Vec3::ZERO; count];
        let mut nsum = vec![Vec3::ZERO; count];
        let mut n = vec![0u32; count];
        for (v, &c) in cluster.iter().enumerate() {
            sum[c as usize] += positions[v];
            nsum[c as usize] += topo.normals[v];
            n[c as usize] += 1;
        }
        let centres: Vec<Vec3> = sum
            .iter()
            .zip(&n)
            .map(|(s, &k)| *s / k.max(1) as f32)
            .collect();
        let normals: Vec<Vec3> = nsum.into_iter().map(unit_or_up).collect();
        let mut adjacency: Vec<Vec<u32>> = vec![Vec::new(); count];
        for e in &topo.edges {
            let (a, b) = (cluster[e[0] as usize], cluster[e[1] as usize]);
            if a != b {
                adjacency[a as usize].push(b);
                adjacency[b as usize].push(a);
            }
        }
        for a in &mut adjacency {
            a.sort_unstable();
            a.dedup();
        }
        Self::from_parts(centres, normals, &adjacency, max_neighbors, cluster)
    }

    fn from_parts(
        positions: Vec<Vec3>,
        normals: Vec<Vec3>,
        adjacency: &[Vec<u32>],
        max_neighbors: usize,
        graph_from_welded: Vec<u32>,
    ) -> Self {
        let m = max_neighbors.max(1);
        let mut neighbors = Vec::with_capacity(positions.len() * m);
        for (v, adj) in adjacency.iter().enumerate() {
            let row_start = neighbors.len();
            neighbors.push(v as u32);
            // Keep the nearest neighbours when a vertex has more than fit (a fan's centre).
            let mut adj = adj.clone();
            if adj.len() > m - 1 {
                adj.sort_by(|&a, &b| {
                    let da = (positions[a as usize] - positions[v]).length_squared();
                    let db = (positions[b as usize] - positions[v]).length_squared();
                    da.total_cmp(&db).then(a.cmp(&b))
                });
                adj.truncate(m - 1);
            }
            neighbors.extend(adj);
            while neighbors.len() < row_start + m {
                neighbors.push(v as u32);
            }
        }
        Self {
            positions,
            normals,
            neighbors,
            max_neighbors: m,
            graph_from_welded,
            tables: OnceLock::new(),
            intrinsic: OnceLock::new(),
            surface: OnceLock::new(),
        }
    }
}

/// Clusters points on a uniform grid whose cell is grown until at most `target` cells are occupied.
/// The graph the handle tests build from a small mesh (no proxy), with its normalisation, and the
/// vertex nearest a point of normalised space.
#[cfg(test)]
impl MeshGraph {
    pub(crate) fn of_test_mesh(mesh: &Mesh) -> (Self, Normalization) {
        let topo = Topology::build(mesh);
        let norm = Normalization::from_points(&topo.positions);
        (Self::build(&topo, &norm, MAX_PROXY_VERTICES, 12), norm)
    }

    pub(crate) fn nearest(&self, at: Vec3) -> usize {
        (0..self.vertex_count())
            .min_by(|&a, &b| {
                (self.positions[a] - at)
                    .length_squared()
                    .total_cmp(&(self.positions[b] - at).length_squared())
            })
            .unwrap_or(0)
    }
}

fn cluster_vertices(points: &[Vec3], target: usize) -> (Vec<u32>, usize) {
    let (lo, hi) = points
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let extent = (hi - lo).max_element().max(1e-9);
    // Start fine and coarsen: a surface fills far fewer cells than a volume, so a cube-root guess
    // would give a proxy much smaller than the target.
    let mut cell = extent / (target as f32).sqrt();
    loop {
        let mut map: std::collections::HashMap<_, u32, foldhash::fast::FixedState> =
            std::collections::HashMap::with_capacity_and_hasher(
                target * 2,
                foldhash::fast::FixedState::default(),
            );
        let ids: Vec<u32> = points
            .iter()
            .map(|p| {
                let q = ((*p - lo) / cell).floor();
                let key = (q.x as i64, q.y as i64, q.z as i64);
                let next = map.len() as u32;
                *map.entry(key).or_insert(next)
            })
            .collect();
        if map.len() <= target {
            return (ids, map.len());
        }
        cell *= 1.15;
    }
}

/// Carries graph weights (`G × K`) to every welded vertex, then smooths twice over the mesh's adjacency
/// (the public release's post-processing), keeping rows summing to 1.
pub fn weights_to_welded(
    topo: &Topology,
    graph: &MeshGraph,
    graph_weights: &[f32],
    k: usize,
    smoothing_rounds: usize,
) -> Vec<f32> {
    let n = topo.vertex_count();
    let mut w = vec![0.0f32; n * k];
    for v in 0..n {
        let g = graph.graph_from_welded[v] as usize;
        w[v * k..(v + 1) * k].copy_from_slice(&graph_weights[g * k..(g + 1) * k]);
    }
    for _ in 0..smoothing_rounds {
        // Split over the cores: a 200k-vertex mesh's rounds are most of the transfer's time.
        let parts = crate::parallel::split_over_cores(n, |range| {
            let mut out = vec![0.0f32; range.len() * k];
            for (row, v) in out.chunks_exact_mut(k).zip(range) {
                let nb = topo.neighbors(v);
                let inv = 1.0 / (nb.len() + 1) as f32;
                row.copy_from_slice(&w[v * k..(v + 1) * k]);
                for &u in nb {
                    row.iter_mut()
                        .zip(&w[u as usize * k..(u as usize + 1) * k])
                        .for_each(|(a, b)| *a += b);
                }
                row.iter_mut().for_each(|a| *a *= inv);
            }
            out
        });
        let mut next = Vec::with_capacity(n * k);
        for part in parts {
            next.extend(part.unwrap_or_else(|e| std::panic::resume_unwind(e)));
        }
        w = next;
    }
    for v in 0..n {
        let row = &mut w[v * k..(v + 1) * k];
        let s: f32 = row.iter().sum();
        if s > 0.0 {
            row.iter_mut().for_each(|x| *x /= s);
        }
    }
    w
}

/// Welded-vertex weights to every vertex of the source mesh.
pub fn weights_to_mesh(mesh: &Mesh, topo: &Topology, welded: &[f32], k: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(mesh.vertex_count() * k);
    for &w in &topo.welded_from_vertex {
        out.extend_from_slice(&welded[w as usize * k..(w as usize + 1) * k]);
    }
    out
}

/// The graph's neighbours, each edge both ways and each list sorted: the padded table keeps only the
/// nearest neighbours of a fan's centre, and a Laplacian that is not symmetric makes conjugate
/// gradients wander.
fn mutual_neighbors(graph: &MeshGraph) -> Vec<Vec<u32>> {
    let (g, m) = (graph.vertex_count(), graph.max_neighbors);
    let mut fine: Vec<Vec<u32>> = (0..g)
        .map(|v| {
            let mut a: Vec<u32> = graph.neighbors[v * m..(v + 1) * m]
                .iter()
                .copied()
                .filter(|&u| u as usize != v)
                .collect();
            a.sort_unstable();
            a.dedup();
            a
        })
        .collect();
    for v in 0..g {
        for i in 0..fine[v].len() {
            let u = fine[v][i] as usize;
            if fine[u].binary_search(&(v as u32)).is_err() {
                fine[u].push(v as u32);
                fine[u].sort_unstable();
            }
        }
    }
    fine
}

/// [`smooth_skin`] over `radius`, except that where `inside` (per graph vertex, 0 to 1) says a vertex
/// lies in a laid limb, its weights are, by that share, the blend diffused over the limb's own
/// `limb_radius` on the full graph instead: smoothed over a torso's radius, an arm's elbow and wrist
/// blur over the whole arm (the Adventurer's upper arm held 0.20 of its own weight, its hand 0.5:
/// `docs/EVAL.md`, session 35), and its hand cannot rise with its handle.
pub fn smooth_skin_with_limbs(
    graph: &MeshGraph,
    weights: &[f32],
    k: usize,
    radius: f32,
    limb_radius: f32,
    inside: &[f32],
) -> Vec<f32> {
    let fine = mutual_neighbors(graph);
    let broad = smooth_skin_over(graph, &fine, weights, k, radius);
    if inside.len() != graph.vertex_count() || inside.iter().all(|&m| m <= 0.0) {
        return broad;
    }
    let t = hops_squared(&graph.positions, &fine, limb_radius);
    let crisp = diffuse(&fine, weights, k, t);
    (broad.chunks_exact(k).zip(crisp.chunks_exact(k)).zip(inside))
        .flat_map(|((b, c), &m)| (b.iter().zip(c)).map(move |(b, c)| b + m * (c - b)))
        .collect()
}

/// The skin's smoothing: the graph weights diffused over a distance of about `radius` (normalised
/// units, height 1). A graph of more than [`COARSE_ABOVE`] vertices is diffused on a grid-clustered copy
/// of about [`COARSE_VERTICES`] and carried back with a few rounds of averaging, so the cost does not grow
/// with the square of the resolution.
pub fn smooth_skin(graph: &MeshGraph, weights: &[f32], k: usize, radius: f32) -> Vec<f32> {
    smooth_skin_over(graph, &mutual_neighbors(graph), weights, k, radius)
}

/// [`smooth_skin`] with the graph's [`mutual_neighbors`] already made.
fn smooth_skin_over(
    graph: &MeshGraph,
    fine: &[Vec<u32>],
    weights: &[f32],
    k: usize,
    radius: f32,
) -> Vec<f32> {
    let g = graph.vertex_count();
    if g <= COARSE_ABOVE {
        let t = hops_squared(&graph.positions, fine, radius);
        return diffuse(fine, weights, k, t);
    }
    let (cluster, c) = cluster_vertices(&graph.positions, COARSE_VERTICES);
    let mut centre = vec![Vec3::ZERO; c];
    let mut count = vec![0f32; c];
    let mut coarse_w = vec![0.0f32; c * k];
    for (v, &cl) in cluster.iter().enumerate() {
        let cl = cl as usize;
        centre[cl] += graph.positions[v];
        count[cl] += 1.0;
        coarse_w[cl * k..(cl + 1) * k]
            .iter_mut()
            .zip(&weights[v * k..(v + 1) * k])
            .for_each(|(a, b)| *a += b);
    }
    for cl in 0..c {
        centre[cl] /= count[cl].max(1.0);
        coarse_w[cl * k..(cl + 1) * k]
            .iter_mut()
            .for_each(|a| *a /= count[cl].max(1.0));
    }
    let mut coarse: Vec<Vec<u32>> = vec![Vec::new(); c];
    for (v, a) in fine.iter().enumerate() {
        for &u in a {
            let (x, y) = (cluster[v], cluster[u as usize]);
            if x != y {
                coarse[x as usize].push(y);
            }
        }
    }
    for a in &mut coarse {
        a.sort_unstable();
        a.dedup();
    }
    let t = hops_squared(&centre, &coarse, radius);
    let smooth = diffuse(&coarse, &coarse_w, k, t);
    let back: Vec<f32> = cluster
        .iter()
        .flat_map(|&cl| {
            smooth[cl as usize * k..(cl as usize + 1) * k]
                .iter()
                .copied()
        })
        .collect();
    smooth_on_graph(graph, &back, k, CARRY_BACK_ROUNDS)
}

const COARSE_ABOVE: usize = 1500;
const COARSE_VERTICES: usize = 1000;
/// Rounds of averaging that blur the clusters' steps once the weights are back on the graph.
const CARRY_BACK_ROUNDS: usize = 3;

/// The diffusion time (in hops²) that spreads about `radius` over a graph with these edges.
fn hops_squared(positions: &[Vec3], adj: &[Vec<u32>], radius: f32) -> f32 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for (v, a) in adj.iter().enumerate() {
        for &u in a {
            sum += (positions[u as usize] - positions[v]).length() as f64;
            n += 1;
        }
    }
    if n == 0 || sum <= 0.0 {
        return 0.0;
    }
    let hops = radius / (sum / n as f64) as f32;
    0.25 * hops * hops
}

/// `rounds` of averaging each row of `weights` (`G × K`) with its graph neighbours (the padded table,
/// so a vertex with few neighbours keeps more of itself); rows keep summing to what they summed to.
pub fn smooth_on_graph(graph: &MeshGraph, weights: &[f32], k: usize, rounds: usize) -> Vec<f32> {
    let m = graph.max_neighbors;
    let mut w = weights.to_vec();
    let mut next = vec![0.0f32; w.len()];
    for _ in 0..rounds {
        for v in 0..graph.vertex_count() {
            let row = &mut next[v * k..(v + 1) * k];
            row.fill(0.0);
            for &u in &graph.neighbors[v * m..(v + 1) * m] {
                let src = &w[u as usize * k..(u as usize + 1) * k];
                row.iter_mut().zip(src).for_each(|(a, b)| *a += b);
            }
            row.iter_mut().for_each(|a| *a /= m as f32);
        }
        std::mem::swap(&mut w, &mut next);
    }
    w
}

/// Heat diffusion of `weights` (`n × K`) for time `t` (in hops²), one implicit step: solves
/// `(I + t L) W = weights` with the Laplacian `L` of `adj` (unit edge weights) by conjugate gradients on
/// all K columns at once. Rows keep their sums (the Laplacian's rows sum to 0).
fn diffuse(adj: &[Vec<u32>], weights: &[f32], k: usize, t: f32) -> Vec<f32> {
    let g = adj.len();
    if t <= 0.0 || g == 0 {
        return weights.to_vec();
    }
    let t = t as f64;
    let apply = |x: &[f64], y: &mut [f64]| {
        for v in 0..g {
            let row = &mut y[v * k..(v + 1) * k];
            let s = 1.0 + t * adj[v].len() as f64;
            row.iter_mut()
                .zip(&x[v * k..(v + 1) * k])
                .for_each(|(r, a)| *r = a * s);
            for &u in &adj[v] {
                let xu = &x[u as usize * k..(u as usize + 1) * k];
                row.iter_mut().zip(xu).for_each(|(r, a)| *r -= t * a);
            }
        }
    };
    let col_dot = |a: &[f64], c: &[f64]| {
        let mut d = vec![0.0f64; k];
        for (x, y) in a.chunks_exact(k).zip(c.chunks_exact(k)) {
            d.iter_mut()
                .zip(x.iter().zip(y))
                .for_each(|(d, (x, y))| *d += x * y);
        }
        d
    };
    let b: Vec<f64> = weights.iter().map(|&w| w as f64).collect();
    let mut x = b.clone();
    let mut ax = vec![0.0f64; b.len()];
    apply(&x, &mut ax);
    let mut r: Vec<f64> = b.iter().zip(&ax).map(|(b, a)| b - a).collect();
    let mut p = r.clone();
    let mut ap = vec![0.0f64; b.len()];
    let mut rr = col_dot(&r, &r);
    let stop: Vec<f64> = col_dot(&b, &b).iter().map(|n| n * 1e-8).collect();
    for _ in 0..MAX_CG_ITERATIONS {
        if rr.iter().zip(&stop).all(|(a, s)| a <= s) {
            break;
        }
        apply(&p, &mut ap);
        let pap = col_dot(&p, &ap);
        let alpha: Vec<f64> = rr
            .iter()
            .zip(&pap)
            .map(|(a, b)| if *b > 0.0 { a / b } else { 0.0 })
            .collect();
        for ((xs, rs), (ps, aps)) in x
            .chunks_exact_mut(k)
            .zip(r.chunks_exact_mut(k))
            .zip(p.chunks_exact(k).zip(ap.chunks_exact(k)))
        {
            for h in 0..k {
                xs[h] += alpha[h] * ps[h];
                rs[h] -= alpha[h] * aps[h];
            }
        }
        let next = col_dot(&r, &r);
        let beta: Vec<f64> = next
            .iter()
            .zip(&rr)
            .map(|(n, o)| if *o > 0.0 { n / o } else { 0.0 })
            .collect();
        for (ps, rs) in p.chunks_exact_mut(k).zip(r.chunks_exact(k)) {
            for h in 0..k {
                ps[h] = rs[h] + beta[h] * ps[h];
            }
        }
        rr = next;
    }
    x.iter().map(|&v| v.max(0.0) as f32).collect()
}

const MAX_CG_ITERATIONS: usize = 200;

#[cfg(test)]
mod tests {
    use super::*;

    /// A strip of `n × 2` vertices along +X (spacing `1 / n`, height 1 overall), two handles: left of the
    /// middle all handle 0, right of it all handle 1.
    fn strip(n: usize) -> (MeshGraph, Vec<f32>) {
        let mut positions = Vec::new();
        let mut adjacency: Vec<Vec<u32>> = Vec::new();
        let mut weights = Vec::new();
        for i in 0..n {
            for j in 0..2 {
                let v = (i * 2 + j) as u32;
                positions.push(Vec3::new(i as f32 / n as f32, j as f32 / n as f32, 0.0));
                let mut a = vec![v ^ 1];
                if i > 0 {
                    a.push(v - 2);
                }
                if i + 1 < n {
                    a.push(v + 2);
                }
                adjacency.push(a);
                weights.extend(if i < n / 2 { [1.0, 0.0] } else { [0.0, 1.0] });
            }
        }
        let normals = vec![Vec3::Z; positions.len()];
        let g = positions.len() as u32;
        (
            MeshGraph::from_parts(positions, normals, &adjacency, 12, (0..g).collect()),
            weights,
        )
    }

    /// Where handle 1's weight first exceeds 0.05 and 0.95 along the strip (share of its length).
    fn band(w: &[f32], n: usize) -> (f32, f32) {
        let at = |x: f32| (0..n).find(|&i| w[i * 4 + 1] > x).unwrap_or(n) as f32 / n as f32;
        (at(0.05), at(0.95))
    }

    #[test]
    fn the_skin_spreads_about_the_radius_at_any_resolution_and_keeps_rows_whole() {
        for n in [400usize, 3000] {
            let (graph, w) = strip(n);
            let s = smooth_skin(&graph, &w, 2, 0.1);
            for row in s.chunks_exact(2) {
                assert!(row.iter().all(|x| *x >= 0.0 && x.is_finite()));
                assert!((row[0] + row[1] - 1.0).abs() < 1e-3, "{row:?}");
            }
            let (lo, hi) = band(&s, n);
            // A hard step becomes a band around the middle a few radii wide, on the fine graph and on the
            // clustered copy of the larger one alike.
            assert!(lo < 0.5 && hi > 0.5, "n {n}: {lo}..{hi}");
            let width = hi - lo;
            assert!((0.1..0.6).contains(&width), "n {n}: band {width}");
            // Far from the step nothing moves.
            assert!(s[1] < 0.01 && s[(2 * n - 1) * 2 + 1] > 0.99);
        }
        let (graph, w) = strip(400);
        assert_eq!(smooth_skin(&graph, &w, 2, 0.0), w);
    }

    #[test]
    fn inside_a_limb_the_joint_blends_over_the_limb_radius_and_elsewhere_over_the_skin_radius() {
        for n in [400usize, 3000] {
            let (graph, w) = strip(n);
            let broad = smooth_skin(&graph, &w, 2, 0.3);
            let nowhere = vec![0.0; graph.vertex_count()];
            assert_eq!(
                smooth_skin_with_limbs(&graph, &w, 2, 0.3, 0.03, &nowhere),
                broad
            );
            let everywhere = vec![1.0; graph.vertex_count()];
            let crisp = smooth_skin_with_limbs(&graph, &w, 2, 0.3, 0.03, &everywhere);
            for row in crisp.chunks_exact(2) {
                assert!((row[0] + row[1] - 1.0).abs() < 1e-3, "{row:?}");
            }
            let (lo, hi) = band(&crisp, n);
            let (broad_lo, broad_hi) = band(&broad, n);
            assert!(lo < 0.5 && hi > 0.5, "n {n}: {lo}..{hi}");
            // The limb's joint stays a joint: its band a fraction of the one the torso's radius makes.
            assert!(
                hi - lo < 0.4 * (broad_hi - broad_lo),
                "n {n}: {lo}..{hi} against {broad_lo}..{broad_hi}"
            );
            // Half inside: half way between the two.
            let half = vec![0.5; graph.vertex_count()];
            let mixed = smooth_skin_with_limbs(&graph, &w, 2, 0.3, 0.03, &half);
            let v = (0.4 * n as f32) as usize * 2;
            let expected = 0.5 * (broad[v * 2 + 1] + crisp[v * 2 + 1]);
            assert!((mixed[v * 2 + 1] - expected).abs() < 1e-5);
        }
    }
}
