//! Time integration (eqs 1–2): velocity Verlet for translation and a symplectic splitting for
//! rotation. The rotational drift composes exact rotations about the principal axes in the
//! order 1, 2, 3, 2, 1 with half, half, full, half, half steps (the symmetric splitting of
//! the free rigid-body Hamiltonian Σ π_k²/2I_k; each sub-flow is solved exactly). It keeps the
//! world angular momentum to rounding and the energy within O(dt²) without drift, and needs no
//! inversion of a full inertia tensor: body-frame inertia is diagonal by construction.

use super::state::{Bodies, Motion};
use crate::geom::V3;
use nalgebra::{Unit, UnitQuaternion};
use rayon::prelude::*;

/// Half kick: v += (h/m) F and π += h τ_body for every dynamic body (h = dt/2).
pub fn kick(b: &mut Bodies, h: f64) {
    let (force, torque, mass, inertia, motion, quat) =
        (&b.force, &b.torque, &b.mass, &b.inertia, &b.motion, &b.quat);
    (b.vel.par_iter_mut(), b.angvel.par_iter_mut())
        .into_par_iter()
        .enumerate()
        .for_each(|(i, (vel, angvel))| {
            if motion[i] != Motion::Dynamic {
                return;
            }
            *vel += force[i] * (h / mass[i]);
            let q = quat[i];
            let mut pi = q
                .inverse_transform_vector(angvel)
                .component_mul(&inertia[i]);
            pi += q.inverse_transform_vector(&torque[i]) * h;
            *angvel = q.transform_vector(&pi.component_div(&inertia[i]));
        });
}

/// Drift: positions by dt·v; dynamic orientations by the free-rotation splitting; kinematic
/// bodies by their prescribed motion. Fixed bodies stay.
pub fn drift(b: &mut Bodies, dt: f64) {
    let (vel, inertia, motion) = (&b.vel, &b.inertia, &b.motion);
    (
        b.pos.par_iter_mut(),
        b.quat.par_iter_mut(),
        b.angvel.par_iter_mut(),
    )
        .into_par_iter()
        .enumerate()
        .for_each(|(i, (pos, quat, angvel))| match motion[i] {
            Motion::Fixed => {}
            Motion::Kinematic => {
                *pos += vel[i] * dt;
                let mut q = UnitQuaternion::from_scaled_axis(*angvel * dt) * *quat;
                q.renormalize_fast();
                *quat = q;
            }
            Motion::Dynamic => {
                *pos += vel[i] * dt;
                let mut q = *quat;
                let mut pi = q
                    .inverse_transform_vector(angvel)
                    .component_mul(&inertia[i]);
                rotate_free(&mut q, &mut pi, &inertia[i], dt);
                q.renormalize_fast();
                *quat = q;
                *angvel = q.transform_vector(&pi.component_div(&inertia[i]));
            }
        });
}

/// Exact-sub-flow splitting of torque-free rotation over `h` seconds. `q` rotates body → world
/// and `pi` is the body-frame angular momentum (kg·m²/s), both updated.
pub fn rotate_free(q: &mut UnitQuaternion<f64>, pi: &mut V3, inertia: &V3, h: f64) {
    const SEQ: [(usize, f64); 5] = [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)];
    for (k, frac) in SEQ {
        let theta = frac * h * pi[k] / inertia[k];
        if theta == 0.0 {
            continue;
        }
        let mut axis = V3::zeros();
        axis[k] = 1.0;
        let r = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), theta);
        *q *= r;
        *pi = r.inverse_transform_vector(pi);
    }
}

/// The first body (index) with a non-finite position, velocity, angular velocity or
/// orientation, and which quantity it was.
pub fn first_non_finite(b: &Bodies) -> Option<(usize, &'static str)> {
    let fin = |v: &V3| v.iter().all(|x| x.is_finite());
    for i in 0..b.len() {
        if !fin(&b.pos[i]) {
            return Some((i, "position"));
        }
        if !fin(&b.vel[i]) {
            return Some((i, "velocity"));
        }
        if !fin(&b.angvel[i]) {
            return Some((i, "angular velocity"));
        }
        if !b.quat[i].coords.iter().all(|x| x.is_finite()) {
            return Some((i, "orientation"));
        }
    }
    None
}
