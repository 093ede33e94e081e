//! `tapmo data characters`: seeded procedural characters as skinned GLB files, a table of what each is,
//! and a contact sheet (each character at rest coloured by bone, and in a random pose through its skin).

use anyhow::Context;
use glam::{Quat, Vec3};
use std::fmt::Write as _;
use std::path::PathBuf;

use tapmo::characters::{Kind, Options, generate};
use tapmo::math::Rng;
use tapmo::render::{Image, View, handle_color, render};

#[derive(clap::Args)]
pub struct CharactersArgs {
    /// How many characters.
    #[arg(long, default_value_t = 24)]
    pub count: usize,
    /// Seed of the first character; character i has seed S + i.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The folder to write (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Only this kind (else a mix: half humanoids).
    #[arg(long, value_enum)]
    pub kind: Option<KindArg>,
    /// Aim at this many vertices (else 1k–50k, log-uniform).
    #[arg(long)]
    pub vertices: Option<usize>,
    /// Characters on the contact sheet at most.
    #[arg(long, default_value_t = 48)]
    pub sheet: usize,
}

#[derive(Clone, Copy, clap::ValueEnum)]
pub enum KindArg {
    Humanoid,
    Quadruped,
    Bird,
    Fish,
    Serpent,
    Crawler,
}

impl From<KindArg> for Kind {
    fn from(k: KindArg) -> Self {
        match k {
            KindArg::Humanoid => Kind::Humanoid,
            KindArg::Quadruped => Kind::Quadruped,
            KindArg::Bird => Kind::Bird,
            KindArg::Fish => Kind::Fish,
            KindArg::Serpent => Kind::Serpent,
            KindArg::Crawler => Kind::Crawler,
        }
    }
}

const CELL: usize = 192;

pub fn run(a: CharactersArgs) -> anyhow::Result<()> {
    anyhow::ensure!(a.count >= 1, "--count must be at least 1");
    if let Some(v) = a.vertices {
        anyhow::ensure!(
            (200..=2_000_000).contains(&v),
            "--vertices {v}: expected 200 to 2,000,000"
        );
    }
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let options = Options {
        kind: a.kind.map(Kind::from),
        vertices: a.vertices,
    };
    let shown = a.count.min(a.sheet);
    let cols = 4usize.min(shown.max(1));
    let rows = shown.div_ceil(cols);
    let mut sheet = Image::new(cols * 2 * CELL, rows * CELL, [40, 42, 48]);
    let mut table =
        String::from("file\tkind\tstyle\tpose\tshading\tvertices\ttriangles\tjoints\tpieces\n");
    let t0 = std::time::Instant::now();
    for i in 0..a.count {
        let seed = a.seed + i as u64;
        let p = generate(seed, &options).with_context(|| format!("character of seed {seed}"))?;
        let c = &p.character;
        let rig = c.rig.as_ref().context("a procedural character has a rig")?;
        let file = format!("{}.glb", p.name);
        tapmo::export::export_skeletal_glb(&a.out.join(&file), &c.mesh, rig, &[])?;
        let _ = writeln!(
            table,
            "{file}\t{}\t{:?}\t{:?}\t{}\t{}\t{}\t{}\t{}",
            p.kind.name(),
            p.style,
            p.pose,
            if p.flat { "flat" } else { "smooth" },
            c.mesh.vertex_count(),
            c.mesh.triangles.len(),
            rig.skeleton.len(),
            c.mesh.groups.len()
        );
        if i < shown {
            let (x, y) = ((i % cols) * 2 * CELL, (i / cols) * CELL);
            // People from the front; bodies that run along Z (animals, fish, snakes) from the side.
            let view = if p.kind == Kind::Humanoid {
                View::Front
            } else {
                View::Side
            };
            let (rest, posed) = pictures(c, seed, view);
            sheet.blit(&rest, x, y);
            sheet.blit(&posed, x + CELL, y);
        }
    }
    tapmo::error::write_atomic(&a.out.join("characters.tsv"), table.as_bytes())?;
    let sheet_path = a.out.join("contact-sheet.png");
    sheet.save_png(&sheet_path)?;
    outln!(
        "wrote {} characters to {} in {:.1} s (characters.tsv, {})",
        a.count,
        a.out.display(),
        t0.elapsed().as_secs_f64(),
        sheet_path.display()
    );
    Ok(())
}

/// The character at rest coloured by its heaviest joint, and in a random pose through its own skin.
fn pictures(c: &tapmo::mesh::Character, seed: u64, view: View) -> (Image, Image) {
    let Some(rig) = c.rig.as_ref() else {
        return (
            Image::new(CELL, CELL, [40, 42, 48]),
            Image::new(CELL, CELL, [40, 42, 48]),
        );
    };
    let m = &c.mesh;
    let by_bone: Vec<[f32; 3]> = (0..m.vertex_count())
        .map(|v| {
            let j = rig
                .skin
                .influences(v)
                .max_by(|a, b| a.1.total_cmp(&b.1))
                .map(|(j, _)| j as usize)
                .unwrap_or(0);
            handle_color(j)
        })
        .collect();
    let rest = render(
        &m.positions,
        &m.triangles,
        &by_bone,
        &[],
        view,
        CELL,
        &m.positions,
    );
    let mut rng = Rng(seed.wrapping_mul(31) ^ 0x5EED);
    let sk = &rig.skeleton;
    let pose: Vec<tapmo::math::Transform> = sk
        .rest_local
        .iter()
        .enumerate()
        .map(|(j, t)| {
            let mut t = *t;
            if sk.parents[j].is_some() {
                let axis = Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5)
                    .normalize_or(Vec3::X);
                t.rotation =
                    (t.rotation * Quat::from_axis_angle(axis, rng.range(-0.6, 0.6))).normalize();
            }
            t
        })
        .collect();
    let ib = sk.inverse_bind();
    let posed = tapmo::rig::linear_blend_skinning(
        &m.positions,
        &rig.skin,
        &sk.skinning_matrices(&pose, &ib),
    );
    let colours: Vec<[f32; 3]> = {
        let mut per = vec![[0.7f32, 0.7, 0.7]; m.vertex_count()];
        for g in &m.groups {
            let col = m
                .materials
                .get(g.material)
                .map(|x| x.base_color)
                .unwrap_or([0.7; 4]);
            for t in &m.triangles[g.triangles.clone()] {
                for &v in t {
                    per[v as usize] = [col[0], col[1], col[2]];
                }
            }
        }
        per
    };
    let posed_img = render(&posed, &m.triangles, &colours, &[], view, CELL, &posed);
    (rest, posed_img)
}
