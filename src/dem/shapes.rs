//! The shared table of cell shapes in their body frames (centroid at the origin, principal
//! axes along x, y, z). Bodies refer to a shape by index and carry their own uniform scale, so
//! one template serves rocks of every size.

use crate::geom::{mass_properties, Polyhedron, V3};

/// One cell shape at unit scale.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Shape {
    /// The polyhedron in its body frame, m (at scale 1).
    pub poly: Polyhedron,
    /// Bounding radius about the centroid, m.
    pub radius: f64,
    /// Volume, m³.
    pub volume: f64,
    /// Volume-equivalent sphere radius, m.
    pub r_eq: f64,
    /// Principal moments per unit density, m⁵.
    pub principal_inertia: V3,
    /// The radius whose lever sets the shape's contact stiffness, when not its own `r_eq`, m:
    /// a refined cell's sub-cells keep their parent's (see [`Shape::lever_radius`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lever_r: Option<f64>,
}

impl Shape {
    /// Describe `poly`, which must already be in its principal frame with centroid at 0.
    pub fn new(poly: Polyhedron) -> Self {
        let mp = mass_properties(&poly);
        let principal_inertia = V3::new(mp.inertia[(0, 0)], mp.inertia[(1, 1)], mp.inertia[(2, 2)]);
        Shape {
            radius: poly.bounding_radius(),
            r_eq: (3.0 * mp.volume / (4.0 * std::f64::consts::PI)).cbrt(),
            volume: mp.volume,
            principal_inertia,
            poly,
            lever_r: None,
        }
    }

    /// The radius the contact lever LEVER_RATIO × r is taken from (at unit scale), m: the
    /// volume-equivalent radius, or the parent cell's for the sub-cells of a refined cell,
    /// which so keep the contact stiffness of the cell they tile (their springs in the
    /// parent's overlap then store what the parent's stored: for a wall contact exactly,
    /// Σ V_k e_k = V e for the overlaps' centroid depths).
    pub fn lever_radius(&self) -> f64 {
        self.lever_r.unwrap_or(self.r_eq)
    }
}

/// All shapes.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ShapeTable {
    /// The shapes, by index.
    pub shapes: Vec<Shape>,
}

impl ShapeTable {
    /// Add a shape and return its index.
    pub fn add(&mut self, s: Shape) -> u32 {
        self.shapes.push(s);
        (self.shapes.len() - 1) as u32
    }
}
