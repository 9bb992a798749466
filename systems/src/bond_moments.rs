//! Bonds that carry a moment: the parallel-bond idea of Potyondy & Cundall (2004) added to the
//! paper's bond law, as a plugin. Without it a bond transmits a force only (eqs 1–2) and bonded
//! particles roll on each other freely; with it each intact bond is also a short elastic beam of
//! circular section (3D, radius R̄) or a strip of width 2R̄ and unit thickness (2D) that resists
//! the relative rotation of its two particles:
//!
//! - bending: M_b = k_b·θ_b with k_b = kn·I/A, twisting (3D): M_t = k_tw·θ_t with k_tw = kt·J/A,
//!   where θ is the rotation of particle j relative to i accumulated since bonding (θ_b its part
//!   about an axis in the bond's cross-section, θ_t its part about the bond axis) and kn/A, kt/A
//!   the bond's stiffness per unit area. Section: 3D A = πR̄², I = πR̄⁴/4, J = πR̄⁴/2; 2D
//!   A = 2R̄, I = 2R̄³/3.
//! - strength: the largest normal and shear stresses on the section, from force and moment
//!   together, against the tensile strength σ̄ = Rn/A and the shear strength τ̄ = Rt/A:
//!   σ = Fn/A + β·|M_b|·R̄/I ≥ σ̄ or τ = |F_t|/A + β·|M_t|·R̄/J ≥ τ̄ breaks the bond, i.e.
//!   Fn/Rn + β·|M_b|·(A R̄/I)/Rn ≥ 1 or |F_t|/Rt + β·|M_t|·(A R̄/J)/Rt ≥ 1. β ∈ [0, 1] is the
//!   moment-contribution factor of Itasca's linear parallel bond (PFC 5): β = 1 is Potyondy &
//!   Cundall's parallel bond, β = 0 a bond whose moments stiffen it against rolling and twisting
//!   but do not weaken it. Without moments this is eq (2) itself, so the paper's law is the
//!   special case R̄ = 0.
//!
//! R̄ = λ·min(r_i, r_j); the radius ratio λ and β are a material's micro parameters (a bond
//! between two materials takes the means of theirs). A bond broken by either criterion becomes the frictional
//! contact of the paper; contacts that were never bonded carry no moment.
//!
//! The moments ride on the bond pass ([`crate::bond_forces`]): right after an intact bond's force
//! law, with its particles' state still in cache, [`BondMoment::after_force_law`] turns the bond,
//! computes its moment and breaks it when the combined stresses exceed its strength (a bond
//! broken here has carried its force of this step, as eq (2)'s would have done had it broken a
//! step later); the pair-force gather ([`crate::interaction::apply_pair_forces`]) adds the
//! moments to the particles' torques. One pass over the bonds instead of two: the plugin only
//! gives the assembly its [`BondMoments`].

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::bonds::{contact_strain_energy, Bond, BondLaw, Bonds};
use crate::dim::Dim;
use crate::interaction::ContactRecord;
use crate::params::{Dimension, Materials};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::Simulation;

/// The section of one bond: its stiffnesses against relative rotation and the factors that turn
/// its moments into the force-like terms of the strength criteria.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct BondSection {
    /// k_b = kn·I/A (N·m/rad; 2D per m of thickness).
    pub bending_stiffness: f64,
    /// k_tw = kt·J/A (N·m/rad); 0 in 2D, where discs do not twist.
    pub twisting_stiffness: f64,
    /// β·A·R̄/I (1/m): |M_b| times it adds to Fn in the tensile criterion.
    pub bending_lever: f64,
    /// β·A·R̄/J (1/m): |M_t| times it adds to |F_t| in the shear criterion.
    pub twisting_lever: f64,
}

impl BondSection {
    /// The section of radius `bond_radius` (m) of a bond with stiffnesses `kn`, `kt` and
    /// moment-contribution factor `beta`.
    pub fn new(dim: Dimension, bond_radius: f64, kn: f64, kt: f64, beta: f64) -> Self {
        let r = bond_radius;
        let lever = |c: f64| if r > 0.0 { beta * c / r } else { 0.0 };
        match dim {
            // A = πR², I = πR⁴/4, J = πR⁴/2: I/A = R²/4, J/A = R²/2.
            Dimension::D3 => Self {
                bending_stiffness: kn * r * r / 4.0,
                twisting_stiffness: kt * r * r / 2.0,
                bending_lever: lever(4.0),
                twisting_lever: lever(2.0),
            },
            // A = 2R (unit thickness), I = (2R)³/12 = 2R³/3: I/A = R²/3.
            Dimension::D2 => Self {
                bending_stiffness: kn * r * r / 3.0,
                twisting_stiffness: 0.0,
                bending_lever: lever(3.0),
                twisting_lever: 0.0,
            },
        }
    }

    /// The moment at which an unloaded bond (Fn = 0) breaks in pure bending: Rn/(β A R̄/I)
    /// (N·m; infinite for β = 0).
    pub fn bending_strength(&self, rn: f64) -> f64 {
        rn / self.bending_lever
    }

    /// The moment at which an unloaded bond breaks in pure twisting: Rt/(β A R̄/J) (N·m).
    pub fn twisting_strength(&self, rt: f64) -> f64 {
        rt / self.twisting_lever
    }
}

/// The moment state of every bond of the assembly, parallel to [`Bonds::list`].
#[derive(Component, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct BondMoments {
    pub sections: Vec<BondSection>,
    /// θ_b: the bending rotation of j relative to i (rad), kept in the bond's cross-section.
    pub bending: Vec<DVec3>,
    /// θ_t: the twist of j relative to i about the bond axis (rad).
    pub twist: Vec<f64>,
    /// The moment the bond exerts on particle i this step (N·m; j receives its opposite); zero
    /// once broken.
    pub moment_on_i: Vec<DVec3>,
    /// Bonds broken by the combined criterion, over the run (a part of those broken in all).
    pub broken_by_moment: u64,
}

/// The plugin: per material (indexed by material id), the radius ratio λ (0 for a material
/// whose bonds carry no moment) and the moment-contribution factor β.
pub struct BondMomentPhysics {
    pub radius_ratio: Vec<f64>,
    pub moment_contribution: Vec<f64>,
}

impl Physics for BondMomentPhysics {
    fn build(self, sim: &mut Simulation) {
        let dim = *sim.world.resource::<Dimension>();
        let moments = self.moments_of(dim, sim.particles(), sim.bonds());
        let assembly = sim.assembly();
        sim.world.entity_mut(assembly).insert(moments);
        sim.save_component::<BondMoments>();
    }
}

impl BondMomentPhysics {
    /// The critical time step of `setup` with these moments: its particles' and tools' bound
    /// with the moments' rotational one added (see [`rotation_time_step`]).
    pub fn critical_time_step(&self, setup: &crate::AssemblySetup) -> f64 {
        let moments = self.moments_of(setup.dimension, &setup.particles, &setup.bonds);
        let rotation =
            rotation_time_step(setup.dimension, &setup.particles, &moments, &setup.bonds);
        combined_time_step(setup.critical_time_step(), rotation)
    }

    /// Each bond's section from its particles' radii and materials, and its law's kn and kt.
    pub fn moments_of(&self, dim: Dimension, p: &Particles, bonds: &Bonds) -> BondMoments {
        let sections: Vec<BondSection> = bonds
            .list
            .iter()
            .map(|b| {
                let (i, j) = (b.i as usize, b.j as usize);
                let mean = |v: &[f64]| {
                    let of = |m: u16| v.get(m as usize).copied().unwrap_or(0.0);
                    0.5 * (of(p.material[i]) + of(p.material[j]))
                };
                let ratio = mean(&self.radius_ratio);
                let beta = mean(&self.moment_contribution);
                let law = &bonds.laws[b.law as usize];
                BondSection::new(
                    dim,
                    ratio * p.radius[i].min(p.radius[j]),
                    law.kn,
                    law.kt,
                    beta,
                )
            })
            .collect();
        let n = sections.len();
        BondMoments {
            sections,
            bending: vec![DVec3::ZERO; n],
            twist: vec![0.0; n],
            moment_on_i: vec![DVec3::ZERO; n],
            broken_by_moment: 0,
        }
    }
}

/// What one step does to one bond: its new rotation state, its moment on i, whether it holds.
struct MomentStep {
    bending: DVec3,
    twist: f64,
    moment_on_i: DVec3,
    intact: bool,
    /// The strain energy a bond broken in this step held: its springs' and its moments' (J).
    released_energy: f64,
}

impl BondSection {
    /// ½ k_b |θ_b|² + ½ k_tw θ_t² (J).
    pub fn moment_energy(&self, bending: DVec3, twist: f64) -> f64 {
        0.5 * (self.bending_stiffness * bending.length_squared()
            + self.twisting_stiffness * twist * twist)
    }
}

/// Advances one intact bond's relative rotation by (ω_j − ω_i)·Δt (the bending part kept in the
/// current cross-section, as the shear displacement is), computes its moment and tests the
/// combined stresses against the strengths.
#[inline]
fn moment_step<D: Dim>(
    p: &Particles,
    (bond, law): (&Bond, &BondLaw),
    section: &BondSection,
    (bending, twist): (DVec3, f64),
    dt: f64,
) -> MomentStep {
    let (i, j) = (bond.i as usize, bond.j as usize);
    // The bond axis only: the relative velocity the bond law needed is not needed here.
    let d = D::in_plane(p.position[j] - p.position[i]);
    let distance = D::length_squared(d).sqrt();
    let normal = if distance > 0.0 {
        d / distance
    } else {
        DVec3::X
    };
    let (bending_before, twist_before) = (bending, twist);
    let spin = D::about_normal(p.angular_velocity[j] - p.angular_velocity[i]) * dt;
    // In 2D the spin is about z, normal to every bond: all bending, no twist.
    let twist = twist + D::dot(spin, normal);
    let turned = bending + spin;
    let bending = turned - normal * D::dot(turned, normal);
    let bending_moment = bending * section.bending_stiffness;
    let twisting_moment = twist * section.twisting_stiffness;
    // Eq (1)'s forces of this step, from the same state the bond law saw.
    let fn_tension = law.kn * (distance - bond.rest_length);
    let ft = law.kt * D::length_squared(bond.shear).sqrt();
    let tensile = fn_tension + bending_moment.length() * section.bending_lever;
    let shear = ft + twisting_moment.abs() * section.twisting_lever;
    if tensile > law.rn || shear > law.rt {
        let kin = D::kinematics(p, i, j);
        let springs = crate::bonds::midstep_energy::<D>(
            &kin,
            (fn_tension, distance - bond.rest_length),
            (law.kt * bond.shear, bond.shear),
            dt,
        );
        return MomentStep {
            bending: DVec3::ZERO,
            twist: 0.0,
            moment_on_i: DVec3::ZERO,
            intact: false,
            // The rotation before this step's turn: the moments' energy half a step back.
            released_energy: springs + section.moment_energy(bending_before, twist_before),
        };
    }
    MomentStep {
        bending,
        twist,
        // The bond resists j's rotation relative to i: it turns i along with it.
        moment_on_i: bending_moment + normal * twisting_moment,
        intact: true,
        released_energy: 0.0,
    }
}

impl BondMoments {
    /// The moment state of consecutive runs of `size` bonds, in the order of [`Bonds::list`],
    /// for a bond pass that takes its bonds `size` at a time.
    pub fn per_chunk(
        &mut self,
        size: usize,
    ) -> impl IndexedParallelIterator<Item = MomentChunk<'_>> {
        self.sections
            .par_chunks(size)
            .zip(self.bending.par_chunks_mut(size))
            .zip(self.twist.par_chunks_mut(size))
            .zip(self.moment_on_i.par_chunks_mut(size))
            .map(|(((sections, bending), twist), on_i)| MomentChunk {
                sections,
                bending,
                twist,
                on_i,
            })
    }
}

/// The moment state of a run of consecutive bonds.
pub struct MomentChunk<'a> {
    pub(crate) sections: &'a [BondSection],
    pub(crate) bending: &'a mut [DVec3],
    pub(crate) twist: &'a mut [f64],
    pub(crate) on_i: &'a mut [DVec3],
}

impl MomentChunk<'_> {
    /// The `k`-th bond's of the run.
    pub fn bond(&mut self, k: usize) -> BondMoment<'_> {
        BondMoment {
            section: &self.sections[k],
            bending: &mut self.bending[k],
            twist: &mut self.twist[k],
            on_i: &mut self.on_i[k],
        }
    }
}

/// One bond's moment state, borrowed for its step in the bond pass.
pub struct BondMoment<'a> {
    section: &'a BondSection,
    bending: &'a mut DVec3,
    twist: &'a mut f64,
    on_i: &'a mut DVec3,
}

impl BondMoment<'_> {
    /// The moment step of a bond its force law left intact this step (its new shear already in
    /// `bond`): turns it, sets its moment on i, and breaks it when the combined criterion is
    /// exceeded, booking in `record` the energy it released. True when it broke here.
    pub fn after_force_law<D: Dim>(
        self,
        p: &Particles,
        (bond, law): (&mut Bond, &BondLaw),
        record: &mut ContactRecord,
        materials: &Materials,
        dt: f64,
    ) -> bool {
        let state = (*self.bending, *self.twist);
        let step = moment_step::<D>(p, (&*bond, law), self.section, state, dt);
        (*self.bending, *self.twist, *self.on_i) = (step.bending, step.twist, step.moment_on_i);
        if step.intact {
            return false;
        }
        // As eq (2)'s breaking does: the contact that follows starts unsheared.
        bond.intact = false;
        bond.shear = DVec3::ZERO;
        // The contact that follows holds ½ kn un² of the pair's overlap.
        let (i, j) = (bond.i as usize, bond.j as usize);
        let contact = materials.contact_law(p.material[i], p.material[j]);
        let kin = D::kinematics(p, i, j);
        record.released_energy = step.released_energy
            - contact_strain_energy::<D>(&kin, p.radius[i] + p.radius[j], contact, dt);
        true
    }

    /// A broken bond carries no moment; in the step eq (2) broke it, it also lets go of its
    /// moments' energy, added to the release `record` holds.
    pub fn release(self, record: &mut ContactRecord) {
        if *self.bending != DVec3::ZERO || *self.twist != 0.0 {
            record.released_energy += self.section.moment_energy(*self.bending, *self.twist);
            (*self.bending, *self.twist) = (DVec3::ZERO, 0.0);
        }
        *self.on_i = DVec3::ZERO;
    }
}

/// The stable time step the bond moments allow on their own (s): the rotational analogue of
/// [`crate::timestep::critical_time_step`]'s bound, each particle turning against Z bonds of
/// its stiffest section (ω² ≤ 2·Z·(k_b + k_tw)/I, Δt = 2/ω), or infinity without moments.
/// Both bounds are bounds on Gershgorin row sums, which add: the step of the two together is
/// [`combined_time_step`].
pub fn rotation_time_step(
    dim: Dimension,
    p: &Particles,
    moments: &BondMoments,
    bonds: &Bonds,
) -> f64 {
    let z = dim.max_coordination();
    let mut stiffest = vec![0.0f64; p.len()];
    for (b, s) in bonds.list.iter().zip(&moments.sections) {
        let k = s.bending_stiffness + s.twisting_stiffness;
        for i in [b.i as usize, b.j as usize] {
            stiffest[i] = stiffest[i].max(k);
        }
    }
    (0..p.len())
        .filter(|&i| stiffest[i] > 0.0)
        .map(|i| 2.0 * (p.inertia[i] / (2.0 * z * stiffest[i])).sqrt())
        .fold(f64::INFINITY, f64::min)
}

/// The stable step of two stiffness contributions whose frequency bounds add: ω² = ω₁² + ω₂²
/// with Δt = 2/ω.
pub fn combined_time_step(a: f64, b: f64) -> f64 {
    1.0 / (1.0 / (a * a) + 1.0 / (b * b)).sqrt()
}
