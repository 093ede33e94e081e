//! Parametric bodies: each builder draws its proportions from the seed's generator and lays out bones
//! (named so `rig::semantics` finds their canonical slots) with solids on them. +Y up, facing +Z, the
//! character's left at +X, standing on y = 0.

use glam::{Mat3, Vec3};

mod animals;
mod humanoid;
mod outfit;

pub use animals::{bird, crawler, fish, quadruped, serpent};
pub use humanoid::humanoid;

use super::Style;
use super::build::Blueprint;
use super::shape::Solid;
use crate::math::Rng;

pub(super) const SKIN: [[f32; 4]; 5] = [
    [0.86, 0.70, 0.58, 1.0],
    [0.62, 0.45, 0.33, 1.0],
    [0.95, 0.80, 0.70, 1.0],
    [0.55, 0.68, 0.80, 1.0],
    [0.60, 0.78, 0.55, 1.0],
];

pub(super) fn colour(rng: &mut Rng) -> [f32; 4] {
    [
        rng.range(0.15, 0.95),
        rng.range(0.15, 0.95),
        rng.range(0.15, 0.95),
        1.0,
    ]
}

/// The body's component, or (segmented style) a new closed piece for this bone.
pub(super) struct Pieces {
    body: usize,
    segmented: bool,
    blend: f32,
    colour: [f32; 4],
}

impl Pieces {
    pub(super) fn new(bp: &mut Blueprint, style: Style, blend: f32, colour: [f32; 4]) -> Self {
        let segmented = style == Style::Segmented;
        let body = bp.component("body", colour, if segmented { 0.0 } else { blend });
        Self {
            body,
            segmented,
            blend,
            colour,
        }
    }

    /// The component a solid of `joint` goes into.
    pub(super) fn of(&self, bp: &mut Blueprint, joint: usize) -> usize {
        if !self.segmented {
            return self.body;
        }
        let name = format!("piece {}", bp.bones[joint].name);
        if let Some(c) = bp.components.iter().position(|c| c.name == name) {
            return c;
        }
        let shade = 0.8 + 0.2 * ((joint * 7 % 5) as f32 / 4.0);
        let [r, g, b, a] = self.colour;
        bp.component(name, [r * shade, g * shade, b * shade, a], self.blend * 0.3)
    }

    pub(super) fn limb(&self, bp: &mut Blueprint, joint: usize, to: glam::Vec3, ra: f32, rb: f32) {
        let c = self.of(bp, joint);
        bp.limb(joint, c, to, ra, rb);
    }

    pub(super) fn solid(&self, bp: &mut Blueprint, joint: usize, solid: Solid) {
        let c = self.of(bp, joint);
        bp.add(joint, c, solid);
    }
}

/// A chain of `n` bones from `from` to `to` (the last bone ends at `to`), radii tapering `r0 → r1`.
#[allow(clippy::too_many_arguments)]
pub(super) fn chain(
    bp: &mut Blueprint,
    pieces: &Pieces,
    name: &str,
    parent: usize,
    points: &[Vec3],
    r0: f32,
    r1: f32,
    flat: Option<(f32, Vec3)>,
) -> Vec<usize> {
    let mut out = Vec::new();
    let mut prev = parent;
    let n = points.len() - 1;
    for i in 0..n {
        let j = bp.bone(format!("{name}{}", i + 1), Some(prev), points[i]);
        let t0 = i as f32 / n as f32;
        let t1 = (i + 1) as f32 / n as f32;
        let mut s = Solid::cone(
            points[i],
            points[i + 1],
            r0 + (r1 - r0) * t0,
            r0 + (r1 - r0) * t1,
        );
        if let Some((d, axis)) = flat {
            s = s.flattened(d, axis);
        }
        pieces.solid(bp, j, s);
        out.push(j);
        prev = j;
    }
    out
}

pub(super) fn boxed(centre: Vec3, half: Vec3, round: f32) -> Solid {
    Solid::Box {
        centre,
        axes: Mat3::IDENTITY,
        half,
        round,
    }
}
