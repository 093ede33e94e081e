//! Steps: each foot stands while the body passes over it, then swings to where it lands next.
//!
//! The denoiser's walks shuffle: both feet glide forward with the body and lift half as high as real
//! feet (stepping 0.2–0.4 against real walks' 0.98, `docs/EVAL.md`, session 31), while the body surges
//! back and forth along its path (half a height within a second on the Casual's walk); the
//! planted-feet pass cannot help, as it moves the whole body and no foot is slow enough to plant. This
//! is the procedural foot placement of game locomotion (and the mocap clean-up's foot lock), with
//! two-bone IK. Where the body travels on the ground its path is held steady, and the steps follow
//! from how far it goes: a cycle in `gait::period` seconds (shorter as it goes faster, in leg lengths per
//! second), each foot standing `gait::duty` of it, the legs taking turns (two alternate, four trot, six
//! walk in tripods). A standing foot is held level where the body was halfway through its stance,
//! beside it as at rest, pointing where the body heads (its facing filtered: the hips twist with
//! each step); a swinging one goes from one footfall to the next along an arc as high as its speed
//! asks (a walk's ankle rises 4 % of the height, a run's 15 %), kept on its side of the hips; thigh
//! and shin turn so that the ankle gets there, the knee in the plane it bent in. Each part of the leg
//! is rebuilt from the pivot it shares with its parent (so the joints stay closed), and what hangs off
//! a part of the leg (a boot, a toe) moves with it — but a handle that carries no more than a trace of
//! any vertex keeps the motion's own transform. The network's legs are kept where the body stands,
//! turns on the spot or leaves the ground, its upper body everywhere.
//!
//! The legs are found on the rig, whatever the character: from each sole of [`Feet`] up the joints, a
//! foot, a shin and a thigh (or a shin that carries the sole, and a thigh) hanging one below the
//! other from a body.

mod gait;
mod legs;

pub use legs::Legs;

use glam::{Quat, Vec3};

use super::feet::{Feet, PlantOptions};
use super::handle_motion::{HandleFrame, HandleMotion, HandleRig};
use super::smooth::gaussian;
use crate::math::Rigid;
use gait::Gait;
use legs::Leg;

/// The body travels from this speed (heights per second; a slow walk's feet average about 0.5)…
const STAND: f32 = 0.2;
/// …and its feet step in full from this one.
const WALK: f32 = 0.45;
/// σ (frames at 20 fps) of the filter on speeds: the denoiser's patches of 4 frames jump.
const SPEED_SIGMA: f32 = 2.0;
/// σ (seconds) of the filter on the body's path where it travels.
const PATH_SIGMA: f32 = 0.4;
/// Hips this far above their median height (heights) are leaving the ground, and this far have left
/// it.
const AIRBORNE: [f32; 2] = [0.05, 0.12];
/// A foot the motion lifts this far above where it stands (heights) starts to keep the motion's own
/// path, and from this far keeps it whole.
const GESTURE: [f32; 2] = [0.1, 0.2];
/// A swinging foot keeps at least this share of its rest distance to the side of the hips: a
/// straight line from one footfall to the next crosses the other leg in a turn.
const KEEP_SIDE: f32 = 0.5;
/// The IK reaches to this share of the leg's length, never quite straight.
const REACH: f32 = 0.995;
/// Where the motion's own feet already take turns this well (`feet::Gait`'s stepping over
/// [`OWN_STEPS_WINDOW`] around a frame: real walks 0.98, real runs 0.7–0.9 as no foot stands in
/// their flight, the denoiser's shuffles 0.2–0.45) the steps start to give way to them, and from the
/// second figure they keep their own legs and path: a real walk's style (a limp, a march, a tiptoe)
/// is the motion's, not one gait's.
const OWN_STEPS: [f32; 2] = [0.5, 0.65];
/// σ (seconds) of the filter on where the body faces, as the feet are set down and held: the hips
/// twist with each step (±30° in real walks, more in the denoiser's), the feet point where the body
/// heads.
const HEADING_SIGMA: f32 = 0.4;
/// Seconds around each frame over which the motion's own stepping is measured: a walk's cycle.
const OWN_STEPS_WINDOW: f32 = 1.2;

impl Legs {
    /// `motion` with its feet stepping where the body travels; the legs of handles in `fixed` (kept
    /// by a locked regeneration) are left as they are.
    pub fn step(&self, motion: &HandleMotion, fixed: &[bool]) -> HandleMotion {
        let n = motion.frame_count();
        if n < 3 || motion.handle_count != self.handles.len() {
            return motion.clone();
        }
        let is_fixed = |h: usize| fixed.get(h).copied() == Some(true);
        let free: Vec<bool> = (self.legs.iter())
            .map(|l| !l.handles().iter().any(|&h| is_fixed(h)))
            .collect();
        if !free.contains(&true) {
            return motion.clone();
        }
        let fps = motion.fps;
        let sigma = SPEED_SIGMA * fps / 20.0;
        // The body's path, as steadily as it walks: the denoiser's surges back and forth (half a
        // height within a second on the Casual's walk) held to a smooth path where it travels.
        let steady = super::feet::smooth_path(motion, PATH_SIGMA * fps);
        let steadied: Vec<f32> = gaussian(&velocities(&root_path(&steady), fps), sigma)
            .iter()
            .map(|v| smoothstep((v.length() / self.height - STAND) / (WALK - STAND)))
            .collect();
        let mut steadied = gaussian(&steadied, sigma);
        let still = |t: &[f32]| t.iter().all(|t| *t < 1e-3);
        // A body that never travels (most previews of a standing prompt) needs no look at its feet.
        if still(&steadied) {
            return motion.clone();
        }
        for (t, own) in steadied.iter_mut().zip(self.own_steps(motion)) {
            *t *= 1.0 - own;
        }
        if still(&steadied) {
            return motion.clone();
        }
        let mut frames: Vec<HandleFrame> = (0..n).map(|f| motion.frame(f)).collect();
        for (f, frame) in frames.iter_mut().enumerate() {
            let (a, b) = (frame.root_translation, steady.root_translation(f));
            let t = steadied[f];
            frame.root_translation = Vec3::new(a.x + (b.x - a.x) * t, a.y, a.z + (b.z - a.z) * t);
        }
        let world: Vec<Vec<Rigid>> = frames
            .iter()
            .map(|fr| fr.world_rigids(&self.handles))
            .collect();
        let hips: Vec<Vec3> = (0..n)
            .map(|f| {
                let sum: Vec3 = (self.legs.iter())
                    .map(|l| world[f][l.body].apply(l.hip))
                    .sum();
                sum / self.legs.len() as f32
            })
            .collect();
        let body = gaussian(&velocities(&hips, fps), sigma);
        // Off the ground (a jump's flight, hips well above where the motion mostly holds them), the
        // legs are the network's.
        let mut heights: Vec<f32> = hips.iter().map(|h| h.y).collect();
        heights.sort_by(f32::total_cmp);
        let standing = heights[n / 2];
        let grounded: Vec<f32> = (hips.iter())
            .map(|h| {
                1.0 - smoothstep(
                    (h.y - standing - AIRBORNE[0] * self.height)
                        / (AIRBORNE[1] - AIRBORNE[0])
                        / self.height,
                )
            })
            .collect();
        let travel: Vec<f32> = gaussian(
            &(steadied.iter().zip(&grounded))
                .map(|(t, g)| t * g)
                .collect::<Vec<f32>>(),
            sigma,
        );
        let gait = Gait::of(&body, &travel, self.leg_length(), fps);
        let rest_hips = self.legs.iter().map(|l| l.hip).sum::<Vec3>() / self.legs.len() as f32;
        let offsets = self.phase_offsets();
        // New world transforms of the leg parts, per frame.
        let mut moved: Vec<Vec<Option<Rigid>>> = vec![vec![None; self.handles.len()]; n];
        for ((leg, offset), free) in self.legs.iter().zip(offsets).zip(&free) {
            if !free {
                continue;
            }
            // Where the foot stands: beside the body as it stands at rest, turned with the body, at
            // the height the motion's ankle keeps when it is down.
            let beside = Vec3::new(leg.ankle.x - rest_hips.x, 0.0, leg.ankle.z - rest_hips.z);
            let heading = heading(&world, leg.body, HEADING_SIGMA * fps);
            let mut heights: Vec<f32> = (0..n)
                .map(|f| world[f][leg.foot].apply(leg.ankle).y)
                .collect();
            heights.sort_by(f32::total_cmp);
            let down = heights[n / 10];
            let footfall = |t: f32| {
                let (at, facing) = gait.body_at(t, &hips, &body, &heading);
                let yaw = yaw_towards(facing);
                Vec3::new(at.x, down, at.z) + yaw * beside
            };
            // A foot the motion lifts well above a step's height (a kick, a knee raised, a hop) does
            // what the motion does: the steps replace a shuffle, not a gesture.
            let ankles: Vec<Vec3> = (0..n)
                .map(|f| world[f][leg.foot].apply(leg.ankle))
                .collect();
            let own: Vec<f32> = (ankles.iter())
                .map(|a| {
                    let lifted = (a.y - down) / self.height;
                    1.0 - smoothstep((lifted - GESTURE[0]) / (GESTURE[1] - GESTURE[0]))
                })
                .collect();
            let side = beside.x.abs() * KEEP_SIDE;
            let sign = beside.x.signum();
            let weight: Vec<f32> = (gaussian(&own, sigma).iter().zip(&travel))
                .map(|(o, t)| o * t)
                .collect();
            for f in 0..n {
                if weight[f] < 1e-3 {
                    continue;
                }
                let ankle = ankles[f];
                let (mut target, flat) = gait.target(f, offset, &footfall);
                // Swinging, the foot keeps to its side of the hips, easing in and out with the arc.
                let right = yaw_towards(heading[f]) * Vec3::X;
                let short = side - sign * (target - hips[f]).dot(right);
                if side > 0.0 && short > 0.0 {
                    target += right * sign * short * (1.0 - flat);
                }
                let target = ankle.lerp(target, weight[f]);
                let [t, s, o] =
                    self.reach(leg, &world[f], heading[f], ankle, target, flat * weight[f]);
                moved[f][leg.thigh] = Some(t);
                moved[f][leg.shin] = Some(s);
                moved[f][leg.foot] = Some(if leg.foot == leg.shin { s } else { o });
            }
        }
        let mut out = motion.clone();
        for f in 0..n {
            // The steadied path wherever it was steadied, legs moved or not (a jump's flight keeps
            // the network's legs but not its surge).
            let frame = &frames[f];
            if steadied[f] >= 1e-3 {
                out.set_root_translation(f, frame.root_translation);
            }
            if moved[f].iter().all(Option::is_none) {
                continue;
            }
            let from_world = frame.global(self.handles[0]).inverse();
            for h in 0..self.handles.len() {
                let Some((i, part)) = self.follows[h] else {
                    continue;
                };
                let p = self.legs[i].handles()[part];
                let Some(new_p) = moved[f][p] else { continue };
                // A leg part takes its new transform; what hangs off it moves as it does.
                let w = if h == p {
                    new_p
                } else {
                    new_p
                        .then_after(&world[f][p].inverse())
                        .then_after(&world[f][h])
                };
                let local = from_world.then_after(&w);
                let c = self.handles[h];
                let translation = local.translation - c + local.rotation * c;
                out.set_local(f, h, translation, local.rotation);
            }
        }
        out
    }

    /// Per frame, how far the motion's own feet already step there (0: they shuffle, 1: they take
    /// turns as a real walk's do, [`OWN_STEPS`]): 1 − the slowest foot's speed over the feet's mean
    /// speed, summed over [`OWN_STEPS_WINDOW`] around the frame.
    fn own_steps(&self, motion: &HandleMotion) -> Vec<f32> {
        let n = motion.frame_count();
        let ankles: Vec<Vec<Vec3>> = (0..n)
            .map(|f| {
                let w = motion.frame(f).world_rigids(&self.handles);
                self.legs.iter().map(|l| w[l.foot].apply(l.ankle)).collect()
            })
            .collect();
        let speeds: Vec<(f32, f32)> = (0..n)
            .map(|f| {
                let (a, b) = (
                    ankles[f.saturating_sub(1)].iter(),
                    ankles[(f + 1).min(n - 1)].iter(),
                );
                let along: Vec<f32> = (a.zip(b))
                    .map(|(p, q)| Vec3::new(q.x - p.x, 0.0, q.z - p.z).length())
                    .collect();
                let slowest = along.iter().copied().fold(f32::INFINITY, f32::min);
                let mean = along.iter().sum::<f32>() / along.len().max(1) as f32;
                (slowest, mean)
            })
            .collect();
        let half = (0.5 * OWN_STEPS_WINDOW * motion.fps).round() as usize;
        (0..n)
            .map(|f| {
                let window = &speeds[f.saturating_sub(half)..(f + half + 1).min(n)];
                let slowest: f32 = window.iter().map(|s| s.0).sum();
                let mean: f32 = window.iter().map(|s| s.1).sum();
                if mean <= 1e-6 {
                    return 0.0;
                }
                let stepping = 1.0 - slowest / mean;
                smoothstep((stepping - OWN_STEPS[0]) / (OWN_STEPS[1] - OWN_STEPS[0]))
            })
            .collect()
    }

    /// Thigh, shin and foot turned so that the ankle lands on `target` (as near as the leg reaches),
    /// each rebuilt at the pivot it shares with its parent; the knee bends to its side, and the foot
    /// is turned level with the ground by `flat` (0: the motion's own turn, 1: as it rests, pointing
    /// along `facing`).
    fn reach(
        &self,
        leg: &Leg,
        world: &[Rigid],
        facing: Vec3,
        ankle: Vec3,
        target: Vec3,
        flat: f32,
    ) -> [Rigid; 3] {
        let (thigh, shin, foot) = (world[leg.thigh], world[leg.shin], world[leg.foot]);
        let hip = world[leg.body].apply(leg.hip);
        let (upper, lower) = (
            (leg.knee - leg.hip).length(),
            (leg.ankle - leg.knee).length(),
        );
        let to = target - hip;
        let Some(along) = to.try_normalize() else {
            return [thigh, shin, foot];
        };
        // Never quite straight, unless the leg was: where the target is the ankle, nothing moves.
        let own = (ankle - thigh.apply(leg.hip)).length().min(upper + lower);
        let d = to.length().clamp(
            (upper - lower).abs() + 1e-4,
            (REACH * (upper + lower)).max(own),
        );
        let perp = |v: Vec3| v - along * v.dot(along);
        // The knee bends to the side it sits on at rest (off the line from hip to ankle, turned with
        // the thigh); for a leg straight at rest, the side it bent to in the motion, or forwards.
        let rest_line = (leg.ankle - leg.hip).normalize_or(Vec3::NEG_Y);
        let rest_knee = leg.knee - leg.hip;
        let rest_side = rest_knee - rest_line * rest_knee.dot(rest_line);
        let knee_dir = (thigh.apply(leg.knee) - thigh.apply(leg.hip)).normalize_or_zero();
        let line = (ankle - thigh.apply(leg.hip)).normalize_or(along);
        let side = perp(knee_dir - line * knee_dir.dot(line));
        let bend = if rest_side.length() > 0.02 * (upper + lower) {
            perp(thigh.rotation * rest_side)
        } else if side.length() > 0.05 {
            side
        } else {
            perp(facing)
        };
        let bend = bend.normalize_or(perp(facing).normalize_or(Vec3::X));
        let cos = ((upper * upper + d * d - lower * lower) / (2.0 * upper * d)).clamp(-1.0, 1.0);
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let knee = hip + upper * (cos * along + sin * bend);
        let ankle_new = hip + d * along;
        let q_thigh = Quat::from_rotation_arc(knee_dir, (knee - hip) / upper);
        let r_thigh = glam::Mat3::from_quat(q_thigh) * thigh.rotation;
        let shin_dir = (shin.apply(leg.ankle) - shin.apply(leg.knee)).normalize_or_zero();
        let q_shin = Quat::from_rotation_arc(q_thigh * shin_dir, (ankle_new - knee) / lower);
        let r_shin = glam::Mat3::from_quat(q_shin * q_thigh) * shin.rotation;
        let at = |rotation: glam::Mat3, rest: Vec3, world: Vec3| Rigid {
            rotation,
            translation: world - rotation * rest,
        };
        let level = yaw_towards(facing);
        let own = Quat::from_mat3(&foot.rotation).normalize();
        let r_foot = glam::Mat3::from_quat(own.slerp(level, flat.clamp(0.0, 1.0)));
        [
            at(r_thigh, leg.hip, hip),
            at(r_shin, leg.knee, knee),
            at(r_foot, leg.ankle, ankle_new),
        ]
    }
}

/// The feet's finishing passes: steps where `legs` are given (legs of handles in `fixed` kept), then
/// the planted feet kept from sliding.
pub fn footwork(
    feet: &Feet,
    legs: Option<&Legs>,
    rest: &[Vec3],
    rig: &HandleRig,
    motion: &HandleMotion,
    fixed: &[bool],
) -> HandleMotion {
    let Some(legs) = legs else {
        return feet.plant(rest, rig, motion, &Default::default());
    };
    // The steps follow the body's path as planting smooths it, so that they do not jump with it.
    let options = PlantOptions::default();
    let path = super::feet::smooth_path(motion, options.path_smoothing);
    let stepped = legs.step(&path, fixed);
    let options = PlantOptions {
        path_smoothing: 0.0,
        ..options
    };
    feet.plant(rest, rig, &stepped, &options)
}

/// Where handle `body` heads along the ground in each frame: its facing filtered over `sigma`
/// frames (its own facing where it spins too fast for the filter to say).
fn heading(world: &[Vec<Rigid>], body: usize, sigma: f32) -> Vec<Vec3> {
    let raw: Vec<Vec3> = world.iter().map(|w| facing(&w[body])).collect();
    (gaussian(&raw, sigma).iter().zip(&raw))
        .map(|(s, r)| if s.length() > 0.3 { s.normalize() } else { *r })
        .collect()
}

/// Where a handle placed by `world` faces along the ground: its rest +Z, turned and flattened.
fn facing(world: &Rigid) -> Vec3 {
    let z = world.rotation * Vec3::Z;
    Vec3::new(z.x, 0.0, z.z).normalize_or(Vec3::Z)
}

/// The turn about the vertical that takes +Z to `facing` (horizontal): never a flip over, even facing
/// −Z, where the shortest arc is ambiguous.
fn yaw_towards(facing: Vec3) -> Quat {
    Quat::from_rotation_y(facing.x.atan2(facing.z))
}

/// The root's global translation in each frame.
fn root_path(motion: &HandleMotion) -> Vec<Vec3> {
    (0..motion.frame_count())
        .map(|f| motion.root_translation(f))
        .collect()
}

/// Velocities along the ground (central differences, per second).
fn velocities(points: &[Vec3], fps: f32) -> Vec<Vec3> {
    let n = points.len();
    (0..n)
        .map(|f| {
            let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
            let d = (points[b] - points[a]) * fps / (b - a).max(1) as f32;
            Vec3::new(d.x, 0.0, d.z)
        })
        .collect()
}

fn smoothstep(x: f32) -> f32 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::feet::Feet;

    /// A body (handle 0) on two legs of thigh, shin and foot (handles 1–3 left, 4–6 right): a column
    /// of vertices down each leg, blended half and half at the hip, knee and ankle, a sole under each
    /// foot reaching forward, and the body above.
    fn legged() -> (Vec<Vec3>, HandleRig) {
        legged_at(&[(-0.1, 0.0), (0.1, 0.0)])
    }

    /// [`legged`]'s body on a leg at each `(x, z)`, handles `1 + 3i …` for the `i`th.
    fn legged_at(feet: &[(f32, f32)]) -> (Vec<Vec3>, HandleRig) {
        let k = 1 + 3 * feet.len();
        let (mut rest, mut weights) = (Vec::new(), Vec::new());
        let mut push = |p: Vec3, w: &[(usize, f32)]| {
            rest.push(p);
            let mut row = vec![0.0; k];
            for &(h, x) in w {
                row[h] = x;
            }
            weights.extend(row);
        };
        for (side, &(x, z)) in feet.iter().enumerate() {
            let [t, s, o] = [1 + 3 * side, 2 + 3 * side, 3 + 3 * side];
            push(Vec3::new(x, 0.5, z), &[(0, 0.5), (t, 0.5)]);
            push(Vec3::new(x, 0.4, z), &[(t, 1.0)]);
            push(Vec3::new(x, 0.3, z), &[(t, 1.0)]);
            push(Vec3::new(x, 0.25, z), &[(t, 0.5), (s, 0.5)]);
            push(Vec3::new(x, 0.15, z), &[(s, 1.0)]);
            push(Vec3::new(x, 0.08, z), &[(s, 1.0)]);
            push(Vec3::new(x, 0.05, z), &[(s, 0.5), (o, 0.5)]);
            for (dx, dz) in [(-0.02, 0.0), (0.02, 0.0), (-0.02, 0.08), (0.02, 0.08)] {
                push(Vec3::new(x + dx, 0.0, z + dz), &[(o, 1.0)]);
            }
        }
        for y in [0.6, 0.8, 1.0] {
            push(Vec3::new(0.0, y, 0.0), &[(0, 1.0)]);
        }
        let mut handles = vec![Vec3::new(0.0, 0.8, 0.0)];
        for &(x, z) in feet {
            handles.extend([
                Vec3::new(x, 0.37, z),
                Vec3::new(x, 0.15, z),
                Vec3::new(x, 0.02, z + 0.04),
            ]);
        }
        let names = (0..k).map(|h| format!("h{h}")).collect();
        (rest, HandleRig::skinned(names, handles, weights))
    }

    fn moving(frames: usize, speed: f32, sway: f32, leap: f32) -> HandleMotion {
        // The body glides forward, both legs carried with it; the feet sway against each other by
        // `sway`, as the denoiser's shuffles do; the body rises by up to `leap` over the middle
        // second.
        let mut m = HandleMotion::new(7, 20.0);
        for f in 0..frames {
            let mut frame = HandleFrame::rest(7);
            let up = leap
                * (((f as f32 - 40.0) / 10.0).abs().min(1.0) * std::f32::consts::FRAC_PI_2).cos();
            frame.root_translation = Vec3::new(0.0, up, speed * f as f32 / 20.0);
            let s = sway * (f as f32 * std::f32::consts::TAU / 20.0).sin();
            for (side, sign) in [(0usize, 1.0f32), (1, -1.0)] {
                for part in 1..=3 {
                    frame.local_translation[part + 3 * side] = Vec3::new(0.0, 0.0, sign * s);
                }
            }
            m.push_frame(&frame);
        }
        m
    }

    #[test]
    fn a_shuffle_steps_with_closed_joints_and_a_body_standing_still_is_left_alone() {
        let (rest, rig) = legged();
        let feet = Feet::new(&rest, &rig).expect("two feet");
        let legs = Legs::new(&rest, &rig, &feet).expect("two legs");
        assert_eq!(legs.count(), 2);
        let shuffle = moving(80, 0.6, 0.01, 0.0);
        let before = feet.gait(&rest, &rig, &shuffle).expect("moving");
        assert!(before.stepping < 0.4, "{before:?}");
        let stepped = legs.step(&shuffle, &[]);
        let after = feet.gait(&rest, &rig, &stepped).expect("moving");
        assert!(
            after.stepping > 0.7 && after.lift > 0.02,
            "{before:?} → {after:?}"
        );
        // The body goes as far as it went.
        let end = |m: &HandleMotion| m.frame(m.frame_count() - 1).root_translation;
        assert!((end(&stepped) - end(&shuffle)).length() < 0.02);
        // The joints stay closed: each pivot lands at one place under both of its handles.
        let tree = crate::motion::Articulation::new(&rest, &rig).tree();
        for f in 0..stepped.frame_count() {
            let w = stepped.frame(f).world_rigids(&rig.handles);
            for (h, joint) in tree.iter().enumerate() {
                if let Some((p, c)) = joint {
                    let gap = (w[h].apply(*c) - w[*p].apply(*c)).length();
                    assert!(gap < 1e-3, "frame {f}: handle {h} {gap} from {p}");
                }
            }
        }
        // Standing, nothing moves.
        let stand = moving(40, 0.0, 0.01, 0.0);
        assert_eq!(legs.step(&stand, &[]).data, stand.data);
        // Kept legs are kept.
        let kept = legs.step(&shuffle, &[false, true, true, true, true, true, true]);
        assert_eq!(kept.data, shuffle.data);
    }

    #[test]
    fn a_run_swings_its_feet_higher_than_a_walk() {
        let (rest, rig) = legged();
        let feet = Feet::new(&rest, &rig).expect("two feet");
        let legs = Legs::new(&rest, &rig, &feet).expect("two legs");
        let gait = |speed: f32| {
            let stepped = legs.step(&moving(80, speed, 0.01, 0.0), &[]);
            feet.gait(&rest, &rig, &stepped).expect("moving")
        };
        // Legs of 0.45: 1.1 and 3.6 leg lengths a second.
        let (walk, run) = (gait(0.5), gait(1.6));
        assert!(
            walk.stepping > 0.7 && run.stepping > 0.7,
            "{walk:?} {run:?}"
        );
        assert!(walk.lift < 0.05, "a walk's feet stay low: {walk:?}");
        assert!(run.lift > 0.08, "a run's feet swing high: {run:?}");
    }

    #[test]
    fn a_handle_that_moves_no_vertex_is_left_as_the_motion_moves_it() {
        // Handle 7 holds a trace of the left shin (1 % of its vertices' weight), handle 8 two fifths
        // of the left sole: both move with the leg in the motion.
        let (rest, rig7) = legged();
        let k = 9;
        let mut weights = Vec::with_capacity(rest.len() * k);
        for v in 0..rest.len() {
            let mut row = rig7.weights[v * 7..v * 7 + 7].to_vec();
            row.extend([0.0, 0.0]);
            if row[2] == 1.0 {
                (row[2], row[7]) = (0.99, 0.01);
            }
            if row[3] == 1.0 {
                (row[3], row[8]) = (0.6, 0.4);
            }
            weights.extend(row);
        }
        let mut handles = rig7.handles.clone();
        handles.extend([Vec3::new(-0.1, 0.15, 0.0), Vec3::new(-0.1, 0.0, 0.04)]);
        let names = (0..k).map(|h| format!("h{h}")).collect();
        let rig = HandleRig::skinned(names, handles, weights);
        let feet = Feet::new(&rest, &rig).expect("two feet");
        let legs = Legs::new(&rest, &rig, &feet).expect("two legs");
        let shuffle7 = moving(80, 0.6, 0.01, 0.0);
        let mut shuffle = HandleMotion::new(k, shuffle7.fps);
        for f in 0..shuffle7.frame_count() {
            let (a, mut b) = (shuffle7.frame(f), HandleFrame::rest(k));
            b.root_translation = a.root_translation;
            b.local_translation[..7].copy_from_slice(&a.local_translation);
            (b.local_translation[7], b.local_translation[8]) =
                (a.local_translation[2], a.local_translation[3]);
            shuffle.push_frame(&b);
        }
        let stepped = legs.step(&shuffle, &[]);
        assert!(feet.gait(&rest, &rig, &stepped).expect("moving").stepping > 0.7);
        let mut sole_moved = false;
        for f in 0..stepped.frame_count() {
            let (a, b) = (stepped.frame(f), shuffle.frame(f));
            assert_eq!(a.local_translation[7], b.local_translation[7], "frame {f}");
            assert_eq!(a.local_rotation[7], b.local_rotation[7], "frame {f}");
            sole_moved |= (a.local_translation[8] - b.local_translation[8]).length() > 0.01;
        }
        assert!(sole_moved, "the sole's second handle stays with its foot");
    }

    #[test]
    fn feet_that_already_take_turns_keep_their_own_steps() {
        // The body goes at 0.6 heights/s; each foot stands still while the other swings at twice
        // that (a real walk's steps, stepping 1): nothing to replace, the motion comes back as it was.
        let (rest, rig) = legged();
        let feet = Feet::new(&rest, &rig).expect("two feet");
        let legs = Legs::new(&rest, &rig, &feet).expect("two legs");
        let (speed, fps) = (0.6f32, 20.0f32);
        let mut walk = HandleMotion::new(7, fps);
        let mut at = [0.0f32; 2];
        for f in 0..80 {
            let mut frame = HandleFrame::rest(7);
            let body = speed * f as f32 / fps;
            frame.root_translation = Vec3::new(0.0, 0.0, body);
            let phase = f as f32 * std::f32::consts::TAU / fps;
            for (side, sign) in [(0usize, 1.0f32), (1, -1.0)] {
                at[side] += 2.0 * speed / fps * (sign * phase.sin()).max(0.0);
                for part in 1..=3 {
                    frame.local_translation[part + 3 * side] = Vec3::new(0.0, 0.0, at[side] - body);
                }
            }
            walk.push_frame(&frame);
        }
        assert!(feet.gait(&rest, &rig, &walk).expect("moving").stepping > 0.9);
        assert_eq!(legs.step(&walk, &[]).data, walk.data);
    }

    #[test]
    fn a_shin_that_carries_its_sole_is_a_leg_and_a_leap_keeps_its_legs_in_the_air() {
        let (rest, mut rig) = legged();
        // The feet's weights given to the shins: each leg is a thigh and a shin carrying the sole.
        let k = rig.handle_count();
        for v in 0..rest.len() {
            for (foot, shin) in [(3, 2), (6, 5)] {
                let w = rig.weights[v * k + foot];
                rig.weights[v * k + foot] = 0.0;
                rig.weights[v * k + shin] += w;
            }
        }
        let feet = Feet::new(&rest, &rig).expect("two feet");
        let legs = Legs::new(&rest, &rig, &feet).expect("two legs");
        assert!(
            legs.legs
                .iter()
                .all(|l| l.foot == l.shin && l.thigh != l.shin)
        );
        let stepped = legs.step(&moving(80, 0.6, 0.01, 0.0), &[]);
        assert!(feet.gait(&rest, &rig, &stepped).expect("moving").stepping > 0.7);
        // Half a height up in the middle second, the body surging back and forth along its path: the
        // legs in the air are the motion's own, and the path is held steady in the air too.
        let mut leap = moving(80, 0.6, 0.01, 0.5);
        for f in 0..leap.frame_count() {
            let mut p = leap.root_translation(f);
            p.z += 0.1 * (f as f32 * std::f32::consts::TAU / 20.0).sin();
            leap.set_root_translation(f, p);
        }
        let landed = legs.step(&leap, &[]);
        for f in 1..landed.frame_count() {
            let dz = landed.root_translation(f).z - landed.root_translation(f - 1).z;
            assert!(dz > 0.0, "frame {f}: the body goes back by {dz}");
        }
        for f in 37..44 {
            let (a, b) = (landed.frame(f), leap.frame(f));
            for (x, y) in a.local_rotation.iter().zip(&b.local_rotation) {
                assert!(x.abs_diff_eq(*y, 0.02), "frame {f}: {x} against {y}");
            }
        }
    }

    #[test]
    fn named_parts_make_legs_only_of_thighs_shins_and_feet_under_the_torso() {
        let (rest, mut rig) = legged();
        let feet = Feet::new(&rest, &rig).expect("two feet");
        rig.names = [
            "hips", "thigh.L", "shin.L", "foot.L", "thigh.R", "shin.R", "foot.R",
        ]
        .map(String::from)
        .to_vec();
        let legs = Legs::find(&rest, &rig, &feet).expect("two legs");
        assert_eq!(
            legs.describe(&rig.names),
            [
                "hips → thigh.L → shin.L → foot.L",
                "hips → thigh.R → shin.R → foot.R"
            ]
        );
        // Its right heel carried by the shin (a sole the network split): still one leg, whose foot
        // stands on the sole of both.
        let (mut heeled, mut split) = (rest.clone(), rig.clone());
        let k = split.handle_count();
        for dx in [-0.02, 0.0, 0.02] {
            heeled.push(Vec3::new(0.1 + dx, 0.0, -0.05));
            split
                .weights
                .extend((0..k).map(|h| if h == 5 { 1.0 } else { 0.0 }));
        }
        let feet_split = Feet::new(&heeled, &split).expect("feet");
        assert!(feet_split.count() > 2, "the heel is a sole of its own");
        let legs = Legs::find(&heeled, &split, &feet_split).expect("two legs");
        assert_eq!(
            legs.describe(&split.names),
            [
                "hips → thigh.L → shin.L → foot.L",
                "hips → thigh.R → shin.R → foot.R"
            ]
        );
        // Short legs under a tall body, each sole carried by its shin: the knee lies as low as an
        // ankle would, but a shin is no foot (the Knight's legs laid from its skeleton).
        let (mut tall, mut short) = (rest.clone(), rig.clone());
        for y in [1.4, 1.8, 2.2] {
            tall.push(Vec3::new(0.0, y, 0.0));
            short
                .weights
                .extend((0..k).map(|h| if h == 0 { 1.0 } else { 0.0 }));
        }
        for v in 0..tall.len() {
            for (foot, shin) in [(3, 2), (6, 5)] {
                let w = short.weights[v * k + foot];
                short.weights[v * k + foot] = 0.0;
                short.weights[v * k + shin] += w;
            }
        }
        let feet_short = Feet::new(&tall, &short).expect("two feet");
        let legs = Legs::find(&tall, &short, &feet_short).expect("two legs");
        assert_eq!(
            legs.describe(&short.names),
            ["hips → thigh.L → shin.L", "hips → thigh.R → shin.R"]
        );
        // The same rig, its right sole carried by a "hand": no foot, so no legs.
        rig.names[6] = "hand.R".into();
        let why = Legs::find(&rest, &rig, &feet).expect_err("a hand is no foot");
        assert!(why.contains("1 of 2 feet"), "{why}");
    }

    #[test]
    fn a_quadruped_stands_on_its_arm_slots_too_and_trots() {
        // Front legs on the arm slots, turning as the hind legs (as `handles::four_legs` lays a
        // quadruped's), hind legs on the legs'.
        let (rest, mut rig) = legged_at(&[(0.1, 0.6), (-0.1, 0.6), (0.1, -0.6), (-0.1, -0.6)]);
        let feet = Feet::new(&rest, &rig).expect("four feet");
        let parts = [
            "upper_arm",
            "forearm",
            "hand",
            "upper_arm",
            "forearm",
            "hand",
        ];
        let parts = parts
            .iter()
            .chain(&["thigh", "shin", "foot", "thigh", "shin", "foot"]);
        rig.names =
            std::iter::once("hips".to_string())
                .chain(parts.enumerate().map(|(i, p)| {
                    format!("{p}.{}", if (i / 3).is_multiple_of(2) { "L" } else { "R" })
                }))
                .collect();
        rig.twins = (1..=6)
            .map(|handle| crate::motion::Twin {
                handle,
                of: handle + 6,
            })
            .collect();
        let legs = Legs::find(&rest, &rig, &feet).expect("four legs");
        assert_eq!(legs.count(), 4, "{:?}", legs.describe(&rig.names));
        // Diagonal pairs together: front left with hind right.
        let phase: Vec<f32> = legs.phase_offsets();
        let of = |thigh: usize| {
            phase[legs
                .legs
                .iter()
                .position(|l| l.thigh == thigh)
                .expect("leg")]
        };
        assert_eq!(of(1), of(10));
        assert_eq!(of(4), of(7));
        assert_ne!(of(1), of(4));
        // A front foot that is no leg's part: it steps on all four or none, not on three.
        let mut lame = rig.clone();
        lame.names[3] = "head".into();
        let why = Legs::find(&rest, &lame, &feet).expect_err("three legs");
        assert!(why.contains("3 of 4"), "{why}");
        // The same rig without its twins: hands on the ground are no feet.
        rig.twins.clear();
        let legs = Legs::find(&rest, &rig, &feet).expect("the hind legs");
        assert_eq!(legs.count(), 2, "{:?}", legs.describe(&rig.names));
    }

    #[test]
    fn facing_backwards_is_a_half_turn_about_the_vertical() {
        let q = yaw_towards(Vec3::NEG_Z);
        assert!((q * Vec3::X - Vec3::NEG_X).length() < 1e-5);
        assert!((q * Vec3::Y - Vec3::Y).length() < 1e-5);
        assert!((yaw_towards(Vec3::X) * Vec3::Z - Vec3::X).length() < 1e-5);
    }
}
