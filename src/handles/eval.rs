//! Validation metrics of the handle predictor on held-out characters.

use glam::Vec3;

use super::HandlePredictor;
use super::data::Character;
use super::graph::weights_to_welded;
use crate::bake::handles_from_skin;
use crate::motion::{FitOptions, HandleRig, drive_motion, fit, mean_vertex_distance};

#[derive(Clone, Debug, Default)]
pub struct CharacterMetrics {
    pub name: String,
    /// `procedural`, `template` or the Quaternius pack.
    pub pack: String,
    pub humanoid: bool,
    /// Root handle to root joint, % of height.
    pub root_distance: f32,
    /// The same, % of the largest extent (fairer for long animals: an Apatosaurus is 4.5 heights long).
    pub root_distance_extent: f32,
    /// The ground truth's own hips part's centre to the root joint, % of height: how near a handle
    /// centred on that part can come (`None` without a hips part). A dinosaur's root joint sits high on
    /// its back, or not on its hips.
    pub root_distance_gt: Option<f32>,
    /// Mean vertex error after fitting clip poses with the predicted weights, % of height.
    pub pose_fit: f32,
    /// The same with the ground-truth skinning's handles.
    pub pose_fit_gt: f32,
    /// The same with the skin `predict` makes (sharpened, smoothed, separate pieces bound).
    pub pose_fit_skin: f32,
    /// Torn edges (%) that refit adds to the poses' own.
    pub torn_skin: f32,
    /// The same fit with the whole mesh as one rigid piece (the floor any rig must beat).
    pub one_piece: f32,
    /// Vertex-weighted purity of the argmax handles against ground-truth parts.
    pub purity: f32,
    pub nmi: f32,
    /// Fraction of slot-labelled vertices whose argmax handle is their slot (mapped skeletons only).
    pub slot_agreement: Option<f32>,
    /// The same over the arms' slots alone (upper arms, forearms, hands): whether an arm follows its own
    /// handles or the chest's and the thighs'.
    pub arm_agreement: Option<f32>,
    /// Per canonical slot (`semantics::SLOT_NAMES`, the tail excluded), the share of its part's
    /// vertices whose argmax handle is the slot's; `None` where the character has no such part.
    pub per_slot: Vec<Option<f32>>,
    /// Per canonical slot as above, the share of its part's vertices whose argmax is each handle
    /// (empty where the character has no such part): where a part that its slot misses goes.
    pub per_slot_to: Vec<Vec<f32>>,
    /// Handles that are the argmax of at least 0.5 % of the vertices.
    pub handles_used: usize,
    /// Why the limbs were not laid along the surface (`handles::limbs`); `None` when they were or
    /// laying them is off.
    pub limbs_not_laid: Option<String>,
    /// Whether they were.
    pub limbs_laid: bool,
}

/// Evaluates on one character with up to `poses` clip frames (evenly spread over its clips).
pub fn evaluate(p: &HandlePredictor, c: &Character, poses: usize) -> CharacterMetrics {
    let k = p.config.handles;
    let (gw, _, limbs) = p.graph_weights(&c.graph);
    let w = weights_to_welded(&c.topo, &c.graph, &gw, k, 2);
    let rest = c.norm.apply(&c.topo.positions);
    let v = rest.len();
    let argmax: Vec<usize> = (0..v)
        .map(|i| {
            (0..k)
                .max_by(|&a, &b| w[i * k + a].total_cmp(&w[i * k + b]))
                .unwrap_or(0)
        })
        .collect();

    let handles = HandleRig::centroids(&rest, &w, k);
    let root_distance = (handles[0] - c.root).length() * 100.0;
    let root_distance_gt = c.slots.as_ref().and_then(|slots| {
        let hips: Vec<Vec3> = (slots.iter().zip(&rest))
            .filter(|(s, _)| **s == Some(0))
            .map(|(_, p)| *p)
            .collect();
        (!hips.is_empty())
            .then(|| (hips.iter().sum::<Vec3>() / hips.len() as f32 - c.root).length() * 100.0)
    });
    let (lo, hi) = rest
        .iter()
        .fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let root_distance_extent = root_distance / (hi - lo).max_element().max(1e-9);

    // Poses from the clips, normalised.
    let mut frames: Vec<Vec<Vec3>> = Vec::new();
    let total: usize = c.rig.clips.iter().map(|cl| cl.frame_count()).sum();
    if total > 0 {
        let stride = (total / poses.max(1)).max(1);
        let mut i = 0;
        for clip in &c.rig.clips {
            for f in &clip.frames {
                if i % stride == 0 && frames.len() < poses {
                    frames.push(c.pose(f));
                }
                i += 1;
            }
        }
    }
    let fit_error = |rig: &HandleRig| -> f32 {
        if frames.is_empty() {
            return 0.0;
        }
        let m = fit(&rest, rig, &frames, 20.0, FitOptions::default());
        mean_vertex_distance(&drive_motion(&rest, rig, &m), &frames) * 100.0
    };
    let fit_and_tear = |rig: &HandleRig| -> (f32, f32) {
        if frames.is_empty() {
            return (0.0, 0.0);
        }
        let m = fit(&rest, rig, &frames, 20.0, FitOptions::default());
        let driven = drive_motion(&rest, rig, &m);
        let edges = &c.topo.edges;
        (
            mean_vertex_distance(&driven, &frames) * 100.0,
            (crate::motion::torn_edges(edges, &rest, &driven)
                - crate::motion::torn_edges(edges, &rest, &frames))
            .max(0.0)
                * 100.0,
        )
    };
    let names = (0..k).map(|h| format!("h{h}")).collect();
    let pose_fit = fit_error(&HandleRig {
        names,
        handles: handles.clone(),
        weights: w.clone(),
        blend: None,
        chains: Vec::new(),
        skeleton_joints: Vec::new(),
        rest_turns: Vec::new(),
        twins: Vec::new(),
    });
    // The skin `predict` makes from the same output (sharpened, smoothed, chained, pieces bound), against the
    // same poses, with the torn edges its refit adds.
    let shipped = {
        let blend = HandleRig {
            names: (0..k).map(|h| format!("h{h}")).collect(),
            handles: handles.clone(),
            weights: w.clone(),
            blend: None,
            chains: Vec::new(),
            skeleton_joints: Vec::new(),
            rest_turns: Vec::new(),
            twins: Vec::new(),
        }
        .sharpened(p.config.sharpen);
        let mut rig = blend.clone();
        if let Some(skin) = p.smoothed_skin(&c.topo, &c.graph, &gw, &limbs) {
            rig.weights = skin;
            rig.blend = Some(blend.weights.clone());
        }
        if p.skin().chains {
            rig = super::chains::split_long_parts(&rest, rig, Default::default());
        }
        if let Some(options) = p.skin().pieces() {
            let topo = crate::mesh::Topology::build_from(&c.topo.positions, &c.topo.triangles);
            rig = super::pieces::rigid_pieces(&topo, rig, options).0;
        }
        rig
    };
    let (pose_fit_skin, torn_skin) = fit_and_tear(&shipped);
    let one_piece = fit_error(&HandleRig {
        names: vec!["all".into()],
        handles: vec![handles[0]],
        weights: vec![1.0; v],
        blend: None,
        chains: Vec::new(),
        skeleton_joints: Vec::new(),
        rest_turns: Vec::new(),
        twins: Vec::new(),
    });
    let (mut gt, _) = handles_from_skin(&rest, &welded_rig(c), 30);
    gt.handles = HandleRig::centroids(&rest, &gt.weights, gt.handle_count());
    let pose_fit_gt = fit_error(&gt);

    // Purity and NMI of argmax handles against parts.
    let parts = c.part_count.max(1);
    let mut joint = vec![0usize; k * parts];
    for i in 0..v {
        joint[argmax[i] * parts + c.parts[i] as usize] += 1;
    }
    let purity = (0..k)
        .map(|h| (0..parts).map(|q| joint[h * parts + q]).max().unwrap_or(0))
        .sum::<usize>() as f32
        / v.max(1) as f32;
    let nmi = nmi(&joint, k, parts, v);
    let agreement = |of: &dyn Fn(u8) -> bool| {
        c.slots.as_ref().and_then(|slots| {
            let (mut hit, mut n) = (0, 0);
            for (i, s) in slots.iter().enumerate() {
                if let Some(s) = s.filter(|&s| of(s)) {
                    n += 1;
                    if argmax[i] == s as usize {
                        hit += 1;
                    }
                }
            }
            (n > 0).then(|| hit as f32 / n as f32)
        })
    };
    let slot_agreement = agreement(&|_| true);
    let per_slot = (0..PER_SLOT as u8)
        .map(|slot| agreement(&|s| s == slot))
        .collect();
    let arm_agreement = agreement(&|s| (5..=10).contains(&s));
    let per_slot_to = (0..PER_SLOT as u8)
        .map(|slot| {
            let mut to = vec![0.0f32; k];
            if let Some(slots) = &c.slots {
                for (i, _) in slots.iter().enumerate().filter(|(_, s)| **s == Some(slot)) {
                    to[argmax[i]] += 1.0;
                }
            }
            let n: f32 = to.iter().sum();
            if n > 0.0 {
                to.iter_mut().for_each(|x| *x /= n);
                to
            } else {
                Vec::new()
            }
        })
        .collect();
    let mut count = vec![0usize; k];
    for &a in &argmax {
        count[a] += 1;
    }
    let handles_used = count
        .iter()
        .filter(|&&n| n as f32 >= 0.005 * v as f32)
        .count();
    CharacterMetrics {
        name: c.name.clone(),
        pack: c.pack.clone(),
        humanoid: c.humanoid,
        root_distance,
        root_distance_extent,
        root_distance_gt,
        pose_fit,
        pose_fit_gt,
        pose_fit_skin,
        torn_skin,
        one_piece,
        purity,
        nmi,
        slot_agreement,
        arm_agreement,
        per_slot,
        per_slot_to,
        handles_used,
        limbs_laid: !limbs.limbs.is_empty(),
        limbs_not_laid: limbs.not_laid,
    }
}

/// The character's skeletal rig with its skin over welded vertices (what `handles_from_skin` expects).
fn welded_rig(c: &Character) -> crate::rig::SkeletalRig {
    crate::rig::SkeletalRig {
        skeleton: c.rig.skeleton.clone(),
        skin: c.skin.clone(),
        clips: Vec::new(),
    }
}

fn nmi(joint: &[usize], a: usize, b: usize, n: usize) -> f32 {
    let n = n.max(1) as f64;
    let pa: Vec<f64> = (0..a)
        .map(|i| (0..b).map(|j| joint[i * b + j]).sum::<usize>() as f64 / n)
        .collect();
    let pb: Vec<f64> = (0..b)
        .map(|j| (0..a).map(|i| joint[i * b + j]).sum::<usize>() as f64 / n)
        .collect();
    let h = |p: &[f64]| {
        -p.iter()
            .filter(|&&x| x > 0.0)
            .map(|x| x * x.ln())
            .sum::<f64>()
    };
    let mut mi = 0.0;
    for i in 0..a {
        for j in 0..b {
            let pij = joint[i * b + j] as f64 / n;
            if pij > 0.0 {
                mi += pij * (pij / (pa[i] * pb[j])).ln();
            }
        }
    }
    let denom = ((h(&pa) + h(&pb)) / 2.0).max(1e-12);
    (mi / denom) as f32
}

/// The slots [`CharacterMetrics::per_slot`] covers: the torso's, the arms' and the legs'.
const PER_SLOT: usize = 17;

/// Each canonical slot's mean share of its part (over the characters that have the part), and how
/// many characters reach 0.8 on it (the rig-quality issue's goal is every slot at 0.8), and which
/// handles take the most of the rest.
pub fn slot_table(rows: &[CharacterMetrics]) -> String {
    let names = &crate::rig::semantics::SLOT_NAMES;
    let mut s = String::from(
        "| slot | mean share of its part | characters ≥ 0.8 | the rest mostly to (mean share) |\n|---|---|---|---|\n",
    );
    for slot in 0..PER_SLOT {
        let x: Vec<f32> = rows
            .iter()
            .filter_map(|r| r.per_slot.get(slot).copied().flatten())
            .collect();
        if x.is_empty() {
            continue;
        }
        // Mean over the characters with the part; the handles past the canonical slots as one.
        let mut to = vec![0.0f32; names.len() + 1];
        let with: Vec<&Vec<f32>> = (rows.iter())
            .filter_map(|r| r.per_slot_to.get(slot).filter(|t| !t.is_empty()))
            .collect();
        for t in &with {
            for (h, share) in t.iter().enumerate() {
                to[h.min(names.len())] += share / with.len() as f32;
            }
        }
        let mut order: Vec<usize> = (0..to.len()).filter(|&h| h != slot).collect();
        order.sort_by(|a, b| to[*b].total_cmp(&to[*a]));
        let rest: Vec<String> = (order.iter().take(3))
            .filter(|&&h| to[h] >= 0.01)
            .map(|&h| format!("{} {:.2}", names.get(h).unwrap_or(&"free handles"), to[h]))
            .collect();
        s += &format!(
            "| {} | {:.3} | {} of {} | {} |\n",
            names[slot],
            x.iter().sum::<f32>() / x.len() as f32,
            x.iter().filter(|&&a| a >= 0.8).count(),
            x.len(),
            rest.join(", ")
        );
    }
    s
}

/// Markdown table of metrics, with means over all, humanoid and other characters.
pub fn table(rows: &[CharacterMetrics]) -> String {
    let mut s = String::from(
        "| character | root dist (% h) | root dist (% extent) | GT hips part to root (% h) | pose fit pred (% h) | pose fit skin (% h) | torn added, skin (%) | pose fit GT (% h) | one rigid piece (% h) | purity | NMI | slot agreement | arm slots | handles used | limbs laid |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n",
    );
    let slot = |x: Option<f32>| x.map(|x| format!("{x:.3}")).unwrap_or_else(|| "—".into());
    let dist = |x: Option<f32>| x.map(|x| format!("{x:.2}")).unwrap_or_else(|| "—".into());
    for r in rows {
        s += &format!(
            "| {} | {:.2} | {:.2} | {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {} | {} |\n",
            r.name,
            r.root_distance,
            r.root_distance_extent,
            dist(r.root_distance_gt),
            r.pose_fit,
            r.pose_fit_skin,
            r.torn_skin,
            r.pose_fit_gt,
            r.one_piece,
            r.purity,
            r.nmi,
            slot(r.slot_agreement),
            slot(r.arm_agreement),
            r.handles_used,
            if r.limbs_laid { "yes" } else { "—" }
        );
    }
    let made = |r: &&CharacterMetrics| r.pack == "procedural" || r.pack == "template";
    // The re-bound variants have a group of their own, so the other groups compare with older tables.
    let lowered = |r: &&CharacterMetrics| r.name.ends_with(super::data::ARMS_LOWERED);
    let as_bound: Vec<&CharacterMetrics> = rows.iter().filter(|r| !lowered(r)).collect();
    let of = |f: &dyn Fn(&&CharacterMetrics) -> bool| {
        as_bound.iter().copied().filter(|r| f(r)).collect()
    };
    let groups: [(&str, Vec<&CharacterMetrics>); 7] = [
        ("all", as_bound.clone()),
        ("humanoid", of(&|r| r.humanoid)),
        ("other", of(&|r| !r.humanoid)),
        ("Quaternius", of(&|r| !made(r))),
        ("procedural", of(&|r| r.pack == "procedural")),
        ("template bodies", of(&|r| r.pack == "template")),
        ("arms lowered", rows.iter().filter(lowered).collect()),
    ];
    for (label, g) in groups {
        if g.is_empty() {
            continue;
        }
        let n = g.len() as f32;
        let mean = |f: &dyn Fn(&CharacterMetrics) -> f32| g.iter().map(|r| f(r)).sum::<f32>() / n;
        let mean_of = |f: &dyn Fn(&CharacterMetrics) -> Option<f32>| {
            let x: Vec<f32> = g.iter().filter_map(|r| f(r)).collect();
            (!x.is_empty()).then(|| x.iter().sum::<f32>() / x.len() as f32)
        };
        let median = |f: &dyn Fn(&CharacterMetrics) -> f32| {
            crate::math::median(g.iter().map(|r| f(r)).collect())
        };
        let median_of = |f: &dyn Fn(&CharacterMetrics) -> Option<f32>| {
            let x: Vec<f32> = g.iter().filter_map(|r| f(r)).collect();
            (!x.is_empty()).then(|| crate::math::median(x))
        };
        s += &format!(
            "| **median, {label} ({})** | {:.2} | {:.2} | {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | | | | |\n",
            g.len(),
            median(&|r| r.root_distance),
            median(&|r| r.root_distance_extent),
            dist(median_of(&|r| r.root_distance_gt)),
            median(&|r| r.pose_fit),
            median(&|r| r.pose_fit_skin),
            median(&|r| r.torn_skin),
            median(&|r| r.pose_fit_gt),
            median(&|r| r.one_piece),
            median(&|r| r.purity),
            median(&|r| r.nmi),
        );
        s += &format!(
            "| **mean, {label} ({})** | {:.2} | {:.2} | {} | {:.3} | {:.3} | {:.2} | {:.3} | {:.3} | {:.3} | {:.3} | {} | {} | {:.1} | {} |\n",
            g.len(),
            mean(&|r| r.root_distance),
            mean(&|r| r.root_distance_extent),
            dist(mean_of(&|r| r.root_distance_gt)),
            mean(&|r| r.pose_fit),
            mean(&|r| r.pose_fit_skin),
            mean(&|r| r.torn_skin),
            mean(&|r| r.pose_fit_gt),
            mean(&|r| r.one_piece),
            mean(&|r| r.purity),
            mean(&|r| r.nmi),
            slot(mean_of(&|r| r.slot_agreement)),
            slot(mean_of(&|r| r.arm_agreement)),
            mean(&|r| r.handles_used as f32),
            g.iter().filter(|r| r.limbs_laid).count()
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_slot_table_says_where_a_missed_part_goes() {
        // Two characters: the hips part half on the hips handle and half on the spine's, then all on
        // the left thigh's; the spine's on its own.
        let row = |hips: Vec<f32>| {
            let mut to = vec![Vec::new(); PER_SLOT];
            to[0] = hips;
            to[1] = vec![0.0, 1.0];
            let mut per_slot = vec![None; PER_SLOT];
            per_slot[0] = Some(to[0][0]);
            per_slot[1] = Some(1.0);
            CharacterMetrics {
                per_slot,
                per_slot_to: to,
                ..Default::default()
            }
        };
        let mut thigh = vec![0.0; 12];
        thigh[11] = 1.0;
        let t = slot_table(&[row(vec![0.5, 0.5]), row(thigh)]);
        assert!(
            t.contains("| hips | 0.250 | 0 of 2 | thigh.L 0.50, spine 0.25 |"),
            "{t}"
        );
        assert!(t.contains("| spine | 1.000 | 2 of 2 |  |"), "{t}");
    }
}
