//! Bodies entering and leaving the engine: rocks placed from templates (their bonds' strengths
//! with the material's Weibull scatter), single bodies, and the removal of bodies with their
//! bonds and contact history (discharge), each with its energy booked in the ledger.

use super::bonds::FaceBond;
use super::contact::keys::{pair_key, wall_key, ContactKey};
use super::engine::Engine;
use super::error::DemError;
use super::state::{retain_by_mask, Motion};
use crate::geom::V3;
use crate::rng::Rng;
use crate::rock::template::FaceBondTemplate;
use crate::rock::RockTemplate;
use nalgebra::UnitQuaternion;

impl Engine {
    /// Place one instance of template `t` (shapes registered at `first_shape`) with its
    /// centroid at `pos`, rotated by `rot`, scaled by `scale`, moving with `vel` (m/s) and
    /// spinning with `angvel` (rad/s). Bond strengths get the material's Weibull scatter from
    /// `rng`. Returns the rock id.
    #[allow(clippy::too_many_arguments)]
    pub fn spawn_rock(
        &mut self,
        t: &RockTemplate,
        first_shape: u32,
        pos: V3,
        rot: UnitQuaternion<f64>,
        scale: f64,
        vel: V3,
        angvel: V3,
        rng: &mut Rng,
    ) -> Result<u32, DemError> {
        if !(scale > 0.0 && scale.is_finite()) {
            return Err(DemError::Invalid(format!(
                "rock scale must be positive, got {scale}"
            )));
        }
        let rock = self.rocks;
        self.rocks += 1;
        let base = self.bodies.len() as u32;
        let rho = self.material.density;
        for (k, c) in t.cells.iter().enumerate() {
            let p = pos + rot * (c.position * scale);
            let idx = self.bodies.push(
                p,
                rot * c.orientation,
                rho * c.volume * scale.powi(3),
                c.principal_inertia * (rho * scale.powi(5)),
                first_shape + k as u32,
                scale,
                rock,
                Motion::Dynamic,
            );
            self.bodies.vel[idx] = vel + angvel.cross(&(p - pos));
            self.bodies.angvel[idx] = angvel;
        }
        self.bond_template(t, base, scale, rng);
        self.admit(base as usize);
        if self.ready {
            // The estimate with the new rock in (an engine prepared empty, as the crusher's,
            // had none until now).
            let (crit, _, _) = self.critical_time_step();
            self.dt_crit = crit;
            if self.dt > crit && !self.config.allow_unstable_dt {
                return Err(DemError::UnstableTimeStep {
                    dt: self.dt,
                    dt_crit: crit,
                });
            }
        }
        Ok(rock)
    }

    /// Bond the cells of template `t`, placed from body `base` on at `scale`, across their
    /// shared faces, with the material's Weibull scatter drawn from `rng` (and weaker faces
    /// between grains, when the material has grains).
    pub(in crate::dem) fn bond_template(
        &mut self,
        t: &RockTemplate,
        base: u32,
        scale: f64,
        rng: &mut Rng,
    ) {
        let grain = t.grains(self.material.cells_per_grain.unwrap_or(1));
        let boundary = self.material.grain_boundary_strength_factor;
        for f in &t.bonds {
            let mut factor = self.strength_scatter(rng);
            if grain[f.i] != grain[f.j] {
                factor *= boundary;
            }
            let (sn, st) = (self.material.tensile_strength, self.material.shear_strength);
            self.add_face_bond(&placed_bond(f, base, scale, sn * factor, st * factor));
        }
    }

    /// One face's strength factor: the material's Weibull scatter about a mean of 1, drawn
    /// from `rng` (1, drawing nothing, without a Weibull modulus).
    fn strength_scatter(&self, rng: &mut Rng) -> f64 {
        match self.material.weibull_modulus {
            Some(m) => rng.weibull(m) / gamma_1p(1.0 / m),
            None => 1.0,
        }
    }

    /// Draw from `rng` what bonding template `t` would draw, and nothing else: a rock
    /// released whole keeps a copy of the stream for its bonds, and the stream goes on as if
    /// the rock had been released bonded (so a run with whole rocks is fed as the run without).
    pub fn skip_bond_draws(&self, t: &RockTemplate, rng: &mut Rng) {
        for _ in &t.bonds {
            self.strength_scatter(rng);
        }
    }

    /// Add a single unbonded body with shape `shape` (already in the table).
    pub fn add_body(
        &mut self,
        shape: u32,
        pos: V3,
        rot: UnitQuaternion<f64>,
        scale: f64,
        motion: Motion,
    ) -> usize {
        let s = &self.shapes.shapes[shape as usize];
        let rho = self.material.density;
        let rock = self.rocks;
        self.rocks += 1;
        let i = self.bodies.push(
            pos,
            rot,
            rho * s.volume * scale.powi(3),
            s.principal_inertia * (rho * scale.powi(5)),
            shape,
            scale,
            rock,
            motion,
        );
        self.admit(i);
        i
    }

    /// Take note of bodies `first..` just added. Before the first step the time step is not
    /// fixed yet and nothing else is needed. After it, their kinetic and gravitational energy
    /// enter the ledger as carried in, and their force until the next evaluation is their
    /// weight (they are placed with relaxed bonds, clear of other bodies).
    pub(in crate::dem) fn admit(&mut self, first: usize) {
        self.pair_list.invalidate();
        self.bond_stage.invalidate();
        if !self.ready {
            return;
        }
        let g = self.config.gravity;
        for i in first..self.bodies.len() {
            if self.bodies.motion[i] == Motion::Dynamic {
                self.bodies.force[i] = g * self.bodies.mass[i];
                self.energy.carried_in += self.bodies.kinetic_energy(i)
                    - self.bodies.mass[i] * g.dot(&self.bodies.pos[i]);
            }
        }
    }

    /// Remove every body whose flag in `remove` is set, with its bonds and contact history
    /// (discharge). Their kinetic and gravitational energy leave the ledger as carried out.
    /// Returns the new index of every old body (`u32::MAX` for a removed one); the order of
    /// the bodies kept does not change.
    pub fn remove_bodies(&mut self, remove: &[bool]) -> Vec<u32> {
        assert_eq!(remove.len(), self.bodies.len(), "one flag per body");
        let g = self.config.gravity;
        for (i, _) in remove.iter().enumerate().filter(|(_, &r)| r) {
            if self.ready && self.bodies.motion[i] == Motion::Dynamic {
                self.energy.carried_in -= self.bodies.kinetic_energy(i)
                    - self.bodies.mass[i] * g.dot(&self.bodies.pos[i]);
            }
        }
        let keep: Vec<bool> = remove.iter().map(|r| !r).collect();
        if self.overlap.len() == keep.len() {
            retain_by_mask(&mut self.overlap, &keep);
        }
        if self.cell_overlap.len() == keep.len() {
            retain_by_mask(&mut self.cell_overlap, &keep);
        }
        let map = self.bodies.retain(&keep);
        self.bonds.retain_bodies(&map);
        self.bonded = (0..self.bonds.face_count())
            .map(|f| {
                let (i, j) = self.bonds.face_bodies[f];
                (pair_key(i.min(j), i.max(j)), f as u32)
            })
            .collect();
        let remap = |key: u64| -> Option<u64> {
            match ContactKey::of(key) {
                ContactKey::Wall(w, i) => {
                    let i = map[i as usize];
                    (i != u32::MAX).then(|| wall_key(w, i))
                }
                ContactKey::Pair(i, j) => {
                    let (i, j) = (map[i as usize], map[j as usize]);
                    (i != u32::MAX && j != u32::MAX).then(|| pair_key(i, j))
                }
            }
        };
        self.contacts = remap_keyed(&self.contacts, remap);
        self.witnesses = remap_keyed(&self.witnesses, remap);
        self.separations = self
            .separations
            .iter()
            .filter_map(|&(k, a, gap)| remap(k).map(|k| (k, a, gap)))
            .collect();
        self.separations.sort_by_key(|c| c.0);
        self.settle.clear();
        self.pair_list.invalidate();
        self.bond_stage.invalidate();
        map
    }
}

/// The face bond of template face `f` between cells placed from body `base` on at `scale`,
/// with node strengths `strength_n` and `strength_t` (Pa).
pub(in crate::dem) fn placed_bond(
    f: &FaceBondTemplate,
    base: u32,
    scale: f64,
    strength_n: f64,
    strength_t: f64,
) -> FaceBond {
    FaceBond {
        i: base + f.i as u32,
        j: base + f.j as u32,
        area: f.area * scale * scale,
        length: (f.l_i + f.l_j) * scale,
        normal_i: f.normal_i,
        normal_j: f.normal_j,
        nodes: f
            .nodes
            .iter()
            .map(|n| (n.anchor_i * scale, n.anchor_j * scale))
            .collect(),
        strength_n,
        strength_t,
    }
}

/// Γ(1 + x) for 0 < x ≤ 1 (Lanczos), used to keep Weibull strengths' mean at the nominal one.
fn gamma_1p(x: f64) -> f64 {
    const G: f64 = 7.0;
    const C: [f64; 9] = [
        0.999_999_999_999_809_9,
        676.520_368_121_885_1,
        -1_259.139_216_722_402_8,
        771.323_428_777_653_1,
        -176.615_029_162_140_6,
        12.507_343_278_686_905,
        -0.138_571_095_265_720_12,
        9.984_369_578_019_572e-6,
        1.505_632_735_149_311_6e-7,
    ];
    let z = x; // Γ(1 + x) = Γ(z + 1) with the Lanczos form for Γ(z + 1).
    let mut a = C[0];
    let t = z + G + 0.5;
    for (k, c) in C.iter().enumerate().skip(1) {
        a += c / (z + k as f64);
    }
    (2.0 * std::f64::consts::PI).sqrt() * t.powf(z + 0.5) * (-t).exp() * a
}

/// The entries of a list of (contact key, vector) whose bodies survive, under their new keys
/// (`remap`), sorted by key again: the tangential springs and the overlap witnesses.
fn remap_keyed(list: &[(u64, V3)], remap: impl Fn(u64) -> Option<u64>) -> Vec<(u64, V3)> {
    let mut out: Vec<(u64, V3)> = list
        .iter()
        .filter_map(|&(k, v)| remap(k).map(|k| (k, v)))
        .collect();
    out.sort_by_key(|c| c.0);
    out
}

#[cfg(test)]
mod tests {
    use super::gamma_1p;

    #[test]
    fn gamma_matches_known_values() {
        assert!((gamma_1p(1.0) - 1.0).abs() < 1e-12);
        assert!((gamma_1p(0.5) - std::f64::consts::PI.sqrt() / 2.0).abs() < 1e-12);
    }
}
