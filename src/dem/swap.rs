//! Swapping a body for the cells of a template, in place and within the step: a whole rock for
//! its bonded cells once it is loaded, a crumbling cell for its own Voronoi sub-cells. The
//! cells take the body's rigid-body velocity field (v + ω × r, the body's ω) and share its
//! mass in proportion to their volumes, so mass, linear and angular momentum and kinetic
//! energy are those of the body to rounding (the cells' volumes and second moments sum to the
//! body's, as a tessellation's do). What changes is the elastic energy: the cells' contacts
//! and bonds at the swap against the body's. It is booked in the ledger as
//! [`super::energy::EnergyLedger::swapped`], from a force evaluation on a copy of the engine
//! at the present positions, whose forces the next half kick then uses.

use super::bonds::Bonds;
use super::engine::Engine;
use super::error::DemError;
use super::spawn::placed_bond;
use super::state::{Bodies, Motion};
use super::timestep::critical_time_step;
use crate::geom::V3;
use crate::rng::Rng;
use crate::rock::RockTemplate;
use nalgebra::UnitQuaternion;

/// The squeeze that carries the force through a cell, m³: half of what its wall contacts,
/// its cell contacts and its compressed bond faces press into it, each counted by the force it
/// makes, ½ (V_wall + ½ V_cell + V_face), where `overlap` = V_wall + V_cell and `cell` = V_cell.
/// A cell–cell contact carries half the force of a wall contact of the same overlap (two
/// levers; the partner's taken as the same size, an approximation); a cell held between two
/// walls carries the force of one of them, not of both, so the sum of the sides is halved.
/// Times the wall-contact stiffness E_c / (LEVER_RATIO r) it is the force through the cell.
pub fn through_squeeze(overlap: f64, cell: f64, face: f64) -> f64 {
    0.5 * (overlap - 0.5 * cell + face)
}

/// One swap: body `body` is replaced by the cells of `template`.
#[derive(Clone, Copy)]
pub struct Swap<'a> {
    /// The body replaced.
    pub body: usize,
    /// The template whose cells replace it (at the body's scale).
    pub template: &'a RockTemplate,
    /// Index of the template's first cell shape in the engine's table.
    pub first_shape: u32,
    /// Rotation from the template's frame into the body's frame.
    pub frame: UnitQuaternion<f64>,
    /// Bond the cells across their shared faces (strengths with the material's scatter), or
    /// leave them loose.
    pub bonded: bool,
}

impl<'a> Swap<'a> {
    /// The swap of body `body`, a rock travelling as `hull` (the one-cell template of the
    /// same hull), for the bonded cells of `cells` (shapes from `first_shape`): the two
    /// templates share the hull's frame, and the body's frame is the one cell's.
    pub fn whole(
        body: usize,
        cells: &'a RockTemplate,
        first_shape: u32,
        hull: &RockTemplate,
    ) -> Self {
        Swap {
            body,
            template: cells,
            first_shape,
            frame: hull.cells[0].orientation.inverse(),
            bonded: true,
        }
    }
}

impl Engine {
    /// Register the shape a rock travels whole as: the one cell of `hull` (the one-cell
    /// template of the hull `cells` tessellates) with the contact lever of the cells a wall
    /// meets on its surface ([`RockTemplate::surface_lever`]), so that until the swap its
    /// contacts are as stiff as the cluster's and the overlaps its cells take over at the
    /// swap are those they would have made themselves. Returns the shape's index.
    pub fn register_whole(&mut self, hull: &RockTemplate, cells: &RockTemplate) -> u32 {
        let first = self.register_template(hull);
        self.shapes.shapes[first as usize].lever_r = Some(cells.surface_lever());
        first
    }
}

/// What a batch of swaps did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SwapOutcome {
    /// Bodies replaced.
    pub replaced: usize,
    /// Cells put in their place.
    pub cells: usize,
    /// Elastic energy the swaps added (negative: removed), J.
    pub energy_j: f64,
    /// Elastic energy of the contacts the cells put in make, right after the swap, J (0 when
    /// the engine had not been prepared).
    pub cells_contact_j: f64,
    /// The new index of every body there was before the swaps (`u32::MAX` for a replaced
    /// one); the cells follow the bodies kept.
    pub map: Vec<u32>,
}

/// One cell as placed: pose, velocity field, mass properties and shape.
struct Placed {
    pos: V3,
    quat: UnitQuaternion<f64>,
    vel: V3,
    angvel: V3,
    mass: f64,
    inertia: V3,
    shape: u32,
}

impl Engine {
    /// The cells of `s` placed at the body's pose: cell k of volume V_k at the body's
    /// centroid + R (c_k − c̄) s, where c̄ is the cells' centroid and R the template frame's
    /// rotation into the world, with mass M V_k / ΣV and the body's velocity field.
    fn place(&self, s: &Swap) -> Vec<Placed> {
        let b = &self.bodies;
        let i = s.body;
        let t = s.template;
        let scale = b.scale[i];
        let total: f64 = t.cells.iter().map(|c| c.volume).sum();
        let centre = t
            .cells
            .iter()
            .fold(V3::zeros(), |a, c| a + c.position * c.volume)
            / total;
        let rot = b.quat[i] * s.frame;
        // Per unit volume at unit scale: the body's mass spread over the cells' volume.
        let rho = b.mass[i] / total;
        t.cells
            .iter()
            .enumerate()
            .map(|(k, c)| {
                let pos = b.pos[i] + rot * ((c.position - centre) * scale);
                Placed {
                    pos,
                    quat: rot * c.orientation,
                    vel: b.vel[i] + b.angvel[i].cross(&(pos - b.pos[i])),
                    angvel: b.angvel[i],
                    mass: rho * c.volume,
                    inertia: c.principal_inertia * (rho * scale * scale),
                    shape: s.first_shape + k as u32,
                }
            })
            .collect()
    }

    /// The critical time step of the cells `s` would put in (their contacts, and their bonds
    /// when bonded), s: a swap whose cells the engine's step cannot resolve must not be made.
    pub fn swap_step_limit(&self, s: &Swap) -> f64 {
        let mut bodies = Bodies::default();
        for c in self.place(s) {
            bodies.push(
                c.pos,
                c.quat,
                c.mass,
                c.inertia,
                c.shape,
                self.bodies.scale[s.body],
                0,
                Motion::Dynamic,
            );
        }
        let mut bonds = Bonds::default();
        if s.bonded {
            let scale = self.bodies.scale[s.body];
            for f in &s.template.bonds {
                bonds.add_face(&placed_bond(f, 0, scale, 1.0, 1.0));
            }
        }
        let modulus = self.bond_material.k_n * self.material.contact_stiffness_scale;
        critical_time_step(&bodies, &bonds, &self.shapes, &self.bond_material, modulus).0
    }

    /// Make the swaps `swaps` (each body at most once, every one dynamic): the cells join
    /// with the replaced body's rock id, bonded ones draw their strengths from `rng`, the
    /// bodies leave with their bonds and contact history, and the change in elastic energy
    /// is booked. The indices of other bodies shift as [`Engine::remove_bodies`] says.
    pub fn swap(&mut self, swaps: &[Swap], rng: &mut Rng) -> Result<SwapOutcome, DemError> {
        let n = self.bodies.len();
        let mut remove = vec![false; n];
        let mut out = SwapOutcome::default();
        for s in swaps {
            if s.body >= n || remove[s.body] || self.bodies.motion[s.body] != Motion::Dynamic {
                return Err(DemError::Invalid(format!(
                    "swap of body {}: not a dynamic body, or swapped twice",
                    s.body
                )));
            }
            remove[s.body] = true;
        }
        let first = n;
        for s in swaps {
            let base = self.bodies.len() as u32;
            let (scale, rock) = (self.bodies.scale[s.body], self.bodies.rock[s.body]);
            for c in self.place(s) {
                let k = self.bodies.push(
                    c.pos,
                    c.quat,
                    c.mass,
                    c.inertia,
                    c.shape,
                    scale,
                    rock,
                    Motion::Dynamic,
                );
                self.bodies.vel[k] = c.vel;
                self.bodies.angvel[k] = c.angvel;
                out.cells += 1;
            }
            if s.bonded {
                self.bond_template(s.template, base, scale, rng);
            }
            out.replaced += 1;
        }
        if out.replaced == 0 {
            out.map = (0..n as u32).collect();
            return Ok(out);
        }
        self.admit(first);
        remove.resize(self.bodies.len(), false);
        let mut map = self.remove_bodies(&remove);
        map.truncate(n);
        out.map = map;
        if self.ready {
            out.energy_j = self.evaluate_after_swap()?;
            let first_cell = self.bodies.len() - out.cells;
            out.cells_contact_j = self.contact_elastic_of(|i| i >= first_cell);
        }
        Ok(out)
    }

    /// [`Engine::swap`] of crumbling cells, undone when their cells' contacts would store
    /// more than `factor` times what the replaced bodies' own contacts stored just before
    /// ([`Engine::contact_elastic_of`]): `None` then, and the engine is as it was. The
    /// bound holds where the cells divide their parents' overlaps among them (a parent pressed
    /// on a face gives 1 × with its levers, tests/swap.rs); it stops energy the contact law
    /// cannot account for from entering the ledger.
    pub fn swap_bounded(
        &mut self,
        swaps: &[Swap],
        rng: &mut Rng,
        factor: f64,
    ) -> Result<Option<SwapOutcome>, DemError> {
        let parents: Vec<usize> = swaps.iter().map(|s| s.body).collect();
        let before = self.contact_elastic_of(|i| parents.contains(&i));
        let saved = self.clone();
        let out = self.swap(swaps, rng)?;
        if out.cells_contact_j > factor * before {
            *self = saved;
            return Ok(None);
        }
        Ok(Some(out))
    }

    /// Elastic energy of the contacts (with bodies and walls) of the bodies `has` picks, at
    /// the last force evaluation, J, each contact once.
    pub fn contact_elastic_of(&self, has: impl Fn(usize) -> bool) -> f64 {
        self.settle
            .iter()
            .filter(|(a, partner, _, _)| {
                has(*a) || matches!(partner, super::contact::stage::Partner::Body(j) if has(*j))
            })
            .map(|(_, _, _, out)| out.elastic)
            .sum()
    }

    /// Evaluate the forces at the present positions on a copy of the engine (so that no
    /// history moves twice in one step), take its forces, overlaps, wall loads and elastic
    /// energies, and book the change in elastic energy; returns it, J.
    fn evaluate_after_swap(&mut self) -> Result<f64, DemError> {
        let before = self.energy.bond_elastic + self.energy.contact_elastic;
        let mut probe = self.clone();
        probe.compute_forces()?;
        let after = probe.energy.bond_elastic + probe.energy.contact_elastic;
        self.bodies.force = probe.bodies.force;
        self.bodies.torque = probe.bodies.torque;
        self.overlap = probe.overlap;
        self.cell_overlap = probe.cell_overlap;
        for (w, p) in self.walls.iter_mut().zip(&probe.walls) {
            w.force = p.force;
            w.torque = p.torque;
            w.power = p.power;
            w.normal_force = p.normal_force;
        }
        self.energy.bond_elastic = probe.energy.bond_elastic;
        self.energy.contact_elastic = probe.energy.contact_elastic;
        // The contacts as they are now (the swap's removal emptied the list), for
        // `contact_elastic_of`; the next step evaluates them again before settling them.
        self.settle = probe.settle;
        self.nested_contacts = probe.nested_contacts;
        self.energy.swapped += after - before;
        self.energy.kinetic = self.kinetic();
        self.energy.potential = self.potential_raw() - self.potential_ref;
        self.energy.update_scale();
        let (crit, _, _) = self.critical_time_step();
        self.dt_crit = crit;
        Ok(after - before)
    }
}

/// The load at which a rock of volume-equivalent radius `r_eq` (m) of tensile strength
/// `sigma_t` (Pa) begins to split, N: σ_t π r_eq². Approximation named: a sphere between two
/// platens fails in tension at about this load (Hiramatsu and Oka's σ_t ≈ 0.9 F / d² gives
/// 0.87 σ_t π r²); an irregular rock's weakest bond fails at a fraction of it, which the
/// swap's load fraction covers.
pub fn splitting_load(r_eq: f64, sigma_t: f64) -> f64 {
    sigma_t * std::f64::consts::PI * r_eq * r_eq
}

impl Engine {
    /// The force its contacts carry through body `i` now, N: the wall-contact stiffness of
    /// the body times its [`through_squeeze`] (no bond faces: a whole rock has none); 0
    /// before the first evaluation.
    pub fn through_force(&self, i: usize) -> f64 {
        if self.overlap.len() != self.bodies.len() || i >= self.bodies.len() {
            return 0.0;
        }
        let k_v = self.contact_params(i, None).k_v;
        k_v * through_squeeze(self.overlap[i], self.cell_overlap[i], 0.0)
    }

    /// Whether body `i`, a rock travelling whole, is loaded to `fraction` of its splitting
    /// load ([`splitting_load`] at its volume-equivalent radius and the material's tensile
    /// strength): the criterion for swapping it for its bonded cells.
    pub fn whole_swap_due(&self, i: usize, fraction: f64) -> bool {
        let r = self.shapes.shapes[self.bodies.shape[i] as usize].r_eq * self.bodies.scale[i];
        self.through_force(i) >= fraction * splitting_load(r, self.material.tensile_strength)
    }
}

/// The fraction of its splitting load at which a whole rock is swapped for its cells by
/// default. The platen test (tests/whole_rock.rs) measures it: a 24-cell rock swapped at 0.02
/// follows the always-bonded force–displacement curve to within 0.3 % of the peak, at 0.1 within
/// 0.7 %, at 0.4 within 3.1 % (the hull carries its surface cells' contact lever, see
/// [`Engine::register_whole`]; the earlier the swap, the less the one body's single contact
/// stands for the cluster's many).
pub const SWAP_LOAD_FRACTION: f64 = 0.02;
