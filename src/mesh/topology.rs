//! Topology on a welded copy of a mesh: coincident vertices merged (the mapping kept), unique edges, vertex
//! adjacency (CSR), connected components and area-weighted normals.

use foldhash::fast::FixedState;
use glam::Vec3;
use std::collections::HashMap;

use super::{Mesh, unit_or_up};
use crate::math::Aabb;

#[derive(Clone, Debug, Default)]
pub struct Topology {
    pub positions: Vec<Vec3>,
    /// For every vertex of the source mesh, its welded vertex.
    pub welded_from_vertex: Vec<u32>,
    /// Triangles over welded vertices; faces that collapse under welding are dropped.
    pub triangles: Vec<[u32; 3]>,
    /// Unique undirected edges `[a, b]` with `a < b`.
    pub edges: Vec<[u32; 2]>,
    adjacency_offsets: Vec<u32>,
    adjacency: Vec<u32>,
    /// Component id per welded vertex, `0..component_count`.
    pub component: Vec<u32>,
    pub component_count: usize,
    /// Area-weighted normals of the welded surface.
    pub normals: Vec<Vec3>,
}

impl Topology {
    /// Welds vertices closer than `1e-6 ×` the bounding-box diagonal.
    pub fn build(mesh: &Mesh) -> Self {
        Self::build_from(&mesh.positions, &mesh.triangles)
    }

    pub fn build_from(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        let (welded, welded_from_vertex) = weld(positions);
        let mut tris = Vec::with_capacity(triangles.len());
        for t in triangles {
            let w = t.map(|i| welded_from_vertex[i as usize]);
            if w[0] != w[1] && w[1] != w[2] && w[0] != w[2] {
                tris.push(w);
            }
        }
        let n = welded.len();
        let edges = sorted_edges(n, &tris);

        let (offsets, adjacency) = bucketed(n, || {
            edges.iter().flat_map(|e| [(e[0], e[1]), (e[1], e[0])])
        });

        let (component, component_count) = components(n, &edges);
        let normals = Mesh::compute_normals(&welded, &tris)
            .into_iter()
            .map(unit_or_up)
            .collect();
        Self {
            positions: welded,
            welded_from_vertex,
            triangles: tris,
            edges,
            adjacency_offsets: offsets,
            adjacency,
            component,
            component_count,
            normals,
        }
    }

    pub fn vertex_count(&self) -> usize {
        self.positions.len()
    }

    /// Welded neighbours of welded vertex `v`.
    pub fn neighbors(&self, v: usize) -> &[u32] {
        let a = self.adjacency_offsets[v] as usize;
        let b = self.adjacency_offsets[v + 1] as usize;
        &self.adjacency[a..b]
    }

    /// Edges over the source (unwelded) mesh's vertices, one representative vertex per welded vertex. Use it to
    /// measure edge lengths on unwelded per-frame positions.
    pub fn edges_in_source(&self) -> Vec<[u32; 2]> {
        let mut rep = vec![u32::MAX; self.positions.len()];
        for (v, &w) in self.welded_from_vertex.iter().enumerate() {
            if rep[w as usize] == u32::MAX {
                rep[w as usize] = v as u32;
            }
        }
        self.edges
            .iter()
            .map(|e| [rep[e[0] as usize], rep[e[1] as usize]])
            .collect()
    }
}

/// The triangles' edges `[a, b]` (`a < b`), each once, in lexicographic order: bucketed by `a` and
/// each short bucket sorted, not the whole 6-per-vertex list (the sort was a third of building a
/// 200k-vertex mesh's topology).
fn sorted_edges(n: usize, tris: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let (start, mut other) = bucketed(n, || {
        tris.iter().flat_map(|t| {
            [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])].map(|(a, b)| (a.min(b), a.max(b)))
        })
    });
    let mut edges = Vec::with_capacity(other.len() / 2 + 1);
    for a in 0..n {
        let bucket = &mut other[start[a] as usize..start[a + 1] as usize];
        bucket.sort_unstable();
        let mut last = None;
        for &b in bucket.iter() {
            if last != Some(b) {
                edges.push([a as u32, b]);
                last = Some(b);
            }
        }
    }
    edges
}

/// A counting sort of `(key, value)` pairs by key (`key < n`) into CSR form: `(offsets, values)`, the
/// values of key `k` at `values[offsets[k]..offsets[k + 1]]` in the order `pairs` gave them.
pub(crate) fn bucketed<I: Iterator<Item = (u32, u32)>>(
    n: usize,
    pairs: impl Fn() -> I,
) -> (Vec<u32>, Vec<u32>) {
    let mut offsets = vec![0u32; n + 1];
    for (k, _) in pairs() {
        offsets[k as usize + 1] += 1;
    }
    for i in 0..n {
        offsets[i + 1] += offsets[i];
    }
    let mut fill = offsets.clone();
    let mut values = vec![0u32; offsets[n] as usize];
    for (k, v) in pairs() {
        values[fill[k as usize] as usize] = v;
        fill[k as usize] += 1;
    }
    (offsets, values)
}

fn weld(positions: &[Vec3]) -> (Vec<Vec3>, Vec<u32>) {
    let Some(b) = Aabb::from_points(positions) else {
        return (Vec::new(), Vec::new());
    };
    let diag = b.size().length();
    let cell = if diag > 0.0 && diag.is_finite() {
        diag * 1e-6
    } else {
        1.0
    };
    // foldhash, not SipHash: the keys are our own grid cells, and hashing was most of the weld's time.
    let mut map: HashMap<[i64; 3], u32, FixedState> =
        HashMap::with_capacity_and_hasher(positions.len(), FixedState::default());
    let mut welded = Vec::new();
    let mut from = Vec::with_capacity(positions.len());
    for p in positions {
        let q = ((*p - b.min) / cell).round();
        let key = [q.x as i64, q.y as i64, q.z as i64];
        let id = *map.entry(key).or_insert_with(|| {
            welded.push(*p);
            (welded.len() - 1) as u32
        });
        from.push(id);
    }
    (welded, from)
}

/// The connected components of `n` vertices joined by `edges`: each vertex's component (numbered in
/// the order of their first vertices) and their count.
pub(crate) fn components(n: usize, edges: &[[u32; 2]]) -> (Vec<u32>, usize) {
    let mut parent: Vec<u32> = (0..n as u32).collect();
    fn find(parent: &mut [u32], mut x: u32) -> u32 {
        while parent[x as usize] != x {
            parent[x as usize] = parent[parent[x as usize] as usize];
            x = parent[x as usize];
        }
        x
    }
    for e in edges {
        let (a, b) = (find(&mut parent, e[0]), find(&mut parent, e[1]));
        if a != b {
            parent[a.max(b) as usize] = a.min(b);
        }
    }
    let mut id = vec![u32::MAX; n];
    let mut comp = vec![0u32; n];
    let mut count = 0u32;
    for v in 0..n {
        let r = find(&mut parent, v as u32) as usize;
        if id[r] == u32::MAX {
            id[r] = count;
            count += 1;
        }
        comp[v] = id[r];
    }
    (comp, count as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two separate quads, one with a duplicated seam vertex pair.
    fn fixture() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let p = vec![
            Vec3::new(0., 0., 0.),
            Vec3::new(1., 0., 0.),
            Vec3::new(1., 1., 0.),
            Vec3::new(0., 1., 0.),
            Vec3::new(1., 0., 0.), // duplicate of 1
            Vec3::new(1., 1., 0.), // duplicate of 2
            Vec3::new(5., 0., 0.),
            Vec3::new(6., 0., 0.),
            Vec3::new(6., 1., 0.),
        ];
        let t = vec![[0, 1, 2], [0, 5, 3], [4, 2, 0], [6, 7, 8]];
        (p, t)
    }

    #[test]
    fn edges_come_once_each_in_order_as_a_sort_gives_them() {
        // Triangles with shared, repeated and reversed edges over scattered vertices.
        let n = 97u32;
        let tris: Vec<[u32; 3]> = (0..400u32)
            .map(|i| [(i * 7) % n, (i * 13 + 5) % n, (i * 29 + 11) % n])
            .filter(|t| t[0] != t[1] && t[1] != t[2] && t[0] != t[2])
            .collect();
        let mut want: Vec<[u32; 2]> = tris
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| [a.min(b), a.max(b)])
            .collect();
        want.sort_unstable();
        want.dedup();
        assert_eq!(sorted_edges(n as usize, &tris), want);
    }

    #[test]
    fn welds_edges_components() {
        let (p, t) = fixture();
        let topo = Topology::build_from(&p, &t);
        assert_eq!(topo.vertex_count(), 7);
        assert_eq!(topo.welded_from_vertex[4], topo.welded_from_vertex[1]);
        assert_eq!(topo.component_count, 2);
        // Quad: 5 edges (4 sides + diagonal); triangle: 3.
        assert_eq!(topo.edges.len(), 8);
        assert_eq!(topo.neighbors(0).len(), 3);
        assert!((topo.normals[0] - Vec3::Z).length() < 1e-6);
        assert_eq!(topo.edges_in_source().len(), 8);
    }
}
