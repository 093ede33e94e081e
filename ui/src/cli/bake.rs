//! `tapmo bake`: a rigged character's clip → handles + handle motion → skinned, animated GLB.

use anyhow::Context;
use clap::ValueEnum;
use std::path::{Path, PathBuf};

use tapmo::bake::{BakeOptions, bake};
use tapmo::export::{ExportOptions, Influences, export_glb};
use tapmo::mesh::Character;

#[derive(clap::Args)]
pub struct BakeArgs {
    /// A rigged, animated .glb or .gltf.
    pub input: PathBuf,
    /// The clip to bake (as `tapmo inspect` lists it; the part after '|' is enough). May be left
    /// out when the file has one clip.
    #[arg(long)]
    pub clip: Option<String>,
    /// Where to write the GLB (written atomically).
    #[arg(long)]
    pub out: PathBuf,
    /// At most this many handles (joints merge into their parents until they fit).
    #[arg(long, default_value_t = 30)]
    pub handles: usize,
    /// Joint influences per vertex in the file.
    #[arg(long, value_enum, default_value_t = InfluencesArg::Auto)]
    pub influences: InfluencesArg,
    /// Handles from the character's own skin (`skin`), or from the handle predictor as for an
    /// unrigged mesh (`predicted`: a check of the predicted rig on real poses; prints its fit error
    /// and torn edges beside the clip's own).
    #[arg(long, value_enum, default_value_t = RigArg::Skin)]
    pub rig: RigArg,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum InfluencesArg {
    /// 4, or 8 where 4 would move a vertex by more than 0.1 % of the height.
    Auto,
    #[value(name = "4")]
    Four,
    #[value(name = "8")]
    Eight,
}

impl From<InfluencesArg> for Influences {
    fn from(i: InfluencesArg) -> Self {
        match i {
            InfluencesArg::Auto => Self::Auto,
            InfluencesArg::Four => Self::Four,
            InfluencesArg::Eight => Self::Eight,
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum RigArg {
    Skin,
    Predicted,
}

pub fn run(a: BakeArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.handles >= 1, "--handles must be at least 1");
    let (input, out, handles) = (a.input.as_path(), a.out.as_path(), a.handles);
    let c = tapmo::mesh::load(input)?;
    let clip = tapmo::bake::find_clip(&c, a.clip.as_deref())
        .with_context(|| format!("baking {}", input.display()))?
        .name
        .clone();
    let influences = Influences::from(a.influences);
    let name = clip.rsplit('|').next().unwrap_or(&clip).to_string();
    if a.rig == RigArg::Predicted {
        return bake_predicted(input, &c, &clip, out, influences, name);
    }
    let t0 = std::time::Instant::now();
    let baked = bake(
        &c,
        &clip,
        &BakeOptions {
            max_handles: handles,
            ..Default::default()
        },
    )
    .with_context(|| format!("baking {}", input.display()))?;
    let report = export_glb(
        out,
        &c.mesh,
        &baked.rig,
        &baked.motion,
        &ExportOptions {
            influences,
            animation_name: name,
        },
    )?;
    outln!(
        "baked '{clip}' of {}: {} frames, {} handles ({} joints), {:.1} s",
        input.display(),
        baked.motion.frame_count(),
        baked.rig.handle_count(),
        baked.groups.handle_of_joint.len(),
        t0.elapsed().as_secs_f32()
    );
    outln!(
        "fit error vs the skeleton: mean {:.3} % of height, worst frame {:.3} %",
        baked.mean_error * 100.0,
        baked.worst_frame_error * 100.0
    );
    report_onto_skeleton(&c, &baked.rig, &baked.motion, &clip)?;
    outln!(
        "weights: {} per vertex; top-4 vs all: mean {:.4} % max {:.4} %; top-8: mean {:.4} % max {:.4} %",
        report.influences,
        report.top4_mean * 100.0,
        report.top4_max * 100.0,
        report.top8_mean * 100.0,
        report.top8_max * 100.0
    );
    outln!("wrote {} ({} bytes)", out.display(), report.bytes);
    Ok(())
}

/// `tapmo bake --rig predicted`: the clip through the handle predictor's rig.
fn bake_predicted(
    input: &Path,
    c: &Character,
    clip: &str,
    out: &Path,
    influences: Influences,
    name: String,
) -> anyhow::Result<()> {
    let t0 = std::time::Instant::now();
    let device = burn::prelude::Device::flex();
    // The rig the app and `tapmo animate` make (limbs laid), so the check is of what users get.
    let mut predictor = tapmo::handles::HandlePredictor::load_default(&device)?;
    predictor.set_skin(tapmo::handles::SkinOptions::authoring())?;
    let pred = predictor
        .predict(&c.mesh, tapmo::handles::UpAxis::Y)
        .with_context(|| format!("rigging {}", input.display()))?;
    let clip_ref = tapmo::bake::find_clip(c, Some(clip))?;
    let r = tapmo::bake::refit(c, clip_ref, &pred.rig, Default::default())
        .with_context(|| format!("refitting {}", input.display()))?;
    let report = export_glb(
        out,
        &c.mesh,
        &pred.rig,
        &r.motion,
        &ExportOptions {
            influences,
            animation_name: name,
        },
    )?;
    outln!(
        "refitted '{clip}' of {} through the predicted rig: {} frames, {} handles, {:.1} s",
        input.display(),
        r.motion.frame_count(),
        pred.rig.handle_count(),
        t0.elapsed().as_secs_f32()
    );
    outln!(
        "fit error vs the skeleton: mean {:.3} % of height, worst frame {:.3} %",
        r.mean_error * 100.0,
        r.worst_frame_error * 100.0
    );
    outln!(
        "torn edges (length beyond ×1.5 or ÷1.5 of rest, mean over frames): the clip {:.2} %, the refit {:.2} %",
        r.torn_reference * 100.0,
        r.torn_fit * 100.0
    );
    report_onto_skeleton(c, &pred.rig, &r.motion, clip)?;
    outln!("wrote {} ({} bytes)", out.display(), report.bytes);
    Ok(())
}

/// The handle motion written back onto the character's own skeleton (what an export of a rigged
/// character does), and how far its skin then is from the handle-driven mesh.
fn report_onto_skeleton(
    c: &Character,
    rig: &tapmo::motion::HandleRig,
    motion: &tapmo::motion::HandleMotion,
    clip: &str,
) -> anyhow::Result<()> {
    let Some(skeletal) = c.rig.as_ref() else {
        return Ok(());
    };
    let (_, fit) = tapmo::export::clip_on_skeleton(&c.mesh.positions, skeletal, rig, motion, clip)?;
    outln!(
        "back onto its own {} joints: mean {:.3} % of height, max {:.3} %",
        skeletal.skeleton.len(),
        fit.mean * 100.0,
        fit.max * 100.0
    );
    Ok(())
}
