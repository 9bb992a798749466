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
use crate::parallel::PAIRS_PER_TASK;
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
                return self.moment_after_law::<D>(bond, record, moment);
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

    /// The step of an intact bond's `moment`, when it has one, after its force law held: 1 when
    /// the moment broke it, else 0.
    fn moment_after_law<D: Dim>(
        &self,
        bond: &mut Bond,
        record: &mut ContactRecord,
        moment: Option<BondMoment<'_>>,
    ) -> u64 {
        let Some(m) = moment else { return 0 };
        let law = &self.laws[bond.law as usize];
        m.after_force_law::<D>(self.p, (bond, law), record, self.materials, self.dt) as u64
    }

    /// A run of up to four consecutive bonds with their plugins' states. With `lanes` (no
    /// dashpots, no softening), eq (2)'s law and the moment step run in SIMD lanes
    /// ([`crate::bond_lanes`]) and each bond that holds takes their outcome; every other bond
    /// takes [`BondStep::run`] (the same results as `run` on each). Returns how many the
    /// moments broke.
    fn run_chunk<D: Dim>(
        &self,
        (bonds, forces, records): (&mut [Bond], &mut [PairForce], &mut [ContactRecord]),
        (mut softening, mut moments): (Option<&mut [SofteningBond]>, Option<MomentChunk<'_>>),
        lanes: bool,
    ) -> u64 {
        let lanes = <&[Bond; 4]>::try_from(&*bonds)
            .ok()
            .filter(|_| lanes)
            .map(|four| bond_law_four::<D>(self.p, four, self.laws, self.dt, moments.as_mut()));
        let mut broken_by_moment = 0;
        for (k, ((bond, f), record)) in bonds.iter_mut().zip(forces).zip(records).enumerate() {
            match &lanes {
                Some(out) if out.holds[k] => (bond.shear, *f) = (out.shear[k], out.force[k]),
                _ => {
                    let state = softening.as_mut().map(|s| &mut s[k]);
                    let moment = moments.as_mut().map(|m| m.bond(k));
                    broken_by_moment += self.run::<D>((bond, f, record), state, moment);
                }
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
        let lanes = softening.is_none()
            && laws
                .iter()
                .all(|law| Dashpot::none(&damping, law.damping_ratio));
        let chunks = list
            .par_chunks_mut(LANES)
            .zip(forces.par_chunks_mut(LANES))
            .zip(records.par_chunks_mut(LANES));
        let n = chunks.len();
        let softening = optional(softening.as_mut().map(|s| s.bonds.par_chunks_mut(LANES)), n);
        let moment_chunks = optional(moments.as_mut().map(|m| m.per_chunk(LANES)), n);
        let broken_by_moment: u64 = chunks
            .zip(softening.zip(moment_chunks))
            .with_min_len(PAIRS_PER_TASK / LANES)
            .map(|(((bonds, f), records), plugins)| {
                step.run_chunk::<D>((bonds, f, records), plugins, lanes)
            })
            .sum();
        if let Some(m) = moments.as_mut() {
            m.broken_by_moment += broken_by_moment;
        }
    }
}

/// Bonds per SIMD run of [`crate::bond_lanes`].
const LANES: usize = 4;

/// A plugin's state per run of bonds as `Some` of each run's, or `None` for each of the `n` runs
/// when the plugin is off (rayon drives each case as its own monomorphised loop).
fn optional<I: IndexedParallelIterator>(
    state: Option<I>,
    n: usize,
) -> impl IndexedParallelIterator<Item = Option<I::Item>> {
    match state {
        Some(state) => Either::Left(state.map(Some)),
        None => Either::Right((0..n).into_par_iter().map(|_| None)),
    }
}
