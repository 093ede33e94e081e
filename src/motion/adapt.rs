//! Motion adaptation δ (paper Eq. 13): per-frame local translations of the handles that make the driven
//! mesh as rigid as possible. A translation `d_k` added to handle k's local translation moves every vertex
//! by `w_vk d_k`, so an edge's vector changes linearly in δ and its length residual is solved by a few
//! damped Gauss–Newton steps per frame (a 3K × 3K system). The damping is the paper's `‖δ − δ'‖²` term:
//! it pulls δ towards its starting value (zero, or the network's prediction) and keeps handles that no
//! edge constrains where they are.
//!
//! This gives the δ head's pseudo-labels (`tapmo train adaptation`) and, at generation time, an optional
//! refinement of a finished motion on the user's own mesh.

use glam::{Mat3, Vec3};

use super::handle_motion::{HandleFrame, HandleMotion, HandleRig};

#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct AdaptOptions {
    /// Gauss–Newton steps per frame.
    pub iterations: usize,
    /// Edges used at most (an even spread of the mesh's edges beyond that).
    pub max_edges: usize,
    /// Weight of `‖δ − δ_start‖²`, relative to the mean diagonal of the ARAP term's Gauss–Newton matrix.
    pub damping: f32,
    /// Edge length changes up to this fraction of the rest length cost nothing: blend skinning bends
    /// joints with some compression that the real motions have too; only tearing and collapse are fixed.
    #[serde(default)]
    pub tolerance: f32,
}

impl Default for AdaptOptions {
    fn default() -> Self {
        Self {
            iterations: 4,
            max_edges: 6000,
            damping: 0.5,
            tolerance: 0.1,
        }
    }
}

/// Per-mesh data for adapting many frames.
pub struct Adapter {
    handles: Vec<Vec3>,
    k: usize,
    /// Rest positions and dense weight rows of the vertices the edges touch.
    rest: Vec<Vec3>,
    weights: Vec<f32>,
    edges: Vec<Edge>,
    /// `(handle, w_a − w_b)` of every edge, `edges[e].diffs` indexes this.
    diffs: Vec<(u16, f32)>,
    options: AdaptOptions,
}

struct Edge {
    a: u32,
    b: u32,
    rest_len: f32,
    diffs: std::ops::Range<usize>,
}

/// Unique undirected edges of a triangle list.
pub fn edges_of(triangles: &[[u32; 3]]) -> Vec<[u32; 2]> {
    let set: std::collections::BTreeSet<[u32; 2]> = triangles
        .iter()
        .flat_map(|t| [[t[0], t[1]], [t[1], t[2]], [t[2], t[0]]])
        .map(|[a, b]| [a.min(b), a.max(b)])
        .filter(|[a, b]| a != b)
        .collect();
    set.into_iter().collect()
}

impl Adapter {
    /// `rest` and `rig` in the same space (the networks' normalised one); `edges` index `rest`.
    pub fn new(rest: &[Vec3], edges: &[[u32; 2]], rig: &HandleRig, options: AdaptOptions) -> Self {
        let k = rig.handle_count();
        let stride = edges.len().div_ceil(options.max_edges.max(1)).max(1);
        let mut local_of = vec![u32::MAX; rest.len()];
        let (mut verts, mut out_edges, mut diffs) = (Vec::new(), Vec::new(), Vec::new());
        for e in edges.iter().step_by(stride) {
            let (a, b) = (e[0] as usize, e[1] as usize);
            if a >= rest.len() || b >= rest.len() {
                continue;
            }
            let mut local = |v: usize| {
                if local_of[v] == u32::MAX {
                    local_of[v] = verts.len() as u32;
                    verts.push(v);
                }
                local_of[v]
            };
            let (la, lb) = (local(a), local(b));
            let start = diffs.len();
            for h in 0..k {
                let d = rig.row(a)[h] - rig.row(b)[h];
                if d.abs() > 1e-5 {
                    diffs.push((h as u16, d));
                }
            }
            out_edges.push(Edge {
                a: la,
                b: lb,
                rest_len: (rest[a] - rest[b]).length(),
                diffs: start..diffs.len(),
            });
        }
        let mut weights = Vec::with_capacity(verts.len() * k);
        for &v in &verts {
            weights.extend_from_slice(rig.row(v));
        }
        Self {
            handles: rig.handles.clone(),
            k,
            rest: verts.iter().map(|&v| rest[v]).collect(),
            weights,
            edges: out_edges,
            diffs,
            options,
        }
    }

    pub fn edge_count(&self) -> usize {
        self.edges.len()
    }

    /// Positions of the touched vertices under the frame's local transforms (no global one: edge lengths do
    /// not depend on it) plus `Σ_k w_k d_k`.
    fn positions(&self, local: &[(Mat3, Vec3)], delta: &[Vec3]) -> Vec<Vec3> {
        let k = self.k;
        self.rest
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let row = &self.weights[v * k..(v + 1) * k];
                let mut out = Vec3::ZERO;
                for (h, &w) in row.iter().enumerate() {
                    if w != 0.0 {
                        let (r, t) = local[h];
                        out += w * (r * *p + t + delta[h]);
                    }
                }
                out
            })
            .collect()
    }

    fn local_transforms(&self, frame: &HandleFrame) -> Vec<(Mat3, Vec3)> {
        (0..self.k)
            .map(|h| {
                let r = frame.local_rotation[h];
                let c = self.handles[h];
                (r, c + frame.local_translation[h] - r * c)
            })
            .collect()
    }

    /// `Σ_edges (|e| − |e_rest|)²` of the frame with `delta` added (over the edges this adapter uses;
    /// the full ARAP energy, without the tolerance).
    pub fn energy(&self, frame: &HandleFrame, delta: &[Vec3]) -> f64 {
        let p = self.positions(&self.local_transforms(frame), delta);
        self.edges
            .iter()
            .map(|e| {
                let l = (p[e.a as usize] - p[e.b as usize]).length();
                ((l - e.rest_len) as f64).powi(2)
            })
            .sum()
    }

    /// δ of one frame (in the frame's canonical space, one vector per handle), starting from `start`.
    /// Handles in `fixed` keep their starting value.
    pub fn frame_delta(&self, frame: &HandleFrame, start: &[Vec3], fixed: &[bool]) -> Vec<Vec3> {
        let k = self.k;
        let n = 3 * k;
        let local = self.local_transforms(frame);
        let mut d: Vec<Vec3> = start.to_vec();
        let mut h = vec![0.0f64; n * n];
        let mut g = vec![0.0f64; n];
        for _ in 0..self.options.iterations {
            h.fill(0.0);
            g.fill(0.0);
            let p = self.positions(&local, &d);
            for e in &self.edges {
                let v = p[e.a as usize] - p[e.b as usize];
                let len = v.length();
                if len < 1e-9 {
                    continue;
                }
                let u = (v / len).as_dvec3();
                let r = excess(len, e.rest_len, self.options.tolerance) as f64;
                if r == 0.0 {
                    continue;
                }
                let diffs = &self.diffs[e.diffs.clone()];
                for &(hk, ak) in diffs {
                    let (hk, ak) = (hk as usize, ak as f64);
                    for c in 0..3 {
                        g[3 * hk + c] += ak * r * u[c];
                    }
                    for &(hl, al) in diffs {
                        let s = ak * al as f64;
                        let (hl, base) = (hl as usize, 3 * hk * n);
                        for c in 0..3 {
                            for c2 in 0..3 {
                                h[base + c * n + 3 * hl + c2] += s * u[c] * u[c2];
                            }
                        }
                    }
                }
            }
            let mean_diag = (0..n).map(|i| h[i * n + i]).sum::<f64>() / n as f64;
            let lambda = (self.options.damping as f64 * mean_diag).max(1e-12);
            // Solve (H + λI) Δ = −(g + λ(d − start)) for the free handles.
            let free: Vec<usize> = (0..n)
                .filter(|&i| !fixed.get(i / 3).copied().unwrap_or(false))
                .collect();
            let m = free.len();
            let mut a = vec![0.0f64; m * m];
            let mut rhs = vec![0.0f64; m];
            for (i, &fi) in free.iter().enumerate() {
                for (j, &fj) in free.iter().enumerate() {
                    a[i * m + j] = h[fi * n + fj];
                }
                a[i * m + i] += lambda;
                let off = (d[fi / 3] - start[fi / 3])[fi % 3] as f64;
                rhs[i] = -(g[fi] + lambda * off);
            }
            if !cholesky_solve(&mut a, &mut rhs, m) {
                break;
            }
            for (i, &fi) in free.iter().enumerate() {
                d[fi / 3][fi % 3] += rhs[i] as f32;
            }
        }
        d
    }

    /// δ of every frame of `motion` (frames × K), each frame starting from `start` (or zero).
    pub fn motion_delta(
        &self,
        motion: &HandleMotion,
        start: Option<&[Vec3]>,
        fixed: &[bool],
    ) -> Vec<Vec3> {
        let k = self.k;
        let zero = vec![Vec3::ZERO; k];
        let n = motion.frame_count();
        let one = |f: usize| {
            let s = start.map_or(&zero[..], |s| &s[f * k..(f + 1) * k]);
            self.frame_delta(&motion.frame(f), s, fixed)
        };
        // Frames are independent: split them over the cores.
        let parts: Vec<Vec<Vec3>> = crate::parallel::split_over_cores(n, |frames| {
            frames.flat_map(one).collect::<Vec<Vec3>>()
        })
        .into_iter()
        .map(|r| r.unwrap_or_default())
        .collect();
        parts.concat()
    }
}

/// How far `len` lies outside `rest ± tolerance · rest` (signed; 0 inside).
fn excess(len: f32, rest: f32, tolerance: f32) -> f32 {
    let slack = tolerance * rest;
    let d = len - rest;
    d.signum() * (d.abs() - slack).max(0.0)
}

/// Adds `delta` (frames × K) to the local translations of the handles not in `fixed`.
pub fn apply_delta(motion: &mut HandleMotion, delta: &[Vec3], fixed: &[bool]) {
    apply_delta_where(motion, delta, |_, h| fixed.get(h).copied().unwrap_or(false));
}

/// Adds `delta` (frames × K) to the local translations, except where `kept(frame, handle)`.
pub fn apply_delta_where(
    motion: &mut HandleMotion,
    delta: &[Vec3],
    kept: impl Fn(usize, usize) -> bool,
) {
    let k = motion.handle_count;
    let s = HandleMotion::stride(k);
    for f in 0..motion.frame_count().min(delta.len() / k.max(1)) {
        for h in (0..k).filter(|&h| !kept(f, h)) {
            let d = delta[f * k + h];
            for c in 0..3 {
                motion.data[f * s + 3 * h + c] += d[c];
            }
        }
    }
}

/// The motion with its distortion optimised away on this mesh (δ from zero on every frame).
pub fn refine(adapter: &Adapter, motion: &HandleMotion, fixed: &[bool]) -> HandleMotion {
    let delta = adapter.motion_delta(motion, None, fixed);
    let mut out = motion.clone();
    apply_delta(&mut out, &delta, fixed);
    out
}

/// In-place Cholesky solve of the symmetric positive-definite `a` (m × m); false if it is not.
fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) -> bool {
    for j in 0..m {
        let mut d = a[j * m + j];
        for p in 0..j {
            d -= a[j * m + p] * a[j * m + p];
        }
        if d <= 0.0 || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for p in 0..j {
                s -= a[i * m + p] * a[j * m + p];
            }
            a[i * m + j] = s / d;
        }
    }
    for i in 0..m {
        let mut s = b[i];
        for p in 0..i {
            s -= a[i * m + p] * b[p];
        }
        b[i] = s / a[i * m + i];
    }
    for i in (0..m).rev() {
        let mut s = b[i];
        for p in i + 1..m {
            s -= a[p * m + i] * b[p];
        }
        b[i] = s / a[i * m + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::{arap_loss, drive_motion};

    /// A 2 × 2 × 12 grid of points along Y, two handles blended over its middle.
    fn bar() -> (Vec<Vec3>, Vec<[u32; 2]>, HandleRig) {
        let mut rest = Vec::new();
        for y in 0..12 {
            for x in 0..2 {
                for z in 0..2 {
                    rest.push(Vec3::new(x as f32 * 0.1, y as f32 * 0.1, z as f32 * 0.1));
                }
            }
        }
        let mut tris = Vec::new();
        for y in 0..11u32 {
            for q in 0..4u32 {
                let (a, b) = (y * 4 + q, y * 4 + (q + 1) % 4);
                tris.push([a, b, a + 4]);
                tris.push([b, b + 4, a + 4]);
            }
            tris.push([y * 4, y * 4 + 3, y * 4 + 5]);
        }
        let rig = HandleRig::banded(&rest, 2, 8.0);
        (rest, edges_of(&tris), rig)
    }

    #[test]
    fn adaptation_removes_a_stretch_and_leaves_a_rigid_pose_alone() {
        let (rest, edges, rig) = bar();
        let exact = AdaptOptions {
            tolerance: 0.0,
            damping: 0.05,
            ..AdaptOptions::default()
        };
        let adapter = Adapter::new(&rest, &edges, &rig, exact);
        let mut rest_motion = HandleMotion::rest(2, 3, 20.0);
        // A rigid motion needs no adaptation.
        let d = adapter.motion_delta(&rest_motion, None, &[]);
        assert!(d.iter().all(|v| v.length() < 1e-5), "{d:?}");
        // Pulling one handle away stretches the blend zone; δ pulls it back.
        let mut frame = rest_motion.frame(1);
        frame.local_translation[1] = Vec3::new(0.0, 0.3, 0.0);
        let mut stretched = HandleMotion::new(2, 20.0);
        for _ in 0..3 {
            stretched.push_frame(&frame);
        }
        let before = arap_loss(&edges, &rest, &drive_motion(&rest, &rig, &stretched));
        let fixed_root = [true, false];
        let refined = refine(&adapter, &stretched, &fixed_root);
        let after = arap_loss(&edges, &rest, &drive_motion(&rest, &rig, &refined));
        assert!(before > 1e-3, "{before}");
        assert!(after < 0.05 * before, "ARAP {before} → {after}");
        // The fixed handle did not move.
        assert_eq!(refined.frame(0).local_translation[0], Vec3::ZERO);
        // With a tolerance, a stretch within it is left alone.
        let tolerant = Adapter::new(&rest, &edges, &rig, AdaptOptions::default());
        let mut small = HandleMotion::new(2, 20.0);
        let mut f = rest_motion.frame(0);
        f.local_translation[1] = Vec3::new(0.0, 0.002, 0.0);
        small.push_frame(&f);
        let d = tolerant.motion_delta(&small, None, &fixed_root);
        assert!(d.iter().all(|v| v.length() < 1e-6), "{d:?}");
        rest_motion.data.clear();
        assert!(adapter.motion_delta(&rest_motion, None, &[]).is_empty());
    }

    #[test]
    fn cholesky_solves_a_small_system() {
        let mut a = vec![4.0, 2.0, 2.0, 3.0];
        let mut b = vec![2.0, 1.0];
        assert!(cholesky_solve(&mut a, &mut b, 2));
        assert!((b[0] - 0.5).abs() < 1e-12 && b[1].abs() < 1e-12, "{b:?}");
        let mut bad = vec![-1.0];
        assert!(!cholesky_solve(&mut bad, &mut [1.0], 1));
    }
}
