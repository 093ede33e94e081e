//! The graph the handle network runs on: a welded, normalised mesh (or a simplified proxy of a large one),
//! with per-vertex features and a padded neighbour table (self first, then up to M−1 mesh neighbours).

use glam::Vec3;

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
}

impl MeshGraph {
    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Per-vertex input features `[x, y, z, nx, ny, nz]`, row-major.
    pub fn features(&self) -> Vec<f32> {
        self.positions
            .iter()
            .zip(&self.normals)
            .flat_map(|(p, n)| [p.x, p.y, p.z, n.x, n.y, n.z])
            .collect()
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
        }
    }
}

/// Clusters points on a uniform grid whose cell is grown until at most `target` cells are occupied.
fn cluster_vertices(points: &[Vec3], target: usize) -> (Vec<u32>, usize) {
    let (lo, hi) = points
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let extent = (hi - lo).max_element().max(1e-9);
    // Start fine and coarsen: a surface fills far fewer cells than a volume, so a cube-root guess
    // would give a proxy much smaller than the target.
    let mut cell = extent / (target as f32).sqrt();
    loop {
        let mut map = std::collections::HashMap::new();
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
        let mut next = vec![0.0f32; n * k];
        for v in 0..n {
            let nb = topo.neighbors(v);
            let inv = 1.0 / (nb.len() + 1) as f32;
            for h in 0..k {
                let mut s = w[v * k + h];
                for &u in nb {
                    s += w[u as usize * k + h];
                }
                next[v * k + h] = s * inv;
            }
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
