//! Skeletons, skin weights and clips; the BVH reader/writer; forward kinematics and linear blend skinning.

pub mod bvh;
mod sample;
pub mod semantics;

pub use sample::{Channel, ChannelValues, Interpolation, sample_clip};

use glam::{Mat4, Vec3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::math::Transform;

/// Clips are sampled at this rate everywhere in the project.
pub const FPS: f32 = 20.0;

/// The longest clip a file may hold (seconds): resampling allocates a pose per 1/20 s, so a tiny file
/// keyed at years would ask for terabytes. Every reader (BVH, glTF) refuses longer ones.
pub const MAX_CLIP_SECONDS: f32 = 24.0 * 3600.0;

/// Joints in topological order: a parent always comes before its children.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    pub names: Vec<String>,
    pub parents: Vec<Option<usize>>,
    /// `parent_from_joint` at rest (for a root: `world_from_joint`).
    pub rest_local: Vec<Transform>,
}

impl Skeleton {
    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    pub fn find(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    pub fn children(&self, j: usize) -> impl Iterator<Item = usize> + '_ {
        self.parents
            .iter()
            .enumerate()
            .filter(move |(_, p)| **p == Some(j))
            .map(|(c, _)| c)
    }

    pub fn validate(&self, context: &str) -> Result<()> {
        if self.parents.len() != self.len() || self.rest_local.len() != self.len() {
            return Err(Error::invalid(context, "skeleton arrays differ in length"));
        }
        for (j, p) in self.parents.iter().enumerate() {
            if let Some(p) = *p
                && p >= j
            {
                return Err(Error::invalid(
                    context,
                    format!(
                        "joint {j} ('{}') has parent {p}: expected a parent listed before it",
                        self.names[j]
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Forward kinematics: `world_from_joint` for every joint given each joint's `parent_from_joint`.
    pub fn world_from_joint(&self, local: &[Transform]) -> Vec<Mat4> {
        let mut world: Vec<Mat4> = Vec::with_capacity(self.len());
        for (j, parent) in self.parents.iter().enumerate() {
            let l = local.get(j).unwrap_or(&self.rest_local[j]).to_mat4();
            world.push(match parent {
                Some(p) => world[*p] * l,
                None => l,
            });
        }
        world
    }

    pub fn rest_world_from_joint(&self) -> Vec<Mat4> {
        self.world_from_joint(&self.rest_local)
    }

    /// `joint_from_world` at rest: the inverse bind matrices of a skin bound in the rest pose.
    pub fn inverse_bind(&self) -> Vec<Mat4> {
        self.rest_world_from_joint()
            .iter()
            .map(|m| m.inverse())
            .collect()
    }

    /// Skinning matrices `world_from_joint(pose) · joint_from_world(rest)` for a pose.
    pub fn skinning_matrices(&self, local: &[Transform], inverse_bind: &[Mat4]) -> Vec<Mat4> {
        self.world_from_joint(local)
            .iter()
            .zip(inverse_bind)
            .map(|(w, ib)| *w * *ib)
            .collect()
    }

    /// Depth of every joint (roots are 0).
    pub fn depths(&self) -> Vec<usize> {
        let mut d = vec![0; self.len()];
        for j in 0..self.len() {
            if let Some(p) = self.parents[j] {
                d[j] = d[p] + 1;
            }
        }
        d
    }
}

/// Sparse skin weights: each vertex has a short list of `(joint, weight)`, weights summing to 1.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SkinWeights {
    offsets: Vec<u32>,
    joints: Vec<u32>,
    weights: Vec<f32>,
}

impl SkinWeights {
    pub fn new() -> Self {
        Self {
            offsets: vec![0],
            ..Default::default()
        }
    }

    /// Adds one vertex; zero weights are dropped, the rest renormalised. An all-zero vertex binds to `fallback`.
    pub fn push(&mut self, influences: impl IntoIterator<Item = (u32, f32)>, fallback: u32) {
        if self.offsets.is_empty() {
            self.offsets.push(0);
        }
        let start = self.joints.len();
        for (j, w) in influences {
            if w > 0.0 && w.is_finite() {
                if let Some(k) = self.joints[start..].iter().position(|&x| x == j) {
                    self.weights[start + k] += w;
                } else {
                    self.joints.push(j);
                    self.weights.push(w);
                }
            }
        }
        let sum: f32 = self.weights[start..].iter().sum();
        if sum <= 0.0 {
            self.joints.push(fallback);
            self.weights.push(1.0);
        } else {
            self.weights[start..].iter_mut().for_each(|w| *w /= sum);
        }
        self.offsets.push(self.joints.len() as u32);
    }

    pub fn vertex_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    pub fn influences(&self, v: usize) -> impl Iterator<Item = (u32, f32)> + '_ {
        let a = self.offsets[v] as usize;
        let b = self.offsets[v + 1] as usize;
        self.joints[a..b]
            .iter()
            .copied()
            .zip(self.weights[a..b].iter().copied())
    }

    pub fn max_influences(&self) -> usize {
        self.offsets
            .windows(2)
            .map(|w| (w[1] - w[0]) as usize)
            .max()
            .unwrap_or(0)
    }

    /// Total weight per joint over all vertices.
    pub fn joint_totals(&self, joint_count: usize) -> Vec<f64> {
        let mut t = vec![0.0; joint_count];
        for (j, w) in self.joints.iter().zip(&self.weights) {
            if let Some(x) = t.get_mut(*j as usize) {
                *x += *w as f64;
            }
        }
        t
    }

    /// Maps joints through `group_of` (several joints may share one group); weights add up.
    pub fn remap(&self, group_of: &[usize]) -> SkinWeights {
        let mut out = SkinWeights::new();
        for v in 0..self.vertex_count() {
            out.push(
                self.influences(v)
                    .map(|(j, w)| (group_of[j as usize] as u32, w)),
                0,
            );
        }
        out
    }

    /// Appends another vertex set's weights.
    pub fn extend(&mut self, other: &SkinWeights) {
        for v in 0..other.vertex_count() {
            let inf: Vec<_> = other.influences(v).collect();
            self.push(inf, 0);
        }
    }
}

/// One animation, resampled to [`FPS`]: `frames[f][j]` is joint j's `parent_from_joint` at frame f.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Clip {
    pub name: String,
    pub fps: f32,
    pub frames: Vec<Vec<Transform>>,
}

impl Clip {
    pub fn frame_count(&self) -> usize {
        self.frames.len()
    }

    pub fn duration(&self) -> f32 {
        self.frames.len().saturating_sub(1) as f32 / self.fps
    }

    /// Resamples to `fps` by interpolating between neighbouring frames.
    pub fn resample(&self, fps: f32) -> Clip {
        if self.frames.len() < 2 || (fps - self.fps).abs() < 1e-6 {
            return Clip {
                fps,
                ..self.clone()
            };
        }
        let n = (self.duration() * fps + 1e-3).floor() as usize + 1;
        let frames = (0..n)
            .map(|i| {
                let x = i as f32 / fps * self.fps;
                let a = (x.floor() as usize).min(self.frames.len() - 1);
                let b = (a + 1).min(self.frames.len() - 1);
                let t = x - a as f32;
                self.frames[a]
                    .iter()
                    .zip(&self.frames[b])
                    .map(|(p, q)| p.lerp(q, t))
                    .collect()
            })
            .collect();
        Clip {
            name: self.name.clone(),
            fps,
            frames,
        }
    }
}

/// A rigged character's skeleton, its skin over the mesh's vertices, and its clips.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SkeletalRig {
    pub skeleton: Skeleton,
    pub skin: SkinWeights,
    pub clips: Vec<Clip>,
}

impl SkeletalRig {
    pub fn clip(&self, name: &str) -> Result<&Clip> {
        self.clips
            .iter()
            .find(|c| c.name == name)
            .or_else(|| {
                self.clips
                    .iter()
                    .find(|c| c.name.rsplit('|').next() == Some(name))
            })
            .ok_or_else(|| {
                let names: Vec<_> = self.clips.iter().map(|c| c.name.as_str()).collect();
                Error::invalid(
                    format!("clip '{name}'"),
                    format!(
                        "not found; the file has: {}",
                        if names.is_empty() {
                            "no clips".into()
                        } else {
                            names.join(", ")
                        }
                    ),
                )
            })
    }

    /// Vertices posed by frame `f` of `clip` (linear blend skinning).
    pub fn pose(&self, rest: &[Vec3], clip: &Clip, f: usize, inverse_bind: &[Mat4]) -> Vec<Vec3> {
        let m = self
            .skeleton
            .skinning_matrices(&clip.frames[f], inverse_bind);
        linear_blend_skinning(rest, &self.skin, &m)
    }
}

/// `v' = Σ_j w_j M_j v` for every vertex.
pub fn linear_blend_skinning(rest: &[Vec3], skin: &SkinWeights, skinning: &[Mat4]) -> Vec<Vec3> {
    rest.iter()
        .enumerate()
        .map(|(v, p)| {
            skin.influences(v)
                .map(|(j, w)| w * skinning[j as usize].transform_point3(*p))
                .sum()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    fn chain() -> Skeleton {
        Skeleton {
            names: vec!["root".into(), "mid".into(), "tip".into()],
            parents: vec![None, Some(0), Some(1)],
            rest_local: vec![
                Transform::IDENTITY,
                Transform {
                    translation: Vec3::Y,
                    ..Default::default()
                },
                Transform {
                    translation: Vec3::Y,
                    ..Default::default()
                },
            ],
        }
    }

    #[test]
    fn fk_and_lbs_bend_a_chain() {
        let s = chain();
        s.validate("test").unwrap();
        let ib = s.inverse_bind();
        let mut pose = s.rest_local.clone();
        pose[1].rotation = Quat::from_rotation_z(std::f32::consts::FRAC_PI_2);
        let w = s.world_from_joint(&pose);
        // The tip swings from (0,2,0) to (−1,1,0).
        assert!((w[2].transform_point3(Vec3::ZERO) - Vec3::new(-1.0, 1.0, 0.0)).length() < 1e-5);
        let mut skin = SkinWeights::new();
        skin.push([(2, 1.0)], 0);
        skin.push([(1, 0.5), (0, 0.5)], 0);
        let out = linear_blend_skinning(
            &[Vec3::new(0.0, 2.0, 0.0), Vec3::new(0.0, 1.5, 0.0)],
            &skin,
            &s.skinning_matrices(&pose, &ib),
        );
        assert!((out[0] - Vec3::new(-1.0, 1.0, 0.0)).length() < 1e-5);
        // Half rigid with root (0,1.5,0), half with the rotated mid joint (−0.5,1,0).
        assert!((out[1] - Vec3::new(-0.25, 1.25, 0.0)).length() < 1e-5);
    }

    #[test]
    fn skin_weights_normalise_and_fallback() {
        let mut s = SkinWeights::new();
        s.push([(3, 2.0), (1, 2.0), (3, 0.0)], 0);
        s.push([(1, 0.0)], 7);
        let a: Vec<_> = s.influences(0).collect();
        assert_eq!(a, vec![(3, 0.5), (1, 0.5)]);
        assert_eq!(s.influences(1).collect::<Vec<_>>(), vec![(7, 1.0)]);
    }

    #[test]
    fn resample_30_to_20() {
        let frames = (0..31)
            .map(|i| {
                vec![Transform {
                    translation: Vec3::X * i as f32,
                    ..Default::default()
                }]
            })
            .collect();
        let c = Clip {
            name: "x".into(),
            fps: 30.0,
            frames,
        }
        .resample(20.0);
        assert_eq!(c.frame_count(), 21);
        assert!((c.frames[1][0].translation.x - 1.5).abs() < 1e-5);
        assert!((c.frames[20][0].translation.x - 30.0).abs() < 1e-4);
    }
}
