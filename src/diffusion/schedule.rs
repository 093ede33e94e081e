//! The noise schedule (cosine, Nichol & Dhariwal 2021) and the per-step updates of the DDIM and DDPM
//! samplers for a model that predicts x̂₀. Plain `f32` slices: the update is cheap next to the network.

/// Diffusion steps in training.
pub const TRAIN_STEPS: usize = 1000;

#[derive(Clone, Debug)]
pub struct Schedule {
    /// ᾱ_t for t = 0 … T−1.
    pub alpha_bar: Vec<f64>,
}

impl Schedule {
    pub fn cosine(steps: usize) -> Self {
        let s = 0.008f64;
        let f = |t: f64| {
            (((t / steps as f64) + s) / (1.0 + s) * std::f64::consts::FRAC_PI_2)
                .cos()
                .powi(2)
        };
        let f0 = f(0.0);
        let mut alpha_bar = Vec::with_capacity(steps);
        let mut prev = 1.0f64;
        for t in 0..steps {
            // β_t clipped at 0.999 as in the reference implementation.
            let beta = (1.0 - f(t as f64 + 1.0) / f0 / (f(t as f64) / f0)).min(0.999);
            prev *= 1.0 - beta;
            alpha_bar.push(prev);
        }
        Self { alpha_bar }
    }

    pub fn steps(&self) -> usize {
        self.alpha_bar.len()
    }

    /// `x_t = √ᾱ_t x₀ + √(1 − ᾱ_t) ε`, in place into `out`.
    pub fn add_noise(&self, t: usize, x0: &[f32], noise: &[f32], out: &mut [f32]) {
        let a = self.alpha_bar[t];
        let (ca, cn) = (a.sqrt() as f32, (1.0 - a).sqrt() as f32);
        for ((o, x), e) in out.iter_mut().zip(x0).zip(noise) {
            *o = ca * x + cn * e;
        }
    }

    /// `count` evenly spaced steps from T−1 down to 0, for DDIM/DDPM with fewer steps.
    pub fn timesteps(&self, count: usize) -> Vec<usize> {
        let n = count.clamp(1, self.steps());
        let last = self.steps() - 1;
        if n == 1 {
            return vec![last];
        }
        (0..n)
            .map(|i| (last as f64 * (1.0 - i as f64 / (n - 1) as f64)).round() as usize)
            .collect()
    }

    /// One DDIM (η = 0) step from `t` to `t_prev` (`None` = the end) given the prediction x̂₀.
    pub fn ddim_step(&self, t: usize, t_prev: Option<usize>, x_t: &mut [f32], x0: &[f32]) {
        let Some(tp) = t_prev else {
            x_t.copy_from_slice(x0);
            return;
        };
        let (a, ap) = (self.alpha_bar[t], self.alpha_bar[tp]);
        let (sa, sn) = (a.sqrt(), (1.0 - a).sqrt().max(1e-8));
        let (sap, snp) = (ap.sqrt(), (1.0 - ap).sqrt());
        for (x, &p) in x_t.iter_mut().zip(x0) {
            let eps = (*x as f64 - sa * p as f64) / sn;
            *x = (sap * p as f64 + snp * eps) as f32;
        }
    }

    /// One ancestral DDPM step from `t` to `t_prev` with the posterior's fixed small variance; `noise` is
    /// fresh standard normal noise.
    pub fn ddpm_step(
        &self,
        t: usize,
        t_prev: Option<usize>,
        x_t: &mut [f32],
        x0: &[f32],
        noise: &[f32],
    ) {
        let Some(tp) = t_prev else {
            x_t.copy_from_slice(x0);
            return;
        };
        let (a, ap) = (self.alpha_bar[t], self.alpha_bar[tp]);
        // With skipped steps the "β" of this jump is 1 − ᾱ_t / ᾱ_prev.
        let alpha = a / ap;
        let beta = 1.0 - alpha;
        let c0 = ap.sqrt() * beta / (1.0 - a);
        let ct = alpha.sqrt() * (1.0 - ap) / (1.0 - a);
        let sigma = ((1.0 - ap) / (1.0 - a) * beta).max(0.0).sqrt();
        for ((x, &p), &e) in x_t.iter_mut().zip(x0).zip(noise) {
            *x = (c0 * p as f64 + ct * *x as f64 + sigma * e as f64) as f32;
        }
    }
}

/// A seeded source of standard normal numbers (SplitMix64 + Box–Muller): the same seed gives the same
/// motion on every machine.
#[derive(Clone, Debug)]
pub struct Normal {
    state: u64,
    spare: Option<f32>,
}

impl Normal {
    pub fn new(seed: u64) -> Self {
        Self {
            state: seed ^ 0x9E37_79B9_7F4A_7C15,
            spare: None,
        }
    }

    pub fn uniform(&mut self) -> f64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A uniform index in `0..n` (`n` ≥ 1).
    pub fn index(&mut self, n: usize) -> usize {
        ((self.uniform() * n as f64) as usize).min(n.saturating_sub(1))
    }

    /// Shuffles in place (Fisher–Yates).
    pub fn shuffle<T>(&mut self, v: &mut [T]) {
        for i in (1..v.len()).rev() {
            v.swap(i, self.index(i + 1));
        }
    }

    pub fn sample(&mut self) -> f32 {
        if let Some(s) = self.spare.take() {
            return s;
        }
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let th = 2.0 * std::f64::consts::PI * u2;
        self.spare = Some((r * th.sin()) as f32);
        (r * th.cos()) as f32
    }

    pub fn fill(&mut self, out: &mut [f32]) {
        out.iter_mut().for_each(|x| *x = self.sample());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cosine_schedule_goes_from_clean_to_noise() {
        let s = Schedule::cosine(TRAIN_STEPS);
        assert!(s.alpha_bar[0] > 0.999);
        assert!(s.alpha_bar[TRAIN_STEPS - 1] < 1e-4);
        assert!(s.alpha_bar.windows(2).all(|w| w[1] < w[0]));
    }

    #[test]
    fn a_perfect_x0_prediction_lands_on_x0() {
        let s = Schedule::cosine(TRAIN_STEPS);
        let x0 = vec![0.5f32, -1.0, 2.0];
        let mut rng = Normal::new(3);
        let mut noise = vec![0.0; 3];
        rng.fill(&mut noise);
        let mut x = vec![0.0; 3];
        s.add_noise(999, &x0, &noise, &mut x);
        let ts = s.timesteps(20);
        assert_eq!((ts[0], *ts.last().unwrap_or(&1)), (999, 0));
        for (i, &t) in ts.iter().enumerate() {
            s.ddim_step(t, ts.get(i + 1).copied(), &mut x, &x0);
        }
        for (a, b) in x.iter().zip(&x0) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn normal_numbers_are_seeded_and_standard() {
        let mut a = Normal::new(7);
        let mut b = Normal::new(7);
        let xs: Vec<f32> = (0..20000).map(|_| a.sample()).collect();
        assert!(
            xs.iter()
                .take(10)
                .zip((0..10).map(|_| b.sample()))
                .all(|(x, y)| *x == y)
        );
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f32>() / xs.len() as f32;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
    }
}
