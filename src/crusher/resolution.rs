//! Model no more than the scene needs: a feed rock travels whole (one rigid body, its hull)
//! until it is loaded, and a cell is refined where it is crushed.
//!
//! - **Whole rocks** (`fidelity.whole_rocks`): a tessellated feed rock enters as the one-cell
//!   template of its hull, the same pose and mass, with its surface cells' contact lever
//!   ([`crate::dem::Engine::register_whole`]). After every step, a whole rock whose
//!   contacts carry `fidelity.swap_load_fraction` of its splitting load σ_t π r_eq² through
//!   it ([`crate::dem::Engine::whole_swap_due`]) is swapped in place for the bonded cells of
//!   the template it came from, with the rigid-body velocity field of the body
//!   ([`crate::dem::swap`]). Its cells get the bond strengths it would have had released
//!   bonded (the feed's random stream at its release), and the feed's stream goes on as if it
//!   had been: a run with whole rocks is fed the rocks of the run without, so the two
//!   compare with common random numbers, until the feeder finds a release spot taken in one
//!   run and free in the other (a hull takes other room than its cells) and draws another
//!   from the same stream.
//! - **Refinement** (`fidelity.refine_into` = k): a cell that meets the crumbling criterion is
//!   replaced, at the discharge pass, by its own Voronoi tessellation into k sub-cells,
//!   tessellated once per cell shape (as rock templates are) and instanced at the cell's
//!   pose and scale. The sub-cells are loose, not bonded: the criterion says the grain has
//!   crushed, so its pieces carry compression by contact and no tension, which is a crushed
//!   bed. They can be pinched and refined again; a cell whose smallest sub-cell would fall
//!   below `fidelity.min_fragment_mm` (or whose sub-cells the time step cannot resolve)
//!   crumbles to fines as before. Its bonds to the rest of its rock leave with it. The
//!   sub-cells keep the parent's contact lever (`dem::shapes::Shape::lever_radius`), so
//!   their springs store in the parent's overlap what the parent's did: smaller cells would
//!   otherwise have stiffer contacts (the lever is 0.96 r) and each refinement would add
//!   elastic energy, 28 % of the mantle's work in a CH660 run (VALIDATION.md).
//!
//! Both keep mass, momentum and angular momentum; the elastic energy a swap adds or removes
//! is booked in the engine's ledger (`swapped`). A refinement whose sub-cells' contacts would
//! store more than [`REFINE_ENERGY_FACTOR`] times what the refined cells' own stored is undone
//! and the cells crumble to fines, so no swap books energy the contact law cannot account for;
//! sub-cells born inside a neighbour meet it as a Winkler wall
//! (`dem::contact::narrow::nested_geometry`), bounded by the overlap they came from.

use super::feed::Library;
use crate::dem::swap::Swap;
use crate::dem::Engine;
use crate::rng::Rng;
use crate::rock::{RockTemplate, Seeding};
use std::collections::btree_map::Entry;
use std::collections::BTreeMap;

/// A rock still travelling whole.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct WholeRock {
    /// Index of its template in the library.
    template: usize,
    /// The random stream its bond strengths are drawn from: the feed's at its release, so
    /// that its cells get the strengths it would have had released bonded.
    strengths: Rng,
}

/// The sub-cells of one cell shape.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
struct SubCells {
    /// The cell's tessellation, in the cell's body frame at unit scale.
    template: RockTemplate,
    /// Its first shape in the engine's table.
    first_shape: u32,
    /// Volume-equivalent diameter of its smallest sub-cell at unit scale, m.
    smallest_d_eq: f64,
}

/// The refinement settings of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Refinement {
    /// Sub-cells per refined cell, k.
    pub into: usize,
    /// Smallest fragment: volume-equivalent diameter, m.
    pub min_fragment: f64,
    /// Seed of the sub-tessellations.
    pub seed: u64,
}

/// Whole rocks and refined cells of a crusher run, with their counts.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Resolution {
    /// Rocks travelling whole, by rock id.
    whole: BTreeMap<u32, WholeRock>,
    /// Sub-tessellations made so far, by parent cell shape.
    subcells: BTreeMap<u32, SubCells>,
    /// Rocks released whole.
    #[serde(default)]
    pub rocks_released_whole: u64,
    /// Whole rocks swapped for their bonded cells.
    pub rocks_swapped: u64,
    /// Crumbling cells refined into sub-cells.
    pub cells_refined: u64,
    /// Crumbling cells left to crumble to fines because their sub-cells would be smaller
    /// than the smallest fragment.
    pub below_min_fragment: u64,
    /// Crumbling cells left to crumble to fines because the time step cannot resolve their
    /// sub-cells (or their shape would not tessellate).
    pub not_resolvable: u64,
    /// Crumbling cells left to crumble to fines because their sub-cells' contacts would have
    /// stored more than [`REFINE_ENERGY_FACTOR`] times their own (the cells of one discharge
    /// pass are refined together, or not at all).
    #[serde(default)]
    pub over_energy_bound: u64,
}

/// The most a refinement's sub-cells' contacts may store, as a multiple of what the refined
/// cells' own contacts stored just before; above it the cells crumble to fines instead
/// ([`crate::dem::Engine::swap_bounded`]). Sub-cells that divide a face contact's overlap
/// among them store what it did (1 ×), those under a cell's edge or corner up to about 4/3 ×
/// (the overlap's depth varies across them; Σ V_k²/A_k ≥ (Σ V_k)²/Σ A_k); 2 leaves room for
/// both and refuses what the contact law cannot account for.
pub const REFINE_ENERGY_FACTOR: f64 = 2.0;

impl Resolution {
    /// Rocks travelling whole now.
    pub fn whole_rocks(&self) -> usize {
        self.whole.len()
    }

    /// Note rock `rock`, released whole from library template `template`, its bond strengths
    /// to be drawn from `strengths`.
    pub fn add_whole(&mut self, rock: u32, template: usize, strengths: Rng) {
        self.whole.insert(
            rock,
            WholeRock {
                template,
                strengths,
            },
        );
        self.rocks_released_whole += 1;
    }

    /// Swap every whole rock loaded to `fraction` of its splitting load for its bonded cells,
    /// and forget whole rocks that have left the machine.
    pub fn swap_loaded(
        &mut self,
        engine: &mut Engine,
        lib: &Library,
        fraction: f64,
    ) -> Result<(), String> {
        if self.whole.is_empty() {
            return Ok(());
        }
        let due: Vec<u32> = (0..engine.bodies.len())
            .filter(|&i| engine.overlap.get(i).is_some_and(|&v| v > 0.0))
            .filter(|&i| engine.whole_swap_due(i, fraction))
            .map(|i| engine.bodies.rock[i])
            .filter(|r| self.whole.contains_key(r))
            .collect();
        // One rock at a time, each with its own strengths: body indices move with each swap,
        // so each is found again by its rock id.
        for rock in due {
            let Some(mut w) = self.whole.remove(&rock) else {
                continue;
            };
            let Some(i) = (0..engine.bodies.len()).find(|&i| engine.bodies.rock[i] == rock) else {
                continue;
            };
            let (tess, single) = (&lib.tessellated[w.template], &lib.single[w.template]);
            let s = Swap::whole(i, &tess.template, tess.first_shape, &single.template);
            engine
                .swap(&[s], &mut w.strengths)
                .map_err(|e| format!("swapping whole rock {rock} for its cells: {e}"))?;
            self.rocks_swapped += 1;
        }
        if engine.steps.is_multiple_of(1000) {
            let present: std::collections::BTreeSet<u32> =
                engine.bodies.rock.iter().copied().collect();
            self.whole.retain(|r, _| present.contains(r));
        }
        Ok(())
    }

    /// Refine the cells flagged in `flags` (one per body: they meet the crumbling criterion)
    /// into their sub-cells where `rule` allows. Returns the flags, on the bodies as they are
    /// after the swaps, of the cells left to crumble to fines.
    pub fn refine(
        &mut self,
        engine: &mut Engine,
        flags: &[bool],
        rule: Refinement,
    ) -> Result<Vec<bool>, String> {
        let mut fines = flags.to_vec();
        let mut chosen: Vec<usize> = Vec::new();
        for (i, _) in flags.iter().enumerate().filter(|(_, &f)| f) {
            let shape = engine.bodies.shape[i];
            if let Entry::Vacant(slot) = self.subcells.entry(shape) {
                match tessellate(engine, shape, rule) {
                    Some(s) => {
                        slot.insert(s);
                    }
                    None => {
                        self.not_resolvable += 1;
                        continue;
                    }
                }
            }
            let sub = &self.subcells[&shape];
            if sub.smallest_d_eq * engine.bodies.scale[i] < rule.min_fragment {
                self.below_min_fragment += 1;
                continue;
            }
            let s = swap_of(i, sub);
            if engine.config.safety * engine.swap_step_limit(&s) < engine.dt() {
                self.not_resolvable += 1;
                continue;
            }
            fines[i] = false;
            chosen.push(i);
        }
        if chosen.is_empty() {
            return Ok(fines);
        }
        let swaps: Vec<Swap> = chosen
            .iter()
            .map(|&i| swap_of(i, &self.subcells[&engine.bodies.shape[i]]))
            .collect();
        let Some(out) = engine
            .swap_bounded(&swaps, &mut Rng::new(rule.seed), REFINE_ENERGY_FACTOR)
            .map_err(|e| format!("refining crumbling cells: {e}"))?
        else {
            self.over_energy_bound += chosen.len() as u64;
            return Ok(flags.to_vec());
        };
        self.cells_refined += out.replaced as u64;
        let mut after = vec![false; engine.bodies.len()];
        for (old, &new) in out.map.iter().enumerate() {
            if new != u32::MAX && fines[old] {
                after[new as usize] = true;
            }
        }
        Ok(after)
    }
}

/// The swap of body `i` for the sub-cells `sub` of its shape.
fn swap_of(i: usize, sub: &SubCells) -> Swap<'_> {
    Swap {
        body: i,
        template: &sub.template,
        first_shape: sub.first_shape,
        frame: nalgebra::UnitQuaternion::identity(),
        bonded: false,
    }
}

/// Tessellate cell shape `shape` into `rule.into` sub-cells (seeded by the shape) and
/// register them; `None` when it does not tessellate.
fn tessellate(engine: &mut Engine, shape: u32, rule: Refinement) -> Option<SubCells> {
    let poly = engine.shapes.shapes[shape as usize].poly.clone();
    let mut rng = Rng::new(rule.seed ^ 0x5eb0_ce11 ^ ((shape as u64) << 24));
    let template = RockTemplate::build(&poly, rule.into, Seeding::default(), &mut rng).ok()?;
    let smallest = template
        .cells
        .iter()
        .map(|c| c.volume)
        .fold(f64::INFINITY, f64::min);
    let first_shape = engine.register_template(&template);
    // The sub-cells keep their parent's contact stiffness (`Shape::lever_radius`).
    let lever = engine.shapes.shapes[shape as usize].lever_radius();
    for s in &mut engine.shapes.shapes[first_shape as usize..] {
        s.lever_r = Some(lever);
    }
    Some(SubCells {
        template,
        first_shape,
        smallest_d_eq: (6.0 * smallest / std::f64::consts::PI).cbrt(),
    })
}
