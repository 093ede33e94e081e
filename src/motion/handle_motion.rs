//! `HandleRig` (handles + skinning weights) and `HandleMotion` (the per-frame handle transforms).
//!
//! # Tensor layout
//! A motion of `N` frames over `K` handles is one flat `f32` array of `N × (9K + 9)` values, frame-major.
//! Frame `n` holds, in order:
//! - `τ` — `K × 3`: local translation of each handle (displacement of the handle's centre, root frame);
//! - `r` — `K × 6`: local rotation of each handle in 6D (first two matrix columns, root frame);
//! - `t_g` — `3`: the root's global translation (displacement of handle 0's centre, world);
//! - `r_g` — `6`: the root's global rotation in 6D.
//!
//! With handle rest centres `h_k` the handle transforms are (the paper's Eq. 4)
//! `L_k(x) = R_k (x − h_k) + h_k + τ_k` and `G(x) = R_g (x − h_0) + h_0 + t_g`, and a vertex moves to
//! `v' = G(Σ_k s_k L_k(v))`. All zeros with identity rotations is the rest pose. K = 30 gives 279 values.

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

use super::rotation::{ROT6_IDENTITY, Rot6, mat3_from_rot6, rot6_from_mat3};
use crate::error::{Error, Result};
use crate::math::Rigid;

/// Control handles of a mesh: names, rest centres and dense per-vertex weights (rows sum to 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandleRig {
    pub names: Vec<String>,
    /// Rest centre of each handle, in the mesh's space; handle 0 is the root.
    pub handles: Vec<Vec3>,
    /// `V × K`, row-major: what each vertex follows (the skin).
    pub weights: Vec<f32>,
    /// Where the skin is not the predicted blend (smoothed further, separate pieces bound to one handle
    /// each: `handles::pieces`), the blend it was made from, `V × K`: the joints between handles and
    /// their masses are found from these, as the motion model learned them. `None`: the skin itself.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub blend: Option<Vec<f32>>,
    /// Long parts moved by a run of handles ([`super::chains`]): each frame spreads the tip's turn
    /// along its chain.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub chains: Vec<super::chains::Chain>,
    /// Where a rigged character's own skeleton joins two handles (its skin carried onto the handles,
    /// `handles::own_skin`): the motion's joints close there at the end
    /// ([`super::Articulation::at_skeleton`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub skeleton_joints: Vec<SkeletonJoint>,
    /// Handles of a limb that rests otherwise than the motion data's bodies' (`handles::limbs`: an arm
    /// hanging, or held out in a T-pose, where they hold theirs at 45°): a motion's rotation of such a
    /// handle is made for the data's rest, so it applies after the turn that takes this rest there
    /// ([`RestTurn::onto`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub rest_turns: Vec<RestTurn>,
    /// Handles that turn as another does: a quadruped's front legs laid on the arm slots
    /// (`handles::four_legs`) take the turns the motion model makes for the hind legs on the same side,
    /// as the motion data's quadrupeds moved them (both legs of a side on one set of leg slots). The
    /// motion model sees each twin folded into the handle it copies (`handles::chains::folded`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub twins: Vec<Twin>,
}

/// Handle `handle` turns as handle `of` does.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Twin {
    pub handle: usize,
    pub of: usize,
}

/// One handle's turn from its character's rest to the motion data's (about `pivot`, where its limb
/// meets the body; the rig's space).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RestTurn {
    pub handle: usize,
    pub turn: Mat3,
    pub pivot: Vec3,
}

impl RestTurn {
    /// `motion` (made for the data's rest) as it moves this rig: each turned handle's rotation `R`
    /// becomes `R C`, and its translation keeps the turn about the pivot rather than the handle's centre
    /// (`τ + R (C − I)(h − p)`); `inverse` undoes it (a take on this rig back to the data's rest).
    pub fn onto(
        turns: &[RestTurn],
        handles: &[Vec3],
        motion: &HandleMotion,
        inverse: bool,
    ) -> HandleMotion {
        if turns.is_empty() {
            return motion.clone();
        }
        let mut out = HandleMotion::new(motion.handle_count, motion.fps);
        for f in 0..motion.frame_count() {
            let mut frame = motion.frame(f);
            for t in turns {
                let (Some(h), Some(r)) =
                    (handles.get(t.handle), frame.local_rotation.get(t.handle))
                else {
                    continue;
                };
                let arm = *h - t.pivot;
                let r = *r;
                if inverse {
                    // R' = R C, τ' = τ + R (C − I) arm  ⇒  R = R' Cᵀ, τ = τ' − R (C − I) arm.
                    let plain = r * t.turn.transpose();
                    frame.local_rotation[t.handle] = plain;
                    frame.local_translation[t.handle] -= plain * (t.turn * arm - arm);
                } else {
                    frame.local_rotation[t.handle] = r * t.turn;
                    frame.local_translation[t.handle] += r * (t.turn * arm - arm);
                }
            }
            out.push_frame(&frame);
        }
        out
    }
}

/// `rest` (the rig's rest vertices) as the motion data's bodies would hold them: each vertex moved by
/// its blend of its handles' turns (`C (v − p) + p` for a turned handle, itself for any other). The
/// motion model's rotations are made for that rest, so the joints it closes while sampling are found
/// on it; closed on the character's own rest instead, a hanging arm's joints pull the translations
/// the wrong way at every step and the arm whirls (the Knight's run: upper arm 118° from rest, median).
pub fn turned_rest(turns: &[RestTurn], rig: &HandleRig, rest: &[Vec3]) -> Vec<Vec3> {
    turned_by(turns, rig, rest, |v| rig.blend_row(v))
}

/// `rest` with the rig's rest turns applied through its skin (its `weights`, not the blend): what the
/// mesh shows of the turn alone, in every frame of a motion on this rig.
pub fn turned_skin(rig: &HandleRig, rest: &[Vec3]) -> Vec<Vec3> {
    turned_by(&rig.rest_turns, rig, rest, |v| rig.row(v))
}

/// Each vertex moved by its `row`'s blend of `turns`.
fn turned_by<'a>(
    turns: &[RestTurn],
    rig: &HandleRig,
    rest: &[Vec3],
    row: impl Fn(usize) -> &'a [f32],
) -> Vec<Vec3> {
    if turns.is_empty() {
        return rest.to_vec();
    }
    rest.iter()
        .enumerate()
        .map(|(v, &p)| {
            if v >= rig.vertex_count() {
                return p;
            }
            let row = row(v);
            let mut moved = p;
            for t in turns {
                let w = row.get(t.handle).copied().unwrap_or(0.0);
                if w > 0.0 {
                    moved += w * (t.turn * (p - t.pivot) + t.pivot - p);
                }
            }
            moved
        })
        .collect()
}

/// A joint of a character's own skeleton between the handle its parent's skin follows and the one
/// its own skin follows, at the joint's bind position (the rig's space).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkeletonJoint {
    pub parent: usize,
    pub child: usize,
    pub pivot: Vec3,
}

impl HandleRig {
    pub fn handle_count(&self) -> usize {
        self.handles.len()
    }

    pub fn vertex_count(&self) -> usize {
        self.weights.len() / self.handles.len().max(1)
    }

    pub fn row(&self, v: usize) -> &[f32] {
        let k = self.handle_count();
        &self.weights[v * k..(v + 1) * k]
    }

    /// The handle vertex `v` follows most (the last of equals; 0 for an empty row).
    pub fn dominant(&self, v: usize) -> usize {
        let row = self.row(v);
        (0..row.len())
            .max_by(|&a, &b| row[a].total_cmp(&row[b]))
            .unwrap_or(0)
    }

    /// A handle whose weight is below this on every vertex moves nothing that can be seen, however it
    /// turns: the steps leave it as the motion moves it, the viewport draws it small and grey.
    pub const TRACE: f32 = 0.05;

    /// Per handle, its largest weight on any vertex of the skin (see [`HandleRig::TRACE`]).
    pub fn largest_weights(&self) -> Vec<f32> {
        let k = self.handle_count();
        let mut most = vec![0.0f32; k];
        for row in self.weights.chunks_exact(k.max(1)) {
            for (m, w) in most.iter_mut().zip(row) {
                *m = m.max(*w);
            }
        }
        most
    }

    /// Vertex `v`'s blended weights (see [`HandleRig::blend`]): the joints' and masses' source.
    pub fn blend_row(&self, v: usize) -> &[f32] {
        let k = self.handle_count();
        match &self.blend {
            Some(b) => &b[v * k..(v + 1) * k],
            None => self.row(v),
        }
    }

    /// Smooth horizontal bands along +Y, `k` handles from the top (`y = max`) down: a stand-in rig for
    /// tests and benchmarks. `sharpness` is the inverse band width in units of the height.
    pub fn banded(rest: &[Vec3], k: usize, sharpness: f32) -> Self {
        let (lo, hi) = rest
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
        let span = (hi - lo).max(1e-9);
        let mut weights = vec![0.0f32; rest.len() * k];
        for (v, p) in rest.iter().enumerate() {
            let t = (hi - p.y) / span;
            let row = &mut weights[v * k..(v + 1) * k];
            for (h, w) in row.iter_mut().enumerate() {
                let c = h as f32 / (k - 1).max(1) as f32;
                *w = (-((t - c) * sharpness).powi(2)).exp().max(1e-12);
            }
            let s: f32 = row.iter().sum();
            row.iter_mut().for_each(|w| *w /= s);
        }
        let handles = Self::centroids(rest, &weights, k);
        Self::skinned((0..k).map(|i| format!("h{i}")).collect(), handles, weights)
    }

    /// A rig that is its skin alone: `weights` (`V × K`, row-major) over handles at `handles`, no
    /// separate blend, chains, skeleton joints or rest turns.
    pub fn skinned(names: Vec<String>, handles: Vec<Vec3>, weights: Vec<f32>) -> Self {
        Self {
            names,
            handles,
            weights,
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        }
    }

    /// Weight-normalised centroids of `rest` (the paper's handle positions).
    pub fn centroids(rest: &[Vec3], weights: &[f32], k: usize) -> Vec<Vec3> {
        let mut sum = vec![Vec3::ZERO; k];
        let mut mass = vec![0.0f32; k];
        for (v, p) in rest.iter().enumerate() {
            for h in 0..k {
                let w = weights[v * k + h];
                sum[h] += *p * w;
                mass[h] += w;
            }
        }
        sum.iter()
            .zip(&mass)
            .map(|(s, m)| if *m > 0.0 { *s / *m } else { Vec3::ZERO })
            .collect()
    }

    /// The same handles (centres unchanged, so motions keep their meaning) with each weight row raised
    /// to `power` and renormalised: > 1 narrows the bands where handles blend.
    pub fn sharpened(&self, power: f32) -> Self {
        let k = self.handle_count().max(1);
        let sharpen = |weights: &[f32]| Self::sharpen_rows(weights, k, power);
        Self {
            names: self.names.clone(),
            handles: self.handles.clone(),
            weights: sharpen(&self.weights),
            blend: self.blend.as_deref().map(sharpen),
            chains: self.chains.clone(),
            skeleton_joints: self.skeleton_joints.clone(),
            rest_turns: self.rest_turns.clone(),
            twins: self.twins.clone(),
        }
    }

    /// `weights` (rows of `k`) each raised to `power` and renormalised.
    pub fn sharpen_rows(weights: &[f32], k: usize, power: f32) -> Vec<f32> {
        let mut weights = weights.to_vec();
        // The shipped power is 2: `powi` is several times faster than `powf` on a 200k-vertex mesh.
        let whole = (power.fract() == 0.0 && power.abs() < 64.0).then_some(power as i32);
        for row in weights.chunks_exact_mut(k.max(1)) {
            let top = row.iter().copied().fold(0.0f32, f32::max);
            if top <= 0.0 {
                continue;
            }
            match whole {
                // Squared inline: `powi` is a libcall that keeps the loop from vectorising.
                Some(2) => row.iter_mut().for_each(|w| {
                    let x = *w / top;
                    *w = x * x
                }),
                Some(n) => row.iter_mut().for_each(|w| *w = (*w / top).powi(n)),
                None => row.iter_mut().for_each(|w| *w = (*w / top).powf(power)),
            }
            let s: f32 = row.iter().sum();
            row.iter_mut().for_each(|w| *w /= s);
        }
        weights
    }

    /// Per handle, the vertices it moves and their weights (sparse columns).
    pub fn columns(&self, min_weight: f32) -> Vec<Vec<(u32, f32)>> {
        let k = self.handle_count();
        let mut cols = vec![Vec::new(); k];
        for v in 0..self.vertex_count() {
            for (h, &w) in self.row(v).iter().enumerate() {
                if w > min_weight {
                    cols[h].push((v as u32, w));
                }
            }
        }
        cols
    }

    pub fn validate(&self, context: &str, vertex_count: usize) -> Result<()> {
        let k = self.handle_count();
        if k == 0 || self.names.len() != k || self.weights.len() != vertex_count * k {
            return Err(Error::invalid(
                context,
                format!("handle rig of {k} handles does not match {vertex_count} vertices"),
            ));
        }
        if let Some(b) = &self.blend
            && b.len() != self.weights.len()
        {
            return Err(Error::invalid(
                context,
                format!(
                    "blended weights hold {} values, the skin {}: expected the same",
                    b.len(),
                    self.weights.len()
                ),
            ));
        }
        for (c, chain) in self.chains.iter().enumerate() {
            let inside = chain.parent < k && chain.handles.iter().all(|&h| h < k);
            if !inside || chain.handles.is_empty() || chain.handles.contains(&chain.parent) {
                return Err(Error::invalid(
                    context,
                    format!(
                        "chain {c} (parent {}, handles {:?}): expected one or more handles below {k}, \
                         none of them its parent",
                        chain.parent, chain.handles
                    ),
                ));
            }
        }
        for (i, j) in self.skeleton_joints.iter().enumerate() {
            if j.parent >= k || j.child >= k || j.parent == j.child || !j.pivot.is_finite() {
                return Err(Error::invalid(
                    context,
                    format!(
                        "skeleton joint {i} (handles {} and {} at {:?}): expected two different \
                         handles below {k} and a finite position",
                        j.parent, j.child, j.pivot
                    ),
                ));
            }
        }
        for (i, t) in self.rest_turns.iter().enumerate() {
            let rotation = t.turn.is_finite()
                && (t.turn * t.turn.transpose()).abs_diff_eq(Mat3::IDENTITY, 1e-3)
                && t.turn.determinant() > 0.0;
            let again = self.rest_turns[..i].iter().any(|u| u.handle == t.handle);
            if t.handle >= k || again || !t.pivot.is_finite() || !rotation {
                return Err(Error::invalid(
                    context,
                    format!(
                        "rest turn {i} (handle {}): expected a handle below {k} turned once, a \
                         rotation and a finite pivot",
                        t.handle
                    ),
                ));
            }
        }
        for (i, t) in self.twins.iter().enumerate() {
            let again = self.twins[..i].iter().any(|u| u.handle == t.handle);
            let chained = self.twins.iter().any(|u| u.handle == t.of);
            if t.handle >= k || t.of >= k || t.handle == t.of || again || chained {
                return Err(Error::invalid(
                    context,
                    format!(
                        "twin {i} (handle {} as handle {}): expected two different handles below \
                         {k}, each handle a twin once and of a handle that is no twin",
                        t.handle, t.of
                    ),
                ));
            }
        }
        for v in 0..vertex_count {
            for (what, row) in [
                ("weights", self.row(v)),
                ("blended weights", self.blend_row(v)),
            ] {
                let s: f32 = row.iter().sum();
                if (s - 1.0).abs() > 1e-3 || row.iter().any(|w| !w.is_finite() || *w < 0.0) {
                    return Err(Error::invalid(
                        context,
                        format!(
                            "vertex {v}: {what} sum to {s}: expected non-negative weights summing to 1"
                        ),
                    ));
                }
            }
        }
        Ok(())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct HandleMotion {
    pub handle_count: usize,
    pub fps: f32,
    /// `frames × stride(handle_count)`, see the module documentation.
    pub data: Vec<f32>,
}

/// One frame's transforms, unpacked.
#[derive(Clone, Debug, PartialEq)]
pub struct HandleFrame {
    pub local_translation: Vec<Vec3>,
    pub local_rotation: Vec<Mat3>,
    pub root_translation: Vec3,
    pub root_rotation: Mat3,
}

impl HandleFrame {
    pub fn rest(k: usize) -> Self {
        Self {
            local_translation: vec![Vec3::ZERO; k],
            local_rotation: vec![Mat3::IDENTITY; k],
            root_translation: Vec3::ZERO,
            root_rotation: Mat3::IDENTITY,
        }
    }

    /// The world transform of every handle: `W_k = G ∘ L_k` as `x ↦ A x + b`.
    pub fn world_rigids(&self, handles: &[Vec3]) -> Vec<Rigid> {
        let g = self.global(handles[0]);
        handles
            .iter()
            .zip(&self.local_translation)
            .zip(&self.local_rotation)
            .map(|((h, t), r)| {
                let local = Rigid {
                    rotation: *r,
                    translation: *h + *t - *r * *h,
                };
                g.then_after(&local)
            })
            .collect()
    }

    /// `G(x) = R_g (x − h_0) + h_0 + t_g`.
    pub fn global(&self, h0: Vec3) -> Rigid {
        Rigid {
            rotation: self.root_rotation,
            translation: h0 + self.root_translation - self.root_rotation * h0,
        }
    }
}

impl HandleMotion {
    pub fn stride(handle_count: usize) -> usize {
        9 * handle_count + 9
    }

    pub fn new(handle_count: usize, fps: f32) -> Self {
        Self {
            handle_count,
            fps,
            data: Vec::new(),
        }
    }

    pub fn frame_count(&self) -> usize {
        self.data.len() / Self::stride(self.handle_count)
    }

    pub fn duration(&self) -> f32 {
        self.frame_count().saturating_sub(1) as f32 / self.fps
    }

    pub fn frame_slice(&self, f: usize) -> &[f32] {
        let s = Self::stride(self.handle_count);
        &self.data[f * s..(f + 1) * s]
    }

    pub fn frame(&self, f: usize) -> HandleFrame {
        let k = self.handle_count;
        let d = self.frame_slice(f);
        let v3 = |o: usize| Vec3::new(d[o], d[o + 1], d[o + 2]);
        let r6 = |o: usize| -> Rot6 { [d[o], d[o + 1], d[o + 2], d[o + 3], d[o + 4], d[o + 5]] };
        HandleFrame {
            local_translation: (0..k).map(|h| v3(3 * h)).collect(),
            local_rotation: (0..k).map(|h| mat3_from_rot6(&r6(3 * k + 6 * h))).collect(),
            root_translation: v3(9 * k),
            root_rotation: mat3_from_rot6(&r6(9 * k + 3)),
        }
    }

    pub fn push_frame(&mut self, frame: &HandleFrame) {
        assert_eq!(
            frame.local_translation.len(),
            self.handle_count,
            "frame has the wrong handle count"
        );
        for t in &frame.local_translation {
            self.data.extend(t.to_array());
        }
        for r in &frame.local_rotation {
            self.data.extend(rot6_from_mat3(*r));
        }
        self.data.extend(frame.root_translation.to_array());
        self.data.extend(rot6_from_mat3(frame.root_rotation));
    }

    /// Handle `h`'s local translation and rotation in frame `f` replaced; the rest of the frame is
    /// kept as stored (its 6D values not re-encoded).
    pub fn set_local(&mut self, f: usize, h: usize, translation: Vec3, rotation: Mat3) {
        let k = self.handle_count;
        let d = &mut self.data[f * Self::stride(k)..(f + 1) * Self::stride(k)];
        d[3 * h..3 * h + 3].copy_from_slice(&translation.to_array());
        d[3 * k + 6 * h..3 * k + 6 * h + 6].copy_from_slice(&rot6_from_mat3(rotation));
    }

    /// The root's global translation in frame `f`, read without decoding the frame's rotations.
    pub fn root_translation(&self, f: usize) -> Vec3 {
        let o = f * Self::stride(self.handle_count) + 9 * self.handle_count;
        Vec3::new(self.data[o], self.data[o + 1], self.data[o + 2])
    }

    /// The root's global translation in frame `f` replaced.
    pub fn set_root_translation(&mut self, f: usize, translation: Vec3) {
        let k = self.handle_count;
        let o = f * Self::stride(k) + 9 * k;
        self.data[o..o + 3].copy_from_slice(&translation.to_array());
    }

    /// A motion that holds the rest pose for `frames` frames.
    pub fn rest(handle_count: usize, frames: usize, fps: f32) -> Self {
        let mut m = Self::new(handle_count, fps);
        let mut one = Vec::with_capacity(Self::stride(handle_count));
        one.extend(std::iter::repeat_n(0.0, 3 * handle_count));
        for _ in 0..handle_count {
            one.extend(ROT6_IDENTITY);
        }
        one.extend([0.0; 3]);
        one.extend(ROT6_IDENTITY);
        for _ in 0..frames {
            m.data.extend_from_slice(&one);
        }
        m
    }

    /// World position of every handle centre at frame `f`.
    pub fn handle_positions(&self, f: usize, handles: &[Vec3]) -> Vec<Vec3> {
        self.frame(f)
            .world_rigids(handles)
            .iter()
            .zip(handles)
            .map(|(w, h)| w.apply(*h))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn largest_weights_are_each_handles_most_on_any_vertex() {
        let names = ["a", "b", "c"].map(String::from).to_vec();
        let rig = HandleRig::skinned(
            names,
            vec![Vec3::ZERO; 3],
            vec![1.0, 0.0, 0.0, 0.7, 0.29, 0.01, 0.2, 0.78, 0.02],
        );
        assert_eq!(rig.largest_weights(), vec![1.0, 0.78, 0.02]);
    }

    #[test]
    fn a_rest_turn_turns_about_its_pivot_and_undoes() {
        // Two handles; handle 1 (an arm) is turned 45° about z around the point (0.1, 1, 0).
        let handles = [Vec3::ZERO, Vec3::new(0.3, 0.8, 0.0)];
        let turn = RestTurn {
            handle: 1,
            turn: Mat3::from_rotation_z(std::f32::consts::FRAC_PI_4),
            pivot: Vec3::new(0.1, 1.0, 0.0),
        };
        let mut m = HandleMotion::rest(2, 2, 20.0);
        let mut frame = HandleFrame::rest(2);
        frame.local_rotation[1] = Mat3::from_rotation_x(0.7);
        frame.local_translation[1] = Vec3::new(0.0, 0.1, 0.2);
        m.push_frame(&frame);
        let turned = RestTurn::onto(&[turn], &handles, &m, false);
        // At rest the pivot stays put and the handle's centre swings about it.
        let w = turned.frame(0).world_rigids(&handles);
        assert!(w[1].apply(turn.pivot).abs_diff_eq(turn.pivot, 1e-5));
        let swung = turn.pivot + turn.turn * (handles[1] - turn.pivot);
        assert!(w[1].apply(handles[1]).abs_diff_eq(swung, 1e-5));
        assert_eq!(
            w[0],
            m.frame(0).world_rigids(&handles)[0],
            "the root is not turned"
        );
        // A moved frame: the motion's own rotation applies after the turn.
        let (plain, moved) = (
            m.frame(2).world_rigids(&handles),
            turned.frame(2).world_rigids(&handles),
        );
        let p = Vec3::new(0.5, 0.4, -0.2);
        let pre = turn.pivot + turn.turn * (p - turn.pivot);
        assert!(moved[1].apply(p).abs_diff_eq(plain[1].apply(pre), 1e-5));
        // And undone, the motion is the one it was.
        let back = RestTurn::onto(&[turn], &handles, &turned, true);
        for (a, b) in back.data.iter().zip(&m.data) {
            assert!((a - b).abs() < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn the_turned_rest_moves_each_vertex_by_its_blend_of_the_turns() {
        // Handle 1 (an arm) turned 90° about z around the origin; vertex 0 on the body, 1 on the arm,
        // 2 shared half and half.
        let rig = HandleRig {
            names: vec!["body".into(), "arm".into()],
            handles: vec![Vec3::ZERO, Vec3::X],
            weights: vec![1.0, 0.0, 0.0, 1.0, 0.5, 0.5],
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        };
        let turn = RestTurn {
            handle: 1,
            turn: Mat3::from_rotation_z(std::f32::consts::FRAC_PI_2),
            pivot: Vec3::ZERO,
        };
        let rest = [Vec3::new(0.0, -1.0, 0.0), Vec3::X, Vec3::new(2.0, 0.0, 0.0)];
        let turned = turned_rest(&[turn], &rig, &rest);
        assert!(turned[0].abs_diff_eq(rest[0], 1e-6), "the body stays");
        assert!(
            turned[1].abs_diff_eq(Vec3::Y, 1e-6),
            "the arm turns about the pivot"
        );
        assert!(
            turned[2].abs_diff_eq(Vec3::new(1.0, 1.0, 0.0), 1e-6),
            "half of the way"
        );
        assert_eq!(turned_rest(&[], &rig, &rest), rest.to_vec());
        // Through the skin, not the blend: a blend that puts everything on the body turns nothing,
        // the skin still turns the arm.
        let rig = HandleRig {
            blend: Some(vec![1.0, 0.0, 1.0, 0.0, 1.0, 0.0]),
            rest_turns: vec![turn],
            ..rig
        };
        assert_eq!(turned_rest(&rig.rest_turns, &rig, &rest), rest.to_vec());
        assert!(turned_skin(&rig, &rest)[1].abs_diff_eq(Vec3::Y, 1e-6));
    }

    #[test]
    fn layout_round_trips() {
        let k = 3;
        let mut frame = HandleFrame::rest(k);
        frame.local_translation[2] = Vec3::new(1.0, 2.0, 3.0);
        frame.local_rotation[1] = Mat3::from_quat(Quat::from_rotation_x(0.4));
        frame.root_translation = Vec3::new(0.0, 0.0, 5.0);
        frame.root_rotation = Mat3::from_quat(Quat::from_rotation_y(1.0));
        let mut m = HandleMotion::new(k, 20.0);
        m.push_frame(&frame);
        m.push_frame(&HandleFrame::rest(k));
        assert_eq!(m.data.len(), 2 * 36);
        assert_eq!(&m.data[6..9], &[1.0, 2.0, 3.0]);
        let back = m.frame(0);
        assert!((back.local_rotation[1] - frame.local_rotation[1]).abs_diff_eq(Mat3::ZERO, 1e-6));
        assert_eq!(back.root_translation, frame.root_translation);
        assert_eq!(m.frame(1), HandleMotion::rest(k, 1, 20.0).frame(0));
    }
}
