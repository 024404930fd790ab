//! The crusher's loop with the engine step on the device ([`crate::gpu::engine`]): batches of
//! steps from one discharge pass to the next (1 ms of simulated time), the mantle's gyration
//! and hydraulics stepped on the device, its sensors recorded there every step; between
//! batches the state comes back to the host engine for feed and discharge and goes up again.
//!
//! Approximations against the CPU loop, which feeds after every step: the feed is released
//! once per batch (a rock can enter up to one batch, 1 ms, later than on the CPU; the mass
//! owed is the same), and the window end's hold-up and cell count are those of the batch.
//! Everything else (hydraulics, relief, free spin, power and pressure per step, revolution
//! windows closing at the step the eccentric completes a turn) follows the CPU step by step.

use super::machine::Spin;
use super::sensors::WindowEnd;
use super::sim::{holdup, Crusher};
use crate::gpu::engine::DeviceEngine;
use crate::gpu::walls::{Hydraulics, RECORD_STEPS};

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

    /// Step until the simulated time reaches `t` (s) with the engine on `dev`; while the
    /// machine is empty the host steps it (walls alone, exactly as the CPU loop).
    pub fn advance_on_device(&mut self, t: f64, dev: &mut DeviceEngine) -> Result<(), String> {
        let dt = self.engine.dt();
        while self.engine.time + 0.5 * dt < t {
            if self.engine.bodies.is_empty() {
                self.step()?;
                continue;
            }
            self.device_batch(self.batch_steps(t), dev)?;
        }
        Ok(())
    }

    fn device_batch(&mut self, n: u64, dev: &mut DeviceEngine) -> Result<(), String> {
        let dt = self.engine.dt();
        let (speed, spin) = (self.speed, self.spin_speed);
        let phase0 = {
            let w = &mut self.engine.walls[self.mantle];
            match &mut w.gyration {
                Some(g) => {
                    g.eccentric_speed = speed;
                    g.spin_speed = spin;
                    g.phase
                }
                None => 0.0,
            }
        };
        let hyd = self.hydraulics();
        let t0 = self.engine.time;
        dev.reload(&mut self.engine, Some(&hyd))?;
        dev.step(n)
            .map_err(|e| format!("at t = {t0:.6} s (device batch of {n} steps): {e}"))?;
        let m = dev.write_back(&mut self.engine)?;
        if m.steps != n || m.records.len() as u64 != n {
            return Err(format!(
                "the device recorded {} of {n} steps ({} counted)",
                m.records.len(),
                m.steps
            ));
        }
        let cells = self.engine.bodies.len();
        self.cell_steps += (cells as u64 * n) as f64;
        let g = self.engine.config.gravity.norm();
        let (mut ts, mut phase) = (t0, phase0);
        let held = holdup(&self.engine.bodies);
        for r in &m.records {
            ts += dt;
            phase += speed * dt;
            if r.relieving && !self.relieving {
                self.relief_events += 1;
            }
            self.relieving = r.relieving;
            self.sensors
                .sample(dt, r.power, self.machine.pressure(r.force_z, g));
            let (machine, choked) = (&self.machine, self.feeder.choked);
            self.sensors.maybe_close(phase, || WindowEnd {
                t: ts,
                holdup_kg: held,
                cells,
                choked,
                css_m: machine.css(r.offset),
            });
        }
        if let (Spin::Free { .. }, Some(r)) = (self.machine.spin, m.records.last()) {
            self.spin_speed = r.spin_speed;
        }
        self.feed_and_discharge(n as f64 * dt)
    }
}
