//! The denoiser, trainer and sampler with a tiny network on a tiny synthetic cache and a stand-in text
//! encoder: training lowers the loss and resumes, sampling is seeded, streams every step, honours locks
//! and cancels.
#![allow(clippy::unwrap_used)] // fixture helpers outside #[test] functions

use burn::prelude::Device;
use std::sync::atomic::AtomicBool;

use tapmo::diffusion::MotionDiffusion;
use tapmo::diffusion::sample::{Articulate, Condition, Lock, SampleOptions, Sampler, sample};
use tapmo::diffusion::train::{TrainData, TrainOptions, train};
use tapmo::motion::{Articulation, HandleMotion};
use tapmo::text::TextEncoder;

use crate::common::tiny::{
    K, TestBody, TestWindow, WordHash, bar_rig, motion, tiny_cache, tiny_config, write_cache,
};

#[test]
fn training_lowers_the_loss_resumes_and_the_sampler_streams_seeded_locked_motions() {
    let dir = tempfile::tempdir().unwrap();
    let cache = tiny_cache(&dir.path().join("cache"));
    let data = TrainData::load(&cache, &WordHash, |_| {}).unwrap();
    let out = dir.path().join("tiny.bpk");
    let options = TrainOptions {
        steps: 60,
        batch: 8,
        learning_rate: 3e-3,
        checkpoint_every: 30,
        ..Default::default()
    };
    let device = Device::flex();
    let first = train(
        &data,
        tiny_config(),
        options.clone(),
        &out,
        None,
        &device,
        |_| {},
    )
    .unwrap();
    assert_eq!(first.len(), 2);
    let (a, b) = (first[0].validation.unwrap(), first[1].validation.unwrap());
    assert!(b < a, "validation loss falls: {a} → {b}");
    // Resuming to a higher step count continues from the checkpoint.
    let more = TrainOptions {
        steps: 90,
        ..options
    };
    let second = train(&data, tiny_config(), more, &out, None, &device, |_| {}).unwrap();
    assert_eq!(
        second.iter().map(|h| h.step).collect::<Vec<_>>(),
        vec![30, 60, 90]
    );

    let model = MotionDiffusion::load(&out, &device).unwrap();
    let text = WordHash.encode("a person does a wave").unwrap();
    let shape = [0.5f32; 4];
    let cond = Condition {
        text: &text,
        shape: &shape,
        articulation: None,
    };
    let opts = SampleOptions {
        frames: 42,
        steps: 10,
        guidance: 2.0,
        seed: 5,
        sampler: Sampler::Ddim,
        smoothing: 0.0,
        adaptation: true,
        articulate: Articulate::EveryStep,
        ..Default::default()
    };
    let mut seen = Vec::new();
    let m1 = sample(&model, &cond, None, &opts, &AtomicBool::new(false), |p| {
        seen.push((p.step, p.steps, p.x0.frame_count()))
    })
    .unwrap();
    assert_eq!(seen.len(), 10);
    assert!(seen.iter().all(|s| s.1 == 10 && s.2 == 42));
    assert_eq!(m1.frame_count(), 42);
    assert!(m1.data.iter().all(|x| x.is_finite()));
    let m2 = sample(&model, &cond, None, &opts, &AtomicBool::new(false), |_| {}).unwrap();
    assert_eq!(m1, m2, "same seed, same motion");
    let m3 = sample(
        &model,
        &cond,
        None,
        &SampleOptions {
            seed: 6,
            ..opts.clone()
        },
        &AtomicBool::new(false),
        |_| {},
    )
    .unwrap();
    assert_ne!(m1, m3);
    // Guidance confined to noise levels no step reaches is no guidance (scale 1); over all of them it
    // is the plain guided sample.
    let at = |guidance, guidance_interval| {
        let o = SampleOptions {
            guidance,
            guidance_interval,
            ..opts.clone()
        };
        sample(&model, &cond, None, &o, &AtomicBool::new(false), |_| {}).unwrap()
    };
    assert_eq!(at(2.0, [1.0, 1.0]), at(1.0, [0.0, 1.0]));
    assert_eq!(at(2.0, [0.0, 1.0]), m1);
    assert_ne!(at(2.0, [0.5, 1.0]), m1);
    let ddpm = SampleOptions {
        sampler: Sampler::Ddpm,
        ..opts.clone()
    };
    assert!(
        sample(&model, &cond, None, &ddpm, &AtomicBool::new(false), |_| {})
            .unwrap()
            .data
            .iter()
            .all(|x| x.is_finite())
    );

    // Lock handle 2 to a walk: those features come out exactly as the base; the rest is generated.
    let base = motion("walk", 42, 0.0);
    let lock = Lock::handles(base.clone(), &[2]);
    let locked = sample(
        &model,
        &cond,
        Some(&lock),
        &opts,
        &AtomicBool::new(false),
        |_| {},
    )
    .unwrap();
    let s = HandleMotion::stride(K);
    for f in 0..42 {
        for (c, &m) in lock.mask[f * s..(f + 1) * s].iter().enumerate() {
            if m {
                assert!((locked.data[f * s + c] - base.data[f * s + c]).abs() < 1e-4);
            }
        }
    }
    assert!(lock.mask.iter().any(|m| !m));

    // With the rig's joints, the sampler closes them (every step, or on the result) and locked
    // handles still come out exactly as the base.
    let (rest, rig) = bar_rig();
    let art = Articulation::new(&rest, &rig).with_anchor(tapmo::motion::articulate::HARD_ANCHOR);
    let with_joints = Condition {
        articulation: Some(&art),
        ..cond
    };
    let none = AtomicBool::new(false);
    // The open run's x̂₀ at every step: the closed run's previews are the same steps, projected.
    let mut open_previews = Vec::new();
    let open = sample(&model, &cond, None, &opts, &none, |p| {
        open_previews.push(art.mean_gap(p.x0))
    })
    .unwrap();
    let every = sample(&model, &with_joints, None, &opts, &none, |_| {}).unwrap();
    let last = SampleOptions {
        articulate: Articulate::Final,
        ..opts.clone()
    };
    let mut previews = Vec::new();
    let closed = sample(&model, &with_joints, None, &last, &none, |p| {
        previews.push(art.mean_gap(p.x0))
    })
    .unwrap();
    let (g_open, g_every, g_last) = (
        art.mean_gap(&open),
        art.mean_gap(&every),
        art.mean_gap(&closed),
    );
    assert!(
        g_open > 1e-3,
        "the tiny model leaves the joints open: {g_open}"
    );
    // Closing at the end closes what the rotations allow (three handles that all overlap form a loop,
    // which conflicting rotations cannot close exactly). Every step changes the rotations the network
    // makes (on real characters for the worse, docs/EVAL.md): here it only has to run and stay finite.
    assert!(g_last < 0.1 * g_open, "{g_open} → {g_last}");
    assert!(g_every.is_finite() && every.data.iter().all(|x| x.is_finite()));
    // Step by step against the same step left open (the tiny model's final gap varies from run to run
    // with the order of the backend's parallel sums, so a fixed fraction of it is a flaky bound).
    assert_eq!(previews.len(), open_previews.len());
    assert!(
        previews
            .iter()
            .zip(&open_previews)
            .all(|(c, o)| *c < 0.1 * *o),
        "{previews:?} vs open {open_previews:?}"
    );
    let locked_closed = sample(&model, &with_joints, Some(&lock), &opts, &none, |_| {}).unwrap();
    for f in 0..42 {
        for (c, &m) in lock.mask[f * s..(f + 1) * s].iter().enumerate() {
            if m {
                assert!((locked_closed.data[f * s + c] - base.data[f * s + c]).abs() < 1e-4);
            }
        }
    }
    // With handle 2 held exactly, its joints close only partway and the projection minimises the
    // weighted squared gap with an anchor, not this mean, so the mean is not bound to fall (seen:
    // 0.0190 → 0.0203 and 0.0150 → 0.0209 in runs that differ only in the order of parallel sums). What
    // holds: the held handle is exact (above) and the closed motion is finite.
    let g_locked_closed = art.mean_gap(&locked_closed);
    assert!(
        g_locked_closed.is_finite() && locked_closed.data.iter().all(|x| x.is_finite()),
        "{g_locked_closed}"
    );
    // In-betweening: first and last 8 frames locked.
    let ib = Lock::frames(base.clone(), |f| !(8..34).contains(&f));
    let between = sample(
        &model,
        &cond,
        Some(&ib),
        &opts,
        &AtomicBool::new(false),
        |_| {},
    )
    .unwrap();
    assert_eq!(between.frame_slice(0), base.frame_slice(0));
    assert_eq!(between.frame_slice(41), base.frame_slice(41));

    // Cancel stops the sampler; bad requests are errors, not panics.
    assert!(sample(&model, &cond, None, &opts, &AtomicBool::new(true), |_| {}).is_err());
    let too_long = SampleOptions {
        frames: 500,
        ..opts
    };
    assert!(
        sample(
            &model,
            &cond,
            None,
            &too_long,
            &AtomicBool::new(false),
            |_| {}
        )
        .is_err()
    );
}

#[test]
fn the_delta_head_learns_its_arap_labels_and_is_applied_except_where_locked() {
    use tapmo::diffusion::adapt_train::{AdaptBodies, AdaptTrainOptions, train_adaptation};
    let dir = tempfile::tempdir().unwrap();
    let cache = tiny_cache(&dir.path().join("cache"));
    let data = TrainData::load(&cache, &WordHash, |_| {}).unwrap();
    let base = dir.path().join("base.bpk");
    let device = Device::flex();
    let options = TrainOptions {
        steps: 30,
        batch: 8,
        learning_rate: 3e-3,
        checkpoint_every: 30,
        ..Default::default()
    };
    train(&data, tiny_config(), options, &base, None, &device, |_| {}).unwrap();
    let adapt = AdaptTrainOptions {
        steps: 40,
        batch: 4,
        learning_rate: 1e-2,
        frame_stride: 2,
        checkpoint_every: 20,
        ..Default::default()
    };
    let bodies = AdaptBodies::load(&cache, &data, adapt.arap).unwrap();
    let out = dir.path().join("adapted.bpk");
    let record =
        train_adaptation(&base, &data, &bodies, adapt, &out, None, &device, |_| {}).unwrap();
    assert_eq!(
        record.history.iter().map(|h| h.step).collect::<Vec<_>>(),
        vec![0, 20, 40]
    );
    let gap = |i: usize| {
        let v = record.history[i].validation.clone().unwrap();
        (v.with_head - v.with_label).abs()
    };
    assert!(
        gap(2) < gap(0),
        "the head nears its labels: {} → {}",
        gap(0),
        gap(2)
    );

    // The adapted model applies δ; the base model and `adaptation: false` do not.
    let adapted = MotionDiffusion::load(&out, &device).unwrap();
    assert!(adapted.meta.adaptation.is_some());
    let text = WordHash.encode("a person does a walk").unwrap();
    let shape = [0.5f32; 4];
    let cond = Condition {
        text: &text,
        shape: &shape,
        articulation: None,
    };
    let with = SampleOptions {
        frames: 40,
        steps: 8,
        smoothing: 0.0,
        adaptation: true,
        ..Default::default()
    };
    let without = SampleOptions {
        adaptation: false,
        ..with.clone()
    };
    let none = AtomicBool::new(false);
    let a = sample(&adapted, &cond, None, &with, &none, |_| {}).unwrap();
    let b = sample(&adapted, &cond, None, &without, &none, |_| {}).unwrap();
    assert_ne!(a, b);
    // Rotations are not δ's: only translations differ.
    let s = HandleMotion::stride(K);
    for f in 0..a.frame_count() {
        assert_eq!(
            a.data[f * s + 3 * K..f * s + 9 * K],
            b.data[f * s + 3 * K..f * s + 9 * K]
        );
    }
    // Locked handles keep the base motion exactly, δ or not.
    let base_motion = motion("wave", 40, 0.0);
    let lock = Lock::handles(base_motion.clone(), &[0, 1]);
    let locked = sample(&adapted, &cond, Some(&lock), &with, &none, |_| {}).unwrap();
    for (j, m) in lock.mask.iter().enumerate() {
        if *m {
            assert_eq!(locked.data[j], base_motion.data[j], "feature {j}");
        }
    }
}

#[test]
fn the_spring_joint_foot_and_adversarial_losses_are_recorded_checkpointed_and_a_fine_tune_starts_from_its_init()
 {
    use tapmo::diffusion::losses::LossWeights;
    use tapmo::diffusion::train::validation_loss;
    let dir = tempfile::tempdir().unwrap();
    let cache = tiny_cache(&dir.path().join("cache"));
    let data = TrainData::load(&cache, &WordHash, |_| {}).unwrap();
    let device = Device::flex();
    let out = dir.path().join("both.bpk");
    let options = TrainOptions {
        steps: 20,
        batch: 4,
        learning_rate: 3e-3,
        checkpoint_every: 10,
        losses: LossWeights {
            spring: 0.1,
            adversarial: 0.1,
            joint: 1.0,
            feet: 1.0,
        },
        ..Default::default()
    };
    let h = train(
        &data,
        tiny_config(),
        options.clone(),
        &out,
        None,
        &device,
        |_| {},
    )
    .unwrap();
    assert_eq!(h.len(), 2);
    for p in &h {
        // The tiny rig has no limb handles, so L_h is present but zero; L_a starts near log 2.
        assert!(p.spring.is_some_and(f32::is_finite), "{p:?}");
        assert!(p.joint.is_some_and(|j| j.is_finite() && j >= 0.0), "{p:?}");
        assert!(p.feet.is_some_and(|j| j.is_finite() && j >= 0.0), "{p:?}");
        let (g, d) = (p.adversarial.unwrap(), p.discriminator.unwrap());
        assert!(
            g.is_finite() && g > 0.0 && d.is_finite() && d > 0.0,
            "{p:?}"
        );
    }
    let ckpt = tapmo::train_loop::checkpoint_dir(&out);
    assert!(ckpt.join("discriminator.bpk").is_file());
    // Resuming brings the discriminator back and continues the count.
    let more = TrainOptions {
        steps: 30,
        ..options.clone()
    };
    let h = train(&data, tiny_config(), more, &out, None, &device, |_| {}).unwrap();
    assert_eq!(
        h.iter().map(|p| p.step).collect::<Vec<_>>(),
        vec![10, 20, 30]
    );
    // A run of zero steps from `init` writes exactly the weights it started from.
    let tuned = dir.path().join("tuned.bpk");
    let zero = TrainOptions {
        steps: 0,
        init: Some(out.clone()),
        losses: LossWeights::default(),
        ..options
    };
    train(&data, tiny_config(), zero, &tuned, None, &device, |_| {}).unwrap();
    let a = validation_loss(&MotionDiffusion::load(&out, &device).unwrap(), &data).unwrap();
    let b = validation_loss(&MotionDiffusion::load(&tuned, &device).unwrap(), &data).unwrap();
    assert!((a - b).abs() < 1e-6, "{a} vs {b}");
    // Weights of another size are refused, naming the file.
    let other = TrainOptions {
        steps: 0,
        init: Some(out.clone()),
        ..Default::default()
    };
    let err = train(
        &data,
        tiny_config().with_d_model(24),
        other,
        &dir.path().join("other.bpk"),
        None,
        &device,
        |_| {},
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        err.contains("both.bpk") && err.contains("network size"),
        "{err}"
    );
}

#[test]
fn closed_training_windows_keep_their_handles_together() {
    use tapmo::data::cache::{BodyRig, Split};
    let dir = tempfile::tempdir().unwrap();
    let (rest, rig) = bar_rig();
    let triangles: Vec<[u32; 3]> = (0..rest.len() as u32 - 2)
        .map(|i| [i, i + 1, i + 2])
        .collect();
    let body = TestBody {
        id: "bar",
        source: "test",
        rig: BodyRig {
            rest: rest.clone(),
            triangles,
            rig: rig.clone(),
        },
        shape_feature: vec![0.5; 4],
    };
    // "walk" windows move the last handle up and down on its own: its joint opens and closes.
    let windows = (0..6)
        .map(|i| TestWindow {
            body: "bar",
            motion: motion("walk", 40, i as f32),
            split: if i < 4 {
                Split::Train
            } else {
                Split::Validation
            },
            captions: vec!["someone walks".into()],
        })
        .collect();
    let cache = write_cache(dir.path(), vec![body], windows);
    let mut data = TrainData::load(&cache, &WordHash, |_| {}).unwrap();
    let joints = tapmo::motion::articulate::JointOptions::default();
    let art = Articulation::configured(&rest, &rig, &joints);
    let before = art.mean_gap(&data.train_motion(0, &cache).unwrap());
    assert_eq!(
        data.close_joints(&cache, &joints).unwrap(),
        6,
        "every window changes"
    );
    let closed = data.train_motion(0, &cache).unwrap();
    let after = art.mean_gap(&closed);
    assert!(before > 1e-3, "the window's joint opens: {before}");
    assert!(after < 0.5 * before, "closed gap {after} vs open {before}");
    // As the sampler closes a motion: the same projection, to rounding.
    let again = art.project(
        &cache.motion(cache.items(Split::Train).next().unwrap()),
        None,
    );
    let diff = crate::common::max_abs_diff(&again.data, &closed.data);
    assert!(diff < 1e-4, "closed as the sampler closes: {diff}");
}
