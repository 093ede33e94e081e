//! The solids a procedural character is made of: round cones and rounded boxes, each moved by one joint and
//! belonging to one closed piece (component) of the mesh, and their signed distance.

use glam::{Mat3, Vec3};

#[derive(Clone, Copy, Debug)]
pub enum Solid {
    /// A cone from `a` (radius `ra`) to `b` (radius `rb`) with round ends; `depth` < 1 flattens it along
    /// `flat` (a unit vector), > 1 widens it.
    Cone {
        a: Vec3,
        b: Vec3,
        ra: f32,
        rb: f32,
        depth: f32,
        flat: Vec3,
    },
    /// A box of half extents `half` in the frame `axes` (columns), centred at `centre`, edges rounded by
    /// `round`.
    Box {
        centre: Vec3,
        axes: Mat3,
        half: Vec3,
        round: f32,
    },
}

/// One solid of a character.
#[derive(Clone, Copy, Debug)]
pub struct Shape {
    pub joint: usize,
    /// Shapes of one component are joined into one closed surface (smoothly for the body).
    pub component: usize,
    pub solid: Solid,
}

impl Solid {
    pub fn cone(a: Vec3, b: Vec3, ra: f32, rb: f32) -> Self {
        Solid::Cone {
            a,
            b,
            ra,
            rb,
            depth: 1.0,
            flat: Vec3::Z,
        }
    }

    /// The same cone squashed (`depth` < 1) along `flat`.
    pub fn flattened(self, depth: f32, flat: Vec3) -> Self {
        match self {
            Solid::Cone { a, b, ra, rb, .. } => Solid::Cone {
                a,
                b,
                ra,
                rb,
                depth,
                flat: flat.normalize_or(Vec3::Z),
            },
            s => s,
        }
    }

    pub fn distance(&self, q: Vec3) -> f32 {
        match *self {
            Solid::Cone {
                a,
                b,
                ra,
                rb,
                depth,
                flat,
            } => {
                // Scale space along `flat` so the cone becomes elliptic in that direction.
                let squash = |p: Vec3| p + flat * (p.dot(flat) * (1.0 / depth - 1.0));
                let (q, a, b) = (squash(q), squash(a), squash(b));
                let ab = b - a;
                let t = ((q - a).dot(ab) / ab.length_squared().max(1e-12)).clamp(0.0, 1.0);
                let d = (q - (a + ab * t)).length() - (ra + (rb - ra) * t);
                // The squash stretches distances; bring them back to about world units.
                d * depth.min(1.0)
            }
            Solid::Box {
                centre,
                axes,
                half,
                round,
            } => {
                let p = axes.transpose() * (q - centre);
                let d = p.abs() - (half - Vec3::splat(round)).max(Vec3::ZERO);
                d.max(Vec3::ZERO).length() + d.max_element().min(0.0) - round
            }
        }
    }

    /// Its thinnest size (smallest radius or half extent): a surface cut coarser than this loses it.
    pub fn thickness(&self) -> f32 {
        match *self {
            Solid::Cone { ra, rb, depth, .. } => ra.min(rb) * depth.min(1.0),
            Solid::Box { half, .. } => half.min_element(),
        }
    }

    /// A box around the solid (lower, upper corner).
    pub fn bounds(&self) -> (Vec3, Vec3) {
        match *self {
            Solid::Cone { a, b, ra, rb, .. } => {
                let r = Vec3::splat(ra.max(rb));
                (a.min(b) - r, a.max(b) + r)
            }
            Solid::Box {
                centre, axes, half, ..
            } => {
                let ext = axes.x_axis.abs() * half.x
                    + axes.y_axis.abs() * half.y
                    + axes.z_axis.abs() * half.z;
                (centre - ext, centre + ext)
            }
        }
    }
}

/// Polynomial smooth minimum (blend radius `k`).
pub fn smin(a: f32, b: f32, k: f32) -> f32 {
    if k <= 0.0 {
        return a.min(b);
    }
    let h = (k - (a - b).abs()).max(0.0) / k;
    a.min(b) - h * h * k * 0.25
}

/// The union of `shapes` (smooth with blend radius `blend`).
pub fn union_distance(shapes: &[&Shape], q: Vec3, blend: f32) -> f32 {
    let mut acc = f32::INFINITY;
    for s in shapes {
        let d = s.solid.distance(q);
        acc = if acc.is_infinite() {
            d
        } else {
            smin(acc, d, blend)
        };
    }
    acc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn distances_are_signed_and_about_metric() {
        let c = Solid::cone(Vec3::ZERO, Vec3::Y, 0.2, 0.1);
        assert!((c.distance(Vec3::new(0.5, 0.0, 0.0)) - 0.3).abs() < 1e-5);
        assert!(c.distance(Vec3::new(0.0, 0.5, 0.0)) < 0.0);
        let flat = c.flattened(0.5, Vec3::Z);
        // Half as deep along Z: a point 0.15 in front is outside, 0.15 to the side inside.
        assert!(flat.distance(Vec3::new(0.0, 0.0, 0.15)) > 0.0);
        assert!(flat.distance(Vec3::new(0.15, 0.0, 0.0)) < 0.0);
        let b = Solid::Box {
            centre: Vec3::ZERO,
            axes: Mat3::IDENTITY,
            half: Vec3::new(1.0, 0.5, 0.25),
            round: 0.05,
        };
        assert!((b.distance(Vec3::new(2.0, 0.0, 0.0)) - 1.0).abs() < 1e-5);
        assert!(b.distance(Vec3::ZERO) < -0.2);
        let (lo, hi) = b.bounds();
        assert_eq!(
            (lo, hi),
            (Vec3::new(-1.0, -0.5, -0.25), Vec3::new(1.0, 0.5, 0.25))
        );
    }
}
