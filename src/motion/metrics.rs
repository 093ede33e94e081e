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

/// How many regions [`Regions::spatial`] cuts a mesh into: a humanoid's arm spans two or three.
pub const TORN_REGIONS: usize = 32;

/// A mesh cut into regions of about equal size in space, whatever its rig or tessellation: the
/// torn share of its worst region ([`Regions::worst_torn`]) shows an arm torn to a blade that the whole
/// mesh's share hides (2 % of a humanoid's edges is one arm's worth).
#[derive(Clone, Debug)]
pub struct Regions {
    of_vertex: Vec<u32>,
    count: usize,
}

impl Regions {
    /// `count` regions around seeds spread by farthest-point sampling from the vertex nearest the
    /// middle of the bounds; each vertex joins its nearest seed. Deterministic.
    pub fn spatial(rest: &[Vec3], count: usize) -> Self {
        if rest.is_empty() || count == 0 {
            return Self {
                of_vertex: vec![0; rest.len()],
                count: 1,
            };
        }
        let (lo, hi) = rest
            .iter()
            .fold((rest[0], rest[0]), |(lo, hi), p| (lo.min(*p), hi.max(*p)));
        let middle = 0.5 * (lo + hi);
        let first = (0..rest.len())
            .min_by(|&a, &b| {
                (rest[a] - middle)
                    .length_squared()
                    .total_cmp(&(rest[b] - middle).length_squared())
            })
            .unwrap_or(0);
        let mut of_vertex = vec![0u32; rest.len()];
        let mut nearest: Vec<f32> = rest
            .iter()
            .map(|p| (*p - rest[first]).length_squared())
            .collect();
        let mut seeds = 1;
        while seeds < count.min(rest.len()) {
            let (far, d) = nearest
                .iter()
                .enumerate()
                .max_by(|a, b| a.1.total_cmp(b.1))
                .map(|(i, d)| (i, *d))
                .unwrap_or((0, 0.0));
            if d <= 0.0 {
                break;
            }
            for (v, p) in rest.iter().enumerate() {
                let dv = (*p - rest[far]).length_squared();
                if dv < nearest[v] {
                    nearest[v] = dv;
                    of_vertex[v] = seeds as u32;
                }
            }
            seeds += 1;
        }
        Self {
            of_vertex,
            count: seeds,
        }
    }

    pub fn count(&self) -> usize {
        self.count
    }

    /// Each vertex's region.
    pub fn of_vertex(&self) -> &[u32] {
        &self.of_vertex
    }

    /// The region whose edges (an edge belongs to its first vertex's region) tear most, as in
    /// [`torn_edges`], and that share; regions holding fewer than a quarter of an even share of the
    /// edges are left out (a sword's tip or a stray vertex makes a seed of its own). `None` when no
    /// region counts or there are no frames.
    pub fn worst_torn(
        &self,
        edges: &[[u32; 2]],
        rest: &[Vec3],
        frames: &[Vec<Vec3>],
    ) -> Option<(usize, f32)> {
        let len = |p: &[Vec3], e: &[u32; 2]| (p[e[0] as usize] - p[e[1] as usize]).length();
        let mut counted = vec![0usize; self.count];
        let mut torn = vec![0usize; self.count];
        let kept: Vec<(usize, f32, &[u32; 2])> = edges
            .iter()
            .filter_map(|e| {
                let r = len(rest, e);
                let region = *self.of_vertex.get(e[0] as usize)? as usize;
                (r > 1e-9).then_some((region, r, e))
            })
            .collect();
        for (region, _, _) in &kept {
            counted[*region] += 1;
        }
        for f in frames {
            for (region, r, e) in &kept {
                if !(1.0 / TORN_RATIO..=TORN_RATIO).contains(&(len(f, e) / r)) {
                    torn[*region] += 1;
                }
            }
        }
        let least = kept.len() / (4 * self.count).max(1);
        (0..self.count)
            .filter(|&k| counted[k] > 0 && counted[k] >= least && !frames.is_empty())
            .map(|k| (k, torn[k] as f32 / (counted[k] * frames.len()) as f32))
            .max_by(|a, b| a.1.total_cmp(&b.1))
    }
}

/// Per vertex, the share of `frames` in which one of its edges is torn (as in [`torn_edges`]): where a
/// motion tears, to paint it and to name the part it tears at.
pub fn torn_vertices(edges: &[[u32; 2]], rest: &[Vec3], frames: &[Vec<Vec3>]) -> Vec<f32> {
    let len = |p: &[Vec3], e: &[u32; 2]| (p[e[0] as usize] - p[e[1] as usize]).length();
    let mut share = vec![0.0f32; rest.len()];
    if frames.is_empty() {
        return share;
    }
    let rest_len: Vec<f32> = edges.iter().map(|e| len(rest, e)).collect();
    let mut torn_now = vec![false; rest.len()];
    for f in frames {
        torn_now.fill(false);
        for (e, r) in edges.iter().zip(&rest_len) {
            if *r > 1e-9 && !(1.0 / TORN_RATIO..=TORN_RATIO).contains(&(len(f, e) / r)) {
                torn_now[e[0] as usize] = true;
                torn_now[e[1] as usize] = true;
            }
        }
        for (s, t) in share.iter_mut().zip(&torn_now) {
            *s += f32::from(u8::from(*t));
        }
    }
    let n = frames.len() as f32;
    share.iter_mut().for_each(|s| *s /= n);
    share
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

/// Where the handles of the joint tree meet on the mesh, and whether their two sides stay together.
///
/// Per joint (a handle and its parent in [`super::Articulation::tree`]), pairs of rest vertices, one on
/// each side (each vertex's side is its strongest handle): the mesh edges that cross from one side to
/// the other, and each vertex's nearest vertex of the other side within a radius (separate pieces
/// share no edge). A joint has *opened* in a frame when every pair has grown by more than a gap: the
/// two sides have come apart. A bend opens one side of a joint and closes the other, so its closest
/// pair stays put; a shin plate hanging beside its knee, or a limb sliding off its socket, moves every
/// pair. Torn edges cannot see that where the two sides are separate pieces, and [`Contacts`] counts
/// the open side of every bend.
#[derive(Clone, Debug, Default)]
pub struct Seams {
    joints: Vec<Seam>,
}

/// One joint's `[child, parent]` handles and its pairs `[child-side vertex, parent-side vertex]` with
/// their rest distance.
type Seam = ([usize; 2], Vec<([u32; 2], f32)>);

/// A joint needs this many pairs to count: a handle that holds a few stray vertices is no limb.
const MIN_SEAM_PAIRS: usize = 3;

impl Seams {
    /// `side[v]`: the strongest handle of rest vertex `v`; `tree[k]`: handle `k`'s parent (and pivot);
    /// `edges`: the mesh's edges.
    pub fn new(
        rest: &[Vec3],
        edges: &[[u32; 2]],
        side: &[u32],
        tree: &[Option<(usize, Vec3)>],
        radius: f32,
    ) -> Self {
        let mut out = Self::default();
        if radius <= 0.0 || !radius.is_finite() || rest.len() != side.len() {
            return out;
        }
        let k = tree.len();
        let joined = |x: usize, y: usize| {
            (x < k && tree[x].is_some_and(|(p, _)| p == y))
                || (y < k && tree[y].is_some_and(|(p, _)| p == x))
        };
        let grid = Grid::new(rest, radius);
        // Per child handle: its pairs, child side first.
        let mut pairs: Vec<Vec<[u32; 2]>> = vec![Vec::new(); k];
        let is_child_of = |x: usize, y: usize| x < k && tree[x].is_some_and(|(p, _)| p == y);
        for &[u, v] in edges {
            let (Some(&x), Some(&y)) = (side.get(u as usize), side.get(v as usize)) else {
                continue;
            };
            let (x, y) = (x as usize, y as usize);
            if is_child_of(x, y) {
                pairs[x].push([u, v]);
            } else if is_child_of(y, x) {
                pairs[y].push([v, u]);
            }
        }
        // Each vertex with its nearest vertex on every joined side.
        let mut best: Vec<(usize, f32, u32)> = Vec::new();
        for (v, p) in rest.iter().enumerate() {
            let x = side[v] as usize;
            best.clear();
            for u in grid.near(*p) {
                let y = side[u as usize] as usize;
                if y == x || !joined(x, y) {
                    continue;
                }
                let d = (rest[u as usize] - *p).length();
                if d > radius {
                    continue;
                }
                match best.iter_mut().find(|b| b.0 == y) {
                    Some(b) if d < b.1 => *b = (y, d, u),
                    Some(_) => {}
                    None => best.push((y, d, u)),
                }
            }
            for &(y, _, u) in &best {
                if is_child_of(x, y) {
                    pairs[x].push([v as u32, u]);
                } else {
                    pairs[y].push([u, v as u32]);
                }
            }
        }
        for (child, mut list) in pairs.into_iter().enumerate() {
            list.sort_unstable();
            list.dedup();
            if list.len() >= MIN_SEAM_PAIRS
                && let Some((parent, _)) = tree[child]
            {
                let with_rest = list
                    .into_iter()
                    .map(|[a, b]| ([a, b], (rest[a as usize] - rest[b as usize]).length()))
                    .collect();
                out.joints.push(([child, parent], with_rest));
            }
        }
        out
    }

    /// The joints that have a seam, as `[child, parent]` handles.
    pub fn joints(&self) -> impl Iterator<Item = [usize; 2]> + '_ {
        self.joints.iter().map(|j| j.0)
    }

    pub fn is_empty(&self) -> bool {
        self.joints.is_empty()
    }

    /// Per joint (in [`Seams::joints`] order), the share of frames in which every pair has grown by
    /// more than `gap`.
    pub fn opened_per_joint(&self, frames: &[Vec<Vec3>], gap: f32) -> Vec<f32> {
        self.joints
            .iter()
            .map(|(_, pairs)| {
                let open = frames
                    .iter()
                    .filter(|f| {
                        pairs.iter().all(|([a, b], rest)| {
                            (f[*a as usize] - f[*b as usize]).length() - rest > gap
                        })
                    })
                    .count();
                open as f32 / frames.len().max(1) as f32
            })
            .collect()
    }

    /// The share of joint-frames opened ([`Seams::opened_per_joint`] averaged over joints; 0 without
    /// joints).
    pub fn opened(&self, frames: &[Vec<Vec3>], gap: f32) -> f32 {
        let per = self.opened_per_joint(frames, gap);
        if per.is_empty() {
            return 0.0;
        }
        per.iter().sum::<f32>() / per.len() as f32
    }
}

/// Points binned into cubes of one radius: every point within the radius of `p` lies in the 27 cubes
/// around it ([`Grid::near`]).
struct Grid {
    size: f32,
    cells: std::collections::HashMap<glam::IVec3, Vec<u32>>,
}

impl Grid {
    fn new(points: &[Vec3], radius: f32) -> Self {
        let mut grid = Self {
            size: radius,
            cells: Default::default(),
        };
        for (v, p) in points.iter().enumerate() {
            grid.cells.entry(grid.cell(*p)).or_default().push(v as u32);
        }
        grid
    }

    fn cell(&self, p: Vec3) -> glam::IVec3 {
        (p / self.size).floor().as_ivec3()
    }

    /// The points in the cubes around `p` (a superset of those within the radius).
    fn near(&self, p: Vec3) -> impl Iterator<Item = u32> + '_ {
        let c = self.cell(p);
        (-1..=1)
            .flat_map(|dz| (-1..=1).flat_map(move |dy| (-1..=1).map(move |dx| (dx, dy, dz))))
            .flat_map(move |(dx, dy, dz)| {
                self.cells
                    .get(&(c + glam::IVec3::new(dx, dy, dz)))
                    .into_iter()
                    .flatten()
                    .copied()
            })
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
        let grid = Grid::new(rest, radius);
        for (v, p) in rest.iter().enumerate() {
            let mut best: Option<(f32, u32)> = None;
            for u in grid.near(*p) {
                if piece[u as usize] == piece[v] {
                    continue;
                }
                let d = (rest[u as usize] - *p).length();
                if d <= radius && best.is_none_or(|(b, _)| d < b) {
                    best = Some((d, u));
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
        // Vertex 1 is on both torn edges of the stretched frame, 0 and 2 on one each; over the rigid
        // frames and the stretched one, each is torn in 1 frame of 6.
        let mut both = frames.clone();
        both.push(stretched[0].clone());
        assert_eq!(torn_vertices(&edges, &rest, &both), vec![1.0 / 6.0; 3]);
        assert_eq!(torn_vertices(&edges, &rest, &frames), vec![0.0; 3]);
    }

    #[test]
    fn the_worst_region_shows_a_limb_torn_where_the_mesh_share_hides_it() {
        // A chain of 201 vertices along x, 200 edges; the last 10 edges (one end) stretched ×3.
        let rest: Vec<Vec3> = (0..=200).map(|i| Vec3::X * i as f32).collect();
        let edges: Vec<[u32; 2]> = (0..200).map(|i| [i, i + 1]).collect();
        let torn: Vec<Vec3> = rest
            .iter()
            .map(|p| {
                if p.x > 190.0 {
                    Vec3::X * (190.0 + 3.0 * (p.x - 190.0))
                } else {
                    *p
                }
            })
            .collect();
        let frames = vec![rest.clone(), torn];
        assert!((torn_edges(&edges, &rest, &frames) - 10.0 / 400.0).abs() < 1e-6);
        let regions = Regions::spatial(&rest, 10);
        assert_eq!(regions.count(), 10);
        // The seeds spread out: no region holds more than a fifth of the chain, or fewer than 5.
        for k in 0..10u32 {
            let n = regions.of_vertex().iter().filter(|&&r| r == k).count();
            assert!((5..=40).contains(&n), "region {k}: {n} vertices");
        }
        let (k, share) = regions.worst_torn(&edges, &rest, &frames).expect("regions");
        // The end's region: most of its edges torn in one frame of the two.
        assert_eq!(regions.of_vertex()[200], k as u32);
        assert!(share > 0.2 && share <= 0.5, "{share}");
        // Nothing torn, nothing worse than 0; no frames, no figure.
        assert_eq!(
            regions.worst_torn(&edges, &rest, &frames[..1]).map(|x| x.1),
            Some(0.0)
        );
        assert_eq!(regions.worst_torn(&edges, &rest, &[]), None);
        assert_eq!(Regions::spatial(&[], 4).worst_torn(&[], &[], &frames), None);
    }

    #[test]
    fn seams_open_when_a_limb_comes_off_not_when_it_bends() {
        // A forearm (handle 1, x in 0..1, three vertices around its wrist) and a hand (handle 2, a
        // separate piece from x = 1.005), joined in the tree 0 ← 1 ← 2.
        let rest: Vec<Vec3> = (0..=10)
            .map(|i| Vec3::new(i as f32 * 0.1, 0.0, 0.0))
            .chain((0..=10).map(|i| Vec3::new(1.005 + i as f32 * 0.05, 0.0, 0.0)))
            .chain((0..3).map(|i| Vec3::new(1.0, 0.01 * i as f32 - 0.01, 0.0)))
            .collect();
        let mut side = vec![1u32; 11];
        side.extend([2u32; 11]);
        side.extend([1u32; 3]);
        let tree = vec![None, Some((0, Vec3::ZERO)), Some((1, Vec3::X))];
        let s = Seams::new(&rest, &[], &side, &tree, 0.02);
        assert_eq!(s.joints().collect::<Vec<_>>(), vec![[2, 1]]);
        // The hand turns 90° about the wrist: its far end swings away, the wrist stays shut.
        let wrist = Vec3::new(1.0, 0.0, 0.0);
        let r = Mat3::from_quat(Quat::from_rotation_z(std::f32::consts::FRAC_PI_2));
        let bent: Vec<Vec3> = rest
            .iter()
            .zip(&side)
            .map(|(p, &h)| if h == 2 { wrist + r * (*p - wrist) } else { *p })
            .collect();
        assert_eq!(s.opened(std::slice::from_ref(&bent), 0.05), 0.0);
        // The hand slides 0.1 off the wrist: opened in that one frame of two.
        let off: Vec<Vec3> = rest
            .iter()
            .zip(&side)
            .map(|(p, &h)| if h == 2 { *p + Vec3::Y * 0.1 } else { *p })
            .collect();
        assert_eq!(s.opened(&[bent, off], 0.05), 0.5);
        assert!(Seams::new(&rest, &[], &side, &[None, None, None], 0.02).is_empty());
        // One piece: the edge across the wrist is a pair even where vertices lie farther apart than
        // the radius, and what counts is how much it grows.
        let rest = vec![Vec3::ZERO, Vec3::X, Vec3::X * 2.0];
        let edges = [[0, 1], [1, 2], [0, 1]];
        let tree = vec![None, Some((0, Vec3::X))];
        let s = Seams::new(&rest, &edges, &[0, 0, 1], &tree, 0.02);
        assert_eq!(
            s.joints().count(),
            0,
            "one edge is fewer than {MIN_SEAM_PAIRS} pairs"
        );
        let rest: Vec<Vec3> = (0..4).map(|i| Vec3::X * i as f32).collect();
        let pull = |d: f32| {
            vec![
                rest[0],
                rest[1],
                rest[2] + Vec3::X * d,
                rest[3] + Vec3::X * d,
            ]
        };
        // Three distinct pairs (an edge listed twice or backwards counts once).
        let edges = [[1, 2], [2, 1], [0, 2], [1, 3]];
        let s = Seams::new(&rest, &edges, &[0, 0, 1, 1], &tree, 0.02);
        assert_eq!(s.joints().count(), 1);
        assert_eq!(s.opened(&[pull(0.04)], 0.05), 0.0);
        assert_eq!(s.opened(&[pull(0.06)], 0.05), 1.0);
    }
}
