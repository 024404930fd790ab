//! Body state as flat arrays (struct of arrays), one entry per rigid cell. A GPU buffer can
//! mirror each array one to one.

use crate::geom::{M3, V3};
use nalgebra::UnitQuaternion;

/// Keep the entries of `v` whose flag in `keep` (one per entry) is set, in order.
pub fn retain_by_mask<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = 0;
    v.retain(|_| {
        k += 1;
        keep[k - 1]
    });
}

/// How a body moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Motion {
    /// Integrated from forces and torques.
    Dynamic,
    /// Never moves.
    Fixed,
    /// Moves with its prescribed velocity and angular velocity, whatever the forces.
    Kinematic,
}

/// All bodies. Positions are centroids (m), orientations rotate body → world, velocities in
/// m/s, angular velocities in rad/s (world frame), masses in kg, principal inertias in kg·m².
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Bodies {
    /// Centroid positions, m.
    pub pos: Vec<V3>,
    /// Linear velocities, m/s.
    pub vel: Vec<V3>,
    /// Orientations, body → world.
    pub quat: Vec<UnitQuaternion<f64>>,
    /// Angular velocities in the world frame, rad/s.
    pub angvel: Vec<V3>,
    /// Masses, kg.
    pub mass: Vec<f64>,
    /// Principal moments of inertia (body frame), kg·m².
    pub inertia: Vec<V3>,
    /// Index into the shape table.
    pub shape: Vec<u32>,
    /// Uniform scale applied to the shape (1 = as tessellated).
    pub scale: Vec<f64>,
    /// Which rock the body was born in.
    pub rock: Vec<u32>,
    /// How the body moves.
    pub motion: Vec<Motion>,
    /// Total force of the last evaluation, N.
    pub force: Vec<V3>,
    /// Total torque of the last evaluation (world frame), N·m.
    pub torque: Vec<V3>,
}

impl Bodies {
    /// Number of bodies.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no bodies.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Append a body at rest and return its index.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        pos: V3,
        quat: UnitQuaternion<f64>,
        mass: f64,
        inertia: V3,
        shape: u32,
        scale: f64,
        rock: u32,
        motion: Motion,
    ) -> usize {
        self.pos.push(pos);
        self.vel.push(V3::zeros());
        self.quat.push(quat);
        self.angvel.push(V3::zeros());
        self.mass.push(mass);
        self.inertia.push(inertia);
        self.shape.push(shape);
        self.scale.push(scale);
        self.rock.push(rock);
        self.motion.push(motion);
        self.force.push(V3::zeros());
        self.torque.push(V3::zeros());
        self.pos.len() - 1
    }

    /// Keep the bodies whose `keep` flag is set, in order; returns the new index of every old
    /// body (`u32::MAX` for a removed one).
    pub fn retain(&mut self, keep: &[bool]) -> Vec<u32> {
        retain_by_mask(&mut self.pos, keep);
        retain_by_mask(&mut self.vel, keep);
        retain_by_mask(&mut self.quat, keep);
        retain_by_mask(&mut self.angvel, keep);
        retain_by_mask(&mut self.mass, keep);
        retain_by_mask(&mut self.inertia, keep);
        retain_by_mask(&mut self.shape, keep);
        retain_by_mask(&mut self.scale, keep);
        retain_by_mask(&mut self.rock, keep);
        retain_by_mask(&mut self.motion, keep);
        retain_by_mask(&mut self.force, keep);
        retain_by_mask(&mut self.torque, keep);
        let mut next = 0u32;
        keep.iter()
            .map(|&k| {
                if k {
                    next += 1;
                    next - 1
                } else {
                    u32::MAX
                }
            })
            .collect()
    }

    /// Rotation matrices (body → world) of every body.
    pub fn rotations(&self) -> Vec<M3> {
        self.quat
            .iter()
            .map(|q| q.to_rotation_matrix().into_inner())
            .collect()
    }

    /// Effective mass of the pair (i, j) for a spring between them, kg: m_i m_j / (m_i + m_j),
    /// or the dynamic body's mass when the other does not respond to forces (infinite when
    /// neither does).
    pub fn effective_mass(&self, i: usize, j: usize) -> f64 {
        let m = |k: usize| {
            if self.motion[k] == Motion::Dynamic {
                self.mass[k]
            } else {
                f64::INFINITY
            }
        };
        let (a, b) = (m(i), m(j));
        if a.is_infinite() {
            b
        } else if b.is_infinite() {
            a
        } else {
            a * b / (a + b)
        }
    }

    /// Kinetic energy of body `i` (translation + rotation), J.
    pub fn kinetic_energy(&self, i: usize) -> f64 {
        let wb = self.quat[i].inverse_transform_vector(&self.angvel[i]);
        0.5 * self.mass[i] * self.vel[i].norm_squared()
            + 0.5 * wb.component_mul(&wb).dot(&self.inertia[i])
    }

    /// World-frame angular momentum of body `i` about its centroid, kg·m²/s.
    pub fn angular_momentum(&self, i: usize) -> V3 {
        let wb = self.quat[i].inverse_transform_vector(&self.angvel[i]);
        self.quat[i].transform_vector(&wb.component_mul(&self.inertia[i]))
    }
}
