//! `tapmo data …`: build the handle-motion dataset cache, look at a template body, report on a cache.

use anyhow::Context;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use tapmo::data::body::{Proportions, proportioned_body};
use tapmo::data::build::{BuildOptions, Progress, build};
use tapmo::data::cache::{Cache, Split};

pub struct BuildArgs {
    pub data: PathBuf,
    pub out: PathBuf,
    pub take_every: usize,
    pub no_quaternius: bool,
    pub threads: usize,
    pub weights: Option<PathBuf>,
    pub refine: usize,
    pub joint_weight: f32,
    pub varied_bodies: usize,
}

pub fn build_cmd(a: BuildArgs) -> anyhow::Result<()> {
    let device = tapmo::compute::device(tapmo::compute::Backend::Cpu)?;
    let weights = a.weights.unwrap_or_else(tapmo::handles::default_weights);
    let predictor = tapmo::handles::HandlePredictor::load(&weights, &device)?;
    let bar = indicatif::ProgressBar::new(0);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} clips [{elapsed} < {eta}] {msg}",
        )
        .context("progress style")?,
    );
    let progress = |p: Progress| match p {
        Progress::Stage(s) => bar.set_message(s),
        Progress::Clips { done, total } => {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
        }
    };
    let options = BuildOptions {
        data: a.data.clone(),
        out: a.out.clone(),
        take_every: a.take_every,
        quaternius: !a.no_quaternius,
        varied_bodies: a.varied_bodies,
        threads: a.threads,
        fit: tapmo::motion::FitOptions {
            refine_iterations: a.refine,
            joint_weight: a.joint_weight,
        },
        command: std::env::args().collect::<Vec<_>>().join(" "),
        handle_weights: weights.display().to_string(),
    };
    let report = build(&options, &predictor, &progress, &AtomicBool::new(false))?;
    bar.finish_and_clear();
    for (what, list) in [
        ("skipped", &report.skipped),
        ("unlabelled (skipped)", &report.unlabelled),
    ] {
        if !list.is_empty() {
            outln!(
                "{what}: {} clips, e.g. {}",
                list.len(),
                list[..list.len().min(3)].join("; ")
            );
        }
    }
    outln!(
        "{} short takes (1–2 s) hold their last pose to 2 s",
        report.padded
    );
    outln!("built {} in {:.1} s", a.out.display(), report.seconds);
    outln!("{}", report_markdown(&Cache::open(&a.out)?).trim_end());
    Ok(())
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

pub fn report_cmd(cache: &Path) -> anyhow::Result<()> {
    outln!("{}", report_markdown(&Cache::open(cache)?).trim_end());
    Ok(())
}

/// Prints a template body's figures; with `png`, a picture coloured by its joints; with `out`, a GLB of the
/// body playing `take` (skinned to handles made from its joints, like `tapmo bake`).
pub fn body_cmd(
    data: &Path,
    shape: Proportions,
    take: &str,
    out: Option<&Path>,
    png: Option<&Path>,
) -> anyhow::Result<()> {
    let (takes, reference) = tapmo::data::bandai::takes_and_reference(data)?;
    let find = |id: &str| takes.iter().find(|t| t.id == id);
    let c = proportioned_body(&reference.skeleton, &reference.clip.frames[0], &shape)?;
    let rig = c.rig.as_ref().context("template body without a skeleton")?;
    let topo = tapmo::mesh::Topology::build(&c.mesh);
    outln!(
        "{}: {} vertices, {} triangles, {} components, height {:.3} m",
        shape.id,
        c.mesh.vertex_count(),
        c.mesh.triangles.len(),
        topo.component_count,
        c.mesh.height()
    );
    if let Some(png) = png {
        let j = rig.skeleton.len();
        let mut w = vec![0.0f32; c.mesh.vertex_count() * j];
        for v in 0..c.mesh.vertex_count() {
            for (jj, x) in rig.skin.influences(v) {
                w[v * j + jj as usize] = x;
            }
        }
        let world = rig.skeleton.rest_world_from_joint();
        let joints: Vec<glam::Vec3> = world.iter().map(|m| m.w_axis.truncate()).collect();
        let img =
            tapmo::render::rig_picture(&c.mesh.positions, &c.mesh.triangles, &w, &joints, 512);
        img.save_png(png)?;
        outln!("wrote {}", png.display());
    }
    if let Some(out) = out {
        let t = find(take).with_context(|| format!("no take '{take}' in the Bandai archives"))?;
        let clip = tapmo::data::body::retargeted_clip(&rig.skeleton, &t.clip)?;
        let rest = &c.mesh.positions;
        let (hrig, _) = tapmo::bake::handles_from_skin(rest, rig, 30);
        let posed = tapmo::bake::pose_clip(rest, rig, &clip);
        let motion = tapmo::motion::fit(rest, &hrig, &posed, clip.fps, Default::default());
        let driven = tapmo::motion::drive_motion(rest, &hrig, &motion);
        let err = tapmo::motion::mean_vertex_distance(&driven, &posed) / c.mesh.height();
        tapmo::export::export_glb(out, &c.mesh, &hrig, &motion, &Default::default())?;
        outln!(
            "wrote {} ({} frames of {take}; fit error {:.3} % of height)",
            out.display(),
            motion.frame_count(),
            100.0 * err
        );
    }
    Ok(())
}
