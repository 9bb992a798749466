//! The bond system of the PairForces stage: every bond's law for one step — eq (2)'s elastic
//! brittle one, or the softening one of [`crate::softening`] where that plugin gives the bond a
//! fracture energy — and, for a bond that broke, the frictional contact it became.

use bevy_ecs::prelude::*;
use rayon::prelude::*;

use crate::bonds::{bond_law, contact_strain_energy, Bond, BondLaw, Bonds};
use crate::contacts::{contact_event_energy, frictional_contact};
use crate::dim::Dim;
use crate::interaction::{effective_mass, ContactRecord, PairForce};
use crate::params::{Damping, Dashpot, Materials, SimClock};
use crate::particles::Particles;
use crate::softening::{softening_law, BondSoftening, SofteningBond};

/// What every bond's step reads: the particles, the laws, the damping and the clock.
struct BondStep<'a> {
    p: &'a Particles,
    laws: &'a [BondLaw],
    damping: &'a Damping,
    materials: &'a Materials,
    dt: f64,
}

impl BondStep<'_> {
    /// One bond's step: an intact bond's law (softening when `softening` is given and softens,
    /// eq (2)'s otherwise), then for a broken one the frictional contact it became.
    fn run<D: Dim>(
        &self,
        bond: &mut Bond,
        f: &mut PairForce,
        record: &mut ContactRecord,
        softening: Option<&mut SofteningBond>,
    ) {
        let (p, dt) = (self.p, self.dt);
        let (i, j) = (bond.i as usize, bond.j as usize);
        let kin = D::kinematics(p, i, j);
        let m_eff = || effective_mass(p, i, j);
        // The strain energy a bond that broke in this step released (J).
        let mut broke_releasing = None;
        if bond.intact {
            let law = &self.laws[bond.law as usize];
            let dashpot = Dashpot::of(self.damping, law.damping_ratio, law.kn, law.kt, m_eff);
            let out = match softening {
                Some(state) if state.softens() => {
                    softening_law::<D>(&kin, bond, law, state, dashpot, dt)
                }
                _ => bond_law::<D>(&kin, bond, law, dashpot, dt),
            };
            bond.shear = out.shear;
            bond.intact = out.intact;
            if out.intact {
                *f = out.force;
                // An intact bond's record holds only its dashpots' rate, when it has dashpots
                // (writing one every step would cost a sixth of a 2D step).
                if dashpot != Dashpot::default() {
                    record.dashpot_force = out.dashpot_force;
                }
                return;
            }
            broke_releasing = Some(out.released_energy);
        }
        let law = self.materials.contact_law(p.material[i], p.material[j]);
        let dashpot = Dashpot::of(self.damping, law.damping_ratio, law.kn, law.kt, m_eff);
        let radii = p.radius[i] + p.radius[j];
        let out =
            frictional_contact::<D>(&kin, p.radius[i], p.radius[j], law, dashpot, bond.shear, dt);
        bond.shear = out.shear;
        *f = out.force;
        let mut out_record = out.record;
        // A bond that broke this step hands its overlap to the contact at once (its energy is
        // in the release); a broken one starts or stops touching.
        match broke_releasing {
            None => {
                out_record.event_energy =
                    contact_event_energy::<D>(&kin, radii, law.kn, record.touching(), dt)
            }
            // What the contact that replaces the bond stores of it is not released.
            Some(released) => {
                out_record.released_energy =
                    released - contact_strain_energy::<D>(&kin, radii, law, dt)
            }
        }
        *record = out_record.following(record, dt);
    }
}

/// PairForces stage: bond forces, softening and breaking, and frictional contact of the pairs
/// already broken (applied to the particles by [`crate::interaction::apply_pair_forces`]).
pub fn bond_forces<D: Dim>(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    materials: Res<Materials>,
    mut assembly: Query<(&Particles, &mut Bonds, Option<&mut BondSoftening>)>,
) {
    for (p, mut bonds, softening) in &mut assembly {
        let Bonds {
            laws,
            list,
            forces,
            records,
            ..
        } = &mut *bonds;
        let step = BondStep {
            p,
            laws,
            damping: &damping,
            materials: &materials,
            dt: clock.dt,
        };
        let pairs = list
            .par_iter_mut()
            .zip(forces.par_iter_mut())
            .zip(records.par_iter_mut());
        match softening {
            None => pairs
                .with_min_len(256)
                .for_each(|((bond, f), record)| step.run::<D>(bond, f, record, None)),
            Some(mut softening) => pairs
                .zip(softening.bonds.par_iter_mut())
                .with_min_len(256)
                .for_each(|(((bond, f), record), state)| {
                    step.run::<D>(bond, f, record, Some(state))
                }),
        }
    }
}
