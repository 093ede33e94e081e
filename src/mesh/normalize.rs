//! Normalisation for the networks: centre on the bounding box, scale to height 1, keep the inverse.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::math::Aabb;

/// `p_in_normalized = (p_in_world − center) · scale`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Normalization {
    pub center: Vec3,
    pub scale: f32,
}

impl Normalization {
    /// Centres on the bounding box and scales its height (Y extent) to 1. A flat mesh (zero height) is scaled
    /// by its largest extent instead, and an empty or point-like one is left unscaled.
    pub fn from_points(points: &[Vec3]) -> Self {
        let Some(b) = Aabb::from_points(points) else {
            return Self {
                center: Vec3::ZERO,
                scale: 1.0,
            };
        };
        let size = b.size();
        let extent = if size.y > 1e-8 * size.max_element() {
            size.y
        } else {
            size.max_element()
        };
        let scale = if extent > 0.0 && extent.is_finite() {
            1.0 / extent
        } else {
            1.0
        };
        Self {
            center: b.center(),
            scale,
        }
    }

    pub fn normalized_from_world(&self, p_in_world: Vec3) -> Vec3 {
        (p_in_world - self.center) * self.scale
    }

    pub fn world_from_normalized(&self, p_in_normalized: Vec3) -> Vec3 {
        p_in_normalized / self.scale + self.center
    }

    pub fn apply(&self, points: &[Vec3]) -> Vec<Vec3> {
        points
            .iter()
            .map(|p| self.normalized_from_world(*p))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_unit_height() {
        let pts = [Vec3::new(1.0, 2.0, 3.0), Vec3::new(3.0, 6.0, 4.0)];
        let n = Normalization::from_points(&pts);
        let q = n.apply(&pts);
        assert!((q[1].y - q[0].y - 1.0).abs() < 1e-6);
        assert!((q[0] + q[1]).length() < 1e-6);
        for (p, q) in pts.iter().zip(&q) {
            assert!((n.world_from_normalized(*q) - *p).length() < 1e-5);
        }
    }
}
