//! 3-D convex hull of a point set by the incremental (beneath–beyond) method, returned as a
//! [`Polyhedron`] whose coplanar triangles are merged into polygon faces.

use super::polyhedron::{Plane, Polyhedron};
use super::V3;
use std::collections::HashSet;

/// Tag given to the faces of a hull.
pub const TAG_HULL: i64 = -2;

/// The convex hull of `points` (metres). Fails with a message when fewer than four points span
/// a volume.
pub fn convex_hull(points: &[V3]) -> Result<Polyhedron, String> {
    let planes = hull_planes(points)?;
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let pad = 0.1 * (hi - lo).max();
    Polyhedron::from_planes(&planes, lo - V3::repeat(pad), hi + V3::repeat(pad))
        .ok_or_else(|| "convex hull has no volume".to_string())
}

/// The supporting planes of the hull, one per distinct face plane, tagged [`TAG_HULL`].
pub fn hull_planes(points: &[V3]) -> Result<Vec<Plane>, String> {
    if points.len() < 4 {
        return Err(format!(
            "a hull needs at least 4 points, got {}",
            points.len()
        ));
    }
    if points.iter().any(|p| !p.iter().all(|x| x.is_finite())) {
        return Err("point cloud contains a non-finite coordinate".into());
    }
    let mut lo = V3::repeat(f64::INFINITY);
    let mut hi = V3::repeat(f64::NEG_INFINITY);
    for p in points {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let extent = (hi - lo).max();
    let tol = 1e-10 * extent.max(f64::MIN_POSITIVE);
    // Initial tetrahedron from extreme points.
    let i0 = (0..points.len())
        .min_by(|&a, &b| points[a].x.total_cmp(&points[b].x))
        .unwrap_or(0);
    let i1 = farthest(points, |p| (p - points[i0]).norm());
    let d01 = (points[i1] - points[i0]).normalize();
    let i2 = farthest(points, |p| {
        let r = p - points[i0];
        (r - d01 * r.dot(&d01)).norm()
    });
    let n012 = (points[i1] - points[i0]).cross(&(points[i2] - points[i0]));
    if n012.norm() <= tol * extent {
        return Err("point cloud is collinear: no hull".into());
    }
    let n012 = n012.normalize();
    let i3 = farthest(points, |p| (p - points[i0]).dot(&n012).abs());
    if (points[i3] - points[i0]).dot(&n012).abs() <= tol {
        return Err("point cloud is flat: no hull with volume".into());
    }
    let inside = (points[i0] + points[i1] + points[i2] + points[i3]) / 4.0;
    let mut faces: Vec<[usize; 3]> = Vec::new();
    for t in [[i0, i1, i2], [i0, i1, i3], [i0, i2, i3], [i1, i2, i3]] {
        faces.push(orient(points, t, &inside));
    }
    for (pi, p) in points.iter().enumerate() {
        if [i0, i1, i2, i3].contains(&pi) {
            continue;
        }
        let visible: Vec<bool> = faces
            .iter()
            .map(|f| {
                let (n, d) = tri_plane(points, f);
                n.dot(p) - d > tol
            })
            .collect();
        if !visible.iter().any(|&v| v) {
            continue;
        }
        let mut edges: HashSet<(usize, usize)> = HashSet::new();
        for (f, _) in faces.iter().zip(&visible).filter(|(_, v)| **v) {
            for k in 0..3 {
                edges.insert((f[k], f[(k + 1) % 3]));
            }
        }
        let mut next: Vec<[usize; 3]> = Vec::with_capacity(faces.len() + 4);
        let mut horizon: Vec<(usize, usize)> = Vec::new();
        for (f, vis) in faces.iter().zip(&visible) {
            if *vis {
                for k in 0..3 {
                    let e = (f[k], f[(k + 1) % 3]);
                    if !edges.contains(&(e.1, e.0)) {
                        horizon.push(e);
                    }
                }
            } else {
                next.push(*f);
            }
        }
        for (a, b) in horizon {
            next.push([a, b, pi]);
        }
        faces = next;
    }
    let mut planes: Vec<Plane> = Vec::new();
    for f in &faces {
        let (n, d) = tri_plane(points, f);
        if !n.iter().all(|x| x.is_finite()) {
            continue;
        }
        let dup = planes
            .iter()
            .any(|pl| pl.normal.dot(&n) > 1.0 - 1e-10 && (pl.offset - d).abs() < tol * 10.0);
        if !dup {
            planes.push(Plane {
                normal: n,
                offset: d,
                tag: TAG_HULL,
            });
        }
    }
    Ok(planes)
}

fn farthest(points: &[V3], f: impl Fn(&V3) -> f64) -> usize {
    (0..points.len())
        .max_by(|&a, &b| f(&points[a]).total_cmp(&f(&points[b])).then(b.cmp(&a)))
        .unwrap_or(0)
}

fn tri_plane(points: &[V3], f: &[usize; 3]) -> (V3, f64) {
    let n = (points[f[1]] - points[f[0]]).cross(&(points[f[2]] - points[f[0]]));
    let n = n / n.norm();
    (n, n.dot(&points[f[0]]))
}

fn orient(points: &[V3], f: [usize; 3], inside: &V3) -> [usize; 3] {
    let (n, d) = tri_plane(points, &f);
    if n.dot(inside) - d > 0.0 {
        [f[0], f[2], f[1]]
    } else {
        f
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geom::mass_properties;
    use crate::rng::Rng;

    #[test]
    fn hull_of_cube_corners_and_interior_points_is_the_cube() {
        let mut pts = Vec::new();
        for i in 0..8 {
            pts.push(V3::new(
                (i & 1) as f64,
                ((i >> 1) & 1) as f64,
                ((i >> 2) & 1) as f64,
            ));
        }
        let mut rng = Rng::new(3);
        for _ in 0..200 {
            pts.push(V3::new(rng.uniform(), rng.uniform(), rng.uniform()));
        }
        let h = convex_hull(&pts).unwrap();
        assert_eq!(h.faces.len(), 6, "coplanar triangles merge into 6 faces");
        assert!((mass_properties(&h).volume - 1.0).abs() < 1e-12);
    }

    #[test]
    fn hull_of_sphere_points_approaches_sphere_volume() {
        let mut rng = Rng::new(5);
        let pts: Vec<V3> = (0..2000).map(|_| rng.unit_vector()).collect();
        let v = mass_properties(&convex_hull(&pts).unwrap()).volume;
        let exact = 4.0 / 3.0 * std::f64::consts::PI;
        assert!(v < exact && v > 0.98 * exact, "hull volume {v}");
    }

    #[test]
    fn flat_point_cloud_is_an_error() {
        let pts: Vec<V3> = (0..10)
            .map(|i| V3::new(i as f64, (i * i) as f64, 0.0))
            .collect();
        assert!(convex_hull(&pts).is_err());
    }
}
