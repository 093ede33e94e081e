//! Keyframe channels (glTF's samplers) and their sampling at a fixed frame rate.

use glam::{Quat, Vec3, Vec4};

use super::{Clip, Skeleton};
use crate::math::{Transform, slerp_shortest};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    Step,
    Linear,
    /// Values come in triplets (in-tangent, value, out-tangent) per key.
    CubicSpline,
}

#[derive(Clone, Debug, PartialEq)]
pub enum ChannelValues {
    Translation(Vec<Vec3>),
    Rotation(Vec<Quat>),
    Scale(Vec<Vec3>),
}

/// One animated property of one joint.
#[derive(Clone, Debug, PartialEq)]
pub struct Channel {
    pub joint: usize,
    pub times: Vec<f32>,
    pub values: ChannelValues,
    pub interpolation: Interpolation,
}

impl Channel {
    /// Number of values expected for `keys` keys.
    pub fn expected_values(interpolation: Interpolation, keys: usize) -> usize {
        match interpolation {
            Interpolation::CubicSpline => keys * 3,
            _ => keys,
        }
    }

    fn value_count(&self) -> usize {
        match &self.values {
            ChannelValues::Translation(v) | ChannelValues::Scale(v) => v.len(),
            ChannelValues::Rotation(v) => v.len(),
        }
    }

    /// Applies this channel's value at time `t` to `target`.
    pub fn apply(&self, t: f32, target: &mut Transform) {
        let n = self.times.len();
        if n == 0 || self.value_count() < Self::expected_values(self.interpolation, n) {
            return;
        }
        // Key index k with times[k] <= t < times[k+1], clamped at both ends.
        let (k, u, dt) = if t <= self.times[0] {
            (0, 0.0, 0.0)
        } else if t >= self.times[n - 1] {
            (n - 1, 0.0, 0.0)
        } else {
            let k = self
                .times
                .partition_point(|&x| x <= t)
                .saturating_sub(1)
                .min(n - 2);
            let dt = self.times[k + 1] - self.times[k];
            let u = if dt > 0.0 {
                (t - self.times[k]) / dt
            } else {
                0.0
            };
            (k, u, dt)
        };
        let last = k + 1 >= n || u == 0.0;
        match &self.values {
            ChannelValues::Translation(v) => target.translation = self.vec(v, k, u, dt, last),
            ChannelValues::Scale(v) => target.scale = self.vec(v, k, u, dt, last),
            ChannelValues::Rotation(q) => {
                target.rotation = match self.interpolation {
                    Interpolation::CubicSpline => {
                        let r = cubic_key(|i| Vec4::from(q[i]), k, u, dt, last);
                        Quat::from_vec4(r).normalize()
                    }
                    Interpolation::Step => q[k].normalize(),
                    Interpolation::Linear if last => q[k].normalize(),
                    Interpolation::Linear => {
                        slerp_shortest(q[k].normalize(), q[k + 1].normalize(), u)
                    }
                };
            }
        }
    }

    fn vec(&self, v: &[Vec3], k: usize, u: f32, dt: f32, last: bool) -> Vec3 {
        match self.interpolation {
            Interpolation::Step => v[k],
            Interpolation::Linear if last => v[k],
            Interpolation::Linear => v[k].lerp(v[k + 1], u),
            Interpolation::CubicSpline => {
                cubic_key(|i| v[i].extend(0.0), k, u, dt, last).truncate()
            }
        }
    }
}

/// The CUBICSPLINE value between key `k` and `k + 1` (values come as in-tangent, value, out-tangent).
fn cubic_key(at: impl Fn(usize) -> Vec4, k: usize, u: f32, dt: f32, last: bool) -> Vec4 {
    if last {
        at(3 * k + 1)
    } else {
        hermite(
            at(3 * k + 1),
            at(3 * k + 2),
            at(3 * (k + 1)),
            at(3 * (k + 1) + 1),
            u,
            dt,
        )
    }
}

/// glTF's cubic Hermite spline between keys: value p0, out-tangent m0, in-tangent m1, value p1.
fn hermite(p0: Vec4, m0: Vec4, m1: Vec4, p1: Vec4, u: f32, dt: f32) -> Vec4 {
    let (u2, u3) = (u * u, u * u * u);
    p0 * (2.0 * u3 - 3.0 * u2 + 1.0)
        + m0 * dt * (u3 - 2.0 * u2 + u)
        + p1 * (-2.0 * u3 + 3.0 * u2)
        + m1 * dt * (u3 - u2)
}

/// Samples channels at `fps` from the earliest to the latest key; joints without channels keep their rest pose.
pub fn sample_clip(name: &str, skeleton: &Skeleton, channels: &[Channel], fps: f32) -> Clip {
    let start = channels
        .iter()
        .filter_map(|c| c.times.first())
        .copied()
        .fold(f32::INFINITY, f32::min);
    let end = channels
        .iter()
        .filter_map(|c| c.times.last())
        .copied()
        .fold(f32::NEG_INFINITY, f32::max);
    let (start, end) = if start.is_finite() && end.is_finite() && end >= start {
        (start, end)
    } else {
        (0.0, 0.0)
    };
    let n = ((end - start) * fps + 1e-3).floor() as usize + 1;
    let frames = (0..n)
        .map(|i| {
            let t = start + i as f32 / fps;
            let mut pose = skeleton.rest_local.clone();
            for c in channels {
                if let Some(target) = pose.get_mut(c.joint) {
                    c.apply(t, target);
                }
            }
            pose
        })
        .collect();
    Clip {
        name: name.to_string(),
        fps,
        frames,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ch(interpolation: Interpolation, values: Vec<Vec3>) -> Channel {
        Channel {
            joint: 0,
            times: vec![0.0, 1.0],
            values: ChannelValues::Translation(values),
            interpolation,
        }
    }

    #[test]
    fn step_linear_cubic() {
        let mut t = Transform::IDENTITY;
        ch(Interpolation::Step, vec![Vec3::ZERO, Vec3::X]).apply(0.5, &mut t);
        assert_eq!(t.translation, Vec3::ZERO);
        ch(Interpolation::Linear, vec![Vec3::ZERO, Vec3::X]).apply(0.25, &mut t);
        assert!((t.translation.x - 0.25).abs() < 1e-6);
        // Zero tangents: smoothstep, 0.5 at the middle, 0.15625 at a quarter.
        let c = ch(
            Interpolation::CubicSpline,
            vec![
                Vec3::ZERO,
                Vec3::ZERO,
                Vec3::ZERO,
                Vec3::ZERO,
                Vec3::X,
                Vec3::ZERO,
            ],
        );
        c.apply(0.5, &mut t);
        assert!((t.translation.x - 0.5).abs() < 1e-6);
        c.apply(0.25, &mut t);
        assert!((t.translation.x - 0.15625).abs() < 1e-6);
        // Tangent 1 everywhere on a unit ramp reproduces the line.
        let c = ch(
            Interpolation::CubicSpline,
            vec![Vec3::X, Vec3::ZERO, Vec3::X, Vec3::X, Vec3::X, Vec3::X],
        );
        c.apply(0.3, &mut t);
        assert!((t.translation.x - 0.3).abs() < 1e-6);
        c.apply(7.0, &mut t);
        assert_eq!(t.translation, Vec3::X);
    }

    #[test]
    fn linear_rotation_slerps() {
        let c = Channel {
            joint: 0,
            times: vec![0.0, 2.0],
            values: ChannelValues::Rotation(vec![Quat::IDENTITY, Quat::from_rotation_y(1.0)]),
            interpolation: Interpolation::Linear,
        };
        let mut t = Transform::IDENTITY;
        c.apply(1.0, &mut t);
        assert!(t.rotation.angle_between(Quat::from_rotation_y(0.5)) < 1e-5);
    }
}
