//! `drive` (the paper's Eq. 4) and its inverse `fit`: from rest vertices, weights and posed vertices per
//! frame to the handle motion with the least error (the paper's skeletal-to-handle conversion).
//!
//! `fit` starts from each handle's weighted best rigid fit (what the paper does) and then lowers the true
//! blended error by block-coordinate descent (as in SSDR, Le & Deng 2012): all handle centres in closed form
//! with the rotations fixed, then each rotation in closed form with everything else fixed.
//!
//! With [`FitOptions::joint_weight`] > 0 the fit also keeps the handles' joints closed
//! ([`Articulation`](super::articulate::Articulation)): where two handles share vertices, the pivot
//! `c_ab` must land at the same place under both transforms, at weight `λ W_ab`. Without it the fit is free
//! to reproduce a bent limb by pulling two handles apart (translations doing what rotations should), and a
//! model trained on such fits learns motions that only look whole while their joints stay open; the
//! sampler's closing then has to choose between tearing and freezing them.

use glam::{DMat3, DVec3, Mat3, Vec3};

use super::handle_motion::{HandleFrame, HandleMotion, HandleRig};
use super::rotation::{best_fit_rigid, outer, rotation_maximising_trace};
use crate::math::Rigid;

/// Posed vertices of one frame: `v' = Σ_k s_k W_k(v)` with `W_k = G ∘ L_k`.
pub fn drive(rest: &[Vec3], rig: &HandleRig, frame: &HandleFrame) -> Vec<Vec3> {
    let w = frame.world_rigids(&rig.handles);
    blend(rest, rig, &w)
}

/// Posed vertices of every frame.
pub fn drive_motion(rest: &[Vec3], rig: &HandleRig, motion: &HandleMotion) -> Vec<Vec<Vec3>> {
    (0..motion.frame_count())
        .map(|f| drive(rest, rig, &motion.frame(f)))
        .collect()
}

/// Linear blend of world rigid transforms.
pub fn blend(rest: &[Vec3], rig: &HandleRig, world: &[Rigid]) -> Vec<Vec3> {
    rest.iter()
        .enumerate()
        .map(|(v, p)| blend_vertex(rig.row(v), world, *p))
        .collect()
}

/// One rest vertex `p` with weights `row` under the world transforms.
pub fn blend_vertex(row: &[f32], world: &[Rigid], p: Vec3) -> Vec3 {
    let mut a = Mat3::ZERO;
    let mut b = Vec3::ZERO;
    for (h, &s) in row.iter().enumerate() {
        if s != 0.0 {
            a += world[h].rotation * s;
            b += world[h].translation * s;
        }
    }
    a * p + b
}

/// Options of [`fit`].
#[derive(Clone, Copy, Debug)]
pub struct FitOptions {
    /// Block-coordinate descent rounds after the per-handle rigid fit (0 = the paper's conversion only).
    pub refine_iterations: usize,
    /// λ: weight of the joints' gaps against the blended vertex error (0 = joints free, the paper's fit).
    pub joint_weight: f32,
    /// The per-handle rigid fit weighs each vertex by its skinning weight to this power (1 = the paper's
    /// conversion). A predicted rig's rows have long tails: at 1 a small handle's rotation follows the
    /// many body vertices it holds a little of, not the limb it holds. Higher powers lower the fit error
    /// but tear more once the sampler closes the joints (`docs/EVAL.md`, session 10): 1 everywhere.
    pub rotation_power: f32,
    /// Rounds of the closed fit (0: off): the translations re-solved so the joints close, as the
    /// sampler's closing re-solves them ([`Articulation::project_frame`](super::articulate::Articulation::project_frame)
    /// with the default [`JointOptions`](super::articulate::JointOptions)'s anchor and floor; the bend
    /// limit is not applied), then the rotations fitted again to the blended error with the centres
    /// where the closing put them. Measured worse for the motion data
    /// (`docs/EVAL.md`, session 25: on 35 takes fit error 0.28 → 1.31 % of height at 4 rounds; real
    /// raised hands above the head 10 → 5 of 16), so `tapmo data build` fits freely; `tapmo data
    /// fitting --closed-rounds` compares it.
    pub closed_rounds: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        Self {
            refine_iterations: 6,
            joint_weight: 0.0,
            rotation_power: 1.0,
            closed_rounds: 0,
        }
    }
}

/// A joint seen from one of its handles: the other handle, `λ W_ab` and the pivot.
#[derive(Clone, Copy, Debug)]
struct JointTerm {
    other: usize,
    weight: f64,
    pivot: Vec3,
}

/// Precomputed per-rig data for fitting many frames.
pub struct Fitter<'a> {
    rest: &'a [Vec3],
    rig: &'a HandleRig,
    columns: Vec<Vec<(u32, f32)>>,
    /// `SᵀS` for the centre solve, with a small ridge so unused handles stay put.
    gram: Vec<f64>,
    ridge: f64,
    /// Per handle, its joints (empty when `joint_weight` is 0).
    joints: Vec<Vec<JointTerm>>,
    /// The sampler's closing, for the closed fit (`closed_rounds` > 0).
    closing: Option<super::articulate::Articulation>,
    options: FitOptions,
}

impl<'a> Fitter<'a> {
    pub fn new(rest: &'a [Vec3], rig: &'a HandleRig, options: FitOptions) -> Self {
        let k = rig.handle_count();
        let columns = rig.columns(1e-6);
        let mut gram = vec![0.0f64; k * k];
        for v in 0..rest.len() {
            let row = rig.row(v);
            for a in 0..k {
                if row[a] == 0.0 {
                    continue;
                }
                for b in 0..k {
                    gram[a * k + b] += row[a] as f64 * row[b] as f64;
                }
            }
        }
        let trace: f64 = (0..k).map(|a| gram[a * k + a]).sum();
        let ridge = 1e-8 * trace.max(1e-12) / k as f64;
        for a in 0..k {
            gram[a * k + a] += ridge;
        }
        let mut joints = vec![Vec::new(); k];
        if options.joint_weight > 0.0 {
            let lambda = options.joint_weight as f64;
            for j in super::articulate::Articulation::new(rest, rig).joints() {
                let w = lambda * j.weight as f64;
                // The gap is linear in the centres: a graph Laplacian, constant over frames.
                gram[j.a * k + j.a] += w;
                gram[j.b * k + j.b] += w;
                gram[j.a * k + j.b] -= w;
                gram[j.b * k + j.a] -= w;
                let term = |other| JointTerm {
                    other,
                    weight: w,
                    pivot: j.pivot,
                };
                joints[j.a].push(term(j.b));
                joints[j.b].push(term(j.a));
            }
        }
        let closing = (options.closed_rounds > 0).then(|| {
            super::articulate::Articulation::configured(
                rest,
                rig,
                &super::articulate::JointOptions::default(),
            )
        });
        Self {
            rest,
            rig,
            columns,
            gram,
            ridge,
            joints,
            closing,
            options,
        }
    }

    /// The centres `centre` moved so that the joints close (the sampler's projection of one frame:
    /// anchored to where they were, rotations kept).
    fn close_centres(
        &self,
        closing: &super::articulate::Articulation,
        rot: &[Mat3],
        centre: &mut [Vec3],
    ) {
        let h = &self.rig.handles;
        let frame = HandleFrame {
            local_rotation: rot.to_vec(),
            local_translation: centre.iter().zip(h).map(|(c, hk)| *c - *hk).collect(),
            root_translation: Vec3::ZERO,
            root_rotation: Mat3::IDENTITY,
        };
        let closed = closing.project_frame(&frame, &[]);
        for (c, (t, hk)) in centre
            .iter_mut()
            .zip(closed.local_translation.iter().zip(h))
        {
            *c = *hk + *t;
        }
    }

    /// World rigid transforms of the handles that best reproduce `posed`.
    pub fn fit_world(&self, posed: &[Vec3], previous: Option<&[Rigid]>) -> Vec<Rigid> {
        let k = self.rig.handle_count();
        let h = &self.rig.handles;
        // 1. Per-handle weighted rigid fit.
        // The whole mesh's rotation is the prior only for a first frame; later frames start from the last.
        let global_guess = match previous {
            Some(_) => Mat3::IDENTITY,
            None => {
                let w: Vec<f32> = vec![1.0; self.rest.len()];
                best_fit_rigid(self.rest, posed, &w, None).rotation
            }
        };
        let mut rot: Vec<Mat3> = Vec::with_capacity(k);
        let mut centre: Vec<Vec3> = Vec::with_capacity(k);
        for hk in 0..k {
            let col = &self.columns[hk];
            let prior = previous.map(|p| p[hk].rotation).unwrap_or(global_guess);
            if col.is_empty() {
                let r = previous.map(|p| p[hk]).unwrap_or(Rigid {
                    rotation: prior,
                    translation: Vec3::ZERO,
                });
                rot.push(r.rotation);
                centre.push(r.apply(h[hk]));
                continue;
            }
            let p: Vec<Vec3> = col.iter().map(|(v, _)| self.rest[*v as usize]).collect();
            let q: Vec<Vec3> = col.iter().map(|(v, _)| posed[*v as usize]).collect();
            let power = self.options.rotation_power;
            let w: Vec<f32> = if power == 1.0 {
                col.iter().map(|(_, s)| *s).collect()
            } else {
                col.iter().map(|(_, s)| s.powf(power)).collect()
            };
            let r = best_fit_rigid(&p, &q, &w, Some((prior, 1e-4)));
            rot.push(r.rotation);
            centre.push(r.apply(h[hk]));
        }
        // 2. Refine the blended error: W_k(x) = R_k (x − h_k) + c_k.
        for _ in 0..self.options.refine_iterations {
            self.solve_centres(posed, &rot, &mut centre);
            self.solve_rotations(posed, &mut rot, &centre);
        }
        if self.options.refine_iterations > 0 {
            self.solve_centres(posed, &rot, &mut centre);
        }
        if let Some(closing) = &self.closing {
            // Each projection pulls towards the last centres, so the rounds close the joints further
            // while the rotations take over what the handles' parting did.
            for _ in 0..self.options.closed_rounds {
                self.close_centres(closing, &rot, &mut centre);
                self.solve_rotations(posed, &mut rot, &centre);
            }
            self.close_centres(closing, &rot, &mut centre);
        }
        (0..k)
            .map(|i| Rigid {
                rotation: rot[i],
                translation: centre[i] - rot[i] * h[i],
            })
            .collect()
    }

    fn solve_centres(&self, posed: &[Vec3], rot: &[Mat3], centre: &mut [Vec3]) {
        let k = self.rig.handle_count();
        let h = &self.rig.handles;
        // Right-hand side Sᵀ U with u_i = v'_i − Σ_k s_ik R_k (v_i − h_k), plus the ridge pulling to the old centre.
        let mut rhs = vec![DVec3::ZERO; k];
        for (v, p) in self.rest.iter().enumerate() {
            let row = self.rig.row(v);
            let mut u = posed[v].as_dvec3();
            for a in 0..k {
                if row[a] != 0.0 {
                    u -= (rot[a] * (*p - h[a])).as_dvec3() * row[a] as f64;
                }
            }
            for a in 0..k {
                if row[a] != 0.0 {
                    rhs[a] += u * row[a] as f64;
                }
            }
        }
        // The same ridge as on the diagonal of `gram`, so it pulls exactly towards the old centres.
        for a in 0..k {
            rhs[a] += centre[a].as_dvec3() * self.ridge;
        }
        // Joints: λW (c_a − c_b + d_ab) = 0 with d_ab = R_a (p − h_a) − R_b (p − h_b); each pair once.
        for (a, terms) in self.joints.iter().enumerate() {
            for t in terms.iter().filter(|t| t.other > a) {
                let b = t.other;
                let d = (rot[a] * (t.pivot - h[a]) - rot[b] * (t.pivot - h[b])).as_dvec3();
                rhs[a] -= d * t.weight;
                rhs[b] += d * t.weight;
            }
        }
        if let Some(sol) = solve_spd(&self.gram, k, &rhs) {
            for a in 0..k {
                centre[a] = sol[a].as_vec3();
            }
        }
    }

    fn solve_rotations(&self, posed: &[Vec3], rot: &mut [Mat3], centre: &[Vec3]) {
        let k = self.rig.handle_count();
        let h = &self.rig.handles;
        let mut pred: Vec<Vec3> = self
            .rest
            .iter()
            .enumerate()
            .map(|(v, p)| {
                let row = self.rig.row(v);
                (0..k)
                    .filter(|&a| row[a] != 0.0)
                    .map(|a| (rot[a] * (*p - h[a]) + centre[a]) * row[a])
                    .sum()
            })
            .collect();
        for a in 0..k {
            let col = &self.columns[a];
            if col.is_empty() {
                continue;
            }
            // Residual target of s_a R_a (v − h_a): v' − pred + s_a R_a^old (v − h_a).
            let mut s = DMat3::ZERO;
            for &(v, w) in col {
                let d = self.rest[v as usize] - h[a];
                let own = rot[a] * d * w;
                let r = posed[v as usize] - pred[v as usize] + own;
                s += outer(d.as_dvec3(), r.as_dvec3() * w as f64);
            }
            // A joint asks R_a (p − h_a) + c_a to meet the other handle's image of the pivot.
            for t in &self.joints[a] {
                let b = t.other;
                let target = rot[b] * (t.pivot - h[b]) + centre[b] - centre[a];
                s += outer((t.pivot - h[a]).as_dvec3(), target.as_dvec3() * t.weight);
            }
            let new = rotation_maximising_trace(&s).as_mat3();
            for &(v, w) in col {
                let d = self.rest[v as usize] - h[a];
                pred[v as usize] += (new * d - rot[a] * d) * w;
            }
            rot[a] = new;
        }
    }

    /// The handle motion of one frame, split into the global motion (handle 0's) and local motions.
    pub fn frame_from_world(&self, world: &[Rigid]) -> HandleFrame {
        let h = &self.rig.handles;
        let rg = world[0].rotation;
        let c0 = world[0].apply(h[0]);
        let rgt = rg.transpose();
        HandleFrame {
            local_rotation: world.iter().map(|w| rgt * w.rotation).collect(),
            local_translation: world
                .iter()
                .zip(h)
                .map(|(w, hk)| rgt * (w.apply(*hk) - c0) + h[0] - *hk)
                .collect(),
            root_translation: c0 - h[0],
            root_rotation: rg,
        }
    }
}

/// Fits a motion to posed frames; each frame starts from the previous frame's rotations.
pub fn fit(
    rest: &[Vec3],
    rig: &HandleRig,
    posed_frames: &[Vec<Vec3>],
    fps: f32,
    options: FitOptions,
) -> HandleMotion {
    let fitter = Fitter::new(rest, rig, options);
    let mut motion = HandleMotion::new(rig.handle_count(), fps);
    let mut prev: Option<Vec<Rigid>> = None;
    for posed in posed_frames {
        let w = fitter.fit_world(posed, prev.as_deref());
        motion.push_frame(&fitter.frame_from_world(&w));
        prev = Some(w);
    }
    motion
}

/// Cholesky solve of a K×K symmetric positive definite system with 3 right-hand sides.
pub(crate) fn solve_spd(a: &[f64], k: usize, b: &[DVec3]) -> Option<Vec<DVec3>> {
    let mut l = vec![0.0f64; k * k];
    for i in 0..k {
        for j in 0..=i {
            let mut s = a[i * k + j];
            for p in 0..j {
                s -= l[i * k + p] * l[j * k + p];
            }
            if i == j {
                if s <= 0.0 {
                    return None;
                }
                l[i * k + i] = s.sqrt();
            } else {
                l[i * k + j] = s / l[j * k + j];
            }
        }
    }
    let mut y = vec![DVec3::ZERO; k];
    for i in 0..k {
        let mut s = b[i];
        for p in 0..i {
            s -= y[p] * l[i * k + p];
        }
        y[i] = s / l[i * k + i];
    }
    let mut x = vec![DVec3::ZERO; k];
    for i in (0..k).rev() {
        let mut s = y[i];
        for p in i + 1..k {
            s -= x[p] * l[p * k + i];
        }
        x[i] = s / l[i * k + i];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    /// A bar of 41 vertices along +Y with two handles blending smoothly across the middle.
    fn bar() -> (Vec<Vec3>, HandleRig) {
        let rest: Vec<Vec3> = (0..41)
            .flat_map(|i| {
                let y = i as f32 / 40.0;
                [Vec3::new(-0.05, y, 0.0), Vec3::new(0.05, y, 0.02)]
            })
            .collect();
        let mut weights = Vec::new();
        for p in &rest {
            let s = ((p.y - 0.3) / 0.4).clamp(0.0, 1.0);
            weights.extend([1.0 - s, s]);
        }
        let handles = HandleRig::centroids(&rest, &weights, 2);
        (
            rest,
            HandleRig {
                names: vec!["root".into(), "top".into()],
                handles,
                weights,
                blend: None,
                chains: Vec::new(),
                skeleton_joints: Vec::new(),
                rest_turns: Vec::new(),
                twins: Vec::new(),
            },
        )
    }

    fn bent_frame(k: usize) -> HandleFrame {
        let mut f = HandleFrame::rest(k);
        f.local_rotation[1] = Mat3::from_quat(Quat::from_rotation_z(0.6));
        f.local_translation[1] = Vec3::new(0.05, -0.02, 0.0);
        f.root_rotation = Mat3::from_quat(Quat::from_rotation_y(1.2));
        f.root_translation = Vec3::new(1.0, 0.1, -2.0);
        f
    }

    #[test]
    fn drive_rest_is_identity() {
        let (rest, rig) = bar();
        let out = drive(&rest, &rig, &HandleFrame::rest(2));
        for (a, b) in rest.iter().zip(&out) {
            assert!((*a - *b).length() < 1e-6);
        }
    }

    #[test]
    fn fit_inverts_drive() {
        let (rest, rig) = bar();
        let frame = bent_frame(2);
        let posed = drive(&rest, &rig, &frame);
        let m = fit(
            &rest,
            &rig,
            std::slice::from_ref(&posed),
            20.0,
            FitOptions {
                refine_iterations: 30,
                ..Default::default()
            },
        );
        let again = drive(&rest, &rig, &m.frame(0));
        let err: f32 = posed
            .iter()
            .zip(&again)
            .map(|(a, b)| (*a - *b).length())
            .fold(0.0, f32::max);
        assert!(err < 1e-4, "max error {err}");
        // The global part is handle 0's motion, so its local part is the identity.
        let f = m.frame(0);
        assert!(f.local_translation[0].length() < 1e-5);
        assert!((f.root_rotation - frame.root_rotation).abs_diff_eq(Mat3::ZERO, 1e-4));
    }

    #[test]
    fn refinement_lowers_the_paper_conversion_error() {
        let (rest, rig) = bar();
        let posed = drive(&rest, &rig, &bent_frame(2));
        let err = |it| {
            let m = fit(
                &rest,
                &rig,
                std::slice::from_ref(&posed),
                20.0,
                FitOptions {
                    refine_iterations: it,
                    ..Default::default()
                },
            );
            let again = drive(&rest, &rig, &m.frame(0));
            posed
                .iter()
                .zip(&again)
                .map(|(a, b)| (*a - *b).length())
                .sum::<f32>()
        };
        let (plain, refined) = (err(0), err(6));
        assert!(refined < plain * 0.5, "refined {refined} vs plain {plain}");
    }

    #[test]
    fn a_joint_weight_keeps_the_fitted_joints_closed() {
        let (rest, rig) = bar();
        // A target the rig reproduces only by pulling its handles apart.
        let mut f = HandleFrame::rest(2);
        f.local_translation[1] = Vec3::new(0.15, 0.1, 0.0);
        let posed = drive(&rest, &rig, &f);
        let art = crate::motion::Articulation::new(&rest, &rig);
        let gap = |joint_weight| {
            let options = FitOptions {
                refine_iterations: 20,
                joint_weight,
                ..Default::default()
            };
            let m = fit(&rest, &rig, std::slice::from_ref(&posed), 20.0, options);
            art.gap(&m.frame(0))
        };
        let (free, held) = (gap(0.0), gap(100.0));
        assert!(
            free > 0.05,
            "the free fit reproduces the open joint: {free}"
        );
        assert!(held < 0.2 * free, "held {held} vs free {free}");
    }

    #[test]
    fn a_closed_fit_closes_an_open_target_and_reproduces_a_closed_bend() {
        let (rest, rig) = bar();
        let art = crate::motion::Articulation::new(&rest, &rig);
        let fitted = |posed: &[Vec3], closed_rounds| {
            let options = FitOptions {
                refine_iterations: 6,
                closed_rounds,
                ..Default::default()
            };
            let m = fit(&rest, &rig, &[posed.to_vec()], 20.0, options);
            let again = drive(&rest, &rig, &m.frame(0));
            let err = posed
                .iter()
                .zip(&again)
                .map(|(a, b)| (*a - *b).length())
                .sum::<f32>()
                / posed.len() as f32;
            (art.gap(&m.frame(0)), err)
        };
        // Pulled apart: only parted handles reproduce it; the closed fit gives that up.
        let mut open = HandleFrame::rest(2);
        open.local_translation[1] = Vec3::new(0.15, 0.1, 0.0);
        let posed = drive(&rest, &rig, &open);
        let ((free_gap, _), (closed_gap, _)) = (fitted(&posed, 0), fitted(&posed, 4));
        assert!(
            free_gap > 0.05,
            "the free fit parts the handles: {free_gap}"
        );
        assert!(
            closed_gap < 0.2 * free_gap,
            "closed {closed_gap} vs free {free_gap}"
        );
        // Bent about the joint: closed already, so the closed fit keeps it as well as the free one.
        let pivot = art.joints()[0].pivot;
        let c = rig.handles[1];
        let turn = Mat3::from_quat(Quat::from_rotation_z(0.7));
        let mut bent = HandleFrame::rest(2);
        bent.local_rotation[1] = turn;
        bent.local_translation[1] = pivot - c - turn * (pivot - c);
        let posed = drive(&rest, &rig, &bent);
        let ((_, free_err), (gap, err)) = (fitted(&posed, 0), fitted(&posed, 4));
        assert!(gap < 0.01, "a bend about the joint stays closed: {gap}");
        assert!(
            err < free_err + 0.01,
            "closed error {err} vs free {free_err}"
        );
    }

    #[test]
    fn a_higher_rotation_power_keeps_a_small_handle_on_its_limb() {
        // The top handle holds the upper fifth of the bar and a 5 % tail everywhere else; the upper fifth
        // turns 0.8 rad about its base, the rest stays put.
        let rest: Vec<Vec3> = (0..101)
            .flat_map(|i| {
                let y = i as f32 / 100.0;
                [Vec3::new(-0.05, y, 0.0), Vec3::new(0.05, y, 0.0)]
            })
            .collect();
        let mut weights = Vec::new();
        for p in &rest {
            let s = if p.y > 0.8 { 0.95 } else { 0.05 };
            weights.extend([1.0 - s, s]);
        }
        let handles = HandleRig::centroids(&rest, &weights, 2);
        let rig = HandleRig {
            names: vec!["root".into(), "top".into()],
            handles,
            weights,
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        };
        let turn = Mat3::from_rotation_z(0.8);
        let base = Vec3::new(0.0, 0.8, 0.0);
        let posed: Vec<Vec3> = rest
            .iter()
            .map(|&p| {
                if p.y > 0.8 {
                    base + turn * (p - base)
                } else {
                    p
                }
            })
            .collect();
        let angle = |power: f32| {
            let options = FitOptions {
                refine_iterations: 0,
                rotation_power: power,
                ..Default::default()
            };
            let m = fit(&rest, &rig, std::slice::from_ref(&posed), 20.0, options);
            let f = m.frame(0);
            let r = f.root_rotation * f.local_rotation[1];
            let x = r * Vec3::X;
            x.y.atan2(x.x)
        };
        let (paper, sharp) = (angle(1.0), angle(4.0));
        assert!(
            (sharp - 0.8).abs() < 0.5 * (paper - 0.8).abs(),
            "turn fitted at power 1: {paper:.3} rad, at power 4: {sharp:.3} rad (true 0.8)"
        );
    }
}
