//! Fragments: connected sets of cells joined by intact face bonds (union-find), with their
//! mass, volume, volume-equivalent diameter and sieve size. The sieve size is the
//! second-largest extent along the fragment's principal axes: the smallest square mesh a
//! piece passes, lying flat, is set by its intermediate dimension.

use crate::dem::bonds::Bonds;
use crate::dem::shapes::ShapeTable;
use crate::dem::state::Bodies;
use crate::geom::{M3, V3};
use crate::rock::template::principal_frame;

/// One fragment.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Fragment {
    /// Cell (body) indices in the fragment.
    pub cells: Vec<usize>,
    /// Mass, kg.
    pub mass: f64,
    /// Volume, m³.
    pub volume: f64,
    /// Diameter of the sphere of equal volume, m.
    pub d_eq: f64,
    /// Second-largest principal extent, m.
    pub sieve_size: f64,
    /// Principal extents, largest first, m.
    pub extents: [f64; 3],
    /// Centre of mass, m.
    pub centroid: V3,
}

/// Union-find with path halving and union by size.
pub struct UnionFind {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl UnionFind {
    /// `n` singletons.
    pub fn new(n: usize) -> Self {
        UnionFind {
            parent: (0..n).collect(),
            size: vec![1; n],
        }
    }

    /// Representative of `x`.
    pub fn find(&mut self, mut x: usize) -> usize {
        while self.parent[x] != x {
            self.parent[x] = self.parent[self.parent[x]];
            x = self.parent[x];
        }
        x
    }

    /// Join the sets of `a` and `b`.
    pub fn union(&mut self, a: usize, b: usize) {
        let (mut ra, mut rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        if self.size[ra] < self.size[rb] {
            std::mem::swap(&mut ra, &mut rb);
        }
        self.parent[rb] = ra;
        self.size[ra] += self.size[rb];
    }
}

/// Fragment label of every body (labels 0.. in order of each fragment's lowest body index).
pub fn labels(n_bodies: usize, bonds: &Bonds) -> Vec<usize> {
    let mut uf = UnionFind::new(n_bodies);
    for (f, &(i, j)) in bonds.face_bodies.iter().enumerate() {
        if bonds.face_intact[f] > 0 {
            uf.union(i as usize, j as usize);
        }
    }
    let mut label = vec![usize::MAX; n_bodies];
    let mut root_label = vec![usize::MAX; n_bodies];
    let mut next = 0;
    for (i, l) in label.iter_mut().enumerate() {
        let r = uf.find(i);
        if root_label[r] == usize::MAX {
            root_label[r] = next;
            next += 1;
        }
        *l = root_label[r];
    }
    label
}

/// All fragments of the present state, ordered by label.
pub fn fragments(bodies: &Bodies, bonds: &Bonds, shapes: &ShapeTable) -> Vec<Fragment> {
    let n = bodies.len();
    let label = labels(n, bonds);
    let count = label.iter().copied().max().map_or(0, |m| m + 1);
    let mut groups: Vec<Vec<usize>> = vec![Vec::new(); count];
    for (i, &l) in label.iter().enumerate() {
        groups[l].push(i);
    }
    groups
        .into_iter()
        .map(|cells| describe(bodies, shapes, cells))
        .collect()
}

/// Mass properties and sizes of the set of `cells`.
pub fn describe(bodies: &Bodies, shapes: &ShapeTable, cells: Vec<usize>) -> Fragment {
    let mut mass = 0.0;
    let mut volume = 0.0;
    let mut c = V3::zeros();
    for &i in &cells {
        let s = &shapes.shapes[bodies.shape[i] as usize];
        mass += bodies.mass[i];
        volume += s.volume * bodies.scale[i].powi(3);
        c += bodies.pos[i] * bodies.mass[i];
    }
    c /= mass;
    // Inertia about the fragment centroid: rotated cell inertias plus parallel-axis terms.
    let mut inertia = M3::zeros();
    let mut pts: Vec<V3> = Vec::new();
    for &i in &cells {
        let r = bodies.quat[i].to_rotation_matrix().into_inner();
        inertia += r * M3::from_diagonal(&bodies.inertia[i]) * r.transpose();
        let d = bodies.pos[i] - c;
        inertia += bodies.mass[i] * (M3::identity() * d.norm_squared() - d * d.transpose());
        let s = &shapes.shapes[bodies.shape[i] as usize];
        pts.extend(
            s.poly
                .vertices
                .iter()
                .map(|v| r * (v * bodies.scale[i]) + bodies.pos[i]),
        );
    }
    let ext = principal_extents(&inertia, &pts);
    Fragment {
        cells,
        mass,
        volume,
        d_eq: (6.0 * volume / std::f64::consts::PI).cbrt(),
        sieve_size: ext[1],
        extents: ext,
        centroid: c,
    }
}

/// Extents (m) of `points` along the principal axes of `inertia`, largest first. The sieve
/// size is the second one.
pub fn principal_extents(inertia: &M3, points: &[V3]) -> [f64; 3] {
    let (axes, _) = principal_frame(inertia);
    let mut ext = [0.0f64; 3];
    for (k, e) in ext.iter_mut().enumerate() {
        let a = axes.matrix().column(k).into_owned();
        let (lo, hi) = points
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                let x = p.dot(&a);
                (lo.min(x), hi.max(x))
            });
        *e = hi - lo;
    }
    ext.sort_by(|a, b| b.total_cmp(a));
    ext
}

/// Sieve size (second-largest principal extent) of a polyhedron, m.
pub fn sieve_size(poly: &crate::geom::Polyhedron) -> f64 {
    let mp = crate::geom::mass_properties(poly);
    principal_extents(&mp.inertia, &poly.vertices)[1]
}
