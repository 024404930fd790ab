//! The crusher simulation: the DEM engine inside the machine, with feed, discharge and the
//! revolution-averaged responses. This is the one API the CLI and the FMU use: build from a
//! scene, set the three inputs (each checked), advance to a time, read the outputs.

use super::backend::Backend;
use super::discharge::{crumbling, discharge, take_as_fines, Bounds, Crumbling, Product};
use super::feed::{Feeder, Library};
use super::machine::{Machine, Spin};
use super::psd::{passing, percentile};
use super::resolution::{Refinement, Resolution};
use super::scene::Scene;
use super::sensors::{Revolution, Sensors, WindowEnd};
use crate::dem::pool::{run_in_pool, SERIAL_BELOW};
use crate::dem::{Engine, EngineConfig, Motion};
use crate::geom::V3;
use crate::rng::Rng;
use serde::Serialize;
use std::f64::consts::PI;

const MM: f64 = 1e-3;
const RPM: f64 = PI / 30.0;
/// kg/s in one t/h.
pub(super) const TPH: f64 = 1000.0 / 3600.0;
/// Simulated time between discharge passes, s.
const DISCHARGE_INTERVAL: f64 = 1e-3;

/// The revolution-averaged outputs in engineering units.
#[derive(Clone, Debug, Serialize, PartialEq, serde::Deserialize)]
pub struct Outputs {
    /// Power draw, kW.
    pub power_kw: f64,
    /// Hydrostatic pressure, MPa.
    pub pressure_mpa: f64,
    /// Crushing force: the mantle's contact forces along its surface normal, summed, kN.
    pub crushing_force_kn: f64,
    /// Throughput, t/h.
    pub throughput_tph: f64,
    /// P80 of the product, mm (0 without product).
    pub p80_mm: f64,
    /// Hold-up in the chamber, kg.
    pub holdup_kg: f64,
    /// Cumulative passing fraction at each sieve.
    pub passing: Vec<f64>,
}

/// The crusher simulation. A clone is a complete copy of the simulation state (what the FMU's
/// get/set state needs): stepping the clone repeats the original bit for bit.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub struct Crusher {
    /// The scene it was built from.
    pub scene: Scene,
    /// The machine.
    pub machine: Machine,
    /// The DEM engine.
    pub engine: Engine,
    /// Template library.
    pub library: Library,
    /// Feed.
    pub feeder: Feeder,
    /// Responses per revolution.
    pub sensors: Sensors,
    /// Every product particle so far.
    pub products: Vec<Product>,
    /// Mass discharged as product, kg.
    pub product_kg: f64,
    /// Mass lost out of bounds, kg.
    pub lost_kg: f64,
    /// Part of the product that left as fines of crumbled cells, kg.
    pub fines_kg: f64,
    /// Bodies lost out of bounds.
    pub lost_bodies: usize,
    /// Most cells in the machine at once.
    pub cells_max: usize,
    /// Cell-steps taken (cells × steps summed over steps).
    pub cell_steps: f64,
    /// Times the hydraulics went into relief.
    pub relief_events: usize,
    /// Product discharged so far that passes each sieve of the sensors, kg.
    #[serde(default)]
    pub passing_kg: Vec<f64>,
    /// Product records of feed that bypassed the chamber.
    #[serde(default)]
    pub bypass_records: usize,
    /// Whole rocks and refined cells (see [`super::resolution`]).
    #[serde(default)]
    pub resolution: Resolution,
    /// Feed mass taken in at the feed rate over the advances so far, kg: the feed rate times
    /// each advance's span of simulated time (see [`Crusher::feed_queued_kg`]).
    #[serde(default)]
    pub intake_kg: f64,
    /// Simulated time up to which `intake_kg` counts, s.
    #[serde(default)]
    intake_t: f64,
    pub(super) relieving: bool,
    pub(super) bounds: Bounds,
    pub(super) mantle: usize,
    pub(super) concave: usize,
    pub(super) h_target: f64,
    pub(super) css_target: f64,
    pub(super) speed: f64,
    pub(super) spin_speed: f64,
    pub(super) next_discharge: f64,
    /// The engine that steps it ([`Crusher::choose_backend`]); not part of the state.
    #[serde(skip)]
    pub(super) backend: Backend,
}

impl Crusher {
    /// Build the crusher for `scene`: machine, template library, time step, walls.
    pub fn new(scene: Scene) -> Result<Self, String> {
        scene.validate()?;
        let machine = Machine::from_spec(&scene.machine)?;
        let material = scene.material()?;
        let css = scene.css_mm * MM;
        let h = machine.offset_for_css(css)?;
        let cfg = EngineConfig {
            law: scene.fidelity.law.clone(),
            safety: scene.fidelity.time_step_safety,
            ..EngineConfig::default()
        };
        let mut engine = Engine::new(material, cfg).map_err(|e| e.to_string())?;
        let library = Library::build(&scene.fidelity, scene.seed, &mut engine)?;
        let dt = probe_time_step(&mut engine, &library, &scene)?;
        engine.config.dt = Some(dt);
        let speed = scene.eccentric_speed_rpm * RPM;
        let spin_speed = match machine.spin {
            Spin::Prescribed(w) => w,
            Spin::Free { .. } => 0.0,
        };
        let concave = engine.add_wall(machine.concave_wall());
        let mantle = engine.add_wall(machine.mantle_wall(h, 0.0, speed, spin_speed));
        let top = *scene.feed.sizes_mm.last().unwrap_or(&0.0) * MM;
        let (_, concave_top) = machine.concave.z_range();
        let bounds = Bounds {
            outlet_z: machine.discharge_z,
            top_z: concave_top.max(scene.feed.release_z_mm * MM) + 2.0 * top,
            max_r: machine.concave.max_radius() + top,
        };
        let mut feeder = Feeder::new(
            &scene.feed,
            scene.feed.rate_tph * TPH,
            engine.material.density,
            scene.min_rock_mm() * MM,
            scene.seed,
        );
        feeder.whole_rocks = scene.fidelity.whole_rocks;
        let sensors = Sensors::new(scene.sieves_mm().iter().map(|s| s * MM).collect(), 0.0, 0.0);
        let passing_kg = vec![0.0; sensors.sieves.len()];
        engine.prepare().map_err(|e| e.to_string())?;
        Ok(Crusher {
            machine,
            engine,
            library,
            feeder,
            sensors,
            products: Vec::new(),
            product_kg: 0.0,
            lost_kg: 0.0,
            fines_kg: 0.0,
            lost_bodies: 0,
            cells_max: 0,
            cell_steps: 0.0,
            relief_events: 0,
            passing_kg,
            bypass_records: 0,
            resolution: Resolution::default(),
            intake_kg: 0.0,
            intake_t: 0.0,
            relieving: false,
            bounds,
            mantle,
            concave,
            h_target: h,
            css_target: css,
            speed,
            spin_speed,
            next_discharge: DISCHARGE_INTERVAL,
            backend: Backend::default(),
            scene,
        })
    }

    /// Set the closed-side setting, mm. The hydraulics move the mantle there at the scene's
    /// setting rate.
    pub fn set_css_mm(&mut self, css_mm: f64) -> Result<(), String> {
        let h = self.machine.offset_for_css(css_mm * MM)?;
        self.h_target = h;
        self.css_target = css_mm * MM;
        Ok(())
    }

    /// Set the eccentric speed, rpm (≥ 0; 0 only without feed).
    pub fn set_speed_rpm(&mut self, rpm: f64) -> Result<(), String> {
        if !(rpm.is_finite() && (0.0..=3000.0).contains(&rpm)) {
            return Err(format!("eccentric speed must be 0 to 3000 rpm, got {rpm}"));
        }
        if rpm == 0.0 && self.feeder.rate > 0.0 {
            return Err("the eccentric cannot stop while the crusher is fed".into());
        }
        self.speed = rpm * RPM;
        Ok(())
    }

    /// Set the feed rate, t/h (≥ 0; positive only with the eccentric turning).
    pub fn set_feed_tph(&mut self, tph: f64) -> Result<(), String> {
        if !(tph.is_finite() && (0.0..=1.0e5).contains(&tph)) {
            return Err(format!("feed rate must be 0 to 100000 t/h, got {tph}"));
        }
        if tph > 0.0 && self.speed == 0.0 {
            return Err("a crusher fed at a positive rate needs a positive eccentric speed".into());
        }
        self.feeder.rate = tph * TPH;
        Ok(())
    }

    /// Cells the chamber holds when the feed fills it (an estimate, see
    /// [`super::capacity`]): the scene size the backend choice weighs.
    pub fn cells_when_full(&self) -> usize {
        super::capacity::cells_when_full(&self.scene, &self.machine, self.h_target)
            .max(self.engine.bodies.len())
    }

    /// When a cell crumbles (see [`super::discharge::crumble`]): the scene's
    /// `crumble_overlap`, and with a crushing strength σ_c the through-squeeze fraction at
    /// which a cell carries it. A cell of volume-equivalent radius r held by a through-squeeze
    /// V (the force of a wall contact of overlap V) carries F = k_v V with k_v = E_c /
    /// (LEVER_RATIO r) (E_c the contact modulus, s·k_n), so its stress F / (π r²) reaches σ_c
    /// at V / (4/3 π r³) = (3/4) LEVER_RATIO σ_c / E_c, whatever its size. Approximation named:
    /// the lever of an engine contact stands for the cell's stiffness.
    pub fn crumbling(&self) -> Crumbling {
        let f = &self.scene.fidelity;
        let stress = f.crumble_stress_mpa.map(|mpa| {
            let sigma = mpa * 1e6 * f.material_scale.sqrt();
            let e_c =
                self.engine.material.contact_stiffness_scale * self.engine.bond_material().k_n;
            0.75 * crate::dem::contact::LEVER_RATIO * sigma / e_c
        });
        Crumbling {
            overlap: f.crumble_overlap,
            stress,
        }
    }

    /// The feed has found no room for longer than the scene's choke time.
    pub fn choked(&self) -> bool {
        self.feeder.choked
    }

    /// Finish a deserialized crusher: the scene's folder (which scenes do not serialize) and
    /// the engine's bond law (taken from the registry by name).
    pub fn relink(&mut self, scene_dir: Option<std::path::PathBuf>) -> Result<(), String> {
        self.scene.base_dir = scene_dir;
        self.engine.relink_law().map_err(|e| e.to_string())
    }

    /// Present CSS setpoint, mm.
    pub fn css_mm(&self) -> f64 {
        self.css_target / MM
    }

    /// Present eccentric speed, rpm.
    pub fn speed_rpm(&self) -> f64 {
        self.speed / RPM
    }

    /// Present feed rate, t/h.
    pub fn feed_tph(&self) -> f64 {
        self.feeder.rate / TPH
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        self.engine.time
    }

    /// Mantle offset above mid travel now, m.
    pub fn mantle_offset(&self) -> f64 {
        self.engine.walls[self.mantle].origin.z - self.machine.pivot_z
    }

    /// Mass in the machine now, kg.
    pub fn holdup_kg(&self) -> f64 {
        holdup(&self.engine.bodies)
    }

    /// Feed taken in and not yet in the chamber or the product, kg: the rock due next while
    /// the feed rate pays for it or it waits for room, and bypass not yet passed on. The
    /// intake counts each advance's span at the feed rate while the steps accrue the feed step
    /// by step, so this can dip below zero by up to half a step's feed.
    pub fn feed_queued_kg(&self) -> f64 {
        self.intake_kg - self.feeder.fed
    }

    /// Sizes of the feed from the next rock on: cumulative passing `passing` at `sieves_mm`
    /// (checked; see [`super::feed_psd`]). Feed finer than the scene's smallest simulated
    /// rock bypasses the chamber.
    pub fn set_feed_passing(&mut self, sieves_mm: &[f64], passing: &[f64]) -> Result<(), String> {
        let (sizes, fractions) = super::feed_psd::classes_from_passing(
            sieves_mm,
            passing,
            self.scene.machine.feed_opening_mm,
        )?;
        self.feeder.set_classes(&sizes, &fractions);
        Ok(())
    }

    /// The scene's feed sizes again, from the next rock on.
    pub fn reset_feed_sizes(&mut self) {
        let f = &self.scene.feed;
        self.feeder.set_classes(&f.sizes_mm, &f.mass_fractions);
    }

    /// fed − product − lost − hold-up, kg (zero to rounding).
    pub fn mass_balance_error_kg(&self) -> f64 {
        self.feeder.fed - self.product_kg - self.lost_kg - self.holdup_kg()
    }

    /// The mantle wall.
    pub fn mantle_wall(&self) -> &crate::dem::walls::Wall {
        &self.engine.walls[self.mantle]
    }

    /// The concave wall.
    pub fn concave_wall(&self) -> &crate::dem::walls::Wall {
        &self.engine.walls[self.concave]
    }

    /// One time step: set the mantle's motion, step the engine, feed, discharge, sense.
    pub fn step(&mut self) -> Result<(), String> {
        let dt = self.engine.dt();
        let h = self.mantle_offset();
        let g = self.engine.config.gravity.norm();
        let pressure = self
            .machine
            .pressure(self.engine.walls[self.mantle].force.z, g);
        // Tramp release: above the relief pressure the mantle gives way (down to the end of
        // its travel); otherwise it returns to its setting at the setting rate.
        let relieving = pressure > self.machine.relief_pressure && h > -self.machine.travel;
        let v = if relieving {
            if !self.relieving {
                self.relief_events += 1;
            }
            -self.machine.relief_rate
        } else {
            ((self.h_target - h) / dt).clamp(-self.machine.setting_rate, self.machine.setting_rate)
        };
        self.relieving = relieving;
        self.engine.walls[self.mantle].velocity = V3::new(0.0, 0.0, v);
        self.set_gyration_speeds();
        self.engine
            .step()
            .map_err(|e| format!("at t = {:.6} s: {e}", self.engine.time))?;
        self.cell_steps += self.engine.bodies.len() as f64;
        self.update_free_spin(dt);
        self.swap_loaded_rocks()?;
        self.feed_and_discharge(dt, true)?;
        let t = self.engine.time;
        let w = &self.engine.walls[self.mantle];
        let g = self.engine.config.gravity.norm();
        let pressure = self.machine.pressure(w.force.z, g);
        let power = w.power;
        let phase = w.gyration.map_or(0.0, |g| g.phase);
        self.sensors
            .sample(dt, power, pressure, w.normal_force, relieving);
        let (engine, feeder, machine, mantle) =
            (&self.engine, &self.feeder, &self.machine, self.mantle);
        self.sensors.maybe_close(phase, || WindowEnd {
            t,
            holdup_kg: holdup(&engine.bodies),
            cells: engine.bodies.len(),
            choked: feeder.choked,
            css_m: machine.css(engine.walls[mantle].origin.z - machine.pivot_z),
        });
        Ok(())
    }

    /// Put the eccentric and spin speeds on the mantle (for the step, or for the device's
    /// upload).
    pub(super) fn set_gyration_speeds(&mut self) {
        let (speed, spin) = (self.speed, self.spin_speed);
        if let Some(g) = &mut self.engine.walls[self.mantle].gyration {
            g.eccentric_speed = speed;
            g.spin_speed = spin;
        }
    }

    /// After `dt` seconds of steps: feed what is owed for them, and discharge when a pass is
    /// due (the pass itself runs only where `pass_runs`: the device loop skips it when its
    /// watch has flagged nothing to take out, which is what it would then find).
    pub(super) fn feed_and_discharge(&mut self, dt: f64, pass_runs: bool) -> Result<(), String> {
        let t = self.engine.time;
        let (concave, mantle) = (self.concave, self.mantle);
        self.feeder
            .feed(&mut self.engine, &self.library, t, dt, |e, p, r| {
                let w = &e.walls;
                if w[concave].distance(p) <= r || w[mantle].distance(p) <= r {
                    return false;
                }
                let b = &e.bodies;
                (0..b.len()).all(|i| {
                    let ri = e.shapes.shapes[b.shape[i] as usize].radius * b.scale[i];
                    (b.pos[i] - p).norm() > r + ri
                })
            })
            .map_err(|e| format!("feed at t = {t:.6} s: {e}"))?;
        for (rock, template, strengths) in std::mem::take(&mut self.feeder.released_whole) {
            self.resolution.add_whole(rock, template, strengths);
        }
        if t >= self.next_discharge {
            self.next_discharge += DISCHARGE_INTERVAL;
            if pass_runs {
                self.discharge_now()?;
            }
            // The bypass joins the product at every pass, on either loop.
            let bypass = self.feeder.take_bypass(t);
            self.bypass_records += bypass.len();
            self.add_products(bypass);
        }
        self.cells_max = self.cells_max.max(self.engine.bodies.len());
        Ok(())
    }

    fn discharge_now(&mut self) -> Result<(), String> {
        let t = self.engine.time;
        let rule = self.crumbling();
        let mut flags = crumbling(&self.engine, rule);
        if let Some(r) = self.refinement() {
            if flags.iter().any(|&f| f) {
                flags = self
                    .resolution
                    .refine(&mut self.engine, &flags, r)
                    .map_err(|e| format!("at t = {t:.6} s: {e}"))?;
            }
        }
        let fines = take_as_fines(&mut self.engine, &flags, t);
        for p in &fines {
            self.fines_kg += p.mass;
        }
        self.add_products(fines);
        let r = discharge(&mut self.engine, &self.bounds, t);
        self.lost_kg += r.lost_mass;
        self.lost_bodies += r.lost_bodies;
        self.add_products(r.products);
        Ok(())
    }

    /// The scene's refinement of crumbling cells, when it refines.
    pub fn refinement(&self) -> Option<Refinement> {
        let f = &self.scene.fidelity;
        (f.refine_into > 0).then(|| Refinement {
            into: f.refine_into,
            min_fragment: f.min_fragment_mm.unwrap_or(0.0) * MM,
            seed: self.scene.seed,
        })
    }

    /// Swap the whole rocks loaded to the scene's fraction of their splitting load for their
    /// bonded cells (see [`super::resolution`]).
    pub(super) fn swap_loaded_rocks(&mut self) -> Result<(), String> {
        let fraction = self.scene.fidelity.swap_load_fraction;
        self.resolution
            .swap_loaded(&mut self.engine, &self.library, fraction)
            .map_err(|e| format!("at t = {:.6} s: {e}", self.engine.time))
    }

    /// Count `products` into the product: its mass, the sensors, the mass passing each sieve.
    fn add_products(&mut self, products: Vec<Product>) {
        if products.is_empty() {
            return;
        }
        for p in &products {
            self.product_kg += p.mass;
            for (k, s) in self.sensors.sieves.iter().enumerate() {
                if p.sieve < *s {
                    self.passing_kg[k] += p.mass;
                }
            }
        }
        self.sensors.add_product(&products);
        self.products.extend(products);
    }

    /// Product discharged so far that passes each sieve, kg (+0 where none has).
    pub fn product_passing_kg(&self) -> Vec<f64> {
        self.passing_kg.iter().map(|m| m + 0.0).collect()
    }

    /// Free spin: the rocks' torque about the mantle axis against Coulomb bearing friction.
    fn update_free_spin(&mut self, dt: f64) {
        let Spin::Free { inertia, friction } = self.machine.spin else {
            return;
        };
        let w = &self.engine.walls[self.mantle];
        let axis = w.rotation * V3::z();
        // Torque of the rocks on the mantle about its axis.
        let tau = w.torque.dot(&axis);
        let s = self.spin_speed;
        let next = if s == 0.0 && tau.abs() <= friction {
            0.0
        } else {
            let dir = if s != 0.0 { s.signum() } else { tau.signum() };
            let n = s + dt * (tau - friction * dir) / inertia;
            // Friction stops the spin; it never reverses it.
            if s != 0.0 && n.signum() != s.signum() {
                0.0
            } else {
                n
            }
        };
        self.spin_speed = next;
    }

    /// Step until the simulated time reaches `t` (s) on the crusher's backend: the device's
    /// loop ([`super::on_device`]) when it was chosen, the CPU engine's otherwise.
    pub fn advance_to(&mut self, t: f64) -> Result<(), String> {
        if t > self.intake_t {
            self.intake_kg += self.feeder.rate * (t - self.intake_t);
            self.intake_t = t;
        }
        match self.backend.device() {
            Some(dev) => {
                let mut dev = super::backend::lock(&dev)?;
                self.run_on_device(t, &mut dev, false)
            }
            None => self.advance_on_cpu(t),
        }
    }

    /// Step on the CPU engine until the simulated time reaches `t` (s). While the machine
    /// holds few cells the loop runs on the engine's one-thread pool.
    fn advance_on_cpu(&mut self, t: f64) -> Result<(), String> {
        let dt = self.engine.dt();
        while self.engine.time + 0.5 * dt < t {
            let small = self.engine.bodies.len() < SERIAL_BELOW;
            let run = || -> Result<(), String> {
                while self.engine.time + 0.5 * dt < t {
                    self.step()?;
                    if (self.engine.bodies.len() < SERIAL_BELOW) != small {
                        break;
                    }
                }
                Ok(())
            };
            run_in_pool(small, run)?;
        }
        Ok(())
    }

    /// Outputs averaged over the last whole revolution (zeros before the first one closes).
    pub fn outputs(&self) -> Outputs {
        match self.sensors.revolutions.last() {
            Some(r) => outputs_of(
                std::slice::from_ref(r),
                &self.products,
                &self.sensors.sieves,
            ),
            None => Outputs {
                power_kw: 0.0,
                pressure_mpa: 0.0,
                crushing_force_kn: 0.0,
                throughput_tph: 0.0,
                p80_mm: 0.0,
                holdup_kg: self.holdup_kg(),
                passing: vec![0.0; self.sensors.sieves.len()],
            },
        }
    }

    /// Outputs averaged over the last `n` whole revolutions (all of them if fewer).
    pub fn outputs_over_last(&self, n: usize) -> Outputs {
        let revs = &self.sensors.revolutions;
        if revs.is_empty() {
            return self.outputs();
        }
        let from = revs.len().saturating_sub(n.max(1));
        outputs_of(&revs[from..], &self.products, &self.sensors.sieves)
    }
}

/// Mass of the dynamic bodies, kg.
pub(super) fn holdup(b: &crate::dem::state::Bodies) -> f64 {
    // (0.0 + : a float sum of nothing is −0, and an empty chamber holds 0.)
    0.0 + (0..b.len())
        .filter(|&i| b.motion[i] == Motion::Dynamic)
        .map(|i| b.mass[i])
        .sum::<f64>()
}

/// Time-weighted means over `revs`; PSD and P80 of the product discharged in them.
fn outputs_of(revs: &[Revolution], products: &[Product], sieves: &[f64]) -> Outputs {
    let t0 = revs.first().map_or(0.0, |r| r.t_start);
    let t1 = revs.last().map_or(0.0, |r| r.t_end);
    let d = (t1 - t0).max(f64::MIN_POSITIVE);
    let mean = |f: &dyn Fn(&Revolution) -> f64| -> f64 {
        (0.0 + revs
            .iter()
            .map(|r| f(r) * (r.t_end - r.t_start))
            .sum::<f64>())
            / d
    };
    let parts: Vec<(f64, f64)> = products
        .iter()
        .filter(|p| p.time > t0 && p.time <= t1)
        .map(|p| (p.sieve, p.mass))
        .collect();
    Outputs {
        power_kw: mean(&|r| r.power_w) / 1e3,
        pressure_mpa: mean(&|r| r.pressure_pa) / 1e6,
        crushing_force_kn: mean(&|r| r.crushing_force_n) / 1e3,
        throughput_tph: mean(&|r| r.throughput_kg_s) / TPH,
        p80_mm: percentile(&parts, 0.8).map_or(0.0, |p| p / MM),
        holdup_kg: revs.last().map_or(0.0, |r| r.holdup_kg),
        passing: passing(&parts, sieves),
    }
}

/// The time step: the scene's safety fraction of the critical step of the smallest rock the
/// feed can bring (each template at the smallest simulated rock size, tessellated or single),
/// found by placing those rocks in the engine and removing them again before the run starts.
fn probe_time_step(engine: &mut Engine, lib: &Library, scene: &Scene) -> Result<f64, String> {
    let smallest = scene.min_rock_mm() * MM;
    let mut rng = Rng::new(0);
    let mut x = 0.0;
    for k in 0..lib.tessellated.len() {
        for r in [lib.pick(k, smallest), &lib.single[k]] {
            let scale = smallest / r.sieve;
            x += 3.0 * r.radius * scale;
            engine
                .spawn_rock(
                    &r.template,
                    r.first_shape,
                    V3::new(x, 0.0, 0.0),
                    nalgebra::UnitQuaternion::identity(),
                    scale,
                    V3::zeros(),
                    V3::zeros(),
                    &mut rng,
                )
                .map_err(|e| e.to_string())?;
        }
    }
    let (mut crit, _, _) = engine.critical_time_step();
    let n = engine.bodies.len();
    engine.remove_bodies(&vec![true; n]);
    if let (true, Some(d)) = (
        scene.fidelity.refine_into > 0,
        scene.fidelity.min_fragment_mm,
    ) {
        crit = crit.min(fragment_time_step(engine, 0.5 * d * MM));
    }
    if !(crit.is_finite() && crit > 0.0) {
        return Err("cannot estimate a time step for the feed rocks".into());
    }
    Ok(scene.fidelity.time_step_safety * crit)
}

/// The critical time step of a loose fragment of volume-equivalent radius `r` (m) against a
/// wall, as the engine's estimate bounds a contact (see `dem::timestep`), s.
fn fragment_time_step(engine: &Engine, r: f64) -> f64 {
    let m = engine.material.density * 4.0 / 3.0 * PI * r.powi(3);
    let modulus = engine.material.contact_stiffness_scale * engine.bond_material().k_n;
    crate::dem::timestep::contact_limit(m, r, r, modulus)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::crusher::scene::SpinSpec;

    /// A crusher with free spin (inertia 0.02 kg·m², bearing friction 0.1 N·m) and no feed.
    fn free_spinner() -> Crusher {
        let mut scene = Scene::lab();
        scene.machine.spin = SpinSpec::Free {
            inertia_kgm2: 0.02,
            bearing_torque_nm: 0.1,
        };
        scene.feed.rate_tph = 0.0;
        Crusher::new(scene).expect("the lab scene builds")
    }

    /// The mantle's spin under a constant torque τ about its axis against Coulomb bearing
    /// friction f, in closed form: at rest it sticks while |τ| ≤ f; from rest under τ > f it
    /// spins up as (τ − f) t / I; with the torque gone friction stops it in s I / f, and
    /// never turns it back.
    #[test]
    fn free_spin_follows_coulomb_friction_in_closed_form() {
        let mut c = free_spinner();
        let dt = 1e-4;
        let axis = |c: &Crusher| c.mantle_wall().rotation * V3::z();
        let set_torque = |c: &mut Crusher, tau: f64| {
            let a = axis(c);
            let m = c.mantle;
            c.engine.walls[m].torque = a * tau;
        };
        // Below the friction: stuck.
        set_torque(&mut c, 0.08);
        for _ in 0..100 {
            c.update_free_spin(dt);
        }
        assert_eq!(c.spin_speed, 0.0);
        // Above it: (τ − f) t / I.
        set_torque(&mut c, 0.5);
        for _ in 0..1000 {
            c.update_free_spin(dt);
        }
        let expect = (0.5 - 0.1) * 0.1 / 0.02;
        assert!(
            (c.spin_speed - expect).abs() < 1e-9 * expect,
            "{}",
            c.spin_speed
        );
        // Torque gone: friction stops it after s I / f = 0.4 s, and it stays stopped.
        set_torque(&mut c, 0.0);
        let s0 = c.spin_speed;
        for _ in 0..3000 {
            c.update_free_spin(dt);
        }
        let left = s0 - 0.1 / 0.02 * 0.3;
        assert!((c.spin_speed - left).abs() < 1e-9 * s0, "{}", c.spin_speed);
        for _ in 0..2000 {
            c.update_free_spin(dt);
        }
        assert_eq!(c.spin_speed, 0.0);
        // Against the spin direction: the same the other way round.
        set_torque(&mut c, -0.5);
        c.update_free_spin(dt);
        assert!(c.spin_speed < 0.0);
    }
}
