//! `tapmo rig` and `tapmo train handles`.

use anyhow::Context;
use burn::prelude::Device;
use std::path::{Path, PathBuf};
use std::time::Instant;

use tapmo::handles::data::load_quaternius;
use tapmo::handles::eval::{evaluate, table};
use tapmo::handles::model::HandleNetConfig;
use tapmo::handles::train::{TrainOptions, train};
use tapmo::handles::{HandlePredictor, UpAxis};

pub fn rig(
    mesh_path: &Path,
    out: Option<&Path>,
    png: Option<&Path>,
    up: UpAxis,
    weights: Option<&Path>,
) -> anyhow::Result<()> {
    let device = Device::flex();
    let p = match weights {
        Some(w) => HandlePredictor::load(w, &device)?,
        None => HandlePredictor::load_default(&device)?,
    };
    let c = tapmo::mesh::load(mesh_path)?;
    let t = Instant::now();
    let pred = p
        .predict(&c.mesh, up)
        .with_context(|| format!("rigging {}", mesh_path.display()))?;
    let dt = t.elapsed();
    let rig = &pred.rig;
    let k = rig.handle_count();
    let v = rig.vertex_count();
    let mut count = vec![0usize; k];
    for i in 0..v {
        let row = rig.row(i);
        let a = (0..k)
            .max_by(|&x, &y| row[x].total_cmp(&row[y]))
            .unwrap_or(0);
        count[a] += 1;
    }
    outln!(
        "{}: {} vertices ({} in the network's graph), {} handles, {:.0} ms",
        mesh_path.display(),
        v,
        pred.graph_vertices,
        k,
        dt.as_secs_f64() * 1e3
    );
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

pub struct TrainArgs {
    pub data: PathBuf,
    pub out: PathBuf,
    pub steps: usize,
    pub minutes: Option<f64>,
    pub seed: u64,
    pub no_semantic: bool,
    pub backend: tapmo::compute::Backend,
    /// Only evaluate these weights on the validation characters.
    pub eval_only: Option<PathBuf>,
    /// Procedural characters added to the training and validation sets.
    pub procedural: usize,
    pub procedural_validation: usize,
    pub template_bodies: usize,
    pub template_validation: usize,
}

pub fn train_handles(a: TrainArgs) -> anyhow::Result<()> {
    let t0 = Instant::now();
    // A fresh run's network; a resumed one keeps its checkpoint's (the shipped one has no global context).
    let config = HandleNetConfig::new();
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
        let (takes, reference) = tapmo::data::bandai::takes_and_reference(&a.data)?;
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
    if let Some(weights) = &a.eval_only {
        let p = HandlePredictor::load(weights, &Device::flex())?;
        let rows: Vec<_> = val_set.iter().map(|c| evaluate(&p, c, 24)).collect();
        outln!("{}", table(&rows));
        return Ok(());
    }
    let mut options = TrainOptions {
        steps: a.steps,
        seed: a.seed,
        ..Default::default()
    };
    if a.no_semantic {
        options.weights.semantic = 0.0;
    }
    let deadline = crate::cli::progress::deadline(a.minutes);
    let bar = crate::cli::progress::bar(a.steps as u64, "");
    let device = tapmo::compute::device(a.backend)?;
    let t_train = Instant::now();
    let result = train(
        &train_set,
        config,
        options,
        &a.out,
        deadline,
        &device,
        |p| {
            bar.set_position(p.step as u64);
            if let Some((_, l)) = p.history.last() {
                bar.set_message(format!(
                    "loss {:.3} (s {:.3} p {:.3} r {:.3} sem {:.3})",
                    l.total, l.skinning, l.pose, l.root, l.semantic
                ));
            }
        },
    )?;
    bar.finish();
    let (predictor, history, steps_done) = (result.predictor, result.history, result.steps_done);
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
