//! The bond stage of the step: every face bond's nodes (eqs 6–9), their law or crack
//! closure, the internal damping, and the gather of forces onto the bodies.
//!
//! Work is done face by face: a face's nodes share the bodies, the normal (eq. 6), the
//! penalties and the dashpot, and their forces are summed into one contribution per face
//! (force plus the torques about both centroids). A body then gathers its faces through a
//! fixed list, so no atomics are needed and the sums never depend on the thread count.

use super::bondlaw::mixed::mohr_coulomb;
use super::bondlaw::{BondInput, BondLaw, BondMaterial, BondOutput};
use super::bonds::{Bonds, NodeState};
use super::closure::{self, ClosureParams};
use super::energy::FractureAccount;
use super::state::{Bodies, Motion};
use crate::geom::{M3, V3};
use rayon::prelude::*;

/// Material constants the stage needs besides the bond material.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct StageParams {
    /// Damping ratio of the node dashpots.
    pub damping_ratio: f64,
    /// Friction coefficient of closed cracks.
    pub friction: f64,
    /// Time step, s.
    pub dt: f64,
}

/// One face's contribution in a step.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct FaceForce {
    /// Force on body i (its opposite acts on j), N.
    f_i: V3,
    /// Torque on body i about its centroid, N·m.
    t_i: V3,
    /// Torque on body j about its centroid, N·m.
    t_j: V3,
    /// The dashpot part of `f_i`, N.
    fd: V3,
    /// Σ arm_i × dashpot force, N·m (for settling the dissipation).
    td_i: V3,
    /// Σ arm_j × dashpot force, N·m.
    td_j: V3,
    /// Elastic energy stored, J.
    energy: f64,
    /// Energy the law and closure dissipated this step, J.
    dissipated: f64,
    /// Nodes that broke this step.
    broke: u32,
    /// Some broken node holds the crack shut (compressed, not slid far).
    closed: bool,
    /// Some node is torn (see [`Bonds::face_torn`]).
    torn: bool,
    /// The fracture energy owed and spent by the nodes the law broke this step.
    #[serde(default)]
    fracture: FractureAccount,
}

/// Energies the stage reports.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct BondTotals {
    /// Elastic energy in bonds and closed cracks, J.
    pub elastic: f64,
    /// Energy dissipated this step by laws and crack friction, J.
    pub dissipated: f64,
    /// The fracture energy owed and spent by the nodes the laws broke this step, J.
    #[serde(default)]
    pub fracture: FractureAccount,
}

/// Buffers of the bond stage, kept between steps.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct BondStage {
    out: Vec<FaceForce>,
    incidence_start: Vec<u32>,
    incidence: Vec<u32>,
    /// Per face, what its nodes share that does not change while the bodies and bonds stay
    /// (see [`FaceConst`]); built with the gather lists.
    consts: Vec<FaceConst>,
    /// The (k_n, k_t, damping ratio) the constants were formed with.
    consts_key: [f64; 3],
    /// The bodies' motion kinds they were formed with (a body made fixed or kinematic
    /// changes its faces' dashpots).
    consts_motion: Vec<Motion>,
}

/// What a face's nodes share that depends only on the bodies' masses, the face and the
/// bond material, formed once instead of every step.
#[derive(Clone, Copy, Debug, Default, serde::Serialize, serde::Deserialize)]
struct FaceConst {
    /// Normal penalty k_n / l, Pa/m.
    kn: f64,
    /// Tangential penalty k_t / l, Pa/m.
    kt: f64,
    /// A quarter of the face's size √A, m.
    slide_limit: f64,
    /// Dashpot coefficient of each node, N·s/m.
    damping: f64,
}

impl BondStage {
    /// Forget the gather lists and face constants (bodies or bonds changed).
    pub fn invalidate(&mut self) {
        self.incidence_start.clear();
        self.consts.clear();
    }

    /// Per body, its faces (see [`Bonds::incidence`]), and per face its constants.
    fn build(&mut self, b: &Bodies, bonds: &Bonds, bm: &BondMaterial, zeta: f64) {
        let (start, list) = bonds.incidence(b.len());
        self.incidence_start = start;
        self.incidence = list;
        self.consts = (0..bonds.face_count())
            .map(|f| {
                let (i, j) = bonds.face_bodies[f];
                let (area, length) = (bonds.face_node_area[f], bonds.face_length[f]);
                FaceConst {
                    kn: bm.k_n / length,
                    kt: bm.k_t / length,
                    slide_limit: 0.25 * bonds.face_area[f].sqrt(),
                    damping: dashpot(b, i as usize, j as usize, bm.k_n * area / length, zeta),
                }
            })
            .collect();
        self.consts_key = [bm.k_n, bm.k_t, zeta];
        self.consts_motion = b.motion.clone();
    }

    /// Evaluate every face, add the forces and torques to `bodies`, update the faces' failure
    /// bookkeeping and return the energies.
    pub fn run(
        &mut self,
        bodies: &mut Bodies,
        bonds: &mut Bonds,
        rot: &[M3],
        law: &dyn BondLaw,
        bm: &BondMaterial,
        p: &StageParams,
    ) -> BondTotals {
        if self.incidence_start.len() != bodies.len() + 1
            || self.incidence.len() != 2 * bonds.face_count()
            || self.consts.len() != bonds.face_count()
            || self.consts_key != [bm.k_n, bm.k_t, p.damping_ratio]
            || self.consts_motion != bodies.motion
        {
            self.build(bodies, bonds, bm, p.damping_ratio);
        }
        // (A state from before faces could tear has no flags: none of its faces is torn.)
        bonds.face_torn.resize(bonds.face_count(), false);
        let consts = &self.consts;
        let mut out = std::mem::take(&mut self.out);
        {
            let b: &Bodies = bodies;
            let Bonds {
                anchor_i,
                anchor_j,
                state,
                virgin,
                face_bodies,
                face_normal_i,
                face_normal_j,
                face_length,
                face_node_area,
                face_strength_n,
                face_strength_t,
                face_nodes,
                face_contact,
                face_torn,
                ..
            } = &mut *bonds;
            let states = split_by_ranges(state, face_nodes);
            let virgins = split_by_ranges(virgin, face_nodes);
            states
                .into_par_iter()
                .zip(virgins)
                .enumerate()
                .map(|(f, (st, vg))| {
                    if face_contact[f] {
                        // Every node has failed and contact has taken over.
                        return FaceForce::default();
                    }
                    let (i, j) = (face_bodies[f].0 as usize, face_bodies[f].1 as usize);
                    let (ni, nj) = (rot[i] * face_normal_i[f], rot[j] * face_normal_j[f]);
                    // The face's two halves have turned apart by more than 60°: the mean
                    // normal means nothing any more (it vanishes at 180°), so the face tears.
                    let turned = -ni.dot(&nj) < 0.5;
                    let torn = turned || face_torn[f];
                    let face = FaceData {
                        normal: if turned {
                            ni
                        } else {
                            let nn = ni - nj;
                            nn / nn.norm()
                        },
                        torn,
                        length: face_length[f],
                        area: face_node_area[f],
                        strength_n: face_strength_n[f],
                        strength_t: face_strength_t[f],
                        slide_limit: consts[f].slide_limit,
                        damping: consts[f].damping,
                        kn: consts[f].kn,
                        kt: consts[f].kt,
                        rot_i: rot[i],
                        rot_j: rot[j],
                        dx: b.pos[j] - b.pos[i],
                        v_i: b.vel[i],
                        v_j: b.vel[j],
                        w_i: b.angvel[i],
                        w_j: b.angvel[j],
                    };
                    let start = face_nodes[f].0 as usize;
                    let mut acc = FaceForce::default();
                    for (m, (s, v)) in st.iter_mut().zip(vg.iter_mut()).enumerate() {
                        let k = start + m;
                        node(&face, anchor_i[k], anchor_j[k], s, v, law, bm, p, &mut acc);
                    }
                    acc
                })
                .collect_into_vec(&mut out);
        }
        // Gather per body through its face list.
        let (start, inc) = (&self.incidence_start, &self.incidence);
        bodies
            .force
            .par_iter_mut()
            .zip(bodies.torque.par_iter_mut())
            .enumerate()
            .for_each(|(body, (force, torque))| {
                for &e in &inc[start[body] as usize..start[body + 1] as usize] {
                    let o = &out[(e >> 1) as usize];
                    if e & 1 == 0 {
                        *force += o.f_i;
                        *torque += o.t_i;
                    } else {
                        *force -= o.f_i;
                        *torque += o.t_j;
                    }
                }
            });
        let mut totals = BondTotals::default();
        for (f, o) in out.iter().enumerate() {
            totals.elastic += o.energy;
            totals.dissipated += o.dissipated;
            totals.fracture.add(&o.fracture);
            if o.broke > 0 {
                bonds.face_intact[f] = bonds.face_intact[f].saturating_sub(o.broke);
            }
            if o.torn {
                bonds.face_torn[f] = true;
            }
            // A failed face hands over to contact once no node holds the crack shut, or as
            // soon as one of its nodes is torn: the torn nodes carry nothing, and the cells
            // must not sink into each other there while the rest still hold the crack.
            if bonds.face_intact[f] == 0 && !bonds.face_contact[f] && (!o.closed || o.torn) {
                bonds.face_contact[f] = true;
            }
        }
        self.out = out;
        totals
    }

    /// Energy the node dashpots dissipated over the step (J), from the full-step velocities:
    /// with velocity Verlet the force of a step changes the kinetic energy by exactly
    /// dt F·v at the full step.
    pub fn settle(&self, bodies: &Bodies, bonds: &Bonds, dt: f64) -> f64 {
        let parts: Vec<f64> = self
            .out
            .par_chunks(1024)
            .enumerate()
            .map(|(c, chunk)| {
                let mut s = 0.0;
                for (m, o) in chunk.iter().enumerate() {
                    let (i, j) = bonds.face_bodies[c * 1024 + m];
                    let (i, j) = (i as usize, j as usize);
                    // Power of the dashpot pair: f_d·(v_j − v_i) + ω_j·(Σ a_j × f_d) − ω_i·(Σ a_i × f_d).
                    s += o.fd.dot(&(bodies.vel[j] - bodies.vel[i])) + bodies.angvel[j].dot(&o.td_j)
                        - bodies.angvel[i].dot(&o.td_i);
                }
                s
            })
            .collect();
        parts.iter().sum::<f64>() * dt
    }
}

/// What every node of one face shares in a step.
struct FaceData {
    /// n = (n_i − n_j)/|n_i − n_j| (eq. 6), world frame.
    normal: V3,
    length: f64,
    area: f64,
    strength_n: f64,
    /// Cohesion c of the shear strength, Pa (raised per node by its compression).
    strength_t: f64,
    slide_limit: f64,
    /// The two cells have turned apart too far for the nodes' kinematics to mean anything.
    torn: bool,
    damping: f64,
    /// Normal penalty k_n / l, Pa/m.
    kn: f64,
    /// Tangential penalty k_t / l, Pa/m.
    kt: f64,
    /// Rotations of bodies i and j (body → world).
    rot_i: M3,
    rot_j: M3,
    /// x_j − x_i, m.
    dx: V3,
    /// Velocities and angular velocities of i and j (m/s, rad/s).
    v_i: V3,
    v_j: V3,
    w_i: V3,
    w_j: V3,
}

/// Dashpot coefficient of a node of stiffness `k` (N/m) between bodies i and j, N·s/m.
fn dashpot(b: &Bodies, i: usize, j: usize, k: f64, zeta: f64) -> f64 {
    let m_eff = b.effective_mass(i, j);
    if zeta > 0.0 && m_eff.is_finite() {
        2.0 * zeta * (m_eff * k).sqrt()
    } else {
        0.0
    }
}

/// One node: kinematics, law or closure, dashpot; adds its share to `acc`.
#[allow(clippy::too_many_arguments)]
#[inline]
fn node(
    f: &FaceData,
    a_i: V3,
    a_j: V3,
    st: &mut NodeState,
    virgin: &mut bool,
    law: &dyn BondLaw,
    bm: &BondMaterial,
    p: &StageParams,
    acc: &mut FaceForce,
) {
    let arm_i = f.rot_i * a_i;
    let arm_j = f.rot_j * a_j;
    // Opening of j relative to i, formed from relative quantities only (never absolute
    // positions: the GPU port in f32 relies on this).
    let d = f.dx + (arm_j - arm_i);
    let n = f.normal;
    let u_n = d.dot(&n);
    let d_t = d - n * u_n;
    // Intact rock: most nodes are virgin and below onset, so they are linear springs,
    // σ = K_n u_n and τ = K_t u_t along d_t, and their state is never read. The onset check
    // (σ/σ̄)² + (τ/τ̄)² < 1 needs only squares, so this path has no root and no division.
    let ut2 = d_t.norm_squared();
    let sigma = f.kn * u_n;
    let stn = mohr_coulomb(f.strength_t, bm.friction_tan, sigma);
    if *virgin && !f.torn {
        let sp = sigma.max(0.0);
        let sn = f.strength_n;
        if sp * sp * stn * stn + f.kt * f.kt * ut2 * sn * sn < sn * sn * stn * stn {
            let traction = n * sigma + d_t * f.kt;
            let energy = 0.5 * (sigma * u_n + f.kt * ut2);
            apply(f, arm_i, arm_j, traction, energy, 0.0, false, acc);
            return;
        }
    }
    let u_t = ut2.sqrt();
    let input = BondInput {
        u_n,
        u_t,
        length: f.length,
        kn: f.kn,
        kt: f.kt,
        strength_n: f.strength_n,
        strength_t: stn,
        dt: p.dt,
    };
    *virgin = false;
    let (traction, energy, dissipated, broken) = {
        let was_broken = st.broken;
        let before = st.dissipated;
        // Opened or slid past a quarter of the face's size, the node's small-displacement
        // kinematics mean nothing (the cells have moved past each other; deep compression
        // stays with the closure spring, which resists it): an intact node there is
        // broken outright, its stored energy released as dissipated, and a broken one no
        // longer closes. The face is torn from then on (every node torn, so contact takes
        // over): a node that slid back under the limit would otherwise bring back a spring
        // at whatever depth the cells had sunk to meanwhile, and the torn nodes, carrying
        // nothing, would let them sink while the rest of the face still held.
        let torn = f.torn || u_n.max(u_t) > f.slide_limit;
        let r = if was_broken {
            BondOutput::default()
        } else {
            law.respond(bm, &input, st)
        };
        let mut t = n * r.sigma + tangential(&d_t, u_t, r.tau);
        let mut energy = r.energy;
        let mut dissipated = st.dissipated - before;
        if torn && !st.broken {
            st.broken = true;
            st.damage = 1.0;
            dissipated += energy;
            st.dissipated += energy;
            energy = 0.0;
            t = V3::zeros();
        }
        if st.broken {
            if !was_broken {
                if !torn && !st.coarse {
                    // The law broke the node: book what it owed for its onset mix and what it
                    // spent (read now, before the closure takes the history slots).
                    if let Some(g_c) = law.fracture_energy(bm, st) {
                        acc.fracture.owed_j += g_c * f.area;
                        acc.fracture.spent_j += st.dissipated * f.area;
                        acc.fracture.nodes += 1;
                    }
                }
                st.aux = closure::slip_at_break(&d_t, &f.rot_i);
                acc.broke += 1;
            }
            let cp = ClosureParams {
                kn: input.kn,
                kt: input.kt,
                friction: p.friction,
            };
            if torn {
                acc.torn = true;
                t = V3::zeros();
                energy = 0.0;
            } else {
                let c = closure::respond(&cp, u_n, &d_t, &f.rot_i, &mut st.aux);
                t = n * c.sigma + c.tau;
                energy = c.energy;
                dissipated += c.dissipated;
                acc.closed |= u_n < 0.0;
            }
        }
        (t, energy, dissipated, st.broken)
    };
    apply(f, arm_i, arm_j, traction, energy, dissipated, broken, acc);
}

/// Add one node's traction (Pa), its dashpot, energies (J/m²) and torques to the face sum.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn apply(
    f: &FaceData,
    arm_i: V3,
    arm_j: V3,
    traction: V3,
    energy: f64,
    dissipated: f64,
    broken: bool,
    acc: &mut FaceForce,
) {
    let mut force = traction * f.area;
    if f.damping > 0.0 && !broken {
        // Internal damping: a dashpot on the node's relative velocity.
        let v_rel = (f.v_j + f.w_j.cross(&arm_j)) - (f.v_i + f.w_i.cross(&arm_i));
        let fd = v_rel * f.damping;
        force += fd;
        acc.fd += fd;
        acc.td_i += arm_i.cross(&fd);
        acc.td_j += arm_j.cross(&fd);
    }
    acc.f_i += force;
    acc.t_i += arm_i.cross(&force);
    acc.t_j -= arm_j.cross(&force);
    acc.energy += energy * f.area;
    acc.dissipated += dissipated * f.area;
}

fn tangential(d_t: &V3, u_t: f64, tau: f64) -> V3 {
    if u_t > 0.0 {
        d_t * (tau / u_t)
    } else {
        V3::zeros()
    }
}

/// Split `s` into consecutive sub-slices of the lengths in `ranges` (which must tile it in
/// order, as faces' node ranges do).
fn split_by_ranges<'a, T>(mut s: &'a mut [T], ranges: &[(u32, u32)]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(ranges.len());
    for &(_, n) in ranges {
        let (a, rest) = s.split_at_mut(n as usize);
        out.push(a);
        s = rest;
    }
    out
}
