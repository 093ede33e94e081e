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
    let rig = HandleRig {
        names: (0..K).map(|h| format!("h{h}")).collect(),
        handles,
        weights,
        blend: None,
        chains: Vec::new(),
        skeleton_joints: Vec::new(),
        rest_turns: Vec::new(),
    };
    (rest, rig)
}

pub fn tiny_cache(dir: &std::path::Path) -> Cache {
    let mut w = CacheWriter::new(dir).unwrap();
    let rig = HandleRig {
        names: (0..K).map(|h| format!("h{h}")).collect(),
        handles: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
        weights: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        blend: None,
        chains: Vec::new(),
        skeleton_joints: Vec::new(),
        rest_turns: Vec::new(),
    };
    let file = w
        .write_body(
            "b",
            &BodyRig {
                rest: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
                triangles: vec![[0, 1, 2]],
                rig: rig.clone(),
            },
        )
        .unwrap();
    // The evaluation benchmark's copy baseline generates on the slim template body.
    let slim = w
        .write_body(
            "template-slim",
            &BodyRig {
                rest: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
                triangles: vec![[0, 1, 2]],
                rig: rig.clone(),
            },
        )
        .unwrap();
    let mut items = Vec::new();
    for i in 0..24 {
        let kind = if i % 2 == 0 { "wave" } else { "walk" };
        let m = motion(kind, 40 + 4 * (i % 3), i as f32);
        let offset = w.push_motion(&m);
        items.push(Item {
            id: format!("t{i}"),
            take: format!("t{i}"),
            source: "test".into(),
            body: "b".into(),
            split: if i < 20 {
                Split::Train
            } else {
                Split::Validation
            },
            captions: vec![
                format!("a person does a {kind}"),
                format!("someone {kind}s"),
            ],
            start: 0,
            frames: m.frame_count(),
            offset,
            fit_error_pct: 0.0,
        });
    }
    w.finish(Index {
        version: INDEX_VERSION,
        fps: 20.0,
        handle_count: K,
        stride: HandleMotion::stride(K),
        bodies: vec![
            BodyEntry {
                id: "b".into(),
                source: "test".into(),
                kind: "person".into(),
                vertices: 3,
                height_m: 1.0,
                shape_feature: vec![0.5; 4],
                file,
            },
            BodyEntry {
                id: "template-slim".into(),
                source: "template".into(),
                kind: "person".into(),
                vertices: 3,
                height_m: 1.0,
                shape_feature: vec![0.25; 4],
                file: slim,
            },
        ],
        items,
        mean: Vec::new(),
        std: Vec::new(),
        build: BuildInfo::default(),
    })
    .unwrap();
    Cache::open(dir).unwrap()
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
