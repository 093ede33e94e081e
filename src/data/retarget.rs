//! Bandai takes on a procedural humanoid (`crate::characters`): its own skeleton, bone lengths and rest
//! pose (T, A or relaxed arms), the take's joints matched by name (the generator names its bones as the
//! Bandai skeleton does).
//!
//! Each matched bone turns in the world as the actor's bone turns away from the template bodies' bind
//! pose (A-pose, facing +Z), after a fixed turn that lays the humanoid's rest bone along the actor's bind
//! bone; so a T-posed humanoid stands in the actor's A-pose at the bind frame and every limb points where
//! the actor's points. Bones the actor lacks (tails, capes, hair) keep their rest under their parent. The
//! hips follow the actor's path, scaled by leg length as on the template bodies.

use glam::{Mat4, Quat, Vec3};

use super::body::{BANDAI_JOINTS, bind_pose};
use super::clips::normalize_clip;
use crate::error::{Error, Result};
use crate::math::Transform;
use crate::rig::{Clip, Skeleton};

/// The joint continuing a joint's chain: the bone it turns is the one towards this child.
fn chain_child(name: &str) -> Option<String> {
    let (base, side) = match name.rsplit_once('_') {
        Some((b, s)) if s == "L" || s == "R" => (b, Some(s)),
        _ => (name, None),
    };
    let child = match base {
        "Hips" => "Spine",
        "Spine" => "Chest",
        "Chest" => "Neck",
        "Neck" => "Head",
        "Shoulder" => "UpperArm",
        "UpperArm" => "LowerArm",
        "LowerArm" => "Hand",
        "UpperLeg" => "LowerLeg",
        "LowerLeg" => "Foot",
        "Foot" => "Toes",
        _ => return None,
    };
    Some(match side {
        Some(s) => format!("{child}_{s}"),
        None => child.to_string(),
    })
}

fn rotation(m: &Mat4) -> Quat {
    Quat::from_mat4(m).normalize()
}

fn position(m: &Mat4) -> Vec3 {
    m.w_axis.truncate()
}

/// Maps poses of the Bandai skeleton onto one humanoid's skeleton.
#[derive(Clone, Debug)]
pub struct HumanoidRetarget {
    target: Skeleton,
    source_len: usize,
    /// Per target joint: the Bandai joint it follows.
    source_of: Vec<Option<usize>>,
    /// Per target joint: its world rotation at the actor's bind pose (the fixed turn times its rest).
    bind_world: Vec<Quat>,
    /// Per Bandai joint: the inverse of its world rotation in the bind pose.
    source_bind_inv: Vec<Quat>,
    source: Skeleton,
    hips: usize,
    source_hips: usize,
    legs: [usize; 2],
    /// The humanoid's leg length over the actor's.
    path_scale: f32,
}

impl HumanoidRetarget {
    /// `source` is the Bandai skeleton, `reference` a standing frame of it (as for the template bodies).
    pub fn new(target: &Skeleton, source: &Skeleton, reference: &[Transform]) -> Result<Self> {
        let need = |s: &Skeleton, n: &str, what: &str| {
            s.find(n).ok_or_else(|| {
                Error::invalid(
                    what.to_string(),
                    format!("no joint '{n}': expected the Bandai joint names"),
                )
            })
        };
        for n in &BANDAI_JOINTS[1..] {
            need(target, n, "procedural humanoid")?;
            need(source, n, "Bandai skeleton")?;
        }
        let hips = need(target, "Hips", "procedural humanoid")?;
        if target.parents[hips].is_some() {
            return Err(Error::invalid(
                "procedural humanoid",
                "its Hips joint has a parent: expected the hips to be the root",
            ));
        }
        let bind = bind_pose(source, reference)?;
        let sw = source.world_from_joint(&bind);
        let tw = target.rest_world_from_joint();
        let source_of: Vec<Option<usize>> = target
            .names
            .iter()
            .map(|n| source.find(n).filter(|_| n != "joint_Root"))
            .collect();
        let mut align = vec![Quat::IDENTITY; target.len()];
        for j in 0..target.len() {
            let inherited = target.parents[j].map_or(Quat::IDENTITY, |p| align[p]);
            let bone = source_of[j]
                .zip(chain_child(&target.names[j]))
                .and_then(|(s, c)| {
                    let (tc, sc) = (target.find(&c)?, source.find(&c)?);
                    let dt = (position(&tw[tc]) - position(&tw[j])).normalize_or_zero();
                    let ds = (position(&sw[sc]) - position(&sw[s])).normalize_or_zero();
                    (dt != Vec3::ZERO && ds != Vec3::ZERO).then(|| Quat::from_rotation_arc(dt, ds))
                });
            align[j] = bone.unwrap_or(inherited);
        }
        let bind_world = (0..target.len())
            .map(|j| (align[j] * rotation(&tw[j])).normalize())
            .collect();
        let leg = |pose: &[Transform], s: &Skeleton| -> Result<f32> {
            let mut l = 0.0;
            for side in ["L", "R"] {
                for n in ["LowerLeg", "Foot"] {
                    l += pose[need(s, &format!("{n}_{side}"), "skeleton")?]
                        .translation
                        .length();
                }
            }
            Ok(l)
        };
        let (lt, ls) = (leg(&target.rest_local, target)?, leg(&bind, source)?);
        Ok(HumanoidRetarget {
            target: target.clone(),
            source_len: source.len(),
            source_of,
            bind_world,
            source_bind_inv: sw.iter().map(|m| rotation(m).inverse()).collect(),
            source: source.clone(),
            hips,
            source_hips: need(source, "Hips", "Bandai skeleton")?,
            legs: [
                need(target, "UpperLeg_L", "procedural humanoid")?,
                need(target, "UpperLeg_R", "procedural humanoid")?,
            ],
            path_scale: if ls > 1e-6 { lt / ls } else { 1.0 },
        })
    }

    /// One pose of the Bandai skeleton as the humanoid's local pose.
    pub fn pose(&self, frame: &[Transform]) -> Vec<Transform> {
        let sw = self.source.world_from_joint(frame);
        let n = self.target.len();
        let mut world = vec![Quat::IDENTITY; n];
        let mut out = Vec::with_capacity(n);
        for j in 0..n {
            let rest = self.target.rest_local[j];
            let parent = self.target.parents[j].map(|p| world[p]);
            world[j] = match self.source_of[j] {
                Some(s) => {
                    (rotation(&sw[s]) * self.source_bind_inv[s] * self.bind_world[j]).normalize()
                }
                None => (parent.unwrap_or(Quat::IDENTITY) * rest.rotation).normalize(),
            };
            out.push(Transform {
                translation: if j == self.hips {
                    position(&sw[self.source_hips]) * self.path_scale
                } else {
                    rest.translation
                },
                rotation: parent.map_or(world[j], |p| (p.inverse() * world[j]).normalize()),
                scale: Vec3::ONE,
            });
        }
        out
    }

    /// A take's clip (or a window of it) on the humanoid, facing +Z and starting above the origin.
    pub fn clip(&self, clip: &Clip) -> Result<Clip> {
        if clip.frames.iter().any(|f| f.len() != self.source_len) {
            return Err(Error::invalid(
                format!("clip '{}'", clip.name),
                format!(
                    "expected {} joints per frame (the Bandai skeleton)",
                    self.source_len
                ),
            ));
        }
        let c = Clip {
            name: clip.name.clone(),
            fps: clip.fps,
            frames: clip.frames.iter().map(|f| self.pose(f)).collect(),
        };
        Ok(normalize_clip(
            &self.target,
            &c,
            self.hips,
            self.legs[0],
            self.legs[1],
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::characters::{Kind, Options, generate};

    /// A Bandai-named skeleton standing about 1.7 high, its joints' local axes turned every which way
    /// (the archives' joint frames differ from joint to joint).
    fn actor() -> (Skeleton, Vec<Transform>) {
        let offsets: [(&str, Option<&str>, Vec3); 22] = [
            ("joint_Root", None, Vec3::ZERO),
            ("Hips", Some("joint_Root"), Vec3::new(0.0, 0.95, 0.0)),
            ("Spine", Some("Hips"), Vec3::new(0.0, 0.12, 0.0)),
            ("Chest", Some("Spine"), Vec3::new(0.0, 0.2, 0.0)),
            ("Neck", Some("Chest"), Vec3::new(0.0, 0.22, 0.0)),
            ("Head", Some("Neck"), Vec3::new(0.0, 0.1, 0.0)),
            ("Shoulder_L", Some("Chest"), Vec3::new(0.04, 0.18, 0.0)),
            ("UpperArm_L", Some("Shoulder_L"), Vec3::new(0.14, 0.0, 0.0)),
            ("LowerArm_L", Some("UpperArm_L"), Vec3::new(0.27, 0.0, 0.0)),
            ("Hand_L", Some("LowerArm_L"), Vec3::new(0.25, 0.0, 0.0)),
            ("Shoulder_R", Some("Chest"), Vec3::new(-0.04, 0.18, 0.0)),
            ("UpperArm_R", Some("Shoulder_R"), Vec3::new(-0.14, 0.0, 0.0)),
            ("LowerArm_R", Some("UpperArm_R"), Vec3::new(-0.27, 0.0, 0.0)),
            ("Hand_R", Some("LowerArm_R"), Vec3::new(-0.25, 0.0, 0.0)),
            ("UpperLeg_L", Some("Hips"), Vec3::new(0.09, -0.05, 0.0)),
            ("LowerLeg_L", Some("UpperLeg_L"), Vec3::new(0.0, -0.42, 0.0)),
            ("Foot_L", Some("LowerLeg_L"), Vec3::new(0.0, -0.4, 0.0)),
            ("Toes_L", Some("Foot_L"), Vec3::new(0.0, -0.05, 0.12)),
            ("UpperLeg_R", Some("Hips"), Vec3::new(-0.09, -0.05, 0.0)),
            ("LowerLeg_R", Some("UpperLeg_R"), Vec3::new(0.0, -0.42, 0.0)),
            ("Foot_R", Some("LowerLeg_R"), Vec3::new(0.0, -0.4, 0.0)),
            ("Toes_R", Some("Foot_R"), Vec3::new(0.0, -0.05, 0.12)),
        ];
        let names: Vec<String> = offsets.iter().map(|o| o.0.to_string()).collect();
        let parents = offsets
            .iter()
            .map(|o| o.1.map(|p| names.iter().position(|n| n == p).unwrap()))
            .collect();
        // Rest local rotations: arbitrary joint frames; offsets are given in the parent's world axes
        // at rest, so each is turned into its parent's frame.
        let frames: Vec<Quat> = (0..22)
            .map(|j| Quat::from_euler(glam::EulerRot::XYZ, 0.3 * j as f32, -0.2 * j as f32, 0.1))
            .collect();
        let mut sk = Skeleton {
            names,
            parents,
            rest_local: Vec::new(),
        };
        sk.rest_local = (0..22)
            .map(|j| {
                let (rot, t) = match sk.parents[j] {
                    Some(p) => (
                        frames[p].inverse() * frames[j],
                        frames[p].inverse() * offsets[j].2,
                    ),
                    None => (frames[j], offsets[j].2),
                };
                Transform {
                    translation: t,
                    rotation: rot,
                    scale: Vec3::ONE,
                }
            })
            .collect();
        let rest = sk.rest_local.clone();
        (sk, rest)
    }

    fn bone(sk: &Skeleton, pose: &[Transform], a: &str, b: &str) -> Vec3 {
        let w = sk.world_from_joint(pose);
        let (a, b) = (sk.find(a).unwrap(), sk.find(b).unwrap());
        (position(&w[b]) - position(&w[a])).normalize()
    }

    #[test]
    fn every_limb_points_where_the_actors_points_whatever_the_rest_pose() {
        let (actor, reference) = actor();
        let mut rng = crate::math::Rng(5);
        let mut poses_seen = std::collections::BTreeSet::new();
        for seed in 0..12 {
            let p = generate(
                seed,
                &Options {
                    kind: Some(Kind::Humanoid),
                    vertices: Some(800),
                },
            )
            .expect("builds");
            poses_seen.insert(format!("{:?}", p.pose));
            let target = &p.character.rig.as_ref().expect("rigged").skeleton;
            let r = HumanoidRetarget::new(target, &actor, &reference).expect("retargets");
            // Random turns at every joint of the actor.
            let frame: Vec<Transform> = reference
                .iter()
                .enumerate()
                .map(|(j, t)| {
                    let axis = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5)
                        .normalize_or(Vec3::X);
                    let turn = if j == 0 { 0.0 } else { rng.range(-1.0, 1.0) };
                    Transform {
                        rotation: (t.rotation * Quat::from_axis_angle(axis, turn)).normalize(),
                        ..*t
                    }
                })
                .collect();
            let posed = r.pose(&frame);
            for (a, b) in [
                ("UpperArm_L", "LowerArm_L"),
                ("LowerArm_R", "Hand_R"),
                ("UpperLeg_L", "LowerLeg_L"),
                ("LowerLeg_R", "Foot_R"),
                ("Hips", "Spine"),
                ("Chest", "Neck"),
            ] {
                let (s, t) = (bone(&actor, &frame, a, b), bone(target, &posed, a, b));
                assert!(
                    s.dot(t) > 0.995,
                    "seed {seed} ({:?} rest): {a}→{b} points {t}, the actor's {s}",
                    p.pose
                );
            }
            // Bone lengths are the humanoid's own.
            let rest_len = target.rest_local[target.find("LowerArm_L").unwrap()]
                .translation
                .length();
            assert!(
                (posed[target.find("LowerArm_L").unwrap()]
                    .translation
                    .length()
                    - rest_len)
                    .abs()
                    < 1e-6
            );
        }
        assert!(
            poses_seen.len() >= 2,
            "the seeds cover more than one rest pose: {poses_seen:?}"
        );
    }

    #[test]
    fn a_skeleton_without_the_bandai_names_is_refused() {
        let (actor, reference) = actor();
        let mut other = actor.clone();
        other.names[7] = "upperarm_l".into();
        let e = HumanoidRetarget::new(&other, &actor, &reference).unwrap_err();
        assert!(e.to_string().contains("UpperArm_L"), "{e}");
    }
}
