//! Convex polyhedra as vertex lists plus outward-oriented face loops, and exact clipping by a
//! half-space. Clipping is the one geometric kernel behind Voronoi tessellation (a cell is the
//! hull clipped by bisector planes) and behind contact (the overlap of two cells is one cell
//! clipped by the other's face planes).

use super::clip::{cut_into, CutKind, CutScratch, FlatPoly, CAP};
use super::V3;
use std::cell::RefCell;

thread_local! {
    /// The buffers of [`Polyhedron::cut`], reused from one cut to the next on each thread.
    static CUT_BUFFERS: RefCell<(FlatPoly, CutScratch)> = RefCell::default();
}

/// Tag for faces that come from no particular plane (boxes, raw hulls).
pub const TAG_NONE: i64 = -1;

/// A face: vertex indices counter-clockwise seen from outside, its outward unit normal and the
/// plane offset (n·x = offset, metres). `tag` records which plane made the face.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Face {
    /// Vertex indices into [`Polyhedron::vertices`], counter-clockwise about `normal`.
    pub verts: Vec<usize>,
    /// Outward unit normal.
    pub normal: V3,
    /// Plane offset, metres: points on the face satisfy normal·x = offset.
    pub offset: f64,
    /// Which plane made this face (a Voronoi neighbour, a hull, a contact partner).
    pub tag: i64,
}

/// A half-space {x : normal·x ≤ offset} with a tag that is copied onto the face it creates.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Plane {
    /// Outward unit normal of the kept half-space.
    pub normal: V3,
    /// Offset, metres.
    pub offset: f64,
    /// Tag given to the cap face this plane cuts.
    pub tag: i64,
}

impl Plane {
    /// Signed distance of `p` from the plane, metres (positive outside the kept half-space).
    pub fn distance(&self, p: &V3) -> f64 {
        self.normal.dot(p) - self.offset
    }
}

/// A convex polyhedron (metres).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Polyhedron {
    /// Vertex positions, metres.
    pub vertices: Vec<V3>,
    /// Faces with outward normals.
    pub faces: Vec<Face>,
}

impl Polyhedron {
    /// The axis-aligned box [lo, hi], every face tagged `tag`.
    pub fn cuboid(lo: V3, hi: V3, tag: i64) -> Self {
        let v = |x: bool, y: bool, z: bool| {
            V3::new(
                if x { hi.x } else { lo.x },
                if y { hi.y } else { lo.y },
                if z { hi.z } else { lo.z },
            )
        };
        let vertices = vec![
            v(false, false, false),
            v(true, false, false),
            v(true, true, false),
            v(false, true, false),
            v(false, false, true),
            v(true, false, true),
            v(true, true, true),
            v(false, true, true),
        ];
        let f = |verts: [usize; 4], n: V3, off: f64| Face {
            verts: verts.to_vec(),
            normal: n,
            offset: off,
            tag,
        };
        let faces = vec![
            f([0, 3, 2, 1], -V3::z(), -lo.z),
            f([4, 5, 6, 7], V3::z(), hi.z),
            f([0, 1, 5, 4], -V3::y(), -lo.y),
            f([2, 3, 7, 6], V3::y(), hi.y),
            f([0, 4, 7, 3], -V3::x(), -lo.x),
            f([1, 2, 6, 5], V3::x(), hi.x),
        ];
        Polyhedron { vertices, faces }
    }

    /// The intersection of half-spaces inside the box [lo, hi]; `None` if it is empty.
    pub fn from_planes(planes: &[Plane], lo: V3, hi: V3) -> Option<Self> {
        Polyhedron::cuboid(lo, hi, TAG_NONE).clip_all(planes)
    }

    /// Radius of the smallest origin-centred sphere holding every vertex, metres.
    pub fn bounding_radius(&self) -> f64 {
        self.vertices.iter().map(|v| v.norm()).fold(0.0, f64::max)
    }

    /// A length scale of the polyhedron (largest vertex coordinate spread), metres.
    pub fn scale(&self) -> f64 {
        super::clip::spread(&self.vertices)
    }

    /// Mean of the vertices (not the centroid), metres.
    pub fn vertex_mean(&self) -> V3 {
        super::mass::vertex_mean(&self.vertices)
    }

    /// Area vector of face `f` (area × outward normal, m²), from a triangle fan.
    pub fn face_area_vector(&self, f: &Face) -> V3 {
        super::clip::fan_area_vector(&self.vertices, &f.verts)
    }

    /// Area of face `f`, m².
    pub fn face_area(&self, f: &Face) -> f64 {
        self.face_area_vector(f).norm()
    }

    /// Sum of the area vectors of the faces tagged `tag`, m².
    pub fn area_vector_of_tag(&self, tag: i64) -> V3 {
        self.faces
            .iter()
            .filter(|f| f.tag == tag)
            .map(|f| self.face_area_vector(f))
            .sum()
    }

    /// Total surface area, m².
    pub fn surface_area(&self) -> f64 {
        self.faces.iter().map(|f| self.face_area(f)).sum()
    }

    /// Keep the part with plane.distance(x) ≤ 0. Returns `None` when nothing of positive
    /// volume is left. Vertices within a relative 1e-12 of the plane count as on it.
    pub fn clip(&self, plane: &Plane) -> Option<Polyhedron> {
        match self.cut(plane) {
            Cut::Unchanged => Some(self.clone()),
            Cut::Empty => None,
            Cut::Clipped(p) => Some(p),
        }
    }

    /// Like [`Polyhedron::clip`], but says "unchanged" instead of copying. The kernel is
    /// [`super::clip::cut_into`]; its result is copied out into faces of their own.
    pub fn cut(&self, plane: &Plane) -> Cut {
        CUT_BUFFERS.with(|cell| {
            let (out, scratch) = &mut *cell.borrow_mut();
            let faces = self.faces.iter().map(|f| (&f.verts[..], f.tag));
            match cut_into(&self.vertices, faces, plane, out, scratch) {
                CutKind::Unchanged => Cut::Unchanged,
                CutKind::Empty => Cut::Empty,
                CutKind::Clipped => Cut::Clipped(Polyhedron {
                    vertices: out.vertices.clone(),
                    faces: out
                        .faces
                        .iter()
                        .map(|f| {
                            let (normal, offset) = match f.source {
                                CAP => (plane.normal, plane.offset),
                                k => (self.faces[k].normal, self.faces[k].offset),
                            };
                            Face {
                                verts: out.face_loop(f).to_vec(),
                                normal,
                                offset,
                                tag: f.tag,
                            }
                        })
                        .collect(),
                }),
            }
        })
    }

    /// Clip by several half-spaces in turn; `None` as soon as nothing is left. Planes that
    /// leave the polyhedron whole cost one pass over the vertices and no copy.
    pub fn clip_all(&self, planes: &[Plane]) -> Option<Polyhedron> {
        let mut cur: Option<Polyhedron> = None;
        for pl in planes {
            let next = match cur.as_ref().unwrap_or(self).cut(pl) {
                Cut::Unchanged => continue,
                Cut::Empty => return None,
                Cut::Clipped(p) => p,
            };
            cur = Some(next);
        }
        Some(cur.unwrap_or_else(|| self.clone()))
    }

    /// Merge vertices closer than `tol` (metres), drop repeated loop entries, faces with fewer
    /// than three vertices and unused vertices. Used once after tessellation so that bond nodes
    /// are not doubled by rounding-level slivers.
    pub fn weld(&mut self, tol: f64) {
        let n = self.vertices.len();
        let mut rep: Vec<usize> = (0..n).collect();
        for i in 0..n {
            if rep[i] != i {
                continue;
            }
            let vi = self.vertices[i];
            for (j, r) in rep.iter_mut().enumerate().skip(i + 1) {
                if *r == j && (vi - self.vertices[j]).norm() < tol {
                    *r = i;
                }
            }
        }
        for f in &mut self.faces {
            let mut l: Vec<usize> = Vec::with_capacity(f.verts.len());
            for &v in &f.verts {
                let r = rep[v];
                if l.last() != Some(&r) {
                    l.push(r);
                }
            }
            while l.len() > 1 && l.first() == l.last() {
                l.pop();
            }
            f.verts = l;
        }
        self.faces.retain(|f| f.verts.len() >= 3);
        let mut used = vec![usize::MAX; n];
        let mut verts = Vec::new();
        for f in &mut self.faces {
            for v in &mut f.verts {
                if used[*v] == usize::MAX {
                    used[*v] = verts.len();
                    verts.push(self.vertices[*v]);
                }
                *v = used[*v];
            }
        }
        self.vertices = verts;
    }

    /// A copy moved by `t` (metres).
    pub fn translated(&self, t: &V3) -> Polyhedron {
        let mut p = self.clone();
        for v in &mut p.vertices {
            *v += t;
        }
        for f in &mut p.faces {
            f.offset += f.normal.dot(t);
        }
        p
    }

    /// A copy rotated by `r` then moved by `t`.
    pub fn transformed(&self, r: &super::M3, t: &V3) -> Polyhedron {
        let mut p = self.clone();
        for v in &mut p.vertices {
            *v = r * *v + t;
        }
        for f in &mut p.faces {
            f.normal = r * f.normal;
            f.offset = f.normal.dot(&p.vertices[f.verts[0]]);
        }
        p
    }

    /// The face planes as half-spaces, each tagged `tag`.
    pub fn planes(&self, tag: i64) -> Vec<Plane> {
        self.faces
            .iter()
            .map(|f| Plane {
                normal: f.normal,
                offset: f.offset,
                tag,
            })
            .collect()
    }

    /// True when `p` is inside or on the polyhedron (tolerance `tol`, metres).
    pub fn contains(&self, p: &V3, tol: f64) -> bool {
        self.faces.iter().all(|f| f.normal.dot(p) - f.offset <= tol)
    }
}

/// Outcome of cutting a polyhedron by a half-space.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
pub enum Cut {
    /// The polyhedron lies inside the half-space.
    Unchanged,
    /// Nothing of positive volume is inside.
    Empty,
    /// The part inside.
    Clipped(Polyhedron),
}

/// A unit vector perpendicular to `n`.
pub fn any_perpendicular(n: &V3) -> V3 {
    let a = if n.x.abs() < 0.6 { V3::x() } else { V3::y() };
    let u = a - n * n.dot(&a);
    u / u.norm()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::mass_properties;

    #[test]
    fn clipping_a_unit_cube_in_half_gives_half_the_volume() {
        let c = Polyhedron::cuboid(V3::zeros(), V3::repeat(1.0), 0);
        let n = V3::new(1.0, 1.0, 0.0).normalize();
        let half = c
            .clip(&Plane {
                normal: n,
                offset: n.dot(&V3::repeat(0.5)),
                tag: 9,
            })
            .unwrap();
        let mp = mass_properties(&half);
        assert!((mp.volume - 0.5).abs() < 1e-14);
        // The cap is the 1 × √2 rectangle through the cube's diagonal.
        let cap = half.area_vector_of_tag(9);
        assert!((cap.norm() - 2f64.sqrt()).abs() < 1e-13);
        assert!((cap.normalize() - n).norm() < 1e-12);
        // A closed surface's area vectors sum to zero.
        let total: V3 = half.faces.iter().map(|f| half.face_area_vector(f)).sum();
        assert!(total.norm() < 1e-13);
    }

    #[test]
    fn clip_outside_is_empty_and_inside_is_unchanged() {
        let c = Polyhedron::cuboid(V3::zeros(), V3::repeat(1.0), 0);
        let far = Plane {
            normal: V3::x(),
            offset: -0.1,
            tag: 1,
        };
        assert!(c.clip(&far).is_none());
        let none = Plane {
            normal: V3::x(),
            offset: 2.0,
            tag: 1,
        };
        assert_eq!(c.clip(&none).unwrap().faces.len(), 6);
    }
}
