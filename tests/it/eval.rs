//! Evaluation on the tiny synthetic cache: the batched sampler gives each motion exactly what sampling it
//! alone gives, the evaluator learns to tell "wave" from "walk", and the benchmark runs end to end.
#![allow(clippy::unwrap_used)] // fixture helpers outside #[test] functions

use burn::prelude::Device;
use std::sync::atomic::AtomicBool;

use tapmo::data::cache::Split;
use tapmo::diffusion::sample::{Condition, Request, SampleOptions, Sampler, sample, sample_batch};
use tapmo::diffusion::{DiffusionMeta, MotionDiffusion};
use tapmo::eval::bench::{BenchData, BenchOptions, Method, report, run};
use tapmo::eval::train::{TrainData, TrainOptions, train};
use tapmo::eval::{Evaluator, EvaluatorConfig};
use tapmo::text::{TextEncoder, cosine};

use crate::common;
use crate::common::tiny::{K, WordHash, motion, tiny_cache, tiny_config};

fn untrained_model(cache: &tapmo::data::cache::Cache) -> MotionDiffusion {
    let config = tiny_config();
    let meta = DiffusionMeta {
        config,
        mean: cache.index.mean.clone(),
        std: cache.index.std.clone(),
        text_encoder: "word-hash".into(),
        max_text_tokens: 8,
        adaptation: None,
    };
    MotionDiffusion::new(meta, &Device::flex()).unwrap()
}

#[test]
fn batched_sampling_equals_sampling_each_motion_alone() {
    let dir = tempfile::tempdir().unwrap();
    let cache = tiny_cache(dir.path());
    let model = untrained_model(&cache);
    let texts = [
        WordHash.encode("a person does a wave").unwrap(),
        WordHash
            .encode("someone walks forward slowly then stops")
            .unwrap(),
    ];
    let shapes = [[0.5f32; 4], [0.1, 0.2, 0.3, 0.4]];
    let lengths = [41usize, 24];
    let options = SampleOptions {
        steps: 6,
        guidance: 2.0,
        sampler: Sampler::Ddpm,
        ..Default::default()
    };
    let requests: Vec<Request> = (0..2)
        .map(|i| Request {
            text: &texts[i],
            shape: &shapes[i],
            lock: None,
            frames: lengths[i],
            seed: 10 + i as u64,
            articulation: None,
        })
        .collect();
    let batch = sample_batch(&model, &requests, &options, &AtomicBool::new(false), None).unwrap();
    for i in 0..2 {
        let alone = sample(
            &model,
            &Condition {
                text: &texts[i],
                shape: &shapes[i],
                articulation: None,
            },
            None,
            &SampleOptions {
                frames: lengths[i],
                seed: 10 + i as u64,
                ..options.clone()
            },
            &AtomicBool::new(false),
            |_| {},
        )
        .unwrap();
        assert_eq!(batch[i].frame_count(), lengths[i]);
        let worst = common::max_abs_diff(&alone.data, &batch[i].data);
        assert!(worst < 1e-3, "motion {i} differs by {worst} in a batch");
    }
}

#[test]
fn the_evaluator_learns_to_match_texts_and_the_benchmark_runs() {
    let dir = tempfile::tempdir().unwrap();
    let cache = tiny_cache(&dir.path().join("cache"));
    let config = EvaluatorConfig::new()
        .with_handles(K)
        .with_d_model(32)
        .with_layers(1)
        .with_heads(2)
        .with_max_frames(48)
        .with_text_dim(8)
        .with_embed(16)
        .with_dropout(0.0);
    let data = TrainData::load(&cache, &WordHash, 48, |_| {}).unwrap();
    // With `--closed`, every window comes twice: as it is, then with its joints closed, of the same
    // take and captions (the tiny cache's motions come back from the closing as they were: what
    // closing does is `motion::articulate`'s tests').
    let joints = tapmo::motion::articulate::JointOptions::default();
    let both = TrainData::load_with(&cache, &WordHash, 48, Some(&joints), |_| {}).unwrap();
    assert_eq!(both.train.len(), 2 * data.train.len());
    assert_eq!(both.validation.len(), 2 * data.validation.len());
    for (i, e) in data.train.iter().enumerate() {
        let (open, closed) = (&both.train[2 * i], &both.train[2 * i + 1]);
        assert_eq!(open.x, e.x);
        assert_eq!((closed.take, &closed.captions), (e.take, &e.captions));
    }
    let out = dir.path().join("ev.bpk");
    let options = TrainOptions {
        steps: 120,
        batch: 8,
        learning_rate: 3e-3,
        checkpoint_every: 60,
        ..Default::default()
    };
    let history = train(&data, config, options, &out, None, &Device::flex(), |_| {}).unwrap();
    assert_eq!(
        history.iter().map(|h| h.step).collect::<Vec<_>>(),
        vec![60, 120]
    );
    let ev = Evaluator::load(&out, &Device::flex()).unwrap();

    // A wave motion lies nearer "wave" captions than "walk" captions, and the other way round (the
    // two-word captions: the stand-in encoder's long captions differ too little to be told apart).
    let texts: Vec<Vec<f32>> = ["someone waves", "someone walks"]
        .iter()
        .map(|t| WordHash.encode(t).unwrap().pooled)
        .collect();
    let t = ev
        .embed_texts(&texts.iter().map(Vec::as_slice).collect::<Vec<_>>())
        .unwrap();
    let (wave, walk) = (motion("wave", 44, 0.3), motion("walk", 44, 0.3));
    let m = ev.embed_motions(&[&wave, &walk]).unwrap();
    assert!(cosine(&m[0], &t[0]) > cosine(&m[0], &t[1]), "wave motion");
    assert!(cosine(&m[1], &t[1]) > cosine(&m[1], &t[0]), "walk motion");
    assert!(
        m.iter()
            .chain(&t)
            .all(|v| (v.iter().map(|x| x * x).sum::<f32>() - 1.0).abs() < 1e-4)
    );

    // The benchmark on the validation windows with an untrained denoiser: every row, finite figures.
    let model = untrained_model(&cache);
    let bench = BenchOptions {
        split: Split::Validation,
        repeats: 2,
        steps: 3,
        mmodality_texts: 2,
        mmodality_samples: 3,
        batch: 3,
        ..Default::default()
    };
    let bd = BenchData::load(&cache, &WordHash, &bench).unwrap();
    assert_eq!(bd.len(), 4);
    let mut last = (0, 0);
    let scores = run(&bd, &model, &ev, &cache, &bench, |d, t| last = (d, t)).unwrap();
    assert_eq!(last.0, last.1, "progress reaches its total");
    for m in Method::ALL {
        let s = &scores[&m];
        assert_eq!(s.len(), 2);
        assert!(
            s.iter()
                .all(|s| s.mm_dist.is_finite() && s.diversity.is_finite())
        );
    }
    // Real motions against themselves: FID 0, and the same geometry every repeat.
    assert!(scores[&Method::Real][0].fid < 1e-6);
    assert!(scores[&Method::Real][0].arap_seen.is_finite());
    assert_eq!(
        scores[&Method::Real][0].arap_seen,
        scores[&Method::Real][1].arap_seen
    );
    assert!(scores[&Method::Ours][0].mmodality.is_finite());
    let md = report(&scores, &bench, bd.len());
    for m in Method::ALL {
        assert!(md.contains(m.name()), "{md}");
    }
}
