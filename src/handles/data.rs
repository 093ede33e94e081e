//! Training and validation characters for the handle predictor: rigged Quaternius characters, welded and
//! normalised, with their ground-truth parts, root joint, canonical slots and a way to pose them.

use glam::{Mat4, Quat, Vec3};
use std::path::Path;

use super::graph::MeshGraph;
use super::semantics;
use crate::bake::group_joints;
use crate::error::Result;
use crate::math::Transform;
use crate::mesh::{Normalization, Topology};
use crate::rig::{SkeletalRig, SkinWeights, linear_blend_skinning};

/// Packs held out for validation (a split by pack: no character of these is ever trained on).
pub const VALIDATION_PACKS: &[&str] = &[
    "dinosaurs_pack",
    "mech_pack",
    "single_knight_pack",
    "cyberpunk_pack",
];
/// The cute fish are near-identical recolours: only these are used.
pub const FISH_KEPT: &[&str] = &["cute_fish_pack/Clownfish.glb", "cute_fish_pack/Shark.glb"];

pub struct Character {
    pub name: String,
    pub pack: String,
    pub humanoid: bool,
    pub topo: Topology,
    pub norm: Normalization,
    pub graph: MeshGraph,
    /// Ground-truth part (joint group, ≤ 30) of every graph vertex.
    pub parts: Vec<u32>,
    pub part_count: usize,
    /// Every vertex's ground-truth skin summed per part: `(part, weight)`, weights summing to 1.
    pub part_weights: Vec<Vec<(u32, f32)>>,
    /// The canonical slot of each part, where its joints name one (mapped skeletons only).
    pub part_slots: Vec<Option<u8>>,
    /// Canonical slot of every graph vertex, where its part has one (mapped skeletons only).
    pub slots: Option<Vec<Option<u8>>>,
    /// The root joint in normalised space.
    pub root: Vec3,
    pub root_joint: usize,
    pub rig: SkeletalRig,
    /// Skin over welded vertices.
    pub skin: SkinWeights,
    pub inverse_bind: Vec<Mat4>,
}

impl Character {
    /// Welded vertices posed by a local pose, normalised.
    pub fn pose(&self, local: &[Transform]) -> Vec<Vec3> {
        let m = self
            .rig
            .skeleton
            .skinning_matrices(local, &self.inverse_bind);
        let posed = linear_blend_skinning(&self.topo.positions, &self.skin, &m);
        self.norm.apply(&posed)
    }

    /// The same character bound in another rest pose (`local`, a pose of its skeleton): its mesh posed
    /// by its own skin becomes the rest mesh, renormalised; the skin, the parts and the slots stay, and
    /// the clips still pose it (their frames are whole joint poses).
    pub fn rebound(&self, local: Vec<Transform>, suffix: &str) -> Character {
        let m = self
            .rig
            .skeleton
            .skinning_matrices(&local, &self.inverse_bind);
        let mut topo = self.topo.clone();
        topo.positions = linear_blend_skinning(&self.topo.positions, &self.skin, &m);
        topo.normals = crate::mesh::Mesh::compute_normals(&topo.positions, &topo.triangles);
        let mut rig = self.rig.clone();
        rig.skeleton.rest_local = local;
        let norm = Normalization::from_points(&topo.positions);
        let graph = MeshGraph::build(&topo, &norm, usize::MAX, self.graph.max_neighbors);
        let root_world = rig.skeleton.rest_world_from_joint()[self.root_joint]
            .w_axis
            .truncate();
        Character {
            name: format!("{}{suffix}", self.name),
            pack: self.pack.clone(),
            humanoid: self.humanoid,
            root: norm.normalized_from_world(root_world),
            root_joint: self.root_joint,
            inverse_bind: rig.skeleton.inverse_bind(),
            topo,
            norm,
            graph,
            parts: self.parts.clone(),
            part_count: self.part_count,
            part_weights: self.part_weights.clone(),
            part_slots: self.part_slots.clone(),
            slots: self.slots.clone(),
            rig,
            skin: self.skin.clone(),
        }
    }

    /// A random pose: a clip frame, or the rest pose, with random rotations of some joints.
    pub fn random_pose(&self, rng: &mut Rng) -> Vec<Transform> {
        let sk = &self.rig.skeleton;
        let mut pose = if !self.rig.clips.is_empty() && rng.f32() < 0.7 {
            let clip = &self.rig.clips[rng.below(self.rig.clips.len())];
            clip.frames[rng.below(clip.frame_count())].clone()
        } else {
            sk.rest_local.clone()
        };
        for t in pose.iter_mut() {
            if rng.f32() < 0.3 {
                let axis = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5)
                    .normalize_or(Vec3::X);
                t.rotation =
                    (t.rotation * Quat::from_axis_angle(axis, (rng.f32() - 0.5) * 1.0)).normalize();
            }
        }
        pose
    }
}

pub use crate::math::Rng;

/// Loads one rigged character for training; `None` when it has no skeleton.
pub fn load_character(
    path: &Path,
    rel: &str,
    humanoid: bool,
    max_neighbors: usize,
) -> Result<Option<Character>> {
    let c = crate::mesh::load(path)?;
    let pack = rel.split('/').next().unwrap_or("");
    character_from(c, rel, pack, humanoid, max_neighbors)
}

/// Names of the variants [`arms_lowered`] makes end so.
pub const ARMS_LOWERED: &str = "~arms-lowered";

/// Every humanoid of `set` whose skeleton names both arms, re-bound with its arms lowered by a seeded
/// amount (`rest_pose::lowering_of`), as new characters named `<name>~arms-lowered`.
pub fn arms_lowered(set: &[Character]) -> Result<Vec<Character>> {
    let results = crate::parallel::split_over_cores(set.len(), |range| {
        let lowered: Vec<Character> = set[range]
            .iter()
            .filter(|c| c.humanoid)
            .filter_map(|c| {
                let local = super::rest_pose::arms_lowered(
                    &c.rig.skeleton,
                    super::rest_pose::lowering_of(&c.name),
                )?;
                Some(c.rebound(local, ARMS_LOWERED))
            })
            .collect();
        Ok(lowered)
    });
    gathered(results, "arms-lowered characters")
}

/// Procedural validation characters have seeds from here on; training ones stay below it.
pub const PROCEDURAL_VALIDATION_SEED: u64 = 1_000_000;

/// Procedural characters (`crate::characters`) of these seeds as training or validation characters,
/// at 1k–3.5k vertices, the size of the real characters (the network trains on the full graph). Seeds name them: `procedural/<kind>-<seed>`.
pub fn procedural(seeds: std::ops::Range<u64>, max_neighbors: usize) -> Result<Vec<Character>> {
    // Generation is the slow part of loading (≈ 1 s a character): one worker per core, seeds in order.
    let seeds: Vec<u64> = seeds.collect();
    let results = crate::parallel::split_over_cores(seeds.len(), |range| {
        let mut out = Vec::new();
        for &seed in &seeds[range] {
            out.extend(procedural_one(seed, max_neighbors)?);
        }
        Ok(out)
    });
    gathered(results, "procedural characters")
}

/// The characters each core made, in order; a core that panicked is an error naming `what`.
fn gathered(
    results: Vec<std::thread::Result<Result<Vec<Character>>>>,
    what: &str,
) -> Result<Vec<Character>> {
    let mut out = Vec::new();
    for r in results {
        let r = r.unwrap_or_else(|_| {
            Err(crate::error::Error::invalid(
                what,
                "a generator thread panicked",
            ))
        });
        out.extend(r?);
    }
    Ok(out)
}

fn procedural_one(seed: u64, max_neighbors: usize) -> Result<Option<Character>> {
    let mut rng = Rng(seed ^ 0x51_7E_D0);
    let options = crate::characters::Options {
        kind: None,
        vertices: Some(rng.range(1000.0, 3500.0) as usize),
    };
    let mut p = crate::characters::generate(seed, &options)?;
    let humanoid = p.kind == crate::characters::Kind::Humanoid;
    // Poses to train and score on: random 45° turns of every joint through the true skin.
    if let Some(rig) = p.character.rig.as_mut() {
        let clip = crate::characters::random_pose_clip(&rig.skeleton, seed, 24, 45f32.to_radians());
        rig.clips.push(clip);
    }
    let rel = format!("procedural/{}", p.name);
    character_from(p.character, &rel, "procedural", humanoid, max_neighbors)
}

/// Seeds of the varied template bodies (`data::body::Proportions::seeded`) held out of the predictor's
/// training start here; the motion cache's own bodies use seeds from 1.
pub const TEMPLATE_VALIDATION_SEED: u64 = 1_000_000;

/// Template bodies of the motion data (`crate::data::body`) as characters with their true skin: the slim
/// and heavy bodies (when `with_fixed`) and seeded bodies of varied proportions. Each poses with real
/// frames — `frames` of training takes retargeted to it, drawn across all of them — so the predictor learns
/// the arms raised, the legs bent and the torso turned, which random joint turns rarely make.
pub fn template_bodies(
    takes: &[crate::data::bandai::Take],
    reference: &crate::data::bandai::Take,
    with_fixed: bool,
    seeds: std::ops::Range<u64>,
    frames: usize,
    max_neighbors: usize,
) -> Result<Vec<Character>> {
    use crate::data::body::{BodyShape, Proportions, proportioned_body, retargeted_clip};
    use crate::data::cache::Split;
    let train: Vec<&crate::data::bandai::Take> = takes
        .iter()
        .filter(|t| Split::of_take(&t.id) == Split::Train && t.clip.frame_count() > 0)
        .collect();
    let mut shapes: Vec<Proportions> = Vec::new();
    if with_fixed {
        shapes.extend(BodyShape::ALL.iter().map(|s| s.proportions()));
    }
    shapes.extend(seeds.map(Proportions::seeded));
    let results = crate::parallel::split_over_cores(shapes.len(), |range| {
        let mut out = Vec::new();
        for (i, shape) in shapes[range.clone()].iter().enumerate() {
            let mut c = proportioned_body(&reference.skeleton, &reference.clip.frames[0], shape)?;
            let mut rng = Rng(0x7E_3A_11 ^ (range.start + i) as u64);
            if let Some(rig) = c.rig.as_mut() {
                let mut poses = Vec::with_capacity(frames);
                while poses.len() < frames && !train.is_empty() {
                    let t = train[rng.below(train.len())];
                    let f = rng.below(t.clip.frame_count());
                    let one = crate::rig::Clip {
                        name: t.id.clone(),
                        fps: t.clip.fps,
                        frames: t.clip.frames[f..=f].to_vec(),
                    };
                    // A frame the body's skeleton cannot take is skipped, not fatal.
                    if let Ok(r) = retargeted_clip(&rig.skeleton, &one) {
                        poses.extend(r.frames);
                    }
                }
                rig.clips.push(crate::rig::Clip {
                    name: "bandai-frames".into(),
                    fps: reference.clip.fps,
                    frames: poses,
                });
            }
            let rel = format!("template/{}", shape.id);
            out.extend(character_from(c, &rel, "template", true, max_neighbors)?);
        }
        Ok(out)
    });
    gathered(results, "template bodies")
}

/// A rigged character (loaded or made) for training; `None` when it has no skeleton.
pub fn character_from(
    c: crate::mesh::Character,
    rel: &str,
    pack: &str,
    humanoid: bool,
    max_neighbors: usize,
) -> Result<Option<Character>> {
    let Some(rig) = c.rig else { return Ok(None) };
    let topo = Topology::build(&c.mesh);
    // Welded skin: a welded vertex takes the weights of its first source vertex.
    let mut first = vec![usize::MAX; topo.vertex_count()];
    for (v, &w) in topo.welded_from_vertex.iter().enumerate() {
        if first[w as usize] == usize::MAX {
            first[w as usize] = v;
        }
    }
    let mut skin = SkinWeights::new();
    for &v in &first {
        skin.push(rig.skin.influences(v).collect::<Vec<_>>(), 0);
    }
    let norm = Normalization::from_points(&topo.positions);
    let graph = MeshGraph::build(&topo, &norm, usize::MAX, max_neighbors);
    let totals = skin.joint_totals(rig.skeleton.len());
    let groups = group_joints(&rig.skeleton, &totals, 30);
    let part_count = groups.joint_of_handle.len();
    let part_weights: Vec<Vec<(u32, f32)>> = (0..topo.vertex_count())
        .map(|v| {
            let mut acc: Vec<(u32, f32)> = Vec::new();
            for (j, w) in skin.influences(v) {
                let g = groups.handle_of_joint[j as usize] as u32;
                match acc.iter_mut().find(|(p, _)| *p == g) {
                    Some(e) => e.1 += w,
                    None => acc.push((g, w)),
                }
            }
            let sum: f32 = acc.iter().map(|e| e.1).sum();
            if sum > 0.0 {
                acc.iter_mut().for_each(|e| e.1 /= sum);
            } else {
                acc = vec![(0, 1.0)];
            }
            acc
        })
        .collect();
    let parts: Vec<u32> = part_weights
        .iter()
        .map(|acc| {
            acc.iter()
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map_or(0, |e| e.0)
        })
        .collect();
    // Slots: a vertex takes the slot of its heaviest joint, if that joint names a canonical part.
    let slots: Option<Vec<Option<u8>>> =
        semantics::skeleton_slots(&rig.skeleton.names).map(|joint_slots| {
            (0..topo.vertex_count())
                .map(|v| {
                    skin.influences(v)
                        .max_by(|a, b| a.1.total_cmp(&b.1))
                        .and_then(|(j, _)| joint_slots[j as usize])
                        .map(|s| s as u8)
                })
                .collect()
        });
    // A part's slot: the most common slot among its vertices.
    let part_slots: Vec<Option<u8>> = match &slots {
        Some(slots) => {
            let mut votes = vec![[0u32; semantics::SLOT_NAMES.len()]; part_count];
            for (v, s) in slots.iter().enumerate() {
                if let Some(s) = s {
                    votes[parts[v] as usize][*s as usize] += 1;
                }
            }
            votes
                .iter()
                .map(|vt| {
                    let (s, n) = vt.iter().enumerate().max_by_key(|e| *e.1)?;
                    (*n > 0).then_some(s as u8)
                })
                .collect()
        }
        None => vec![None; part_count],
    };
    // One part per slot: the slot's own bone first (not a bordering one), then the largest part; the others
    // lose the slot and train towards free handles, and their vertices leave the slot metric.
    let mut part_slots = part_slots;
    let mut size = vec![0usize; part_count];
    parts.iter().for_each(|&p| size[p as usize] += 1);
    let borders =
        |p: usize| semantics::borders_its_slot(&rig.skeleton.names[groups.joint_of_handle[p]]);
    for s in 0..semantics::SLOT_NAMES.len() as u8 {
        let holders: Vec<usize> = (0..part_count)
            .filter(|&p| part_slots[p] == Some(s))
            .collect();
        if let Some(&keep) = holders
            .iter()
            .min_by_key(|&&p| (borders(p), std::cmp::Reverse(size[p])))
        {
            holders
                .iter()
                .filter(|&&p| p != keep)
                .for_each(|&p| part_slots[p] = None);
        }
    }
    let slots = slots.map(|slots| {
        slots
            .iter()
            .zip(&parts)
            .map(|(s, &p)| s.filter(|&s| part_slots[p as usize] == Some(s)))
            .collect()
    });
    let rest_world = rig.skeleton.rest_world_from_joint();
    let root_joint = groups.joint_of_handle[0];
    let root = norm.normalized_from_world(rest_world[root_joint].w_axis.truncate());
    let inverse_bind = rig.skeleton.inverse_bind();
    Ok(Some(Character {
        name: rel.to_string(),
        pack: pack.to_string(),
        humanoid,
        topo,
        norm,
        graph,
        parts,
        part_count,
        part_weights,
        part_slots,
        slots,
        root,
        root_joint,
        rig,
        skin,
        inverse_bind,
    }))
}

/// The Quaternius characters with a skeleton, split by pack: `(train, validation)`. Unreadable files
/// (Draco-compressed) are reported and skipped.
pub fn load_quaternius(
    data: &Path,
    max_neighbors: usize,
) -> Result<(Vec<Character>, Vec<Character>)> {
    let q = data.join("quaternius");
    let manifest = crate::error::read_file(&q.join("manifest.tsv"))?;
    let text = String::from_utf8_lossy(&manifest);
    let (mut train, mut val) = (Vec::new(), Vec::new());
    for line in text.lines().skip(1) {
        let f: Vec<&str> = line.split('\t').collect();
        if f.len() < 2 {
            continue;
        }
        let rel = f[0];
        if rel.starts_with("cute_fish_pack/") && !FISH_KEPT.contains(&rel) {
            continue;
        }
        match load_character(&q.join(rel), rel, f[1] == "humanoid", max_neighbors) {
            Ok(Some(c)) => {
                if VALIDATION_PACKS.contains(&c.pack.as_str()) {
                    val.push(c);
                } else {
                    train.push(c);
                }
            }
            Ok(None) => {}
            Err(e) => tracing::warn!("skipped: {e}"),
        }
    }
    Ok((train, val))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::characters::{Kind, Options, generate};

    #[test]
    fn each_canonical_slot_is_one_part_and_the_clavicle_gets_its_own() {
        let options = Options {
            kind: Some(Kind::Humanoid),
            vertices: Some(1500),
        };
        let p = generate(7, &options).unwrap();
        let c = character_from(p.character, "procedural/h", "procedural", true, 12)
            .unwrap()
            .expect("a humanoid has a skeleton");
        let mut seen = [0usize; semantics::SLOT_NAMES.len()];
        c.part_slots
            .iter()
            .flatten()
            .for_each(|&s| seen[s as usize] += 1);
        assert!(seen.iter().all(|&n| n <= 1), "slots shared: {seen:?}");
        // The part whose vertices the clavicle holds has no slot; the upper arm's part has slot 5.
        let groups = group_joints(
            &c.rig.skeleton,
            &c.skin.joint_totals(c.rig.skeleton.len()),
            30,
        );
        let part_named = |name: &str| {
            (0..c.part_count)
                .find(|&p| c.rig.skeleton.names[groups.joint_of_handle[p]] == name)
                .expect(name)
        };
        assert_eq!(c.part_slots[part_named("UpperArm_L")], Some(5));
        assert_eq!(c.part_slots[part_named("Shoulder_L")], None);
        // The slot metric only counts vertices of the part holding the slot.
        let slots = c.slots.as_ref().expect("a mapped skeleton");
        for (v, s) in slots.iter().enumerate() {
            if let Some(s) = s {
                assert_eq!(c.part_slots[c.parts[v] as usize], Some(*s));
            }
        }
    }

    #[test]
    fn a_character_rebound_with_its_arms_lowered_moves_its_arms_only() {
        let options = Options {
            kind: Some(Kind::Humanoid),
            vertices: Some(1500),
        };
        let p = generate(11, &options).unwrap();
        let c = character_from(p.character, "procedural/h", "procedural", true, 12)
            .unwrap()
            .expect("a skeleton");
        // Re-bound in its own rest pose it is itself.
        let same = c.rebound(c.rig.skeleton.rest_local.clone(), "~same");
        let moved = |a: &Character, b: &Character, v: usize| {
            (a.topo.positions[v] - b.topo.positions[v]).length()
        };
        assert!((0..c.topo.vertex_count()).all(|v| moved(&c, &same, v) < 1e-4));
        assert!((same.root - c.root).length() < 1e-4);
        let local = super::super::rest_pose::arms_lowered(&c.rig.skeleton, 1.0).expect("arms");
        let low = c.rebound(local, ARMS_LOWERED);
        assert_eq!(low.name, "procedural/h~arms-lowered");
        assert_eq!(
            (low.part_count, low.graph.vertex_count()),
            (c.part_count, c.graph.vertex_count())
        );
        let slots = c.slots.as_ref().expect("mapped");
        let (mut hands, mut feet) = (Vec::new(), Vec::new());
        for (v, s) in slots.iter().enumerate() {
            match s {
                Some(7) | Some(10) => hands.push(moved(&c, &low, v)),
                Some(13) | Some(16) => feet.push(moved(&c, &low, v)),
                _ => {}
            }
        }
        let height = c
            .norm
            .world_from_normalized(glam::Vec3::Y)
            .distance(c.norm.world_from_normalized(glam::Vec3::ZERO));
        assert!(!hands.is_empty() && !feet.is_empty());
        assert!(feet.iter().all(|&d| d < 1e-4 * height), "a foot moved");
        // The generator's arms start anywhere from a T-pose to hanging: the hands come down or stay.
        let mean_y = |c: &Character| {
            let ys: Vec<f32> = (0..slots.len())
                .filter(|&v| matches!(slots[v], Some(7) | Some(10)))
                .map(|v| c.topo.positions[v].y)
                .collect();
            ys.iter().sum::<f32>() / ys.len() as f32
        };
        assert!(
            mean_y(&low) <= mean_y(&c) + 1e-3 * height,
            "the hands went up"
        );
        // Its clips still pose it: a clip frame gives the same mesh from either rest pose, up to blending.
        if let Some(f) = c.rig.clips.first().and_then(|cl| cl.frames.first()) {
            let (pa, pb) = (c.pose(f), low.pose(f));
            let worst = (0..pa.len())
                .map(|v| {
                    (c.norm.world_from_normalized(pa[v]) - low.norm.world_from_normalized(pb[v]))
                        .length()
                })
                .fold(0.0f32, f32::max);
            assert!(
                worst < 0.05 * height,
                "a clip frame poses the two differently by {worst}"
            );
        }
    }
}
