//! `tapmo train handles`: the Mesh Handle Predictor.

use anyhow::Context;
use burn::prelude::Device;
use std::path::PathBuf;
use std::time::Instant;

use crate::cli::args::DeviceArg;
use tapmo::handles::HandlePredictor;
use tapmo::handles::data::load_quaternius;
use tapmo::handles::eval::{evaluate, slot_table, table};
use tapmo::handles::model::HandleNetConfig;
use tapmo::handles::train::{Start, TrainOptions, train};

#[derive(clap::Args)]
pub struct HandlesArgs {
    /// The data folder (holding quaternius/).
    #[arg(long, env = "TAPMO_DATA")]
    pub data: PathBuf,
    #[arg(long, default_value = "assets/models/handles.bpk")]
    pub out: PathBuf,
    /// Total steps of the run (a resumed run continues to this count).
    #[arg(long, default_value_t = 6000)]
    pub steps: usize,
    /// Stop (with a checkpoint) after this many minutes of this invocation.
    #[arg(long)]
    pub minutes: Option<f64>,
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Train without the semantic-consistency term (for the ablation).
    #[arg(long)]
    pub no_semantic: bool,
    /// Where the network trains: `cpu` (flex), or `wgpu` (GPU; needs a build with `--features wgpu`).
    #[arg(long, value_enum, default_value_t = DeviceArg::Cpu)]
    pub device: DeviceArg,
    /// Do not train: evaluate these weights on the validation characters and print the table.
    #[arg(long)]
    pub eval_only: Option<PathBuf>,
    /// Also train on this many procedural characters (seeds 1…N; `tapmo data characters`).
    #[arg(long, default_value_t = 0)]
    pub procedural: usize,
    /// Also validate on this many procedural characters of seeds never trained on (from 1,000,000).
    #[arg(long, default_value_t = 0)]
    pub procedural_validation: usize,
    /// Also train on the motion data's template bodies (needs bandai/): slim, heavy and this many
    /// seeded bodies of varied proportions (seeds 1…N, the cache's), posed by real Bandai frames.
    #[arg(long, default_value_t = 0)]
    pub template_bodies: usize,
    /// Also validate on this many template bodies of seeds never trained on (from 1,000,000).
    #[arg(long, default_value_t = 0)]
    pub template_validation: usize,
    /// Also train and validate on every humanoid re-bound with its arms lowered (from an A-pose to
    /// hanging), as meshes modelled with their arms down come.
    #[arg(long)]
    pub arms_lowered: bool,
    /// Start a fresh run (step 0, new optimiser) from these weights instead of a random network; the
    /// layers must match, the units' `--reach` may differ.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Each network unit's reach along the surface, in body heights, comma-separated (one per unit, 0 for
    /// the mesh's own ring): neighbours drawn from the geodesic shell between half the reach and the
    /// reach. Not given: a fresh network on its rings, an `--init` network with its own.
    #[arg(long, value_delimiter = ',')]
    pub reach: Option<Vec<f32>>,
    /// Give each vertex the first N (1–4; 4 when the flag has no value) of the features that change
    /// little as the body bends: distance along the surface from the body's middle (scaled, then in
    /// heights), average distance to everywhere, distance from the ground. An `--init` network without
    /// them starts by ignoring them.
    #[arg(long, num_args = 0..=1, default_missing_value = "4")]
    pub intrinsic: Option<usize>,
    /// Stretch each step's input positions per axis by up to this share (and move them up or down by
    /// up to half of it, in heights), the losses kept on the true positions, so the network tells
    /// parts apart by their shape more than by where they sit in the box (0: off).
    #[arg(long, default_value_t = 0.0)]
    pub position_jitter: f32,
    /// Validate with the limbs' handles laid along the limbs found on a humanoid's surface (`tapmo rig
    /// --limbs`), instead of the network's own weights.
    #[arg(long)]
    pub limbs: bool,
    /// Validate the skin with the laid limbs smoothed over this radius (share of the height) instead
    /// of the skin's (`tapmo rig --limb-smoothing`).
    #[arg(long)]
    pub limb_smoothing: Option<f32>,
    /// Do not train: print where each ground-truth slot of the training humanoids lies along the limbs
    /// found on their surface (share of the way from the limb's root to its tip, in twentieths), which
    /// is where `handles::limbs` puts the elbows, wrists, knees and ankles.
    #[arg(long)]
    pub limb_profile: bool,
}

pub fn run(a: HandlesArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    // A fresh run's network; a resumed one keeps its checkpoint's (the shipped one has no global context).
    let mut config = match &a.init {
        Some(init) => HandlePredictor::load(init, &Device::flex())?.config,
        None => HandleNetConfig::new(),
    };
    if let Some(reach) = &a.reach {
        anyhow::ensure!(
            reach.len() == config.widths.len() && reach.iter().all(|r| r.is_finite() && *r >= 0.0),
            "--reach {reach:?}: expected {} non-negative distances (body heights), one per unit",
            config.widths.len()
        );
        config.reach = reach.clone();
    }
    if let Some(n) = a.intrinsic {
        let most = tapmo::handles::intrinsic::INTRINSIC_FEATURES;
        anyhow::ensure!(
            (1..=most).contains(&n),
            "--intrinsic {n}: expected 1 to {most} features"
        );
        config.intrinsic = n;
    }
    let (mut train_set, mut val_set) = load_quaternius(&a.data, config.max_neighbors)
        .with_context(|| format!("loading {}", a.data.display()))?;
    use tapmo::handles::data::{PROCEDURAL_VALIDATION_SEED, procedural};
    train_set.extend(procedural(
        1..1 + a.procedural as u64,
        config.max_neighbors,
    )?);
    let v0 = PROCEDURAL_VALIDATION_SEED;
    val_set.extend(procedural(
        v0..v0 + a.procedural_validation as u64,
        config.max_neighbors,
    )?);
    if a.template_bodies + a.template_validation > 0 {
        use tapmo::handles::data::{TEMPLATE_VALIDATION_SEED, template_bodies};
        anyhow::ensure!(
            (a.template_bodies as u64) < TEMPLATE_VALIDATION_SEED
                && (a.template_validation as u64) < TEMPLATE_VALIDATION_SEED,
            "--template-bodies / --template-validation: expected fewer than {TEMPLATE_VALIDATION_SEED} \
             (training seeds must stay below the validation seeds)"
        );
        let (takes, reference) = tapmo::data::bandai::takes_and_reference(&a.data)?;
        // Real poses per body: enough to cover the takes' variety, few enough to keep memory small.
        let frames = 240;
        if a.template_bodies > 0 {
            let seeds = 1..1 + a.template_bodies as u64;
            train_set.extend(template_bodies(
                &takes,
                &reference,
                true,
                seeds,
                frames,
                config.max_neighbors,
            )?);
        }
        let v0 = TEMPLATE_VALIDATION_SEED;
        val_set.extend(template_bodies(
            &takes,
            &reference,
            false,
            v0..v0 + a.template_validation as u64,
            frames,
            config.max_neighbors,
        )?);
    }
    if a.arms_lowered {
        use tapmo::handles::data::arms_lowered;
        let t = match a.eval_only {
            Some(_) => Vec::new(),
            None => arms_lowered(&train_set)?,
        };
        let v = arms_lowered(&val_set)?;
        eprintln!(
            "{} training and {} validation humanoids re-bound with their arms lowered",
            t.len(),
            v.len()
        );
        train_set.extend(t);
        val_set.extend(v);
    }
    anyhow::ensure!(
        !train_set.is_empty(),
        "no rigged characters found under {}",
        a.data.display()
    );
    eprintln!(
        "{} training characters, {} validation characters (loaded in {:.1} s)",
        train_set.len(),
        val_set.len(),
        t0.elapsed().as_secs_f32()
    );
    if a.limb_profile {
        outln!("{}", limb_profile(&train_set));
        return Ok(());
    }
    if let Some(weights) = &a.eval_only {
        let mut p = HandlePredictor::load(weights, &Device::flex())?;
        lay_limbs(&mut p, a.limbs, a.limb_smoothing)?;
        let rows: Vec<_> = val_set.iter().map(|c| evaluate(&p, c, 24)).collect();
        outln!("{}", table(&rows));
        let humanoids: Vec<_> = rows.iter().filter(|r| r.humanoid).cloned().collect();
        outln!("humanoids, by slot:\n{}", slot_table(&humanoids));
        for r in rows.iter().filter(|r| r.humanoid) {
            if let Some(why) = &r.limbs_not_laid {
                eprintln!("limbs not laid on {}: {why}", r.name);
            }
        }
        return Ok(());
    }
    anyhow::ensure!(
        (0.0..0.9).contains(&a.position_jitter),
        "--position-jitter {}: expected a share from 0 (off) to below 0.9",
        a.position_jitter
    );
    let mut options = TrainOptions {
        steps: a.steps,
        seed: a.seed,
        position_jitter: a.position_jitter,
        ..Default::default()
    };
    if a.no_semantic {
        options.weights.semantic = 0.0;
    }
    let device = tapmo::compute::device(a.device.into())?;
    let t_train = Instant::now();
    let result = crate::cli::progress::train(
        a.steps,
        a.minutes,
        |deadline, report| {
            train(
                &train_set,
                match a.init.as_deref() {
                    Some(weights) => Start::Init { weights, config },
                    None => Start::Fresh(config),
                },
                options,
                &a.out,
                deadline,
                &device,
                report,
            )
        },
        |p| {
            let (_, l) = p.history.last()?;
            Some(format!(
                "loss {:.3} (s {:.3} p {:.3} r {:.3} sem {:.3})",
                l.total, l.skinning, l.pose, l.root, l.semantic
            ))
        },
    )?;
    let (mut predictor, history, steps_done) =
        (result.predictor, result.history, result.steps_done);
    lay_limbs(&mut predictor, a.limbs, a.limb_smoothing)?;
    eprintln!(
        "trained to step {steps_done} in {:.1} min this run; weights in {}",
        t_train.elapsed().as_secs_f64() / 60.0,
        a.out.display()
    );
    let rows: Vec<_> = val_set
        .iter()
        .map(|c| evaluate(&predictor, c, 24))
        .collect();
    let t = table(&rows);
    outln!("{t}");
    let mut report = format!(
        "# Handle predictor validation ({} validation characters, step {steps_done})\n\n{t}\nLoss history (mean of each 50 steps):\n\n| step | total | L_s | L_p | L_r | L_sem |\n|---|---|---|---|---|---|\n",
        rows.len()
    );
    for (s, l) in history.iter().step_by((history.len() / 20).max(1)) {
        report += &format!(
            "| {s} | {:.4} | {:.4} | {:.4} | {:.4} | {:.4} |\n",
            l.total, l.skinning, l.pose, l.root, l.semantic
        );
    }
    let path = a.out.with_extension("metrics.md");
    tapmo::error::write_atomic(&path, report.as_bytes())?;
    eprintln!("wrote {}", path.display());
    Ok(())
}

/// Lays the limbs for `--limbs`, smoothed over `--limb-smoothing` where given.
fn lay_limbs(p: &mut HandlePredictor, on: bool, radius: Option<f32>) -> anyhow::Result<()> {
    let skin = p.skin();
    p.set_skin(tapmo::handles::SkinOptions {
        limbs: on,
        limb_smoothing: radius.unwrap_or(skin.limb_smoothing),
        ..skin
    })
    .map_err(|e| anyhow::anyhow!("--limb-smoothing: {e}"))
}

/// `--limb-profile`: per limb kind and twentieth of the way along it, the vertices of the training
/// humanoids by ground-truth slot.
fn limb_profile(set: &[tapmo::handles::data::Character]) -> String {
    use std::fmt::Write;
    use tapmo::handles::limbs::{Limb, distance_from_middle, humanoid_limbs};
    const COLUMNS: [&str; 6] = ["upper", "middle", "end", "torso", "other limb", "no slot"];
    // [arm, leg][twentieth][column]
    let mut counts = [[[0usize; 6]; 20]; 2];
    // The torso's vertices by height, -0.5 to 2.5 in tenths: hips … head, a limb's slot, none.
    let mut torso = [[0usize; 7]; 30];
    // The same per character, for the best cuts by height.
    let mut torsos: Vec<[[usize; 7]; 30]> = Vec::new();
    // The template bodies' (the motion data's A-pose) limbs' directions, summed.
    let mut directions = [glam::Vec3::ZERO; 4];
    let (mut humanoids, mut found) = (0, 0);
    for c in set.iter().filter(|c| c.humanoid) {
        let Some(slots) = &c.slots else { continue };
        humanoids += 1;
        let Ok(limbs) = humanoid_limbs(&c.graph) else {
            continue;
        };
        found += 1;
        let distance = distance_from_middle(&c.graph);
        let mut welded_of: Vec<Vec<usize>> = vec![Vec::new(); c.graph.vertex_count()];
        for (w, &g) in c.graph.graph_from_welded.iter().enumerate() {
            welded_of[g as usize].push(w);
        }
        let mut in_limb = vec![false; c.graph.vertex_count()];
        for (_, b) in &limbs {
            b.vertices.iter().for_each(|&v| in_limb[v as usize] = true);
        }
        let ring_height = |b: &tapmo::handles::limbs::Branch| b.root_height(&c.graph, &distance);
        let crotch = 0.5 * (ring_height(&limbs[2].1) + ring_height(&limbs[3].1));
        let shoulders = 0.5 * (ring_height(&limbs[0].1) + ring_height(&limbs[1].1));
        let mut own = [[0usize; 7]; 30];
        for (g, welded) in welded_of.iter().enumerate() {
            if in_limb[g] {
                continue;
            }
            let s = (c.graph.positions[g].y - crotch) / (shoulders - crotch).max(1e-6);
            let bin = ((s + 0.5) * 10.0).clamp(0.0, 29.0) as usize;
            for &w in welded {
                let column = match slots[w].map(usize::from) {
                    Some(s @ 0..=4) => s,
                    Some(5..=16) => 5,
                    _ => 6,
                };
                torso[bin][column] += 1;
                own[bin][column] += 1;
            }
        }
        torsos.push(own);
        for (limb, branch) in &limbs {
            if c.pack == "template" {
                directions[*limb as usize] += branch.direction(*limb, &c.graph, &distance);
            }
            let kind = matches!(limb, Limb::LegL | Limb::LegR) as usize;
            let own = limb.slots();
            for &g in &branch.vertices {
                let t = (distance[g as usize] - branch.root_distance) / branch.span.max(1e-6);
                let twentieth = ((t * 20.0) as usize).min(19);
                for &w in &welded_of[g as usize] {
                    let column = match slots[w].map(usize::from) {
                        Some(s) => own.iter().position(|&o| o == s).unwrap_or(match s {
                            0..=4 => 3,
                            5..=16 => 4,
                            _ => 5,
                        }),
                        None => 5,
                    };
                    counts[kind][twentieth][column] += 1;
                }
            }
        }
    }
    let mut out = format!("limbs found on {found} of {humanoids} training humanoids with slots\n");
    let _ = writeln!(
        out,
        "directions at rest on the template bodies (arm L, arm R, leg L, leg R): {:?}",
        directions.map(|d| d.normalize_or_zero())
    );
    let _ = writeln!(
        out,
        "\n| torso: height from crotch (0) to shoulders (1) | hips | spine | chest | neck | head | limb | no slot |\n|---|---:|---:|---:|---:|---:|---:|---:|"
    );
    for (i, row) in torso.iter().enumerate() {
        let cells: Vec<String> = row.iter().map(|n| n.to_string()).collect();
        let _ = writeln!(
            out,
            "| {:.1}–{:.1} | {} |",
            i as f32 / 10.0 - 0.5,
            (i + 1) as f32 / 10.0 - 0.5,
            cells.join(" | ")
        );
    }
    let _ = writeln!(out, "\n{}", torso_cuts(&torsos));
    for (kind, name) in ["arm", "leg"].iter().enumerate() {
        let _ = writeln!(
            out,
            "\n| {name}: share of the way | {} |",
            COLUMNS.join(" | ")
        );
        let _ = writeln!(out, "|---|{}", "---:|".repeat(COLUMNS.len()));
        for (i, row) in counts[kind].iter().enumerate() {
            let cells: Vec<String> = row.iter().map(|n| n.to_string()).collect();
            let _ = writeln!(
                out,
                "| {:.2}–{:.2} | {} |",
                i as f32 / 20.0,
                (i + 1) as f32 / 20.0,
                cells.join(" | ")
            );
        }
    }
    out
}

/// Whether any cut of the torso by height can give each torso slot its part: the cuts (hips below
/// spine below chest below neck below head) that give each character's slots the most of their parts
/// (mean over its slots), and the one set of cuts that does so over all characters, with what each
/// gives per slot. `torsos` are per character the torso's vertices by height bin (as `limb_profile`'s)
/// and ground-truth slot.
fn torso_cuts(torsos: &[[[usize; 7]; 30]]) -> String {
    use std::fmt::Write;
    // Per character and bin, the share of each slot's part there.
    let shares: Vec<[[f64; 5]; 30]> = (torsos.iter())
        .map(|t| {
            let mut sh = [[0.0; 5]; 30];
            for s in 0..5 {
                let n: usize = t.iter().map(|b| b[s]).sum();
                for (b, row) in t.iter().enumerate() {
                    sh[b][s] = row[s] as f64 / n.max(1) as f64;
                }
            }
            sh
        })
        .collect();
    let given =
        |sh: &[[f64; 5]; 30], t: &[[usize; 7]; 30], cut: &[usize; 30]| -> [Option<f64>; 5] {
            std::array::from_fn(|s| {
                (t.iter().map(|b| b[s]).sum::<usize>() > 0)
                    .then(|| (0..30).filter(|&b| cut[b] == s).map(|b| sh[b][s]).sum())
            })
        };
    let mean = |rows: &[[Option<f64>; 5]]| -> [String; 5] {
        std::array::from_fn(|s| {
            let x: Vec<f64> = rows.iter().filter_map(|r| r[s]).collect();
            let ok = x.iter().filter(|&&a| a >= 0.8).count();
            format!(
                "{:.2} ({ok} of {})",
                x.iter().sum::<f64>() / x.len().max(1) as f64,
                x.len()
            )
        })
    };
    let own: Vec<_> = (shares.iter().zip(torsos))
        .map(|(sh, t)| given(sh, t, &best_cuts(sh)))
        .collect();
    let mut all = [[0.0; 5]; 30];
    for sh in &shares {
        for b in 0..30 {
            for s in 0..5 {
                all[b][s] += sh[b][s];
            }
        }
    }
    let cut = best_cuts(&all);
    let shared: Vec<_> = (shares.iter().zip(torsos))
        .map(|(sh, t)| given(sh, t, &cut))
        .collect();
    let starts: Vec<String> = (1..5)
        .filter_map(|s| {
            let b = cut.iter().position(|&c| c >= s)?;
            Some(format!(
                "{} from {:.1}",
                tapmo::rig::semantics::SLOT_NAMES[s],
                b as f32 / 10.0 - 0.5
            ))
        })
        .collect();
    let mut out = String::from(
        "| torso cut by height (share of each slot's part, characters ≥ 0.8) | hips | spine | chest | neck | head |\n|---|---|---|---|---|---|\n",
    );
    for (name, rows) in [
        ("each character's own best cuts", &own),
        ("one set of cuts for all", &shared),
    ] {
        let _ = writeln!(out, "| {name} | {} |", mean(rows).join(" | "));
    }
    let _ = writeln!(out, "\nthe one set: {}", starts.join(", "));
    out
}

/// Each height bin to one of hips … head, in that order from the bottom up, so that the summed
/// `score` (per bin and slot) of the bins' slots is the most.
fn best_cuts(score: &[[f64; 5]; 30]) -> [usize; 30] {
    let mut value = [[f64::MIN; 5]; 30];
    let mut from = [[0usize; 5]; 30];
    for b in 0..30 {
        for s in 0..5 {
            let (prev, v) = match b {
                0 => (0, 0.0),
                _ => (0..=s)
                    .map(|p| (p, value[b - 1][p]))
                    .max_by(|x, y| x.1.total_cmp(&y.1))
                    .unwrap_or((0, 0.0)),
            };
            value[b][s] = v + score[b][s];
            from[b][s] = prev;
        }
    }
    let mut slot = (0..5)
        .max_by(|x, y| value[29][*x].total_cmp(&value[29][*y]))
        .unwrap_or(4);
    let mut out = [0usize; 30];
    for b in (0..30).rev() {
        out[b] = slot;
        slot = from[b][slot];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torso_cuts_find_bands_and_keep_slots_in_order() {
        // Bands of six bins each, hips at the bottom: the cuts find them and give each slot all of it.
        let mut t = [[0usize; 7]; 30];
        for (b, row) in t.iter_mut().enumerate() {
            row[b / 6] = 10;
        }
        let mut score = [[0.0; 5]; 30];
        for b in 0..30 {
            score[b][b / 6] = 1.0;
        }
        let cut = best_cuts(&score);
        assert!((0..30).all(|b| cut[b] == b / 6), "{cut:?}");
        let table = torso_cuts(&[t]);
        assert!(
            table.contains("| each character's own best cuts | 1.00 (1 of 1) | 1.00 (1 of 1)"),
            "{table}"
        );
        assert!(
            table.contains("spine from 0.1, chest from 0.7, neck from 1.3, head from 1.9"),
            "{table}"
        );
        // A spine part above the chest's cannot both be won: the order holds.
        score = [[0.0; 5]; 30];
        score[3][2] = 1.0;
        score[20][1] = 1.0;
        let cut = best_cuts(&score);
        assert!(cut.windows(2).all(|w| w[0] <= w[1]), "{cut:?}");
    }
}
