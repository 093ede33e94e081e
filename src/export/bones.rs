//! The bone tree an export writes for a handle rig: what an animator sees in Blender instead of a flat row
//! of handles under one root.
//!
//! Bones are parented down the maximum spanning tree of the handles' overlaps (the joints of
//! [`crate::motion::Articulation`]), from handle 0 under the `root` joint that carries the global motion.
//! Each bone's head is the pivot it shares with its parent (a shoulder, a knee), handle 0's its centre, so
//! the armature looks like a skeleton. Names come from the handles' canonical slots (`hips`,
//! `upper_arm.L`, …); free handles keep their neutral name. Rest rotations are identity, so a bone's
//! world transform at a frame is `W_k ∘ T(head_k)` with `W_k = G ∘ L_k` the handle's own rigid motion,
//! and the skin (`world_k · bind_k⁻¹ = W_k`) drives the mesh exactly as the app does.

use glam::Vec3;

use crate::math::{Rigid, Transform};
use crate::motion::{Articulation, HandleFrame, HandleMotion, HandleRig};
use crate::rig::{Clip, Skeleton};

/// Names no bone may take (the mesh node and the root joint).
const RESERVED: [&str; 2] = ["root", "mesh"];

#[derive(Clone, Debug)]
pub struct BoneTree {
    /// One bone per handle, unique.
    pub names: Vec<String>,
    /// Each bone's parent bone; `None` = the root joint (handle 0 only).
    pub parent: Vec<Option<usize>>,
    /// Each bone's head in rest space.
    pub head: Vec<Vec3>,
    /// The root joint's rest position (handle 0's centre).
    pub root: Vec3,
}

impl BoneTree {
    /// The tree of `rig` over its rest vertices `rest`.
    pub fn new(rest: &[Vec3], rig: &HandleRig) -> Self {
        let k = rig.handle_count();
        let links = Articulation::new(rest, rig).tree();
        let root = rig.handles.first().copied().unwrap_or(Vec3::ZERO);
        let mut parent = vec![None; k];
        let mut head = rig.handles.clone();
        for h in 1..k {
            match links[h] {
                Some((p, pivot)) => {
                    parent[h] = Some(p);
                    head[h] = pivot;
                }
                // A handle that shares no vertex with the others (a separate prop) hangs off handle 0.
                None => parent[h] = Some(0),
            }
        }
        Self {
            names: bone_names(rig),
            parent,
            head,
            root,
        }
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// World transforms of the root joint and of every bone at `frame`.
    pub fn world(&self, rig: &HandleRig, frame: &HandleFrame) -> (Rigid, Vec<Rigid>) {
        let g = frame.global(self.root);
        let root = Rigid {
            rotation: g.rotation,
            translation: g.apply(self.root),
        };
        let bones = frame
            .world_rigids(&rig.handles)
            .iter()
            .zip(&self.head)
            .map(|(w, head)| Rigid {
                rotation: w.rotation,
                translation: w.apply(*head),
            })
            .collect();
        (root, bones)
    }

    /// Local transforms (relative to the parent joint) of the root joint and of every bone at `frame`.
    pub fn local(&self, rig: &HandleRig, frame: &HandleFrame) -> (Rigid, Vec<Rigid>) {
        let (root, world) = self.world(rig, frame);
        let local = (0..self.len())
            .map(|b| {
                let parent = self.parent[b].map_or(&root, |p| &world[p]);
                parent.inverse().then_after(&world[b])
            })
            .collect();
        (root, local)
    }

    /// The tree as a skeleton (joint 0 the root, joint b + 1 bone b) and `motion` as its clip: what a
    /// BVH of the handle bones holds. Bones keep translation keys (handles are free to slide).
    pub fn skeleton_and_clip(
        &self,
        rig: &HandleRig,
        motion: &HandleMotion,
        name: &str,
    ) -> (Skeleton, Clip) {
        let transform = |r: &Rigid| Transform {
            translation: r.translation,
            rotation: glam::Quat::from_mat3(&r.rotation).normalize(),
            scale: Vec3::ONE,
        };
        let mut names = vec!["root".to_string()];
        names.extend(self.names.iter().cloned());
        let mut parents = vec![None];
        parents.extend(self.parent.iter().map(|p| Some(p.map_or(0, |p| p + 1))));
        let mut rest_local = vec![Transform {
            translation: self.root,
            ..Transform::IDENTITY
        }];
        rest_local.extend(self.rest_local().into_iter().map(|t| Transform {
            translation: t,
            ..Transform::IDENTITY
        }));
        let frames = (0..motion.frame_count())
            .map(|f| {
                let (root, bones) = self.local(rig, &motion.frame(f));
                std::iter::once(&root)
                    .chain(&bones)
                    .map(transform)
                    .collect()
            })
            .collect();
        (
            Skeleton {
                names,
                parents,
                rest_local,
            },
            Clip {
                name: name.to_string(),
                fps: motion.fps,
                frames,
            },
        )
    }

    /// Each bone's rest translation relative to its parent joint.
    pub fn rest_local(&self) -> Vec<Vec3> {
        (0..self.len())
            .map(|b| self.head[b] - self.parent[b].map_or(self.root, |p| self.head[p]))
            .collect()
    }
}

/// Bone names for a rig's handles: a predicted handle `hNN.<slot>` is called after its slot (`h00.root`
/// is the `hips`), other names are kept; unique, and never `root` or `mesh`.
pub fn bone_names(rig: &HandleRig) -> Vec<String> {
    let wanted: Vec<String> = rig
        .names
        .iter()
        .enumerate()
        .map(|(h, n)| {
            let slot = n
                .strip_prefix('h')
                .and_then(|rest| rest.split_once('.'))
                .filter(|(digits, _)| digits.bytes().all(|c| c.is_ascii_digit()))
                .map(|(_, slot)| slot);
            match slot {
                Some("root") => "hips".to_string(),
                Some(s) if !s.is_empty() => s.to_string(),
                _ if n.is_empty() => format!("h{h:02}"),
                _ => n.clone(),
            }
        })
        .collect();
    unique(&wanted)
}

/// The names made unique with Blender's `.001` suffixes, `root` and `mesh` kept free.
pub fn unique(names: &[String]) -> Vec<String> {
    unique_from(names, RESERVED.iter().map(|s| s.to_string()).collect())
}

/// The names made unique among themselves (animation names: no name is reserved).
pub fn unique_among(names: &[String]) -> Vec<String> {
    unique_from(names, Default::default())
}

fn unique_from(names: &[String], mut seen: std::collections::HashSet<String>) -> Vec<String> {
    names
        .iter()
        .enumerate()
        .map(|(i, n)| {
            let base = if n.is_empty() {
                format!("handle{i}")
            } else {
                n.clone()
            };
            let mut name = base.clone();
            let mut c = 1;
            while !seen.insert(name.clone()) {
                name = format!("{base}.{c:03}");
                c += 1;
            }
            name
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig(names: &[&str]) -> HandleRig {
        HandleRig {
            names: names.iter().map(|s| s.to_string()).collect(),
            handles: vec![Vec3::ZERO; names.len()],
            weights: Vec::new(),
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        }
    }

    #[test]
    fn slot_names_become_bone_names() {
        let r = rig(&[
            "h00.root",
            "h05.upper_arm.L",
            "h18",
            "Spine",
            "h07.hand.L",
            "root",
            "",
        ]);
        assert_eq!(
            bone_names(&r),
            [
                "hips",
                "upper_arm.L",
                "h18",
                "Spine",
                "hand.L",
                "root.001",
                "h06"
            ]
        );
        let twice = rig(&["h01.spine", "spine"]);
        assert_eq!(bone_names(&twice), ["spine", "spine.001"]);
    }
}
