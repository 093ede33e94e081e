//! Skinning: a node's skin as skeleton joints with their rest-pose matrices, the joint an unskinned mesh
//! hangs from, and each vertex's influences and rest-pose matrix.

use glam::Mat4;
use std::collections::HashMap;
use std::path::Path;

use super::fmt_err;
use crate::error::Result;

/// A skin's joints as skeleton joints, with their skinning matrices in the rest pose.
pub(super) type SkinInfo = (Vec<usize>, Vec<Mat4>);
/// Each vertex's (skeleton joint, weight) pairs.
pub(super) type Influences = Vec<Vec<(u32, f32)>>;

/// The skin's joints (as skeleton joints) and their skinning matrices in the rest pose; `None` for an
/// unskinned node.
pub(super) fn rest_joint_matrices(
    path: &Path,
    node: &gltf::Node,
    buffers: &[Vec<u8>],
    joint_of_node: &HashMap<usize, usize>,
    rest_world: &[Mat4],
) -> Result<Option<SkinInfo>> {
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| d.as_slice());
    Ok(match node.skin() {
        Some(skin) => {
            let ibms: Vec<Mat4> = match skin.reader(get).read_inverse_bind_matrices() {
                Some(it) => it.map(|m| Mat4::from_cols_array_2d(&m)).collect(),
                None => vec![Mat4::IDENTITY; skin.joints().len()],
            };
            let joints: Vec<usize> = skin.joints().map(|j| joint_of_node[&j.index()]).collect();
            if ibms.len() < joints.len() {
                return Err(fmt_err(
                    path,
                    format!("skin {}", skin.index()),
                    "fewer inverse bind matrices than joints",
                ));
            }
            let mats: Vec<Mat4> = joints
                .iter()
                .zip(&ibms)
                .map(|(&j, ib)| rest_world[j] * *ib)
                .collect();
            Some((joints, mats))
        }
        None => None,
    })
}

/// The nearest skeleton joint at or above node `ni` (the first root when none is).
pub(super) fn rigid_attachment(
    ni: usize,
    parent: &[Option<usize>],
    joint_of_node: &HashMap<usize, usize>,
) -> usize {
    let mut k = Some(ni);
    let mut found = 0;
    while let Some(x) = k {
        if let Some(&j) = joint_of_node.get(&x) {
            found = j;
            break;
        }
        k = parent[x];
    }
    found
}

/// Per-vertex influences in skeleton joints, and the rest-pose matrix of each vertex: blended from the
/// skin, or the node's world transform (then bound wholly to `attach` when there is a skeleton).
#[allow(clippy::too_many_arguments)] // one primitive's reader and its node's skinning, as the loop has them
pub(super) fn influences<'a, 's, F>(
    path: &Path,
    element: &str,
    reader: &gltf::mesh::Reader<'a, 's, F>,
    n: usize,
    node_world: Mat4,
    skin_info: &Option<SkinInfo>,
    has_skeleton: bool,
    attach: usize,
) -> Result<(Influences, Vec<Mat4>)>
where
    F: Clone + Fn(gltf::Buffer<'a>) -> Option<&'s [u8]>,
{
    let mut influences: Vec<Vec<(u32, f32)>> = vec![Vec::new(); n];
    let mut vertex_mats: Vec<Mat4> = vec![node_world; n];
    if let Some((joints, mats)) = skin_info {
        let mut set = 0;
        while let (Some(js), Some(ws)) = (reader.read_joints(set), reader.read_weights(set)) {
            for (v, (j, w)) in js.into_u16().zip(ws.into_f32()).enumerate().take(n) {
                for (jj, ww) in j.iter().zip(w) {
                    if ww > 0.0 {
                        let Some(&sj) = joints.get(*jj as usize) else {
                            return Err(fmt_err(
                                path,
                                format!("{element}, JOINTS_{set} vertex {v}"),
                                format!(
                                    "joint {jj} out of range: the skin has {} joints",
                                    joints.len()
                                ),
                            ));
                        };
                        influences[v].push((sj as u32, ww));
                    }
                }
            }
            set += 1;
        }
        if set == 0 {
            return Err(fmt_err(
                path,
                element,
                "skinned but has no JOINTS_0/WEIGHTS_0",
            ));
        }
        let skin_index: HashMap<usize, usize> =
            joints.iter().enumerate().map(|(i, &j)| (j, i)).collect();
        for v in 0..n {
            let sum: f32 = influences[v].iter().map(|x| x.1).sum();
            if sum > 0.0 {
                vertex_mats[v] = influences[v].iter().fold(Mat4::ZERO, |acc, (j, w)| {
                    acc + mats[skin_index[&(*j as usize)]] * (*w / sum)
                });
            }
        }
    } else if has_skeleton {
        influences
            .iter_mut()
            .for_each(|i| i.push((attach as u32, 1.0)));
    }
    Ok((influences, vertex_mats))
}
