//! The engine: bodies, shapes, bonds, walls and contact history, advanced by
//! [`Engine::step`], which reads as its stages: half kick and drift → broad phase → narrow
//! phase → bond forces → contact forces → half kick → sensors and guard. Each stage is timed
//! into [`StageTimes`], which the benchmarks print.

use super::bond_stage::{BondStage, StageParams};
use super::bondlaw::{law_by_name, BondLaw, BondMaterial};
use super::bonds::{Bonds, FaceBond};
use super::broadphase::VerletList;
use super::contact::keys::pair_key;
use super::contact::stage::Partner;
use super::contact::{restitution, ContactOutput};
use super::energy::{EnergyLedger, FractureAccount};
use super::error::DemError;
use super::integrate;
use super::material::Material;
use super::pool::{run_in_pool, SERIAL_BELOW};
use super::shapes::{Shape, ShapeTable};
use super::state::{Bodies, Motion};
use super::timestep::{critical_time_step, Limit};
use super::walls::Wall;
use crate::geom::{M3, V3};
use crate::rock::RockTemplate;
use std::collections::HashMap;
use std::time::Instant;

/// Settings of the engine.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct EngineConfig {
    /// Fixed time step, s; `None` runs at `safety` × the critical estimate.
    pub dt: Option<f64>,
    /// Fraction of the critical time step used when `dt` is `None`; above 1 it is refused
    /// unless `allow_unstable_dt` is set.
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
    /// Accept a `dt` or a `safety` above the critical estimate (only for testing the runtime
    /// guard: no scene, CLI flag or FMU parameter sets it).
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
    /// Contact evaluations, over the run, of a pair one of whose cells was (nearly) inside
    /// the other ([`super::contact::narrow::NESTED_RATIO`]): a sign of overlaps too deep for
    /// the contact law, whose energy there is a Winkler estimate.
    #[serde(default)]
    pub nested_contacts: u64,
    #[serde(skip, default = "unlinked_law")]
    pub(in crate::dem) law: &'static dyn BondLaw,
    pub(in crate::dem) bond_material: BondMaterial,
    pub(in crate::dem) zeta: f64,
    pub(in crate::dem) contacts: Vec<(u64, V3)>,
    pub(in crate::dem) settle: Vec<(usize, Partner, V3, ContactOutput)>,
    pub(in crate::dem) separations: Vec<(u64, V3, f64)>,
    /// Each body pair's overlap centroid at the last evaluation (m), sorted by key: a point
    /// that proves the pair still overlaps while it lies inside both. Only a shortcut to the
    /// same answer, so it is not saved with a checkpoint.
    #[serde(skip)]
    pub(in crate::dem) witnesses: Vec<(u64, V3)>,
    pub(in crate::dem) pair_list: VerletList,
    /// The Verlet list's pairs not joined by a face, and those joined by one (with the face),
    /// split when the list is rebuilt.
    pub(in crate::dem) free_pairs: Vec<(u32, u32)>,
    pub(in crate::dem) bonded_pairs: Vec<(u32, u32, u32)>,
    pub(in crate::dem) bond_stage: BondStage,
    pub(in crate::dem) bonded: HashMap<u64, u32>,
    pub(in crate::dem) dt: f64,
    #[serde(with = "crate::io::json_float")]
    pub(in crate::dem) dt_crit: f64,
    pub(in crate::dem) ready: bool,
    pub(in crate::dem) potential_ref: f64,
    pub(in crate::dem) rocks: u32,
}

/// Placeholder law of a freshly deserialized engine, replaced by [`Engine::relink_law`].
fn unlinked_law() -> &'static dyn BondLaw {
    super::bondlaw::LAWS[0].law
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
            nested_contacts: 0,
            law,
            bond_material,
            zeta,
            contacts: Vec::new(),
            settle: Vec::new(),
            separations: Vec::new(),
            witnesses: Vec::new(),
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
        self.witnesses.clear();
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
                let dt = self.config.safety * crit;
                // The runtime energy guard does not catch every step in 1–4× the estimate
                // (the stability atlas: runs at 2–3× end with 5–53 % of their energy made up
                // and no message), so a safety above 1 is refused as a fixed step above the
                // estimate is.
                if self.config.safety > 1.0 && !self.config.allow_unstable_dt {
                    return Err(DemError::UnstableTimeStep { dt, dt_crit: crit });
                }
                dt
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

    pub(in crate::dem) fn potential_raw(&self) -> f64 {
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
    pub(in crate::dem) fn compute_forces(&mut self) -> Result<(), DemError> {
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
}
