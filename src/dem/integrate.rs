//! Time integration (eqs 1–2): velocity Verlet for translation and a symplectic splitting for
//! rotation. The rotational drift composes exact rotations about the principal axes in the
//! order 1, 2, 3, 2, 1 with half, half, full, half, half steps (the symmetric splitting of
//! the free rigid-body Hamiltonian Σ π_k²/2I_k; each sub-flow is solved exactly). It keeps the
//! world angular momentum to rounding and the energy within O(dt²) without drift, and needs no
//! inversion of a full inertia tensor: body-frame inertia is diagonal by construction.

use super::state::{Bodies, Motion};
use crate::geom::V3;
use nalgebra::UnitQuaternion;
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
            // π_body += h τ_body, i.e. ω += h R I⁻¹ Rᵀ τ.
            let q = quat[i];
            let dw_body = q
                .inverse_transform_vector(&torque[i])
                .component_div(&inertia[i]);
            *angvel += q.transform_vector(&dw_body) * h;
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
///
/// Each sub-flow turns the body by θ = h_k π_k / I_k about its principal axis k: q ← q·r with
/// r = (cos θ/2, sin θ/2 e_k), and π turns by −θ about e_k, written out for the one axis
/// (the same rotations as the general quaternion products, without their zero terms).
pub fn rotate_free(q: &mut UnitQuaternion<f64>, pi: &mut V3, inertia: &V3, h: f64) {
    const SEQ: [(usize, f64); 5] = [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)];
    let rate = [h / inertia[0], h / inertia[1], h / inertia[2]];
    let c0 = q.as_ref().coords;
    // (x, y, z, w) of q.
    let (mut v, mut w) = ([c0[0], c0[1], c0[2]], c0[3]);
    for (k, frac) in SEQ {
        let theta = frac * pi[k] * rate[k];
        if theta == 0.0 {
            continue;
        }
        let (s, c) = sin_cos(0.5 * theta);
        // The other two axes in cyclic order, so that e_a × e_b = e_k.
        let (a, b) = ((k + 1) % 3, (k + 2) % 3);
        // q·r = (w c − s v_k, c v + w s e_k + s v × e_k); (v × e_k)_a = v_b, (v × e_k)_b = −v_a.
        let (va, vb, vk) = (v[a], v[b], v[k]);
        let w_new = w * c - s * vk;
        v[k] = c * vk + w * s;
        v[a] = c * va + s * vb;
        v[b] = c * vb - s * va;
        w = w_new;
        // π in the turned frame: rotated by −θ about e_k.
        let (cos_t, sin_t) = (c * c - s * s, 2.0 * s * c);
        let (pa, pb) = (pi[a], pi[b]);
        pi[a] = cos_t * pa + sin_t * pb;
        pi[b] = cos_t * pb - sin_t * pa;
    }
    *q = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(w, v[0], v[1], v[2]));
}

/// sin x and cos x. Below |x| = 1e-3 (a cell's turn in one step is far smaller) by their
/// Taylor polynomials, whose remainders (x⁷/5040 and x⁸/40320) lie below f64 rounding there:
/// the same numbers as the library's, several times faster.
#[inline]
fn sin_cos(x: f64) -> (f64, f64) {
    if x.abs() < 1e-3 {
        let x2 = x * x;
        const S3: f64 = 1.0 / 6.0;
        const S5: f64 = 1.0 / 20.0;
        const C4: f64 = 1.0 / 12.0;
        const C6: f64 = 1.0 / 30.0;
        let s = x * (1.0 - x2 * S3 * (1.0 - x2 * S5));
        let c = 1.0 - 0.5 * x2 * (1.0 - x2 * C4 * (1.0 - x2 * C6));
        (s, c)
    } else {
        x.sin_cos()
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use nalgebra::Unit;

    /// The same splitting composed from general quaternion products.
    fn rotate_free_general(q: &mut UnitQuaternion<f64>, pi: &mut V3, inertia: &V3, h: f64) {
        for (k, frac) in [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)] {
            let theta = frac * h * pi[k] / inertia[k];
            let mut axis = V3::zeros();
            axis[k] = 1.0;
            let r = UnitQuaternion::from_axis_angle(&Unit::new_unchecked(axis), theta);
            *q *= r;
            *pi = r.inverse_transform_vector(pi);
        }
    }

    #[test]
    fn small_angle_sine_and_cosine_match_the_library_to_rounding() {
        let mut x = 1e-12;
        while x < 1e-3 {
            for x in [x, -x] {
                let (s, c) = sin_cos(x);
                assert!(
                    (s - x.sin()).abs() <= 2.0 * f64::EPSILON * x.abs(),
                    "sin {x}"
                );
                assert!((c - x.cos()).abs() <= 2.0 * f64::EPSILON, "cos {x}");
            }
            x *= 1.37;
        }
    }

    #[test]
    fn the_written_out_sub_flows_equal_the_general_quaternion_products() {
        let mut rng = Rng::new(5);
        for _ in 0..200 {
            let axis = Unit::new_normalize(rng.unit_vector());
            let q0 = UnitQuaternion::from_axis_angle(&axis, rng.range(-3.0, 3.0));
            let pi0 = rng.unit_vector() * rng.range(0.1, 10.0);
            let inertia = V3::new(
                rng.range(0.5, 2.0),
                rng.range(0.5, 2.0),
                rng.range(0.5, 2.0),
            );
            let h = rng.range(1e-4, 0.3);
            let (mut q1, mut p1) = (q0, pi0);
            rotate_free(&mut q1, &mut p1, &inertia, h);
            let (mut q2, mut p2) = (q0, pi0);
            rotate_free_general(&mut q2, &mut p2, &inertia, h);
            assert!((q1.coords - q2.coords).norm() < 1e-14, "{q1:?} vs {q2:?}");
            assert!((p1 - p2).norm() < 1e-13 * pi0.norm(), "{p1} vs {p2}");
        }
    }
}
