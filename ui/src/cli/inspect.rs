//! `tapmo inspect`: what a mesh file holds.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use tapmo::mesh::{Character, Topology};

#[derive(clap::Args)]
pub struct InspectArgs {
    /// An .obj, .gltf or .glb file.
    pub file: PathBuf,
}

pub fn run(a: InspectArgs) -> anyhow::Result<()> {
    let c = tapmo::mesh::load(&a.file)?;
    outln!("{}", describe(&a.file, &c).trim_end());
    Ok(())
}

/// The text `tapmo inspect` prints (also shown by the app).
pub fn describe(path: &Path, c: &Character) -> String {
    let m = &c.mesh;
    let topo = Topology::build(m);
    let mut s = String::new();
    let _ = writeln!(s, "{}", path.display());
    let _ = writeln!(
        s,
        "vertices   {} ({} welded)",
        m.vertex_count(),
        topo.vertex_count()
    );
    let _ = writeln!(s, "faces      {}", m.triangles.len());
    let _ = writeln!(s, "edges      {}", topo.edges.len());
    let _ = writeln!(s, "components {}", topo.component_count);
    if let Some(b) = m.bounds() {
        let _ = writeln!(
            s,
            "bounds     min {:.3?} max {:.3?} (height {:.3})",
            b.min.to_array(),
            b.max.to_array(),
            b.size().y
        );
    }
    let _ = writeln!(
        s,
        "uvs        {}",
        if m.uvs.is_empty() { "no" } else { "yes" }
    );
    let _ = writeln!(s, "materials  {}", m.materials.len());
    for (i, mat) in m.materials.iter().enumerate() {
        let tex = mat
            .base_color_texture
            .as_ref()
            .map(|t| format!(", texture {} ({} bytes)", t.mime_type, t.bytes.len()))
            .unwrap_or_default();
        let _ = writeln!(s, "  {i}: {} colour {:.2?}{tex}", mat.name, mat.base_color);
    }
    match &c.rig {
        None => {
            let _ = writeln!(s, "skeleton   none");
        }
        Some(rig) => {
            let sk = &rig.skeleton;
            let _ = writeln!(
                s,
                "skeleton   {} joints, up to {} influences per vertex",
                sk.len(),
                rig.skin.max_influences()
            );
            let depth = sk.depths();
            let totals = rig.skin.joint_totals(sk.len());
            for j in 0..sk.len() {
                let _ = writeln!(
                    s,
                    "  {:indent$}{} (weight {:.1})",
                    "",
                    sk.names[j],
                    totals[j],
                    indent = depth[j] * 2
                );
            }
            let _ = writeln!(s, "clips      {}", rig.clips.len());
            for clip in &rig.clips {
                let _ = writeln!(
                    s,
                    "  {} — {} frames, {:.2} s",
                    clip.name,
                    clip.frame_count(),
                    clip.duration()
                );
            }
        }
    }
    s
}
