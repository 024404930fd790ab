//! Exact mass properties of a convex polyhedron of unit density, by a fan of tetrahedra from a
//! reference point: volume, centroid and the inertia tensor about the centroid.

use super::{Polyhedron, M3, V3};

/// Volume (m³), centroid (m) and inertia tensor about the centroid per unit density (m⁵;
/// multiply by the density in kg/m³ to get kg·m²).
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct MassProps {
    /// Volume, m³.
    pub volume: f64,
    /// Centroid, m.
    pub centroid: V3,
    /// Inertia tensor about the centroid for unit density, m⁵.
    pub inertia: M3,
}

/// Exact volume, centroid and inertia of `p`. Each tetrahedron (r0, a, b, c) adds its signed
/// volume det/6 and its second moment det/120 · (aaᵀ + bbᵀ + ccᵀ + (a+b+c)(a+b+c)ᵀ).
pub fn mass_properties(p: &Polyhedron) -> MassProps {
    mass_of_loops(&p.vertices, p.faces.iter().map(|f| &f.verts[..]))
}

/// Mean of `vertices` (not the centroid), m; the origin for none.
pub fn vertex_mean(vertices: &[V3]) -> V3 {
    let mut s = V3::zeros();
    for v in vertices {
        s += v;
    }
    s / vertices.len().max(1) as f64
}

/// [`mass_properties`] of the polyhedron with `vertices` and the face loops `loops`, in order.
pub(crate) fn mass_of_loops<'a>(
    vertices: &[V3],
    loops: impl Iterator<Item = &'a [usize]>,
) -> MassProps {
    let r0 = vertex_mean(vertices);
    let mut vol = 0.0;
    let mut first = V3::zeros();
    let mut cov = M3::zeros();
    for verts in loops {
        let a = vertices[verts[0]] - r0;
        for k in 1..verts.len().saturating_sub(1) {
            let b = vertices[verts[k]] - r0;
            let c = vertices[verts[k + 1]] - r0;
            let det = a.dot(&b.cross(&c));
            vol += det / 6.0;
            let s = a + b + c;
            first += det / 24.0 * s;
            cov += det / 120.0
                * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
        }
    }
    let rel = if vol.abs() > 0.0 {
        first / vol
    } else {
        V3::zeros()
    };
    let cov_c = cov - vol * rel * rel.transpose();
    let inertia = M3::identity() * cov_c.trace() - cov_c;
    MassProps {
        volume: vol,
        centroid: r0 + rel,
        inertia,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_mass_properties_match_the_closed_form() {
        let (a, b, c) = (0.3, 0.5, 1.1);
        let p = Polyhedron::cuboid(
            V3::new(1.0, 2.0, 3.0),
            V3::new(1.0 + a, 2.0 + b, 3.0 + c),
            0,
        );
        let mp = mass_properties(&p);
        let v = a * b * c;
        assert!((mp.volume - v).abs() < 1e-15);
        assert!(
            (mp.centroid - V3::new(1.0 + a / 2.0, 2.0 + b / 2.0, 3.0 + c / 2.0)).norm() < 1e-14
        );
        // I_xx = V (b² + c²) / 12 for a box of unit density.
        let ixx = v * (b * b + c * c) / 12.0;
        let iyy = v * (a * a + c * c) / 12.0;
        let izz = v * (a * a + b * b) / 12.0;
        assert!((mp.inertia[(0, 0)] - ixx).abs() < 1e-14);
        assert!((mp.inertia[(1, 1)] - iyy).abs() < 1e-14);
        assert!((mp.inertia[(2, 2)] - izz).abs() < 1e-14);
        assert!(mp.inertia[(0, 1)].abs() < 1e-15);
    }
}
