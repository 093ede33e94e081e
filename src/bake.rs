//! `bake`: turn a rigged, animated character into handles + a handle motion, with no learning.
//!
//! Handles come from the character's own skinning: joints with the least total weight merge into their
//! parents until at most K groups remain. Handle 0 is the root group, whose representative is the first joint
//! from the top that carries weight or branches (so an empty "Armature → Root" chain does not become a
//! handle that moves nothing). The clip is posed with the skeleton and converted with [`fit`].

use glam::{Mat4, Vec3};

use crate::error::{Error, Result};
use crate::mesh::Character;
use crate::motion::{
    FitOptions, HandleMotion, HandleRig, drive_motion, fit, mean_vertex_distance, torn_edges,
};
use crate::rig::{Clip, SkeletalRig, Skeleton, linear_blend_skinning};

#[derive(Clone, Copy, Debug)]
pub struct BakeOptions {
    pub max_handles: usize,
    pub fit: FitOptions,
}

impl Default for BakeOptions {
    fn default() -> Self {
        Self {
            max_handles: 30,
            fit: FitOptions::default(),
        }
    }
}

/// Joints grouped into handles.
#[derive(Clone, Debug)]
pub struct JointGroups {
    /// For every joint, its handle.
    pub handle_of_joint: Vec<usize>,
    /// For every handle, its representative joint (the group's top joint).
    pub joint_of_handle: Vec<usize>,
}

/// Merges joints into at most `max_handles` groups, handle 0 = the root group.
pub fn group_joints(skeleton: &Skeleton, totals: &[f64], max_handles: usize) -> JointGroups {
    let n = skeleton.len();
    let max_handles = max_handles.max(1);
    let children: Vec<Vec<usize>> = (0..n).map(|j| skeleton.children(j).collect()).collect();
    let subtree = {
        let mut s = totals.to_vec();
        for j in (0..n).rev() {
            if let Some(p) = skeleton.parents[j] {
                let add = s[j];
                s[p] += add;
            }
        }
        s
    };
    // Root: the hips when a joint is named so (handle 0 should sit at the pelvis, not at a floor-level
    // "Root" bone that IK targets hang from); else the heaviest top-level subtree, then down through
    // weightless single-child joints.
    let total: f64 = totals.iter().sum();
    let named_hips = (0..n).find(|&j| {
        crate::rig::semantics::slot_of(&skeleton.names[j]) == Some(crate::rig::semantics::HIPS)
            && subtree[j] > 0.0
    });
    let root = named_hips.unwrap_or_else(|| {
        let mut r = (0..n)
            .filter(|&j| skeleton.parents[j].is_none())
            .max_by(|&a, &b| subtree[a].total_cmp(&subtree[b]))
            .unwrap_or(0);
        // Down from an (almost) weightless joint to the child that carries most of its subtree: this skips
        // "Armature" nodes and floor-level roots whose other children are weightless IK targets.
        while totals[r] <= 1e-3 * total.max(1e-12) {
            match children[r]
                .iter()
                .copied()
                .max_by(|&a, &b| subtree[a].total_cmp(&subtree[b]))
            {
                Some(c) if subtree[c] >= 0.5 * subtree[r] => r = c,
                _ => break,
            }
        }
        r
    });
    fn find(owner: &mut [usize], mut j: usize) -> usize {
        while owner[j] != j {
            owner[j] = owner[owner[j]];
            j = owner[j];
        }
        j
    }
    // The root's ancestors join its group; every other joint starts as its own group, and one whose parent
    // chain reaches only ancestors of the root merges into the root.
    let mut owner: Vec<usize> = (0..n).collect();
    let mut weight = totals.to_vec();
    let mut a = skeleton.parents[root];
    while let Some(p) = a {
        owner[p] = root;
        weight[root] += weight[p];
        weight[p] = 0.0;
        a = skeleton.parents[p];
    }
    let mut alive: Vec<usize> = (0..n).filter(|&j| owner[j] == j).collect();
    while alive.len() > max_handles {
        // The lightest group other than the root merges into its parent's group (ties: the deepest first).
        let depth = skeleton.depths();
        let Some(&light) = alive.iter().filter(|&&j| j != root).min_by(|&&a, &&b| {
            weight[a]
                .total_cmp(&weight[b])
                .then(depth[b].cmp(&depth[a]))
        }) else {
            break;
        };
        let target = match skeleton.parents[light] {
            Some(p) => find(&mut owner, p),
            None => root,
        };
        owner[light] = target;
        weight[target] += weight[light];
        alive.retain(|&j| j != light);
    }
    let mut reps: Vec<usize> = alive.into_iter().filter(|&j| j != root).collect();
    reps.sort_unstable();
    reps.insert(0, root);
    let handle_of_rep: std::collections::HashMap<usize, usize> =
        reps.iter().enumerate().map(|(h, &j)| (j, h)).collect();
    let handle_of_joint = (0..n)
        .map(|j| handle_of_rep[&find(&mut owner, j)])
        .collect();
    JointGroups {
        handle_of_joint,
        joint_of_handle: reps,
    }
}

/// Handles made from a skeleton's skinning (dense V×K weights and centroids).
pub fn handles_from_skin(
    rest: &[Vec3],
    rig: &SkeletalRig,
    max_handles: usize,
) -> (HandleRig, JointGroups) {
    let totals = rig.skin.joint_totals(rig.skeleton.len());
    let groups = group_joints(&rig.skeleton, &totals, max_handles);
    let k = groups.joint_of_handle.len();
    let mut weights = vec![0.0f32; rest.len() * k];
    for v in 0..rest.len().min(rig.skin.vertex_count()) {
        for (j, w) in rig.skin.influences(v) {
            weights[v * k + groups.handle_of_joint[j as usize]] += w;
        }
    }
    let handles = HandleRig::centroids(rest, &weights, k);
    let names = groups
        .joint_of_handle
        .iter()
        .map(|&j| rig.skeleton.names[j].clone())
        .collect();
    (
        HandleRig {
            names,
            handles,
            weights,
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        },
        groups,
    )
}

/// The result of baking one clip.
pub struct Baked {
    pub rig: HandleRig,
    pub groups: JointGroups,
    pub motion: HandleMotion,
    /// Vertices posed by the original skeleton, per frame.
    pub reference: Vec<Vec<Vec3>>,
    /// Mean vertex distance between handle-driven and skeleton-driven meshes, relative to the rest height.
    pub mean_error: f32,
    /// The worst frame's mean distance, relative to height.
    pub worst_frame_error: f32,
}

/// Poses every frame of `clip` with the skeleton.
pub fn pose_clip(rest: &[Vec3], rig: &SkeletalRig, clip: &Clip) -> Vec<Vec<Vec3>> {
    let ib: Vec<Mat4> = rig.skeleton.inverse_bind();
    (0..clip.frame_count())
        .map(|f| {
            linear_blend_skinning(
                rest,
                &rig.skin,
                &rig.skeleton.skinning_matrices(&clip.frames[f], &ib),
            )
        })
        .collect()
}

/// The clip `clip_name` of a rigged character, or its only clip when the name is `None`.
pub fn find_clip<'a>(character: &'a Character, clip_name: Option<&str>) -> Result<&'a Clip> {
    let rig = character.rig.as_ref().ok_or_else(|| {
        Error::invalid(
            "bake",
            "the file has no skeleton: bake needs a rigged, animated character",
        )
    })?;
    let clip = match clip_name {
        Some(name) => rig.clip(name)?,
        None => match rig.clips.as_slice() {
            [one] => one,
            [] => return Err(Error::invalid("bake", "the file has no animation clips")),
            many => {
                let names: Vec<&str> = many.iter().map(|c| c.name.as_str()).collect();
                return Err(Error::invalid(
                    "bake",
                    format!(
                        "the file has {} clips: pick one with --clip ({})",
                        many.len(),
                        names.join(", ")
                    ),
                ));
            }
        },
    };
    if clip.frame_count() == 0 {
        return Err(Error::invalid(
            format!("clip '{}'", clip.name),
            "has no frames",
        ));
    }
    Ok(clip)
}

pub fn bake(character: &Character, clip_name: &str, options: &BakeOptions) -> Result<Baked> {
    let clip = find_clip(character, Some(clip_name))?;
    let rig = character
        .rig
        .as_ref()
        .ok_or_else(|| Error::invalid("bake", "the file has no skeleton"))?;
    let rest = &character.mesh.positions;
    let (hrig, groups) = handles_from_skin(rest, rig, options.max_handles);
    let r = refit(character, clip, &hrig, options.fit)?;
    Ok(Baked {
        rig: hrig,
        groups,
        motion: r.motion,
        reference: r.reference,
        mean_error: r.mean_error,
        worst_frame_error: r.worst_frame_error,
    })
}

/// A rigged character's clip refitted through another handle rig (a predicted one, say): how well that
/// rig can hold the character's real poses.
pub struct Refit {
    pub motion: HandleMotion,
    /// Vertices posed by the original skeleton, per frame.
    pub reference: Vec<Vec<Vec3>>,
    /// Mean vertex distance, handle-driven against skeleton-driven, relative to the rest height.
    pub mean_error: f32,
    pub worst_frame_error: f32,
    /// Torn edges (`motion::torn_edges`) of the clip itself and of the refitted motion.
    pub torn_reference: f32,
    pub torn_fit: f32,
}

/// Fits `clip` (posed by the character's own skin) with `rig`'s handles.
pub fn refit(
    character: &Character,
    clip: &Clip,
    rig: &HandleRig,
    options: FitOptions,
) -> Result<Refit> {
    let skeletal = character
        .rig
        .as_ref()
        .ok_or_else(|| Error::invalid("bake", "the file has no skeleton"))?;
    let rest = &character.mesh.positions;
    rig.validate("handle rig", rest.len())?;
    let reference = pose_clip(rest, skeletal, clip);
    let motion = fit(rest, rig, &reference, clip.fps, options);
    let driven = drive_motion(rest, rig, &motion);
    let height = character.mesh.height().max(1e-12);
    let mean_error = mean_vertex_distance(&driven, &reference) / height;
    let worst_frame_error = driven
        .iter()
        .zip(&reference)
        .map(|(a, b)| mean_vertex_distance(std::slice::from_ref(a), std::slice::from_ref(b)))
        .fold(0.0, f32::max)
        / height;
    let edges = crate::motion::adapt::edges_of(&character.mesh.triangles);
    Ok(Refit {
        torn_reference: torn_edges(&edges, rest, &reference),
        torn_fit: torn_edges(&edges, rest, &driven),
        motion,
        reference,
        mean_error,
        worst_frame_error,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Transform;

    #[test]
    fn groups_skip_empty_root_chain_and_merge_light_joints() {
        // armature → root → hips → {spine → head, leg_l, leg_r}; armature and root carry no weight.
        let names = [
            "armature", "root", "hips", "spine", "head", "leg_l", "leg_r",
        ];
        let parents = [None, Some(0), Some(1), Some(2), Some(3), Some(2), Some(2)];
        let s = Skeleton {
            names: names.iter().map(|s| s.to_string()).collect(),
            parents: parents.to_vec(),
            rest_local: vec![Transform::IDENTITY; 7],
        };
        let totals = [0.0, 0.0, 10.0, 5.0, 1.0, 4.0, 4.0];
        let g = group_joints(&s, &totals, 4);
        assert_eq!(g.joint_of_handle[0], 2, "hips is the root handle");
        assert_eq!(g.joint_of_handle.len(), 4);
        assert_eq!(
            g.handle_of_joint[4], g.handle_of_joint[3],
            "the head (lightest) merged into the spine"
        );
        assert_eq!(g.handle_of_joint[0], 0);
        assert_eq!(g.handle_of_joint[1], 0);
    }
}
