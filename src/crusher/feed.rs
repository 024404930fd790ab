//! Feed: a library of rock templates tessellated once at unit size and instanced with a random
//! rotation and a scale, drawn to follow the feed size distribution by mass, released into the
//! hopper at the feed rate. A rock that finds no room waits; one that has waited longer than
//! the choke time marks the feed as choked. SI units.

use super::discharge::Product;
use super::feed_psd::{FeedSizes, SizeClass};
use super::scene::{FeedSpec, FidelitySpec};
use crate::dem::{DemError, Engine};
use crate::geom::V3;
use crate::rng::Rng;
use crate::rock::fragments::sieve_size;
use crate::rock::{generate_hull, HullSpec, RockTemplate, Seeding};

const MM: f64 = 1e-3;

/// One template in the library.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct LibraryRock {
    /// The tessellated rock at unit intermediate size.
    pub template: RockTemplate,
    /// Index of its first cell shape in the engine's table.
    pub first_shape: u32,
    /// Sieve size of the unit template, m.
    pub sieve: f64,
    /// Bounding radius of the unit template about its centroid, m.
    pub radius: f64,
}

/// Tessellated templates and single-cell ones, each registered with the engine.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Library {
    /// Tessellated templates.
    pub tessellated: Vec<LibraryRock>,
    /// One-cell (unbreakable) templates for rocks below the tessellation size.
    pub single: Vec<LibraryRock>,
    /// Rocks with a smaller sieve size than this are single cells, m.
    pub min_tessellated: f64,
    /// The shape each template travels whole as (`fidelity.whole_rocks`; empty without):
    /// its hull with its surface cells' contact lever (`Engine::register_whole`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub whole: Vec<u32>,
}

impl Library {
    /// Build `fidelity.templates` hulls from `seed`, tessellate each into
    /// `fidelity.cells_per_rock` cells (and keep each hull as one cell as well), and register
    /// them all with `engine`.
    pub fn build(fidelity: &FidelitySpec, seed: u64, engine: &mut Engine) -> Result<Self, String> {
        let mut rng = Rng::new(seed ^ 0x7e3a_11b5);
        let mut tessellated = Vec::new();
        let mut single = Vec::new();
        for _ in 0..fidelity.templates {
            let hull = generate_hull(&HullSpec::irregular(1.0), &mut rng)?;
            for (cells, list) in [
                (fidelity.cells_per_rock, &mut tessellated),
                (1, &mut single),
            ] {
                let t = RockTemplate::build(&hull, cells, Seeding::default(), &mut rng)?;
                let first_shape = engine.register_template(&t);
                list.push(LibraryRock {
                    sieve: sieve_size(&t.hull),
                    radius: t.hull.bounding_radius(),
                    template: t,
                    first_shape,
                });
            }
        }
        // Registered after every other shape, so scenes without whole rocks keep their
        // shape table.
        let whole = if fidelity.whole_rocks {
            single
                .iter()
                .zip(&tessellated)
                .map(|(one, cells)| engine.register_whole(&one.template, &cells.template))
                .collect()
        } else {
            Vec::new()
        };
        Ok(Library {
            tessellated,
            single,
            min_tessellated: fidelity.min_tessellated_mm * MM,
            whole,
        })
    }

    /// The template to use for rock `k` of sieve size `size` (m).
    pub fn pick(&self, k: usize, size: f64) -> &LibraryRock {
        let list = if size < self.min_tessellated {
            &self.single
        } else {
            &self.tessellated
        };
        &list[k % list.len()]
    }
}

/// The next rock to release.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
struct Due {
    size: f64,
    template: usize,
    mass: f64,
}

/// Feed state: what is owed, the next rock, waiting and choke, and the feed finer than the
/// smallest simulated rock, which bypasses the chamber.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Feeder {
    /// Feed rate, rocks and bypass together, kg/s.
    pub rate: f64,
    /// Rock class bounds, m.
    sizes: Vec<f64>,
    /// Probability of drawing each class (by number, so that mass follows the fractions).
    class_p: Vec<f64>,
    /// Share of the feed's mass released as rocks (1 without bypass).
    rock_share: f64,
    /// Classes that bypass the chamber, with their shares of the whole feed.
    bypass: Vec<SizeClass>,
    /// Smallest rock simulated, m: finer feed bypasses.
    min_rock: f64,
    release_z: f64,
    release_r: [f64; 2],
    release_speed: f64,
    choke_wait: f64,
    density: f64,
    rng: Rng,
    next: Option<Due>,
    /// Rock mass owed by the feed rate and not yet released, kg.
    pub owed: f64,
    /// Bypass mass owed by the feed rate and not yet passed to the product, kg.
    pub bypass_owed: f64,
    /// Mass released so far, rocks and bypass, kg.
    pub fed: f64,
    /// Part of `fed` that bypassed the chamber, kg.
    pub bypassed: f64,
    /// Rocks released so far.
    pub rocks: u64,
    /// Since when the next rock has been waiting for room, s.
    waiting_since: Option<f64>,
    /// The next rock has waited longer than the choke time.
    pub choked: bool,
    /// First time the feed was found choked, s.
    pub first_choke: Option<f64>,
    /// Release tessellated rocks whole: as the one-cell template of their hull (see
    /// [`super::resolution`]).
    #[serde(default)]
    pub whole_rocks: bool,
    /// Rocks released whole and not yet taken note of: (rock id, template, the random
    /// stream its bond strengths are to be drawn from).
    #[serde(default)]
    pub released_whole: Vec<(u32, usize, Rng)>,
}

impl Feeder {
    /// A feeder for `spec` at `rate` (kg/s) for rock of `density` (kg/m³), simulating rocks
    /// from `min_rock` (m) up; finer feed bypasses.
    pub fn new(spec: &FeedSpec, rate: f64, density: f64, min_rock: f64, seed: u64) -> Self {
        let mut f = Feeder {
            rate,
            sizes: Vec::new(),
            class_p: Vec::new(),
            rock_share: 1.0,
            bypass: Vec::new(),
            min_rock,
            release_z: spec.release_z_mm * MM,
            release_r: [spec.release_r_mm[0] * MM, spec.release_r_mm[1] * MM],
            release_speed: spec.release_speed_m_s,
            choke_wait: spec.choke_wait_s,
            density,
            rng: Rng::new(seed ^ 0xfeed_0001),
            next: None,
            owed: 0.0,
            bypass_owed: 0.0,
            fed: 0.0,
            bypassed: 0.0,
            rocks: 0,
            waiting_since: None,
            choked: false,
            first_choke: None,
            whole_rocks: false,
            released_whole: Vec::new(),
        };
        f.set_classes(&spec.sizes_mm, &spec.mass_fractions);
        f
    }

    /// Draw rocks from the classes bounded by `sizes_mm` (mm, ascending) with mass
    /// `fractions`, split at the smallest simulated rock, from the next rock on (a rock
    /// already drawn and waiting is drawn again); the mass already owed stays owed.
    pub fn set_classes(&mut self, sizes_mm: &[f64], fractions: &[f64]) {
        let bounds: Vec<f64> = sizes_mm.iter().map(|s| s * MM).collect();
        let sizes = FeedSizes::split(&bounds, fractions, self.min_rock);
        // A class of mass share f made of rocks of mean mass ∝ d³ needs a number share
        // ∝ f / d³ (d the class's geometric mean size).
        let b = &sizes.rock_bounds;
        let w: Vec<f64> = sizes
            .rock_shares
            .iter()
            .enumerate()
            .map(|(k, f)| f / (b[k] * b[k + 1]).powf(1.5))
            .collect();
        let wsum: f64 = w.iter().sum();
        self.class_p = w.iter().map(|x| x / wsum).collect();
        self.rock_share = sizes.rock_share();
        self.sizes = sizes.rock_bounds;
        self.bypass = sizes.bypass;
        self.next = None;
    }

    /// Rate at which rocks are owed, kg/s.
    fn rock_rate(&self) -> f64 {
        if self.class_p.is_empty() {
            0.0
        } else {
            self.rate * self.rock_share
        }
    }

    /// Pass what the bypass owes to the product at time `t` (s): one record per bypass class,
    /// at the class's size ([`SizeClass::size`]).
    pub fn take_bypass(&mut self, t: f64) -> Vec<Product> {
        let share: f64 = self.bypass.iter().map(|c| c.share).sum();
        if self.bypass_owed <= 0.0 || share <= 0.0 {
            return Vec::new();
        }
        let owed = std::mem::take(&mut self.bypass_owed);
        let out: Vec<Product> = self
            .bypass
            .iter()
            .map(|c| Product {
                time: t,
                mass: owed * c.share / share,
                sieve: c.size(),
                d_eq: c.size(),
                cells: 0,
                fines: false,
                bypass: true,
            })
            .collect();
        let mass: f64 = out.iter().map(|p| p.mass).sum();
        self.fed += mass;
        self.bypassed += mass;
        // What rounding left of the split stays owed.
        self.bypass_owed = owed - mass;
        out
    }

    fn draw(&mut self, lib: &Library) -> Due {
        let u = self.rng.uniform();
        let mut acc = 0.0;
        let mut class = self.class_p.len() - 1;
        for (k, p) in self.class_p.iter().enumerate() {
            acc += p;
            if u < acc {
                class = k;
                break;
            }
        }
        let (a, b) = (self.sizes[class], self.sizes[class + 1]);
        let size = a * (b / a).powf(self.rng.uniform());
        let template = (self.rng.next_u64() % lib.tessellated.len() as u64) as usize;
        let r = lib.pick(template, size);
        let scale = size / r.sieve;
        Due {
            size,
            template,
            mass: self.density * r.template.volume * scale.powi(3),
        }
    }

    /// The rock due next, drawn now if none is drawn yet.
    fn due(&mut self, lib: &Library) -> Due {
        match self.next {
            Some(d) => d,
            None => {
                let d = self.draw(lib);
                self.next = Some(d);
                d
            }
        }
    }

    /// What is owed after `steps` more steps of `dt` seconds, summed one step at a time as
    /// the CPU loop sums it, kg.
    fn owed_after(&self, dt: f64, steps: u64) -> f64 {
        let (mut owed, rate) = (self.owed, self.rock_rate());
        for _ in 0..steps {
            owed += rate * dt;
        }
        owed
    }

    /// Whether [`Feeder::feed`] after `steps` more steps of `dt` seconds would try to place a
    /// rock (and so look at the bodies): the rock due is owed by then, or already waits for
    /// room. Draws the next rock if none is drawn yet, as `feed` would first.
    pub fn due_within(&mut self, lib: &Library, dt: f64, steps: u64) -> bool {
        if self.rock_rate() <= 0.0 {
            return false;
        }
        let due = self.due(lib);
        self.owed_after(dt, steps) >= due.mass
    }

    /// Steps of `dt` seconds (at most `max`) after which [`Feeder::feed`], called after every
    /// step, would first find the rock due owed: the CPU loop's release step, found by the same
    /// repeated additions. A rock already owed and waiting for room gives `max` (it is tried
    /// again after the batch). Draws the next rock if none is drawn yet, as `feed` would first.
    pub fn steps_until_due(&mut self, lib: &Library, dt: f64, max: u64) -> u64 {
        let rate = self.rock_rate();
        if rate <= 0.0 || max == 0 {
            return max;
        }
        let due = self.due(lib);
        if self.owed >= due.mass {
            return max;
        }
        let mut owed = self.owed;
        for k in 1..=max {
            owed += rate * dt;
            if owed >= due.mass {
                return k;
            }
        }
        max
    }

    /// Add what `steps` steps of `dt` seconds owe, one step at a time (the sums of the CPU
    /// loop, which calls [`Feeder::feed`] after every step).
    pub fn accrue(&mut self, dt: f64, steps: u64) {
        if self.rock_rate() > 0.0 {
            self.owed = self.owed_after(dt, steps);
        }
        if self.rock_share < 1.0 {
            for _ in 0..steps {
                self.accrue_bypass(dt);
            }
        }
    }

    /// Add what one step of `dt` seconds owes the bypass.
    fn accrue_bypass(&mut self, dt: f64) {
        if self.rock_share < 1.0 {
            self.bypass_owed += self.rate * (1.0 - self.rock_share) * dt;
        }
    }

    /// Release what the feed owes at time `t` (s) after a step of `dt` seconds, as room
    /// allows. `clear(pos, radius)` tells whether a sphere is free of bodies and walls.
    pub fn feed(
        &mut self,
        engine: &mut Engine,
        lib: &Library,
        t: f64,
        dt: f64,
        clear: impl Fn(&Engine, &V3, f64) -> bool,
    ) -> Result<(), DemError> {
        self.accrue_bypass(dt);
        let rate = self.rock_rate();
        self.owed += rate * dt;
        if rate <= 0.0 {
            self.owed = 0.0;
            self.waiting_since = None;
            self.choked = false;
            return Ok(());
        }
        loop {
            let due = self.due(lib);
            if self.owed < due.mass {
                return Ok(());
            }
            let hull = due.template % lib.single.len();
            let whole_shape = lib
                .whole
                .get(hull)
                .filter(|_| self.whole_rocks && due.size >= lib.min_tessellated);
            let whole = whole_shape.is_some();
            let (r, first_shape) = match whole_shape {
                Some(&shape) => (&lib.single[hull], shape),
                None => {
                    let r = lib.pick(due.template, due.size);
                    (r, r.first_shape)
                }
            };
            let scale = due.size / r.sieve;
            let radius = r.radius * scale;
            let mut placed = None;
            for _ in 0..8 {
                let rr = (self.release_r[0].powi(2)
                    + self.rng.uniform() * (self.release_r[1].powi(2) - self.release_r[0].powi(2)))
                .sqrt();
                let phi = self.rng.range(0.0, 2.0 * std::f64::consts::PI);
                let pos = V3::new(rr * phi.cos(), rr * phi.sin(), self.release_z);
                if clear(engine, &pos, radius) {
                    placed = Some(pos);
                    break;
                }
            }
            let Some(pos) = placed else {
                let since = *self.waiting_since.get_or_insert(t);
                if t - since > self.choke_wait {
                    self.choked = true;
                    self.first_choke.get_or_insert(t);
                }
                return Ok(());
            };
            let rot = self.rng.rotation();
            let vel = V3::new(0.0, 0.0, -self.release_speed);
            let before = engine.bodies.len();
            let rock = engine.spawn_rock(
                &r.template,
                first_shape,
                pos,
                rot,
                scale,
                vel,
                V3::zeros(),
                &mut self.rng,
            )?;
            if whole {
                // The strengths the rock would have drawn bonded, and the stream goes on as
                // if it had: the run is fed as the run without whole rocks.
                let strengths = self.rng.clone();
                engine.skip_bond_draws(&lib.tessellated[hull].template, &mut self.rng);
                self.released_whole.push((rock, hull, strengths));
            }
            let mass: f64 = engine.bodies.mass[before..].iter().sum();
            self.fed += mass;
            self.owed -= mass;
            self.rocks += 1;
            self.next = None;
            self.waiting_since = None;
            self.choked = false;
        }
    }
}
