//! The handle predictor with a tiny network on tiny meshes: training lowers the loss, weights are
//! normalised, handle 0 goes to the root, prediction is deterministic, any mesh can be rigged.

use crate::common;
use burn::prelude::Device;
use glam::{Mat3, Vec3};
use tapmo::export::{ExportOptions, glb_bytes};
use tapmo::handles::data::{Character, Rng, load_character};
use tapmo::handles::eval::evaluate;
use tapmo::handles::model::HandleNetConfig;
use tapmo::handles::train::{Start, TrainOptions, character_loss, train};
use tapmo::handles::{HandlePredictor, SkinOptions, UpAxis};
use tapmo::mesh::shapes;
use tapmo::motion::{HandleFrame, HandleMotion, HandleRig};

fn tiny_config() -> HandleNetConfig {
    HandleNetConfig::new()
        .with_handles(4)
        .with_widths(vec![8, 8, 16])
        .with_head(vec![16])
        .with_max_neighbors(6)
}

/// A bending capsule with a 3-segment skin, exported by us and loaded back as a rigged character.
pub(crate) fn bending_character(dir: &std::path::Path) -> Character {
    let mesh = shapes::capsule(24, 12);
    let k = 3;
    let mut weights = vec![0.0f32; mesh.vertex_count() * k];
    for (v, p) in mesh.positions.iter().enumerate() {
        let h = ((1.0 - p.y) * 3.0).floor().clamp(0.0, 2.0) as usize;
        weights[v * k + h] = 1.0;
    }
    let handles = HandleRig::centroids(&mesh.positions, &weights, k);
    let rig = HandleRig {
        names: vec!["Hips".into(), "Spine".into(), "Head".into()],
        handles,
        weights,
        blend: None,
        chains: Vec::new(),
        skeleton_joints: Vec::new(),
        rest_turns: Vec::new(),
        twins: Vec::new(),
    };
    let mut motion = HandleMotion::new(k, 20.0);
    for f in 0..10 {
        let mut fr = HandleFrame::rest(k);
        fr.local_rotation[1] = Mat3::from_rotation_z(0.08 * f as f32);
        fr.local_rotation[2] = Mat3::from_rotation_x(-0.1 * f as f32);
        motion.push_frame(&fr);
    }
    let (bytes, _) = glb_bytes(&mesh, &rig, &motion, &ExportOptions::default());
    let path = dir.join("bend.glb");
    std::fs::write(&path, bytes).expect("write");
    load_character(&path, "synthetic/bend.glb", false, 6)
        .expect("load")
        .expect("rigged")
}

#[test]
fn training_lowers_the_loss_and_finds_the_root() {
    let dir = tempfile::tempdir().expect("tempdir");
    let chars = vec![bending_character(dir.path())];
    let c = &chars[0];
    let device = Device::flex();
    let options = TrainOptions {
        steps: 80,
        pairs_per_step: 256,
        poses_per_step: 1,
        checkpoint_every: 40,
        learning_rate: 3e-3,
        ..Default::default()
    };
    let untrained = HandlePredictor::new(tiny_config(), &device);
    let before = evaluate(&untrained, c, 4);
    // The loss of a fixed set of draws, before and after.
    let loss_of = |p: &HandlePredictor| -> f32 {
        let mut rng = Rng(99);
        (0..5)
            .map(|_| {
                character_loss(&p.net, &p.config, c, &mut rng, &options, &device)
                    .1
                    .total
            })
            .sum::<f32>()
            / 5.0
    };
    let l0 = loss_of(&untrained);
    let out = dir.path().join("tiny.bpk");
    let r = train(
        &chars,
        Start::Fresh(tiny_config()),
        options.clone(),
        &out,
        None,
        &device,
        |_| {},
    )
    .expect("train");
    let (trained, history) = (r.predictor, r.history);
    assert_eq!(r.steps_done, 80);
    let l1 = loss_of(&trained);
    println!(
        "loss {l0:.4} → {l1:.4}; history {:?}",
        history.iter().map(|h| h.1.total).collect::<Vec<_>>()
    );
    assert!(l1 < l0 * 0.8, "loss {l0} → {l1}");
    let after = evaluate(&trained, c, 4);
    println!(
        "root distance {:.2} → {:.2} % of height",
        before.root_distance, after.root_distance
    );
    assert!(
        after.root_distance < before.root_distance,
        "handle 0 moves toward the root joint"
    );
    // The checkpoint resumes: asking for more steps continues from step 80.
    let more = TrainOptions {
        steps: 90,
        ..options
    };
    let r2 = train(
        &chars,
        Start::Fresh(tiny_config()),
        more,
        &out,
        None,
        &device,
        |_| {},
    )
    .expect("resume");
    assert_eq!(r2.steps_done, 90);
    assert_eq!(
        r2.history.last().map(|h| h.0),
        Some(50),
        "the first run's history is kept"
    );
    let state: serde_json::Value = serde_json::from_slice(
        &std::fs::read(tapmo::train_loop::checkpoint_dir(&out).join("state.json")).expect("state"),
    )
    .expect("json");
    assert_eq!(state["step"], 90);
}

#[test]
fn predictions_are_normalised_deterministic_and_work_on_any_mesh() {
    let device = Device::flex();
    let p = HandlePredictor::new(tiny_config(), &device);
    let mesh = shapes::capsule(30, 16);
    let a = p.predict(&mesh, UpAxis::Y).expect("predict");
    let b = p.predict(&mesh, UpAxis::Y).expect("predict");
    assert_eq!(a.rig.weights, b.rig.weights, "deterministic");
    assert_eq!(a.shape_feature.len(), 16);
    for v in 0..mesh.vertex_count() {
        let s: f32 = a.rig.row(v).iter().sum();
        assert!((s - 1.0).abs() < 1e-4, "vertex {v} sums to {s}");
    }
    // A large mesh runs on a clustered proxy; tiny and huge scales and a Z-up mesh work too.
    let mut big = shapes::capsule(300, 100);
    let pb = p.predict(&big, UpAxis::Y).expect("predict big");
    assert!(
        pb.graph_vertices <= tapmo::handles::graph::MAX_PROXY_VERTICES
            && pb.rig.vertex_count() == 30000
    );
    for s in [1e-4f32, 1e4] {
        big.positions.iter_mut().for_each(|q| *q *= s);
        let r = p.predict(&big, UpAxis::Z).expect("scaled");
        assert!(r.rig.weights.iter().all(|w| w.is_finite()));
        big.positions.iter_mut().for_each(|q| *q /= s);
    }
    // Disconnected pieces and a zero-area face.
    let mut two = shapes::capsule(8, 6);
    let mut other = shapes::capsule(8, 6);
    other.positions.iter_mut().for_each(|q| *q += Vec3::X * 3.0);
    two.append(other);
    two.triangles.push([0, 0, 1]);
    let r = p.predict(&two, UpAxis::Y).expect("pieces");
    assert_eq!(r.rig.vertex_count(), two.vertex_count());
}

#[test]
fn the_configs_sharpening_travels_with_the_weights_and_a_bad_one_is_refused() {
    let device = Device::flex();
    let dir = tempfile::tempdir().expect("tempdir");
    let mut plain = HandlePredictor::new(tiny_config(), &device);
    // The sharpening applies to the blend; the skin's smoothing is tested below.
    plain
        .set_skin(SkinOptions {
            smoothing: 0.0,
            chains: false,
            ..Default::default()
        })
        .unwrap();
    let path = dir.path().join("h.bpk");
    plain.save(&path).expect("save");
    // The same weights with `"sharpen": 3` in their JSON rig every mesh 3× sharper, centres kept.
    let json_path = path.with_extension("json");
    let mut meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json_path).expect("json")).expect("parse");
    meta["sharpen"] = serde_json::json!(3.0);
    std::fs::write(&json_path, serde_json::to_vec(&meta).expect("write")).expect("write");
    let mut sharp = HandlePredictor::load(&path, &device).expect("load");
    sharp
        .set_skin(SkinOptions {
            smoothing: 0.0,
            chains: false,
            ..Default::default()
        })
        .unwrap();
    let mesh = shapes::capsule(20, 12);
    let a = plain.predict(&mesh, UpAxis::Y).expect("predict").rig;
    let b = sharp.predict(&mesh, UpAxis::Y).expect("predict").rig;
    let want = a.sharpened(3.0);
    assert_eq!(b.handles, a.handles);
    for (x, y) in b.weights.iter().zip(&want.weights) {
        assert!((x - y).abs() < 1e-5, "{x} vs {y}");
    }
    // Older configs have no field (1: unchanged); a power ≤ 0 names the file.
    meta["sharpen"] = serde_json::json!(-1.0);
    std::fs::write(&json_path, serde_json::to_vec(&meta).expect("write")).expect("write");
    let err = HandlePredictor::load(&path, &device)
        .err()
        .expect("refused");
    let text = err.to_string();
    assert!(
        text.contains("h.json") && text.contains("sharpen"),
        "{text}"
    );
}

#[test]
fn the_units_reach_travels_with_the_weights_and_init_keeps_the_layers() {
    let device = Device::flex();
    let dir = tempfile::tempdir().expect("tempdir");
    let plain = HandlePredictor::new(tiny_config(), &device);
    let path = dir.path().join("h.bpk");
    plain.save(&path).expect("save");
    let json_path = path.with_extension("json");
    let mut meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&json_path).expect("json")).expect("parse");
    let mesh = shapes::capsule(30, 16);
    let rig_of = |p: &HandlePredictor| p.predict(&mesh, UpAxis::Y).expect("predict").rig.weights;
    // A config written before the field: every unit on the mesh's rings, as before.
    meta.as_object_mut().expect("object").remove("reach");
    std::fs::write(&json_path, serde_json::to_vec(&meta).expect("write")).expect("write");
    let old = HandlePredictor::load(&path, &device).expect("load");
    assert!(old.config.reach.is_empty());
    assert_eq!(rig_of(&old), rig_of(&plain));
    // The same weights reaching along the surface see other neighbours, so they rig differently.
    meta["reach"] = serde_json::json!([0.0, 0.1, 0.3]);
    std::fs::write(&json_path, serde_json::to_vec(&meta).expect("write")).expect("write");
    let far = HandlePredictor::load(&path, &device).expect("load");
    assert_eq!(far.config.reach, vec![0.0, 0.1, 0.3]);
    let (a, b) = (rig_of(&plain), rig_of(&far));
    let moved = common::max_abs_diff(&a, &b);
    assert!(moved > 1e-4, "the reach changed nothing ({moved})");
    assert_eq!(rig_of(&far), b, "deterministic");
    // One reach per unit, none negative; the error names the file.
    for bad in [
        serde_json::json!([0.0, 0.1]),
        serde_json::json!([0.0, -0.1, 0.3]),
    ] {
        meta["reach"] = bad;
        std::fs::write(&json_path, serde_json::to_vec(&meta).expect("write")).expect("write");
        let text = HandlePredictor::load(&path, &device)
            .err()
            .expect("refused")
            .to_string();
        assert!(text.contains("h.json") && text.contains("reach"), "{text}");
    }
    // `--init` starts from weights whose layers match the run's; other layers are refused by name.
    let chars = vec![bending_character(dir.path())];
    let options = TrainOptions {
        steps: 2,
        pairs_per_step: 64,
        poses_per_step: 1,
        ..Default::default()
    };
    plain.save(&path).expect("save");
    let wider = tiny_config().with_widths(vec![8, 8, 8]);
    let out = dir.path().join("run.bpk");
    let err = train(
        &chars,
        Start::Init {
            weights: &path,
            config: wider,
        },
        options.clone(),
        &out,
        None,
        &device,
        |_| {},
    )
    .err()
    .expect("refused");
    assert!(err.to_string().contains("h.bpk"), "{err}");
    let reaching = tiny_config().with_reach(vec![0.0, 0.1, 0.3]);
    let r = train(
        &chars,
        Start::Init {
            weights: &path,
            config: reaching,
        },
        options,
        &out,
        None,
        &device,
        |_| {},
    )
    .expect("train from init");
    assert_eq!(r.steps_done, 2);
    assert_eq!(r.predictor.config.reach, vec![0.0, 0.1, 0.3]);
}

#[test]
fn a_network_given_the_intrinsic_features_starts_as_it_was_and_learns_to_read_them() {
    let device = Device::flex();
    let dir = tempfile::tempdir().expect("tempdir");
    let plain = HandlePredictor::new(tiny_config(), &device);
    let path = dir.path().join("h.bpk");
    plain.save(&path).expect("save");
    let mesh = shapes::capsule(30, 16);
    let rig_of = |p: &HandlePredictor| p.predict(&mesh, UpAxis::Y).expect("predict").rig.weights;
    // The zero input weights the new features start with leave the rig as it was.
    let mut widened = HandlePredictor::load(&path, &device).expect("load");
    widened.net = widened
        .net
        .with_more_inputs(tapmo::handles::intrinsic::INTRINSIC_FEATURES);
    widened.config.intrinsic = tapmo::handles::intrinsic::INTRINSIC_FEATURES;
    assert_eq!(widened.net.input_features(), 10);
    let (a, b) = (rig_of(&plain), rig_of(&widened));
    let worst = common::max_abs_diff(&a, &b);
    assert!(worst < 1e-6, "widening moved the weights by {worst}");
    // A run from the plain weights keeps the wider first unit, and saves and loads with it; its
    // inputs stretched each step, its losses stay finite.
    let chars = vec![bending_character(dir.path())];
    let options = TrainOptions {
        steps: 3,
        pairs_per_step: 64,
        poses_per_step: 1,
        position_jitter: 0.2,
        ..Default::default()
    };
    let out = dir.path().join("run.bpk");
    let r = train(
        &chars,
        Start::Init {
            weights: &path,
            config: tiny_config().with_intrinsic(tapmo::handles::intrinsic::INTRINSIC_FEATURES),
        },
        options.clone(),
        &out,
        None,
        &device,
        |_| {},
    )
    .expect("train from plain weights");
    assert_eq!(r.predictor.config.intrinsic, 4);
    let loss = |jitter: f32| {
        let o = TrainOptions {
            position_jitter: jitter,
            ..options.clone()
        };
        let p = &r.predictor;
        character_loss(&p.net, &p.config, &chars[0], &mut Rng(5), &o, &device)
            .1
            .total
    };
    let (still, stretched) = (loss(0.0), loss(0.2));
    assert!(still.is_finite() && stretched.is_finite());
    assert_ne!(still, stretched, "the stretched inputs changed nothing");
    let loaded = HandlePredictor::load(&out, &device).expect("load");
    assert_eq!(loaded.net.input_features(), 10);
    assert_eq!(rig_of(&loaded), rig_of(&r.predictor));
    // A network that reads them cannot start a run that would not give them.
    let err = train(
        &chars,
        Start::Init {
            weights: &out,
            config: tiny_config(),
        },
        options,
        &dir.path().join("back.bpk"),
        None,
        &device,
        |_| {},
    )
    .err()
    .expect("refused");
    let err = err.to_string();
    assert!(
        err.contains("run.bpk") && err.contains("intrinsic"),
        "{err}"
    );
}

#[test]
fn the_skin_is_the_blend_smoothed_and_the_joints_keep_the_blend() {
    let device = Device::flex();
    let mut p = HandlePredictor::new(tiny_config(), &device);
    let mesh = shapes::capsule(20, 12);
    // Chains change the handles themselves: tested in `handles::chains` and on the Apatosaurus below.
    p.set_skin(SkinOptions {
        chains: false,
        ..Default::default()
    })
    .unwrap();
    let skinned = p.predict(&mesh, UpAxis::Y).expect("predict").rig;
    p.set_skin(SkinOptions {
        smoothing: 0.0,
        chains: false,
        ..Default::default()
    })
    .unwrap();
    let blended = p.predict(&mesh, UpAxis::Y).expect("predict").rig;
    assert_eq!(blended.blend, None);
    assert_eq!(skinned.blend.as_deref(), Some(&blended.weights[..]));
    assert_eq!(skinned.handles, blended.handles);
    skinned
        .validate("capsule", mesh.vertex_count())
        .expect("valid skin");
    // Smoother: the weights change less along the mesh's edges.
    let variation = |w: &[f32]| -> f32 {
        let k = skinned.handle_count();
        tapmo::motion::adapt::edges_of(&mesh.triangles)
            .iter()
            .map(|[a, b]| {
                (0..k)
                    .map(|h| (w[*a as usize * k + h] - w[*b as usize * k + h]).abs())
                    .sum::<f32>()
            })
            .sum()
    };
    assert!(
        variation(&skinned.weights) < 0.8 * variation(&blended.weights),
        "{} vs {}",
        variation(&skinned.weights),
        variation(&blended.weights)
    );
    // The joints between handles are the blend's.
    assert_eq!(
        tapmo::motion::Articulation::new(&mesh.positions, &skinned).joints(),
        tapmo::motion::Articulation::new(&mesh.positions, &blended).joints()
    );
}

/// The core promise on a character made of pieces: the shipped rig holds the Crab's own clip without
/// tearing it (`docs/EVAL.md`, session 12: refit torn 1.6 % with the blend as the skin, 0.6 % with the
/// skin `predict` makes).
#[test]
fn the_shipped_skin_holds_a_real_clip_better_than_the_blend() {
    let character = common::bundled("Crab");
    let mut clip = character
        .rig
        .as_ref()
        .and_then(|r| r.clips.iter().find(|c| c.frame_count() > 1))
        .expect("the Crab has a clip")
        .clone();
    clip.frames.truncate(120);
    let mut p =
        HandlePredictor::load_default(&Device::flex()).expect("the shipped predictor loads");
    let refit = |p: &HandlePredictor| {
        let rig = p.predict(&character.mesh, UpAxis::Y).expect("predicts").rig;
        tapmo::bake::refit(&character, &clip, &rig, Default::default()).expect("refits")
    };
    let skin = refit(&p);
    p.set_skin(SkinOptions::BLEND).unwrap();
    let blend = refit(&p);
    assert!(
        skin.torn_fit < 0.01 && skin.torn_fit < 0.6 * blend.torn_fit,
        "torn {} with the skin, {} with the blend",
        skin.torn_fit,
        blend.torn_fit
    );
    assert!(
        skin.mean_error < blend.mean_error,
        "error {} with the skin, {} with the blend",
        skin.mean_error,
        blend.mean_error
    );
}

/// Chains on a bundled character: the shipped rig gives the T-rex's tail and head (each one handle
/// from the body out) a chain, and its own clip refitted through the rig tears less and lands closer
/// (`docs/EVAL.md`, session 17: refit torn 6.0 → 3.4 %, error 1.73 → 1.33 % of height); humanoids get
/// none.
#[test]
fn a_long_tail_gets_a_chain_and_holds_the_characters_own_clip_better() {
    let character = common::bundled("Trex");
    let mut clip = character
        .rig
        .as_ref()
        .and_then(|r| r.clips.iter().find(|c| c.frame_count() > 1))
        .expect("the Trex has a clip")
        .clone();
    clip.frames.truncate(120);
    let mut p =
        HandlePredictor::load_default(&Device::flex()).expect("the shipped predictor loads");
    let chained = p.predict(&character.mesh, UpAxis::Y).expect("predicts").rig;
    assert!(
        chained.chains.len() >= 2 && chained.chains.iter().all(|c| c.handles.len() >= 3),
        "chains {:?}",
        chained.chains
    );
    chained
        .validate("Trex", character.mesh.vertex_count())
        .expect("a valid rig");
    p.set_skin(SkinOptions {
        chains: false,
        ..Default::default()
    })
    .unwrap();
    let single = p.predict(&character.mesh, UpAxis::Y).expect("predicts").rig;
    assert!(single.chains.is_empty());
    let refit =
        |rig| tapmo::bake::refit(&character, &clip, rig, Default::default()).expect("refits");
    let (with, without) = (refit(&chained), refit(&single));
    assert!(
        with.torn_fit < 0.8 * without.torn_fit && with.mean_error < without.mean_error,
        "torn {} / error {} with chains, {} / {} without",
        with.torn_fit,
        with.mean_error,
        without.torn_fit,
        without.mean_error
    );
    let casual = common::bundled("Casual");
    p.set_skin(SkinOptions::default()).unwrap();
    let rig = p.predict(&casual.mesh, UpAxis::Y).expect("predicts").rig;
    assert!(
        rig.chains.is_empty(),
        "a humanoid gets no chain: {:?}",
        rig.chains
    );
}

/// The default closing of the joints: every denoising step on a rig without chains or free shoulders,
/// the finished motion only on one with chains (where closing every step runs away: `docs/EVAL.md`,
/// session 19) or free shoulders (where it lays a body raising a hand down: session 29) — the shipped
/// networks on the bundled Trex, Casual and Knight, short generations, compared exactly.
#[test]
fn the_default_closing_is_final_on_a_chained_rig_or_free_shoulders_and_every_step_elsewhere() {
    use tapmo::diffusion::sample::{Articulate, SampleOptions};

    let device = Device::flex();
    let (model, encoder) = shipped_motion_networks(&device);
    let predictor = HandlePredictor::load_default(&device).expect("the shipped predictor loads");
    assert_eq!(Articulate::default(), Articulate::Auto);
    // (character, has chains, has free shoulders: its joint tree runs chest → upper arm → forearm)
    for (name, chained, shoulders) in [
        ("Trex", true, false),
        ("Casual", false, true),
        ("KnightCharacter", false, false),
    ] {
        let mesh = common::bundled(name).mesh;
        let pred = predictor.predict(&mesh, UpAxis::Y).expect("predicts");
        assert_eq!(!pred.rig.chains.is_empty(), chained, "{name}'s chains");
        let nrig = tapmo::diffusion::animate::NormalizedRig::new(&pred.rig, &mesh.positions);
        let joints = tapmo::handles::chains::network_closing(
            &nrig.norm.apply(&mesh.positions),
            &nrig.rig,
            &Default::default(),
        );
        assert_eq!(joints.frees_shoulders(), shoulders, "{name}'s shoulders");
        let generate = |articulate| {
            let options = SampleOptions {
                steps: 4,
                articulate,
                ..Default::default()
            };
            walk(&model, &encoder, &pred, &mesh, &options, true, true).data
        };
        let (auto, final_, every) = (
            generate(Articulate::Auto),
            generate(Articulate::Final),
            generate(Articulate::EveryStep),
        );
        assert_ne!(final_, every, "{name}: the two closings differ");
        let expected = if chained || shoulders {
            &final_
        } else {
            &every
        };
        assert_eq!(&auto, expected, "{name}: the default closing");
    }
}

/// The shipped denoiser and text encoder.
fn shipped_motion_networks(
    device: &Device,
) -> (tapmo::diffusion::MotionDiffusion, tapmo::text::MiniLm) {
    let model =
        tapmo::diffusion::MotionDiffusion::load(&tapmo::diffusion::default_weights(), device)
            .expect("the shipped denoiser loads");
    let encoder =
        tapmo::text::MiniLm::load_default(device).expect("the shipped text encoder loads");
    (model, encoder)
}

/// The shipped pair stands the Casual's soles in the ground (15 % of its height below it, session 30);
/// planted, they touch it, and nothing but the root's path has changed. Stepping too (the default),
/// its walk takes turns, and nothing but the path and the legs has changed.
#[test]
fn the_default_generation_plants_the_casuals_feet_on_the_ground_moving_only_its_path() {
    let device = Device::flex();
    let (model, encoder) = shipped_motion_networks(&device);
    let predictor = HandlePredictor::load_default(&device).expect("the shipped predictor loads");
    let mesh = common::bundled("Casual").mesh;
    let pred = predictor.predict(&mesh, UpAxis::Y).expect("predicts");
    let options = tapmo::diffusion::sample::SampleOptions {
        steps: 10,
        ..Default::default()
    };
    let free = walk(&model, &encoder, &pred, &mesh, &options, false, false);
    let planted = walk(&model, &encoder, &pred, &mesh, &options, true, false);
    let stepped = walk(&model, &encoder, &pred, &mesh, &options, true, true);
    let feet = tapmo::motion::feet::Feet::new(&mesh.positions, &pred.rig)
        .expect("the Casual stands on two feet");
    let footing = |m: &HandleMotion| {
        feet.footing(
            &mesh.positions,
            &pred.rig,
            m,
            &tapmo::motion::feet::MEASURED,
        )
        .expect("a foot is planted")
    };
    assert!(
        footing(&planted).off_ground < 0.01,
        "planted soles off the ground: {:?}, free {:?}",
        footing(&planted),
        footing(&free)
    );
    let k = free.handle_count;
    let s = HandleMotion::stride(k);
    let mut path_moved = false;
    for (i, (a, b)) in free.data.iter().zip(&planted.data).enumerate() {
        if (9 * k..9 * k + 3).contains(&(i % s)) {
            path_moved |= (a - b).abs() > 1e-4;
        } else {
            assert_eq!(a, b, "feature {} of frame {} changed", i % s, i / s);
        }
    }
    assert!(path_moved, "planting changed nothing");
    // The legs' handles (slots 11–16) and what hangs from them may change; the torso, arms and head
    // keep the motion's own turns and translations.
    for (i, (a, b)) in planted.data.iter().zip(&stepped.data).enumerate() {
        let c = i % s;
        let handle = if c < 3 * k {
            c / 3
        } else if c < 9 * k {
            (c - 3 * k) / 6
        } else {
            k
        };
        if handle <= 10 {
            assert_eq!(
                a,
                b,
                "feature {c} (handle {handle}) of frame {} changed",
                i / s
            );
        }
    }
    assert_steps(&feet, &mesh.positions, &pred.rig, &stepped, &planted, 0.7);
}

/// The bundled Horse rigged as the app rigs it (`SkinOptions::authoring`): its four legs laid along its
/// surface on slots of their own — the front pair on the arm slots, turning as the hind legs on their
/// side (`HandleRig::twins`) —, all four legs found for the steps, and its walk then takes turns.
#[test]
fn the_horse_stands_on_four_legs_of_its_own_and_its_walk_steps() {
    let device = Device::flex();
    let (model, encoder) = shipped_motion_networks(&device);
    let predictor = authoring_predictor(&device);
    let mesh = common::bundled("Horse").mesh;
    let pred = predictor.predict(&mesh, UpAxis::Y).expect("predicts");
    assert!(
        pred.limbs.four_legs && pred.limbs.limbs.len() == 4,
        "{:?}",
        pred.limbs.not_laid
    );
    assert_eq!(pred.rig.twins.len(), 6);
    let legs = tapmo::motion::steps::Legs::of_rig(&mesh.positions, &pred.rig).expect("legs");
    assert_eq!(legs.count(), 4, "{:?}", legs.describe(&pred.rig.names));
    let options = tapmo::diffusion::sample::SampleOptions {
        steps: 10,
        ..Default::default()
    };
    let planted = walk(&model, &encoder, &pred, &mesh, &options, true, false);
    let stepped = walk(&model, &encoder, &pred, &mesh, &options, true, true);
    let feet = tapmo::motion::feet::Feet::new(&mesh.positions, &pred.rig).expect("feet");
    assert_steps(&feet, &mesh.positions, &pred.rig, &stepped, &planted, 0.6);
}

/// The shipped predictor with the skin the app makes (`SkinOptions::authoring`).
fn authoring_predictor(device: &Device) -> HandlePredictor {
    let mut predictor = HandlePredictor::load_default(device).expect("the shipped predictor loads");
    predictor
        .set_skin(SkinOptions::authoring())
        .expect("valid options");
    predictor
}

/// The four Quaternius mechs as the app rigs them (their own skin, `handles::own_skin`): each hangs its
/// thighs beside the torso from an unskinned `Body` and its feet from the armature for their IK;
/// George's and Leela's legs zigzag down to a lower leg or a foot plate, Leela has no arms, and a
/// straddling joint went one way on one side and the other on the other; both legs of each are found
/// for the steps, under the trunk, and George's walk then takes turns (skipped without the data).
#[test]
fn the_mechs_legs_hang_from_the_trunk_through_their_own_skeletons_and_step() {
    let Some(data) = common::data_or_skip("the_mechs_legs_hang_from_the_trunk") else {
        return;
    };
    let device = Device::flex();
    let predictor = authoring_predictor(&device);
    let (model, encoder) = shipped_motion_networks(&device);
    // George stands on a lower leg its rig gives the foot; Mike's and Stan's shins carry their
    // soles; Leela, a head on two legs, has no arms.
    let legs_of = [
        (
            "Leela",
            [
                "h11.thigh.L → h12.shin.L → h13.foot.L",
                "h14.thigh.R → h15.shin.R → h16.foot.R",
            ],
        ),
        (
            "Stan",
            ["h11.thigh.L → h12.shin.L", "h14.thigh.R → h15.shin.R"],
        ),
        (
            "George",
            [
                "h11.thigh.L → h12.shin.L → h13.foot.L",
                "h14.thigh.R → h15.shin.R → h16.foot.R",
            ],
        ),
        (
            "Mike",
            ["h11.thigh.L → h12.shin.L", "h14.thigh.R → h15.shin.R"],
        ),
    ];
    for (name, sides) in legs_of {
        let c = tapmo::mesh::load(&data.join(format!("quaternius/mech_pack/{name}.glb")))
            .unwrap_or_else(|e| panic!("{name} loads: {e}"));
        let pred = predictor
            .predict_character(&c.mesh, c.rig.as_ref(), UpAxis::Y)
            .expect("predicts");
        assert!(
            pred.own_skin.is_some_and(|o| o.used),
            "{name}: its own skin"
        );
        let legs = tapmo::motion::steps::Legs::of_rig(&c.mesh.positions, &pred.rig)
            .unwrap_or_else(|why| panic!("{name}: no legs: {why}"));
        let described = legs.describe(&pred.rig.names);
        assert_eq!(legs.count(), 2, "{name}: {described:?}");
        for (leg, side) in described.iter().zip(sides) {
            let trunk = ["h00.root → ", "h01.spine → "]
                .iter()
                .any(|t| leg.starts_with(t));
            assert!(trunk && leg.ends_with(side), "{name}: {described:?}");
        }
        if name == "George" {
            let options = tapmo::diffusion::sample::SampleOptions {
                steps: 10,
                ..Default::default()
            };
            let mesh = &c.mesh;
            let planted = walk(&model, &encoder, &pred, mesh, &options, true, false);
            let stepped = walk(&model, &encoder, &pred, mesh, &options, true, true);
            let feet = tapmo::motion::feet::Feet::new(&mesh.positions, &pred.rig).expect("feet");
            assert_steps(&feet, &mesh.positions, &pred.rig, &stepped, &planted, 0.6);
        }
    }
}

/// Where the surface finds a rigged humanoid's limbs as its skeleton names them they are kept (the
/// bundled Casual); where they miss most of what the joints say a limb is, the joints' limbs are laid
/// (mech Stan's legs, found along the surface as their lower spikes: each thigh then its own handle
/// and both legs found for the steps; skipped without the data).
#[test]
fn surface_limbs_that_miss_the_skeletons_limbs_give_way_to_them() {
    let device = Device::flex();
    let predictor = authoring_predictor(&device);
    let predict = |c: &tapmo::mesh::Character| {
        predictor
            .predict_character(&c.mesh, c.rig.as_ref(), UpAxis::Y)
            .expect("predicts")
    };
    let casual = predict(&common::bundled("Casual"));
    assert_eq!(casual.limbs.from_joints, 0, "the surface's limbs kept");
    let covered = casual
        .limbs
        .joints_covered
        .expect("measured against its joints");
    assert!(
        covered >= tapmo::handles::joint_parts::SURFACE_COVERS,
        "{covered}"
    );
    let Some(data) = common::data_or_skip("surface_limbs_that_miss_the_skeletons_limbs") else {
        return;
    };
    let stan = tapmo::mesh::load(&data.join("quaternius/mech_pack/Stan.glb")).expect("Stan loads");
    let pred = predict(&stan);
    assert!(
        pred.limbs.from_joints > 0,
        "{:?}",
        pred.limbs.joints_covered
    );
    assert!(pred.limbs.joints_covered.is_some_and(|c| c < 0.1));
    let own = stan.rig.as_ref().expect("rigged");
    let thigh = |name: &str| {
        let j = own
            .skeleton
            .names
            .iter()
            .position(|n| n == name)
            .expect(name);
        let v = (0..stan.mesh.vertex_count())
            .find(|&v| {
                own.skin
                    .influences(v)
                    .any(|(i, w)| i as usize == j && w > 0.99)
            })
            .expect("a vertex on the thigh alone");
        pred.rig.dominant(v)
    };
    assert_eq!(
        [thigh("UpperLeg.L"), thigh("UpperLeg.R")],
        [11, 14],
        "each thigh on its own slot"
    );
    let legs = tapmo::motion::steps::Legs::of_rig(&stan.mesh.positions, &pred.rig);
    assert!(
        legs.as_ref().is_ok_and(|l| l.count() == 2),
        "{:?}",
        legs.err()
    );
}

/// The feet of `stepped` take turns (stepping above `least`) and more than those of `planted`.
fn assert_steps(
    feet: &tapmo::motion::feet::Feet,
    rest: &[Vec3],
    rig: &HandleRig,
    stepped: &HandleMotion,
    planted: &HandleMotion,
    least: f32,
) {
    let gait = |m: &HandleMotion| feet.gait(rest, rig, m).map_or(0.0, |g| g.stepping);
    assert!(
        gait(stepped) > least && gait(stepped) > gait(planted),
        "stepping {} against {} planted",
        gait(stepped),
        gait(planted)
    );
}

/// A one-second "a person walks forward" on `mesh` through its prediction, as the app generates it.
fn walk(
    model: &tapmo::diffusion::MotionDiffusion,
    encoder: &tapmo::text::MiniLm,
    pred: &tapmo::handles::Prediction,
    mesh: &tapmo::mesh::Mesh,
    options: &tapmo::diffusion::sample::SampleOptions,
    plant_feet: bool,
    step_feet: bool,
) -> HandleMotion {
    use tapmo::diffusion::animate::{NormalizedRig, OnMesh, Segment, generate_on_mesh};
    let nrig = NormalizedRig::new(&pred.rig, &mesh.positions);
    let job = OnMesh {
        shape_feature: &pred.shape_feature,
        nrig: &nrig,
        positions: &mesh.positions,
        triangles: &mesh.triangles,
        keep: None,
        refine: false,
        plant_feet,
        step_feet,
    };
    let segments = [Segment {
        prompt: "a person walks forward".into(),
        seconds: 1.0,
    }];
    let cancel = std::sync::atomic::AtomicBool::new(false);
    generate_on_mesh(model, encoder, &job, &segments, options, &cancel, |_, _| {})
        .expect("generates")
}

/// A rigged character skinned with its own weights (`handles::own_skin`): by default only one made of
/// rigid parts — the bundled Knight as it is (30 % of its vertices on one joint alone) keeps the
/// predicted weights, made of rigid parts (each vertex bound to its heaviest joint) its own; and on the
/// cyberpunk pack's Enemy_Large (held out of training; skipped without the data) the skeleton, fitted to
/// the motion the app shows, follows it far closer on its own skin than on the predicted one (the ten
/// segmented characters of `docs/EVAL.md`, session 20: 0.8–6.6 → 0.0–1.2 % of height).
#[test]
fn a_segmented_character_keeps_its_own_skin_and_its_skeleton_follows_the_motion() {
    use tapmo::diffusion::sample::SampleOptions;
    use tapmo::handles::own_skin::OwnSkin;

    let device = Device::flex();
    let mut predictor =
        HandlePredictor::load_default(&device).expect("the shipped predictor loads");
    assert_eq!(OwnSkin::default(), OwnSkin::Segmented);
    let knight = common::bundled("KnightCharacter");
    let smooth = knight.rig.clone().expect("rigged");
    let mut segmented = smooth.clone();
    segmented.skin = tapmo::rig::SkinWeights::new();
    for v in 0..knight.mesh.vertex_count() {
        let heaviest = smooth.skin.influences(v).max_by(|a, b| a.1.total_cmp(&b.1));
        segmented.skin.push(heaviest.map(|(j, _)| (j, 1.0)), 0);
    }
    let predict = |p: &HandlePredictor, mesh: &tapmo::mesh::Mesh, own| {
        let pred = p
            .predict_character(mesh, Some(own), UpAxis::Y)
            .expect("predicts");
        pred.rig
            .validate("character", mesh.vertex_count())
            .expect("a valid rig");
        pred
    };
    let plain = predict(&predictor, &knight.mesh, &smooth);
    assert!(plain.own_skin.is_some_and(|o| !o.used && o.rigid < 0.5));
    assert!(plain.rig.skeleton_joints.is_empty());
    let own = predict(&predictor, &knight.mesh, &segmented);
    assert!(own.own_skin.is_some_and(|o| o.used && o.rigid == 1.0));
    assert!(!own.rig.skeleton_joints.is_empty());

    let Some(data) = common::data_or_skip("a_segmented_character_keeps_its_own_skin") else {
        return;
    };
    let enemy = tapmo::mesh::load(&data.join("quaternius/cyberpunk_pack/Enemy_Large.glb"))
        .expect("the Enemy_Large loads");
    let skeletal = enemy.rig.as_ref().expect("rigged");
    let (model, encoder) = shipped_motion_networks(&device);
    // The skeleton's fit to the motion, share of the height.
    let mut fit = |choice: OwnSkin| {
        predictor
            .set_skin(SkinOptions {
                own_skin: choice,
                ..Default::default()
            })
            .unwrap();
        let pred = predict(&predictor, &enemy.mesh, skeletal);
        let options = SampleOptions {
            steps: 10,
            ..Default::default()
        };
        let motion = walk(&model, &encoder, &pred, &enemy.mesh, &options, true, true);
        let (_, fit) = tapmo::export::clip_on_skeleton(
            &enemy.mesh.positions,
            skeletal,
            &pred.rig,
            &motion,
            "walk",
        )
        .expect("fits");
        (pred.own_skin.is_some_and(|o| o.used), fit.mean)
    };
    let (used, own) = fit(OwnSkin::Segmented);
    let (_, predicted) = fit(OwnSkin::Never);
    assert!(used, "the Enemy_Large is made of rigid parts");
    assert!(
        own < 0.002 && own < 0.1 * predicted,
        "the skeleton misses the motion by {own} of the height on its own skin, {predicted} on the \
         predicted one"
    );
}

/// Mech George (held out of training; skipped without the data) on its own skin: the network leans
/// its pelvis to the left thigh's handle, which made the pelvis and the other leg swing with that
/// thigh; the joint both legs hang from goes to the trunk, so the thighs hold alike and the hips hold
/// the pelvis.
#[test]
fn a_mechs_pelvis_goes_to_the_trunk_not_to_the_thigh_it_leans_to() {
    let Some(data) = common::data_or_skip("a_mechs_pelvis_goes_to_the_trunk") else {
        return;
    };
    let george =
        tapmo::mesh::load(&data.join("quaternius/mech_pack/George.glb")).expect("George loads");
    let own = george.rig.as_ref().expect("rigged");
    let predictor =
        HandlePredictor::load_default(&Device::flex()).expect("the shipped predictor loads");
    let pred = predictor
        .predict_character(&george.mesh, Some(own), UpAxis::Y)
        .expect("predicts");
    assert!(
        pred.own_skin.is_some_and(|o| o.used),
        "George is made of rigid parts"
    );
    let n = george.mesh.vertex_count();
    let k = pred.rig.handle_count();
    let mut share = vec![0.0f32; k];
    for v in 0..n {
        share[pred.rig.dominant(v)] += 1.0 / n as f32;
    }
    let (hips, thigh_l, thigh_r) = (share[0], share[11], share[14]);
    assert!(hips > 0.01, "the hips hold {hips} of the vertices");
    assert!(
        (thigh_l - thigh_r).abs() < 0.005,
        "thighs L {thigh_l} and R {thigh_r} of the vertices"
    );
}

#[test]
fn laid_limbs_turn_hanging_arms_to_the_motion_datas_rest_in_the_meshs_own_space() {
    let device = Device::flex();
    let mut p = HandlePredictor::new(tiny_config().with_handles(30), &device);
    let mesh = shapes::hanging_arms_figure();
    // Off by default: the network's weights, no turns.
    let plain = p.predict(&mesh, UpAxis::Y).expect("predict");
    assert!(plain.limbs.limbs.is_empty() && plain.rig.rest_turns.is_empty());
    p.set_skin(SkinOptions {
        limbs: true,
        ..Default::default()
    })
    .unwrap();
    let laid = p.predict(&mesh, UpAxis::Y).expect("predict");
    assert_eq!(laid.limbs.limbs.len(), 4, "{:?}", laid.limbs.not_laid);
    laid.rig
        .validate("rig", mesh.vertex_count())
        .expect("a valid rig");
    let turned: Vec<usize> = laid.rig.rest_turns.iter().map(|t| t.handle).collect();
    assert_eq!(turned, [5, 6, 7, 8, 9, 10], "both arms' slots");
    // The hanging left arm (+x) turns outward, up towards the data's 45°: about +z.
    let left = laid.rig.rest_turns[0];
    let (axis, angle) = glam::Quat::from_mat3(&left.turn).to_axis_angle();
    assert!(
        axis.z > 0.9 && (0.2..0.9).contains(&angle),
        "{axis} {angle}"
    );
    assert!(left.pivot.x > 0.0 && left.pivot.y > 0.6, "{}", left.pivot);
    // The same body modelled Z-up: the turns come back in its own space.
    let to_z_up = Mat3::from_rotation_x(std::f32::consts::FRAC_PI_2);
    let mut z_up = mesh.clone();
    z_up.positions.iter_mut().for_each(|q| *q = to_z_up * *q);
    z_up.normals.iter_mut().for_each(|n| *n = to_z_up * *n);
    let rotated = p.predict(&z_up, UpAxis::Z).expect("predict");
    let again = rotated.rig.rest_turns[0];
    assert!(
        again.pivot.abs_diff_eq(to_z_up * left.pivot, 1e-3),
        "{} vs {}",
        again.pivot,
        left.pivot
    );
    assert!((again.turn - to_z_up * left.turn * to_z_up.transpose()).abs_diff_eq(Mat3::ZERO, 1e-3));
}

#[test]
fn laid_limbs_smoothed_over_their_own_radius_keep_their_parts_and_the_torso_its_skin() {
    // The Adventurer's T-posed arms: smoothed over the skin's 0.3 heights its forearm holds a quarter
    // of its own weight (`docs/EVAL.md`, session 35); over 0.1 inside the limbs, most of it.
    let adventurer = common::bundled("Adventurer");
    let mut p =
        HandlePredictor::load_default(&Device::flex()).expect("the shipped predictor loads");
    let mut predict = |limb_smoothing: f32| {
        p.set_skin(SkinOptions {
            limb_smoothing,
            ..SkinOptions::authoring()
        })
        .unwrap();
        p.predict(&adventurer.mesh, UpAxis::Y)
            .expect("predicts")
            .rig
    };
    let (broad, crisp) = (predict(0.3), predict(0.1));
    let k = broad.handles.len();
    let positions = &adventurer.mesh.positions;
    // The left forearm, by where it lies on the T-posed mesh, and the middle of the chest.
    let (lo, hi) =
        (positions.iter()).fold((Vec3::MAX, Vec3::MIN), |(a, b), p| (a.min(*p), b.max(*p)));
    let h = hi.y - lo.y;
    let forearm: Vec<usize> = (0..positions.len())
        .filter(|&v| (0.22..0.31).contains(&(positions[v].x / h)) && positions[v].y > 0.7 * h)
        .collect();
    let chest: Vec<usize> = (0..positions.len())
        .filter(|&v| positions[v].x.abs() < 0.02 * h && (0.6..0.7).contains(&(positions[v].y / h)))
        .collect();
    assert!(
        forearm.len() >= 20 && chest.len() >= 20,
        "{} / {}",
        forearm.len(),
        chest.len()
    );
    let mean = |rig: &tapmo::motion::HandleRig, vs: &[usize], handle: usize| {
        vs.iter().map(|&v| rig.weights[v * k + handle]).sum::<f32>() / vs.len() as f32
    };
    let (was, now) = (mean(&broad, &forearm, 6), mean(&crisp, &forearm, 6));
    assert!(
        now > was + 0.15 && now > 0.45,
        "forearm.L holds {was} of its part, then {now}"
    );
    // The torso keeps the broad skin.
    for s in 0..5 {
        assert!((mean(&broad, &chest, s) - mean(&crisp, &chest, s)).abs() < 1e-3);
    }
}
