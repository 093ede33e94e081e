//! Rigid pieces: a mesh part that is its own closed piece (a prop, a mech's forearm plate, a fin, a
//! spike) and that one handle already dominates follows that handle alone.
//!
//! The predictor's weights blend smoothly across space, so a rifle held at the hip is shared by the arm,
//! the chest and the thigh handles, and bends into a blade as soon as they turn apart. A rigger binds
//! such a piece to one bone. Pieces that no handle dominates (a body in one piece, a limb spanning a
//! joint) keep their blend. The blended weights stay in the rig ([`HandleRig::blend`]): the joints
//! between handles are found from them, so bound pieces still meet where their handles do.
//!
//! Measured on 21 unseen Quaternius characters (`docs/EVAL.md`, session 12): their own clips refitted
//! through the rig tear 6.7 % of the edges unbound, 2.3 % bound at dominance 0.5, 0.9 % at 0.4, 0.3 % at
//! 0.3, 0 % at 0.01 (every piece bound); the refit's vertex error is lowest at 0.4–0.5 (1.19 / 1.11 % of
//! height against 1.40 % unbound) and rises again below (1.73 % at 0.01: bodies that should bend go
//! rigid). 0.4 is the default.

use crate::mesh::Topology;
use crate::motion::HandleRig;

/// When a piece counts as one handle's, and how large it may be.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceOptions {
    /// The dominant handle's share of the piece (its mean weight over the piece's vertices).
    pub min_dominance: f32,
    /// Largest piece, as a share of the mesh's welded vertices (a body in one piece stays blended).
    pub max_vertex_share: f32,
}

impl Default for PieceOptions {
    fn default() -> Self {
        Self {
            min_dominance: 0.4,
            max_vertex_share: 0.4,
        }
    }
}

/// What [`rigid_pieces`] changed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PieceReport {
    pub pieces: usize,
    pub rigid: usize,
    /// Share of the mesh's vertices that now follow one handle.
    pub rigid_vertex_share: f32,
}

/// `rig` (weights per vertex of the mesh `topo` was built from) with every dominated piece bound to its
/// dominant handle, the blended weights kept as [`HandleRig::blend`]. Handle centres are kept, so
/// motions keep their meaning.
pub fn rigid_pieces(
    topo: &Topology,
    mut rig: HandleRig,
    options: PieceOptions,
) -> (HandleRig, PieceReport) {
    let k = rig.handle_count();
    let n = topo.component_count;
    let mut report = PieceReport {
        pieces: n,
        ..Default::default()
    };
    if n < 2 || k == 0 || rig.vertex_count() != topo.welded_from_vertex.len() {
        return (rig, report);
    }
    // Mean weight per piece over its welded vertices (a seam's duplicates count once).
    let welded = topo.positions.len();
    let mut first = vec![u32::MAX; welded];
    for (v, &w) in topo.welded_from_vertex.iter().enumerate() {
        if first[w as usize] == u32::MAX {
            first[w as usize] = v as u32;
        }
    }
    let mut sum = vec![0.0f64; n * k];
    let mut count = vec![0usize; n];
    for (w, &v) in first.iter().enumerate() {
        if v == u32::MAX {
            continue;
        }
        let c = topo.component[w] as usize;
        count[c] += 1;
        for (h, &x) in rig.blend_row(v as usize).iter().enumerate() {
            sum[c * k + h] += x as f64;
        }
    }
    let mut owner: Vec<Option<usize>> = vec![None; n];
    for c in 0..n {
        if count[c] == 0 || count[c] as f32 > options.max_vertex_share * welded as f32 {
            continue;
        }
        let row = &sum[c * k..(c + 1) * k];
        // Dominance is judged on the blend, so binding a rig twice changes nothing.
        let (h, &top) = row
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        if top / count[c] as f64 >= options.min_dominance as f64 {
            owner[c] = Some(h);
            report.rigid += 1;
        }
    }
    if report.rigid == 0 {
        return (rig, report);
    }
    let vertices = rig.vertex_count();
    if rig.blend.is_none() {
        rig.blend = Some(rig.weights.clone());
    }
    let mut rigid_vertices = 0usize;
    for (v, row) in rig.weights.chunks_exact_mut(k).enumerate() {
        let c = topo.component[topo.welded_from_vertex[v] as usize] as usize;
        if let Some(h) = owner[c] {
            row.iter_mut().for_each(|x| *x = 0.0);
            row[h] = 1.0;
            rigid_vertices += 1;
        }
    }
    report.rigid_vertex_share = rigid_vertices as f32 / vertices.max(1) as f32;
    (rig, report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rigid;
    use crate::motion::{Articulation, blend};
    use glam::{Quat, Vec3};

    /// Three closed tetrahedra side by side along +X: a large one (left), a middle one and a right one,
    /// each its own piece.
    fn three_pieces() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let tet = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        let mut p = Vec::new();
        let mut t = Vec::new();
        for (i, x) in [0.0f32, 2.0, 4.0].into_iter().enumerate() {
            let o = (i * 4) as u32;
            p.extend(tet.iter().map(|q| *q + Vec3::X * x));
            t.extend([
                [o, o + 2, o + 1],
                [o, o + 1, o + 3],
                [o + 1, o + 2, o + 3],
                [o, o + 3, o + 2],
            ]);
        }
        (p, t)
    }

    /// Two handles blending along +X: piece 0 mostly handle 0, piece 1 split evenly, piece 2 mostly
    /// handle 1.
    fn rig(rest: &[Vec3]) -> HandleRig {
        let mut weights = Vec::new();
        for p in rest {
            let b = (p.x / 5.0).clamp(0.0, 1.0);
            weights.extend([1.0 - b, b]);
        }
        HandleRig {
            names: vec!["a".into(), "b".into()],
            handles: HandleRig::centroids(rest, &weights, 2),
            weights,
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        }
    }

    #[test]
    fn dominated_pieces_follow_one_handle_and_keep_their_joints() {
        let (rest, tris) = three_pieces();
        let topo = Topology::build_from(&rest, &tris);
        let soft = rig(&rest);
        let options = PieceOptions {
            min_dominance: 0.7,
            max_vertex_share: 1.0,
        };
        let (bound, report) = rigid_pieces(&topo, soft.clone(), options);
        assert_eq!((report.pieces, report.rigid), (3, 2));
        assert!((report.rigid_vertex_share - 8.0 / 12.0).abs() < 1e-6);
        // Piece 0 is handle 0's, piece 2 handle 1's, the middle piece keeps its blend.
        for v in 0..4 {
            assert_eq!(bound.row(v), &[1.0, 0.0]);
            assert_eq!(bound.row(v + 8), &[0.0, 1.0]);
            assert_eq!(bound.row(v + 4), soft.row(v + 4));
        }
        assert_eq!(bound.blend.as_deref(), Some(&soft.weights[..]));
        assert_eq!(bound.handles, soft.handles);
        bound.validate("test", rest.len()).expect("valid");
        // The joints come from the blend: the same as the unbound rig's.
        assert_eq!(
            Articulation::new(&rest, &bound).joints(),
            Articulation::new(&rest, &soft).joints()
        );
        // Binding twice changes nothing.
        assert_eq!(rigid_pieces(&topo, bound.clone(), options).0, bound);
        // A bound piece moves rigidly when the handles turn apart: its edges keep their lengths.
        let world = [
            Rigid::IDENTITY,
            Rigid {
                rotation: glam::Mat3::from_quat(Quat::from_rotation_z(1.2)),
                translation: Vec3::ZERO,
            },
        ];
        let posed = blend(&rest, &bound, &world);
        for (a, b) in [(8usize, 9usize), (8, 10), (9, 11)] {
            let rest_len = (rest[a] - rest[b]).length();
            assert!(((posed[a] - posed[b]).length() - rest_len).abs() < 1e-5);
        }
    }

    #[test]
    fn bound_pieces_turn_about_where_they_touch() {
        // A forearm-like piece over x ∈ [0, 1] and a hand-like piece just past it, touching at x ≈ 1.
        let (mut rest, tris) = three_pieces();
        rest.truncate(8);
        for p in &mut rest[4..] {
            p.x -= 0.99;
        }
        let tris = &tris[..8];
        let mut weights = Vec::new();
        for p in &rest {
            let b = ((p.x - 0.3) / 1.4).clamp(0.0, 1.0);
            weights.extend([1.0 - b, b]);
        }
        let soft = HandleRig {
            names: vec!["forearm".into(), "hand".into()],
            handles: HandleRig::centroids(&rest, &weights, 2),
            weights,
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        };
        let pivot = |rig: &HandleRig| Articulation::new(&rest, rig).joints()[0].pivot;
        let options = PieceOptions {
            min_dominance: 0.5,
            max_vertex_share: 1.0,
        };
        let (bound, report) =
            rigid_pieces(&Topology::build_from(&rest, tris), soft.clone(), options);
        assert_eq!(report.rigid, 2);
        let contact = Vec3::new(1.005, 0.0, 0.0);
        assert!((pivot(&soft) - contact).length() > 0.2, "{}", pivot(&soft));
        assert!(
            (pivot(&bound) - contact).length() < 0.02,
            "{}",
            pivot(&bound)
        );
    }

    #[test]
    fn a_body_in_one_piece_or_a_large_piece_keeps_its_blend() {
        let (rest, tris) = three_pieces();
        let soft = rig(&rest);
        // One piece: the first tetrahedron alone.
        let one = Topology::build_from(&rest[..4], &tris[..4]);
        let first = HandleRig {
            weights: soft.weights[..8].to_vec(),
            ..soft.clone()
        };
        let (same, report) = rigid_pieces(&one, first.clone(), PieceOptions::default());
        assert_eq!((report.pieces, report.rigid), (1, 0));
        assert_eq!(same, first);
        // Pieces over the size limit stay blended however dominated.
        let topo = Topology::build_from(&rest, &tris);
        let options = PieceOptions {
            min_dominance: 0.5,
            max_vertex_share: 0.2,
        };
        let (same, report) = rigid_pieces(&topo, soft.clone(), options);
        assert_eq!(report.rigid, 0);
        assert_eq!(same.blend, None);
    }

    #[test]
    fn blended_weights_that_do_not_match_the_skin_are_refused() {
        let (rest, tris) = three_pieces();
        let topo = Topology::build_from(&rest, &tris);
        let (mut bound, _) = rigid_pieces(
            &topo,
            rig(&rest),
            PieceOptions {
                min_dominance: 0.7,
                max_vertex_share: 1.0,
            },
        );
        bound.blend.as_mut().expect("bound").pop();
        let e = bound
            .validate("shot.tapmo", rest.len())
            .unwrap_err()
            .to_string();
        assert!(e.contains("blended weights hold 23 values"), "{e}");
        bound.blend.as_mut().expect("bound").push(f32::NAN);
        let e = bound
            .validate("shot.tapmo", rest.len())
            .unwrap_err()
            .to_string();
        assert!(e.contains("blended weights sum to NaN"), "{e}");
    }
}
