//! Temporal smoothing of a handle motion: a Gaussian filter over frames, per feature, with the ends
//! clamped. The under-trained denoiser leaves frame-to-frame noise (jitter tens of times the real
//! motions'); a filter of about one frame removes it without touching the movement itself. 6D rotations
//! are filtered as vectors: Gram–Schmidt on decoding makes any result a rotation again.

use super::HandleMotion;

/// The filter the app and `tapmo animate` apply unless told otherwise (σ in frames at 20 fps).
pub const DEFAULT_SIGMA: f32 = 1.0;

/// `motion` filtered with σ = `sigma` frames; features where `keep[f * stride + c]` is true (locked
/// parts) keep their values exactly. σ ≤ 0 returns the motion unchanged.
pub fn smooth(motion: &HandleMotion, sigma: f32, keep: Option<&[bool]>) -> HandleMotion {
    let n = motion.frame_count();
    if sigma <= 0.0 || n < 2 {
        return motion.clone();
    }
    let s = HandleMotion::stride(motion.handle_count);
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f32> = (-radius..=radius)
        .map(|i| (-(i * i) as f32 / (2.0 * sigma * sigma)).exp())
        .collect();
    let mut out = motion.clone();
    for f in 0..n {
        for c in 0..s {
            if keep.is_some_and(|k| k.get(f * s + c).copied().unwrap_or(false)) {
                continue;
            }
            let (mut sum, mut wsum) = (0.0f32, 0.0f32);
            for (j, w) in kernel.iter().enumerate() {
                let g = (f as isize + j as isize - radius).clamp(0, n as isize - 1) as usize;
                sum += w * motion.data[g * s + c];
                wsum += w;
            }
            out.data[f * s + c] = sum / wsum;
        }
    }
    out
}

/// A Gaussian filter over a sequence of frames' values (σ in frames, ends clamped); σ ≤ 0 keeps them.
pub fn gaussian<T>(values: &[T], sigma: f32) -> Vec<T>
where
    T: Copy + Default + std::ops::Add<Output = T> + std::ops::Mul<f32, Output = T>,
    T: std::ops::Div<f32, Output = T>,
{
    let n = values.len();
    if sigma <= 0.0 || n < 2 {
        return values.to_vec();
    }
    let radius = (3.0 * sigma).ceil() as isize;
    (0..n as isize)
        .map(|f| {
            let (mut sum, mut total) = (T::default(), 0.0f32);
            for j in -radius..=radius {
                let w = (-(j * j) as f32 / (2.0 * sigma * sigma)).exp();
                sum = sum + values[(f + j).clamp(0, n as isize - 1) as usize] * w;
                total += w;
            }
            sum / total
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::HandleFrame;
    use glam::Vec3;

    #[test]
    fn smoothing_keeps_lines_and_locked_features_and_damps_noise() {
        let mut m = HandleMotion::new(2, 20.0);
        for f in 0..30 {
            let mut fr = HandleFrame::rest(2);
            // A straight line (kept by a symmetric filter) plus alternating noise on handle 1.
            fr.root_translation = Vec3::new(0.0, 0.0, 0.05 * f as f32);
            fr.local_translation[1] = Vec3::new(if f % 2 == 0 { 0.01 } else { -0.01 }, 0.0, 0.0);
            m.push_frame(&fr);
        }
        let s = smooth(&m, 1.0, None);
        for f in 5..25 {
            let (a, b) = (m.frame(f), s.frame(f));
            assert!((a.root_translation - b.root_translation).length() < 1e-5);
            assert!(
                b.local_translation[1].x.abs() < 0.002,
                "{}",
                b.local_translation[1].x
            );
        }
        let keep: Vec<bool> = (0..m.data.len()).map(|i| i % 2 == 0).collect();
        let locked = smooth(&m, 1.0, Some(&keep));
        for (i, k) in keep.iter().enumerate() {
            if *k {
                assert_eq!(locked.data[i], m.data[i]);
            }
        }
        assert_eq!(smooth(&m, 0.0, None), m);
    }
}
