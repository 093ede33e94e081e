//! Feet that stay where they land (foot-skate cleanup). The denoiser moves the body along its path
//! faster or slower than its legs step, so planted feet glide over the ground (foot sliding 1.35
//! heights/s against the real motions' 0.18, `docs/EVAL.md`). [`Feet::plant`] corrects only the root's
//! global translation, frame by frame: horizontally so that a foot on the ground stays put, vertically
//! so that it neither floats above the ground nor sinks into it. The whole body moves rigidly, so the
//! cleanup cannot tear, bend or detach anything; the body goes as far as its feet carry it.
//!
//! The feet are found on the rest mesh, whatever the character: the vertices of its soles (the lowest
//! ones), grouped by the handle that carries them. A body with fewer than two such feet (a fish on its
//! belly, a snake) is left alone.

use glam::Vec3;

use super::handle_motion::{HandleMotion, HandleRig};

/// Rest vertices this close to the lowest point (share of the height) are soles.
const SOLE: f32 = 0.02;
/// A foot must hold at least this share of the sole vertices to count (a stray low vertex is not a
/// foot).
const MIN_FOOT_SHARE: f32 = 0.05;

/// When a foot is on the ground, and how firmly the corrected path follows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantOptions {
    /// A foot whose lowest sole vertex is this close to the ground (share of the height) touches it…
    pub contact_height: f32,
    /// …unless it moves faster than this along the ground (heights per second): it is stepping, or
    /// the motion makes it shuffle, and the path is left to it. 0.5 by measurement (`docs/EVAL.md`,
    /// session 30): at 1.0 the training bodies' walks cover the real clips' distance, but shuffling
    /// walks of unseen characters fall short of 1 m in 4 s (walk checks 18 | 17 → 15 | 11 of 18);
    /// at 0.5 they keep it (17 | 14) and Table 2's foot sliding still falls 1.35 → 0.79 h/s.
    pub contact_speed: f32,
    /// Weight of the change of the correction from frame to frame against keeping planted feet in
    /// place: higher is smoother and lets them slide a little.
    pub smoothness: f32,
    /// Rounds of finding the planted feet and correcting the path: a foot that glided with the body
    /// is found planted once the body stops gliding over it.
    pub rounds: usize,
    /// σ (frames) of a temporal filter on the root's path before the feet are found: the denoiser
    /// makes its motion in patches of 4 frames, and the path jumps inside them (the Casual's walk:
    /// 8 heights/s for a frame); 0 leaves it as it is.
    pub path_smoothing: f32,
}

impl Default for PlantOptions {
    fn default() -> Self {
        Self {
            contact_height: 0.03,
            contact_speed: 0.5,
            smoothness: 0.5,
            rounds: 3,
            path_smoothing: 1.5,
        }
    }
}

/// How `tapmo tearing` finds the planted soles it measures ([`Feet::footing`]), whatever
/// [`PlantOptions`] a motion was planted with.
pub const MEASURED: PlantOptions = PlantOptions {
    contact_height: 0.03,
    contact_speed: 1.0,
    smoothness: 0.5,
    rounds: 1,
    path_smoothing: 0.0,
};

/// The soles of a character's feet, found on its rest mesh.
#[derive(Clone, Debug)]
pub struct Feet {
    /// Each foot's sole vertices (rest indices), one foot per carrying handle.
    soles: Vec<Vec<u32>>,
    /// The rest mesh's lowest height: the ground.
    ground: f32,
    height: f32,
}

impl Feet {
    /// The feet of `rest` under `rig`'s skin; `None` where fewer than two feet stand on the ground.
    pub fn new(rest: &[Vec3], rig: &HandleRig) -> Option<Self> {
        let k = rig.handle_count();
        if k == 0 || rig.weights.len() != rest.len() * k {
            return None;
        }
        let bounds = crate::math::Aabb::from_points(rest)?;
        let (low, height) = (bounds.min.y, bounds.size().y);
        if !(height > 0.0 && height.is_finite()) {
            return None;
        }
        let mut by_handle: Vec<Vec<u32>> = vec![Vec::new(); k];
        for (v, p) in rest.iter().enumerate() {
            if p.y - low <= SOLE * height {
                by_handle[rig.dominant(v)].push(v as u32);
            }
        }
        let total: usize = by_handle.iter().map(Vec::len).sum();
        let soles: Vec<Vec<u32>> = by_handle
            .into_iter()
            .filter(|s| s.len() >= 3 && s.len() as f32 >= MIN_FOOT_SHARE * total as f32)
            .collect();
        (soles.len() >= 2).then_some(Self {
            soles,
            ground: low,
            height,
        })
    }

    pub fn count(&self) -> usize {
        self.soles.len()
    }

    /// Each foot's sole vertices (rest indices).
    pub fn soles(&self) -> &[Vec<u32>] {
        &self.soles
    }

    /// The ground (the rest mesh's lowest height) and the rest mesh's height.
    pub fn ground_and_height(&self) -> (f32, f32) {
        (self.ground, self.height)
    }

    /// Each foot's sole in every frame: its centre and its lowest height.
    fn tracks(
        &self,
        rest: &[Vec3],
        rig: &HandleRig,
        motion: &HandleMotion,
    ) -> Vec<Vec<(Vec3, f32)>> {
        (0..motion.frame_count())
            .map(|f| {
                let world = motion.frame(f).world_rigids(&rig.handles);
                self.soles
                    .iter()
                    .map(|sole| {
                        let (mut sum, mut lowest) = (Vec3::ZERO, f32::INFINITY);
                        for &v in sole {
                            let v = v as usize;
                            let q = super::drive::blend_vertex(rig.row(v), &world, rest[v]);
                            sum += q;
                            lowest = lowest.min(q.y);
                        }
                        (sum / sole.len() as f32, lowest)
                    })
                    .collect()
            })
            .collect()
    }

    /// Which feet are on the ground in each frame (`[frame][foot]`).
    fn contacts_of(
        &self,
        tracks: &[Vec<(Vec3, f32)>],
        fps: f32,
        options: &PlantOptions,
    ) -> Vec<Vec<bool>> {
        let n = tracks.len();
        let flat = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
        (0..n)
            .map(|f| {
                let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
                (0..self.soles.len())
                    .map(|i| {
                        let low =
                            tracks[f][i].1 - self.ground <= options.contact_height * self.height;
                        let speed = if b > a {
                            flat(tracks[b][i].0 - tracks[a][i].0).length() * fps / (b - a) as f32
                        } else {
                            0.0
                        };
                        low && speed <= options.contact_speed * self.height
                    })
                    .collect()
            })
            .collect()
    }

    /// `motion` with its root's global translation corrected so that planted feet stay where they
    /// land and touch the ground. Frame 0 keeps its place; where no foot is planted the body keeps the
    /// speed the motion gave it (a jump's flight, a run's float), and its height follows smoothly
    /// from the frames around.
    pub fn plant(
        &self,
        rest: &[Vec3],
        rig: &HandleRig,
        motion: &HandleMotion,
        options: &PlantOptions,
    ) -> HandleMotion {
        let mut out = smooth_path(motion, options.path_smoothing);
        for _ in 0..options.rounds.max(1) {
            out = self.plant_once(rest, rig, &out, options);
        }
        out
    }

    fn plant_once(
        &self,
        rest: &[Vec3],
        rig: &HandleRig,
        motion: &HandleMotion,
        options: &PlantOptions,
    ) -> HandleMotion {
        let n = motion.frame_count();
        if n < 2 {
            return motion.clone();
        }
        let tracks = self.tracks(rest, rig, motion);
        let contacts = self.contacts_of(&tracks, motion.fps, options);
        // Horizontal: the change of the correction from frame f to f + 1 cancels the mean slide of
        // the feet planted in both, and is zero elsewhere (lightly held, so the path stays smooth).
        let (mut weight, mut target_x, mut target_z) = (Vec::new(), Vec::new(), Vec::new());
        for f in 0..n - 1 {
            let (mut slide, mut count) = (Vec3::ZERO, 0);
            for i in 0..self.soles.len() {
                if contacts[f][i] && contacts[f + 1][i] {
                    slide += tracks[f + 1][i].0 - tracks[f][i].0;
                    count += 1;
                }
            }
            if count > 0 {
                slide /= count as f32;
                weight.push(1.0);
                target_x.push(-slide.x);
                target_z.push(-slide.z);
            } else {
                weight.push(0.05);
                target_x.push(0.0);
                target_z.push(0.0);
            }
        }
        let dx = smooth_fit(&weight, &target_x, options.smoothness);
        let dz = smooth_fit(&weight, &target_z, options.smoothness);
        // Vertical: a planted foot's lowest point on the ground, and no foot below it; in between, the
        // offset eases from one such frame to the next.
        let (mut up_weight, mut up_target) = (Vec::new(), Vec::new());
        for f in 0..n {
            let planted = (0..self.soles.len())
                .filter(|&i| contacts[f][i])
                .map(|i| tracks[f][i].1)
                .reduce(f32::min);
            let lowest = (tracks[f].iter().map(|t| t.1)).fold(f32::INFINITY, f32::min);
            let lowest = if lowest < self.ground {
                Some(lowest)
            } else {
                planted
            };
            match lowest {
                Some(y) => {
                    up_weight.push(1.0);
                    up_target.push(self.ground - y);
                }
                None => {
                    up_weight.push(1e-4);
                    up_target.push(0.0);
                }
            }
        }
        let dy = smooth_fit(&up_weight, &up_target, options.smoothness);
        let k = motion.handle_count;
        let s = HandleMotion::stride(k);
        let mut out = motion.clone();
        let (mut x, mut z) = (0.0f32, 0.0f32);
        for f in 0..n {
            if f > 0 {
                x += dx[f - 1];
                z += dz[f - 1];
            }
            let row = &mut out.data[f * s + 9 * k..f * s + 9 * k + 3];
            row[0] += x;
            row[1] += dy[f];
            row[2] += z;
        }
        out
    }

    /// How the soles planted by `options` keep to the ground: what [`Feet::plant`] corrects.
    /// `None` when no foot is planted in two frames running.
    pub fn footing(
        &self,
        rest: &[Vec3],
        rig: &HandleRig,
        motion: &HandleMotion,
        options: &PlantOptions,
    ) -> Option<Footing> {
        let tracks = self.tracks(rest, rig, motion);
        let contacts = self.contacts_of(&tracks, motion.fps, options);
        let (mut slide, mut gap, mut count) = (0.0f32, 0.0f32, 0usize);
        for f in 0..tracks.len().saturating_sub(1) {
            for i in 0..self.soles.len() {
                if contacts[f][i] && contacts[f + 1][i] {
                    let d = tracks[f + 1][i].0 - tracks[f][i].0;
                    slide += Vec3::new(d.x, 0.0, d.z).length() * motion.fps / self.height;
                    gap += (tracks[f][i].1 - self.ground).abs() / self.height;
                    count += 1;
                }
            }
        }
        (count > 0).then(|| Footing {
            sliding: slide / count as f32,
            off_ground: gap / count as f32,
        })
    }

    /// How the feet take turns while they carry the body ([`Gait`]); `None` where they move along
    /// the ground in fewer than a quarter-second's frames (a body standing, or one foot).
    pub fn gait(&self, rest: &[Vec3], rig: &HandleRig, motion: &HandleMotion) -> Option<Gait> {
        let tracks = self.tracks(rest, rig, motion);
        let n = tracks.len();
        if n < 3 {
            return None;
        }
        let feet = self.soles.len();
        let flat = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
        let (mut slowest, mut mean, mut moving) = (0.0f32, 0.0f32, 0usize);
        let mut heights: Vec<Vec<f32>> = vec![Vec::new(); feet];
        for f in 0..n {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
            let speeds: Vec<f32> = (0..feet)
                .map(|i| {
                    flat(tracks[b][i].0 - tracks[a][i].0).length() * motion.fps
                        / ((b - a) as f32 * self.height)
                })
                .collect();
            let m = speeds.iter().sum::<f32>() / feet as f32;
            if m > GAIT_MOVING {
                slowest += speeds.iter().copied().fold(f32::INFINITY, f32::min);
                mean += m;
                moving += 1;
                for (i, h) in heights.iter_mut().enumerate() {
                    h.push(tracks[f][i].1);
                }
            }
        }
        if (moving as f32) < motion.fps / 4.0 {
            return None;
        }
        // Each foot's lift over its own lowest, so that a body floating or sunk as a whole lifts 0.
        let lift = heights
            .iter_mut()
            .map(|h| {
                h.sort_by(f32::total_cmp);
                let low = h[h.len() / 10];
                let high = h[(h.len() * 9 / 10).min(h.len() - 1)];
                (high - low) / self.height
            })
            .sum::<f32>()
            / feet as f32;
        Some(Gait {
            stepping: 1.0 - slowest / mean,
            lift,
        })
    }
}

/// Feet faster than this along the ground, mean over the feet (heights/s), carry the body: a slow
/// walk's feet average about 0.5.
const GAIT_MOVING: f32 = 0.2;

/// [`Feet::gait`], over the frames where the feet move.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gait {
    /// 1 − Σ the slowest foot's speed / Σ the feet's mean speed: near 1 when one foot stands while
    /// another swings (a real walk), near 0 when the feet shuffle forward together.
    pub stepping: f32,
    /// How high the feet swing: each foot's lowest point, 90th less 10th percentile over those
    /// frames, share of the height (mean over feet).
    pub lift: f32,
}

/// [`Feet::footing`]: means over the planted soles' frames.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footing {
    /// Speed along the ground, heights per second.
    pub sliding: f32,
    /// How far the lowest sole vertex is above or below the ground, share of the height.
    pub off_ground: f32,
}

/// `motion` with the steps of its root's path filtered (Gaussian, σ = `sigma` frames, ends clamped)
/// and summed again from frame 0: a steady walk keeps its path exactly, where filtering the positions
/// would slow it down at both ends.
pub(crate) fn smooth_path(motion: &HandleMotion, sigma: f32) -> HandleMotion {
    let n = motion.frame_count();
    if sigma <= 0.0 || n < 3 {
        return motion.clone();
    }
    let steps: Vec<Vec3> = (0..n - 1)
        .map(|f| motion.root_translation(f + 1) - motion.root_translation(f))
        .collect();
    let mut out = motion.clone();
    let mut p = motion.root_translation(0);
    for (f, step) in super::smooth::gaussian(&steps, sigma)
        .into_iter()
        .enumerate()
    {
        p += step;
        out.set_root_translation(f + 1, p);
    }
    out
}

/// The `x` minimising `Σ w_i (x_i − t_i)² + λ Σ (x_i − x_{i−1})²`: a tridiagonal system, solved by
/// the Thomas algorithm (diagonally dominant for `w > 0`, so stable).
fn smooth_fit(weight: &[f32], target: &[f32], lambda: f32) -> Vec<f32> {
    let n = weight.len();
    if n == 0 {
        return Vec::new();
    }
    let l = lambda.max(0.0) as f64;
    let diag: Vec<f64> = (0..n)
        .map(|i| {
            let neighbours = (i > 0) as u8 as f64 + (i + 1 < n) as u8 as f64;
            weight[i] as f64 + l * neighbours
        })
        .collect();
    let rhs: Vec<f64> = (0..n).map(|i| (weight[i] * target[i]) as f64).collect();
    // Forward sweep with the off-diagonals −λ.
    let mut c = vec![0.0f64; n];
    let mut d = vec![0.0f64; n];
    c[0] = -l / diag[0];
    d[0] = rhs[0] / diag[0];
    for i in 1..n {
        let m = diag[i] + l * c[i - 1];
        c[i] = -l / m;
        d[i] = (rhs[i] + l * d[i - 1]) / m;
    }
    let mut x = vec![0.0f64; n];
    x[n - 1] = d[n - 1];
    for i in (0..n - 1).rev() {
        x[i] = d[i] - c[i] * x[i + 1];
    }
    x.into_iter().map(|v| v as f32).collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A body (handle 0) standing on two feet (handles 1 and 2), each a square of four sole vertices,
    /// with a head vertex to give it height 1.
    pub(crate) fn biped() -> (Vec<Vec3>, HandleRig) {
        let mut rest = Vec::new();
        let mut weights = Vec::new();
        for (foot, x) in [(1usize, -0.2f32), (2, 0.2)] {
            for (dx, dz) in [(0.0, 0.0), (0.05, 0.0), (0.0, 0.1), (0.05, 0.1)] {
                rest.push(Vec3::new(x + dx, 0.0, dz));
                let mut row = [0.0; 3];
                row[foot] = 1.0;
                weights.extend(row);
            }
        }
        rest.push(Vec3::new(0.0, 1.0, 0.0));
        weights.extend([1.0, 0.0, 0.0]);
        let rig = HandleRig::skinned(
            vec!["root".into(), "foot.L".into(), "foot.R".into()],
            vec![
                Vec3::new(0.0, 0.5, 0.0),
                Vec3::new(-0.2, 0.05, 0.0),
                Vec3::new(0.2, 0.05, 0.0),
            ],
            weights,
        );
        (rest, rig)
    }

    /// The rest pose moved by `root(f)` and with foot `i` lifted by `lift(f, i)`.
    fn motion(
        frames: usize,
        root: impl Fn(usize) -> Vec3,
        lift: impl Fn(usize, usize) -> Vec3,
    ) -> HandleMotion {
        let mut m = HandleMotion::new(3, 20.0);
        for f in 0..frames {
            let mut frame = super::super::HandleFrame::rest(3);
            frame.root_translation = root(f);
            frame.local_translation[1] = lift(f, 0);
            frame.local_translation[2] = lift(f, 1);
            m.push_frame(&frame);
        }
        m
    }

    #[test]
    fn feet_are_the_soles_grouped_by_handle_and_a_single_belly_is_not() {
        let (rest, rig) = biped();
        assert_eq!(Feet::new(&rest, &rig).map(|f| f.count()), Some(2));
        // One handle carrying every sole (a fish on its belly): no feet.
        let mut belly = rig.clone();
        for v in 0..8 {
            belly.weights[v * 3..v * 3 + 3].copy_from_slice(&[0.0, 1.0, 0.0]);
        }
        assert!(Feet::new(&rest, &belly).is_none());
    }

    #[test]
    fn a_body_gliding_on_planted_feet_stops_and_a_floating_one_lands() {
        let (rest, rig) = biped();
        let feet = Feet::new(&rest, &rig).expect("two feet");
        let options = PlantOptions::default();
        // Gliding forward at 0.3 heights/s, 1 % of the height above the ground, feet never lifting.
        let glide = motion(
            40,
            |f| Vec3::new(0.0, 0.01, 0.015 * f as f32),
            |_, _| Vec3::ZERO,
        );
        let before = feet
            .footing(&rest, &rig, &glide, &options)
            .expect("planted");
        assert!((before.sliding - 0.3).abs() < 1e-3, "slides at {before:?}");
        assert!(
            (before.off_ground - 0.01).abs() < 1e-3,
            "floats at {before:?}"
        );
        let planted = feet.plant(&rest, &rig, &glide, &options);
        let after = feet
            .footing(&rest, &rig, &planted, &options)
            .expect("planted");
        assert!(
            after.sliding < 0.02 && after.off_ground < 1e-3,
            "still {after:?}"
        );
        for f in 0..planted.frame_count() {
            let y = planted.frame(f).root_translation.y;
            assert!(y.abs() < 1e-3, "frame {f} floats at {y}");
        }
    }

    #[test]
    fn a_stepping_walk_keeps_its_progress_and_feet_in_the_air_are_not_touched() {
        let (rest, rig) = biped();
        let feet = Feet::new(&rest, &rig).expect("two feet");
        let options = PlantOptions::default();
        // Feet raised 10 % of the height all along: nothing is planted, nothing moves.
        let flying = motion(
            30,
            |f| Vec3::new(0.0, 0.1, 0.03 * f as f32),
            |_, _| Vec3::ZERO,
        );
        let same = feet.plant(&rest, &rig, &flying, &options);
        for (a, b) in same.data.iter().zip(&flying.data) {
            assert!((a - b).abs() < 1e-4);
        }
        // A true walk: the body moves 0.02 a frame while the stance foot stays put in the world (its
        // local translation cancels the body's) and the other swings forward, lifted, at twice the
        // body's speed; stance swaps every 10 frames. Nothing slides, so the path is kept.
        let step = 10usize;
        let root = |f: usize| Vec3::new(0.0, 0.0, 0.02 * f as f32);
        let local = |f: usize, i: usize| {
            let phase = f / step;
            let t = (f % step) as f32;
            let start = 0.02 * (phase * step) as f32;
            // Where the foot is in the world: planted at the phase's start for the stance foot,
            // moving from there to two steps ahead for the swing one.
            let stance = (phase + i).is_multiple_of(2);
            let world_z = if stance {
                start
            } else {
                start + 0.04 * t - 0.02 * step as f32
            };
            let lift = if stance {
                0.0
            } else {
                0.15 * (std::f32::consts::PI * t / step as f32).sin()
            };
            Vec3::new(0.0, lift, world_z - root(f).z)
        };
        let walk = motion(40, root, local);
        let planted = feet.plant(&rest, &rig, &walk, &options);
        let end = planted.frame(39).root_translation.z;
        assert!(
            (end - root(39).z).abs() < 0.02,
            "walked {end}, meant {}",
            root(39).z
        );
    }

    #[test]
    fn feet_that_take_turns_step_and_feet_that_shuffle_together_do_not() {
        let (rest, rig) = biped();
        let feet = Feet::new(&rest, &rig).expect("two feet");
        // Each foot in turn stands while the other swings forward at twice the body's speed, lifted
        // by up to 0.1.
        let step = 10usize;
        let local = |f: usize, i: usize| {
            let g = f + i * step;
            let (cycle, r) = ((g / (2 * step)) as f32, g % (2 * step));
            let (z, lift) = match r.checked_sub(step) {
                None => (0.4 * cycle, 0.0),
                Some(t) => {
                    let t = t as f32 / step as f32;
                    (0.4 * (cycle + t), 0.1 * (std::f32::consts::PI * t).sin())
                }
            };
            Vec3::new(0.0, lift, z - 0.2 * i as f32 - 0.02 * f as f32)
        };
        let walk = motion(60, |f| Vec3::new(0.0, 0.0, 0.02 * f as f32), local);
        let gait = feet.gait(&rest, &rig, &walk).expect("moving");
        assert!(gait.stepping > 0.8, "{gait:?}");
        assert!((gait.lift - 0.1).abs() < 0.03, "{gait:?}");
        // The same progress with both feet carried along by the body: no steps, no lift.
        let shuffle = motion(
            60,
            |f| Vec3::new(0.0, 0.0, 0.02 * f as f32),
            |_, _| Vec3::ZERO,
        );
        let gait = feet.gait(&rest, &rig, &shuffle).expect("moving");
        assert!(gait.stepping < 0.05 && gait.lift < 1e-3, "{gait:?}");
        // Standing still: no gait to measure.
        let stand = motion(60, |_| Vec3::ZERO, |_, _| Vec3::ZERO);
        assert!(feet.gait(&rest, &rig, &stand).is_none());
    }

    #[test]
    fn the_smooth_fit_follows_its_targets_where_weighted_and_eases_between() {
        let x = smooth_fit(&[1.0, 1e-6, 1.0], &[0.0, 5.0, 2.0], 0.5);
        assert!(x[0] < x[1] && x[1] < x[2], "{x:?}");
        let exact = smooth_fit(&[1.0, 1.0], &[3.0, -1.0], 0.0);
        assert!((exact[0] - 3.0).abs() < 1e-6 && (exact[1] + 1.0).abs() < 1e-6);
    }
}
