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
use crate::geom::clip::{clip_all_into, cut_into, CutKind, CutScratch, FlatPoly};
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
}

/// Relative margin of [`overlap_witnessed`]: the ball it asks to lie inside both cells has
/// this radius times the sum of their bounding radii, a thousand times the hull's and the
/// clipper's own tolerances (1e-9 and 1e-12 of a size) and far above rounding.
const WITNESS_MARGIN: f64 = 1e-6;

impl Placed<'_> {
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

/// Whether world point `p` (m) proves that `a` and `b` overlap: a small ball about it lies
/// inside both, so no axis separates them and [`separating_axis`] would answer `None`. The
/// last step's overlap centroid is such a point for most pairs in contact, and testing it
/// costs one plane per face instead of a projection of both cells per axis. A point that
/// proves nothing (stale, or near a surface) only sends the pair to the full test.
pub fn overlap_witnessed(a: &Placed, b: &Placed, p: &V3) -> bool {
    // The margin also covers the rounding of positions far from the origin (1e-12 of them).
    let margin = WITNESS_MARGIN * (a.radius() + b.radius()) + 1e-12 * (a.pos.norm() + b.pos.norm());
    a.contains_ball(p, margin) && b.contains_ball(p, margin)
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
    let planes: Vec<Plane> = b.poly.planes(TAG_B);
    let mut clipped = <[FlatPoly; 2]>::default();
    overlap_geometry(
        &FlatPoly::from(&a.poly),
        &b.poly.vertices,
        &planes,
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
            buf.planes.push(Plane {
                normal,
                offset,
                tag: TAG_B,
            });
        }
        overlap_geometry(
            &buf.a,
            &buf.b_vertices,
            &buf.planes,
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
/// and face planes `b_planes` (tagged b's), `d` the line from a's centre to b's.
fn overlap_geometry(
    a: &FlatPoly,
    b_vertices: &[V3],
    b_planes: &[Plane],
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

    /// Bit patterns of every field, so that two geometries compare to the bit.
    fn bits(g: &Option<ContactGeometry>) -> Option<[u64; 9]> {
        g.map(|g| {
            [
                g.normal.x,
                g.normal.y,
                g.normal.z,
                g.point.x,
                g.point.y,
                g.point.z,
                g.volume,
                g.area,
                g.elastic_factor,
            ]
            .map(f64::to_bits)
        })
    }

    #[test]
    fn placed_cells_give_their_world_copies_geometry_and_full_scans_gaps_to_the_bit() {
        // Random convex cells (hulls of 12 to 30 points, a seeded stream) in random poses,
        // many of them overlapping; larger and smaller cells alternate, so the thread's
        // buffers are reused after holding more than the next pair needs.
        let mut uniform = uniform_stream(0x2545_f491_4f6c_dd1d);
        let shapes = random_shapes(&mut uniform);
        let (mut pairs, mut walls, mut apart) = (0, 0, 0);
        for t in 0..400 {
            let a = random_pose(&shapes[t % 8], t, &mut uniform);
            let b = random_pose(&shapes[(t * 3 + 1) % 8], t, &mut uniform);
            // The gap along an axis, its scan cut short, is the full scan's: b moved off
            // along the axis, so that about half the axes separate.
            let d = V3::new(uniform(), uniform(), uniform()).normalize();
            let off = Placed {
                pos: b.pos + (1.0 + uniform()) * d,
                ..b
            };
            let ((alo, ahi), (blo, bhi)) = (a.extent(&d), off.extent(&d));
            let full = (blo - ahi).max(alo - bhi);
            let want = (full > 0.0).then_some(full.to_bits());
            assert_eq!(a.gap_along(&off, &d).map(f64::to_bits), want, "axis {t}");
            apart += usize::from(want.is_some());
            let world = |p: &Placed| WorldPoly::new(p.shape, &p.pos, &p.rot, p.scale);
            let want = poly_poly(&world(&a), &world(&b));
            assert_eq!(bits(&poly_poly_placed(&a, &b)), bits(&want), "pair {t}");
            pairs += usize::from(want.is_some());
            let n = V3::new(uniform(), uniform(), uniform()).normalize();
            let p = a.pos + 0.3 * n;
            let want = poly_halfspace(&world(&a), &p, &n);
            assert_eq!(
                bits(&poly_halfspace_placed(&a, &p, &n)),
                bits(&want),
                "wall {t}"
            );
            walls += usize::from(want.is_some());
        }
        // Enough of them touch for the comparison to mean something.
        assert!(
            pairs > 100 && walls > 300,
            "{pairs} pairs and {walls} walls touched"
        );
        assert!(apart > 50 && apart < 350, "{apart} of 400 axes separate");
    }

    /// A seeded stream of numbers uniform on [−0.5, 0.5) (xorshift).
    fn uniform_stream(mut state: u64) -> impl FnMut() -> f64 {
        move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        }
    }

    /// Eight random convex cells: hulls of 12 to 30 points.
    fn random_shapes(uniform: &mut impl FnMut() -> f64) -> Vec<Shape> {
        (0..8)
            .map(|k| {
                let pts: Vec<V3> = (0..12 + 6 * (k % 4))
                    .map(|_| V3::new(uniform(), uniform(), uniform()))
                    .collect();
                Shape::new(crate::geom::hull::convex_hull(&pts).unwrap())
            })
            .collect()
    }

    /// `shape` in a random pose near (t, t, t), scaled by 0.5 to 1.5.
    fn random_pose<'a>(
        shape: &'a Shape,
        t: usize,
        uniform: &mut impl FnMut() -> f64,
    ) -> Placed<'a> {
        Placed {
            shape,
            pos: V3::new(uniform(), uniform(), uniform()) * 0.8 + V3::repeat(t as f64),
            rot: nalgebra::Rotation3::from_euler_angles(
                6.0 * uniform(),
                6.0 * uniform(),
                6.0 * uniform(),
            )
            .into_inner(),
            scale: 1.0 + uniform(),
        }
    }

    #[test]
    fn a_witness_inside_both_cells_by_the_margin_proves_overlap() {
        // Unit cubes 0.9 apart along x overlap in the slab 0.4 ≤ x ≤ 0.5.
        let s = Shape::new(Polyhedron::cuboid(-V3::repeat(0.5), V3::repeat(0.5), 0));
        let at = |x: f64| Placed {
            shape: &s,
            pos: V3::new(x, 0.0, 0.0),
            rot: M3::identity(),
            scale: 1.0,
        };
        let (a, b) = (at(0.0), at(0.9));
        let margin = WITNESS_MARGIN * 2.0 * s.radius + 1e-12 * 0.9;
        let witnessed = |x: f64| overlap_witnessed(&a, &b, &V3::new(x, 0.1, -0.2));
        assert!(witnessed(0.45));
        assert!(witnessed(0.4 + 2.0 * margin) && witnessed(0.5 - 2.0 * margin));
        assert!(!witnessed(0.4 + 0.5 * margin) && !witnessed(0.5 - 0.5 * margin));
        assert!(!witnessed(0.3) && !witnessed(0.6));
        // Touching cubes share no ball, whatever the point.
        assert!(!overlap_witnessed(&a, &at(1.0), &V3::new(0.5, 0.0, 0.0)));
    }

    #[test]
    fn a_witnessed_pair_has_no_separating_axis_and_overlap_centroids_are_witnesses() {
        // Random hull pairs in random poses: wherever a point is accepted as a witness, the
        // full axis scan finds no separation; the overlap's own centroid is accepted for
        // nearly every overlapping pair, and no point is for a pair the scan separates.
        let mut uniform = uniform_stream(0x9e37_79b9_7f4a_7c15);
        let shapes = random_shapes(&mut uniform);
        let (mut overlapping, mut centroids, mut separated, mut accepted) = (0, 0, 0, 0);
        for t in 0..400 {
            let a = random_pose(&shapes[t % 8], t, &mut uniform);
            let b = random_pose(&shapes[(t * 5 + 3) % 8], t, &mut uniform);
            // Moved off along a random direction, so that a fair share come apart.
            let d = V3::new(uniform(), uniform(), uniform()).normalize();
            let b = Placed {
                pos: b.pos + (0.5 + uniform()) * d,
                ..b
            };
            let scan = separating_axis(&a, &b, None);
            separated += usize::from(scan.is_some());
            let centroid = poly_poly_placed(&a, &b).map(|g| g.point);
            if let Some(p) = centroid {
                overlapping += 1;
                centroids += usize::from(overlap_witnessed(&a, &b, &p));
            }
            let others = [a.pos, b.pos, (a.pos + b.pos) / 2.0];
            for p in centroid.iter().chain(&others) {
                if overlap_witnessed(&a, &b, p) {
                    accepted += 1;
                    assert!(
                        scan.is_none(),
                        "pair {t}: witness {p:?} of a separated pair"
                    );
                }
            }
        }
        assert!(
            overlapping > 100 && separated > 100,
            "{overlapping} overlap, {separated} apart"
        );
        assert!(
            centroids * 20 >= overlapping * 19,
            "{centroids} of {overlapping} centroids"
        );
        assert!(accepted > centroids, "{accepted} points accepted");
    }

    #[test]
    fn placed_turned_cubes_give_the_slab() {
        let big = Shape::new(Polyhedron::cuboid(-V3::repeat(0.5), V3::repeat(0.5), 0));
        let small = Shape::new(Polyhedron::cuboid(-V3::repeat(0.3), V3::repeat(0.3), 0));
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -1.1, 2.0).into_inner();
        let at = V3::new(-2.0, 5.0, 1.0);
        let a = Placed {
            shape: &big,
            pos: at,
            rot,
            scale: 1.0,
        };
        // The small cube pressed 0.05 into a's +x face, in a's frame: the slab of the test
        // above, turned and moved.
        let b = Placed {
            shape: &small,
            pos: at + rot * V3::new(0.75, 0.1, 0.0),
            rot,
            scale: 1.0,
        };
        let g = poly_poly_placed(&a, &b).unwrap();
        assert!((g.volume - 0.018).abs() < 1e-12);
        assert!((g.normal - rot * V3::x()).norm() < 1e-12);
        assert!((g.area - 0.36).abs() < 1e-12);
        assert!((g.point - (at + rot * V3::new(0.475, 0.1, 0.0))).norm() < 1e-12);
    }
}
