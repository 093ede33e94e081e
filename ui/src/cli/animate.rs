//! `tapmo animate`: a mesh and a prompt in, a skinned, animated GLB out.

use anyhow::Context;
use burn::prelude::Device;
use clap::ValueEnum;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::cli::args::ArticulateArg;
use tapmo::diffusion::MotionDiffusion;
use tapmo::diffusion::animate::{
    BodyPreset, Keep, NormalizedRig, OVERLAP, OnMesh, Segment, generate_on_mesh,
};
use tapmo::diffusion::sample::{SampleOptions, Sampler};
use tapmo::handles::{HandlePredictor, UpAxis};
use tapmo::motion::{HandleMotion, drive};
use tapmo::text::MiniLm;

#[derive(clap::Args)]
pub struct AnimateArgs {
    /// An .obj, .gltf or .glb file.
    #[arg(long)]
    pub mesh: PathBuf,
    #[command(flatten)]
    pub skin: crate::cli::args::SkinArgs,
    /// What it should do: clips separated by " then " (as in the app), or repeat --prompt for a sequence;
    /// "PROMPT@SECONDS" sets one clip's length, e.g. "walk forward@4 then wave@2".
    #[arg(long, required = true)]
    pub prompt: Vec<String>,
    /// Length of each clip without an @SECONDS (at most 9.8 s; chain prompts for longer).
    #[arg(long, default_value_t = 6.0)]
    pub seconds: f32,
    /// Denoising steps.
    #[arg(long, default_value_t = 50)]
    pub steps: usize,
    #[command(flatten)]
    pub guidance: crate::cli::args::GuidanceArgs,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    #[arg(long, value_enum, default_value_t = SamplerArg::Ddim)]
    pub sampler: SamplerArg,
    /// σ in frames of the temporal filter on the result (0: the raw sample).
    #[arg(long, default_value_t = tapmo::motion::smooth::DEFAULT_SIGMA)]
    pub smooth: f32,
    /// Optimise the mesh's distortion away after sampling (ARAP refinement on this mesh): removes
    /// tearing, at some cost in motion fidelity (docs/EVAL.md).
    #[arg(long)]
    pub fix_distortion: bool,
    #[command(flatten)]
    pub feet: crate::cli::args::FeetArgs,
    /// Where the joints between handles that share vertices are closed: on the finished motion, at
    /// every denoising step as well, or never (the network's raw translations).
    #[arg(long, value_enum, default_value_t = ArticulateArg::default_mode())]
    pub articulate: ArticulateArg,
    #[command(flatten)]
    pub joints: crate::cli::args::JointArgs,
    /// Keep these handles of --base and regenerate the rest.
    #[arg(long, value_enum)]
    pub lock: Option<LockArg>,
    /// The take to edit: a GLB of this character (TapMo's handle bones are read exactly; any other
    /// skinned take of the same mesh, such as an export onto its own skeleton, is fitted with the rig and
    /// the fit error printed), or a motion written by --save-motion.
    #[arg(long)]
    pub base: Option<PathBuf>,
    /// The GLB to write (atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// The bones the GLB carries: the character's own skeleton, skin and names when it has them
    /// (the motion fitted onto its joints; the fit error is printed), or TapMo's handle bones (a
    /// tree named after body parts, exactly the motion shown).
    #[arg(long, value_enum, default_value_t = Bones::Auto)]
    pub bones: Bones,
    /// Also write the take as BVH (metres), on the same bones as the GLB.
    #[arg(long)]
    pub bvh: Option<PathBuf>,
    /// A contact sheet of 8 frames.
    #[arg(long)]
    pub preview: Option<PathBuf>,
    /// Also write the handle motion as JSON (to edit it later with --lock/--base).
    #[arg(long)]
    pub save_motion: Option<PathBuf>,
    /// Diffusion weights (default: the shipped assets/models/diffusion.bpk).
    #[arg(long)]
    pub weights: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SamplerArg {
    Ddim,
    Ddpm,
}

impl From<SamplerArg> for Sampler {
    fn from(s: SamplerArg) -> Self {
        match s {
            SamplerArg::Ddim => Self::Ddim,
            SamplerArg::Ddpm => Self::Ddpm,
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub enum LockArg {
    LowerBody,
    UpperBody,
}

impl From<LockArg> for BodyPreset {
    fn from(l: LockArg) -> Self {
        match l {
            LockArg::LowerBody => Self::LowerBody,
            LockArg::UpperBody => Self::UpperBody,
        }
    }
}

/// Which bones an exported take carries.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Bones {
    /// The character's own skeleton when it has one, else the handle bones.
    Auto,
    /// The character's own skeleton (an error for a mesh without one).
    Own,
    /// TapMo's handle bones: exactly the motion shown, and a take `--base` reads back exactly.
    Handles,
}

/// Clips longer than the model's window, as chained clips of the same prompt (printing a note). The
/// first clip may fill the window; a chained one shares [`OVERLAP`] frames of it with the clip before.
fn fit_to_window(segments: Vec<Segment>, max_frames: usize) -> Vec<Segment> {
    let fps = tapmo::rig::FPS;
    let mut out: Vec<Segment> = Vec::new();
    for s in segments {
        let first = max_frames as f32 / fps;
        let chained = max_frames.saturating_sub(OVERLAP).max(1) as f32 / fps;
        let max_seconds = if out.is_empty() { first } else { chained };
        if s.seconds <= max_seconds + 1e-3 {
            out.push(s);
            continue;
        }
        let n = (s.seconds / chained).ceil() as usize;
        let each = s.seconds / n as f32;
        eprintln!(
            "note: '{}' asks for {:.1} s; the model makes at most {max_seconds:.1} s at once, so it is \
             generated as {n} chained clips of {each:.1} s",
            s.prompt, s.seconds
        );
        out.extend((0..n).map(|_| Segment {
            prompt: s.prompt.clone(),
            seconds: each,
        }));
    }
    out
}

/// The diffusion model (`weights`, or the shipped one), the handle predictor (`handle_weights`, or the
/// shipped one) and the text encoder.
pub fn load_networks(
    weights: Option<&Path>,
    handle_weights: Option<&Path>,
    device: &Device,
) -> anyhow::Result<(MotionDiffusion, HandlePredictor, MiniLm)> {
    let weights = weights
        .map(Path::to_path_buf)
        .unwrap_or_else(tapmo::diffusion::default_weights);
    let predictor = match handle_weights {
        Some(p) => HandlePredictor::load(p, device)?,
        None => HandlePredictor::load_default(device)?,
    };
    Ok((
        MotionDiffusion::load(&weights, device)?,
        predictor,
        MiniLm::load_default(device)?,
    ))
}

pub fn run(a: AnimateArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.seconds > 0.0 && a.seconds.is_finite(),
        "--seconds {}: expected a positive number of seconds",
        a.seconds
    );
    anyhow::ensure!(
        (1..=1000).contains(&a.steps),
        "--steps {}: expected 1 to 1000 denoising steps",
        a.steps
    );
    let (guidance, guidance_interval) = a.guidance.options()?;
    anyhow::ensure!(
        a.smooth.is_finite() && (0.0..=20.0).contains(&a.smooth),
        "--smooth {}: expected 0 to 20 frames",
        a.smooth
    );
    let device = Device::flex();
    let t0 = Instant::now();
    let (model, mut predictor, encoder) = load_networks(a.weights.as_deref(), None, &device)?;
    a.skin.apply(&mut predictor)?;
    let character = tapmo::mesh::load(&a.mesh)?;
    let mesh = &character.mesh;
    let pred = predictor
        .predict_character(mesh, character.rig.as_ref(), UpAxis::Y)
        .with_context(|| format!("rigging {}", a.mesh.display()))?;
    let nrig = NormalizedRig::new(&pred.rig, &mesh.positions);
    eprintln!("loaded and rigged in {:.2} s", t0.elapsed().as_secs_f64());
    for line in crate::cli::args::skin_lines(&pred) {
        eprintln!("{line}");
    }
    let mut segments: Vec<Segment> = Vec::new();
    for p in &a.prompt {
        segments.extend(tapmo::diffusion::animate::parse_chain(p, a.seconds)?);
    }
    let segments = if a.base.is_some() {
        segments
    } else {
        fit_to_window(segments, model.meta.config.max_frames)
    };
    let options = SampleOptions {
        frames: 1,
        steps: a.steps,
        guidance,
        guidance_interval,
        seed: a.seed,
        sampler: a.sampler.into(),
        smoothing: a.smooth,
        adaptation: false,
        articulate: a.articulate.into(),
        joints: a.joints.options(),
    };
    let cancel = AtomicBool::new(false);
    let base = match (a.lock.map(BodyPreset::from), &a.base) {
        (Some(preset), Some(base_path)) => Some((
            read_base(base_path, &mesh.positions, &pred.rig)?,
            Keep::from(preset),
        )),
        (Some(_), None) => {
            anyhow::bail!("--lock needs --base: the motion whose locked parts are kept")
        }
        (None, Some(_)) => anyhow::bail!("--base needs --lock lower-body or upper-body"),
        (None, None) => None,
    };
    let t1 = Instant::now();
    let bar = indicatif::ProgressBar::new((a.steps * segments.len()) as u64);
    let job = OnMesh {
        shape_feature: &pred.shape_feature,
        nrig: &nrig,
        positions: &mesh.positions,
        triangles: &mesh.triangles,
        keep: base.as_ref().map(|(m, k)| (m, k)),
        refine: a.fix_distortion,
        plant_feet: !a.feet.free_feet,
        step_feet: !a.feet.no_steps,
    };
    let motion = generate_on_mesh(
        &model,
        &encoder,
        &job,
        &segments,
        &options,
        &cancel,
        |seg, p| bar.set_position((seg * a.steps + p.step) as u64),
    )?;
    bar.finish_and_clear();
    let elapsed = t1.elapsed().as_secs_f64();
    let own = match (a.bones, character.rig.as_ref()) {
        (Bones::Handles, _) | (Bones::Auto, None) => None,
        (_, Some(skeletal)) => Some(skeletal),
        (Bones::Own, None) => anyhow::bail!(
            "--bones own: {} has no skeleton (no skin) to write the motion onto; use --bones handles",
            a.mesh.display()
        ),
    };
    // Blender names the action after the take.
    let take_name = segments
        .iter()
        .map(|s| s.prompt.as_str())
        .collect::<Vec<_>>()
        .join(" then ");
    let takes = [tapmo::export::NamedMotion {
        name: &take_name,
        motion: &motion,
    }];
    let r = tapmo::export::export_takes(&a.out, mesh, &pred.rig, &takes, own, a.bvh.as_deref())
        .with_context(|| format!("exporting {}", a.out.display()))?;
    let bones = match (own, r.fit) {
        (Some(skeletal), Some(fit)) => format!(
            "on its own skeleton ({} joints; fit to the handle motion: mean {:.2} %, max {:.2} % of height)",
            skeletal.skeleton.len(),
            fit.mean * 100.0,
            fit.max * 100.0
        ),
        _ => format!("on {} handle bones", pred.rig.handle_count()),
    };
    let bytes = r.bytes;
    outln!(
        "wrote {}: {} frames ({:.1} s) {bones}, generated in {elapsed:.1} s ({} steps{}), {} KiB",
        a.out.display(),
        motion.frame_count(),
        motion.duration(),
        a.steps,
        if a.fix_distortion {
            ", distortion fixed"
        } else {
            ""
        },
        bytes / 1024
    );
    if let (Some(p), Some(joints)) = (&a.bvh, r.bvh_joints) {
        outln!("wrote {} ({joints} joints)", p.display());
    }
    if let Some(p) = &a.save_motion {
        let json = serde_json::to_vec(&motion)?;
        tapmo::error::write_atomic(p, &json)?;
        outln!("wrote {}", p.display());
    }
    if let Some(p) = &a.preview {
        contact_sheet(mesh, &pred.rig, &motion, p)?;
        outln!("wrote {}", p.display());
    }
    Ok(())
}

/// The take to edit: a GLB/glTF of this character (TapMo's handle bones, read exactly, or any skinned
/// take of the same mesh, such as an export onto its own skeleton, fitted with the rig), or a motion JSON
/// written by `--save-motion`; in the mesh's units.
fn read_base(
    path: &Path,
    rest: &[glam::Vec3],
    rig: &tapmo::motion::HandleRig,
) -> anyhow::Result<HandleMotion> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default();
    if ext == "glb" || ext == "gltf" {
        let t = Instant::now();
        let character = tapmo::mesh::load(path)?;
        let take = tapmo::export::take_from_export(path, &character, rest, rig)?;
        if let tapmo::export::TakeSource::Refitted {
            clip,
            joints,
            mean_error,
            worst_frame_error,
        } = &take.source
        {
            outln!(
                "base: '{clip}' on {joints} joints of {}, fitted with the rig's handles in {:.1} s: mean vertex error {:.2} % of height (worst frame {:.2} %)",
                path.display(),
                t.elapsed().as_secs_f64(),
                mean_error * 100.0,
                worst_frame_error * 100.0
            );
        }
        return Ok(take.motion);
    }
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let base: HandleMotion = serde_json::from_str(&text).with_context(|| {
        format!(
            "{}: expected a GLB exported by TapMo or a motion written by `tapmo animate --save-motion`",
            path.display()
        )
    })?;
    anyhow::ensure!(
        base.handle_count == rig.handle_count(),
        "{}: the motion moves {} handles, this character's rig has {}",
        path.display(),
        base.handle_count,
        rig.handle_count()
    );
    Ok(base)
}

/// Eight frames side by side (front view, one framing for all).
pub fn contact_sheet(
    mesh: &tapmo::mesh::Mesh,
    rig: &tapmo::motion::HandleRig,
    motion: &HandleMotion,
    path: &Path,
) -> anyhow::Result<()> {
    let colors = vec![SHEET_GREY; mesh.vertex_count()];
    contact_sheet_coloured(mesh, rig, motion, &colors, path)
}

/// The contact sheet's clay colour.
pub const SHEET_GREY: [f32; 3] = [0.75, 0.78, 0.85];

/// As [`contact_sheet`], each vertex in its own colour.
pub fn contact_sheet_coloured(
    mesh: &tapmo::mesh::Mesh,
    rig: &tapmo::motion::HandleRig,
    motion: &HandleMotion,
    colors: &[[f32; 3]],
    path: &Path,
) -> anyhow::Result<()> {
    let posed: Vec<Vec<glam::Vec3>> = sheet_frames(motion.frame_count())
        .map(|f| drive(&mesh.positions, rig, &motion.frame(f)))
        .collect();
    pose_sheet(&posed, &mesh.triangles, colors, path)
}

/// The eight frames of `n` a contact sheet shows, first to last.
pub fn sheet_frames(n: usize) -> impl Iterator<Item = usize> {
    (0..8).map(move |i| i * n.saturating_sub(1) / 7)
}

/// Poses side by side, front views above and the same from the side below (where the steps show).
pub fn pose_sheet(
    posed: &[Vec<glam::Vec3>],
    triangles: &[[u32; 3]],
    colors: &[[f32; 3]],
    path: &Path,
) -> anyhow::Result<()> {
    let size = 256;
    let mut sheet = tapmo::render::Image::new(size * posed.len(), size * 2, [40, 42, 48]);
    // Each frame is centred on itself, so the largest frame sets the scale, not the path.
    let half = (posed.iter())
        .filter_map(|p| tapmo::math::Aabb::from_points(p))
        .map(|b| b.size())
        .reduce(glam::Vec3::max)
        .context("empty motion")?
        * 0.5;
    for (row, view) in [tapmo::render::View::Front, tapmo::render::View::Side]
        .into_iter()
        .enumerate()
    {
        for (i, p) in posed.iter().enumerate() {
            let img = tapmo::render::render_centred(p, triangles, colors, view, size, half);
            sheet.blit(&img, i * size, row * size);
        }
    }
    sheet.save_png(path)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_clips_are_chained_within_the_window_and_short_ones_kept() {
        let seg = |p: &str, s: f32| Segment {
            prompt: p.into(),
            seconds: s,
        };
        // A 196-frame window: 9.8 s for the first clip, 9.3 s for one chained after it.
        let out = fit_to_window(vec![seg("walk", 9.8), seg("run", 20.0)], 196);
        assert_eq!(out.len(), 4);
        assert_eq!(out[0].seconds, 9.8);
        assert!(
            out[1..]
                .iter()
                .all(|s| s.prompt == "run" && s.seconds <= 9.3 + 1e-4)
        );
        let total: f32 = out[1..].iter().map(|s| s.seconds).sum();
        assert!((total - 20.0).abs() < 1e-4);
        assert_eq!(fit_to_window(vec![seg("wave", 3.0)], 196).len(), 1);
    }
}
