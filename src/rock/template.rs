//! Rock templates: a hull tessellated once into Voronoi cells, each cell stored in its own
//! principal body frame, plus the nodal-bond geometry of every shared face (Fig. 5). A
//! template is instanced many times with a rotation and a scale, which is the reference
//! paper's argument for pre-tessellated patterns.

use super::{seeds, voronoi};
use crate::geom::{mass_properties, Polyhedron, M3, V3};
use crate::rng::Rng;
use nalgebra::{Rotation3, UnitQuaternion};

/// How seeds are placed in the hull.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Seeding {
    /// Uniform random placement followed by this many Lloyd iterations.
    Random {
        /// Lloyd relaxation iterations.
        lloyd: usize,
    },
    /// Poisson-disk dart throwing followed by this many Lloyd iterations.
    PoissonDisk {
        /// Lloyd relaxation iterations.
        lloyd: usize,
    },
}

impl Default for Seeding {
    fn default() -> Self {
        Seeding::PoissonDisk { lloyd: 2 }
    }
}

/// One cell of a template: its polyhedron in its principal body frame (centroid at the origin)
/// and its pose in the rock frame.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct CellTemplate {
    /// The cell in its body frame, m.
    pub shape: Polyhedron,
    /// Volume, m³.
    pub volume: f64,
    /// Principal second moments per unit density, m⁵ (×density → kg·m²).
    pub principal_inertia: V3,
    /// Centroid in the rock frame, m.
    pub position: V3,
    /// Rotation from the body frame to the rock frame.
    pub orientation: UnitQuaternion<f64>,
}

/// One bond node (a vertex of a shared face), in the two cells' body frames.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct NodeTemplate {
    /// The node relative to cell i's centroid, in i's body frame, m.
    pub anchor_i: V3,
    /// The same point relative to cell j's centroid, in j's body frame, m.
    pub anchor_j: V3,
}

/// The bond across one shared face between cells i < j.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FaceBondTemplate {
    /// Lower cell index.
    pub i: usize,
    /// Higher cell index.
    pub j: usize,
    /// Face area A, m²; each node carries A/n.
    pub area: f64,
    /// Distance from cell i's centroid to the face plane, m.
    pub l_i: f64,
    /// Distance from cell j's centroid to the face plane, m.
    pub l_j: f64,
    /// Outward face normal of cell i, in i's body frame.
    pub normal_i: V3,
    /// Outward face normal of cell j, in j's body frame.
    pub normal_j: V3,
    /// The nodes, one per face vertex.
    pub nodes: Vec<NodeTemplate>,
}

/// A tessellated rock, reusable with any rotation and scale.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RockTemplate {
    /// The rock's convex hull in the rock frame (centroid at the origin), m.
    pub hull: Polyhedron,
    /// Hull volume, m³.
    pub volume: f64,
    /// The cells.
    pub cells: Vec<CellTemplate>,
    /// The face bonds.
    pub bonds: Vec<FaceBondTemplate>,
    /// |Σ cell volumes − hull volume| / hull volume.
    pub volume_error_rel: f64,
}

impl RockTemplate {
    /// Tessellate `hull` into `n_cells` Voronoi cells with seeds placed by `seeding`.
    pub fn build(
        hull: &Polyhedron,
        n_cells: usize,
        seeding: Seeding,
        rng: &mut Rng,
    ) -> Result<Self, String> {
        if n_cells == 0 {
            return Err("a rock needs at least one cell".into());
        }
        let hp = mass_properties(hull);
        if hp.volume <= 0.0 || hp.volume.is_nan() {
            return Err("rock hull has no volume".into());
        }
        let hull = hull.translated(&-hp.centroid);
        let mut seeds = match seeding {
            Seeding::Random { .. } => seeds::random_inside(&hull, n_cells, rng),
            Seeding::PoissonDisk { .. } => seeds::poisson_disk(&hull, n_cells, rng),
        };
        let (Seeding::Random { lloyd } | Seeding::PoissonDisk { lloyd }) = seeding;
        seeds::lloyd(&hull, &mut seeds, lloyd)?;
        let mut cells_rock = voronoi::tessellate(&hull, &seeds)?;
        let weld_tol = 1e-10 * hull.scale();
        for c in &mut cells_rock {
            c.weld(weld_tol);
        }
        Self::from_cells(hull, hp.volume, cells_rock)
    }

    /// Assemble a template from cells already in the rock frame (faces tagged by neighbour).
    pub fn from_cells(
        hull: Polyhedron,
        volume: f64,
        cells_rock: Vec<Polyhedron>,
    ) -> Result<Self, String> {
        let mut cells = Vec::with_capacity(cells_rock.len());
        let mut sum = 0.0;
        for (k, c) in cells_rock.iter().enumerate() {
            let mp = mass_properties(c);
            if mp.volume <= 0.0 || mp.volume.is_nan() {
                return Err(format!("cell {k} has no volume"));
            }
            sum += mp.volume;
            let (rot, principal) = principal_frame(&mp.inertia);
            let to_body = rot.inverse();
            let shape = c.transformed(to_body.matrix(), &(-(to_body * mp.centroid)));
            cells.push(CellTemplate {
                shape,
                volume: mp.volume,
                principal_inertia: principal,
                position: mp.centroid,
                orientation: UnitQuaternion::from_rotation_matrix(&rot),
            });
        }
        let mut bonds = Vec::new();
        for (i, ci) in cells_rock.iter().enumerate() {
            for f in &ci.faces {
                if f.tag < 0 || (f.tag as usize) <= i || f.tag as usize >= cells_rock.len() {
                    continue;
                }
                let j = f.tag as usize;
                let Some(fj) = cells_rock[j].faces.iter().find(|g| g.tag == i as i64) else {
                    continue;
                };
                let area = ci.face_area(f);
                if area <= 1e-14 * hull.scale() * hull.scale() {
                    continue;
                }
                let (a, b) = (&cells[i], &cells[j]);
                let inv_a = a.orientation.inverse();
                let inv_b = b.orientation.inverse();
                let nodes = f
                    .verts
                    .iter()
                    .map(|&v| {
                        let p = ci.vertices[v];
                        NodeTemplate {
                            anchor_i: inv_a * (p - a.position),
                            anchor_j: inv_b * (p - b.position),
                        }
                    })
                    .collect();
                bonds.push(FaceBondTemplate {
                    i,
                    j,
                    area,
                    l_i: (f.offset - f.normal.dot(&a.position)).abs(),
                    l_j: (fj.offset - fj.normal.dot(&b.position)).abs(),
                    normal_i: inv_a * f.normal,
                    normal_j: inv_b * fj.normal,
                    nodes,
                });
            }
        }
        Ok(RockTemplate {
            hull,
            volume,
            cells,
            bonds,
            volume_error_rel: ((sum - volume) / volume).abs(),
        })
    }

    /// Group the cells into grains of about `cells_per_grain` cells each: every
    /// (n/K)-th cell is a grain centre (K = ⌈n / cells_per_grain⌉) and each cell joins the
    /// nearest centre. Deterministic; 1 makes every cell its own grain.
    pub fn grains(&self, cells_per_grain: usize) -> Vec<usize> {
        let n = self.cells.len();
        if cells_per_grain <= 1 || n == 0 {
            return (0..n).collect();
        }
        let k = n.div_ceil(cells_per_grain).max(1);
        let centres: Vec<V3> = (0..k).map(|g| self.cells[g * n / k].position).collect();
        self.cells
            .iter()
            .map(|c| {
                (0..k)
                    .min_by(|&a, &b| {
                        (centres[a] - c.position)
                            .norm_squared()
                            .total_cmp(&(centres[b] - c.position).norm_squared())
                    })
                    .unwrap_or(0)
            })
            .collect()
    }

    /// The contact lever radius of the cells a wall meets on this rock's surface, m: the
    /// harmonic mean of the cells' volume-equivalent radii weighted by their share of the
    /// hull's surface, Σ A_k / Σ (A_k / r_k). A body travelling as this rock's hull with this
    /// lever has, to first order, the cluster's contact stiffness (a wall pressing an overlap
    /// of volume V_k into surface cell k meets the stiffness E_c / (LEVER_RATIO r_k) per unit
    /// of it). Approximation named: every surface cell is taken as equally likely to be met
    /// per unit of its surface. The hull's own radius when no face lies on the hull.
    pub fn surface_lever(&self) -> f64 {
        let radius = |v: f64| (3.0 * v / (4.0 * std::f64::consts::PI)).cbrt();
        let (mut area, mut per_r) = (0.0, 0.0);
        for c in &self.cells {
            let a: f64 = c
                .shape
                .faces
                .iter()
                .filter(|f| f.tag < 0)
                .map(|f| c.shape.face_area(f))
                .sum();
            let r = radius(c.volume);
            if a > 0.0 && r > 0.0 {
                area += a;
                per_r += a / r;
            }
        }
        if per_r > 0.0 {
            area / per_r
        } else {
            radius(self.volume)
        }
    }

    /// Number of bond nodes in the template.
    pub fn node_count(&self) -> usize {
        self.bonds.iter().map(|b| b.nodes.len()).sum()
    }
}

/// Principal axes of a symmetric inertia tensor: a proper rotation whose columns are the axes
/// (body → parent frame) and the principal moments, sorted ascending.
pub fn principal_frame(inertia: &M3) -> (Rotation3<f64>, V3) {
    let eig = nalgebra::SymmetricEigen::new(*inertia);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let mut m = M3::zeros();
    for (k, &o) in order.iter().enumerate() {
        m.set_column(k, &eig.eigenvectors.column(o));
    }
    if m.determinant() < 0.0 {
        let c = -m.column(2);
        m.set_column(2, &c);
    }
    let vals = V3::new(
        eig.eigenvalues[order[0]],
        eig.eigenvalues[order[1]],
        eig.eigenvalues[order[2]],
    );
    (Rotation3::from_matrix_unchecked(m), vals)
}
