//! The particles of a granular assembly: one ECS component holding dense per-particle arrays,
//! indexed by particle slot, so that the hot loops run over contiguous memory with rayon.

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::params::{Dimension, Material};

/// Translational and rotational state of every particle (SI units). A particle's slot is its
/// index in these arrays; slots never change during a run.
#[derive(Component, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Particles {
    /// Centre position x (m).
    pub position: Vec<DVec3>,
    /// Velocity v (m/s), at the half step in the leapfrog scheme.
    pub velocity: Vec<DVec3>,
    /// Angular velocity ω (rad/s); only its z component is used in 2D.
    pub angular_velocity: Vec<DVec3>,
    /// Force accumulated in the PairForces and Forces stages (N; 2D: N per m of thickness).
    pub force: Vec<DVec3>,
    /// Torque accumulated in the PairForces and Forces stages (N·m; 2D: per m of thickness).
    pub torque: Vec<DVec3>,
    /// Radius r (m).
    pub radius: Vec<f64>,
    /// Mass m (kg; 2D: kg per m of thickness).
    pub mass: Vec<f64>,
    /// Moment of inertia I (kg·m²; 2D: per m of thickness).
    pub inertia: Vec<f64>,
    /// Index into the [`crate::params::Materials`] list.
    pub material: Vec<u16>,
}

impl Particles {
    /// Particles at rest with mass and inertia from the material density and the dimension.
    pub fn new(
        dim: Dimension,
        positions: Vec<DVec3>,
        radii: Vec<f64>,
        material_ids: Vec<u16>,
        materials: &[Material],
    ) -> Self {
        assert_eq!(positions.len(), radii.len());
        assert_eq!(positions.len(), material_ids.len());
        let n = positions.len();
        let mass: Vec<f64> = radii
            .iter()
            .zip(&material_ids)
            .map(|(&r, &m)| materials[m as usize].density * dim.particle_volume(r))
            .collect();
        let inertia = mass
            .iter()
            .zip(&radii)
            .map(|(&m, &r)| dim.particle_inertia(m, r))
            .collect();
        Self {
            position: positions,
            velocity: vec![DVec3::ZERO; n],
            angular_velocity: vec![DVec3::ZERO; n],
            force: vec![DVec3::ZERO; n],
            torque: vec![DVec3::ZERO; n],
            radius: radii,
            mass,
            inertia,
            material: material_ids,
        }
    }

    pub fn len(&self) -> usize {
        self.position.len()
    }

    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// The first particle whose position or velocity is no longer finite: the sign that an
    /// explicit run went unstable.
    pub fn first_non_finite(&self) -> Option<usize> {
        (0..self.len()).find(|&i| {
            !(self.position[i].is_finite()
                && self.velocity[i].is_finite()
                && self.angular_velocity[i].is_finite())
        })
    }

    /// Total kinetic energy, translational and rotational (J; 2D: per m of thickness).
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.len())
            .map(|i| {
                0.5 * self.mass[i] * self.velocity[i].length_squared()
                    + 0.5 * self.inertia[i] * self.angular_velocity[i].length_squared()
            })
            .sum()
    }
}
