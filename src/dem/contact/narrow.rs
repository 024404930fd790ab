//! Narrow phase: the overlap of two convex cells (one clipped by the other's face planes) or
//! of a cell and a half-space wall, reduced to a contact geometry.
//!
//! Normal: the area vector of the overlap's faces that lie on cell a's boundary, S_a, points
//! from a into b (the overlap is closed, so S_a = −S_b); the contact area is |S_a|. This is the
//! area vector of the curve where the two surfaces cross. Approximation: when side faces of
//! both cells also cut the overlap (edge-on or offset contacts), the normal tilts towards them
//! by roughly the ratio of those side areas to the main face. For a wall
//! the normal is the wall's and the area that of the cut. The force acts at the overlap
//! centroid; for a wall this makes the volumetric spring exactly conservative (a Winkler
//! foundation: pressure k_v × depth), with stored energy k_v V d_c, d_c the centroid's depth.

use crate::dem::shapes::Shape;
use crate::geom::{mass_properties, Plane, Polyhedron, M3, V3};

const TAG_A: i64 = 0;
const TAG_B: i64 = 1;

/// What the narrow phase hands the contact law.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct ContactGeometry {
    /// Unit normal from a to b (for a wall: out of the wall).
    pub normal: V3,
    /// Contact point (overlap centroid), m.
    pub point: V3,
    /// Overlap volume, m³.
    pub volume: f64,
    /// Contact area, m².
    pub area: f64,
    /// Length such that the normal spring stores k_v V × elastic_factor (J), m.
    pub elastic_factor: f64,
}

/// A cell placed in the world: vertices and face planes in world coordinates.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct WorldPoly {
    /// The polyhedron in world coordinates, faces tagged 0.
    pub poly: Polyhedron,
    /// Centroid, m.
    pub center: V3,
    /// Bounding radius, m.
    pub radius: f64,
}

impl WorldPoly {
    /// Place `shape` at `pos` with rotation `rot` and uniform `scale`.
    pub fn new(shape: &Shape, pos: &V3, rot: &M3, scale: f64) -> Self {
        let mut poly = shape.poly.clone();
        for v in &mut poly.vertices {
            *v = rot * (*v * scale) + pos;
        }
        for f in &mut poly.faces {
            f.normal = rot * f.normal;
            f.offset = f.normal.dot(&poly.vertices[f.verts[0]]);
            f.tag = TAG_A;
        }
        WorldPoly {
            poly,
            center: *pos,
            radius: shape.radius * scale,
        }
    }
}

/// A shape placed in the world without copying it: for cheap separation tests.
#[derive(Clone, Copy)]
pub struct Placed<'a> {
    /// The shape (body frame, unit scale).
    pub shape: &'a Shape,
    /// Centroid, m.
    pub pos: V3,
    /// Rotation body → world.
    pub rot: M3,
    /// Uniform scale.
    pub scale: f64,
}

impl Placed<'_> {
    /// Bounding radius, m.
    pub fn radius(&self) -> f64 {
        self.shape.radius * self.scale
    }

    /// (min, max) of x·d over the placed vertices, for a world direction `d`.
    fn extent(&self, d: &V3) -> (f64, f64) {
        let db = self.rot.transpose() * d;
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in &self.shape.poly.vertices {
            let x = v.dot(&db);
            lo = lo.min(x);
            hi = hi.max(x);
        }
        let c = self.pos.dot(d);
        (c + self.scale * lo, c + self.scale * hi)
    }

    /// The gap between the two along unit axis `d` (m, positive when apart).
    fn gap_along(&self, other: &Placed, d: &V3) -> f64 {
        let (alo, ahi) = self.extent(d);
        let (blo, bhi) = other.extent(d);
        (blo - ahi).max(alo - bhi)
    }
}

/// A unit world axis along which `a` and `b` are apart, with the gap (m), trying `hint` first
/// (the axis that separated them last time), then the line of centres, then every face normal
/// of both. `None` means they may overlap (edge–edge separations are left to the clipper). No
/// allocation: vertices are projected in the body frames.
pub fn separating_axis(a: &Placed, b: &Placed, hint: Option<V3>) -> Option<(V3, f64)> {
    let try_axis = |d: V3| {
        let g = a.gap_along(b, &d);
        (g > 0.0).then_some((d, g))
    };
    if let Some(h) = hint.and_then(try_axis) {
        return Some(h);
    }
    let d = b.pos - a.pos;
    if d.norm() > 0.0 {
        if let Some(h) = try_axis(d / d.norm()) {
            return Some(h);
        }
    }
    for p in [a, b] {
        for f in &p.shape.poly.faces {
            if let Some(h) = try_axis(p.rot * f.normal) {
                return Some(h);
            }
        }
    }
    None
}

/// Contact geometry of two cells, or `None` when they do not overlap.
pub fn poly_poly(a: &WorldPoly, b: &WorldPoly) -> Option<ContactGeometry> {
    let d = b.center - a.center;
    if d.norm() > a.radius + b.radius {
        return None;
    }
    // Cheap separating-axis test along the line of centres before clipping.
    let max_a = a
        .poly
        .vertices
        .iter()
        .map(|v| v.dot(&d))
        .fold(f64::NEG_INFINITY, f64::max);
    let min_b = b
        .poly
        .vertices
        .iter()
        .map(|v| v.dot(&d))
        .fold(f64::INFINITY, f64::min);
    if max_a < min_b {
        return None;
    }
    let planes: Vec<Plane> = b
        .poly
        .faces
        .iter()
        .map(|f| Plane {
            normal: f.normal,
            offset: f.offset,
            tag: TAG_B,
        })
        .collect();
    let overlap = a.poly.clip_all(&planes)?;
    let mp = mass_properties(&overlap);
    if mp.volume <= 0.0 || mp.volume.is_nan() {
        return None;
    }
    let s_a = overlap.area_vector_of_tag(TAG_A);
    let area = s_a.norm();
    if area <= 0.0 || area.is_nan() {
        return None;
    }
    Some(ContactGeometry {
        normal: s_a / area,
        point: mp.centroid,
        volume: mp.volume,
        area,
        elastic_factor: 0.5 * mp.volume / area,
    })
}

/// Contact geometry of a cell against the half-space wall {x : n·(x − p) < 0}; the normal
/// points out of the wall. `None` when the cell is clear of it.
pub fn poly_halfspace(a: &WorldPoly, p: &V3, n: &V3) -> Option<ContactGeometry> {
    if n.dot(&(a.center - p)) > a.radius {
        return None;
    }
    let plane = Plane {
        normal: *n,
        offset: n.dot(p),
        tag: TAG_B,
    };
    let overlap = a.poly.clip(&plane)?;
    let mp = mass_properties(&overlap);
    if mp.volume <= 0.0 || mp.volume.is_nan() {
        return None;
    }
    let area = overlap.area_vector_of_tag(TAG_B).norm();
    Some(ContactGeometry {
        normal: *n,
        point: mp.centroid,
        volume: mp.volume,
        area,
        elastic_factor: (n.dot(p) - n.dot(&mp.centroid)).max(0.0),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(center: V3, half: f64) -> WorldPoly {
        let s = Shape::new(Polyhedron::cuboid(-V3::repeat(half), V3::repeat(half), 0));
        WorldPoly::new(&s, &center, &M3::identity(), 1.0)
    }

    #[test]
    fn overlapping_cubes_give_slab_volume_and_face_normal() {
        let a = cube(V3::zeros(), 0.5);
        // A smaller cube pressed into a's +x face: overlap slab 0.05 × 0.6 × 0.6.
        let b = cube(V3::new(0.75, 0.1, 0.0), 0.3);
        let g = poly_poly(&a, &b).unwrap();
        assert!((g.volume - 0.018).abs() < 1e-12);
        assert!((g.normal - V3::x()).norm() < 1e-12);
        assert!((g.area - 0.36).abs() < 1e-12);
        assert!((g.point - V3::new(0.475, 0.1, 0.0)).norm() < 1e-12);
        assert!(poly_poly(&a, &cube(V3::new(1.01, 0.0, 0.0), 0.5)).is_none());
    }

    #[test]
    fn separating_axis_is_found_for_apart_cubes_and_not_for_touching() {
        let s = Shape::new(Polyhedron::cuboid(-V3::repeat(0.5), V3::repeat(0.5), 0));
        let r = nalgebra::Rotation3::from_euler_angles(0.0, 0.0, 0.7).into_inner();
        let a = Placed {
            shape: &s,
            pos: V3::zeros(),
            rot: M3::identity(),
            scale: 1.0,
        };
        let far = Placed {
            shape: &s,
            pos: V3::new(1.3, 0.4, 0.0),
            rot: r,
            scale: 1.0,
        };
        let (axis, gap) = separating_axis(&a, &far, None).unwrap();
        assert!(gap > 0.0);
        assert!(poly_poly(
            &WorldPoly::new(&s, &a.pos, &a.rot, 1.0),
            &WorldPoly::new(&s, &far.pos, &r, 1.0)
        )
        .is_none());
        // The found axis works again as a hint.
        assert_eq!(separating_axis(&a, &far, Some(axis)), Some((axis, gap)));
        // Along x, the gap to a unit cube 1.3 away turned by 0.7 rad about z is known.
        let (_, gx) = separating_axis(&a, &far, Some(V3::x())).unwrap();
        let half = 0.5 * (0.7f64.cos() + 0.7f64.sin());
        assert!((gx - (1.3 - 0.5 - half)).abs() < 1e-12);
        let near = Placed {
            shape: &s,
            pos: V3::new(0.9, 0.0, 0.0),
            rot: M3::identity(),
            scale: 1.0,
        };
        assert!(separating_axis(&a, &near, None).is_none());
    }

    #[test]
    fn cube_in_floor_gives_depth_and_winkler_energy() {
        let a = cube(V3::new(0.0, 0.0, 0.4), 0.5);
        let g = poly_halfspace(&a, &V3::zeros(), &V3::z()).unwrap();
        assert!((g.volume - 0.1).abs() < 1e-12);
        assert!((g.area - 1.0).abs() < 1e-12);
        // Winkler energy ∫ k_v h dV = k_v · V · depth(centroid) = k_v · 0.1 · 0.05.
        assert!((g.elastic_factor - 0.05).abs() < 1e-12);
    }
}
