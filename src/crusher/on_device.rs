//! The crusher's loop with the engine step on the device ([`crate::gpu::engine`]): batches of
//! steps from one discharge pass to the next (1 ms of simulated time), the mantle's gyration
//! and hydraulics stepped on the device, its sensors recorded there every step. The state
//! stays on the device; it comes back to the host engine only when a feed rock is due or the
//! device's watch flags a body the discharge pass could take out, and goes up again only
//! when feed or discharge changed the bodies.
//!
//! The feed enters at the CPU loop's step: a batch ends at the step after which the CPU would
//! first owe the next rock, and the mass owed is summed step by step as the CPU sums it.
//! Approximations against the CPU loop: a rock that waits for room in the hopper is tried
//! again once per batch, not every step, and the window end's hold-up and cell count are
//! those of the batch.
//! Everything else (hydraulics, relief, free spin, power, pressure and crushing force per
//! step, revolution windows closing at the step the eccentric completes a turn) follows the
//! CPU step by step.

use super::machine::Spin;
use super::sensors::WindowEnd;
use super::sim::{holdup, Crusher};
use crate::gpu::engine::{DeviceEngine, Watch};
use crate::gpu::walls::{Hydraulics, StepRecord, RECORD_STEPS};

impl Crusher {
    /// The hydraulics as the device takes them, from the present state.
    fn hydraulics(&self) -> Hydraulics {
        let m = &self.machine;
        Hydraulics {
            wall: self.mantle,
            offset: self.mantle_offset(),
            target: self.h_target,
            setting_rate: m.setting_rate,
            relief_rate: m.relief_rate,
            relief_pressure: m.relief_pressure,
            travel: m.travel,
            weight: m.shaft_mass * self.engine.config.gravity.norm(),
            piston_area: m.piston_area,
            relieving: self.relieving,
            free_spin: match m.spin {
                Spin::Free { inertia, friction } => Some((inertia, friction)),
                Spin::Prescribed(_) => None,
            },
        }
    }

    /// Steps from now to the next discharge pass or to `t`, whichever comes first (at least
    /// one, at most what the device records from one upload).
    fn batch_steps(&self, t: f64) -> u64 {
        let dt = self.engine.dt();
        let now = self.engine.time;
        let to_t = ((t - now) / dt - 0.5).ceil().max(1.0);
        let to_pass = ((self.next_discharge - now) / dt).ceil().max(1.0);
        (to_t.min(to_pass) as u64).clamp(1, RECORD_STEPS as u64)
    }

    /// [`Crusher::advance_to`] on the device with the state brought back after every batch,
    /// and an error if a discharge pass took something out that the device's watch had not
    /// flagged (the check that skipping the hand-over never skips a discharge). An error when
    /// the device does not step this crusher.
    pub fn advance_on_device_checked(&mut self, t: f64) -> Result<(), String> {
        let dev = self
            .backend
            .device()
            .ok_or("the device does not step this crusher (its backend is the CPU)")?;
        let mut dev = super::backend::lock(&dev)?;
        self.run_on_device(t, &mut dev, true)
    }

    /// Step until the simulated time reaches `t` (s) with the engine on `dev`; while the
    /// machine is empty the host steps it (walls alone, exactly as the CPU loop). The state
    /// stays on the device from batch to batch while nothing enters or leaves; the host engine
    /// is brought up to date at the end. `check`: see [`Crusher::advance_on_device_checked`].
    pub(super) fn run_on_device(
        &mut self,
        t: f64,
        dev: &mut DeviceEngine,
        check: bool,
    ) -> Result<(), String> {
        let dt = self.engine.dt();
        let rule = self.crumbling();
        dev.set_watch(Some(Watch {
            outlet_z: self.bounds.outlet_z,
            top_z: self.bounds.top_z,
            max_r: self.bounds.max_r,
            crumble: rule.overlap,
            crumble_stress: rule.stress.unwrap_or(0.0),
        }));
        // Whether the device holds the state (and the host's bodies are behind it).
        let (mut loaded, mut behind) = (false, false);
        while self.engine.time + 0.5 * dt < t {
            if self.engine.bodies.is_empty() {
                self.step()?;
                loaded = false;
                continue;
            }
            // A batch ends where the CPU loop would release the next rock, so the device places
            // it at the same step (a rock waiting for room is tried again once per batch).
            let n = self.batch_steps(t);
            let n = self.feeder.steps_until_due(&self.library, dt, n);
            let hyd = self.hydraulics();
            self.set_gyration_speeds();
            if loaded {
                dev.update_drive(&hyd, self.speed, self.spin_speed)?;
            } else {
                dev.reload(&mut self.engine, Some(&hyd))?;
                loaded = true;
            }
            let t0 = self.engine.time;
            let phase0 = self.mantle_wall().gyration.map_or(0.0, |g| g.phase);
            dev.step(n)
                .map_err(|e| format!("at t = {t0:.6} s (device batch of {n} steps): {e}"))?;
            let flagged = dev.take_watch()?;
            let pass = self.pass_after(n);
            let feeds = self.feeder.due_within(&self.library, dt, n);
            let sync = check || feeds || (pass && flagged);
            let m = if sync {
                dev.write_back(&mut self.engine)?
            } else {
                dev.sync_clock(&mut self.engine)?
            };
            behind = !sync;
            if m.records.len() as u64 != n {
                return Err(format!(
                    "the device recorded {} of {n} steps",
                    m.records.len()
                ));
            }
            self.sense(&m.records, t0, phase0);
            let before = (
                self.engine.bodies.len(),
                self.products.len() - self.bypass_records,
                self.lost_bodies,
                self.feeder.rocks,
            );
            // Without a hand-over (no rock to place, nothing flagged at a pass) this feeds
            // nothing and skips the pass, so the host's stale bodies are never looked at. The
            // feed owes what the CPU loop's step-by-step sums owe.
            self.feeder.accrue(dt, n - 1);
            self.feed_and_discharge(dt, sync)?;
            let after = (
                self.engine.bodies.len(),
                self.products.len() - self.bypass_records,
                self.lost_bodies,
                self.feeder.rocks,
            );
            if after != before {
                if !sync {
                    return Err("the host changed bodies it had not brought back".into());
                }
                if check && !flagged && (after.1, after.2) != (before.1, before.2) {
                    return Err(format!(
                        "at t = {:.6} s the discharge pass took out bodies the device's watch \
                         had not flagged",
                        self.engine.time
                    ));
                }
                loaded = false;
            }
        }
        if loaded && behind {
            dev.write_back(&mut self.engine)?;
        }
        Ok(())
    }

    /// Whether a discharge pass falls at the end of the next `n` steps.
    fn pass_after(&self, n: u64) -> bool {
        let mut t = self.engine.time;
        for _ in 0..n {
            t += self.engine.dt();
        }
        t >= self.next_discharge
    }

    /// The revolution sensors from the device's records of the steps since time `t0` and
    /// eccentric angle `phase0`, as the CPU loop feeds them step by step.
    fn sense(&mut self, records: &[StepRecord], t0: f64, phase0: f64) {
        let dt = self.engine.dt();
        let n = records.len() as u64;
        let cells = self.engine.bodies.len();
        self.cell_steps += (cells as u64 * n) as f64;
        let g = self.engine.config.gravity.norm();
        let speed = self.speed;
        let mut phase = phase0;
        let mut ts = t0;
        let held = holdup(&self.engine.bodies);
        for r in records {
            ts += dt;
            phase += speed * dt;
            if r.relieving && !self.relieving {
                self.relief_events += 1;
            }
            self.relieving = r.relieving;
            let pressure = self.machine.pressure(r.force_z, g);
            self.sensors
                .sample(dt, r.power, pressure, r.normal_force, r.relieving);
            let (machine, choked) = (&self.machine, self.feeder.choked);
            self.sensors.maybe_close(phase, || WindowEnd {
                t: ts,
                holdup_kg: held,
                cells,
                choked,
                css_m: machine.css(r.offset),
            });
        }
        if let (Spin::Free { .. }, Some(r)) = (self.machine.spin, records.last()) {
            self.spin_speed = r.spin_speed;
        }
    }
}
