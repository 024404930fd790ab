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
use crate::geom::clip::{clip_all_into, cut_into, fan_area_vector, CutKind, CutScratch, FlatPoly};
use crate::geom::{Face, Plane, Polyhedron, M3, V3};
use std::cell::RefCell;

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
    /// One cell is (nearly) inside the other: the geometry is [`nested_geometry`]'s.
    pub nested: bool,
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
            *v = place(v, pos, rot, scale);
        }
        for f in &mut poly.faces {
            (f.normal, f.offset) = place_plane(f, rot, &poly.vertices);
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

    /// The gap between the two along unit axis `d` (m), when it is positive: `None` when they
    /// overlap along `d`. Other's vertices are scanned only until they are seen to reach past
    /// both ends of self's extent; a gap found is the full scan's, to the bit (x ↦ c + s·x is
    /// monotone in floating point for s > 0, so a partial extent bounds the full one).
    fn gap_along(&self, other: &Placed, d: &V3) -> Option<f64> {
        let (alo, ahi) = self.extent(d);
        let db = other.rot.transpose() * d;
        let c = other.pos.dot(d);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (k, v) in other.shape.poly.vertices.iter().enumerate() {
            let x = v.dot(&db);
            lo = lo.min(x);
            hi = hi.max(x);
            if k % 4 == 3 && c + other.scale * lo <= ahi && c + other.scale * hi >= alo {
                return None;
            }
        }
        let (blo, bhi) = (c + other.scale * lo, c + other.scale * hi);
        let g = (blo - ahi).max(alo - bhi);
        (g > 0.0).then_some(g)
    }

    /// Whether the ball of radius `margin` (m) about world point `p` lies inside the cell by
    /// every face plane (each through its face's first vertex).
    fn contains_ball(&self, p: &V3, margin: f64) -> bool {
        let q = self.rot.transpose() * (p - self.pos);
        let vertices = &self.shape.poly.vertices;
        self.shape
            .poly
            .faces
            .iter()
            .all(|f| f.normal.dot(&q) - self.scale * f.normal.dot(&vertices[f.verts[0]]) <= -margin)
    }
}

/// Relative margin of the narrow phase's shortcuts ([`overlap_witnessed`], [`may_cut`]): a
/// length of this times the cells' bounding radii, a thousand times the hull's and the
/// clipper's own tolerances (1e-9 and 1e-12 of a size) and far above rounding.
const SHORTCUT_MARGIN: f64 = 1e-6;

/// The length (m) by which a shortcut's test must clear: [`SHORTCUT_MARGIN`] of the bounding
/// radii `radii` (m), plus 1e-12 of `reach` (m), the distance of the points tested from the
/// origin, for the rounding of positions far from it.
fn shortcut_margin(radii: f64, reach: f64) -> f64 {
    SHORTCUT_MARGIN * radii + 1e-12 * reach
}

/// Whether world point `p` (m) proves that `a` and `b` overlap: a small ball about it lies
/// inside both, so no axis separates them and [`separating_axis`] would answer `None`. The
/// last step's overlap centroid is such a point for most pairs in contact, and testing it
/// costs one plane per face instead of a projection of both cells per axis. A point that
/// proves nothing (stale, or near a surface) only sends the pair to the full test.
pub fn overlap_witnessed(a: &Placed, b: &Placed, p: &V3) -> bool {
    let margin = shortcut_margin(a.radius() + b.radius(), a.pos.norm() + b.pos.norm());
    a.contains_ball(p, margin) && b.contains_ball(p, margin)
}

/// Whether the plane {x : normal·x = offset} may cut a cell held in the ball of radius `r`
/// (m) about `c`. A ball inside the plane by the margin leaves the cell, and every part of it
/// the clipper makes, strictly inside, so the cut would leave it unchanged and is skipped: the
/// overlap is the same to the bit for a fraction of the distance passes.
fn may_cut(normal: &V3, offset: f64, c: &V3, r: f64) -> bool {
    normal.dot(c) - offset + r + shortcut_margin(r, c.norm()) >= 0.0
}

/// A unit world axis along which `a` and `b` are apart, with the gap (m), trying `hint` first
/// (the axis that separated them last time), then the line of centres, then every face normal
/// of both. `None` means they may overlap (edge–edge separations are left to the clipper). No
/// allocation: vertices are projected in the body frames.
pub fn separating_axis(a: &Placed, b: &Placed, hint: Option<V3>) -> Option<(V3, f64)> {
    let try_axis = |d: V3| a.gap_along(b, &d).map(|g| (d, g));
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

/// The buffers of the placed narrow phase, reused from one pair to the next on each thread.
#[derive(Default)]
struct NarrowBuffers {
    a: FlatPoly,
    b_vertices: Vec<V3>,
    planes: Vec<Plane>,
    clipped: [FlatPoly; 2],
    scratch: CutScratch,
}

thread_local! {
    static NARROW: RefCell<NarrowBuffers> = RefCell::default();
}

/// World position of body-frame vertex `v` of a cell placed at `pos`, turned by `rot` and
/// scaled by `scale`: rot · (v · scale) + pos.
fn place(v: &V3, pos: &V3, rot: &M3, scale: f64) -> V3 {
    rot * (*v * scale) + pos
}

/// World normal and offset (m) of body-frame face `f` of a cell turned by `rot`, whose world
/// vertices are `world`.
fn place_plane(f: &Face, rot: &M3, world: &[V3]) -> (V3, f64) {
    let normal = rot * f.normal;
    (normal, normal.dot(&world[f.verts[0]]))
}

/// Contact geometry of two cells, or `None` when they do not overlap.
pub fn poly_poly(a: &WorldPoly, b: &WorldPoly) -> Option<ContactGeometry> {
    if (b.center - a.center).norm() > a.radius + b.radius {
        return None;
    }
    let mut planes: Vec<Plane> = b.poly.planes(TAG_B);
    planes.retain(|p| may_cut(&p.normal, p.offset, &a.center, a.radius));
    let mut clipped = <[FlatPoly; 2]>::default();
    overlap_geometry(
        &FlatPoly::from(&a.poly),
        &b.poly.vertices,
        &planes,
        || b.poly.planes(TAG_B),
        &(b.center - a.center),
        &mut clipped,
        &mut CutScratch::default(),
    )
}

/// [`poly_poly`] of two placed cells, without placing copies of them: a's vertices and b's
/// face planes go into buffers kept on the thread, so a pair allocates nothing once the
/// buffers have grown. The same numbers as [`poly_poly`] of their [`WorldPoly`]s, to the bit.
pub fn poly_poly_placed(a: &Placed, b: &Placed) -> Option<ContactGeometry> {
    let d = b.pos - a.pos;
    if d.norm() > a.radius() + b.radius() {
        return None;
    }
    NARROW.with(|cell| {
        let buf = &mut *cell.borrow_mut();
        place_flat(a, &mut buf.a);
        buf.b_vertices.clear();
        buf.b_vertices.extend(
            b.shape
                .poly
                .vertices
                .iter()
                .map(|v| place(v, &b.pos, &b.rot, b.scale)),
        );
        buf.planes.clear();
        for f in &b.shape.poly.faces {
            let (normal, offset) = place_plane(f, &b.rot, &buf.b_vertices);
            if may_cut(&normal, offset, &a.pos, a.radius()) {
                buf.planes.push(Plane {
                    normal,
                    offset,
                    tag: TAG_B,
                });
            }
        }
        let b_vertices = &buf.b_vertices;
        let all_b_planes = || {
            b.shape
                .poly
                .faces
                .iter()
                .map(|f| {
                    let (normal, offset) = place_plane(f, &b.rot, b_vertices);
                    Plane {
                        normal,
                        offset,
                        tag: TAG_B,
                    }
                })
                .collect()
        };
        overlap_geometry(
            &buf.a,
            b_vertices,
            &buf.planes,
            all_b_planes,
            &d,
            &mut buf.clipped,
            &mut buf.scratch,
        )
    })
}

/// The cell `p` placed in the world as a [`FlatPoly`] in `out`, every face tagged a's.
fn place_flat(p: &Placed, out: &mut FlatPoly) {
    out.clear();
    out.vertices.extend(
        p.shape
            .poly
            .vertices
            .iter()
            .map(|v| place(v, &p.pos, &p.rot, p.scale)),
    );
    for (k, f) in p.shape.poly.faces.iter().enumerate() {
        out.push_face(&f.verts, TAG_A, k);
    }
}

/// The overlap of `a` (faces tagged a's) with the cell whose world vertices are `b_vertices`
/// and face planes `b_planes` (tagged b's: those that may cut a; `all_b_planes` gives every
/// one), `d` the line from a's centre to b's.
fn overlap_geometry(
    a: &FlatPoly,
    b_vertices: &[V3],
    b_planes: &[Plane],
    all_b_planes: impl FnOnce() -> Vec<Plane>,
    d: &V3,
    clipped: &mut [FlatPoly; 2],
    scratch: &mut CutScratch,
) -> Option<ContactGeometry> {
    // Cheap separating-axis test along the line of centres before clipping.
    let max_a = a
        .vertices
        .iter()
        .map(|v| v.dot(d))
        .fold(f64::NEG_INFINITY, f64::max);
    let min_b = b_vertices
        .iter()
        .map(|v| v.dot(d))
        .fold(f64::INFINITY, f64::min);
    if max_a < min_b {
        return None;
    }
    let mut at = None;
    if !clip_all_into(a, b_planes, clipped, &mut at, scratch) {
        return None;
    }
    let overlap = at.map_or(a, |k| &clipped[k]);
    let mp = overlap.mass_properties();
    if mp.volume <= 0.0 || mp.volume.is_nan() {
        return None;
    }
    let (s_a, on_a, on_b) = overlap.tag_areas(TAG_A);
    let area = s_a.norm();
    if area.is_nan() {
        return None;
    }
    let surface = on_a.max(on_b);
    if area < NESTED_RATIO * surface {
        let planes = if on_a >= on_b {
            Nest::AInB(all_b_planes())
        } else {
            Nest::BInA(planes_of(a))
        };
        return nested_geometry(&mp, &s_a, surface, &planes);
    }
    if area <= 0.0 {
        return None;
    }
    Some(ContactGeometry {
        normal: s_a / area,
        point: mp.centroid,
        volume: mp.volume,
        area,
        elastic_factor: 0.5 * mp.volume / area,
        nested: false,
    })
}

/// Below this ratio of the overlap's crossing area |S_a| to the larger of the two cells'
/// surfaces inside it, one cell is taken to be (nearly) inside the other
/// ([`nested_geometry`]). A face, edge or vertex of one convex cell pressed into another
/// makes a ratio of about 0.5 or more (a cube's corner: 0.58, a 60° edge: 0.5); it falls
/// below 0.3 only once much of a cell is inside the other. There the crossing area closes
/// while the volume does not, and the Winkler depth 0.5 V/A overtakes the depth of the
/// overlap's centroid below the outer face (a turned 0.2 cube sunk into a face crosses over
/// at a ratio of 0.30 to 0.33, `a_turned_cube_sinking_...` in the tests), then grows without
/// bound.
pub const NESTED_RATIO: f64 = 0.3;

/// Which cell of a nested pair is inside, with the face planes of the one around it.
enum Nest {
    /// a is (nearly) inside b; b's planes.
    AInB(Vec<Plane>),
    /// b is (nearly) inside a; a's planes.
    BInA(Vec<Plane>),
}

/// The face planes of `a` (unclipped, faces tagged a's), outward.
fn planes_of(a: &FlatPoly) -> Vec<Plane> {
    a.faces
        .iter()
        .filter_map(|f| {
            let s = fan_area_vector(&a.vertices, a.face_loop(f));
            let n = s.norm();
            (n > 0.0).then(|| {
                let normal = s / n;
                Plane {
                    normal,
                    offset: normal.dot(&a.vertices[a.face_loop(f)[0]]),
                    tag: TAG_A,
                }
            })
        })
        .collect()
}

/// The contact of a pair one of whose cells is (nearly) inside the other: the overlap's
/// crossing area vector `s_a` (m²) is below [`NESTED_RATIO`] of the larger cell surface in it,
/// `surface` (m²). Fully inside, the inner cell meets the face of the outer nearest the
/// overlap's centroid as a wall: the normal is that face's, and the spring stores the Winkler
/// energy k_v V h_c, h_c the centroid's depth below that face (as [`poly_halfspace`]), so the
/// force k_v V pushes the inner cell out through the nearest face and is conservative while
/// that face stays the nearest. Between, with r = |S_a| / surface and λ = (r / NESTED_RATIO)²,
/// the normal blends λ S_a/|S_a| + (1 − λ) n_face and the depth λ 0.5 V/|S_a| + (1 − λ) h_c, so
/// both are continuous at NESTED_RATIO, and the depth is bounded by the face's h_c as the
/// crossing area vanishes, where 0.5 V/|S_a| is not. The area is V / (2 depth), the slab's.
/// Approximation named: the Winkler depth of a nested cell is that of the outer cell's
/// nearest face alone, and the nearest face can change in one step (the energy does not jump
/// there, the normal does).
fn nested_geometry(
    mp: &crate::geom::MassProps,
    s_a: &V3,
    surface: f64,
    nest: &Nest,
) -> Option<ContactGeometry> {
    let c = mp.centroid;
    // The outer cell's face nearest the centroid: its outward normal and the depth below it.
    let (planes, sign) = match nest {
        Nest::AInB(p) => (p, -1.0),
        Nest::BInA(p) => (p, 1.0),
    };
    let (n_face, depth) = planes
        .iter()
        .map(|p| (p.normal, p.offset - p.normal.dot(&c)))
        .min_by(|x, y| x.1.total_cmp(&y.1))?;
    let n_face = n_face * sign;
    let depth = depth.max(0.0);
    // λ/|S_a|, written so that it stays finite as |S_a| → 0.
    let per_area = s_a.norm() / (NESTED_RATIO * NESTED_RATIO * surface * surface);
    let lambda = (s_a.norm() * per_area).min(1.0);
    let blended = s_a * per_area + n_face * (1.0 - lambda);
    let normal = if blended.norm() > 0.0 {
        blended / blended.norm()
    } else {
        n_face
    };
    let elastic_factor = 0.5 * mp.volume * per_area + (1.0 - lambda) * depth;
    if !elastic_factor.is_finite() || !normal.iter().all(|x| x.is_finite()) {
        return None;
    }
    let area = if elastic_factor > 0.0 {
        0.5 * mp.volume / elastic_factor
    } else {
        s_a.norm()
    };
    Some(ContactGeometry {
        normal,
        point: c,
        volume: mp.volume,
        area,
        elastic_factor,
        nested: true,
    })
}

/// Contact geometry of a cell against the half-space wall {x : n·(x − p) < 0}; the normal
/// points out of the wall. `None` when the cell is clear of it.
pub fn poly_halfspace(a: &WorldPoly, p: &V3, n: &V3) -> Option<ContactGeometry> {
    if n.dot(&(a.center - p)) > a.radius {
        return None;
    }
    let mut out = FlatPoly::default();
    wall_geometry(
        &FlatPoly::from(&a.poly),
        p,
        n,
        &mut out,
        &mut CutScratch::default(),
    )
}

/// [`poly_halfspace`] of a placed cell, with buffers kept on the thread (as
/// [`poly_poly_placed`]); the same numbers to the bit.
pub fn poly_halfspace_placed(a: &Placed, p: &V3, n: &V3) -> Option<ContactGeometry> {
    if n.dot(&(a.pos - p)) > a.radius() {
        return None;
    }
    NARROW.with(|cell| {
        let buf = &mut *cell.borrow_mut();
        place_flat(a, &mut buf.a);
        let [out, _] = &mut buf.clipped;
        wall_geometry(&buf.a, p, n, out, &mut buf.scratch)
    })
}

/// The part of `a` inside the wall {x : n·(x − p) < 0}, reduced to a contact geometry.
fn wall_geometry(
    a: &FlatPoly,
    p: &V3,
    n: &V3,
    out: &mut FlatPoly,
    scratch: &mut CutScratch,
) -> Option<ContactGeometry> {
    let plane = Plane {
        normal: *n,
        offset: n.dot(p),
        tag: TAG_B,
    };
    let faces = a.faces.iter().map(|f| (a.face_loop(f), f.tag));
    let overlap = match cut_into(&a.vertices, faces, &plane, out, scratch) {
        CutKind::Unchanged => a,
        CutKind::Empty => return None,
        CutKind::Clipped => &*out,
    };
    let mp = overlap.mass_properties();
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
        nested: false,
    })
}

#[cfg(test)]
mod tests;
