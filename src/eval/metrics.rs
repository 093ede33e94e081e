//! The paper's metrics (§4) on embeddings and posed meshes. Embeddings are the evaluator's unit vectors;
//! distances are Euclidean. All figures are deterministic for a seed.

use glam::Vec3;

use crate::diffusion::schedule::Normal;

fn dist(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y) * (x - y))
        .sum::<f32>()
        .sqrt()
}

/// R-Precision top-1/2/3: motions are shuffled into pools of `pool` with distinct `groups` (takes, so the
/// same take on two bodies is never its own distractor); each motion ranks the pool's texts by distance and
/// hits at k when its own text is among the k nearest. Incomplete pools are dropped.
pub fn r_precision(
    motion: &[Vec<f32>],
    text: &[Vec<f32>],
    groups: &[usize],
    pool: usize,
    seed: u64,
) -> [f32; 3] {
    let mut order: Vec<usize> = (0..motion.len().min(text.len())).collect();
    Normal::new(seed).shuffle(&mut order);
    let mut hits = [0usize; 3];
    let mut count = 0usize;
    let mut rest = order;
    while rest.len() >= pool {
        let mut chosen = Vec::with_capacity(pool);
        let mut left = Vec::new();
        for i in rest {
            if chosen.len() < pool && chosen.iter().all(|&c: &usize| groups[c] != groups[i]) {
                chosen.push(i);
            } else {
                left.push(i);
            }
        }
        if chosen.len() < pool {
            break;
        }
        for &i in &chosen {
            let own = dist(&motion[i], &text[i]);
            let rank = chosen
                .iter()
                .filter(|&&j| j != i && dist(&motion[i], &text[j]) < own)
                .count();
            for (k, h) in hits.iter_mut().enumerate() {
                if rank <= k {
                    *h += 1;
                }
            }
            count += 1;
        }
        rest = left;
    }
    hits.map(|h| {
        if count == 0 {
            f32::NAN
        } else {
            h as f32 / count as f32
        }
    })
}

/// Mean distance between each motion and its own text.
pub fn mm_dist(motion: &[Vec<f32>], text: &[Vec<f32>]) -> f32 {
    let n = motion.len().min(text.len());
    if n == 0 {
        return f32::NAN;
    }
    motion
        .iter()
        .zip(text)
        .map(|(m, t)| dist(m, t))
        .sum::<f32>()
        / n as f32
}

/// Mean distance of `pairs` random pairs of distinct items.
pub fn diversity(x: &[Vec<f32>], pairs: usize, seed: u64) -> f32 {
    if x.len() < 2 || pairs == 0 {
        return f32::NAN;
    }
    let mut rng = Normal::new(seed);
    let mut sum = 0.0;
    for _ in 0..pairs {
        let i = rng.index(x.len());
        let mut j = rng.index(x.len() - 1);
        if j >= i {
            j += 1;
        }
        sum += dist(&x[i], &x[j]);
    }
    sum / pairs as f32
}

/// MModality: within each group (the samples of one text), the diversity of `pairs` pairs; averaged.
pub fn mmodality(groups: &[Vec<Vec<f32>>], pairs: usize, seed: u64) -> f32 {
    let v: Vec<f32> = groups
        .iter()
        .enumerate()
        .filter(|(_, g)| g.len() >= 2)
        .map(|(i, g)| diversity(g, pairs, seed.wrapping_add(i as u64)))
        .collect();
    if v.is_empty() {
        f32::NAN
    } else {
        v.iter().sum::<f32>() / v.len() as f32
    }
}

/// Fréchet distance between Gaussians fitted to two sets of feature vectors:
/// `|μa − μb|² + tr(Ca + Cb − 2 (Ca^½ Cb Ca^½)^½)`.
pub fn fid(a: &[Vec<f32>], b: &[Vec<f32>]) -> f64 {
    if a.len() < 2 || b.len() < 2 {
        return f64::NAN;
    }
    let (ma, ca) = mean_cov(a);
    let (mb, cb) = mean_cov(b);
    let d = ma.len();
    let mean_term: f64 = ma.iter().zip(&mb).map(|(x, y)| (x - y).powi(2)).sum();
    let sa = sym_sqrt(&ca, d);
    let m = matmul(&matmul(&sa, &cb, d), &sa, d);
    let (vals, _) = sym_eigen(&m, d);
    let cross: f64 = vals.iter().map(|v| v.max(0.0).sqrt()).sum();
    let trace = |c: &[f64]| (0..d).map(|i| c[i * d + i]).sum::<f64>();
    (mean_term + trace(&ca) + trace(&cb) - 2.0 * cross).max(0.0)
}

fn mean_cov(x: &[Vec<f32>]) -> (Vec<f64>, Vec<f64>) {
    let d = x[0].len();
    let n = x.len() as f64;
    let mut mean = vec![0.0f64; d];
    for v in x {
        for (m, a) in mean.iter_mut().zip(v) {
            *m += *a as f64 / n;
        }
    }
    let mut cov = vec![0.0f64; d * d];
    for v in x {
        let c: Vec<f64> = v.iter().zip(&mean).map(|(a, m)| *a as f64 - m).collect();
        for i in 0..d {
            for j in i..d {
                cov[i * d + j] += c[i] * c[j];
            }
        }
    }
    for i in 0..d {
        for j in i..d {
            let v = cov[i * d + j] / (n - 1.0);
            cov[i * d + j] = v;
            cov[j * d + i] = v;
        }
    }
    (mean, cov)
}

fn matmul(a: &[f64], b: &[f64], d: usize) -> Vec<f64> {
    let mut out = vec![0.0; d * d];
    for i in 0..d {
        for k in 0..d {
            let aik = a[i * d + k];
            if aik != 0.0 {
                for j in 0..d {
                    out[i * d + j] += aik * b[k * d + j];
                }
            }
        }
    }
    out
}

/// Square root of a symmetric positive semi-definite matrix.
fn sym_sqrt(c: &[f64], d: usize) -> Vec<f64> {
    let (vals, vecs) = sym_eigen(c, d);
    let mut out = vec![0.0; d * d];
    for (k, v) in vals.iter().enumerate() {
        let s = v.max(0.0).sqrt();
        for i in 0..d {
            for j in 0..d {
                out[i * d + j] += s * vecs[i * d + k] * vecs[j * d + k];
            }
        }
    }
    out
}

/// Eigenvalues and eigenvectors (columns) of a symmetric matrix by cyclic Jacobi rotations.
pub fn sym_eigen(c: &[f64], d: usize) -> (Vec<f64>, Vec<f64>) {
    let mut a = c.to_vec();
    let mut v = vec![0.0; d * d];
    for i in 0..d {
        v[i * d + i] = 1.0;
    }
    let scale: f64 = a.iter().map(|x| x * x).sum::<f64>().max(1e-300);
    for _ in 0..60 {
        let off: f64 = (0..d)
            .flat_map(|i| (0..d).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i * d + j].powi(2))
            .sum();
        if off <= 1e-22 * scale {
            break;
        }
        for p in 0..d {
            for q in p + 1..d {
                let apq = a[p * d + q];
                if apq.abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q * d + q] - a[p * d + p]) / (2.0 * apq);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let cs = 1.0 / (t * t + 1.0).sqrt();
                let sn = t * cs;
                for k in 0..d {
                    let (akp, akq) = (a[k * d + p], a[k * d + q]);
                    a[k * d + p] = cs * akp - sn * akq;
                    a[k * d + q] = sn * akp + cs * akq;
                }
                for k in 0..d {
                    let (apk, aqk) = (a[p * d + k], a[q * d + k]);
                    a[p * d + k] = cs * apk - sn * aqk;
                    a[q * d + k] = sn * apk + cs * aqk;
                }
                for k in 0..d {
                    let (vkp, vkq) = (v[k * d + p], v[k * d + q]);
                    v[k * d + p] = cs * vkp - sn * vkq;
                    v[k * d + q] = sn * vkp + cs * vkq;
                }
            }
        }
    }
    ((0..d).map(|i| a[i * d + i]).collect(), v)
}

/// Foot sliding: mean horizontal speed (units/s) of the vertices that touch the ground (within
/// `contact` of `ground_y`) in two consecutive frames. `None` when nothing touches the ground.
pub fn foot_sliding(frames: &[Vec<Vec3>], ground_y: f32, contact: f32, fps: f32) -> Option<f32> {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for w in frames.windows(2) {
        for (a, b) in w[0].iter().zip(&w[1]) {
            if a.y - ground_y < contact && b.y - ground_y < contact {
                let d = (*b - *a) * Vec3::new(1.0, 0.0, 1.0);
                sum += (d.length() * fps) as f64;
                n += 1;
            }
        }
    }
    (n > 0).then(|| (sum / n as f64) as f32)
}

/// Jitter: mean magnitude of the jerk (third difference × fps³) of tracked points, units/s³.
pub fn jitter(tracks: &[Vec<Vec3>], fps: f32) -> f32 {
    let (mut sum, mut n) = (0.0f64, 0usize);
    for w in tracks.windows(4) {
        for k in 0..w[0].len() {
            let j = w[3][k] - 3.0 * w[2][k] + 3.0 * w[1][k] - w[0][k];
            sum += (j.length() * fps.powi(3)) as f64;
            n += 1;
        }
    }
    if n == 0 { 0.0 } else { (sum / n as f64) as f32 }
}

/// Mean and the half-width of its 95 % interval (normal approximation over repeats; 0 for one value).
pub fn interval(values: &[f64]) -> (f64, f64) {
    let v: Vec<f64> = values.iter().copied().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return (f64::NAN, f64::NAN);
    }
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, 0.0);
    }
    let var = v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, 1.96 * (var / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(n: usize, d: usize, seed: u64, shift: f32) -> Vec<Vec<f32>> {
        let mut rng = Normal::new(seed);
        (0..n)
            .map(|_| (0..d).map(|_| rng.sample() + shift).collect())
            .collect()
    }

    #[test]
    fn fid_of_identical_sets_is_zero_and_of_shifted_sets_is_the_shift() {
        let a = cloud(400, 8, 1, 0.0);
        assert!(fid(&a, &a) < 1e-6, "{}", fid(&a, &a));
        // Same covariance, means 2 apart in each of 8 dimensions: FID = 8 · 2² = 32.
        let b: Vec<Vec<f32>> = a
            .iter()
            .map(|v| v.iter().map(|x| x + 2.0).collect())
            .collect();
        assert!((fid(&a, &b) - 32.0).abs() < 1e-4, "{}", fid(&a, &b));
        // Independent draws of one distribution are close but not equal.
        let c = cloud(400, 8, 2, 0.0);
        let f = fid(&a, &c);
        assert!(f > 0.0 && f < 0.5, "{f}");
    }

    #[test]
    fn fid_matches_the_closed_form_for_scaled_gaussians() {
        // N(0, I) vs N(0, 4I) in d dims: tr(I + 4I − 2·2I) = d.
        let a = cloud(20_000, 3, 3, 0.0);
        let b: Vec<Vec<f32>> = cloud(20_000, 3, 4, 0.0)
            .into_iter()
            .map(|v| v.into_iter().map(|x| 2.0 * x).collect())
            .collect();
        assert!((fid(&a, &b) - 3.0).abs() < 0.15, "{}", fid(&a, &b));
    }

    #[test]
    fn eigen_decomposition_reconstructs_the_matrix() {
        let d = 5;
        let x = cloud(50, d, 5, 0.0);
        let (_, c) = mean_cov(&x);
        let (vals, vecs) = sym_eigen(&c, d);
        for i in 0..d {
            for j in 0..d {
                let r: f64 = (0..d)
                    .map(|k| vals[k] * vecs[i * d + k] * vecs[j * d + k])
                    .sum();
                assert!((r - c[i * d + j]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn r_precision_is_one_for_matching_embeddings_and_chance_for_random() {
        let m = cloud(320, 16, 6, 0.0);
        let groups: Vec<usize> = (0..320).collect();
        assert_eq!(r_precision(&m, &m, &groups, 32, 1), [1.0, 1.0, 1.0]);
        let t = cloud(320, 16, 7, 0.0);
        let r = r_precision(&m, &t, &groups, 32, 1);
        // Chance: k / 32.
        assert!(r[2] < 0.25, "{r:?}");
        assert!(r[0] <= r[1] && r[1] <= r[2]);
        assert!(mm_dist(&m, &m) < 1e-6);
    }

    #[test]
    fn diversity_and_mmodality_of_known_sets() {
        let same = vec![vec![1.0, 0.0]; 10];
        assert_eq!(diversity(&same, 300, 1), 0.0);
        let two = vec![vec![0.0, 0.0], vec![3.0, 4.0]];
        assert!((diversity(&two, 300, 1) - 5.0).abs() < 1e-6);
        assert!((mmodality(&[two, same], 10, 1) - 2.5).abs() < 1e-6);
    }

    #[test]
    fn sliding_feet_and_jerky_points_are_measured() {
        // A foot on the ground sliding 0.1 per frame at 20 fps: 2 units/s; a raised point is ignored.
        let frames: Vec<Vec<Vec3>> = (0..5)
            .map(|i| {
                vec![
                    Vec3::new(0.1 * i as f32, 0.0, 0.0),
                    Vec3::new(0.0, 1.0, 0.3 * i as f32),
                ]
            })
            .collect();
        let s = foot_sliding(&frames, 0.0, 0.01, 20.0).unwrap_or(f32::NAN);
        assert!((s - 2.0).abs() < 1e-4, "{s}");
        // Constant velocity: no jerk. One spike: jerk appears.
        assert!(jitter(&frames, 20.0) < 1e-3);
        let mut spiky = frames.clone();
        spiky[2][1].y += 0.01;
        assert!(jitter(&spiky, 20.0) > 1.0);
        let (m, h) = interval(&[1.0, 2.0, 3.0]);
        assert!((m - 2.0).abs() < 1e-12 && (h - 1.96 / 3f64.sqrt()).abs() < 1e-9);
    }
}
