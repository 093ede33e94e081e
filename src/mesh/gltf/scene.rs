//! The scene graph (each reachable node's world transform and parent, depth-first with parents first)
//! and the skeleton it holds: every joint of a skin used in the scene, plus their ancestors.

use glam::{Mat4, Quat};
use std::collections::HashMap;
use std::path::Path;

use super::fmt_err;
use crate::error::Result;
use crate::math::Transform;
use crate::rig::Skeleton;

pub(super) struct SceneGraph {
    pub world: Vec<Mat4>,
    pub parent: Vec<Option<usize>>,
    /// Depth-first, parents first.
    pub order: Vec<usize>,
    /// Whether the scene reaches the node.
    pub seen: Vec<bool>,
}

/// Every node reachable from the default scene (or the first, or the parentless nodes); a node met twice
/// is an error, as the graph must be a tree.
pub(super) fn scene_graph(path: &Path, doc: &gltf::Document) -> Result<SceneGraph> {
    let roots: Vec<gltf::Node> = match doc.default_scene().or_else(|| doc.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            let children: std::collections::HashSet<usize> = doc
                .nodes()
                .flat_map(|n| n.children().map(|c| c.index()).collect::<Vec<_>>())
                .collect();
            doc.nodes()
                .filter(|n| !children.contains(&n.index()))
                .collect()
        }
    };
    let node_count = doc.nodes().len();
    let mut world = vec![Mat4::IDENTITY; node_count];
    let mut parent: Vec<Option<usize>> = vec![None; node_count];
    let mut order = Vec::new(); // depth-first, parents first
    let mut seen = vec![false; node_count];
    let mut stack: Vec<(gltf::Node, Option<usize>)> =
        roots.iter().rev().map(|n| (n.clone(), None)).collect();
    while let Some((node, p)) = stack.pop() {
        let i = node.index();
        if seen[i] {
            return Err(fmt_err(
                path,
                format!("node {i}"),
                "appears twice in the scene graph: expected a tree",
            ));
        }
        seen[i] = true;
        parent[i] = p;
        world[i] = p.map(|p| world[p]).unwrap_or(Mat4::IDENTITY)
            * Mat4::from_cols_array_2d(&node.transform().matrix());
        order.push(i);
        for c in node.children().collect::<Vec<_>>().into_iter().rev() {
            stack.push((c, Some(i)));
        }
    }

    Ok(SceneGraph {
        world,
        parent,
        order,
        seen,
    })
}

/// The skeleton of the scene's skins in scene order, and the joint index of each of its nodes.
pub(super) fn skeleton(
    path: &Path,
    doc: &gltf::Document,
    graph: &SceneGraph,
) -> Result<(Skeleton, HashMap<usize, usize>)> {
    let (parent, order, seen) = (&graph.parent, &graph.order, &graph.seen);
    let node_count = seen.len();
    let nodes: Vec<gltf::Node> = doc.nodes().collect();
    let mut in_skeleton = vec![false; node_count];
    for &i in order {
        if let Some(skin) = doc.nodes().nth(i).and_then(|n| n.skin()) {
            for j in skin.joints() {
                let mut k = Some(j.index());
                while let Some(x) = k {
                    if !seen[x] {
                        return Err(fmt_err(
                            path,
                            format!("skin {}", skin.index()),
                            format!("joint node {x} is not in the scene"),
                        ));
                    }
                    if in_skeleton[x] {
                        break;
                    }
                    in_skeleton[x] = true;
                    k = parent[x];
                }
            }
        }
    }
    let skel_nodes: Vec<usize> = order.iter().copied().filter(|&i| in_skeleton[i]).collect();
    let joint_of_node: HashMap<usize, usize> = skel_nodes
        .iter()
        .enumerate()
        .map(|(j, &n)| (n, j))
        .collect();
    let skeleton = Skeleton {
        names: skel_nodes
            .iter()
            .map(|&n| {
                nodes[n]
                    .name()
                    .map(str::to_string)
                    .unwrap_or_else(|| format!("node{n}"))
            })
            .collect(),
        parents: skel_nodes
            .iter()
            .map(|&n| parent[n].and_then(|p| joint_of_node.get(&p).copied()))
            .collect(),
        rest_local: skel_nodes
            .iter()
            .map(|&n| {
                let (t, r, s) = nodes[n].transform().decomposed();
                Transform {
                    translation: t.into(),
                    rotation: Quat::from_array(r).normalize(),
                    scale: s.into(),
                }
            })
            .collect(),
    };
    Ok((skeleton, joint_of_node))
}
