//! `tapmo data body`: a template body's (or a procedural humanoid's) figures, a picture of its skin, a GLB
//! of it playing a take, or a contact sheet of the take on it.

use anyhow::Context;
use clap::ValueEnum;
use std::path::PathBuf;

use tapmo::data::body::{BodyShape, Proportions, proportioned_body};
use tapmo::data::retarget::HumanoidRetarget;

#[derive(clap::Args)]
pub struct BodyArgs {
    #[arg(long, env = "TAPMO_DATA")]
    pub data: PathBuf,
    #[arg(long, value_enum, default_value_t = ShapeArg::Slim)]
    pub shape: ShapeArg,
    /// A seeded body of varied proportions (as `tapmo data build --varied-bodies` makes) instead.
    #[arg(long)]
    pub seed: Option<u64>,
    /// The procedural humanoid of this seed instead (as `tapmo data build --procedural-humanoids`
    /// makes it), the take retargeted onto its own skeleton.
    #[arg(long, conflicts_with = "seed")]
    pub humanoid: Option<u64>,
    /// The Bandai take the GLB plays.
    #[arg(long, default_value = "dataset-2_walk_normal_001")]
    pub take: String,
    #[arg(long)]
    pub out: Option<PathBuf>,
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// A contact sheet of the take on the body through its own skin (as `tapmo animate --preview`
    /// draws one): eight frames, front above, side below.
    #[arg(long)]
    pub sheet: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum ShapeArg {
    Slim,
    Heavy,
}

impl From<ShapeArg> for BodyShape {
    fn from(s: ShapeArg) -> Self {
        match s {
            ShapeArg::Slim => Self::Slim,
            ShapeArg::Heavy => Self::Heavy,
        }
    }
}

/// Prints a template body's figures; with `png`, a picture coloured by its joints; with `out`, a GLB of the
/// body playing `take` (skinned to handles made from its joints, like `tapmo bake`).
pub fn run(a: BodyArgs) -> anyhow::Result<()> {
    let (take, out, png) = (a.take.as_str(), a.out.as_deref(), a.png.as_deref());
    let (takes, reference) = tapmo::data::bandai::takes_and_reference(&a.data)?;
    let find = |id: &str| takes.iter().find(|t| t.id == id);
    let (id, c, retarget) = match a.humanoid {
        Some(seed) => {
            let p = tapmo::data::build::procedural_humanoid(seed)?;
            let rig = p
                .character
                .rig
                .as_ref()
                .context("procedural humanoid without a skeleton")?;
            let r = HumanoidRetarget::new(
                &rig.skeleton,
                &reference.skeleton,
                &reference.clip.frames[0],
            )?;
            (p.name, p.character, Some(r))
        }
        None => {
            let shape = match a.seed {
                Some(s) => Proportions::seeded(s),
                None => BodyShape::from(a.shape).proportions(),
            };
            let c = proportioned_body(&reference.skeleton, &reference.clip.frames[0], &shape)?;
            (shape.id, c, None)
        }
    };
    let rig = c.rig.as_ref().context("body without a skeleton")?;
    let on_body = |clip: &tapmo::rig::Clip| match &retarget {
        Some(r) => r.clip(clip),
        None => tapmo::data::body::retargeted_clip(&rig.skeleton, clip),
    };
    let topo = tapmo::mesh::Topology::build(&c.mesh);
    outln!(
        "{}: {} vertices, {} triangles, {} components, height {:.3} m",
        id,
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
        let clip = on_body(&t.clip)?;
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
    if let Some(sheet) = a.sheet.as_deref() {
        let t = find(take).with_context(|| format!("no take '{take}' in the Bandai archives"))?;
        let clip = on_body(&t.clip)?;
        let posed = tapmo::bake::pose_clip(&c.mesh.positions, rig, &clip);
        let n = posed.len();
        let picks: Vec<Vec<glam::Vec3>> = crate::cli::animate::sheet_frames(n)
            .map(|f| posed[f].clone())
            .collect();
        let colors = vec![crate::cli::animate::SHEET_GREY; c.mesh.vertex_count()];
        crate::cli::animate::pose_sheet(&picks, &c.mesh.triangles, &colors, sheet)?;
        outln!("wrote {} ({take}, eight of {n} frames)", sheet.display());
    }
    Ok(())
}
