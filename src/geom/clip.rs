//! The clipping kernel: a convex polyhedron cut by a half-space, written into buffers that are
//! reused from one cut to the next. The contact narrow phase clips once per touching pair per
//! step, and with one `Vec` per face (as [`Polyhedron`] keeps them) the allocator would take a
//! large share of the engine's time. Here the face loops of a polyhedron sit end to end in one `Vec`, so a
//! cut into a [`FlatPoly`] that has been used before allocates nothing. [`Polyhedron::cut`] is
//! this same kernel with its result copied out, so the two give the same numbers to the bit.

use super::{Plane, Polyhedron, V3};

/// Marks a face of a cut's result as the cap the plane made (not a face of the input).
pub const CAP: usize = usize::MAX;

/// One face of a [`FlatPoly`]: its loop's place in [`FlatPoly::loops`] and its tag.
#[derive(Clone, Copy, Debug)]
pub struct FlatFace {
    /// First entry of the face's loop in [`FlatPoly::loops`].
    pub start: usize,
    /// Number of vertices in the loop.
    pub len: usize,
    /// Which plane made the face (see [`super::polyhedron::Face::tag`]).
    pub tag: i64,
    /// Index of the input face this face is part of, or [`CAP`].
    pub source: usize,
}

/// A convex polyhedron whose face loops (vertex indices counter-clockwise seen from outside)
/// lie end to end in one list; metres. Only what clipping and mass properties need: no face
/// normals.
#[derive(Clone, Debug, Default)]
pub struct FlatPoly {
    /// Vertex positions, m.
    pub vertices: Vec<V3>,
    /// The face loops, end to end.
    pub loops: Vec<usize>,
    /// The faces, in order.
    pub faces: Vec<FlatFace>,
}

impl FlatPoly {
    /// Empty it, keeping its buffers.
    pub fn clear(&mut self) {
        self.vertices.clear();
        self.loops.clear();
        self.faces.clear();
    }

    /// Append a face with loop `verts` (indices into `vertices`), tag and source.
    pub fn push_face(&mut self, verts: &[usize], tag: i64, source: usize) {
        let start = self.loops.len();
        self.loops.extend_from_slice(verts);
        self.faces.push(FlatFace {
            start,
            len: verts.len(),
            tag,
            source,
        });
    }

    /// The loop of face `f`.
    pub fn face_loop(&self, f: &FlatFace) -> &[usize] {
        &self.loops[f.start..f.start + f.len]
    }

    /// Sum of the area vectors of the faces tagged `tag`, m².
    pub fn area_vector_of_tag(&self, tag: i64) -> V3 {
        self.faces
            .iter()
            .filter(|f| f.tag == tag)
            .map(|f| fan_area_vector(&self.vertices, self.face_loop(f)))
            .sum()
    }

    /// In one pass over the faces: the sum of the area vectors of the faces tagged `tag`
    /// (as [`FlatPoly::area_vector_of_tag`], to the bit), and the total areas of the faces
    /// tagged `tag` and of the others, m².
    pub fn tag_areas(&self, tag: i64) -> (V3, f64, f64) {
        let (mut vector, mut tagged, mut other) = (V3::zeros(), 0.0, 0.0);
        for f in &self.faces {
            let s = fan_area_vector(&self.vertices, self.face_loop(f));
            if f.tag == tag {
                vector += s;
                tagged += s.norm();
            } else {
                other += s.norm();
            }
        }
        (vector, tagged, other)
    }

    /// Volume, centroid and inertia per unit density (see [`super::mass_properties`]).
    pub fn mass_properties(&self) -> super::MassProps {
        super::mass::mass_of_loops(&self.vertices, self.faces.iter().map(|f| self.face_loop(f)))
    }
}

/// What a cut did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CutKind {
    /// The polyhedron lies inside the half-space; the output was not written.
    Unchanged,
    /// Nothing of positive volume is inside; the output holds nothing useful.
    Empty,
    /// The output holds the part inside.
    Clipped,
}

/// The working lists of one cut, kept between cuts so that they need not be allocated again.
#[derive(Clone, Debug, Default)]
pub struct CutScratch {
    dist: Vec<f64>,
    map: Vec<usize>,
    cap: Vec<usize>,
    cuts: Vec<((usize, usize), usize)>,
    keyed: Vec<(f64, usize)>,
    face: Vec<usize>,
}

/// Area vector (area × outward normal, m²) of the face with loop `verts`, from a triangle fan.
pub fn fan_area_vector(vertices: &[V3], verts: &[usize]) -> V3 {
    let mut a = V3::zeros();
    let p0 = vertices[verts[0]];
    for k in 1..verts.len().saturating_sub(1) {
        let p1 = vertices[verts[k]];
        let p2 = vertices[verts[k + 1]];
        a += (p1 - p0).cross(&(p2 - p0));
    }
    0.5 * a
}

/// Largest spread of the vertex coordinates, m (at least the smallest positive f64).
pub fn spread(vertices: &[V3]) -> f64 {
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    for v in vertices {
        lo = lo.inf(v);
        hi = hi.sup(v);
    }
    (hi - lo).max().max(f64::MIN_POSITIVE)
}

/// Cut the polyhedron with `vertices` and faces `faces` (each its loop and tag, in order) by
/// `plane`, keeping plane.distance(x) ≤ 0, into `out`. Vertices within a relative 1e-12 of the
/// plane (of [`spread`]) count as on it. A result with fewer than four faces is empty.
pub fn cut_into<'a>(
    vertices: &[V3],
    faces: impl Iterator<Item = (&'a [usize], i64)>,
    plane: &Plane,
    out: &mut FlatPoly,
    scratch: &mut CutScratch,
) -> CutKind {
    let eps = 1e-12 * spread(vertices);
    let s = &mut scratch.dist;
    s.clear();
    let (mut all_in, mut all_out) = (true, true);
    for v in vertices {
        let d = plane.distance(v);
        all_in &= d <= eps;
        all_out &= d >= -eps;
        s.push(d);
    }
    if all_in {
        return CutKind::Unchanged;
    }
    if all_out {
        return CutKind::Empty;
    }
    out.clear();
    let map = &mut scratch.map;
    map.clear();
    map.resize(vertices.len(), usize::MAX);
    let cap = &mut scratch.cap;
    cap.clear();
    for (i, v) in vertices.iter().enumerate() {
        if s[i] <= eps {
            map[i] = out.vertices.len();
            out.vertices.push(*v);
            if s[i] >= -eps {
                cap.push(map[i]);
            }
        }
    }
    // Cut points, one per crossing edge (keyed by its sorted end indices).
    let cuts = &mut scratch.cuts;
    cuts.clear();
    let loop_ = &mut scratch.face;
    for (fi, (verts, tag)) in faces.enumerate() {
        loop_.clear();
        let n = verts.len();
        for k in 0..n {
            let a = verts[k];
            let b = verts[(k + 1) % n];
            if s[a] <= eps {
                loop_.push(map[a]);
            }
            let crosses = (s[a] < -eps && s[b] > eps) || (s[a] > eps && s[b] < -eps);
            if crosses {
                let key = (a.min(b), a.max(b));
                let idx = match cuts.iter().find(|(k2, _)| *k2 == key) {
                    Some((_, idx)) => *idx,
                    None => {
                        let t = s[a] / (s[a] - s[b]);
                        let p = vertices[a] + t * (vertices[b] - vertices[a]);
                        let idx = out.vertices.len();
                        out.vertices.push(p);
                        cuts.push((key, idx));
                        cap.push(idx);
                        idx
                    }
                };
                loop_.push(idx);
            }
        }
        if loop_.len() >= 3 {
            out.push_face(loop_, tag, fi);
        }
    }
    if cap.len() >= 3 {
        order_about(&out.vertices, cap, &plane.normal, &mut scratch.keyed);
        out.push_face(cap, plane.tag, CAP);
    }
    if out.faces.len() < 4 {
        return CutKind::Empty;
    }
    CutKind::Clipped
}

/// Cut `poly` (whose faces keep their tags) by each plane in turn. Returns `false` as soon as
/// nothing is left; otherwise `true`, with the result in `buffers[*at]` (or, when no plane cut
/// it, with `*at` = `None`: the result is `poly` itself).
pub fn clip_all_into(
    poly: &FlatPoly,
    planes: &[Plane],
    buffers: &mut [FlatPoly; 2],
    at: &mut Option<usize>,
    scratch: &mut CutScratch,
) -> bool {
    *at = None;
    for pl in planes {
        // Cut from the last result (or `poly`) into the other buffer.
        let next = at.map_or(0, |k| 1 - k);
        let [b0, b1] = buffers;
        let (last, out) = if next == 0 { (&*b1, b0) } else { (&*b0, b1) };
        let cur = if at.is_some() { last } else { poly };
        let faces = cur.faces.iter().map(|f| (cur.face_loop(f), f.tag));
        match cut_into(&cur.vertices, faces, pl, out, scratch) {
            CutKind::Unchanged => continue,
            CutKind::Empty => return false,
            CutKind::Clipped => *at = Some(next),
        }
    }
    true
}

/// Order the points `idx` of a planar convex polygon counter-clockwise about `normal`, in place.
fn order_about(vertices: &[V3], idx: &mut Vec<usize>, normal: &V3, keyed: &mut Vec<(f64, usize)>) {
    idx.sort_unstable();
    idx.dedup();
    let c: V3 = idx.iter().map(|&i| vertices[i]).sum::<V3>() / idx.len() as f64;
    let u = super::polyhedron::any_perpendicular(normal);
    let v = normal.cross(&u);
    keyed.clear();
    keyed.extend(idx.iter().map(|&i| {
        let d = vertices[i] - c;
        (d.dot(&v).atan2(d.dot(&u)), i)
    }));
    // The indices are distinct, so the order is total and an unstable sort is the stable one.
    keyed.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    idx.clear();
    idx.extend(keyed.iter().map(|&(_, i)| i));
}

impl From<&Polyhedron> for FlatPoly {
    fn from(p: &Polyhedron) -> Self {
        let mut f = FlatPoly::default();
        f.vertices.extend_from_slice(&p.vertices);
        for (k, face) in p.faces.iter().enumerate() {
            f.push_face(&face.verts, face.tag, k);
        }
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(normal: V3, offset: f64, tag: i64) -> Plane {
        Plane {
            normal,
            offset,
            tag,
        }
    }

    #[test]
    fn a_cube_cut_by_two_planes_is_the_box_they_leave() {
        let cube = FlatPoly::from(&Polyhedron::cuboid(V3::zeros(), V3::repeat(1.0), 0));
        let planes = [plane(V3::x(), 0.25, 1), plane(V3::y(), 0.5, 2)];
        let mut buffers = <[FlatPoly; 2]>::default();
        let (mut at, mut scratch) = (None, CutScratch::default());
        assert!(clip_all_into(
            &cube,
            &planes,
            &mut buffers,
            &mut at,
            &mut scratch
        ));
        let out = &buffers[at.expect("both planes cut")];
        let mp = out.mass_properties();
        assert!((mp.volume - 0.125).abs() < 1e-15);
        assert!((mp.centroid - V3::new(0.125, 0.25, 0.5)).norm() < 1e-15);
        // The caps: 0.5 × 1 at x = 0.25 and 0.25 × 1 at y = 0.5, outward along x and y.
        assert!((out.area_vector_of_tag(1) - V3::new(0.5, 0.0, 0.0)).norm() < 1e-15);
        assert!((out.area_vector_of_tag(2) - V3::new(0.0, 0.25, 0.0)).norm() < 1e-15);
        assert_eq!(out.faces.len(), 6);
        // A plane that leaves it whole, and one that leaves nothing.
        let whole = [plane(V3::z(), 2.0, 3)];
        assert!(clip_all_into(
            &cube,
            &whole,
            &mut buffers,
            &mut at,
            &mut scratch
        ));
        assert_eq!(at, None);
        let none = [plane(-V3::z(), -2.0, 3)];
        assert!(!clip_all_into(
            &cube,
            &none,
            &mut buffers,
            &mut at,
            &mut scratch
        ));
    }

    #[test]
    fn reused_buffers_give_what_fresh_ones_give() {
        // A polyhedron of many faces first, so that the buffers hold more than the cube needs.
        let n = V3::new(1.0, 2.0, 3.0).normalize();
        let planes: Vec<Plane> = (0..40)
            .map(|k| {
                let a = k as f64 * 0.61;
                let d = V3::new(a.cos(), a.sin(), (k as f64 * 0.37).sin()).normalize();
                plane(d, 0.45, k)
            })
            .collect();
        let cube = FlatPoly::from(&Polyhedron::cuboid(-V3::repeat(0.5), V3::repeat(0.5), 0));
        let cut = [plane(n, 0.1, 7)];
        let run = |buffers: &mut [FlatPoly; 2], scratch: &mut CutScratch, planes: &[Plane]| {
            let mut at = None;
            assert!(clip_all_into(&cube, planes, buffers, &mut at, scratch));
            let out = &buffers[at.expect("cut")];
            (
                out.vertices.clone(),
                out.loops.clone(),
                out.mass_properties().volume,
            )
        };
        let mut fresh = <[FlatPoly; 2]>::default();
        let want = run(&mut fresh, &mut CutScratch::default(), &cut);
        let (mut used, mut scratch) = (<[FlatPoly; 2]>::default(), CutScratch::default());
        let many = run(&mut used, &mut scratch, &planes);
        assert!(many.1.len() > want.1.len());
        assert_eq!(run(&mut used, &mut scratch, &cut), want);
    }
}
