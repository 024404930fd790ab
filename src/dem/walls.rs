//! Analytic walls. A half-space wall is a plane through `point` with `normal` pointing into the
//! domain; bodies on the other side overlap it. Walls move with a prescribed velocity.

use crate::geom::V3;

/// Wall geometry.
#[derive(Clone, Debug, PartialEq)]
pub enum WallShape {
    /// The half-space {x : normal·(x − point) < 0} is solid.
    HalfSpace {
        /// A point on the plane, m.
        point: V3,
        /// Unit normal into the domain.
        normal: V3,
    },
}

/// A rigid analytic wall.
#[derive(Clone, Debug)]
pub struct Wall {
    /// Name used in outputs.
    pub name: String,
    /// Geometry.
    pub shape: WallShape,
    /// Prescribed velocity, m/s.
    pub velocity: V3,
    /// Force the bodies exerted on the wall at the last evaluation, N.
    pub force: V3,
}

impl Wall {
    /// A fixed plane wall.
    pub fn plane(name: &str, point: V3, normal: V3) -> Self {
        Wall {
            name: name.to_string(),
            shape: WallShape::HalfSpace {
                point,
                normal: normal.normalize(),
            },
            velocity: V3::zeros(),
            force: V3::zeros(),
        }
    }

    /// Move the wall by its velocity over `dt` seconds.
    pub fn advance(&mut self, dt: f64) {
        match &mut self.shape {
            WallShape::HalfSpace { point, .. } => *point += self.velocity * dt,
        }
    }

    /// Signed distance of `x` from the wall surface (positive in the domain), m.
    pub fn distance(&self, x: &V3) -> f64 {
        match &self.shape {
            WallShape::HalfSpace { point, normal } => normal.dot(&(x - point)),
        }
    }
}
