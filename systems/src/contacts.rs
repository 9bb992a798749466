//! Unbonded particle contacts: compressive-only normal force and Coulomb friction (paper
//! section 4), evaluated over the Verlet candidate list that [`crate::neighbours`] maintains.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::interaction::{advance_shear, effective_mass, Incidence, PairForce, PairKinematics};
use crate::params::{ContactLaw, Damping, Dimension, Materials, SimClock};
use crate::particles::Particles;

/// Result of the frictional contact law for one step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactOutcome {
    pub force: PairForce,
    /// Tangential displacement to store for the next step (zero once the pair separates).
    pub shear: DVec3,
    /// Whether the tangential force sits on the Coulomb limit μ|Fn|.
    pub sliding: bool,
}

/// Frictional contact law: Fn = kn·un for un < 0 (no force in tension), tangential spring kt·u_t
/// limited by Coulomb's μ|Fn|, and the optional normal dashpot `dashpot` (N·s/m).
#[inline]
pub fn frictional_contact(
    kin: &PairKinematics,
    r_i: f64,
    r_j: f64,
    law: &ContactLaw,
    dashpot: f64,
    shear: DVec3,
    dt: f64,
) -> ContactOutcome {
    let un = kin.distance - (r_i + r_j);
    if un >= 0.0 {
        return ContactOutcome {
            force: PairForce::default(),
            shear: DVec3::ZERO,
            sliding: false,
        };
    }
    // Compressive only: the dashpot may reduce the repulsion but never turn it into attraction.
    let normal_force = (law.kn * un + dashpot * kin.normal_velocity()).min(0.0);
    let mut shear = advance_shear(shear, kin.normal, kin.relative_velocity, dt);
    let limit = law.friction * normal_force.abs();
    let trial = law.kt * shear.length();
    let sliding = trial > limit;
    if sliding {
        shear *= if trial > 0.0 { limit / trial } else { 0.0 };
    }
    ContactOutcome {
        force: PairForce::new(kin, normal_force, law.kt * shear),
        shear,
        sliding,
    }
}

/// One unbonded candidate pair of the Verlet list.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub i: u32,
    pub j: u32,
    /// Tangential relative displacement u_t (m).
    pub shear: DVec3,
}

/// The unbonded candidate pairs of an assembly and their last forces. Bonded pairs (intact or
/// broken) are never listed here: [`crate::bonds`] handles them.
#[derive(Component, Clone, Debug, Default)]
pub struct Contacts {
    /// Sorted by (i, j).
    pub list: Vec<Contact>,
    pub forces: Vec<PairForce>,
    pub incidence: Incidence,
}

impl Contacts {
    /// Replaces the candidate list, keeping the tangential history of pairs present in both.
    /// `pairs` must be sorted by (i, j).
    pub fn replace(&mut self, particle_count: usize, pairs: Vec<[u32; 2]>) {
        let mut old = self.list.iter().peekable();
        let mut list = Vec::with_capacity(pairs.len());
        for [i, j] in pairs {
            while old.next_if(|c| (c.i, c.j) < (i, j)).is_some() {}
            let shear = match old.peek() {
                Some(c) if (c.i, c.j) == (i, j) => c.shear,
                _ => DVec3::ZERO,
            };
            list.push(Contact { i, j, shear });
        }
        self.incidence = Incidence::build(particle_count, list.iter().map(|c| [c.i, c.j]));
        self.forces = vec![PairForce::default(); list.len()];
        self.list = list;
    }
}

/// Forces stage: frictional contact forces of all unbonded candidate pairs.
pub fn contact_forces(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    materials: Res<Materials>,
    dim: Res<Dimension>,
    mut assembly: Query<(&mut Particles, &mut Contacts)>,
) {
    let planar = *dim == Dimension::D2;
    for (mut particles, mut contacts) in &mut assembly {
        let p = &*particles;
        let Contacts { list, forces, .. } = &mut *contacts;
        list.par_iter_mut()
            .zip(forces.par_iter_mut())
            .with_min_len(256)
            .for_each(|(c, f)| {
                let (i, j) = (c.i as usize, c.j as usize);
                let kin = PairKinematics::between(p, i, j, planar);
                let law = materials.contact_law(p.material[i], p.material[j]);
                let dashpot = damping.normal_dashpot(|| effective_mass(p, i, j), law.kn);
                let out = frictional_contact(
                    &kin,
                    p.radius[i],
                    p.radius[j],
                    law,
                    dashpot,
                    c.shear,
                    clock.dt,
                );
                c.shear = out.shear;
                *f = out.force;
            });
        let p = &mut *particles;
        contacts
            .incidence
            .gather(&contacts.forces, &p.radius, &mut p.force, &mut p.torque);
    }
}
