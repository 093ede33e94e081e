//! `tapmo data fitting`: how a fit of real motion through a predicted rig keeps its joints, for choosing
//! the dataset build's joint weight and the sampler's closing. Bandai takes on a template body, fitted
//! with each joint weight, then closed the sampler's ways: fit error, joint gap and torn edges of each.

use std::path::PathBuf;

use tapmo::data::bandai::takes_and_reference;
use tapmo::data::body::{BodyShape, Proportions, proportioned_body, retargeted_clip};
use tapmo::motion::articulate::{Articulation, Closing, DEFAULT_ANCHOR, HARD_ANCHOR};
use tapmo::motion::{FitOptions, drive_motion, fit, mean_vertex_distance, torn_edges};

#[derive(clap::Args)]
pub struct FittingArgs {
    /// The data folder (holding bandai/).
    #[arg(long, env = "TAPMO_DATA")]
    pub data: PathBuf,
    /// Handle predictor weights (default: the shipped assets/models/handles.bpk).
    #[arg(long)]
    pub weights: Option<PathBuf>,
    /// Joint weights of the fit to compare.
    #[arg(long, value_delimiter = ',', default_value = "0,1,10,100")]
    pub joint_weights: Vec<f32>,
    /// Every n-th Bandai take (their first 6 s).
    #[arg(long, default_value_t = 80)]
    pub take_every: usize,
    /// Block-coordinate refinement rounds (the build's default).
    #[arg(long, default_value_t = 2)]
    pub refine: usize,
    /// A seeded body of varied proportions instead of the slim template.
    #[arg(long)]
    pub body_seed: Option<u64>,
    /// Weights a vertex must have in both handles to count towards their joint (the sampler's 0.001
    /// when left out); each gives its own rows.
    #[arg(long, value_delimiter = ',')]
    pub min_shares: Vec<f32>,
    /// Powers of the skinning weight in the per-handle rigid fit (`FitOptions::rotation_power`).
    #[arg(long, value_delimiter = ',', default_value = "1")]
    pub rotation_powers: Vec<f32>,
    /// Rounds of the closed fit to compare (`FitOptions::closed_rounds`; 0: the free fit).
    #[arg(long, value_delimiter = ',', default_value = "0")]
    pub closed_rounds: Vec<usize>,
    /// Raise the predicted weights to this power (handle centres kept, as `tapmo tearing --sharpen`).
    #[arg(long, default_value_t = 1.0)]
    pub sharpen: f32,
    /// Also write a picture of the reference take ("raise both hands"): its real skin, the free fit
    /// through the rig and the fit closed the sampler's way (rows), coloured by handle.
    #[arg(long)]
    pub sheet: Option<PathBuf>,
}

pub fn run(a: FittingArgs) -> anyhow::Result<()> {
    for &ms in &a.min_shares {
        anyhow::ensure!(
            (0.0..1.0).contains(&ms),
            "--min-shares {ms}: expected a weight from 0 up to (not including) 1"
        );
    }
    for &p in &a.rotation_powers {
        anyhow::ensure!(
            p.is_finite() && p > 0.0,
            "--rotation-powers {p}: expected a positive power"
        );
    }
    anyhow::ensure!(
        a.sharpen.is_finite() && a.sharpen > 0.0,
        "--sharpen {}: expected a positive power",
        a.sharpen
    );
    for &l in &a.joint_weights {
        anyhow::ensure!(
            l.is_finite() && l >= 0.0,
            "--joint-weights {l}: expected a weight ≥ 0"
        );
    }
    let (takes, reference) = takes_and_reference(&a.data)?;
    let device = tapmo::compute::device(tapmo::compute::Backend::Cpu)?;
    let weights = a.weights.unwrap_or_else(tapmo::handles::default_weights);
    let mut predictor = tapmo::handles::HandlePredictor::load(&weights, &device)?;
    // As `data build` fits them: through the blend.
    predictor.set_skin(tapmo::handles::SkinOptions::BLEND)?;
    let shape = match a.body_seed {
        Some(s) => Proportions::seeded(s),
        None => BodyShape::Slim.proportions(),
    };
    let c = proportioned_body(&reference.skeleton, &reference.clip.frames[0], &shape)?;
    let skin = c
        .rig
        .as_ref()
        .ok_or_else(|| anyhow::anyhow!("body without a skin"))?;
    let rest = &c.mesh.positions;
    let height = c.mesh.height();
    let mut rig = predictor.predict(&c.mesh, tapmo::handles::UpAxis::Y)?.rig;
    if a.sharpen != 1.0 {
        rig = rig.sharpened(a.sharpen);
    }
    let edges = tapmo::mesh::Topology::build(&c.mesh).edges_in_source();
    let min_shares = if a.min_shares.is_empty() {
        vec![0.001]
    } else {
        a.min_shares.clone()
    };
    let joints: Vec<Articulation> = min_shares
        .iter()
        .map(|&ms| Articulation::with_min_share(rest, &rig, ms))
        .collect();
    if let Some(path) = &a.sheet {
        let n = reference.clip.frame_count().min(120);
        let window = tapmo::rig::Clip {
            name: reference.id.clone(),
            fps: reference.clip.fps,
            frames: reference.clip.frames[..n].to_vec(),
        };
        let clip = retargeted_clip(&skin.skeleton, &window)?;
        let posed = tapmo::bake::pose_clip(rest, skin, &clip);
        let options = FitOptions {
            refine_iterations: a.refine,
            joint_weight: a.joint_weights.first().copied().unwrap_or(0.0),
            rotation_power: a.rotation_powers.first().copied().unwrap_or(1.0),
            closed_rounds: a.closed_rounds.first().copied().unwrap_or(0),
        };
        let m = fit(rest, &rig, &posed, 20.0, options);
        let mut rows = vec![posed.clone(), drive_motion(rest, &rig, &m)];
        for all in &joints {
            let closed = all.clone().with_anchor(DEFAULT_ANCHOR).project(&m, None);
            rows.push(drive_motion(rest, &rig, &closed));
        }
        sheet(&c.mesh, &rig, &rows, path)?;
        outln!(
            "wrote {} (rows: real skin, free fit, closed at anchor {DEFAULT_ANCHOR} with min share {min_shares:?})",
            path.display()
        );
    }
    // Posed frames once per take.
    let mut posed_takes = Vec::new();
    for take in takes.iter().step_by(a.take_every.max(1)) {
        let n = take.clip.frame_count().min(120);
        let window = tapmo::rig::Clip {
            frames: take.clip.frames[..n].to_vec(),
            ..take.clip.clone()
        };
        if let Ok(clip) = retargeted_clip(&skin.skeleton, &window) {
            posed_takes.push(tapmo::bake::pose_clip(rest, skin, &clip));
        }
    }
    anyhow::ensure!(!posed_takes.is_empty(), "no take could be retargeted");
    let real: f32 = posed_takes
        .iter()
        .map(|p| torn_edges(&edges, rest, p))
        .sum::<f32>()
        / posed_takes.len() as f32;
    outln!(
        "{} takes of ≤ 6 s on {} ({} vertices) through {}; the takes themselves tear {:.2} % of edges.\n",
        posed_takes.len(),
        shape.id,
        rest.len(),
        weights.display(),
        100.0 * real
    );
    let mut head =
        "| min share | weight power | joint weight | closed rounds | fit error (% h) | joint gap (% h) | torn % |"
            .to_string();
    for (name, _) in &closings(&joints[0]) {
        head += &format!(" {name}: error / torn |");
    }
    outln!("{head}");
    outln!("|---|---|---|---|---|---|---|{}", "---|".repeat(4));
    for (&ms, all) in min_shares.iter().zip(&joints) {
        let closings = closings(all);
        let mut settings = Vec::new();
        for &p in &a.rotation_powers {
            for &l in &a.joint_weights {
                settings.extend(a.closed_rounds.iter().map(|&r| (p, l, r)));
            }
        }
        for (power, lambda, rounds) in settings {
            let options = FitOptions {
                refine_iterations: a.refine,
                joint_weight: lambda,
                rotation_power: power,
                closed_rounds: rounds,
            };
            let mut sums = vec![0.0f32; 3 + 2 * closings.len()];
            for posed in &posed_takes {
                let m = fit(rest, &rig, posed, 20.0, options);
                let d = drive_motion(rest, &rig, &m);
                sums[0] += mean_vertex_distance(&d, posed) / height;
                sums[1] += all.mean_gap(&m) / height;
                sums[2] += torn_edges(&edges, rest, &d);
                for (i, (_, art)) in closings.iter().enumerate() {
                    let dc = drive_motion(rest, &rig, &art.project(&m, None));
                    sums[3 + 2 * i] += mean_vertex_distance(&dc, posed) / height;
                    sums[4 + 2 * i] += torn_edges(&edges, rest, &dc);
                }
            }
            let pct = |x: f32| 100.0 * x / posed_takes.len() as f32;
            let mut row = format!(
                "| {ms} | {power} | {lambda} | {rounds} | {:.2} | {:.2} | {:.2} |",
                pct(sums[0]),
                pct(sums[1]),
                pct(sums[2])
            );
            for i in 0..closings.len() {
                row += &format!(
                    " {:.2} / {:.2} |",
                    pct(sums[3 + 2 * i]),
                    pct(sums[4 + 2 * i])
                );
            }
            outln!("{row}");
        }
    }
    Ok(())
}

/// The sampler's ways of closing the joints, named.
fn closings(all: &Articulation) -> [(&'static str, Articulation); 4] {
    [
        (
            "all joints, anchor 0.1",
            all.clone().with_anchor(DEFAULT_ANCHOR),
        ),
        ("all joints, hard", all.clone().with_anchor(HARD_ANCHOR)),
        (
            "tree, anchor 0.1",
            all.clone()
                .with_closing(Closing::Tree)
                .with_anchor(DEFAULT_ANCHOR),
        ),
        (
            "tree, hard",
            all.clone()
                .with_closing(Closing::Tree)
                .with_anchor(HARD_ANCHOR),
        ),
    ]
}

/// Rows of posed frames (each `[frame][vertex]`), six columns across the take, coloured by handle.
fn sheet(
    mesh: &tapmo::mesh::Mesh,
    rig: &tapmo::motion::HandleRig,
    rows: &[Vec<Vec<glam::Vec3>>],
    path: &std::path::Path,
) -> anyhow::Result<()> {
    let colors = tapmo::render::weight_colors(&rig.weights, mesh.vertex_count(), rig.handles.len());
    let (cols, size) = (6, 200);
    let mut img = tapmo::render::Image::new(cols * size, rows.len() * size, [40, 42, 48]);
    let all: Vec<glam::Vec3> = rows.iter().flatten().flatten().copied().collect();
    let b = tapmo::math::Aabb::from_points(&all).ok_or_else(|| anyhow::anyhow!("empty take"))?;
    for (r, frames) in rows.iter().enumerate() {
        let n = frames.len();
        for col in 0..cols {
            let f = col * n.saturating_sub(1) / (cols - 1);
            let pic = tapmo::render::render_centred(
                &frames[f],
                &mesh.triangles,
                &colors,
                tapmo::render::View::Front,
                size,
                b.size() * 0.5,
            );
            img.blit(&pic, col * size, r * size);
        }
    }
    img.save_png(path)?;
    Ok(())
}
