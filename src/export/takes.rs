//! Takes exported on the bones the artist chose: a rigged character's own skeleton (each take fitted onto
//! its joints) or the named handle-bone tree, with the first take also as BVH on the same bones if asked.
//! The app and `tapmo animate` both export through here.

use std::path::Path;

use super::{
    BoneTree, ExportOptions, NamedMotion, SkeletonFit, clip_on_skeleton, export_glb_takes,
    export_skeletal_glb,
};
use crate::error::{Result, write_atomic};
use crate::mesh::Mesh;
use crate::motion::HandleRig;
use crate::rig::SkeletalRig;

/// What an export of takes wrote.
#[derive(Clone, Copy, Debug, Default)]
pub struct TakesReport {
    pub bytes: usize,
    /// On the character's own skeleton: the worst take's mean and the largest vertex error.
    pub fit: Option<SkeletonFit>,
    /// Joints of the BVH written, if one was.
    pub bvh_joints: Option<usize>,
}

/// Writes `takes` to the GLB `path` on `onto`'s skeleton (when given) or on the handle bones, and the
/// first take to the BVH `bvh` (metres) on the same bones; each file atomically.
pub fn export_takes(
    path: &Path,
    mesh: &Mesh,
    rig: &HandleRig,
    takes: &[NamedMotion<'_>],
    onto: Option<&SkeletalRig>,
    bvh: Option<&Path>,
) -> Result<TakesReport> {
    let mut report = TakesReport::default();
    let bvh_bones = match onto {
        Some(skeletal) => {
            let mut clips = Vec::with_capacity(takes.len());
            let mut worst = SkeletonFit::default();
            for t in takes {
                let (clip, fit) =
                    clip_on_skeleton(&mesh.positions, skeletal, rig, t.motion, t.name)?;
                worst.mean = worst.mean.max(fit.mean);
                worst.max = worst.max.max(fit.max);
                clips.push(clip);
            }
            report.fit = Some(worst);
            report.bytes = export_skeletal_glb(path, mesh, skeletal, &clips)?;
            clips
                .first()
                .filter(|_| bvh.is_some())
                .map(|c| crate::rig::bvh::without_scale(&skeletal.skeleton, c))
        }
        None => {
            report.bytes =
                export_glb_takes(path, mesh, rig, takes, &ExportOptions::default())?.bytes;
            takes.first().filter(|_| bvh.is_some()).map(|t| {
                BoneTree::new(&mesh.positions, rig).skeleton_and_clip(rig, t.motion, t.name)
            })
        }
    };
    if let (Some(p), Some((skeleton, clip))) = (bvh, bvh_bones) {
        let text = crate::rig::bvh::write_bvh(&skeleton, &clip, 1.0);
        write_atomic(p, text.as_bytes())?;
        report.bvh_joints = Some(skeleton.len());
    }
    Ok(report)
}
