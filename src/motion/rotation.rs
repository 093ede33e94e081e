//! Rotations: the continuous 6D representation (Zhou et al. 2019) ↔ matrix ↔ quaternion, and the weighted
//! best-fit rigid transform (Horn's quaternion form of Kabsch / Besl–McKay, always a proper rotation).

use glam::{DMat3, DVec3, Mat3, Quat, Vec3};

use crate::math::Rigid;

/// The first two columns of a rotation matrix: `[c0.x, c0.y, c0.z, c1.x, c1.y, c1.z]`.
pub type Rot6 = [f32; 6];

pub const ROT6_IDENTITY: Rot6 = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0];

pub fn rot6_from_mat3(m: Mat3) -> Rot6 {
    [
        m.x_axis.x, m.x_axis.y, m.x_axis.z, m.y_axis.x, m.y_axis.y, m.y_axis.z,
    ]
}

/// Gram–Schmidt on the two columns; any 6 numbers give a rotation (a degenerate input gives the identity).
pub fn mat3_from_rot6(r: &Rot6) -> Mat3 {
    let a1 = Vec3::new(r[0], r[1], r[2]);
    let a2 = Vec3::new(r[3], r[4], r[5]);
    let b1 = a1.try_normalize().unwrap_or(Vec3::X);
    let b2 = (a2 - b1 * b1.dot(a2))
        .try_normalize()
        .unwrap_or_else(|| b1.any_orthonormal_vector());
    Mat3::from_cols(b1, b2, b1.cross(b2))
}

pub fn rot6_from_quat(q: Quat) -> Rot6 {
    rot6_from_mat3(Mat3::from_quat(q))
}

pub fn quat_from_rot6(r: &Rot6) -> Quat {
    Quat::from_mat3(&mat3_from_rot6(r)).normalize()
}

/// The rigid motion minimising `Σ w_i |R p_i + t − q_i|²`. `prior` adds `λ |R − R₀|²_F`, which keeps
/// under-determined fits (a point, a line) at the prior instead of an arbitrary rotation.
pub fn best_fit_rigid(p: &[Vec3], q: &[Vec3], w: &[f32], prior: Option<(Mat3, f32)>) -> Rigid {
    let wsum: f64 = w.iter().map(|&x| x as f64).sum();
    if wsum <= 0.0 {
        return Rigid::IDENTITY;
    }
    let mut pc = DVec3::ZERO;
    let mut qc = DVec3::ZERO;
    for ((a, b), &wi) in p.iter().zip(q).zip(w) {
        pc += a.as_dvec3() * wi as f64;
        qc += b.as_dvec3() * wi as f64;
    }
    pc /= wsum;
    qc /= wsum;
    let mut s = DMat3::ZERO;
    for ((a, b), &wi) in p.iter().zip(q).zip(w) {
        s += outer(a.as_dvec3() - pc, (b.as_dvec3() - qc) * wi as f64);
    }
    if let Some((r0, lambda)) = prior {
        s += r0.as_dmat3().transpose() * (lambda as f64 * wsum);
    }
    let r = rotation_maximising_trace(&s);
    let t = qc - r * pc;
    Rigid {
        rotation: r.as_mat3(),
        translation: t.as_vec3(),
    }
}

/// `p qᵀ` (columns are `p · q_j`).
pub fn outer(p: DVec3, q: DVec3) -> DMat3 {
    DMat3::from_cols(p * q.x, p * q.y, p * q.z)
}

/// The rotation R maximising `Σ q_iᵀ R p_i`, given `S = Σ p_i q_iᵀ` (Horn 1987).
pub fn rotation_maximising_trace(s: &DMat3) -> DMat3 {
    // s.col(j)[i] = S_ij with S_ij = Σ p_i q_j.
    let e = |i: usize, j: usize| s.col(j)[i];
    let (sxx, sxy, sxz) = (e(0, 0), e(0, 1), e(0, 2));
    let (syx, syy, syz) = (e(1, 0), e(1, 1), e(1, 2));
    let (szx, szy, szz) = (e(2, 0), e(2, 1), e(2, 2));
    let n = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let (vals, vecs) = jacobi4(n);
    let mut best = 0;
    for i in 1..4 {
        if vals[i] > vals[best] + 1e-12 {
            best = i;
        }
    }
    let (w, x, y, z) = (vecs[0][best], vecs[1][best], vecs[2][best], vecs[3][best]);
    let q = glam::DQuat::from_xyzw(x, y, z, w).normalize();
    DMat3::from_quat(q)
}

/// Eigen-decomposition of a symmetric 4×4 matrix by cyclic Jacobi rotations; eigenvectors are columns.
fn jacobi4(mut a: [[f64; 4]; 4]) -> ([f64; 4], [[f64; 4]; 4]) {
    let mut v = [[0.0; 4]; 4];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..50 {
        let off: f64 = (0..4)
            .flat_map(|i| (0..4).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        let scale: f64 = (0..4).map(|i| a[i][i] * a[i][i]).sum::<f64>() + off;
        if off <= 1e-30 * scale.max(1e-300) {
            break;
        }
        for p in 0..4 {
            for q in p + 1..4 {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for k in 0..4 {
                    let (akp, akq) = (a[k][p], a[k][q]);
                    a[k][p] = c * akp - s * akq;
                    a[k][q] = s * akp + c * akq;
                }
                for k in 0..4 {
                    let (apk, aqk) = (a[p][k], a[q][k]);
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ([a[0][0], a[1][1], a[2][2], a[3][3]], v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rot6_round_trips() {
        let q = Quat::from_euler(glam::EulerRot::YXZ, 0.7, -1.2, 2.5);
        let r = rot6_from_quat(q);
        assert!(quat_from_rot6(&r).angle_between(q) < 1e-5);
        let m = mat3_from_rot6(&r);
        assert!((m - Mat3::from_quat(q)).abs_diff_eq(Mat3::ZERO, 1e-5));
        assert_eq!(mat3_from_rot6(&ROT6_IDENTITY), Mat3::IDENTITY);
        // A scaled, skewed 6-vector still gives a rotation.
        let m = mat3_from_rot6(&[2.0, 0.1, 0.0, 0.5, 3.0, 0.2]);
        assert!((m.determinant() - 1.0).abs() < 1e-5);
        assert_eq!(mat3_from_rot6(&[0.0; 6]), Mat3::IDENTITY);
    }

    #[test]
    fn best_fit_recovers_a_rigid_motion() {
        let r = Mat3::from_quat(Quat::from_euler(glam::EulerRot::XYZ, 2.9, 0.3, -1.0));
        let t = Vec3::new(0.5, -2.0, 3.0);
        let p: Vec<Vec3> = (0..20)
            .map(|i| {
                Vec3::new(
                    (i as f32 * 0.37).sin(),
                    (i as f32 * 0.91).cos(),
                    i as f32 * 0.1,
                )
            })
            .collect();
        let q: Vec<Vec3> = p.iter().map(|x| r * *x + t).collect();
        let w: Vec<f32> = (0..20).map(|i| 0.1 + i as f32).collect();
        let fit = best_fit_rigid(&p, &q, &w, None);
        assert!((fit.rotation - r).abs_diff_eq(Mat3::ZERO, 1e-5));
        assert!((fit.translation - t).length() < 1e-5);
        // A reflected target still yields a proper rotation.
        let q: Vec<Vec3> = p.iter().map(|x| Vec3::new(-x.x, x.y, x.z)).collect();
        assert!((best_fit_rigid(&p, &q, &w, None).rotation.determinant() - 1.0).abs() < 1e-5);
        // A single point keeps the prior rotation.
        let fit = best_fit_rigid(&p[..1], &q[..1], &w[..1], Some((r, 1e-3)));
        assert!((fit.rotation - r).abs_diff_eq(Mat3::ZERO, 1e-4));
    }
}
