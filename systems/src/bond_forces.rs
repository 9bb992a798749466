//! The bond system of the PairForces stage: every bond's law for one step — eq (2)'s elastic
//! brittle one, or the softening one of [`crate::softening`] where that plugin gives the bond a
//! fracture energy — then, where [`crate::bond_moments`] gives the bonds moments, an intact
//! bond's moment step, and for a bond that broke, the frictional contact it became.

use bevy_ecs::prelude::*;
use rayon::iter::Either;
use rayon::prelude::*;

use crate::bond_lanes::bond_law_four;
use crate::bond_moments::{BondMoment, BondMoments, MomentChunk};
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
    /// eq (2)'s otherwise) and its `moment`'s step when it has one, then for a broken one the
    /// frictional contact it became. Returns 1 when the moments broke it in this step, else 0.
    fn run<D: Dim>(
        &self,
        (bond, f, record): (&mut Bond, &mut PairForce, &mut ContactRecord),
        softening: Option<&mut SofteningBond>,
        moment: Option<BondMoment<'_>>,
    ) -> u64 {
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
                return match moment {
                    Some(m) => m.after_force_law::<D>(p, (bond, law), record, self.materials, dt),
                    None => false,
                } as u64;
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
        if let Some(m) = moment {
            m.release(record);
        }
        0
    }

    /// Up to four bonds of laws without dashpots and without softening: eq (2)'s law in SIMD
    /// lanes ([`crate::bond_lanes`]) for those that hold, then their `moments`' step when they
    /// have moments, and [`BondStep::run`] for the others (the same results as `run` on each).
    /// Returns how many of them the moments broke.
    fn run_four<D: Dim>(
        &self,
        (bonds, forces, records): (&mut [Bond], &mut [PairForce], &mut [ContactRecord]),
        mut moments: Option<MomentChunk<'_>>,
    ) -> u64 {
        let lanes = <&[Bond; 4]>::try_from(&*bonds)
            .ok()
            .map(|four| bond_law_four::<D>(self.p, four, self.laws, self.dt));
        let mut broken_by_moment = 0;
        for (k, ((bond, f), record)) in bonds.iter_mut().zip(forces).zip(records).enumerate() {
            let moment = moments.as_mut().map(|m| m.bond(k));
            match &lanes {
                Some(out) if out.holds[k] => {
                    (bond.shear, *f) = (out.shear[k], out.force[k]);
                    if let Some(m) = moment {
                        let law = &self.laws[bond.law as usize];
                        let broke = m.after_force_law::<D>(
                            self.p,
                            (bond, law),
                            record,
                            self.materials,
                            self.dt,
                        );
                        broken_by_moment += broke as u64;
                    }
                }
                _ => broken_by_moment += self.run::<D>((bond, f, record), None, moment),
            }
        }
        broken_by_moment
    }
}

/// PairForces stage: bond forces and moments, softening and breaking, and frictional contact of
/// the pairs already broken (applied to the particles by
/// [`crate::interaction::apply_pair_forces`]).
pub fn bond_forces<D: Dim>(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    materials: Res<Materials>,
    mut assembly: Query<(
        &Particles,
        &mut Bonds,
        Option<&mut BondSoftening>,
        Option<&mut BondMoments>,
    )>,
) {
    for (p, mut bonds, mut softening, mut moments) in &mut assembly {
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
        if softening.is_none() && no_dashpots(&damping, laws) {
            let chunks = list
                .par_chunks_mut(4)
                .zip(forces.par_chunks_mut(4))
                .zip(records.par_chunks_mut(4));
            let n = chunks.len();
            let broken_by_moment: u64 = chunks
                .zip(optional(moments.as_mut().map(|m| m.per_chunk(4)), n))
                .with_min_len(64)
                .map(|(((bonds, f), records), moments)| {
                    step.run_four::<D>((bonds, f, records), moments)
                })
                .sum();
            if let Some(m) = moments.as_mut() {
                m.broken_by_moment += broken_by_moment;
            }
            continue;
        }
        let n = list.len();
        let softening = optional(softening.as_mut().map(|s| s.bonds.par_iter_mut()), n);
        let per_bond_moments = optional(moments.as_mut().map(|m| m.per_bond()), n);
        let broken_by_moment: u64 = list
            .par_iter_mut()
            .zip(forces.par_iter_mut())
            .zip(records.par_iter_mut())
            .zip(softening)
            .zip(per_bond_moments)
            .with_min_len(256)
            .map(|((((bond, f), record), state), moment)| {
                step.run::<D>((bond, f, record), state, moment)
            })
            .sum();
        if let Some(m) = moments.as_mut() {
            m.broken_by_moment += broken_by_moment;
        }
    }
}

/// Whether no bond law has dashpots under `damping` (local or no damping, no damping ratios):
/// the condition under which [`Dashpot::of`] gives none whatever the pair's mass.
fn no_dashpots(damping: &Damping, laws: &[BondLaw]) -> bool {
    damping.viscous_ratio() == 0.0 && laws.iter().all(|law| law.damping_ratio == 0.0)
}

/// A plugin's per-bond state as `Some` of each bond's, or `None` for each of the `n` bonds when
/// the plugin is off (rayon drives each case as its own monomorphised loop).
fn optional<I: IndexedParallelIterator>(
    state: Option<I>,
    n: usize,
) -> impl IndexedParallelIterator<Item = Option<I::Item>> {
    match state {
        Some(state) => Either::Left(state.map(Some)),
        None => Either::Right((0..n).into_par_iter().map(|_| None)),
    }
}
