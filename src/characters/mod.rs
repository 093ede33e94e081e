//! Procedural characters: seeded, rigged bodies with a ground-truth skeleton and skin, by the thousand —
//! humanoids of every proportion (children to giants, chibi heads, bellies, long and short legs) with
//! clothes and props as separate pieces, quadrupeds (some with long necks or wings), birds, fish, snakes
//! and tentacled creatures, many-legged crawlers; smooth or segmented (each limb its own closed piece);
//! T-, A- and relaxed rest poses; 1k–50k vertices, smooth or flat shading.
//!
//! Bones are named so `rig::semantics` gives each its canonical slot (`Hips`, `UpperArm_L`, `Tail3` …);
//! parts without one (wings of a winged quadruped, a crawler's legs, tentacles) have neutral names.

pub mod build;
pub mod shape;
pub mod species;

use crate::error::Result;
use crate::math::Rng;
use crate::mesh::Character;

pub use build::{Blueprint, Tessellation};

#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Kind {
    Humanoid,
    Quadruped,
    Bird,
    Fish,
    Serpent,
    Crawler,
}

impl Kind {
    pub const ALL: [Kind; 6] = [
        Kind::Humanoid,
        Kind::Quadruped,
        Kind::Bird,
        Kind::Fish,
        Kind::Serpent,
        Kind::Crawler,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Humanoid => "humanoid",
            Kind::Quadruped => "quadruped",
            Kind::Bird => "bird",
            Kind::Fish => "fish",
            Kind::Serpent => "serpent",
            Kind::Crawler => "crawler",
        }
    }
}

/// Smooth bodies are one blended surface; segmented ones are a closed piece per bone (low-poly, mechs).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Style {
    Smooth,
    Segmented,
}

/// A humanoid's rest pose.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Pose {
    T,
    A,
    Relaxed,
}

/// What a seed made.
#[derive(Clone, Debug)]
pub struct Procedural {
    pub name: String,
    pub seed: u64,
    pub kind: Kind,
    pub style: Style,
    pub pose: Pose,
    pub flat: bool,
    pub character: Character,
}

/// Choices a caller can pin; the rest come from the seed.
#[derive(Clone, Copy, Debug, Default)]
pub struct Options {
    pub kind: Option<Kind>,
    /// Aim at this many vertices (else 1k–50k, log-uniform).
    pub vertices: Option<usize>,
}

/// The character of `seed`: the same seed gives the same character.
pub fn generate(seed: u64, options: &Options) -> Result<Procedural> {
    let mut rng = Rng(seed ^ 0x7A3D_91C5_0B6E_24F1);
    let kind = options.kind.unwrap_or(match rng.below(20) {
        0..=9 => Kind::Humanoid,
        10..=12 => Kind::Quadruped,
        13 | 14 => Kind::Bird,
        15 | 16 => Kind::Fish,
        17 | 18 => Kind::Serpent,
        _ => Kind::Crawler,
    });
    let style = if rng.chance(0.25) {
        Style::Segmented
    } else {
        Style::Smooth
    };
    let pose = match rng.below(10) {
        0..=2 => Pose::T,
        3..=6 => Pose::A,
        _ => Pose::Relaxed,
    };
    let flat = rng.chance(0.3);
    let vertices = options
        .vertices
        .unwrap_or_else(|| rng.range(1000f32.ln(), 50_000f32.ln()).exp() as usize);
    let bp = match kind {
        Kind::Humanoid => species::humanoid(&mut rng, style, pose),
        Kind::Quadruped => species::quadruped(&mut rng, style),
        Kind::Bird => species::bird(&mut rng, style),
        Kind::Fish => species::fish(&mut rng, style),
        Kind::Serpent => species::serpent(&mut rng, style),
        Kind::Crawler => species::crawler(&mut rng, style),
    };
    let character = build::build(
        &bp,
        &Tessellation {
            target_vertices: vertices,
            flat,
        },
    )?;
    Ok(Procedural {
        name: format!("{}-{seed:06}", kind.name()),
        seed,
        kind,
        style,
        pose: if kind == Kind::Humanoid {
            pose
        } else {
            Pose::A
        },
        flat,
        character,
    })
}

/// A clip of `frames` poses, each turning every joint below the root about a random axis by up to
/// `max_angle` radians from its rest pose (the rig-quality check's "random joint rotations"); seeded.
pub fn random_pose_clip(
    skeleton: &crate::rig::Skeleton,
    seed: u64,
    frames: usize,
    max_angle: f32,
) -> crate::rig::Clip {
    let mut rng = Rng(seed ^ 0xC11D_5EED);
    let frames = (0..frames)
        .map(|_| {
            skeleton
                .rest_local
                .iter()
                .enumerate()
                .map(|(j, t)| {
                    let mut t = *t;
                    if skeleton.parents[j].is_some() {
                        let axis =
                            glam::Vec3::new(rng.f32() - 0.5, rng.f32() - 0.5, rng.f32() - 0.5)
                                .normalize_or(glam::Vec3::X);
                        let q = glam::Quat::from_axis_angle(axis, rng.range(-max_angle, max_angle));
                        t.rotation = (t.rotation * q).normalize();
                    }
                    t
                })
                .collect()
        })
        .collect();
    crate::rig::Clip {
        name: "random poses".into(),
        fps: crate::rig::FPS,
        frames,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::semantics;

    #[test]
    fn every_kind_builds_a_valid_skinned_character_and_seeds_repeat() {
        for (i, kind) in Kind::ALL.into_iter().enumerate() {
            let opts = Options {
                kind: Some(kind),
                vertices: Some(1500),
            };
            let p = generate(11 + i as u64, &opts).expect("builds");
            let c = &p.character;
            let rig = c.rig.as_ref().expect("rigged");
            assert_eq!(rig.skin.vertex_count(), c.mesh.vertex_count(), "{kind:?}");
            assert!(
                (500..40_000).contains(&c.mesh.vertex_count()),
                "{kind:?}: {} vertices",
                c.mesh.vertex_count()
            );
            c.mesh
                .validate(std::path::Path::new("procedural"))
                .expect("valid mesh");
            let lowest = c
                .mesh
                .positions
                .iter()
                .map(|p| p.y)
                .fold(f32::MAX, f32::min);
            // Everything but fish stands on y = 0 (fish swim a little above it).
            let ground = if kind == Kind::Fish { 0.5 } else { 0.15 };
            assert!(
                lowest > -0.05 * c.mesh.height() && lowest < ground * c.mesh.height(),
                "{kind:?} stands on the ground: {lowest}"
            );
            let again = generate(11 + i as u64, &opts).expect("builds");
            assert_eq!(again.character.mesh.positions, c.mesh.positions);
        }
    }

    #[test]
    fn humanoids_carry_every_canonical_body_slot_and_props_are_separate_pieces() {
        let mut props = 0;
        for seed in 0..6 {
            let p = generate(
                seed,
                &Options {
                    kind: Some(Kind::Humanoid),
                    vertices: Some(1200),
                },
            )
            .expect("builds");
            let rig = p.character.rig.as_ref().expect("rigged");
            let slots: std::collections::BTreeSet<usize> = rig
                .skeleton
                .names
                .iter()
                .filter_map(|n| semantics::slot_of(n))
                .collect();
            for s in 0..17 {
                assert!(
                    slots.contains(&s),
                    "seed {seed}: slot {} missing",
                    semantics::SLOT_NAMES[s]
                );
            }
            props += p
                .character
                .mesh
                .groups
                .iter()
                .filter(|g| g.name != "body" && !g.name.starts_with("piece "))
                .count();
        }
        assert!(props > 0, "some humanoids wear or carry something");
    }
}
