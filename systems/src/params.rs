//! Model parameters shared by the physics systems: dimension, materials, damping, gravity, clock.
//!
//! SI units everywhere. In 2D a particle is a disc of unit thickness (1 m), so stiffnesses are
//! N/m per metre of thickness (= Pa) and strengths N per metre of thickness (= N/m), exactly as
//! the paper quotes them (kn = 1.61129e10 Pa, Rn = 0.29e5 N/m).

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

/// Discs of unit thickness in the x–y plane (2D) or spheres (3D).
#[derive(Resource, Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Dimension {
    D2,
    D3,
}

impl Dimension {
    /// Volume of a particle of radius `r` (m³; in 2D the area times the unit thickness).
    pub fn particle_volume(self, r: f64) -> f64 {
        match self {
            Dimension::D2 => std::f64::consts::PI * r * r,
            Dimension::D3 => 4.0 / 3.0 * std::f64::consts::PI * r * r * r,
        }
    }

    /// Moment of inertia of a particle of mass `m` and radius `r` about an axis through its
    /// centre: a solid disc (m r²/2) or a solid sphere (2 m r²/5).
    pub fn particle_inertia(self, m: f64, r: f64) -> f64 {
        match self {
            Dimension::D2 => 0.5 * m * r * r,
            Dimension::D3 => 0.4 * m * r * r,
        }
    }

    /// The largest coordination number of a dense packing of equal particles (hexagonal: 6,
    /// face-centred cubic: 12); used to bound the stiffness a particle can feel.
    pub fn max_coordination(self) -> f64 {
        match self {
            Dimension::D2 => 6.0,
            Dimension::D3 => 12.0,
        }
    }

    pub fn spatial_dims(self) -> usize {
        match self {
            Dimension::D2 => 2,
            Dimension::D3 => 3,
        }
    }
}

/// Micro parameters of one rock material (paper section 4 and 6).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Material {
    /// Particle density ρ (kg/m³).
    pub density: f64,
    /// Normal interface stiffness kn (N/m; 2D: N/m per m of thickness).
    pub kn: f64,
    /// Tangential interface stiffness kt (N/m; 2D: N/m per m of thickness).
    pub kt: f64,
    /// Tensile bond strength Rn (N; 2D: N per m of thickness).
    pub rn: f64,
    /// Shear bond strength Rt (N; 2D: N per m of thickness).
    pub rt: f64,
    /// Coulomb friction coefficient μ of unbonded particle contacts (–).
    pub friction: f64,
}

/// Stiffness and friction of an unbonded frictional contact.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactLaw {
    /// Normal contact stiffness (N/m).
    pub kn: f64,
    /// Tangential contact stiffness (N/m).
    pub kt: f64,
    /// Coulomb friction coefficient μ (–).
    pub friction: f64,
}

/// Contact laws of every pair of materials, indexed by particle material ids.
#[derive(Resource, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Materials {
    pub list: Vec<Material>,
    pair_laws: Vec<ContactLaw>,
}

impl Materials {
    /// Unbonded contacts between two materials use the mean of their stiffnesses and friction.
    pub fn new(list: Vec<Material>) -> Self {
        let n = list.len();
        let mut pair_laws = Vec::with_capacity(n * n);
        for a in &list {
            for b in &list {
                pair_laws.push(ContactLaw {
                    kn: 0.5 * (a.kn + b.kn),
                    kt: 0.5 * (a.kt + b.kt),
                    friction: 0.5 * (a.friction + b.friction),
                });
            }
        }
        Self { list, pair_laws }
    }

    #[inline]
    pub fn contact_law(&self, a: u16, b: u16) -> &ContactLaw {
        &self.pair_laws[a as usize * self.list.len() + b as usize]
    }
}

/// How kinetic energy is dissipated.
#[derive(Resource, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Damping {
    /// No damping: energy is conserved up to the integrator's error.
    None,
    /// Cundall's local non-viscous damping: each force and torque component is reduced by
    /// `coefficient`·|F|·sign(v) (0 ≤ coefficient < 1). Good for quasi-static loading.
    Local { coefficient: f64 },
    /// Viscous dashpot in the normal direction of every bond and contact, with the damping
    /// coefficient c = 2·ratio·√(m_eff·kn) (ratio = fraction of critical damping, 0 ≤ ratio ≤ 1).
    /// Good for dynamic problems such as cutting.
    Viscous { ratio: f64 },
}

impl Damping {
    /// Normal dashpot coefficient for a pair of effective mass `m_eff()` and stiffness `kn`
    /// (the mass is only computed for viscous damping).
    #[inline]
    pub fn normal_dashpot(&self, m_eff: impl FnOnce() -> f64, kn: f64) -> f64 {
        match *self {
            Damping::Viscous { ratio } => 2.0 * ratio * (m_eff() * kn).sqrt(),
            _ => 0.0,
        }
    }
}

/// Uniform body-force acceleration (m/s²).
#[derive(
    Resource, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize,
)]
pub struct Gravity(pub glam::DVec3);

/// Simulated time: the step size, the time of the current state and the steps taken.
#[derive(Resource, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SimClock {
    /// Time step Δt (s).
    pub dt: f64,
    /// Time of the current state (s).
    pub time: f64,
    /// Steps completed.
    pub step: u64,
}

impl SimClock {
    pub fn new(dt: f64) -> Self {
        Self {
            dt,
            time: 0.0,
            step: 0,
        }
    }
}
