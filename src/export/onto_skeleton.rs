//! A handle motion written onto a rigged character's own skeleton, so an artist keeps their joints, names,
//! skin and weights and gets a clip they can clean up and blend like any other.
//!
//! Per frame the mesh is driven by the handles (what the app shows); the pose that skins the mesh closest
//! to it is then found by block coordinate descent over the joints, warm-started from the previous frame:
//! sweeping parents first, each skinned joint turns about its head (bone lengths stay the rest lengths)
//! with the joints below keeping their orientation and following their heads; every such turn is the
//! exact least-squares best for the whole blended mesh, all other joints held (a Procrustes fit), so the
//! error never grows. The topmost skinned joint (the hips, under a root bone that often has none) first
//! moves its whole subtree rigidly: that is the character's travel. Joints without skin follow their
//! parent; joints above all skin stay at rest. The clip is scored by posing the mesh through the
//! character's own skin against the handle-driven mesh.

use glam::{DMat3, DVec3, Mat3, Mat4, Vec3};

use crate::error::{Error, Result};
use crate::math::{Rigid, Transform};
use crate::motion::rotation::{outer, rotation_maximising_trace};
use crate::motion::{HandleMotion, HandleRig, best_fit_rigid, drive};
use crate::rig::{Clip, SkeletalRig, linear_blend_skinning};

/// A joint needs this much skin (in vertices' worth of weight) to be fitted rather than follow its parent.
const MIN_SKIN: f32 = 1.0;
/// Sweeps over the joints per frame; each solves one joint against what the others leave unexplained.
const SWEEPS: usize = 8;

/// How well the clip on the character's skeleton reproduces the handle motion.
#[derive(Clone, Copy, Debug, Default)]
pub struct SkeletonFit {
    /// Mean vertex distance over every frame, relative to the mesh height.
    pub mean: f32,
    /// The largest vertex distance of any frame, relative to the mesh height.
    pub max: f32,
}

/// The clip on `skeletal`'s skeleton that best follows `motion` on `rig` (both over `rest`, the mesh's
/// vertices in bind pose), and how close it comes.
pub fn clip_on_skeleton(
    rest: &[Vec3],
    skeletal: &SkeletalRig,
    rig: &HandleRig,
    motion: &HandleMotion,
    name: &str,
) -> Result<(Clip, SkeletonFit)> {
    let sk = &skeletal.skeleton;
    let j_count = sk.len();
    let v_count = rest.len();
    if skeletal.skin.vertex_count() != v_count || rig.vertex_count() != v_count {
        return Err(Error::invalid(
            "export onto the skeleton",
            format!(
                "the skin has {} vertices, the handle rig {}, the mesh {v_count}",
                skeletal.skin.vertex_count(),
                rig.vertex_count()
            ),
        ));
    }
    // Each joint's skin as (vertex, weight).
    let mut skin: Vec<Vec<(u32, f32)>> = vec![Vec::new(); j_count];
    for v in 0..v_count {
        for (j, w) in skeletal.skin.influences(v) {
            if w > 0.0 && (j as usize) < j_count {
                skin[j as usize].push((v as u32, w));
            }
        }
    }
    let mass: Vec<f32> = skin.iter().map(|s| s.iter().map(|e| e.1).sum()).collect();
    let inverse_bind = sk.inverse_bind();
    let (lo, hi) = rest
        .iter()
        .fold((f32::MAX, f32::MIN), |(a, b), p| (a.min(p.y), b.max(p.y)));
    let height = (hi - lo).max(1e-9);
    // Whether a joint or one of its ancestors carries skin (parents come first in a skeleton).
    let mut anchored = vec![false; j_count];
    for j in 0..j_count {
        let above = sk.parents[j]
            .filter(|&p| p < j)
            .is_some_and(|p| anchored[p]);
        anchored[j] = above || mass[j] >= MIN_SKIN;
    }

    // Each joint's subtree (itself first): turning a joint carries everything below it.
    let mut subtree: Vec<Vec<usize>> = (0..j_count).map(|j| vec![j]).collect();
    for j in (0..j_count).rev() {
        if let Some(p) = sk.parents[j].filter(|&p| p < j) {
            let below = subtree[j].clone();
            subtree[p].extend(below);
        }
    }
    let mut share = Share::new(v_count);
    let mut lever = vec![Vec3::ZERO; v_count];

    let mut frames = Vec::with_capacity(motion.frame_count());
    let (mut sum, mut max) = (0.0f64, 0.0f32);
    for f in 0..motion.frame_count() {
        let posed = drive(rest, rig, &motion.frame(f));
        // Start from the previous frame's pose (the rest pose at first): poses change little between
        // frames. Then sweep the joints, parents first, each step the best for the whole mesh with
        // every other joint held.
        let mut local: Vec<Transform> = frames
            .last()
            .cloned()
            .unwrap_or_else(|| sk.rest_local.clone());
        let mut world: Vec<Mat4> = sk.world_from_joint(&local);
        let skinning: Vec<Mat4> = world
            .iter()
            .zip(&inverse_bind)
            .map(|(w, b)| *w * *b)
            .collect();
        let mut blended = linear_blend_skinning(rest, &skeletal.skin, &skinning);
        for _ in 0..SWEEPS {
            for j in 0..j_count {
                if mass[j] < MIN_SKIN {
                    continue;
                }
                let parent = sk.parents[j].filter(|&p| p < j);
                if !parent.is_some_and(|p| anchored[p]) {
                    // The topmost skinned joint carries the whole body: move its subtree rigidly first.
                    share.fill(&subtree[j], &world, &inverse_bind, &skin, rest);
                    let (from, to, wt) = share.residual_targets(&posed, &blended);
                    let delta = best_fit_rigid(&from, &to, &wt, None);
                    if is_finite(&delta) && !from.is_empty() {
                        let d = delta.to_mat4();
                        for &i in &subtree[j] {
                            world[i] = d * world[i];
                        }
                        for &v in &share.touched {
                            let w = share.weight[v];
                            blended[v] += d.transform_point3(share.part[v] / w) * w - share.part[v];
                        }
                        let parent_world = parent.map_or(Mat4::IDENTITY, |p| world[p]);
                        let (_, r, t) =
                            (parent_world.inverse() * world[j]).to_scale_rotation_translation();
                        local[j].rotation = r.normalize();
                        local[j].translation = t;
                        world[j] = parent_world * local[j].to_mat4();
                    }
                }
                // Then turn the joint about its head b, the joints below keeping their orientation
                // and following their heads h_c: a vertex moves to const + R a_v with
                // a_v = u_v − w_v b + Σ_c W_cv (h_c − b) (u, w: this joint's share; W_c: child c's
                // subtree's weight), so the best R is a Procrustes fit of a_v to a_v + (q_v − p_v).
                let b = world[j].w_axis.truncate();
                share.fill(&subtree[j], &world, &inverse_bind, &skin, rest);
                for &v in &share.touched {
                    lever[v] = Vec3::ZERO;
                }
                let m = world[j] * inverse_bind[j];
                for &(v, w) in &skin[j] {
                    lever[v as usize] += (m.transform_point3(rest[v as usize]) - b) * w;
                }
                for &c in &subtree[j][1..] {
                    if sk.parents[c] != Some(j) {
                        continue;
                    }
                    let arm = world[c].w_axis.truncate() - b;
                    for &i in &subtree[c] {
                        for &(v, w) in &skin[i] {
                            lever[v as usize] += arm * w;
                        }
                    }
                }
                let from: Vec<Vec3> = share.touched.iter().map(|&v| lever[v]).collect();
                let to: Vec<Vec3> = share
                    .touched
                    .iter()
                    .map(|&v| lever[v] + posed[v] - blended[v])
                    .collect();
                let r = rotation_about(&from, &to, &vec![1.0; from.len()], Vec3::ZERO, Vec3::ZERO);
                if !r.is_finite() || from.is_empty() {
                    continue;
                }
                let delta = Rigid {
                    rotation: r,
                    translation: b - r * b,
                }
                .to_mat4();
                // `part` still holds the subtree's share before the turn.
                for &v in &share.touched {
                    blended[v] -= share.part[v];
                }
                world[j] = delta * world[j];
                let parent_world = parent.map_or(Mat4::IDENTITY, |p| world[p]);
                let (_, rotation, _) =
                    (parent_world.inverse() * world[j]).to_scale_rotation_translation();
                local[j].rotation = rotation.normalize();
                // Rebuilt from the local transform, so turns do not pile up rounding.
                world[j] = parent_world * local[j].to_mat4();
                for &i in &subtree[j][1..] {
                    let p = sk.parents[i].filter(|&p| p < i).unwrap_or(j);
                    if p == j {
                        // A child keeps its world orientation: its local turn undoes the parent's.
                        let (_, r, _) =
                            (world[j].inverse() * world[i]).to_scale_rotation_translation();
                        local[i].rotation = r.normalize();
                    }
                    world[i] = world[p] * local[i].to_mat4();
                }
                share.fill(&subtree[j], &world, &inverse_bind, &skin, rest);
                for &v in &share.touched {
                    blended[v] += share.part[v];
                }
            }
        }
        // Scored through the character's own skin, from the clip's own transforms.
        let world = sk.world_from_joint(&local);
        let skinning: Vec<Mat4> = world
            .iter()
            .zip(&inverse_bind)
            .map(|(w, b)| *w * *b)
            .collect();
        let ours = linear_blend_skinning(rest, &skeletal.skin, &skinning);
        for (a, b) in ours.iter().zip(&posed) {
            let d = (*a - *b).length();
            sum += d as f64;
            max = max.max(d);
        }
        frames.push(local);
    }
    let count = (motion.frame_count() * v_count).max(1);
    Ok((
        Clip {
            name: name.to_string(),
            fps: motion.fps,
            frames,
        },
        SkeletonFit {
            mean: (sum / count as f64) as f32 / height,
            max: max / height,
        },
    ))
}

/// Some joints' share of the blended mesh: per vertex `Σ w S(v)` (`part`) and `Σ w` (`weight`) over
/// those joints only, for the vertices they touch. Kept between calls so its buffers are reused.
struct Share {
    part: Vec<Vec3>,
    weight: Vec<f32>,
    touched: Vec<usize>,
}

impl Share {
    fn new(vertices: usize) -> Self {
        Self {
            part: vec![Vec3::ZERO; vertices],
            weight: vec![0.0; vertices],
            touched: Vec::new(),
        }
    }

    /// The share of `joints` under the skinning matrices `world · inverse_bind`.
    fn fill(
        &mut self,
        joints: &[usize],
        world: &[Mat4],
        inverse_bind: &[Mat4],
        skin: &[Vec<(u32, f32)>],
        rest: &[Vec3],
    ) {
        for &v in &self.touched {
            self.part[v] = Vec3::ZERO;
            self.weight[v] = 0.0;
        }
        self.touched.clear();
        for &i in joints {
            let m = world[i] * inverse_bind[i];
            for &(v, w) in &skin[i] {
                let v = v as usize;
                if self.weight[v] == 0.0 {
                    self.touched.push(v);
                }
                self.part[v] += m.transform_point3(rest[v]) * w;
                self.weight[v] += w;
            }
        }
    }

    /// The weighted fit that moves this share to explain the posed mesh, all else held: points `u/W`,
    /// targets `(q − (blended − u))/W`, weights `W²`.
    fn residual_targets(
        &self,
        posed: &[Vec3],
        blended: &[Vec3],
    ) -> (Vec<Vec3>, Vec<Vec3>, Vec<f32>) {
        let (mut from, mut to, mut wt) = (Vec::new(), Vec::new(), Vec::new());
        for &v in &self.touched {
            let w = self.weight[v];
            if w < 1e-4 {
                continue;
            }
            from.push(self.part[v] / w);
            to.push((posed[v] - blended[v] + self.part[v]) / w);
            wt.push(w * w);
        }
        (from, to, wt)
    }
}

fn is_finite(r: &Rigid) -> bool {
    r.rotation.is_finite() && r.translation.is_finite()
}

/// The rotation R minimising `Σ w |R (p − a) + b − q|²`: Kabsch about the pivot `a` (rest) → `b` (now).
/// Identity when the points cannot decide (all at the pivot).
fn rotation_about(from: &[Vec3], to: &[Vec3], w: &[f32], a: Vec3, b: Vec3) -> Mat3 {
    let (a, b) = (a.as_dvec3(), b.as_dvec3());
    let mut s = DMat3::ZERO;
    for ((p, q), &w) in from.iter().zip(to).zip(w) {
        let p: DVec3 = p.as_dvec3() - a;
        let q: DVec3 = q.as_dvec3() - b;
        s += outer(p, q) * w as f64;
    }
    if s.to_cols_array().iter().all(|x| x.abs() < 1e-18) {
        return Mat3::IDENTITY;
    }
    rotation_maximising_trace(&s).as_mat3()
}
