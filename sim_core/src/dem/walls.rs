//! Infinite plane walls (LIGGGHTS `wall/gran ... primitive`).

use super::material::MaterialId;
use super::Vec3;
use serde::{Deserialize, Serialize};

/// A plane through `point` with unit `normal` pointing into the region the spheres occupy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlaneWall {
    /// A point on the plane, m.
    pub point: Vec3,
    /// Unit normal, pointing towards the spheres.
    pub normal: Vec3,
    /// Material of the wall surface.
    pub material: MaterialId,
}

impl PlaneWall {
    /// Signed distance of `x` from the plane along the normal, m.
    #[inline(always)]
    pub fn distance(&self, x: &Vec3) -> f64 {
        (x - self.point).dot(&self.normal)
    }
}
