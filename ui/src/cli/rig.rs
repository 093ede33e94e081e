//! `tapmo rig`: handles and skinning weights predicted for any mesh.

use anyhow::Context;
use burn::prelude::Device;
use clap::ValueEnum;
use std::path::PathBuf;
use std::time::Instant;

use tapmo::handles::{HandlePredictor, UpAxis};

#[derive(clap::Args)]
pub struct RigArgs {
    /// An .obj, .gltf or .glb file.
    pub mesh: PathBuf,
    #[command(flatten)]
    pub skin: crate::cli::args::SkinArgs,
    /// Write handles, weights and the shape feature as JSON.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write a picture of the mesh coloured by handle, with handle dots (root in red).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// The mesh's up axis (glTF is Y-up; many OBJ exports are Z-up).
    #[arg(long, value_enum, default_value_t = UpArg::Y)]
    pub up: UpArg,
    /// Network weights (default: the shipped assets/models/handles.bpk).
    #[arg(long)]
    pub weights: Option<PathBuf>,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum UpArg {
    Y,
    Z,
}

impl From<UpArg> for UpAxis {
    fn from(u: UpArg) -> Self {
        match u {
            UpArg::Y => Self::Y,
            UpArg::Z => Self::Z,
        }
    }
}

pub fn run(a: RigArgs) -> anyhow::Result<()> {
    let (mesh_path, out, png) = (a.mesh.as_path(), a.out.as_deref(), a.png.as_deref());
    let device = Device::flex();
    let mut p = match a.weights.as_deref() {
        Some(w) => HandlePredictor::load(w, &device)?,
        None => HandlePredictor::load_default(&device)?,
    };
    a.skin.apply(&mut p)?;
    let c = tapmo::mesh::load(mesh_path)?;
    let t = Instant::now();
    let pred = p
        .predict_character(&c.mesh, c.rig.as_ref(), a.up.into())
        .with_context(|| format!("rigging {}", mesh_path.display()))?;
    let dt = t.elapsed();
    let rig = &pred.rig;
    let k = rig.handle_count();
    let v = rig.vertex_count();
    let mut count = vec![0usize; k];
    for i in 0..v {
        count[rig.dominant(i)] += 1;
    }
    outln!(
        "{}: {} vertices ({} in the network's graph), {} handles, {:.0} ms",
        mesh_path.display(),
        v,
        pred.graph_vertices,
        k,
        dt.as_secs_f64() * 1e3
    );
    for line in crate::cli::args::skin_lines(&pred) {
        outln!("{line}");
    }
    outln!(
        "handles used (argmax of ≥ 0.5 % of vertices): {}",
        count
            .iter()
            .filter(|&&n| n as f32 >= 0.005 * v as f32)
            .count()
    );
    for (h, (name, pos)) in rig.names.iter().zip(&rig.handles).enumerate() {
        outln!(
            "  {name:<16} at [{:7.3} {:7.3} {:7.3}], {:5.1} % of vertices",
            pos.x,
            pos.y,
            pos.z,
            count[h] as f32 * 100.0 / v.max(1) as f32
        );
    }
    match tapmo::motion::steps::Legs::of_rig(&c.mesh.positions, rig) {
        Ok(legs) => outln!(
            "legs that step (motion::steps): {}",
            legs.describe(&rig.names).join("; ")
        ),
        Err(why) => outln!("legs that step (motion::steps): none ({why})"),
    }
    for chain in &rig.chains {
        let name = |h: usize| rig.names.get(h).cloned().unwrap_or_default();
        outln!(
            "chain from {}: {} (--no-chains keeps it one handle)",
            name(chain.parent),
            chain
                .handles
                .iter()
                .map(|&h| name(h))
                .collect::<Vec<_>>()
                .join(" → ")
        );
    }
    if let Some(out) = out {
        let sparse: Vec<Vec<(usize, f32)>> = (0..v)
            .map(|i| {
                rig.row(i)
                    .iter()
                    .copied()
                    .enumerate()
                    .filter(|(_, w)| *w >= 1e-4)
                    .collect()
            })
            .collect();
        let json = serde_json::json!({
            "mesh": mesh_path.display().to_string(),
            "names": rig.names,
            "chains": rig.chains,
            "handles": rig.handles.iter().map(|h| h.to_array()).collect::<Vec<_>>(),
            "shape_feature": pred.shape_feature,
            "weights": sparse,
            "weights_note": "per vertex, [handle, weight] pairs with weight ≥ 1e-4 (renormalise after reading)",
        });
        tapmo::error::write_atomic(out, &serde_json::to_vec(&json)?)?;
        outln!("wrote {}", out.display());
    }
    if let Some(png) = png {
        let img = tapmo::render::rig_picture(
            &c.mesh.positions,
            &c.mesh.triangles,
            &rig.weights,
            &rig.handles,
            512,
        );
        img.save_png(png)?;
        outln!("wrote {}", png.display());
    }
    Ok(())
}
