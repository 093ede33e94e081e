//! The rhythm of the steps and where each foot goes in it.

use glam::Vec3;

use super::smoothstep;

/// A swing lifts the ankle this many leg lengths at a walk and at a run (real walks' ankles rise 2–6 %
/// of the height, runs' 7–33 %: a run lifted like a walk reads as a walk)…
const LIFT: [f32; 2] = [0.08, 0.3];
/// …and at most this share of its stride: a short step stays low.
const LIFT_PER_STRIDE: f32 = 0.6;
/// A standing foot carries the body at most this many leg lengths: a straight leg reaches about as
/// far ahead of the hip and behind it.
const MOST_STANCE: f32 = 0.75;

/// The rhythm of the steps: the phase of the cycle in each frame, advancing as the body travels (one
/// cycle in `period` seconds, which shortens as the body goes faster, in leg lengths per second), and
/// the share of the cycle a foot stands.
pub(super) struct Gait {
    /// Cycles since frame 0, per frame.
    pub(super) phase: Vec<f32>,
    /// Share of each cycle a foot stands, per frame.
    pub(super) duty: Vec<f32>,
    /// How high a swing lifts the ankle, per frame (the motion's units).
    pub(super) lift: Vec<f32>,
    /// Seconds per cycle at the first and last frames, to reach footfalls before and after.
    pub(super) period: [f32; 2],
    pub(super) fps: f32,
}

/// Seconds per cycle: a person walking at 1.6 leg lengths per second takes a cycle (two steps) in 1.1 s,
/// one running at 4 in 0.7 s; and no faster than a stance that carries the body a leg's
/// [`MOST_STANCE`] allows.
fn period(leg_speed: f32) -> f32 {
    let reach = MOST_STANCE / (duty(leg_speed) * leg_speed.max(1e-3));
    (1.37 - 0.167 * leg_speed)
        .clamp(0.6, 1.3)
        .min(reach)
        .max(0.4)
}

/// A foot stands 60 % of a walk's cycle and 35 % of a run's.
fn duty(leg_speed: f32) -> f32 {
    0.6 - 0.25 * running(leg_speed)
}

/// How far a gait is from a walk (0, up to 2 leg lengths per second) to a run (1, from 3.5).
fn running(leg_speed: f32) -> f32 {
    smoothstep((leg_speed - 2.0) / 1.5)
}

impl Gait {
    pub(super) fn of(body: &[Vec3], travel: &[f32], leg: f32, fps: f32) -> Self {
        let speeds: Vec<f32> = body.iter().map(|v| v.length() / leg.max(1e-6)).collect();
        let mut phase = Vec::with_capacity(body.len());
        let mut at = 0.0f32;
        for (f, s) in speeds.iter().enumerate() {
            if f > 0 {
                at += travel[f] / (period(*s) * fps);
            }
            phase.push(at);
        }
        let n = speeds.len();
        Self {
            phase,
            duty: speeds.iter().map(|s| duty(*s)).collect(),
            lift: (speeds.iter())
                .map(|s| leg * (LIFT[0] + (LIFT[1] - LIFT[0]) * running(*s)))
                .collect(),
            period: [period(speeds[0]), period(speeds[n - 1])],
            fps,
        }
    }

    /// The time (frames, fractional; before 0 or past the end where the phase is reached outside the
    /// motion) at which the phase is `p`.
    pub(super) fn time_of(&self, p: f32) -> f32 {
        let n = self.phase.len();
        let (first, last) = (self.phase[0], self.phase[n - 1]);
        if p <= first {
            return -(first - p) * self.period[0] * self.fps;
        }
        if p >= last {
            return (n - 1) as f32 + (p - last) * self.period[1] * self.fps;
        }
        let f = self.phase.partition_point(|x| *x < p).clamp(1, n - 1);
        let (a, b) = (self.phase[f - 1], self.phase[f]);
        (f - 1) as f32 + if b > a { (p - a) / (b - a) } else { 0.0 }
    }

    /// The body's ground point and facing at time `t` (frames): between frames, interpolated; before
    /// the first and past the last, carried on at the speed it had there.
    pub(super) fn body_at(
        &self,
        t: f32,
        hips: &[Vec3],
        body: &[Vec3],
        heading: &[Vec3],
    ) -> (Vec3, Vec3) {
        let n = hips.len();
        let facing = |f: usize| heading[f];
        if t <= 0.0 {
            return (hips[0] + body[0] * (t / self.fps), facing(0));
        }
        if t >= (n - 1) as f32 {
            let extra = (t - (n - 1) as f32) / self.fps;
            return (hips[n - 1] + body[n - 1] * extra, facing(n - 1));
        }
        let f = t.floor() as usize;
        let x = t - f as f32;
        let g = (f + 1).min(n - 1);
        (
            hips[f].lerp(hips[g], x),
            facing(f).lerp(facing(g), x).normalize_or(Vec3::Z),
        )
    }

    /// Where a leg of phase `offset` puts its ankle in frame `f`: held at its footfall while it
    /// stands, from one footfall to the next along an arc while it swings, as high as its speed asks
    /// (lower on a short step); and how flat the foot is held (1 standing, easing to the motion's own
    /// turn in mid-swing).
    pub(super) fn target(
        &self,
        f: usize,
        offset: f32,
        footfall: &dyn Fn(f32) -> Vec3,
    ) -> (Vec3, f32) {
        let duty = self.duty[f];
        let p = self.phase[f] + offset;
        let cycle = p.floor();
        let within = p - cycle;
        // The stance of cycle c runs over [c, c + duty); its footfall is where the body is halfway.
        let fall = |c: f32| footfall(self.time_of(c + duty / 2.0 - offset));
        if within < duty {
            return (fall(cycle), 1.0);
        }
        let (from, to) = (fall(cycle), fall(cycle + 1.0));
        let phi = (within - duty) / (1.0 - duty);
        let stride = Vec3::new(to.x - from.x, 0.0, to.z - from.z).length();
        let lift = self.lift[f].min(LIFT_PER_STRIDE * stride);
        let arc = (std::f32::consts::PI * phi).sin();
        (
            from.lerp(to, smoothstep(phi)) + Vec3::Y * lift * arc,
            1.0 - arc,
        )
    }
}
