//! The tiny synthetic dataset cache and stand-in text encoder shared by the diffusion and evaluation tests.
#![allow(clippy::unwrap_used, dead_code)] // fixture helpers; each area uses a subset

use tapmo::data::cache::{
    BodyEntry, BodyRig, BuildInfo, Cache, CacheWriter, INDEX_VERSION, Index, Item, Split,
};
use tapmo::motion::{HandleFrame, HandleMotion, HandleRig};
use tapmo::text::{TextEncoder, TextFeatures};

pub const K: usize = 3;

/// Token features from a hash of each word: no weights needed, different words differ.
pub struct WordHash;

impl TextEncoder for WordHash {
    fn dim(&self) -> usize {
        8
    }
    fn max_tokens(&self) -> usize {
        8
    }
    fn encode_batch(&self, prompts: &[&str]) -> tapmo::Result<Vec<TextFeatures>> {
        Ok(prompts
            .iter()
            .map(|p| {
                let words: Vec<&str> = p.split_whitespace().take(8).collect();
                let mut tokens = Vec::new();
                for w in &words {
                    let h = w
                        .bytes()
                        .fold(7u64, |h, b| h.wrapping_mul(31).wrapping_add(b as u64));
                    tokens.extend((0..8).map(|i| (((h >> (i * 7)) & 0x7f) as f32 / 64.0) - 1.0));
                }
                let mut pooled = vec![0.0f32; 8];
                for t in tokens.chunks(8) {
                    pooled.iter_mut().zip(t).for_each(|(p, x)| *p += x);
                }
                let norm = pooled.iter().map(|x| x * x).sum::<f32>().sqrt().max(1e-6);
                pooled.iter_mut().for_each(|p| *p /= norm);
                TextFeatures {
                    len: words.len(),
                    dim: 8,
                    pooled,
                    tokens,
                }
            })
            .collect())
    }
}

/// "wave" motions rotate handle 1 back and forth, "walk" motions move the root forward.
pub fn motion(kind: &str, frames: usize, phase: f32) -> HandleMotion {
    let mut m = HandleMotion::new(K, 20.0);
    for f in 0..frames {
        let mut fr = HandleFrame::rest(K);
        let s = (f as f32 * 0.3 + phase).sin();
        if kind == "wave" {
            fr.local_rotation[1] = glam::Mat3::from_rotation_z(0.8 * s);
        } else {
            fr.root_translation = glam::Vec3::new(0.0, 0.0, 0.02 * f as f32);
            fr.local_translation[2] = glam::Vec3::new(0.0, 0.02 * s, 0.0);
        }
        m.push_frame(&fr);
    }
    m
}

/// A bar of 21 vertices along +X whose K handles blend smoothly into each other (so they share
/// vertices, as a predicted rig's do), for the articulation checks.
pub fn bar_rig() -> (Vec<glam::Vec3>, HandleRig) {
    let rest: Vec<glam::Vec3> = (0..21)
        .map(|i| glam::Vec3::new(i as f32 * 0.05, 0.0, 0.0))
        .collect();
    let mut weights = Vec::new();
    for p in &rest {
        let row: Vec<f32> = (0..K)
            .map(|h| (-((p.x - 0.5 * h as f32) / 0.25).powi(2)).exp())
            .collect();
        let s: f32 = row.iter().sum();
        weights.extend(row.iter().map(|w| w / s));
    }
    let handles = HandleRig::centroids(&rest, &weights, K);
    let rig = HandleRig::skinned((0..K).map(|h| format!("h{h}")).collect(), handles, weights);
    (rest, rig)
}

/// A body of a test cache: `source` "template" marks a template body.
pub struct TestBody {
    pub id: &'static str,
    pub source: &'static str,
    pub rig: BodyRig,
    pub shape_feature: Vec<f32>,
}

/// A window of a test cache.
pub struct TestWindow {
    pub body: &'static str,
    pub motion: HandleMotion,
    pub split: Split,
    pub captions: Vec<String>,
}

/// A cache at `dir` holding `bodies` and `windows` (ids `t0`, `t1`, …; statistics from the windows).
pub fn write_cache(
    dir: &std::path::Path,
    bodies: Vec<TestBody>,
    windows: Vec<TestWindow>,
) -> Cache {
    let mut w = CacheWriter::new(dir).unwrap();
    let entries = bodies
        .into_iter()
        .map(|b| BodyEntry {
            id: b.id.into(),
            source: b.source.into(),
            kind: "person".into(),
            vertices: b.rig.rest.len(),
            height_m: 1.0,
            shape_feature: b.shape_feature,
            file: w.write_body(b.id, &b.rig).unwrap(),
        })
        .collect();
    let items = windows
        .into_iter()
        .enumerate()
        .map(|(i, win)| Item {
            id: format!("t{i}"),
            take: format!("t{i}"),
            source: "test".into(),
            body: win.body.into(),
            split: win.split,
            captions: win.captions,
            start: 0,
            frames: win.motion.frame_count(),
            offset: w.push_motion(&win.motion),
            fit_error_pct: 0.0,
        })
        .collect();
    w.finish(Index {
        version: INDEX_VERSION,
        fps: 20.0,
        handle_count: K,
        stride: HandleMotion::stride(K),
        bodies: entries,
        items,
        mean: Vec::new(),
        std: Vec::new(),
        build: BuildInfo::default(),
    })
    .unwrap();
    Cache::open(dir).unwrap()
}

pub fn tiny_cache(dir: &std::path::Path) -> Cache {
    let rig = HandleRig::skinned(
        (0..K).map(|h| format!("h{h}")).collect(),
        vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
        vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
    );
    let body = BodyRig {
        rest: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
        triangles: vec![[0, 1, 2]],
        rig,
    };
    let bodies = vec![
        TestBody {
            id: "b",
            source: "test",
            rig: body.clone(),
            shape_feature: vec![0.5; 4],
        },
        // The evaluation benchmark's copy baseline generates on the slim template body.
        TestBody {
            id: "template-slim",
            source: "template",
            rig: body,
            shape_feature: vec![0.25; 4],
        },
    ];
    let windows = (0..24)
        .map(|i| {
            let kind = if i % 2 == 0 { "wave" } else { "walk" };
            TestWindow {
                body: "b",
                motion: motion(kind, 40 + 4 * (i % 3), i as f32),
                split: if i < 20 {
                    Split::Train
                } else {
                    Split::Validation
                },
                captions: vec![
                    format!("a person does a {kind}"),
                    format!("someone {kind}s"),
                ],
            }
        })
        .collect();
    write_cache(dir, bodies, windows)
}

/// A denoiser small enough to train in a test.
pub fn tiny_config() -> tapmo::diffusion::DenoiserConfig {
    tapmo::diffusion::DenoiserConfig::new()
        .with_handles(K)
        .with_d_model(32)
        .with_layers(2)
        .with_heads(2)
        .with_d_ff(64)
        .with_patch(4)
        .with_max_frames(48)
        .with_text_dim(8)
        .with_shape_dim(4)
        .with_dropout(0.0)
}
