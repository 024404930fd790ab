//! The engine's contact stage: the parameters of each pair, the narrow phase and contact law
//! for body pairs and wall contacts, the forces, and the dissipation booked with full-step
//! velocities.

use super::keys::{pair_key, wall_key};
use super::narrow::{separating_axis, Placed};
use super::{contact_force, narrow, ContactGeometry, ContactOutput, ContactParams, LEVER_RATIO};
use crate::dem::engine::Engine;
use crate::dem::state::Motion;
use crate::geom::{M3, V3};
use rayon::prelude::*;

/// What a contact's body `a` touches.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub enum Partner {
    /// Another body.
    Body(usize),
    /// A wall.
    Wall(usize),
}

impl Engine {
    /// Parameters of the pair (a, b); `b = None` for a wall. The normal stiffness is that of
    /// the bond the two cells would have across a face, k_v = s·k_n / (l_a + l_b), with the
    /// lever l = LEVER_RATIO × the cell's volume-equivalent radius (only l_a against a rigid
    /// wall) and s the material's contact stiffness scale. It is constant for a pair, so the
    /// wall spring stays exactly conservative, and a face that fails in compression hands its
    /// load to contact with nearly the bond's own stiffness.
    pub(in crate::dem) fn contact_params(&self, a: usize, b: Option<usize>) -> ContactParams {
        let bo = &self.bodies;
        let lever = |i: usize| {
            LEVER_RATIO * self.shapes.shapes[bo.shape[i] as usize].lever_radius() * bo.scale[i]
        };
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
    pub(in crate::dem) fn contact_forces(&mut self, rot: &[M3], pairs: &[(u32, u32)]) {
        let dt = self.dt;
        let b = &self.bodies;
        let old = &self.contacts;
        let history = |key: u64| match old.binary_search_by_key(&key, |c| c.0) {
            Ok(k) => old[k].1,
            Err(_) => V3::zeros(),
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
        // Where each candidate's last separation proof and last overlap centroid sit.
        let proof_at = positions_in(pairs, seps, |s| s.0);
        let witnesses = &self.witnesses;
        let witness_at = positions_in(pairs, witnesses, |w| w.0);
        let outcomes: Vec<Outcome> = pairs
            .par_iter()
            .zip(proof_at.par_iter().zip(&witness_at))
            .map(|(&(i, j), (&at, &wat))| {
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
                // Last step's overlap centroid, still inside both, proves they overlap: the
                // axis scan would find nothing.
                let witnessed = (wat != u32::MAX).then(|| witnesses[wat as usize].1);
                let overlapping = witnessed
                    .is_some_and(|p| narrow::overlap_witnessed(&placed(iu), &placed(ju), &p));
                if !overlapping {
                    if let Some((axis, gap)) =
                        separating_axis(&placed(iu), &placed(ju), last.map(|l| l.1))
                    {
                        return (None, Some((key, axis, gap)));
                    }
                }
                let Some(g) = narrow::poly_poly_placed(&placed(iu), &placed(ju)) else {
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
        self.witnesses = body_hits
            .iter()
            .flatten()
            .map(|h| (h.0, h.3.point))
            .collect();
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
                    let g = narrow::poly_halfspace_placed(&placed(i), &point, &normal)?;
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
            self.nested_contacts += u64::from(g.nested);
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
    pub(in crate::dem) fn settle_contacts(&mut self) {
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

/// Where each of `pairs` (sorted by [`pair_key`]) sits in `list` (sorted by `key`), u32::MAX
/// where it is absent: one merge of the two sorted lists.
fn positions_in<T>(pairs: &[(u32, u32)], list: &[T], key: impl Fn(&T) -> u64) -> Vec<u32> {
    let mut at = Vec::with_capacity(pairs.len());
    let mut k = 0;
    for &(i, j) in pairs {
        let want = pair_key(i, j);
        while k < list.len() && key(&list[k]) < want {
            k += 1;
        }
        at.push(if k < list.len() && key(&list[k]) == want {
            k as u32
        } else {
            u32::MAX
        });
    }
    at
}
