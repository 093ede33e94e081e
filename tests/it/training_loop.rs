//! The trainers' shared loop, end to end on tiny data: each trainer's numbers over a few steps (losses,
//! history, checkpoint state, weights) printed as a digest to compare across changes and held to golden
//! values; a run resumed half-way gives the weights of a straight run where the trainer's RNG allows it.
//! Before and after a change to the trainers, `cargo test training_loop::digest -- --nocapture
//! --test-threads=1` and compare the DIGEST lines: the same numerics print the same lines.
#![allow(clippy::unwrap_used)] // fixture helpers outside #[test] functions

use burn::prelude::Device;
use std::path::{Path, PathBuf};

use crate::common::tiny::{WordHash, tiny_cache, tiny_config};

/// `<out>.ckpt/` (or the adaptation's) copied to `<to>`'s, to resume from it later.
fn copy_checkpoint(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

/// A run straight to the end that copies its checkpoint (`ckpt` of its output) beside itself at step
/// `copy_at`, then a run resumed from that copy: each run's losses and result. `run(out, on_step)`
/// trains into `out` and calls `on_step(step, loss)` after each step.
fn straight_and_resumed<R>(
    (out, half): (&Path, &Path),
    copy_at: usize,
    ckpt: fn(&Path) -> PathBuf,
    mut run: impl FnMut(&Path, &mut dyn FnMut(usize, serde_json::Value)) -> R,
) -> [(Vec<serde_json::Value>, R); 2] {
    let mut losses = Vec::new();
    let straight = run(out, &mut |step, loss| {
        losses.push(loss);
        if step == copy_at {
            copy_checkpoint(&ckpt(out), &ckpt(half));
        }
    });
    let straight_losses = std::mem::take(&mut losses);
    let resumed = run(half, &mut |_, loss| losses.push(loss));
    [(straight_losses, straight), (losses, resumed)]
}

/// The digest of each run of a pair: its losses, its result under `key` (wall-clock times removed) and
/// what it left beside its output (`outs`, in the pair's order).
fn digests<R: serde::Serialize>(
    pair: [(Vec<serde_json::Value>, R); 2],
    outs: [&Path; 2],
    ckpt: fn(&Path) -> PathBuf,
    key: &str,
) -> Vec<serde_json::Value> {
    pair.into_iter()
        .zip(outs)
        .map(|((losses, r), path)| {
            let mut digest = serde_json::Map::new();
            digest.insert("losses".into(), serde_json::Value::Array(losses));
            digest.insert(key.into(), timeless(serde_json::to_value(&r).unwrap()));
            digest.insert("left".into(), leftovers(&ckpt(path), path));
            serde_json::Value::Object(digest)
        })
        .collect()
}

/// `a` and `b` alike, numbers to `rel` of their size. The δ head's resumed validation record has come
/// back differing from the straight run's in the last bit (1e-16 relative) when other tests ran beside
/// it, and alone not; the source is not found.
fn assert_json_close(a: &serde_json::Value, b: &serde_json::Value, rel: f64) {
    use serde_json::Value;
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x - y).abs() <= rel * x.abs().max(y.abs()), "{x} vs {y}");
        }
        (Value::Object(x), Value::Object(y)) => {
            assert_eq!(x.keys().collect::<Vec<_>>(), y.keys().collect::<Vec<_>>());
            x.iter().for_each(|(k, v)| assert_json_close(v, &y[k], rel));
        }
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len());
            x.iter()
                .zip(y)
                .for_each(|(v, w)| assert_json_close(v, w, rel));
        }
        _ => assert_eq!(a, b),
    }
}

/// A JSON value with every `seconds` (wall-clock time) removed.
fn timeless(mut v: serde_json::Value) -> serde_json::Value {
    match &mut v {
        serde_json::Value::Object(m) => {
            m.remove("seconds");
            for x in m.values_mut() {
                *x = timeless(x.take());
            }
        }
        serde_json::Value::Array(a) => {
            for x in a.iter_mut() {
                *x = timeless(x.take());
            }
        }
        _ => {}
    }
    v
}

/// The top-level keys of a JSON file in the order they are written.
fn keys_in_order(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let v: serde_json::Map<String, serde_json::Value> = serde_json::from_str(&text).unwrap();
    let mut keys: Vec<(usize, String)> = v
        .keys()
        .map(|k| (text.find(&format!("\"{k}\":")).unwrap(), k.clone()))
        .collect();
    keys.sort();
    keys.into_iter().map(|(_, k)| k).collect()
}

fn json_file(path: &Path) -> serde_json::Value {
    timeless(serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap())
}

/// FNV-1a of a network's tensors, names and values (a burnpack file also holds random parameter ids).
fn weights<M: burn::store::ModuleSnapshot>(net: &M) -> String {
    let h = net
        .collect(None, None, false)
        .iter()
        .flat_map(|t| [t.name.as_bytes().to_vec(), t.to_bytes().unwrap().to_vec()])
        .flatten()
        .fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
            (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
        });
    format!("{h:016x}")
}

/// The weights written to `out`, hashed.
fn out_weights(out: &Path) -> String {
    let cpu = Device::flex();
    let name = out.file_name().unwrap().to_string_lossy();
    if name.starts_with('h') {
        weights(
            &tapmo::handles::HandlePredictor::load(out, &cpu)
                .unwrap()
                .net,
        )
    } else if name.starts_with('e') {
        weights(&tapmo::eval::Evaluator::load(out, &cpu).unwrap().net)
    } else {
        weights(
            &tapmo::diffusion::MotionDiffusion::load(out, &cpu)
                .unwrap()
                .net,
        )
    }
}

/// What a run leaves: its checkpoint state (timeless), the files of its checkpoint, and the weights
/// written to `out` (hashed) with their metadata.
fn leftovers(ckpt: &Path, out: &Path) -> serde_json::Value {
    let mut files: Vec<String> = std::fs::read_dir(ckpt)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    serde_json::json!({
        "state": json_file(&ckpt.join("state.json")),
        "state_keys": keys_in_order(&ckpt.join("state.json")),
        "checkpoint": files,
        "out": out_weights(out),
        "meta": json_file(&out.with_extension("json")),
    })
}

fn print_digest(name: &str, v: &serde_json::Value) {
    println!("DIGEST {name} {v}");
}

fn handles_runs(dir: &Path) -> Vec<serde_json::Value> {
    use tapmo::handles::model::HandleNetConfig;
    use tapmo::handles::train::{TrainOptions, train};
    let chars = vec![crate::handles::bending_character(dir)];
    let config = || {
        HandleNetConfig::new()
            .with_handles(4)
            .with_widths(vec![8, 8, 16])
            .with_head(vec![16])
            .with_max_neighbors(6)
    };
    let options = TrainOptions {
        steps: 60,
        pairs_per_step: 64,
        poses_per_step: 1,
        checkpoint_every: 20,
        learning_rate: 3e-3,
        ..Default::default()
    };
    let device = Device::flex();
    let (out, half) = (dir.join("h.bpk"), dir.join("h-half.bpk"));
    // The networks start from burn's random initialisation: seeded, runs repeat bit for bit.
    device.seed(1);
    let ckpt = tapmo::train_loop::checkpoint_dir;
    let runs = straight_and_resumed((&out, &half), 41, ckpt, |path, on_step| {
        train(
            &chars,
            tapmo::handles::train::Start::Fresh(config()),
            options.clone(),
            path,
            None,
            &device,
            |p| on_step(p.step, serde_json::to_value(p.window.last()).unwrap()),
        )
        .unwrap()
    });
    runs.into_iter()
        .zip([&out, &half])
        .map(|((losses, r), path)| {
            serde_json::json!({
                "steps": r.steps_done,
                "losses": losses,
                "history": r.history,
                "left": leftovers(&ckpt(path), path),
            })
        })
        .collect()
}

fn diffusion_runs(dir: &Path) -> Vec<serde_json::Value> {
    use tapmo::diffusion::adapt_train::{AdaptBodies, AdaptTrainOptions, train_adaptation};
    use tapmo::diffusion::losses::LossWeights;
    use tapmo::diffusion::train::{TrainData, TrainOptions, train};
    let cache = tiny_cache(&dir.join("cache"));
    let data = TrainData::load(&cache, &WordHash, |_| {}).unwrap();
    let device = Device::flex();
    let mut runs = Vec::new();
    let options = TrainOptions {
        steps: 12,
        batch: 4,
        learning_rate: 3e-3,
        checkpoint_every: 5,
        losses: LossWeights {
            spring: 0.1,
            adversarial: 0.1,
            ..Default::default()
        },
        ..Default::default()
    };
    let (out, half) = (dir.join("d.bpk"), dir.join("d-half.bpk"));
    device.seed(1);
    let ckpt = tapmo::train_loop::checkpoint_dir;
    let pair = straight_and_resumed((&out, &half), 6, ckpt, |path, on_step| {
        train(
            &data,
            tiny_config(),
            options.clone(),
            path,
            None,
            &device,
            |p| {
                let loss = tapmo::diffusion::train::mean(p.window, |l| l.motion);
                on_step(p.step, serde_json::json!(loss))
            },
        )
        .unwrap()
    });
    runs.extend(digests(pair, [&out, &half], ckpt, "history"));

    // The δ head on the model just trained.
    let adapt = AdaptTrainOptions {
        steps: 6,
        batch: 2,
        learning_rate: 1e-2,
        frame_stride: 4,
        checkpoint_every: 3,
        ..Default::default()
    };
    let bodies = AdaptBodies::load(&cache, &data, adapt.arap).unwrap();
    let (aout, ahalf) = (dir.join("a.bpk"), dir.join("a-half.bpk"));
    let ckpt = tapmo::diffusion::adapt_train::checkpoint_dir;
    let pair = straight_and_resumed((&aout, &ahalf), 4, ckpt, |path, on_step| {
        train_adaptation(
            &out,
            &data,
            &bodies,
            adapt.clone(),
            path,
            None,
            &device,
            |p| on_step(p.step, serde_json::json!(*p.window.last().unwrap())),
        )
        .unwrap()
    });
    runs.extend(digests(pair, [&aout, &ahalf], ckpt, "record"));
    runs
}

fn evaluator_runs(dir: &Path) -> Vec<serde_json::Value> {
    use tapmo::eval::EvaluatorConfig;
    use tapmo::eval::train::{TrainData, TrainOptions, train};
    let cache = tiny_cache(&dir.join("cache"));
    let config = || {
        EvaluatorConfig::new()
            .with_handles(crate::common::tiny::K)
            .with_d_model(16)
            .with_layers(1)
            .with_heads(2)
            .with_max_frames(48)
            .with_text_dim(8)
            .with_embed(8)
            .with_dropout(0.0)
    };
    let mut data = TrainData::load(&cache, &WordHash, 48, |_| {}).unwrap();
    // R-Precision needs 32 validation windows (else it is NaN, which a checkpoint cannot hold).
    let windows = data.validation.len();
    for i in windows..32 {
        let e = &data.validation[i % windows];
        let (x, take, captions) = (e.x.clone(), e.take + 1000 * i, e.captions.clone());
        data.validation
            .push(tapmo::eval::train::Example { x, take, captions });
    }
    let options = TrainOptions {
        steps: 12,
        batch: 6,
        learning_rate: 3e-3,
        checkpoint_every: 5,
        ..Default::default()
    };
    let device = Device::flex();
    let (out, half) = (dir.join("e.bpk"), dir.join("e-half.bpk"));
    device.seed(1);
    let ckpt = tapmo::train_loop::checkpoint_dir;
    let pair = straight_and_resumed((&out, &half), 6, ckpt, |path, on_step| {
        train(&data, config(), options.clone(), path, None, &device, |p| {
            on_step(p.step, serde_json::json!(*p.window.last().unwrap()))
        })
        .unwrap()
    });
    digests(pair, [&out, &half], ckpt, "history")
}

#[test]
fn digest_handles() {
    let dir = tempfile::tempdir().unwrap();
    let runs = handles_runs(dir.path());
    print_digest("handles", &serde_json::Value::Array(runs.clone()));
    let (straight, resumed) = (&runs[0], &runs[1]);
    // Resumed half-way, the run ends with the weights and RNG of the straight one.
    assert_eq!(straight["left"]["out"], resumed["left"]["out"]);
    assert_eq!(
        straight["left"]["state"]["rng"],
        resumed["left"]["state"]["rng"]
    );
    assert_eq!(
        straight["losses"].as_array().unwrap()[40..],
        resumed["losses"].as_array().unwrap()[..]
    );
}

#[test]
fn digest_diffusion_and_adaptation() {
    let dir = tempfile::tempdir().unwrap();
    let runs = diffusion_runs(dir.path());
    print_digest("diffusion", &serde_json::Value::Array(runs.clone()));
    // A resumed run reseeds its RNG from the checkpoint where the straight one drew on: only the
    // history before the resume is shared.
    assert_eq!(runs[0]["history"][0], runs[1]["history"][0]);
    assert_json_close(
        &runs[2]["record"]["history"][1],
        &runs[3]["record"]["history"][1],
        1e-12,
    );
}

#[test]
fn digest_evaluator() {
    let dir = tempfile::tempdir().unwrap();
    let runs = evaluator_runs(dir.path());
    print_digest("evaluator", &serde_json::Value::Array(runs.clone()));
    let (straight, resumed) = (&runs[0], &runs[1]);
    // The evaluator reseeds at every checkpoint: resumed half-way, it ends where the straight run does.
    assert_eq!(straight["left"]["out"], resumed["left"]["out"]);
    assert_eq!(straight["history"], resumed["history"]);
    assert_eq!(
        straight["losses"].as_array().unwrap()[5..],
        resumed["losses"].as_array().unwrap()[..]
    );
}

/// The checkpoint `assets/models/<name>` copied under `dir` beside its out file, and its state.
fn shipped(name: &str, dir: &Path) -> (PathBuf, serde_json::Value) {
    let from = crate::common::repo().join("assets/models").join(name);
    let out = dir.join(name.trim_end_matches(".ckpt"));
    copy_checkpoint(&from, &tapmo::train_loop::checkpoint_dir(&out));
    let state = serde_json::from_slice(&std::fs::read(from.join("state.json")).unwrap()).unwrap();
    (out, state)
}

/// Resumed at its own step count, a shipped checkpoint trains no step and is written back with its
/// step and history.
#[test]
fn the_shipped_checkpoints_still_resume() {
    let dir = tempfile::tempdir().unwrap();
    let device = Device::flex();
    let step = |s: &serde_json::Value| s["step"].as_u64().unwrap() as usize;
    let check = |out: &Path, before: &serde_json::Value| {
        let after = json_file(&tapmo::train_loop::checkpoint_dir(out).join("state.json"));
        assert_eq!(after["step"], before["step"]);
        assert_eq!(after["history"], timeless(before["history"].clone()));
        assert!(out.is_file());
    };

    // The shipped predictor.
    {
        let name = "handles.bpk.ckpt";
        let (out, state) = shipped(name, dir.path());
        let options = tapmo::handles::train::TrainOptions {
            steps: step(&state),
            ..serde_json::from_value(state["options"].clone()).unwrap()
        };
        let chars = vec![crate::handles::bending_character(dir.path())];
        let config = tapmo::handles::model::HandleNetConfig::new();
        let r = tapmo::handles::train::train(
            &chars,
            tapmo::handles::train::Start::Fresh(config),
            options,
            &out,
            None,
            &device,
            |_| {},
        )
        .unwrap();
        assert_eq!(r.steps_done, step(&state), "{name}");
        check(&out, &state);
        let after = json_file(&tapmo::train_loop::checkpoint_dir(&out).join("state.json"));
        assert_eq!(after["rng"], state["rng"], "{name}");
    }

    let cache = tiny_cache(&dir.path().join("cache"));
    let data = tapmo::diffusion::train::TrainData::load(&cache, &WordHash, |_| {}).unwrap();
    let (out, state) = shipped("diffusion.bpk.ckpt", dir.path());
    let options = tapmo::diffusion::train::TrainOptions {
        steps: step(&state),
        ..Default::default()
    };
    tapmo::diffusion::train::train(&data, tiny_config(), options, &out, None, &device, |_| {})
        .unwrap();
    check(&out, &state);

    let config = tapmo::eval::EvaluatorConfig::new()
        .with_handles(crate::common::tiny::K)
        .with_text_dim(8);
    let data = tapmo::eval::train::TrainData::load(&cache, &WordHash, 48, |_| {}).unwrap();
    let (out, state) = shipped("evaluator.bpk.ckpt", dir.path());
    let options = tapmo::eval::train::TrainOptions {
        steps: step(&state),
        ..Default::default()
    };
    tapmo::eval::train::train(&data, config, options, &out, None, &device, |_| {}).unwrap();
    check(&out, &state);
}

/// The digests near their golden values, recorded before the trainers shared one loop (on another
/// machine the last digits of the float sums may differ). Computed by the digest tests in a process of
/// their own: burn's seeded initialisation is process-wide, and the other tests of this binary
/// initialise networks at the same time.
#[test]
fn the_digests_keep_their_golden_values() {
    let child = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["training_loop::digest", "--nocapture", "--test-threads=1"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&child.stdout);
    assert!(child.status.success(), "{stdout}");
    let digest = |name: &str| -> serde_json::Value {
        let line = stdout
            .lines()
            .find_map(|l| l.split_once(&format!("DIGEST {name} ")))
            .unwrap();
        serde_json::from_str(line.1).unwrap()
    };
    let golden = |v: &serde_json::Value, expected: f64| {
        let v = v.as_f64().unwrap();
        assert!(
            (v - expected).abs() <= 1e-4 * expected.abs(),
            "{v} differs from the golden {expected}"
        );
    };
    let h = digest("handles");
    golden(&h[0]["history"][0][1]["total"], 3.321810722351074);
    golden(&h[0]["losses"][59]["total"], 1.0963186025619507);
    let d = digest("diffusion");
    let last = &d[0]["history"][2];
    golden(&last["validation"], 0.462080180644989);
    golden(&last["train"], 0.4615945816040039);
    golden(&last["adversarial"], 0.6986662149429321);
    let last = &d[2]["record"]["history"][2];
    golden(&last["train"], 0.052762046456336975);
    golden(&last["validation"]["with_head"], 0.0001164690781525874);
    let e = digest("evaluator");
    golden(&e[0]["history"][2]["train"], 1.1948055028915405);
}
