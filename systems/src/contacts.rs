//! Unbonded particle contacts: compressive-only normal force and Coulomb friction (paper
//! section 4), evaluated over the Verlet candidate list that [`crate::neighbours`] maintains.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::dim::Dim;
use crate::interaction::{
    advance_shear, effective_mass, ContactRecord, Incidence, PairForce, PairKinematics,
};
use crate::params::{ContactLaw, Damping, Materials, SimClock};
use crate::particles::Particles;

/// Result of the frictional contact law for one step.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactOutcome {
    pub force: PairForce,
    /// Tangential displacement to store for the next step (zero once the pair separates).
    pub shear: DVec3,
    /// Forces, slip and sliding of this step (no friction work carried over yet).
    pub record: ContactRecord,
}

/// Frictional contact law: Fn = kn·un for un < 0 (no force in tension), tangential spring kt·u_t
/// limited by Coulomb's μ|Fn|, and the optional normal dashpot `dashpot` (N·s/m).
#[inline]
pub fn frictional_contact<D: Dim>(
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
            record: ContactRecord::default(),
        };
    }
    // Compressive only: the dashpot may reduce the repulsion but never turn it into attraction.
    let normal_force = (law.kn * un + dashpot * kin.normal_velocity::<D>()).min(0.0);
    let mut shear = advance_shear::<D>(shear, kin.normal, kin.relative_velocity, dt);
    let limit = law.friction * normal_force.abs();
    let trial = law.kt * D::length_squared(shear).sqrt();
    let sliding = trial > limit;
    if sliding {
        shear *= if trial > 0.0 { limit / trial } else { 0.0 };
    }
    let tangential = law.kt * shear;
    ContactOutcome {
        force: PairForce::new::<D>(kin, normal_force, tangential),
        shear,
        record: ContactRecord {
            normal_force,
            tangential_force: tangential,
            slip_velocity: D::tangential(kin.relative_velocity, kin.normal),
            sliding,
            friction_work: 0.0,
        },
    }
}

/// One unbonded candidate pair of the Verlet list.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Contact {
    pub i: u32,
    pub j: u32,
    /// Tangential relative displacement u_t (m).
    pub shear: DVec3,
}

/// Friction work of a pair that left the candidate list before the heat model collected it.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ReleasedWork {
    pub i: u32,
    pub j: u32,
    /// J (2D per m of thickness).
    pub work: f64,
}

/// The unbonded candidate pairs of an assembly, their last forces and their contact records.
/// Bonded pairs (intact or broken) are never listed here: [`crate::bonds`] handles them.
#[derive(Component, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Contacts {
    /// Sorted by (i, j).
    pub list: Vec<Contact>,
    pub forces: Vec<PairForce>,
    /// What the contact law computed for each pair in the last step.
    pub records: Vec<ContactRecord>,
    pub incidence: Incidence,
    /// Friction work of pairs dropped by a rebuild before it was collected; whoever collects
    /// friction work (the heat model) empties it, so no work is lost with a dropped pair.
    pub released: Vec<ReleasedWork>,
}

impl Contacts {
    /// Replaces the candidate list, keeping the tangential history and the uncollected friction
    /// work of pairs present in both. `pairs` must be sorted by (i, j).
    pub fn replace(&mut self, particle_count: usize, pairs: Vec<[u32; 2]>) {
        let mut old = self.list.iter().zip(&self.records).peekable();
        let mut list = Vec::with_capacity(pairs.len());
        let mut records = Vec::with_capacity(pairs.len());
        let released = &mut self.released;
        let mut release = |(c, r): (&Contact, &ContactRecord)| {
            if r.friction_work != 0.0 {
                released.push(ReleasedWork {
                    i: c.i,
                    j: c.j,
                    work: r.friction_work,
                });
            }
        };
        for [i, j] in pairs {
            while let Some(gone) = old.next_if(|(c, _)| (c.i, c.j) < (i, j)) {
                release(gone);
            }
            let (shear, record) = match old.peek() {
                Some((c, r)) if (c.i, c.j) == (i, j) => (c.shear, **r),
                _ => (DVec3::ZERO, ContactRecord::default()),
            };
            list.push(Contact { i, j, shear });
            records.push(record);
        }
        old.for_each(release);
        self.incidence = Incidence::build(particle_count, list.iter().map(|c| [c.i, c.j]));
        self.forces = vec![PairForce::default(); list.len()];
        self.list = list;
        self.records = records;
    }
}

/// PairForces stage: frictional contact forces of all unbonded candidate pairs (applied to the
/// particles by [`crate::interaction::apply_pair_forces`]).
pub fn contact_forces<D: Dim>(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    materials: Res<Materials>,
    mut assembly: Query<(&Particles, &mut Contacts)>,
) {
    for (p, mut contacts) in &mut assembly {
        let Contacts {
            list,
            forces,
            records,
            ..
        } = &mut *contacts;
        list.par_iter_mut()
            .zip(forces.par_iter_mut())
            .zip(records.par_iter_mut())
            .with_min_len(256)
            .for_each(|((c, f), record)| {
                let (i, j) = (c.i as usize, c.j as usize);
                let kin = D::kinematics(p, i, j);
                let law = materials.contact_law(p.material[i], p.material[j]);
                let dashpot = damping.normal_dashpot(|| effective_mass(p, i, j), law.kn);
                let out = frictional_contact::<D>(
                    &kin,
                    p.radius[i],
                    p.radius[j],
                    law,
                    dashpot,
                    c.shear,
                    clock.dt,
                );
                c.shear = out.shear;
                // A pair that neither touches nor touched last step (no force then, none now)
                // keeps its record as it is: most candidates do not touch, and reading their
                // records every step would cost more than the contact law.
                let touched = *f != PairForce::default();
                *f = out.force;
                if touched || out.record.normal_force != 0.0 {
                    *record = out.record.following(record, clock.dt);
                }
            });
    }
}
