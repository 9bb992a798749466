//! Model parameters shared by the physics systems: dimension, materials, damping, gravity, clock.
//!
//! SI units everywhere. In 2D a particle is a disc of unit thickness (1 m), so stiffnesses are
//! N/m per metre of thickness (= Pa) and strengths N per metre of thickness (= N/m), exactly as
//! the paper quotes them (kn = 1.61129e10 Pa, Rn = 0.29e5 N/m).

use bevy_ecs::prelude::*;
use glam::DVec3;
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

    /// The solid fraction of the densest packing of equal particles: hexagonal discs, π/(2√3),
    /// or face-centred cubic spheres, π/(3√2).
    pub fn densest_packing_fraction(self) -> f64 {
        match self {
            Dimension::D2 => 0.9069,
            Dimension::D3 => 0.7405,
        }
    }

    /// `v` with the components this dimension lacks dropped: its z in 2D.
    pub fn in_plane(self, v: DVec3) -> DVec3 {
        match self {
            Dimension::D2 => v.with_z(0.0),
            Dimension::D3 => v,
        }
    }

    /// The narrowest side of a box of sides `extent` (m): in 2D of x and y only.
    pub fn narrowest_side(self, extent: DVec3) -> f64 {
        match self {
            Dimension::D2 => extent.x.min(extent.y),
            Dimension::D3 => extent.min_element(),
        }
    }

    /// The diameter of the disc (2D, per m of thickness) or the sphere (3D) of volume `volume`
    /// (m): the inverse of [`Dimension::particle_volume`], doubled.
    pub fn equivalent_diameter(self, volume: f64) -> f64 {
        match self {
            Dimension::D2 => (4.0 * volume / std::f64::consts::PI).sqrt(),
            Dimension::D3 => (6.0 * volume / std::f64::consts::PI).cbrt(),
        }
    }

    /// A bonded packing's elastic modulus E as the group that does not change with the
    /// particle size r at fixed micro parameters: E/kn in 2D (kn in Pa), E·r/kn in 3D (kn in
    /// N/m).
    pub fn modulus_group(self, young: f64, kn: f64, r: f64) -> f64 {
        match self {
            Dimension::D2 => young / kn,
            Dimension::D3 => young * r / kn,
        }
    }

    /// A bonded packing's strength σ as the group that does not change with the particle size
    /// r: σ·r/Rn in 2D (Rn in N/m), σ·r²/Rn in 3D (Rn in N).
    pub fn strength_group(self, strength: f64, rn: f64, r: f64) -> f64 {
        match self {
            Dimension::D2 => strength * r / rn,
            Dimension::D3 => strength * r * r / rn,
        }
    }

    /// The factors on the stiffnesses and on the strengths that keep a material's E and σ when
    /// every particle radius is scaled by `s`: (1, s) in 2D and (s, s²) in 3D (the groups
    /// above held).
    pub fn size_scaling(self, s: f64) -> (f64, f64) {
        match self {
            Dimension::D2 => (1.0, s),
            Dimension::D3 => (s, s * s),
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
    /// Damping ratio ζ of the dashpots of unbonded contacts (–; from the coefficient of
    /// restitution by [`damping_ratio_of_restitution`]; 0: elastic contacts).
    #[serde(default)]
    pub contact_damping_ratio: f64,
    /// Damping ratio ζ of the dashpots of intact bonds (–; 0: elastic bonds).
    #[serde(default)]
    pub bond_damping_ratio: f64,
}

/// Stiffness, friction and damping of an unbonded frictional contact.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactLaw {
    /// Normal contact stiffness (N/m).
    pub kn: f64,
    /// Tangential contact stiffness (N/m).
    pub kt: f64,
    /// Coulomb friction coefficient μ (–).
    pub friction: f64,
    /// Damping ratio ζ of the normal and tangential dashpots (–; 0: elastic).
    #[serde(default)]
    pub damping_ratio: f64,
}

/// The damping ratio of a linear spring–dashpot contact whose coefficient of restitution is `e`
/// (0 < e ≤ 1): ζ = −ln e / √(π² + ln² e). A normal impact lasts half a damped period, over
/// which the relative velocity is multiplied by exp(−ζπ/√(1 − ζ²)) = e.
pub fn damping_ratio_of_restitution(e: f64) -> f64 {
    let l = e.ln();
    -l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

/// The dashpot coefficients of one pair (N·s/m): the pair's own (from its restitution or
/// damping ratio) on the normal and tangential springs, and the global `Viscous` one on the
/// normal spring.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Dashpot {
    pub normal: f64,
    pub tangential: f64,
    /// The global `Viscous` dashpot; on an unbonded contact it may reduce the repulsion but
    /// never turn it into attraction, as it always has.
    pub viscous: f64,
}

impl Dashpot {
    /// Whether a pair whose own damping ratio is `ratio` has no dashpots under `damping`,
    /// whatever its mass.
    #[inline]
    pub fn none(damping: &Damping, ratio: f64) -> bool {
        ratio == 0.0 && damping.viscous_ratio() == 0.0
    }

    /// c = 2ζ√(m*·k) on each spring for a pair of reduced mass `m_eff()` (only computed when a
    /// dashpot is there), with the pair's own ratio ζ = `ratio` and the global `Viscous` ratio.
    #[inline]
    pub fn of(
        damping: &Damping,
        ratio: f64,
        kn: f64,
        kt: f64,
        m_eff: impl FnOnce() -> f64,
    ) -> Self {
        if Self::none(damping, ratio) {
            return Self::default();
        }
        let viscous = damping.viscous_ratio();
        let m = m_eff();
        let normal_scale = 2.0 * (m * kn).sqrt();
        Self {
            normal: ratio * normal_scale,
            tangential: 2.0 * ratio * (m * kt).sqrt(),
            viscous: viscous * normal_scale,
        }
    }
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
                    damping_ratio: 0.5 * (a.contact_damping_ratio + b.contact_damping_ratio),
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
    /// The fraction of critical damping of the global `Viscous` dashpot (0 for the others).
    #[inline]
    pub fn viscous_ratio(&self) -> f64 {
        match *self {
            Damping::Viscous { ratio } => ratio,
            _ => 0.0,
        }
    }

    /// Cundall's local damping coefficient α (0 for the others).
    #[inline]
    pub fn local_coefficient(&self) -> f64 {
        match *self {
            Damping::Local { coefficient } => coefficient,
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
