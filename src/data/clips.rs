//! Clip normalisation for datasets: at its first frame a clip faces +Z and stands on y = 0 with its root
//! above the origin; long clips are cut into windows of 40–196 frames.

use glam::{Mat4, Quat, Vec3};

use crate::math::Transform;
use crate::rig::{Clip, Skeleton};

/// The facing of a pose: perpendicular to the line from the right to the left joint (hips or shoulders),
/// on the ground plane. A character whose left is +X faces +Z.
pub fn facing(world: &[Mat4], left: usize, right: usize) -> Vec3 {
    let across = world[left].w_axis.truncate() - world[right].w_axis.truncate();
    let f = across.cross(Vec3::Y);
    let f = Vec3::new(f.x, 0.0, f.z);
    f.normalize_or(Vec3::Z)
}

/// Rotates and moves every frame of `clip` so that its first frame faces +Z, stands on y = 0 (lowest joint)
/// and has `root` above the origin.
pub fn normalize_clip(
    skeleton: &Skeleton,
    clip: &Clip,
    root: usize,
    left: usize,
    right: usize,
) -> Clip {
    let Some(first) = clip.frames.first() else {
        return clip.clone();
    };
    let world = skeleton.world_from_joint(first);
    let f = facing(&world, left, right);
    let yaw = Quat::from_rotation_arc(f, Vec3::Z);
    let r = world[root].w_axis.truncate();
    let lowest = world
        .iter()
        .map(|m| m.w_axis.y)
        .fold(f32::INFINITY, f32::min);
    // Move the root's ground point to the origin, turn about Y, lift onto y = 0.
    let g = Mat4::from_translation(Vec3::new(0.0, -lowest, 0.0))
        * Mat4::from_quat(yaw)
        * Mat4::from_translation(Vec3::new(-r.x, 0.0, -r.z));
    let g = Transform::from_mat4(g);
    let frames = clip
        .frames
        .iter()
        .map(|pose| {
            pose.iter()
                .enumerate()
                .map(|(j, t)| {
                    if skeleton.parents[j].is_none() {
                        Transform::from_mat4(g.to_mat4() * t.to_mat4())
                    } else {
                        *t
                    }
                })
                .collect()
        })
        .collect();
    Clip {
        name: clip.name.clone(),
        fps: clip.fps,
        frames,
    }
}

/// Frame ranges of windows of `min..=max` frames covering a clip of `n` frames, starting every `stride`.
/// A clip shorter than `min` gives none; the last window ends at the clip's end.
pub fn windows(n: usize, min: usize, max: usize, stride: usize) -> Vec<std::ops::Range<usize>> {
    if n < min {
        return Vec::new();
    }
    if n <= max {
        return vec![std::ops::Range { start: 0, end: n }];
    }
    let mut out = Vec::new();
    let mut start = 0;
    while start + max < n {
        out.push(start..start + max);
        start += stride.max(1);
    }
    out.push(n - max..n);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A root with two hips; the character's left is +Z here, so it faces −X, and it walks along −X.
    fn walker() -> (Skeleton, Clip) {
        let sk = Skeleton {
            names: vec!["hips".into(), "hip_l".into(), "hip_r".into()],
            parents: vec![None, Some(0), Some(0)],
            rest_local: vec![
                Transform {
                    translation: Vec3::new(5.0, 1.0, 3.0),
                    ..Default::default()
                },
                Transform {
                    translation: Vec3::new(0.0, -0.9, 0.1),
                    ..Default::default()
                },
                Transform {
                    translation: Vec3::new(0.0, -0.9, -0.1),
                    ..Default::default()
                },
            ],
        };
        let frames = (0..60)
            .map(|i| {
                let mut p = sk.rest_local.clone();
                p[0].translation.x -= 0.05 * i as f32;
                p
            })
            .collect();
        (
            sk,
            Clip {
                name: "walk".into(),
                fps: 20.0,
                frames,
            },
        )
    }

    #[test]
    fn a_walk_moves_along_plus_z_from_the_origin() {
        let (sk, clip) = walker();
        let n = normalize_clip(&sk, &clip, 0, 1, 2);
        let w0 = sk.world_from_joint(&n.frames[0]);
        let w1 = sk.world_from_joint(&n.frames[59]);
        let r0 = w0[0].w_axis.truncate();
        assert!(
            r0.x.abs() < 1e-5 && r0.z.abs() < 1e-5,
            "root above the origin: {r0}"
        );
        let lowest = w0.iter().map(|m| m.w_axis.y).fold(f32::INFINITY, f32::min);
        assert!(lowest.abs() < 1e-5, "stands on y = 0");
        let travel = w1[0].w_axis.truncate() - r0;
        assert!(
            travel.z > 2.9 && travel.x.abs() < 1e-4,
            "moves along +Z: {travel}"
        );
        assert!((facing(&w0, 1, 2) - Vec3::Z).length() < 1e-5);
    }

    #[test]
    fn windows_cover_long_clips() {
        assert!(windows(30, 40, 196, 98).is_empty());
        assert_eq!(windows(100, 40, 196, 98), vec![0..100]);
        let w = windows(400, 40, 196, 98);
        assert_eq!(w.first(), Some(&(0..196)));
        assert_eq!(w.last(), Some(&(204..400)));
        assert!(w.iter().all(|r| r.len() == 196));
    }
}
