//! `tapmo data report`: the report of a built cache.

use std::collections::BTreeMap;
use std::path::PathBuf;

use tapmo::data::cache::{Cache, Split};

#[derive(clap::Args)]
pub struct ReportArgs {
    pub cache: PathBuf,
}

pub fn run(a: ReportArgs) -> anyhow::Result<()> {
    let cache = Cache::open(&a.cache)?;
    outln!("{}", report_markdown(&cache).trim_end());
    outln!("{}", bends_markdown(&cache)?.trim_end());
    outln!("{}", facing_markdown(&cache)?.trim_end());
    Ok(())
}

/// Over the frames of `m`: how far the global transform's facing turns (degrees, summed), how far
/// the torso's handles' facing does, and the frame pairs.
fn facing_turns(
    m: &tapmo::motion::HandleMotion,
    rig: &tapmo::motion::HandleRig,
) -> (f64, f64, usize) {
    use glam::{Mat3, Vec2, Vec3};
    let facing = |m: Mat3| {
        let z = m * Vec3::Z;
        Vec2::new(z.x, z.z).normalize_or_zero()
    };
    let yaw = |f: Vec2| f.x.atan2(f.y);
    let turn = |a: f32, b: f32| {
        let d = (a - b).rem_euclid(std::f32::consts::TAU);
        d.min(std::f32::consts::TAU - d).to_degrees() as f64
    };
    let masses = tapmo::motion::canonical::handle_masses(rig);
    let (mut whole, mut torso, mut pairs) = (0.0, 0.0, 0);
    let mut last: Option<(f32, f32)> = None;
    for f in 0..m.frame_count() {
        let frame = m.frame(f);
        let world = frame.world_rigids(&rig.handles);
        let faced: Vec2 = (0..3.min(world.len()))
            .map(|h| masses[h] * facing(world[h].rotation))
            .sum();
        let now = (yaw(facing(frame.root_rotation)), yaw(faced));
        if let Some(before) = last {
            whole += turn(now.0, before.0);
            torso += turn(now.1, before.1);
            pairs += 1;
        }
        last = Some(now);
    }
    (whole, torso, pairs)
}

/// How much the global transform's facing turns from frame to frame on the training walks: the cache's
/// canonical split (the best rigid fit of every handle, by mass) against the torso's own facing (the
/// mean, by mass, of the hips', spine's and chest's handles' turns: their centres lie on one vertical
/// line, which leaves a fit of the centres alone no facing) — whether a torso-based global would be
/// the smoother to learn (`docs/EVAL.md`, session 41).
pub fn facing_markdown(cache: &Cache) -> anyhow::Result<String> {
    let (mut whole, mut torso, mut frames) = (0.0f64, 0.0f64, 0usize);
    let mut rigs = BTreeMap::new();
    for it in cache.items(Split::Train) {
        if it.take.split('_').nth(1) != Some("walk") {
            continue;
        }
        if !rigs.contains_key(&it.body) {
            rigs.insert(it.body.clone(), cache.body(&it.body)?.1.rig);
        }
        let (w, t, n) = facing_turns(&cache.motion(it), &rigs[&it.body]);
        (whole, torso, frames) = (whole + w, torso + t, frames + n);
    }
    let per = |x: f64| x / frames.max(1) as f64;
    Ok(format!(
        "\nfacing of the global transform on the training walks ({frames} frame pairs): it turns a mean {:.2}° per frame as split (every handle by mass), {:.2}° as the torso's handles face\n",
        per(whole),
        per(torso)
    ))
}

/// How far the training motions bend each joint of their bodies' rigs (`Articulation::weighted_bends`),
/// per source: the reference for the sampler's bend limit.
pub fn bends_markdown(cache: &Cache) -> anyhow::Result<String> {
    use std::fmt::Write as _;
    use tapmo::motion::articulate::{Articulation, weighted_quantile};
    let mut joints: BTreeMap<String, Articulation> = BTreeMap::new();
    let mut by_source: BTreeMap<String, Vec<(f32, f32)>> = BTreeMap::new();
    for it in cache.items(Split::Train) {
        if !joints.contains_key(&it.body) {
            let (_, body) = cache.body(&it.body)?;
            joints.insert(it.body.clone(), Articulation::new(&body.rest, &body.rig));
        }
        let bends = joints[&it.body].weighted_bends(&cache.motion(it));
        by_source
            .entry(it.source.clone())
            .or_default()
            .extend(bends);
    }
    let mut s = String::from(
        "\nbends of the training motions (how far a handle turns against its parent in the joint tree, \
         degrees, over frames and joints weighted by the vertices they share):\n",
    );
    for (src, mut b) in by_source {
        let q: Vec<String> = [0.5, 0.9, 0.95, 0.99, 0.999]
            .iter()
            .map(|&p| format!("p{} {:.0}", p * 100.0, weighted_quantile(&mut b, p)))
            .collect();
        let total: f32 = b.iter().map(|x| x.1).sum::<f32>().max(1e-9);
        let beyond: Vec<String> = [60.0f32, 75.0, 90.0, 120.0]
            .iter()
            .map(|&d| {
                let w: f32 = b.iter().filter(|x| x.0 > d).map(|x| x.1).sum();
                format!("{:.1} % beyond {d:.0}°", 100.0 * w / total)
            })
            .collect();
        let _ = writeln!(s, "  {src}: {}; {}", q.join(", "), beyond.join(", "));
    }
    Ok(s)
}

/// The dataset report: clips and hours per source and split, captions, fit-error distribution.
pub fn report_markdown(cache: &Cache) -> String {
    use std::fmt::Write as _;
    let ix = &cache.index;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "\n| source | split | takes | windows | hours (windows) |\n|---|---|---:|---:|---:|"
    );
    let mut rows: BTreeMap<(String, Split), (std::collections::BTreeSet<String>, usize, usize)> =
        BTreeMap::new();
    for it in &ix.items {
        let r = rows.entry((it.source.clone(), it.split)).or_default();
        r.0.insert(it.take.clone());
        r.1 += 1;
        r.2 += it.frames;
    }
    for ((src, split), (takes, n, frames)) in &rows {
        let _ = writeln!(
            s,
            "| {src} | {} | {} | {n} | {:.2} |",
            split.name(),
            takes.len(),
            *frames as f64 / ix.fps as f64 / 3600.0
        );
    }
    let total_frames: usize = ix.items.iter().map(|i| i.frames).sum();
    let _ = writeln!(
        s,
        "\n{} windows, {} bodies, {:.2} h of motion (all bodies counted), built in {:.0} s",
        ix.items.len(),
        ix.bodies.len(),
        total_frames as f64 / ix.fps as f64 / 3600.0,
        ix.build.seconds
    );
    let caps: Vec<usize> = ix.items.iter().map(|i| i.captions.len()).collect();
    let distinct: std::collections::BTreeSet<&String> =
        ix.items.iter().flat_map(|i| &i.captions).collect();
    let _ = writeln!(
        s,
        "captions per window: min {}, max {}, mean {:.2}; {} distinct captions",
        caps.iter().min().unwrap_or(&0),
        caps.iter().max().unwrap_or(&0),
        caps.iter().sum::<usize>() as f64 / caps.len().max(1) as f64,
        distinct.len()
    );
    let mut e: Vec<f32> = ix.items.iter().map(|i| i.fit_error_pct).collect();
    e.sort_by(f32::total_cmp);
    let q = |p: f64| {
        e.get(((e.len().max(1) - 1) as f64 * p).round() as usize)
            .copied()
            .unwrap_or(0.0)
    };
    let _ = writeln!(
        s,
        "fit error (mean vertex distance, % of height) per window: median {:.3}, p90 {:.3}, p99 {:.3}, max {:.3}",
        q(0.5),
        q(0.9),
        q(0.99),
        q(1.0)
    );
    for src in ["bandai-1", "bandai-2", "quaternius"] {
        let mut e: Vec<f32> = ix
            .items
            .iter()
            .filter(|i| i.source == src)
            .map(|i| i.fit_error_pct)
            .collect();
        if e.is_empty() {
            continue;
        }
        e.sort_by(f32::total_cmp);
        let _ = writeln!(
            s,
            "  {src}: median {:.3}, p90 {:.3}, max {:.3}",
            e[e.len() / 2],
            e[(e.len() - 1) * 9 / 10],
            e[e.len() - 1]
        );
    }
    let _ = writeln!(s, "\nten random takes and their captions (seeded):");
    let mut takes: Vec<&tapmo::data::cache::Item> = Vec::new();
    for it in &ix.items {
        if takes.last().is_none_or(|l| l.take != it.take) {
            takes.push(it);
        }
    }
    let mut seed = 0x5eed_u64;
    for _ in 0..10.min(takes.len()) {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        let it = takes.swap_remove((seed >> 33) as usize % takes.len());
        let _ = writeln!(s, "- {} — \"{}\"", it.take, it.captions.join("\" / \""));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Mat3, Vec3};
    use tapmo::motion::{HandleFrame, HandleMotion, HandleRig};

    #[test]
    fn a_global_that_swings_while_the_torso_faces_ahead_turns_and_the_torso_does_not() {
        let rest: Vec<Vec3> = (0..100)
            .map(|i| Vec3::new(0.0, i as f32 / 100.0, 0.0))
            .collect();
        let rig = HandleRig::banded(&rest, 5, 6.0);
        let mut m = HandleMotion::new(5, 20.0);
        for f in 0..4 {
            let swing = if f % 2 == 0 { 0.2 } else { -0.2 };
            let mut frame = HandleFrame::rest(5);
            frame.root_rotation = Mat3::from_rotation_y(swing);
            for h in 0..3 {
                frame.local_rotation[h] = Mat3::from_rotation_y(-swing);
            }
            m.push_frame(&frame);
        }
        let (whole, torso, pairs) = facing_turns(&m, &rig);
        assert_eq!(pairs, 3);
        assert!((whole / 3.0 - 0.4f64.to_degrees()).abs() < 0.1, "{whole}");
        assert!(torso < 1e-3, "{torso}");
    }
}
