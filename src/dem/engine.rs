//! The engine: bodies, shapes, bonds, walls and contact history, advanced by
//! [`Engine::step`], which reads as its stages: half kick and drift → broad phase → narrow
//! phase → bond forces → contact forces → half kick → sensors and guard. Each stage is timed
//! into [`StageTimes`], which the benchmarks print.

use super::bond_stage::{BondStage, StageParams};
use super::bondlaw::{law_by_name, BondLaw, BondMaterial};
use super::bonds::{Bonds, FaceBond};
use super::broadphase::VerletList;
use super::contact::narrow::{separating_axis, Placed};
use super::contact::{
    contact_force, narrow, restitution, ContactGeometry, ContactOutput, ContactParams, WorldPoly,
};
use super::energy::{EnergyLedger, FractureAccount};
use super::error::DemError;
use super::integrate;
use super::material::Material;
use super::shapes::{Shape, ShapeTable};
use super::state::{retain_by_mask, Bodies, Motion};
use super::timestep::{critical_time_step, Limit};
use super::walls::Wall;
use crate::geom::{M3, V3};
use crate::rng::Rng;
use crate::rock::RockTemplate;
use nalgebra::UnitQuaternion;
use rayon::prelude::*;
use std::collections::HashMap;
use std::time::Instant;

/// Settings of the engine.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct EngineConfig {
    /// Fixed time step, s; `None` runs at `safety` × the critical estimate.
    pub dt: Option<f64>,
    /// Fraction of the critical time step used when `dt` is `None`.
    pub safety: f64,
    /// Gravitational acceleration, m/s².
    pub gravity: V3,
    /// Bond law name (see [`super::bondlaw::LAWS`]).
    pub law: String,
    /// Relative energy gain that counts as an instability. Velocity Verlet's energy error is
    /// bounded: the shadow energy of the stiffest mode differs from the true one by up to
    /// (ω dt)²/2 of that mode's energy (½ at the default safety 0.5, seen when a load is
    /// suddenly applied to a rock at rest), whereas an unstable step grows without bound. A
    /// gain of half the run's energy scale separates the two.
    pub energy_tolerance: f64,
    /// Accept a `dt` above the critical estimate (only for testing the runtime guard).
    pub allow_unstable_dt: bool,
}

impl Default for EngineConfig {
    fn default() -> Self {
        EngineConfig {
            dt: None,
            safety: 0.5,
            gravity: V3::new(0.0, 0.0, -9.81),
            law: "linear-softening".into(),
            energy_tolerance: 0.5,
            allow_unstable_dt: false,
        }
    }
}

/// Wall-clock seconds spent in each stage since the engine was made.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct StageTimes {
    /// Integration (both half kicks and the drift), s.
    pub integrate: f64,
    /// Broad phase, s.
    pub broad: f64,
    /// Narrow phase and contact law, s.
    pub contacts: f64,
    /// Bond kinematics and laws, s.
    pub bonds: f64,
    /// Sensors, energy ledger and guard, s.
    pub guard: f64,
}

/// Mean distance from a Voronoi cell's centroid to a shared face over its volume-equivalent
/// radius (measured on relaxed tessellations: (l_i + l_j)/(r_i + r_j) averages 0.956, 0.970 and
/// 0.974 for 50, 200 and 800 cells; the test `lever_ratio_matches_tessellated_cells` keeps it).
pub const LEVER_RATIO: f64 = 0.96;

/// What a contact's body `a` touches.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
enum Partner {
    Body(usize),
    Wall(usize),
}

/// Key of a body–body contact (i < j) in the contact history.
pub fn pair_key(i: u32, j: u32) -> u64 {
    ((i as u64) << 32) | j as u64
}
/// Key of body i's contact with wall w in the contact history (top bit set).
pub fn wall_key(w: usize, i: u32) -> u64 {
    (1u64 << 63) | ((w as u64) << 32) | i as u64
}

/// Who a contact-history key joins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactKey {
    /// Bodies i < j.
    Pair(u32, u32),
    /// Wall w and body i.
    Wall(usize, u32),
}

impl ContactKey {
    /// Decode a key of [`pair_key`] or [`wall_key`].
    pub fn of(key: u64) -> Self {
        if key >> 63 == 1 {
            ContactKey::Wall(((key >> 32) & 0x7fff_ffff) as usize, key as u32)
        } else {
            ContactKey::Pair((key >> 32) as u32, key as u32)
        }
    }
}

/// The DEM engine. It serializes completely but for the bond law, which keeps no state of its
/// own (its history is in the node states): a deserialized engine takes its law from the
/// registry by name ([`Engine::relink_law`]). A clone is a deep copy: every array, history and
/// counter, so that the copy steps on bit-identically.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct Engine {
    /// Body state.
    pub bodies: Bodies,
    /// Cell shapes.
    pub shapes: ShapeTable,
    /// Bond nodes and faces.
    pub bonds: Bonds,
    /// Analytic walls.
    pub walls: Vec<Wall>,
    /// The rock material.
    pub material: Material,
    /// Settings.
    pub config: EngineConfig,
    /// Energies of the run.
    pub energy: EnergyLedger,
    /// Fracture energy owed and spent by the nodes the laws broke (CPU steps only).
    #[serde(default)]
    pub fracture: FractureAccount,
    /// Stage timers.
    pub times: StageTimes,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub steps: u64,
    /// Contacts active after the last step.
    pub active_contacts: usize,
    /// Overlap volume of each body's contacts (bodies and walls) at the last evaluation, m³.
    pub overlap: Vec<f64>,
    /// The part of `overlap` with other bodies (the rest is with walls), m³.
    #[serde(default)]
    pub cell_overlap: Vec<f64>,
    #[serde(skip, default = "unlinked_law")]
    law: &'static dyn BondLaw,
    bond_material: BondMaterial,
    zeta: f64,
    contacts: Vec<(u64, V3)>,
    settle: Vec<(usize, Partner, V3, ContactOutput)>,
    separations: Vec<(u64, V3, f64)>,
    pair_list: VerletList,
    /// The Verlet list's pairs not joined by a face, and those joined by one (with the face),
    /// split when the list is rebuilt.
    free_pairs: Vec<(u32, u32)>,
    bonded_pairs: Vec<(u32, u32, u32)>,
    bond_stage: BondStage,
    bonded: HashMap<u64, u32>,
    dt: f64,
    #[serde(with = "crate::io::json_float")]
    dt_crit: f64,
    ready: bool,
    potential_ref: f64,
    rocks: u32,
}

/// Placeholder law of a freshly deserialized engine, replaced by [`Engine::relink_law`].
fn unlinked_law() -> &'static dyn BondLaw {
    super::bondlaw::LAWS[0].law
}

/// Below this many bodies a step runs on one thread.
pub const SERIAL_BELOW: usize = 400;

/// Run `f` inside a thread pool (here, when already inside one): a `small` scene's on the
/// calling thread's own one-thread pool, a large one's on a worker of the global pool, the
/// caller asleep until it is done. Each calling thread has its own small pool, so small
/// engines stepped from different threads (tests, FMU instances) do not queue on one; without
/// a thread to start, `f` runs here. A loop of steps run this way starts each step's parallel
/// loops from inside the pool (no hand-over per loop), and its serial parts do not share the
/// cores with the pool's spinning workers.
pub fn run_in_pool<R: Send>(small: bool, f: impl FnOnce() -> R + Send) -> R {
    thread_local! {
        static POOL: Option<rayon::ThreadPool> =
            rayon::ThreadPoolBuilder::new().num_threads(1).build().ok();
    }
    if rayon::current_thread_index().is_some() {
        return f();
    }
    if !small {
        return rayon::scope(|_| f());
    }
    POOL.with(|p| match p {
        Some(pool) => pool.install(f),
        None => f(),
    })
}

impl Engine {
    /// Take the bond law named in the settings from the registry (after deserializing).
    pub fn relink_law(&mut self) -> Result<(), DemError> {
        self.law = law_by_name(&self.config.law).map_err(DemError::Invalid)?;
        Ok(())
    }

    /// An empty engine for `material`.
    pub fn new(material: Material, config: EngineConfig) -> Result<Self, DemError> {
        material.validate()?;
        if !(config.safety > 0.0 && config.safety.is_finite()) {
            return Err(DemError::Invalid(format!(
                "time-step safety fraction must be positive, got {}",
                config.safety
            )));
        }
        if let Some(dt) = config.dt {
            if !(dt > 0.0 && dt.is_finite()) {
                return Err(DemError::Invalid(format!(
                    "time step must be positive, got {dt}"
                )));
            }
        }
        let law = law_by_name(&config.law).map_err(DemError::Invalid)?;
        let (k_n, k_t) = material.bond_stiffness();
        let bond_material = BondMaterial {
            k_n,
            k_t,
            g_i: material.fracture_energy_i,
            g_ii: material.g_ii(),
            viscosity: material.viscosity,
            friction_tan: material.bond_friction_tan(),
            fracture_viscosity: material.fracture_viscosity,
        };
        let zeta = restitution::damping_ratio_for(material.restitution);
        Ok(Engine {
            bodies: Bodies::default(),
            shapes: ShapeTable::default(),
            bonds: Bonds::default(),
            walls: Vec::new(),
            material,
            config,
            energy: EnergyLedger::default(),
            fracture: FractureAccount::default(),
            times: StageTimes::default(),
            time: 0.0,
            steps: 0,
            active_contacts: 0,
            overlap: Vec::new(),
            cell_overlap: Vec::new(),
            law,
            bond_material,
            zeta,
            contacts: Vec::new(),
            settle: Vec::new(),
            separations: Vec::new(),
            pair_list: VerletList::default(),
            free_pairs: Vec::new(),
            bonded_pairs: Vec::new(),
            bond_stage: BondStage::default(),
            bonded: HashMap::new(),
            dt: 0.0,
            dt_crit: 0.0,
            ready: false,
            potential_ref: 0.0,
            rocks: 0,
        })
    }

    /// The bond material derived from the rock material.
    pub fn bond_material(&self) -> BondMaterial {
        self.bond_material
    }

    /// The bond law in use.
    pub fn law_name(&self) -> &'static str {
        self.law.name()
    }

    /// Add a template's cell shapes to the shape table; returns the index of its first shape.
    pub fn register_template(&mut self, t: &RockTemplate) -> u32 {
        let first = self.shapes.shapes.len() as u32;
        for c in &t.cells {
            self.shapes.add(Shape::new(c.shape.clone()));
        }
        first
    }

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
        let weibull = self.material.weibull_modulus;
        let grain = t.grains(self.material.cells_per_grain.unwrap_or(1));
        let boundary = self.material.grain_boundary_strength_factor;
        for f in &t.bonds {
            let mut factor = match weibull {
                Some(m) => rng.weibull(m) / gamma_1p(1.0 / m),
                None => 1.0,
            };
            if grain[f.i] != grain[f.j] {
                factor *= boundary;
            }
            let (i, j) = (base + f.i as u32, base + f.j as u32);
            self.add_face_bond(&FaceBond {
                i,
                j,
                area: f.area * scale * scale,
                length: (f.l_i + f.l_j) * scale,
                normal_i: f.normal_i,
                normal_j: f.normal_j,
                nodes: f
                    .nodes
                    .iter()
                    .map(|n| (n.anchor_i * scale, n.anchor_j * scale))
                    .collect(),
                strength_n: self.material.tensile_strength * factor,
                strength_t: self.material.shear_strength * factor,
            });
        }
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
    fn admit(&mut self, first: usize) {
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
        self.contacts = self
            .contacts
            .iter()
            .filter_map(|&(k, xi)| remap(k).map(|k| (k, xi)))
            .collect();
        self.contacts.sort_by_key(|c| c.0);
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

    /// Whether the time step is fixed and the first forces evaluated ([`Engine::prepare`]).
    pub fn is_ready(&self) -> bool {
        self.ready
    }

    /// The tangential contact springs carried to the next step: (key of [`pair_key`] or
    /// [`wall_key`], spring force on the second partner (on the body for a wall), N), sorted.
    pub fn contact_history(&self) -> &[(u64, V3)] {
        &self.contacts
    }

    /// Take contact history and overlaps from another stepper (the device): `contacts` as
    /// [`Engine::contact_history`] gives them, `overlap` one volume per body and
    /// `cell_overlap` its part with other bodies (m³). Cached separations and pair lists are
    /// dropped, the bond stage's caches refreshed.
    pub fn adopt_contacts(
        &mut self,
        mut contacts: Vec<(u64, V3)>,
        overlap: Vec<f64>,
        cell_overlap: Vec<f64>,
    ) {
        contacts.sort_by_key(|c| c.0);
        self.contacts = contacts;
        self.overlap = overlap;
        self.cell_overlap = cell_overlap;
        self.separations.clear();
        self.settle.clear();
        self.pair_list.invalidate();
        self.bond_stage.invalidate();
    }

    /// Add a face bond between two bodies.
    pub fn add_face_bond(&mut self, f: &FaceBond) {
        let key = pair_key(f.i.min(f.j), f.i.max(f.j));
        self.bonded.insert(key, self.bonds.face_count() as u32);
        self.bonds.add_face(f);
        self.pair_list.invalidate();
        self.bond_stage.invalidate();
    }

    /// Add a wall; returns its index.
    pub fn add_wall(&mut self, w: Wall) -> usize {
        self.walls.push(w);
        self.walls.len() - 1
    }

    /// The time step in use (s); fixed at the first step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The estimated critical time step (s).
    pub fn dt_crit(&self) -> f64 {
        self.dt_crit
    }

    /// Contact normal material stiffness s·k_n, Pa.
    fn contact_modulus(&self) -> f64 {
        self.bond_material.k_n * self.material.contact_stiffness_scale
    }

    /// Estimate the critical step, the body setting it and the mechanism.
    pub fn critical_time_step(&self) -> (f64, usize, Limit) {
        critical_time_step(
            &self.bodies,
            &self.bonds,
            &self.shapes,
            &self.bond_material,
            self.contact_modulus(),
        )
    }

    /// Fix the time step and evaluate the initial forces. Called by the first [`Engine::step`];
    /// call it yourself to learn `dt` or to get the step-size error early.
    pub fn prepare(&mut self) -> Result<(), DemError> {
        let (crit, _, _) = self.critical_time_step();
        self.dt_crit = crit;
        self.dt = match self.config.dt {
            Some(dt) => {
                if dt > crit && !self.config.allow_unstable_dt {
                    return Err(DemError::UnstableTimeStep { dt, dt_crit: crit });
                }
                dt
            }
            None => {
                if !crit.is_finite() {
                    return Err(DemError::Invalid(
                        "no dynamic bodies: cannot choose a time step".into(),
                    ));
                }
                self.config.safety * crit
            }
        };
        self.compute_forces()?;
        self.potential_ref = self.potential_raw();
        self.energy.kinetic = self.kinetic();
        self.energy.potential = 0.0;
        self.energy.initial = self.energy.balance();
        self.energy.update_scale();
        self.ready = true;
        Ok(())
    }

    /// Advance by one time step. Scenes with fewer than [`SERIAL_BELOW`] bodies step on a
    /// one-thread pool of the calling thread's own (see [`run_in_pool`]): waking a pool of
    /// several threads costs more than it saves there (results are the same either way);
    /// larger ones on a worker of the global pool. Callers that take many steps run their
    /// loop inside the pool ([`Engine::run_steps`], [`Engine::run_until`] do), which saves
    /// the hand-over per step.
    pub fn step(&mut self) -> Result<(), DemError> {
        run_in_pool(self.bodies.len() < SERIAL_BELOW, || self.step_here())
    }

    fn step_here(&mut self) -> Result<(), DemError> {
        if !self.ready {
            self.prepare()?;
        }
        let dt = self.dt;
        let t0 = Instant::now();
        // Prescribed motion holds its velocity over the step, so the work it puts in is
        // v · ½(F_start + F_end) dt (with the velocity the caller set for this step).
        let power_start = self.external_power_now();
        integrate::kick(&mut self.bodies, 0.5 * dt);
        integrate::drift(&mut self.bodies, dt);
        for w in &mut self.walls {
            w.advance(dt);
        }
        if let Some((body, quantity)) = integrate::first_non_finite(&self.bodies) {
            return Err(DemError::NonFinite {
                body,
                quantity,
                step: self.steps,
            });
        }
        self.times.integrate += t0.elapsed().as_secs_f64();
        self.compute_forces()?;
        let t1 = Instant::now();
        integrate::kick(&mut self.bodies, 0.5 * dt);
        self.times.integrate += t1.elapsed().as_secs_f64();
        let t2 = Instant::now();
        self.settle_contacts();
        self.settle_bond_damping();
        self.time += dt;
        self.steps += 1;
        self.energy.external_work += 0.5 * (power_start + self.external_power_now()) * dt;
        self.energy.kinetic = self.kinetic();
        self.energy.potential = self.potential_raw() - self.potential_ref;
        self.energy.update_scale();
        let r = self.guard();
        self.times.guard += t2.elapsed().as_secs_f64();
        r
    }

    /// Take `n` steps.
    pub fn run_steps(&mut self, n: u64) -> Result<(), DemError> {
        run_in_pool(self.bodies.len() < SERIAL_BELOW, || {
            for _ in 0..n {
                self.step()?;
            }
            Ok(())
        })
    }

    /// Step until the simulated time reaches `t` (s).
    pub fn run_until(&mut self, t: f64) -> Result<(), DemError> {
        if !self.ready {
            self.prepare()?;
        }
        run_in_pool(self.bodies.len() < SERIAL_BELOW, || {
            while self.time + 0.5 * self.dt < t {
                self.step()?;
            }
            Ok(())
        })
    }

    fn guard(&self) -> Result<(), DemError> {
        if let Some((body, quantity)) = integrate::first_non_finite(&self.bodies) {
            return Err(DemError::NonFinite {
                body,
                quantity,
                step: self.steps,
            });
        }
        let gain = self.energy.gain();
        let floor = 1e-9 * self.bodies.len() as f64;
        let scale = self.energy.scale + floor;
        if !gain.is_finite() || gain > self.config.energy_tolerance * scale {
            let body = (0..self.bodies.len())
                .filter(|&i| self.bodies.motion[i] == Motion::Dynamic)
                .max_by(|&a, &b| {
                    self.bodies
                        .kinetic_energy(a)
                        .total_cmp(&self.bodies.kinetic_energy(b))
                })
                .unwrap_or(0);
            return Err(DemError::EnergyGrowth {
                body,
                gain_j: gain,
                reference_j: scale,
                step: self.steps,
                dt: self.dt,
                dt_crit: self.dt_crit,
            });
        }
        Ok(())
    }

    /// Kinetic energy of the dynamic bodies, J.
    pub fn kinetic(&self) -> f64 {
        (0..self.bodies.len())
            .filter(|&i| self.bodies.motion[i] == Motion::Dynamic)
            .map(|i| self.bodies.kinetic_energy(i))
            .sum()
    }

    fn potential_raw(&self) -> f64 {
        let g = self.config.gravity;
        (0..self.bodies.len())
            .filter(|&i| self.bodies.motion[i] == Motion::Dynamic)
            .map(|i| -self.bodies.mass[i] * g.dot(&self.bodies.pos[i]))
            .sum()
    }

    /// Power put in by kinematic bodies and moving walls at the last evaluation, W.
    fn external_power_now(&self) -> f64 {
        let b = &self.bodies;
        let mut p = 0.0;
        for i in 0..b.len() {
            if b.motion[i] == Motion::Kinematic {
                p -= b.force[i].dot(&b.vel[i]) + b.torque[i].dot(&b.angvel[i]);
            }
        }
        for w in &self.walls {
            p += w.power;
        }
        p
    }

    /// Evaluate all forces and torques at the present positions (and half-step velocities).
    fn compute_forces(&mut self) -> Result<(), DemError> {
        let n = self.bodies.len();
        let g = self.config.gravity;
        for i in 0..n {
            self.bodies.force[i] = if self.bodies.motion[i] == Motion::Dynamic {
                g * self.bodies.mass[i]
            } else {
                V3::zeros()
            };
            self.bodies.torque[i] = V3::zeros();
        }
        let rot = self.bodies.rotations();
        // Candidates first, so that a face failing in this step's bond stage hands over to
        // contact in the next step, never carrying load twice.
        let t0 = Instant::now();
        let pairs = self.candidate_pairs();
        let t1 = Instant::now();
        self.times.broad += (t1 - t0).as_secs_f64();
        self.bond_forces(&rot);
        let t2 = Instant::now();
        self.times.bonds += (t2 - t1).as_secs_f64();
        self.contact_forces(&rot, &pairs);
        self.times.contacts += t2.elapsed().as_secs_f64();
        for i in 0..n {
            if !(self.bodies.force[i].iter().all(|x| x.is_finite())
                && self.bodies.torque[i].iter().all(|x| x.is_finite()))
            {
                return Err(DemError::NonFinite {
                    body: i,
                    quantity: "force",
                    step: self.steps,
                });
            }
        }
        Ok(())
    }

    /// Bond stage (see [`super::bond_stage`]).
    fn bond_forces(&mut self, rot: &[M3]) {
        let p = StageParams {
            damping_ratio: self.material.bond_damping_ratio,
            friction: self.material.friction,
            dt: self.dt,
        };
        let t = self.bond_stage.run(
            &mut self.bodies,
            &mut self.bonds,
            rot,
            self.law,
            &self.bond_material,
            &p,
        );
        self.energy.bond_elastic = t.elastic;
        self.energy.bond_dissipated += t.dissipated;
        self.fracture.add(&t.fracture);
    }

    /// Book the energy the bond dashpots dissipated this step, with full-step velocities.
    fn settle_bond_damping(&mut self) {
        if self.material.bond_damping_ratio > 0.0 {
            self.energy.damping_dissipated +=
                self.bond_stage.settle(&self.bodies, &self.bonds, self.dt);
        }
    }

    /// Broad phase: pairs whose bounding spheres overlap and that may touch (not both
    /// non-dynamic, not joined by a face that still acts as a bond or a closed crack). A
    /// Verlet list with a skin of a tenth of the largest radius is rebuilt only when some body
    /// has moved half the skin.
    fn candidate_pairs(&mut self) -> Vec<(u32, u32)> {
        let b = &self.bodies;
        let radius: Vec<f64> = (0..b.len())
            .map(|i| self.shapes.shapes[b.shape[i] as usize].radius * b.scale[i])
            .collect();
        let skin = 0.1 * radius.iter().cloned().fold(0.0, f64::max);
        if self.pair_list.update(&b.pos, &radius, skin) {
            self.free_pairs.clear();
            self.bonded_pairs.clear();
            for &(i, j) in self.pair_list.pairs() {
                match self.bonded.get(&pair_key(i, j)) {
                    Some(&f) => self.bonded_pairs.push((i, j, f)),
                    None => self.free_pairs.push((i, j)),
                }
            }
        }
        let may_touch = |i: u32, j: u32| {
            let (iu, ju) = (i as usize, j as usize);
            if b.motion[iu] != Motion::Dynamic && b.motion[ju] != Motion::Dynamic {
                return false;
            }
            let r = radius[iu] + radius[ju];
            (b.pos[iu] - b.pos[ju]).norm_squared() <= r * r
        };
        let free = self
            .free_pairs
            .iter()
            .copied()
            .filter(|&(i, j)| may_touch(i, j));
        // A face that still acts as a bond or a closed crack keeps its pair out of contact.
        let open: Vec<(u32, u32)> = self
            .bonded_pairs
            .iter()
            .filter(|&&(i, j, f)| self.bonds.face_contact[f as usize] && may_touch(i, j))
            .map(|&(i, j, _)| (i, j))
            .collect();
        if open.is_empty() {
            return free.collect();
        }
        // Both lists are in the Verlet list's (sorted) order: merge them.
        let mut out: Vec<(u32, u32)> = free.chain(open).collect();
        out.sort_unstable();
        out
    }

    /// Parameters of the pair (a, b); `b = None` for a wall. The normal stiffness is that of
    /// the bond the two cells would have across a face, k_v = s·k_n / (l_a + l_b), with the
    /// lever l = LEVER_RATIO × the cell's volume-equivalent radius (only l_a against a rigid
    /// wall) and s the material's contact stiffness scale. It is constant for a pair, so the
    /// wall spring stays exactly conservative, and a face that fails in compression hands its
    /// load to contact with nearly the bond's own stiffness.
    fn contact_params(&self, a: usize, b: Option<usize>) -> ContactParams {
        let bo = &self.bodies;
        let lever =
            |i: usize| LEVER_RATIO * self.shapes.shapes[bo.shape[i] as usize].r_eq * bo.scale[i];
        let radius = |i: usize| self.shapes.shapes[bo.shape[i] as usize].r_eq * bo.scale[i];
        let (l, m_eff, r_ref) = match b {
            Some(b) => (
                lever(a) + lever(b),
                bo.effective_mass(a, b),
                2.0 * radius(a) * radius(b) / (radius(a) + radius(b)),
            ),
            None => (lever(a), bo.mass[a], radius(a)),
        };
        let nu = self.material.poisson_ratio;
        let k_v = self.material.contact_stiffness_scale * self.bond_material.k_n / l;
        ContactParams {
            k_v,
            zeta: self.zeta,
            k_t: 2.0 * (1.0 - nu) / (2.0 - nu) * k_v * std::f64::consts::PI * r_ref * r_ref,
            friction: self.material.friction,
            m_eff,
        }
    }

    /// Narrow phase and contact law for body pairs and wall contacts, then the forces.
    fn contact_forces(&mut self, rot: &[M3], pairs: &[(u32, u32)]) {
        let dt = self.dt;
        let b = &self.bodies;
        let old = &self.contacts;
        let history = |key: u64| match old.binary_search_by_key(&key, |c| c.0) {
            Ok(k) => old[k].1,
            Err(_) => V3::zeros(),
        };
        let world = |i: usize| {
            WorldPoly::new(
                &self.shapes.shapes[b.shape[i] as usize],
                &b.pos[i],
                &rot[i],
                b.scale[i],
            )
        };
        let vel_at = |i: usize, p: &V3| b.vel[i] + b.angvel[i].cross(&(p - b.pos[i]));
        // Boxed: most candidates do not touch, and the outcome lists stay small.
        type Hit = Box<(
            u64,
            usize,
            Option<usize>,
            ContactGeometry,
            ContactOutput,
            V3,
        )>;
        let seps = &self.separations;
        let placed = |i: usize| Placed {
            shape: &self.shapes.shapes[b.shape[i] as usize],
            pos: b.pos[i],
            rot: rot[i],
            scale: b.scale[i],
        };
        type Outcome = (Option<Hit>, Option<(u64, V3, f64)>);
        // Where each candidate's last separation proof sits (both lists are sorted by key).
        let mut proof_at = Vec::with_capacity(pairs.len());
        let mut k = 0;
        for &(i, j) in pairs {
            let key = pair_key(i, j);
            while k < seps.len() && seps[k].0 < key {
                k += 1;
            }
            proof_at.push(if k < seps.len() && seps[k].0 == key {
                k as u32
            } else {
                u32::MAX
            });
        }
        let outcomes: Vec<Outcome> = pairs
            .par_iter()
            .zip(&proof_at)
            .map(|(&(i, j), &at)| {
                let (iu, ju) = (i as usize, j as usize);
                let key = pair_key(i, j);
                // A pair proven apart keeps its proof while the gap outlasts how far any point
                // of either cell can have moved towards the other.
                let reach = dt
                    * ((b.vel[ju] - b.vel[iu]).norm()
                        + b.angvel[iu].norm() * placed(iu).radius()
                        + b.angvel[ju].norm() * placed(ju).radius());
                let last = (at != u32::MAX).then(|| seps[at as usize]);
                if let Some((_, axis, gap)) = last {
                    if gap > reach {
                        return (None, Some((key, axis, gap - reach)));
                    }
                }
                if let Some((axis, gap)) =
                    separating_axis(&placed(iu), &placed(ju), last.map(|l| l.1))
                {
                    return (None, Some((key, axis, gap)));
                }
                let Some(g) = narrow::poly_poly(&world(iu), &world(ju)) else {
                    return (None, None);
                };
                let mut ft = history(key);
                let v_rel = vel_at(ju, &g.point) - vel_at(iu, &g.point);
                let out =
                    contact_force(&g, &self.contact_params(iu, Some(ju)), &v_rel, &mut ft, dt);
                (Some(Box::new((key, iu, Some(ju), g, out, ft))), None)
            })
            .collect();
        let mut separations = Vec::new();
        let mut body_hits: Vec<Option<Hit>> = Vec::with_capacity(outcomes.len());
        for (hit, sep) in outcomes {
            body_hits.push(hit);
            if let Some(s) = sep {
                separations.push(s);
            }
        }
        self.separations = separations;
        let b = &self.bodies;
        let mut wall_hits: Vec<Option<Hit>> = Vec::new();
        for (w, wall) in self.walls.iter().enumerate() {
            let hits: Vec<Option<Hit>> = (0..b.len())
                .into_par_iter()
                .map(|i| {
                    if b.motion[i] != Motion::Dynamic {
                        return None;
                    }
                    let r = self.shapes.shapes[b.shape[i] as usize].radius * b.scale[i];
                    let (point, normal, d) = wall.tangent_plane(&b.pos[i]);
                    if d > r {
                        return None;
                    }
                    let g = narrow::poly_halfspace(&world(i), &point, &normal)?;
                    let key = wall_key(w, i as u32);
                    let mut ft = history(key);
                    let v_rel = vel_at(i, &g.point) - wall.velocity_at(&g.point);
                    let out = contact_force(&g, &self.contact_params(i, None), &v_rel, &mut ft, dt);
                    Some(Box::new((key, i, None, g, out, ft)))
                })
                .collect();
            wall_hits.extend(hits);
        }
        let mut contacts = Vec::new();
        let mut settle = Vec::new();
        let mut elastic = 0.0;
        let mut wall_force = vec![V3::zeros(); self.walls.len()];
        let mut wall_torque = vec![V3::zeros(); self.walls.len()];
        let mut wall_power = vec![0.0; self.walls.len()];
        let mut wall_normal = vec![0.0; self.walls.len()];
        let mut overlap = vec![0.0; self.bodies.len()];
        let mut cell_overlap = vec![0.0; self.bodies.len()];
        for hit in body_hits.into_iter().chain(wall_hits).flatten() {
            let (key, a, bb, g, out, xi) = *hit;
            match bb {
                Some(bj) => {
                    self.bodies.force[bj] += out.force;
                    self.bodies.force[a] -= out.force;
                    let arm_j = g.point - self.bodies.pos[bj];
                    let arm_a = g.point - self.bodies.pos[a];
                    self.bodies.torque[bj] += arm_j.cross(&out.force);
                    self.bodies.torque[a] -= arm_a.cross(&out.force);
                }
                None => {
                    let w = ((key >> 32) & 0x7fff_ffff) as usize;
                    self.bodies.force[a] += out.force;
                    let arm = g.point - self.bodies.pos[a];
                    self.bodies.torque[a] += arm.cross(&out.force);
                    wall_force[w] -= out.force;
                    let wall = &self.walls[w];
                    wall_torque[w] -= (g.point - wall.origin).cross(&out.force);
                    wall_power[w] += out.force.dot(&wall.velocity_at(&g.point));
                    wall_normal[w] += out.force.dot(&g.normal);
                }
            }
            elastic += out.elastic;
            overlap[a] += g.volume;
            if let Some(j) = bb {
                overlap[j] += g.volume;
                cell_overlap[a] += g.volume;
                cell_overlap[j] += g.volume;
            }
            let partner = match bb {
                Some(j) => Partner::Body(j),
                None => Partner::Wall(((key >> 32) & 0x7fff_ffff) as usize),
            };
            settle.push((a, partner, g.point, out));
            contacts.push((key, xi));
        }
        for (w, wall) in self.walls.iter_mut().enumerate() {
            wall.force = wall_force[w];
            wall.torque = wall_torque[w];
            wall.power = wall_power[w];
            wall.normal_force = wall_normal[w];
        }
        self.active_contacts = contacts.len();
        self.overlap = overlap;
        self.cell_overlap = cell_overlap;
        self.energy.contact_elastic = elastic;
        self.contacts = contacts;
        self.settle = settle;
    }

    /// Book the energy the contacts of this step dissipated, with the full-step velocities.
    fn settle_contacts(&mut self) {
        let b = &self.bodies;
        let vel_at = |i: usize, p: &V3| b.vel[i] + b.angvel[i].cross(&(p - b.pos[i]));
        let mut d = 0.0;
        for (a, partner, point, out) in &self.settle {
            let v_rel = match partner {
                Partner::Body(j) => vel_at(*j, point) - vel_at(*a, point),
                Partner::Wall(w) => vel_at(*a, point) - self.walls[*w].velocity_at(point),
            };
            d += out.dissipated(&v_rel, self.dt);
        }
        self.energy.contact_dissipated += d;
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

#[cfg(test)]
mod tests {
    use super::gamma_1p;

    #[test]
    fn gamma_matches_known_values() {
        assert!((gamma_1p(1.0) - 1.0).abs() < 1e-12);
        assert!((gamma_1p(0.5) - std::f64::consts::PI.sqrt() / 2.0).abs() < 1e-12);
    }
}
