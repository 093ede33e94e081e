//! `tapmo tearing`: animate every mesh of a folder with a few prompts and print how much of each mesh
//! tears — the share of triangle edges whose length leaves [1/1.5, 1.5] of the rest length, averaged over
//! frames — for each way of closing the joints between handles, beside the character's own clip where
//! the file has one (real skinned motion, and that clip refitted through the predicted rig); and the
//! joints of the handles' tree that open (`motion::Seams`), which torn edges cannot see where the two
//! sides are separate pieces.

use anyhow::Context;
use burn::prelude::Device;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::cli::args::{ArticulateArg, JointLimit};
use tapmo::diffusion::animate::{NormalizedRig, OnMesh, Segment, generate_on_mesh};
use tapmo::diffusion::sample::{Articulate, SampleOptions};
use tapmo::handles::UpAxis;
use tapmo::math::median;
use tapmo::motion::adapt::edges_of;
use tapmo::motion::feet::{Feet, Footing};
use tapmo::motion::{
    Articulation, HandleMotion, Regions, TORN_REGIONS, drive_motion, torn_edges, torn_vertices,
};

/// Separate pieces touch where their vertices lie this close at rest (share of the largest extent)…
const CONTACT_RADIUS: f32 = 0.01;
/// …and have parted where they end farther apart than this.
const PARTED_GAP: f32 = 0.05;
/// The two sides of a joint of the handles' tree pair up within this share of the largest extent…
const SEAM_RADIUS: f32 = 0.01;

/// A body whose best rigid fit tilts its up further than this from upright (degrees) has fallen.
const FALLEN_DEGREES: f32 = 45.0;

/// A generated motion tearing at least this share of edges gets a log line naming where it tears.
const TORN_NAMED: f32 = 0.01;

const DEFAULT_PROMPTS: [&str; 4] = [
    "a person walks forward",
    "a person raises the left hand above the head",
    "a person runs forward fast",
    "a person jumps up and down",
];

#[derive(clap::Args)]
pub struct TearingArgs {
    /// Meshes (.obj, .glb, .gltf) or folders of them (searched recursively).
    #[arg(required = true)]
    pub paths: Vec<PathBuf>,
    /// Prompts to generate on each mesh (default: walk, raise the left hand, run, jump).
    #[arg(long)]
    pub prompt: Vec<String>,
    /// Handle predictor weights (default: the shipped assets/models/handles.bpk).
    #[arg(long)]
    pub handle_weights: Option<PathBuf>,
    /// Length of each generated motion.
    #[arg(long, default_value_t = 6.0)]
    pub seconds: f32,
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[command(flatten)]
    pub guidance: crate::cli::args::GuidanceArgs,
    /// The ways of closing the joints to compare (the first is the one the contact sheets show).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [ArticulateArg::Auto, ArticulateArg::EveryStep, ArticulateArg::Final, ArticulateArg::Off])]
    pub articulate: Vec<ArticulateArg>,
    /// Also run the distortion fix (slow: seconds per motion) as its own column.
    #[arg(long)]
    pub fix_distortion: bool,
    #[command(flatten)]
    pub feet: crate::cli::args::FeetArgs,
    /// Write a contact sheet per mesh and prompt into this folder.
    #[arg(long)]
    pub sheets: Option<PathBuf>,
    /// Also write the table (Markdown) here, atomically.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Diffusion weights (default: the shipped assets/models/diffusion.bpk).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    #[command(flatten)]
    pub joints: crate::cli::args::JointArgs,
    /// Raise the predicted weights to this power (handle centres kept) before anything is measured.
    #[arg(long, default_value_t = 1.0)]
    pub sharpen: f32,
    #[command(flatten)]
    pub skin: crate::cli::args::SkinArgs,
    /// A joint of the handles' tree has opened where every pair across it (mesh edges, and rest-pose
    /// neighbours on separate pieces) has grown by more than this share of the largest extent.
    #[arg(long, default_value_t = 0.03)]
    pub seam_gap: f32,
}

/// Mesh files under `paths`, sorted.
fn collect(paths: &[PathBuf]) -> anyhow::Result<Vec<PathBuf>> {
    fn walk(dir: &Path, out: &mut Vec<PathBuf>) -> anyhow::Result<()> {
        for e in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
            let p = e?.path();
            if p.is_dir() {
                walk(&p, out)?;
            } else if is_mesh(&p) {
                out.push(p);
            }
        }
        Ok(())
    }
    fn is_mesh(p: &Path) -> bool {
        let ext = p
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase())
            .unwrap_or_default();
        matches!(ext.as_str(), "obj" | "glb" | "gltf")
    }
    let mut out = Vec::new();
    for p in paths {
        if p.is_dir() {
            walk(p, &mut out)?;
        } else if p.exists() {
            out.push(p.clone());
        } else {
            anyhow::bail!("{}: no such file or folder", p.display());
        }
    }
    out.sort();
    anyhow::ensure!(!out.is_empty(), "no .obj, .glb or .gltf files found");
    Ok(out)
}

/// One character's figures (torn shares 0–1).
struct Row {
    name: String,
    vertices: usize,
    /// The file's own clip: (clip name, torn, refit torn, refit error in % of height).
    real: Option<(String, f32, f32, f32, f32)>,
    /// Per compared mode: torn per prompt.
    generated: Vec<Vec<f32>>,
    /// Per compared mode, per prompt: the torn share of the mesh's worst region ([`Regions`]); then the
    /// own clip's, as skinned and refitted.
    regions: (Vec<Vec<f32>>, Option<(f32, f32)>),
    /// Per compared mode: how far the body moves apart from its global transform (% of height), per
    /// prompt: a closing that freezes the limbs would lower tearing by not moving.
    moved: Vec<Vec<f32>>,
    /// Per compared mode: the share of frames the body lies tilted past [`FALLEN_DEGREES`], per
    /// prompt ([`body_motion`]); then the own clip's.
    fallen: (Vec<Vec<f32>>, Option<f32>),
    /// Per compared mode: the share of contacts between separate pieces that part, per prompt; `None`
    /// when the mesh is one piece. Then the characters' own clips.
    parted: Option<(Vec<Vec<f32>>, Option<f32>)>,
    /// How far joined handles turn against each other ([`bend_p95`]): per compared mode per prompt, then
    /// the own clip's refit.
    bends: (Vec<Vec<f32>>, Option<f32>),
    /// The same of twists ([`twist_p95`]).
    twists: (Vec<Vec<f32>>, Option<f32>),
    /// `None` when no joint has a seam.
    opened: Option<Opened>,
    /// Per compared mode per prompt: how fast the soles on the ground slide ([`feet_figures`];
    /// `None`: nothing on the ground); then the own clip's.
    sliding: (Vec<Vec<Option<f32>>>, Option<f32>),
    /// Per compared mode per prompt: how far the body travels (heights).
    travel: Vec<Vec<f32>>,
    /// Per compared mode per prompt: how the planted soles keep to the ground
    /// ([`tapmo::motion::feet::Feet::footing`], `None`: no feet or none planted); then the own clip's
    /// refit through the predicted rig.
    footing: (Vec<Vec<Option<Footing>>>, Option<Footing>),
    /// Per compared mode per prompt: how the feet take turns ([`tapmo::motion::feet::Gait`]'s
    /// stepping; `None`: fewer than two feet, or they do not carry the body); then the own clip's
    /// refit through the predicted rig.
    stepping: (Vec<Vec<Option<f32>>>, Option<f32>),
    /// Whether the rig has legs the steps move (`motion::steps::Legs`).
    legs: bool,
    seconds: Vec<f64>,
}

/// Foot sliding as `tapmo eval`'s Table 2 measures it (the mean speed along the ground of vertices
/// within 1 % of the height of the rest mesh's lowest point in two frames running, heights per second),
/// and how far the body's centre travels along the ground from the first frame to the last (heights).
fn feet_figures(
    rest: &[glam::Vec3],
    frames: &[Vec<glam::Vec3>],
    height: f32,
    fps: f32,
) -> (Option<f32>, f32) {
    let ground = rest.iter().map(|p| p.y).fold(f32::INFINITY, f32::min);
    let h = height.max(f32::EPSILON);
    let sliding = tapmo::eval::metrics::foot_sliding(frames, ground, 0.01 * h, fps).map(|s| s / h);
    let centre = |f: &[glam::Vec3]| f.iter().copied().sum::<glam::Vec3>() / f.len().max(1) as f32;
    let travel = match (frames.first(), frames.last()) {
        (Some(a), Some(b)) => {
            let d = centre(b) - centre(a);
            glam::Vec2::new(d.x, d.z).length() / h
        }
        _ => 0.0,
    };
    (sliding, travel)
}

/// The share of the joint tree's joints opened ([`tapmo::motion::Seams`]).
struct Opened {
    /// Per compared mode, per prompt.
    generated: Vec<Vec<f32>>,
    /// The own clip as skinned, and refitted through the predicted rig.
    own: Option<(f32, f32)>,
}

/// The 95th percentile of how far a handle turns against its parent in the joint tree, over frames and
/// joints weighted by the vertices they share (degrees): what a bend limit would cut.
fn bend_p95(joints: &Articulation, motion: &HandleMotion) -> f32 {
    tapmo::motion::articulate::weighted_quantile(&mut joints.weighted_bends(motion), 0.95)
}

/// The same of how far joined handles twist against each other about their bones
/// ([`Articulation::twists`]).
fn twist_p95(joints: &Articulation, motion: &HandleMotion) -> f32 {
    tapmo::motion::articulate::weighted_quantile(&mut joints.weighted_twists(motion), 0.95)
}

/// How much the body bends: per frame, the mean distance of the posed vertices from the rest mesh moved
/// rigidly onto them (best rigid fit), in % of height. A closing that froze the limbs into a rigid block
/// would lower tearing by not moving; this shows it.
///
/// And the share of frames in which that fit tilts the body's up more than [`FALLEN_DEGREES`] from
/// upright: a body lying down tears nothing, so torn edges cannot see it.
fn body_motion(rest: &[glam::Vec3], frames: &[Vec<glam::Vec3>], height: f32) -> (f32, f32) {
    let ones = vec![1.0f32; rest.len()];
    let mut sum = 0.0f64;
    let mut n = 0usize;
    let mut fallen = 0usize;
    let upright = FALLEN_DEGREES.to_radians().cos();
    for posed in frames {
        let g = tapmo::motion::best_fit_rigid(rest, posed, &ones, None);
        if (g.rotation * glam::Vec3::Y).y < upright {
            fallen += 1;
        }
        for (p, q) in rest.iter().zip(posed) {
            sum += (g.apply(*p) - *q).length() as f64;
            n += 1;
        }
    }
    (
        (100.0 * sum / n.max(1) as f64) as f32 / height.max(1e-9),
        fallen as f32 / frames.len().max(1) as f32,
    )
}

/// The handle whose vertices (by strongest weight, `side`) carry most of the torn vertex-frames, and
/// that share of all of them; `None` where nothing tore.
fn tears_most_at(torn_at: &[f32], side: &[u32], handles: usize) -> Option<(usize, f32)> {
    let mut per = vec![0.0f64; handles];
    for (&t, &h) in torn_at.iter().zip(side) {
        if let Some(p) = per.get_mut(h as usize) {
            *p += t as f64;
        }
    }
    let total: f64 = per.iter().sum();
    let (h, most) = per.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    (total > 0.0).then(|| (h, (*most / total) as f32))
}

/// Per compared mode the mean over prompts of an angle (degrees), and the own clip's: "55 / 60°, own
/// clip 98°".
fn angles((generated, own): &(Vec<Vec<f32>>, Option<f32>)) -> String {
    let modes = (generated.iter())
        .map(|x| format!("{:.0}", mean(x)))
        .collect::<Vec<_>>()
        .join(" / ");
    let own = own
        .map(|b| format!(", own clip {b:.0}°"))
        .unwrap_or_default();
    format!("{modes}°{own}")
}

/// Per compared mode the mean over prompts of a share, in %: "0.3 / 1.2".
fn per_mode(shares: &[Vec<f32>]) -> String {
    (shares.iter())
        .map(|x| pct(mean(x)))
        .collect::<Vec<_>>()
        .join(" / ")
}

/// "median / worst %" of shares 0–1.
fn median_worst(v: Vec<f32>) -> String {
    format!(
        "{} / {} %",
        pct(median(v.clone())),
        pct(v.iter().copied().fold(0.0, f32::max))
    )
}

/// Median / worst of plain figures (heights per second).
fn median_worst_plain(v: Vec<f32>) -> String {
    format!(
        "{:.2} / {:.2}",
        median(v.clone()),
        v.iter().copied().fold(0.0, f32::max)
    )
}

/// The mean of the figures there are (NaN when there are none).
fn mean_some(v: &[Option<f32>]) -> f32 {
    let some: Vec<f32> = v.iter().flatten().copied().collect();
    if some.is_empty() {
        f32::NAN
    } else {
        mean(&some)
    }
}

fn pct(x: f32) -> String {
    format!("{:.1}", 100.0 * x)
}

fn mean(v: &[f32]) -> f32 {
    v.iter().sum::<f32>() / v.len().max(1) as f32
}

pub fn run(a: TearingArgs) -> anyhow::Result<()> {
    let files = collect(&a.paths)?;
    let (guidance, guidance_interval) = a.guidance.options()?;
    anyhow::ensure!(
        a.seconds > 0.0 && a.seconds.is_finite(),
        "--seconds must be a positive number, not {}",
        a.seconds
    );
    anyhow::ensure!(a.steps > 0, "--steps must be at least 1");
    anyhow::ensure!(
        a.seam_gap > 0.0 && a.seam_gap.is_finite(),
        "--seam-gap must be a positive share of the extent, not {}",
        a.seam_gap
    );
    anyhow::ensure!(
        !a.articulate.is_empty(),
        "--articulate needs at least one mode"
    );
    let prompts: Vec<String> = if a.prompt.is_empty() {
        DEFAULT_PROMPTS.iter().map(|s| s.to_string()).collect()
    } else {
        a.prompt.clone()
    };
    let device = Device::flex();
    let (model, mut predictor, encoder) = crate::cli::animate::load_networks(
        a.weights.as_deref(),
        a.handle_weights.as_deref(),
        &device,
    )?;
    a.skin.apply(&mut predictor)?;
    if let Some(dir) = &a.sheets {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let mut modes: Vec<(String, Articulate, bool)> = a
        .articulate
        .iter()
        .map(|m| (m.name().to_string(), Articulate::from(*m), false))
        .collect();
    if a.fix_distortion {
        modes.push(("final + fix".into(), Articulate::Final, true));
    }
    let cancel = AtomicBool::new(false);
    let mut rows = Vec::new();
    for path in &files {
        let row = (|| -> anyhow::Result<Row> {
            let character = tapmo::mesh::load(path)?;
            let mesh = &character.mesh;
            let mut pred = predictor
                .predict_character(mesh, character.rig.as_ref(), UpAxis::Y)
                .with_context(|| format!("rigging {}", path.display()))?;
            if a.sharpen != 1.0 {
                pred.rig = pred.rig.sharpened(a.sharpen);
            }
            let edges = edges_of(&mesh.triangles);
            let rest = &mesh.positions;
            for line in crate::cli::args::skin_lines(&pred) {
                eprintln!("{}: {line}", path.display());
            }
            let skin = &pred.rig;
            let topo = tapmo::mesh::Topology::build(mesh);
            let piece: Vec<u32> = topo
                .welded_from_vertex
                .iter()
                .map(|&w| topo.component[w as usize])
                .collect();
            // In units of the largest extent: a fish or a long-necked dinosaur is several heights long.
            let extent = mesh
                .bounds()
                .map(|b| (b.max - b.min).max_element())
                .unwrap_or(1.0);
            let contacts = tapmo::motion::Contacts::new(rest, &piece, CONTACT_RADIUS * extent);
            let gap = PARTED_GAP * extent;
            let mut parted_real = None;
            let joints = Articulation::new(rest, skin);
            let mut bends_real = None;
            let mut twists_real = None;
            let side: Vec<u32> = (0..rest.len()).map(|v| skin.dominant(v) as u32).collect();
            let seams = tapmo::motion::Seams::new(
                rest,
                &edges,
                &side,
                &joints.tree(),
                SEAM_RADIUS * extent,
            );
            let seam_gap = a.seam_gap * extent;
            let mut opened_real = None;
            let regions = Regions::spatial(rest, TORN_REGIONS);
            let worst_region = |frames: &[Vec<glam::Vec3>]| {
                regions
                    .worst_torn(&edges, rest, frames)
                    .map_or(0.0, |(_, share)| share)
            };
            let mut regions_real = None;
            let mut fallen_real = None;
            let mut sliding_real = None;
            let mut footing_real = None;
            let feet = Feet::new(rest, skin);
            let footing_of = |m: &HandleMotion| {
                feet.as_ref()
                    .and_then(|f| f.footing(rest, skin, m, &tapmo::motion::feet::MEASURED))
            };
            let stepping_of = |m: &HandleMotion| {
                (feet.as_ref())
                    .and_then(|f| f.gait(rest, skin, m))
                    .map(|g| g.stepping)
            };
            let mut stepping_real = None;
            if !skin.rest_turns.is_empty() {
                // Every generated frame starts from the arms turned to the motion data's rest: what
                // that turn alone tears is in every frame.
                let turned = [tapmo::motion::turned_skin(skin, rest)];
                eprintln!(
                    "{}: the arms' turn to the motion data's rest alone tears {} %, worst region {} %",
                    path.display(),
                    pct(torn_edges(&edges, rest, &turned)),
                    pct(worst_region(&turned))
                );
            }
            // The first clip (6 s at most): the file's own motion, and that motion through the
            // predicted rig.
            let own = character
                .rig
                .as_ref()
                .and_then(|r| r.clips.iter().find(|c| c.frame_count() > 1));
            let real = match own {
                Some(clip) => {
                    let mut clip = clip.clone();
                    clip.frames.truncate(120);
                    let r = tapmo::bake::refit(&character, &clip, skin, Default::default())?;
                    parted_real = Some(contacts.parted(&r.reference, gap));
                    bends_real = Some(bend_p95(&joints, &r.motion));
                    twists_real = Some(twist_p95(&joints, &r.motion));
                    let refitted = drive_motion(rest, skin, &r.motion);
                    opened_real = Some((
                        seams.opened(&r.reference, seam_gap),
                        seams.opened(&refitted, seam_gap),
                    ));
                    regions_real = Some((worst_region(&r.reference), worst_region(&refitted)));
                    sliding_real = feet_figures(rest, &r.reference, mesh.height(), r.motion.fps).0;
                    footing_real = footing_of(&r.motion);
                    stepping_real = stepping_of(&r.motion);
                    Some((
                        clip.name.clone(),
                        r.torn_reference,
                        r.torn_fit,
                        100.0 * r.mean_error,
                        {
                            let (bending, lying) = body_motion(rest, &r.reference, mesh.height());
                            fallen_real = Some(lying);
                            bending
                        },
                    ))
                }
                None => None,
            };
            let nrig = NormalizedRig::new(&pred.rig, rest);
            let options = a.joints.options();
            if options.shoulder_limit.is_some() || options.elbow_limit.is_some() {
                // Which upper arms and forearms their own limits hold: only an arm under the torso in
                // the tree.
                let joints = tapmo::handles::chains::network_closing(
                    &nrig.norm.apply(rest),
                    &nrig.rig,
                    &options,
                );
                let names = |handles: &[usize]| -> String {
                    let names: Vec<&str> = (handles.iter())
                        .map(|&h| {
                            tapmo::rig::semantics::SLOT_NAMES
                                .get(h)
                                .copied()
                                .unwrap_or("?")
                        })
                        .collect();
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                };
                let held = |what: &str, l: Option<Option<f32>>, handles: &[usize]| match l {
                    Some(l) => format!(
                        "{what} (limit {}): {}",
                        degrees(JointLimit(l)),
                        names(handles)
                    ),
                    None => format!("{what}: the joint limit"),
                };
                eprintln!(
                    "{}: {}; {}",
                    path.display(),
                    held("shoulders", options.shoulder_limit, joints.shoulders()),
                    held("elbows", options.elbow_limit, joints.elbows()),
                );
            }
            let mut generated = Vec::new();
            let mut region_torn = Vec::new();
            let mut moved = Vec::new();
            let mut fallen = Vec::new();
            let mut parted = Vec::new();
            let mut bends = Vec::new();
            let mut twists = Vec::new();
            let mut opened = Vec::new();
            let mut sliding = Vec::new();
            let mut travel = Vec::new();
            let mut footing = Vec::new();
            let mut stepping = Vec::new();
            let mut seconds = Vec::new();
            for (m, (_, articulate, refine)) in modes.iter().enumerate() {
                let mut torn = Vec::new();
                let mut region_here = Vec::new();
                let mut moved_here = Vec::new();
                let mut fallen_here = Vec::new();
                let mut parted_here = Vec::new();
                let mut bends_here = Vec::new();
                let mut twists_here = Vec::new();
                let mut opened_here = Vec::new();
                let mut sliding_here = Vec::new();
                let mut travel_here = Vec::new();
                let mut footing_here = Vec::new();
                let mut stepping_here = Vec::new();
                for (p, prompt) in prompts.iter().enumerate() {
                    let job = OnMesh {
                        shape_feature: &pred.shape_feature,
                        nrig: &nrig,
                        positions: rest,
                        triangles: &mesh.triangles,
                        keep: None,
                        refine: *refine,
                        plant_feet: !a.feet.free_feet,
                        step_feet: !a.feet.no_steps,
                    };
                    let options = SampleOptions {
                        frames: 1,
                        steps: a.steps,
                        guidance,
                        guidance_interval,
                        seed: a.seed + p as u64,
                        articulate: *articulate,
                        joints: a.joints.options(),
                        ..Default::default()
                    };
                    let seg = [Segment {
                        prompt: prompt.clone(),
                        seconds: a.seconds,
                    }];
                    let t = Instant::now();
                    let motion = generate_on_mesh(
                        &model,
                        &encoder,
                        &job,
                        &seg,
                        &options,
                        &cancel,
                        |_, _| {},
                    )?;
                    seconds.push(t.elapsed().as_secs_f64());
                    let frames = drive_motion(rest, skin, &motion);
                    let torn_here = torn_edges(&edges, rest, &frames);
                    torn.push(torn_here);
                    region_here.push(worst_region(&frames));
                    let torn_at = torn_vertices(&edges, rest, &frames);
                    if m == 0
                        && torn_here >= TORN_NAMED
                        && let Some((h, share)) =
                            tears_most_at(&torn_at, &side, skin.handle_count())
                    {
                        eprintln!(
                            "{} \"{prompt}\": {} % torn, most at {} ({} % of the torn vertex-frames)",
                            path.display(),
                            pct(torn_here),
                            skin.names
                                .get(h)
                                .map_or_else(|| format!("h{h:02}"), Clone::clone),
                            pct(share)
                        );
                    }
                    let (bending, lying) = body_motion(rest, &frames, mesh.height());
                    let (slide, went) = feet_figures(rest, &frames, mesh.height(), motion.fps);
                    sliding_here.push(slide);
                    travel_here.push(went);
                    footing_here.push(footing_of(&motion));
                    stepping_here.push(stepping_of(&motion));
                    moved_here.push(bending);
                    fallen_here.push(lying);
                    parted_here.push(contacts.parted(&frames, gap));
                    bends_here.push(bend_p95(&joints, &motion));
                    twists_here.push(twist_p95(&joints, &motion));
                    let per_joint = seams.opened_per_joint(&frames, seam_gap);
                    opened_here.push(seams.opened(&frames, seam_gap));
                    let worst = seams
                        .joints()
                        .zip(&per_joint)
                        .max_by(|x, y| x.1.total_cmp(y.1))
                        .filter(|(_, share)| **share > 0.0);
                    if m == 0
                        && let Some((j, share)) = worst
                    {
                        eprintln!(
                            "{} \"{prompt}\": joint {}–{} open in {} % of frames",
                            path.display(),
                            j[0],
                            j[1],
                            pct(*share)
                        );
                    }
                    if m == 0
                        && let Some(dir) = &a.sheets
                    {
                        let stem = path
                            .file_stem()
                            .map(|s| s.to_string_lossy().to_string())
                            .unwrap_or_default();
                        let sheet = dir.join(format!("{stem}-{p}.png"));
                        // The joint that opened most: its child side orange, its parent side blue;
                        // over it, red where edges tear (full red when torn in half the frames).
                        let colors: Vec<[f32; 3]> = side
                            .iter()
                            .zip(&torn_at)
                            .map(|(&h, &t)| {
                                let base = match worst {
                                    Some((j, _)) if h as usize == j[0] => [0.95, 0.55, 0.2],
                                    Some((j, _)) if h as usize == j[1] => [0.35, 0.55, 0.95],
                                    _ => crate::cli::animate::SHEET_GREY,
                                };
                                let a = (2.0 * t).min(1.0);
                                let red = [0.9, 0.1, 0.1];
                                std::array::from_fn(|c| base[c] * (1.0 - a) + red[c] * a)
                            })
                            .collect();
                        crate::cli::animate::contact_sheet_coloured(
                            mesh, skin, &motion, &colors, &sheet,
                        )?;
                    }
                }
                generated.push(torn);
                region_torn.push(region_here);
                moved.push(moved_here);
                fallen.push(fallen_here);
                parted.push(parted_here);
                bends.push(bends_here);
                twists.push(twists_here);
                opened.push(opened_here);
                sliding.push(sliding_here);
                travel.push(travel_here);
                footing.push(footing_here);
                stepping.push(stepping_here);
            }
            Ok(Row {
                name: path.display().to_string(),
                vertices: mesh.vertex_count(),
                real,
                generated,
                regions: (region_torn, regions_real),
                moved,
                fallen: (fallen, fallen_real),
                parted: (!contacts.is_empty()).then_some((parted, parted_real)),
                bends: (bends, bends_real),
                twists: (twists, twists_real),
                opened: (!seams.is_empty()).then_some(Opened {
                    generated: opened,
                    own: opened_real,
                }),
                sliding: (sliding, sliding_real),
                travel,
                footing: (footing, footing_real),
                stepping: (stepping, stepping_real),
                legs: (feet.as_ref())
                    .and_then(|f| tapmo::motion::steps::Legs::new(rest, skin, f))
                    .is_some(),
                seconds,
            })
        })();
        match row {
            Ok(r) => {
                let bends = angles(&r.bends);
                let twists = angles(&r.twists);
                let opened = match &r.opened {
                    Some(o) => format!(
                        "; joints opened {} %{}",
                        per_mode(&o.generated),
                        o.own
                            .map(|(o, f)| format!(", own clip {} %, refit {} %", pct(o), pct(f)))
                            .unwrap_or_default()
                    ),
                    None => String::new(),
                };
                let sliding = (r.sliding.0.iter())
                    .map(|p| format!("{:.2}", mean_some(p)))
                    .collect::<Vec<_>>()
                    .join(" / ");
                eprintln!(
                    "{}: {}; worst region {} %; fallen {} %{}; bends {bends}; twists {twists}{opened}{}; \
                     feet slide {sliding} h/s{}",
                    r.name,
                    modes
                        .iter()
                        .zip(&r.generated)
                        .map(|((n, _, _), t)| format!("{n} {} %", pct(mean(t))))
                        .collect::<Vec<_>>()
                        .join(", "),
                    per_mode(&r.regions.0),
                    per_mode(&r.fallen.0),
                    r.fallen
                        .1
                        .map(|f| format!(", own clip {} %", pct(f)))
                        .unwrap_or_default(),
                    match &r.parted {
                        Some((p, own)) => format!(
                            "; pieces parted {} %{}",
                            per_mode(p),
                            own.map(|o| format!(", own clip {} %", pct(o)))
                                .unwrap_or_default()
                        ),
                        None => String::new(),
                    },
                    r.sliding
                        .1
                        .map(|s| format!(", own clip {s:.2} h/s"))
                        .unwrap_or_default()
                );
                rows.push(r);
            }
            Err(e) => eprintln!("{}: skipped: {e:#}", path.display()),
        }
    }
    anyhow::ensure!(!rows.is_empty(), "no mesh could be animated");
    let table = render(&rows, &modes, &prompts, &a, (guidance, guidance_interval));
    if let Some(out) = &a.out {
        tapmo::error::write_atomic(out, table.as_bytes())?;
    }
    outln!("{table}");
    Ok(())
}

fn render(
    rows: &[Row],
    modes: &[(String, Articulate, bool)],
    prompts: &[String],
    a: &TearingArgs,
    (guidance, interval): (f32, [f32; 2]),
) -> String {
    let options = a.joints.options();
    let mut s = String::new();
    let _ = writeln!(
        s,
        "Torn edges (% of triangle edges beyond ×1.5 or ÷1.5 of rest length, mean over frames); \
         generated: mean over {} prompts of {:.1} s, {} DDIM steps, guidance {}{}, seed {}+; bend limit {}{}{}; joints closed: {}.\n",
        prompts.len(),
        a.seconds,
        a.steps,
        guidance,
        tapmo::eval::bench::guidance_interval_note(interval),
        a.seed,
        degrees(a.joints.joint_limit),
        [
            ("shoulders", options.shoulder_limit),
            ("elbows", options.elbow_limit)
        ]
        .iter()
        .filter_map(|(name, l)| l.map(|l| format!(", {name} {}", degrees(JointLimit(l)))))
        .collect::<String>(),
        match options.limits_at {
            tapmo::motion::articulate::LimitsAt::EveryStep => "",
            tapmo::motion::articulate::LimitsAt::Final => ", limits on the finished motion only",
            tapmo::motion::articulate::LimitsAt::FinalIfTurned =>
                ", limits on the finished motion only where the rig's arms are turned",
        },
        modes
            .iter()
            .map(|m| m.0.as_str())
            .collect::<Vec<_>>()
            .join(" / ")
    );
    let _ = write!(
        s,
        "| character | vertices | own clip | clip torn | refit torn | refit error (% h) |"
    );
    for (n, _, _) in modes {
        let _ = write!(s, " {n} |");
    }
    let _ = write!(
        s,
        " worst prompt ({0}) | worst region ({0}) | own clip's worst region: as skinned / refit | fallen ({0}) | joints opened ({0}) |\n|---|---|---|---|---|---|",
        modes[0].0
    );
    for _ in 0..=modes.len() + 4 {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        let (clip, real, refit, err) = match &r.real {
            // A clip name like "Armature|Walk" must not split the Markdown cell.
            Some((c, t, rt, e, _)) => (c.replace('|', "\\|"), pct(*t), pct(*rt), format!("{e:.2}")),
            None => ("—".into(), "—".into(), "—".into(), "—".into()),
        };
        let _ = write!(
            s,
            "| {} | {} | {clip} | {real} | {refit} | {err} |",
            r.name, r.vertices
        );
        for t in &r.generated {
            let _ = write!(s, " {} |", pct(mean(t)));
        }
        let worst = r.generated[0].iter().copied().fold(0.0, f32::max);
        let opened = r
            .opened
            .as_ref()
            .map(|o| pct(mean(&o.generated[0])))
            .unwrap_or_else(|| "—".into());
        let own_region = r
            .regions
            .1
            .map_or_else(|| "—".into(), |(o, f)| format!("{} / {}", pct(o), pct(f)));
        let _ = writeln!(
            s,
            " {} | {} | {own_region} | {} | {opened} |",
            pct(worst),
            pct(mean(&r.regions.0[0])),
            pct(mean(&r.fallen.0[0]))
        );
    }
    let col = |f: &dyn Fn(&Row) -> Option<f32>| -> (String, String) {
        let v: Vec<f32> = rows.iter().filter_map(f).collect();
        if v.is_empty() {
            ("—".into(), "—".into())
        } else {
            (
                pct(median(v.clone())),
                pct(v.iter().copied().fold(0.0, f32::max)),
            )
        }
    };
    for (label, pick) in [("**median**", 0usize), ("**worst**", 1)] {
        let sel = |p: (String, String)| if pick == 0 { p.0 } else { p.1 };
        let _ = write!(
            s,
            "| {label} ({} characters) | | | {} | {} | |",
            rows.len(),
            sel(col(&|r| r.real.as_ref().map(|x| x.1))),
            sel(col(&|r| r.real.as_ref().map(|x| x.2))),
        );
        for m in 0..modes.len() {
            let _ = write!(s, " {} |", sel(col(&|r| Some(mean(&r.generated[m])))));
        }
        let _ = writeln!(
            s,
            " {} | {} | {} / {} | {} | {} |",
            sel(col(&|r| Some(
                r.generated[0].iter().copied().fold(0.0, f32::max)
            ))),
            sel(col(&|r| Some(mean(&r.regions.0[0])))),
            sel(col(&|r| r.regions.1.map(|x| x.0))),
            sel(col(&|r| r.regions.1.map(|x| x.1))),
            sel(col(&|r| Some(mean(&r.fallen.0[0])))),
            sel(col(&|r| r.opened.as_ref().map(|o| mean(&o.generated[0]))))
        );
    }
    let _ = writeln!(
        s,
        "\nWorst region: the mesh cut into {TORN_REGIONS} regions of about equal size in space \
         (farthest-point seeds, whatever the rig), the torn share of the region that tears most, mean over prompts; \
         per mode, median / worst over characters:"
    );
    for (m, (name, _, _)) in modes.iter().enumerate() {
        let v = rows.iter().map(|r| mean(&r.regions.0[m])).collect();
        let _ = writeln!(s, "- {name}: {}", median_worst(v));
    }
    let _ = writeln!(
        s,
        "\nBending (mean vertex distance from the best rigid fit of the rest mesh, % of height; median over characters of the mean over prompts; real clips: see the refit):"
    );
    for (m, (name, _, _)) in modes.iter().enumerate() {
        let v: Vec<f32> = rows.iter().map(|r| mean(&r.moved[m])).collect();
        let _ = writeln!(s, "- {name}: {:.2} %", median(v));
    }
    let own: Vec<f32> = rows
        .iter()
        .filter_map(|r| r.real.as_ref().map(|x| x.4))
        .collect();
    if !own.is_empty() {
        let _ = writeln!(
            s,
            "- the characters' own clips ({}): {:.2} %",
            own.len(),
            median(own)
        );
    }
    let _ = writeln!(
        s,
        "\nFallen (the share of frames in which the rest mesh's best rigid fit tilts the body's up more than \
         {FALLEN_DEGREES:.0}° from upright, mean over prompts; median / worst over characters, and how many fall in any frame):"
    );
    for (m, (name, _, _)) in modes.iter().enumerate() {
        let v: Vec<f32> = rows.iter().map(|r| mean(&r.fallen.0[m])).collect();
        let any = v.iter().filter(|x| **x > 0.0).count();
        let _ = writeln!(s, "- {name}: {}; {any} of {}", median_worst(v), rows.len());
    }
    let own: Vec<f32> = rows.iter().filter_map(|r| r.fallen.1).collect();
    if !own.is_empty() {
        let any = own.iter().filter(|x| **x > 0.0).count();
        let n = own.len();
        let _ = writeln!(
            s,
            "- the characters' own clips ({n}): {}; {any} of {n}",
            median_worst(own)
        );
    }
    let _ = writeln!(
        s,
        "\nFeet sliding (the mean speed along the ground of the vertices within 1 % of the height of the \
         rest mesh's lowest point in two frames running, heights/s, as in `tapmo eval`'s Table 2; median / worst \
         over the characters with anything on the ground, of the mean over prompts), and how far the body \
         travels (heights, median over characters) for each prompt:"
    );
    for (m, (name, _, _)) in modes.iter().enumerate() {
        let v: Vec<f32> = (rows.iter())
            .map(|r| mean_some(&r.sliding.0[m]))
            .filter(|x| x.is_finite())
            .collect();
        let travel: Vec<String> = (0..prompts.len())
            .map(|p| {
                let t = rows
                    .iter()
                    .filter_map(|r| r.travel[m].get(p).copied())
                    .collect();
                format!("{:.2}", median(t))
            })
            .collect();
        let _ = writeln!(
            s,
            "- {name}: sliding {}; travel {}",
            median_worst_plain(v),
            travel.join(" / ")
        );
    }
    let own: Vec<f32> = rows.iter().filter_map(|r| r.sliding.1).collect();
    if !own.is_empty() {
        let _ = writeln!(
            s,
            "- the characters' own clips ({}): sliding {}",
            own.len(),
            median_worst_plain(own)
        );
    }
    let _ = writeln!(
        s,
        "\nStepping (how the feet take turns where they carry the body, `motion::feet::Gait`: 1 − Σ the slowest \
         foot's speed / Σ the feet's mean speed, near 1 when one stands while another swings, near 0 when they \
         shuffle together; median over the characters with two feet or more that move) for each prompt:"
    );
    let legged = rows.iter().filter(|r| r.legs).count();
    for (m, (name, _, _)) in modes.iter().enumerate() {
        for (whose, only_legged) in [("", false), (" (the characters whose legs step)", true)] {
            let per_prompt: Vec<String> = (0..prompts.len())
                .map(|p| {
                    let v: Vec<f32> = (rows.iter())
                        .filter(|r| r.legs || !only_legged)
                        .filter_map(|r| r.stepping.0[m].get(p).copied().flatten())
                        .collect();
                    if v.is_empty() {
                        "–".into()
                    } else {
                        format!("{:.2}", median(v))
                    }
                })
                .collect();
            if !only_legged || legged > 0 {
                let _ = writeln!(s, "- {name}{whose}: {}", per_prompt.join(" / "));
            }
        }
    }
    let _ = writeln!(
        s,
        "- {legged} of {} characters have legs that step where the body travels (`motion::steps`; \
         `tapmo rig` says why a character has none){}",
        rows.len(),
        if a.feet.no_steps || a.feet.free_feet {
            "; not applied in this run"
        } else {
            ""
        }
    );
    let own: Vec<f32> = rows.iter().filter_map(|r| r.stepping.1).collect();
    if !own.is_empty() {
        let _ = writeln!(
            s,
            "- the characters' own clips refitted through the predicted rig ({}): {:.2}",
            own.len(),
            median(own)
        );
    }
    let _ = writeln!(
        s,
        "\nPlanted feet (`motion::feet`: each foot's sole vertices at rest, in the frames where it is within 3 % of the \
         height of the ground and slower than 1 height/s: its speed along the ground, heights/s, and how far its lowest \
         vertex is off the ground, % of height; median / worst over the characters with two feet or more, of the mean \
         over prompts):"
    );
    let figures = |v: Vec<Footing>| {
        format!(
            "sliding {}; off the ground {}",
            median_worst_plain(v.iter().map(|f| f.sliding).collect()),
            median_worst(v.iter().map(|f| f.off_ground).collect())
        )
    };
    for (m, (name, _, _)) in modes.iter().enumerate() {
        let v: Vec<Footing> = (rows.iter())
            .filter_map(|r| {
                let some: Vec<&Footing> = r.footing.0[m].iter().flatten().collect();
                (!some.is_empty()).then(|| Footing {
                    sliding: some.iter().map(|f| f.sliding).sum::<f32>() / some.len() as f32,
                    off_ground: some.iter().map(|f| f.off_ground).sum::<f32>() / some.len() as f32,
                })
            })
            .collect();
        if !v.is_empty() {
            let _ = writeln!(s, "- {name} ({}): {}", v.len(), figures(v));
        }
    }
    let own: Vec<Footing> = rows.iter().filter_map(|r| r.footing.1).collect();
    if !own.is_empty() {
        let _ = writeln!(
            s,
            "- the characters' own clips refitted through the predicted rig ({}): {}",
            own.len(),
            figures(own)
        );
    }
    let with: Vec<&Row> = rows.iter().filter(|r| r.parted.is_some()).collect();
    if !with.is_empty() {
        let _ = writeln!(
            s,
            "\nPieces parted (of the {} characters made of separate pieces: the share of rest-pose contacts \
             between pieces, within {:.0} % of the largest extent, that end more than {:.0} % of it apart, mean over \
             frames and prompts; median / worst):",
            with.len(),
            100.0 * CONTACT_RADIUS,
            100.0 * PARTED_GAP
        );
        for (m, (name, _, _)) in modes.iter().enumerate() {
            let v = with
                .iter()
                .filter_map(|r| r.parted.as_ref().map(|p| mean(&p.0[m])))
                .collect();
            let _ = writeln!(s, "- {name}: {}", median_worst(v));
        }
        let own: Vec<f32> = with
            .iter()
            .filter_map(|r| r.parted.as_ref().and_then(|p| p.1))
            .collect();
        if !own.is_empty() {
            let _ = writeln!(
                s,
                "- the characters' own clips ({}): {}",
                own.len(),
                median_worst(own)
            );
        }
    }
    let with: Vec<&Row> = rows.iter().filter(|r| r.opened.is_some()).collect();
    let _ = writeln!(
        s,
        "\nJoints opened (of the {} characters whose joint tree has seams: the share of its joints whose two \
         sides — the mesh edges across and rest-pose neighbours within {:.0} % of the largest extent — have all \
         grown by more than {:.0} % of it, mean over frames and prompts; median / worst over characters):",
        with.len(),
        100.0 * SEAM_RADIUS,
        100.0 * a.seam_gap
    );
    for (m, (name, _, _)) in modes.iter().enumerate() {
        let v = with
            .iter()
            .filter_map(|r| r.opened.as_ref().map(|o| mean(&o.generated[m])))
            .collect();
        let _ = writeln!(s, "- {name}: {}", median_worst(v));
    }
    let own: Vec<(f32, f32)> = with
        .iter()
        .filter_map(|r| r.opened.as_ref().and_then(|o| o.own))
        .collect();
    if !own.is_empty() {
        let _ = writeln!(
            s,
            "- the characters' own clips ({}): {}; refitted through the predicted rig: {}",
            own.len(),
            median_worst(own.iter().map(|o| o.0).collect()),
            median_worst(own.iter().map(|o| o.1).collect())
        );
    }
    let stat = |v: Vec<f32>| {
        format!(
            "{:.0} / {:.0}°",
            median(v.clone()),
            v.iter().copied().fold(0.0, f32::max)
        )
    };
    for (heading, pick) in [
        (
            "Bends (how far a handle turns against its parent in the joint tree",
            (|r: &Row| &r.bends) as fn(&Row) -> &(Vec<Vec<f32>>, Option<f32>),
        ),
        (
            "Twists (how far a handle turns against its parent about its bone, from the joint to its centre",
            |r: &Row| &r.twists,
        ),
    ] {
        let _ = writeln!(
            s,
            "\n{heading}, degrees: 95th percentile over frames and joints; median / worst over characters \
             of the mean over prompts):"
        );
        for (m, (name, _, _)) in modes.iter().enumerate() {
            let v = rows.iter().map(|r| mean(&pick(r).0[m])).collect();
            let _ = writeln!(s, "- {name}: {}", stat(v));
        }
        let own: Vec<f32> = rows.iter().filter_map(|r| pick(r).1).collect();
        if !own.is_empty() {
            let _ = writeln!(
                s,
                "- the characters' own clips, refitted ({}): {}",
                own.len(),
                stat(own)
            );
        }
    }
    let n = prompts.len().max(1);
    let _ = writeln!(
        s,
        "\nSeconds per generation (median over characters and prompts):"
    );
    for (m, (name, _, _)) in modes.iter().enumerate() {
        let mut t: Vec<f32> = rows
            .iter()
            .flat_map(|r| r.seconds[m * n..(m + 1) * n].iter().map(|x| *x as f32))
            .collect();
        t.sort_by(f32::total_cmp);
        let _ = writeln!(s, "- {name}: {:.2} s", median(t));
    }
    s
}

/// A bend limit for a table's heading: "75°" or "off".
fn degrees(limit: JointLimit) -> String {
    match limit.0 {
        Some(_) => format!("{limit}°"),
        None => "off".into(),
    }
}

#[cfg(test)]
mod tests {
    use super::{body_motion, tears_most_at};
    use glam::{Mat3, Vec3};

    #[test]
    fn a_body_tilted_past_45_degrees_has_fallen_and_a_rigid_one_does_not_bend() {
        // A standing column, 2 high: walked aside, leaned 30°, laid on its side.
        let rest: Vec<Vec3> = (0..20)
            .map(|i| Vec3::new((i % 3) as f32 * 0.1, i as f32 * 0.1, (i % 2) as f32 * 0.1))
            .collect();
        let turned = |r: Mat3| rest.iter().map(|p| r * *p).collect::<Vec<_>>();
        let walked: Vec<Vec3> = rest.iter().map(|p| *p + Vec3::X).collect();
        let frames = vec![
            walked,
            turned(Mat3::from_rotation_z(30f32.to_radians())),
            turned(Mat3::from_rotation_z(90f32.to_radians())),
            turned(Mat3::from_rotation_x(-60f32.to_radians())),
        ];
        let (bending, fallen) = body_motion(&rest, &frames, 2.0);
        assert!(bending < 1e-3, "rigid frames bend {bending}");
        assert!((fallen - 0.5).abs() < 1e-6, "{fallen}");
        assert_eq!(body_motion(&rest, &[], 2.0).1, 0.0);
    }

    #[test]
    fn the_part_that_tears_most_is_named_with_its_share() {
        // Handle 0's vertices tear in 1.2 frames' worth in all, handle 1's in 1.0; handle 2 has none.
        let side = [0, 0, 1, 1];
        let (h, share) = tears_most_at(&[1.0, 0.2, 0.5, 0.5], &side, 3).expect("something tore");
        assert_eq!(h, 0);
        assert!((share - 1.2 / 2.2).abs() < 1e-6);
        let (h, share) = tears_most_at(&[0.0, 0.2, 0.5, 0.5], &side, 3).expect("tore");
        assert_eq!(h, 1);
        assert!((share - 1.0 / 1.2).abs() < 1e-6);
        assert_eq!(tears_most_at(&[0.0; 4], &side, 3), None);
    }
}
