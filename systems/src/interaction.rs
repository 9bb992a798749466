//! What bonds and contacts share: the kinematics of a particle pair at its contact point, the
//! tangential displacement history, the resulting pair force, and the deterministic parallel
//! gather of pair forces onto particles.

use glam::DVec3;
use rayon::prelude::*;

use crate::particles::Particles;

/// Geometry and relative motion of particle j with respect to particle i.
#[derive(Clone, Copy, Debug)]
pub struct PairKinematics {
    /// Unit vector from the centre of i to the centre of j.
    pub normal: DVec3,
    /// Centre distance (m).
    pub distance: f64,
    /// Velocity of j's surface relative to i's surface at the contact point (m/s), including
    /// the rotation of both particles.
    pub relative_velocity: DVec3,
}

impl PairKinematics {
    #[inline]
    pub fn of(p: &Particles, i: usize, j: usize) -> Self {
        let d = p.position[j] - p.position[i];
        let distance = d.length();
        let normal = if distance > 0.0 {
            d / distance
        } else {
            DVec3::X
        };
        // Lever arms from each centre to the contact point: +r_i n and −r_j n.
        let arm_i = normal * p.radius[i];
        let arm_j = -normal * p.radius[j];
        let relative_velocity = (p.velocity[j] + p.angular_velocity[j].cross(arm_j))
            - (p.velocity[i] + p.angular_velocity[i].cross(arm_i));
        Self {
            normal,
            distance,
            relative_velocity,
        }
    }

    /// Normal relative velocity (m/s), positive when the particles separate.
    #[inline]
    pub fn normal_velocity(&self) -> f64 {
        self.relative_velocity.dot(self.normal)
    }
}

/// Advances the tangential relative displacement u_t of a pair by one step: the stored vector is
/// first rotated into the current tangent plane (keeping its length), then the tangential part of
/// the relative velocity times Δt is added.
#[inline]
pub fn advance_shear(shear: DVec3, normal: DVec3, relative_velocity: DVec3, dt: f64) -> DVec3 {
    let projected = shear - normal * shear.dot(normal);
    let len = projected.length();
    let rotated = if len > 0.0 {
        projected * (shear.length() / len)
    } else {
        projected
    };
    let tangential_velocity = relative_velocity - normal * relative_velocity.dot(normal);
    rotated + tangential_velocity * dt
}

/// Reduced mass of a pair (kg).
#[inline]
pub fn effective_mass(p: &Particles, i: usize, j: usize) -> f64 {
    p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j])
}

/// Force and torques a pair interaction exerts; j receives −`on_i`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    /// Force on particle i (N).
    pub on_i: DVec3,
    /// Torque on particle i about its centre (N·m).
    pub torque_i: DVec3,
    /// Torque on particle j about its centre (N·m).
    pub torque_j: DVec3,
}

impl PairForce {
    /// A pair force from its normal part `normal_force` (positive = tension, pulling i towards j)
    /// and its tangential part `tangential_on_i` (force on i), applied at the contact point.
    #[inline]
    pub fn new(
        kin: &PairKinematics,
        normal_force: f64,
        tangential_on_i: DVec3,
        r_i: f64,
        r_j: f64,
    ) -> Self {
        let on_i = kin.normal * normal_force + tangential_on_i;
        // Torque = lever arm × force: arm_i = r_i n with force F, arm_j = −r_j n with force −F.
        Self {
            on_i,
            torque_i: (kin.normal * r_i).cross(tangential_on_i),
            torque_j: (kin.normal * r_j).cross(tangential_on_i),
        }
    }
}

/// For each particle, the pair interactions it takes part in (compressed sparse rows). An entry
/// is `pair_index << 1 | side`, side 0 when the particle is i and 1 when it is j.
#[derive(Clone, Debug, Default)]
pub struct Incidence {
    offsets: Vec<u32>,
    entries: Vec<u32>,
}

impl Incidence {
    pub fn build(particle_count: usize, pairs: impl Iterator<Item = [u32; 2]> + Clone) -> Self {
        let mut offsets = vec![0u32; particle_count + 1];
        for [i, j] in pairs.clone() {
            offsets[i as usize + 1] += 1;
            offsets[j as usize + 1] += 1;
        }
        for k in 0..particle_count {
            offsets[k + 1] += offsets[k];
        }
        let mut fill = offsets.clone();
        let mut entries = vec![0u32; offsets[particle_count] as usize];
        for (k, [i, j]) in pairs.enumerate() {
            let k = k as u32;
            entries[fill[i as usize] as usize] = k << 1;
            fill[i as usize] += 1;
            entries[fill[j as usize] as usize] = (k << 1) | 1;
            fill[j as usize] += 1;
        }
        Self { offsets, entries }
    }

    /// Pair indices of particle `i` with the side it takes (0: i, 1: j).
    #[inline]
    pub fn of(&self, i: usize) -> impl Iterator<Item = (usize, u32)> + '_ {
        self.entries[self.offsets[i] as usize..self.offsets[i + 1] as usize]
            .iter()
            .map(|&e| ((e >> 1) as usize, e & 1))
    }

    /// Adds every pair force to the force and torque of its two particles, in parallel over
    /// particles and in a fixed order, so that results do not depend on the thread count.
    pub fn gather(&self, pair_forces: &[PairForce], force: &mut [DVec3], torque: &mut [DVec3]) {
        force
            .par_iter_mut()
            .zip(torque.par_iter_mut())
            .enumerate()
            .for_each(|(i, (f, t))| {
                for (k, side) in self.of(i) {
                    let pf = &pair_forces[k];
                    if side == 0 {
                        *f += pf.on_i;
                        *t += pf.torque_i;
                    } else {
                        *f -= pf.on_i;
                        *t += pf.torque_j;
                    }
                }
            });
    }
}
