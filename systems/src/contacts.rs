//! Unbonded particle contacts: compressive-only normal force and Coulomb friction (paper
//! section 4), evaluated over the Verlet candidate list that [`crate::neighbours`] maintains.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::dim::Dim;
use crate::interaction::{
    advance_shear, effective_mass, ContactRecord, Incidence, PairForce, PairKinematics,
};
use crate::parallel::PAIRS_PER_TASK;
use crate::params::{ContactLaw, Damping, Dashpot, Materials, SimClock};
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

/// Frictional contact law: Fn = min(kn·un + cv·u̇n, 0) + cn·u̇n for un < 0 (nothing once the
/// particles part), the tangential spring and dashpot kt·u_t + ct·v_t limited by Coulomb's
/// μ·max(−Fn, 0). The global viscous dashpot cv only reduces the repulsion; the contact's own
/// dashpots (`dashpot`, N·s/m, from its restitution) act as long as the particles overlap, as in the linear
/// spring–dashpot of Cundall & Strack and LIGGGHTS' Hooke model: that is what makes a normal
/// impact leave at e times its approach speed. While sliding the whole tangential force is
/// friction, μ|Fn| along the trial force, and the spring holds it (the tangential dashpot
/// acts while the contact sticks, as in Cundall & Strack's model).
#[inline]
pub fn frictional_contact<D: Dim>(
    kin: &PairKinematics,
    r_i: f64,
    r_j: f64,
    law: &ContactLaw,
    dashpot: Dashpot,
    shear: DVec3,
    dt: f64,
) -> ContactOutcome {
    let un = kin.distance - (r_i + r_j);
    if un >= 0.0 {
        return ContactOutcome {
            force: PairForce::default(),
            shear: DVec3::ZERO,
            record: ContactRecord {
                slip_energy: parting_slip_energy::<D>(kin, law.kt, shear, dt),
                ..ContactRecord::default()
            },
        };
    }
    let normal_velocity = kin.normal_velocity::<D>();
    let normal_force = (law.kn * un + dashpot.viscous * normal_velocity).min(0.0)
        + dashpot.normal * normal_velocity;
    let slip_velocity = D::tangential(kin.relative_velocity, kin.normal);
    let previous_shear = shear;
    let mut shear = advance_shear::<D>(shear, kin.normal, kin.relative_velocity, dt);
    let limit = law.friction * (-normal_force).max(0.0);
    let before = D::tangential(previous_shear, kin.normal);
    let (tangential, limited_shear, sliding) = if dashpot.tangential == 0.0 {
        spring_slider::<D>(law.kt, shear, limit)
    } else {
        damped_slider::<D>(law.kt, shear, dashpot.tangential * slip_velocity, limit)
    };
    let slip_energy = if sliding {
        slider_loss::<D>(law.kt, before, shear, limited_shear)
    } else {
        0.0
    };
    shear = limited_shear;
    // The dashpots' force on i: what the normal force holds beyond the spring's kn·un, and
    // while sticking ct·v_t.
    let dashpot_force = (normal_force - law.kn * un) * kin.normal
        + if sliding {
            DVec3::ZERO
        } else {
            dashpot.tangential * slip_velocity
        };
    ContactOutcome {
        force: PairForce::new::<D>(kin, normal_force, tangential),
        shear,
        record: ContactRecord {
            normal_force,
            tangential_force: tangential,
            slip_velocity,
            sliding,
            friction_work: 0.0,
            dashpot_force: D::in_plane(dashpot_force),
            released_energy: 0.0,
            slip_energy,
            event_energy: 0.0,
        },
    }
}

/// The tangential spring kt·u* under Coulomb's `limit`: (force on i, the spring's displacement
/// after the step, sliding).
#[inline]
fn spring_slider<D: Dim>(kt: f64, trial: DVec3, limit: f64) -> (DVec3, DVec3, bool) {
    let trial_force = kt * D::length_squared(trial).sqrt();
    if trial_force > limit {
        let shear = trial
            * if trial_force > 0.0 {
                limit / trial_force
            } else {
                0.0
            };
        (kt * shear, shear, true)
    } else {
        (kt * trial, trial, false)
    }
}

/// [`spring_slider`] with a tangential dashpot's force `damping` beside the spring: while
/// sticking the force is kt·u* + damping; sliding, the whole force is friction, μ|Fn| along
/// the trial force, held by the spring.
#[inline]
fn damped_slider<D: Dim>(
    kt: f64,
    trial: DVec3,
    damping: DVec3,
    limit: f64,
) -> (DVec3, DVec3, bool) {
    let force = kt * trial + damping;
    let length = D::length_squared(force).sqrt();
    if length > limit {
        let limited = force * if length > 0.0 { limit / length } else { 0.0 };
        let shear = if kt > 0.0 { limited / kt } else { DVec3::ZERO };
        (limited, shear, true)
    } else {
        (force, trial, false)
    }
}

/// The energy a Coulomb slider of stiffness `kt` dissipates in one step (J): the mean spring
/// force over the step times the slip, ½ kt (u₀ + u₁)·(u* − u₁), where u₀ is the displacement
/// before the step, u* the trial one after it and u₁ the limited one. It is the work done on the
/// spring less its change of stored energy, exactly, for the leapfrog's mean forces (steady
/// sliding: μ|Fn|·|v_t|·Δt; a parting contact, u₁ = 0: what the spring held).
#[inline]
fn slider_loss<D: Dim>(kt: f64, before: DVec3, trial: DVec3, after: DVec3) -> f64 {
    0.5 * kt * D::dot(before + after, trial - after)
}

/// What the tangential spring (stiffness `kt`, displacement `shear`) of a contact parting in
/// this step lets go (J): [`slider_loss`] down to an empty spring, booked as friction.
#[inline]
pub fn parting_slip_energy<D: Dim>(kin: &PairKinematics, kt: f64, shear: DVec3, dt: f64) -> f64 {
    if shear == DVec3::ZERO {
        return 0.0;
    }
    let trial = advance_shear::<D>(shear, kin.normal, kin.relative_velocity, dt);
    slider_loss::<D>(kt, D::tangential(shear, kin.normal), trial, DVec3::ZERO)
}

/// The energy the explicit step creates when a contact of normal stiffness `kn` starts or
/// ends between two steps (J). The leapfrog credits a step's force over the half steps on
/// either side, so a spring that appears at step n with overlap q (< 0), having been apart by
/// q' = q − u̇n·Δt (≥ 0) at the step before, takes in ½ kn q (q − q') of work but is booked
/// with ½ kn q²: the difference ½ kn q q' is created (≤ 0: lost); a parting one creates
/// −½ kn q' q (≥ 0). Zero for a contact that goes on or stays apart.
#[inline]
pub fn contact_event_energy<D: Dim>(
    kin: &PairKinematics,
    radii: f64,
    kn: f64,
    touching_before: bool,
    dt: f64,
) -> f64 {
    let q = kin.distance - radii;
    let before = q - kin.normal_velocity::<D>() * dt;
    match (touching_before, q < 0.0) {
        (false, true) => 0.5 * kn * q * before.max(0.0),
        (true, false) => -0.5 * kn * before.min(0.0) * q,
        _ => 0.0,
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
            .with_min_len(PAIRS_PER_TASK)
            .for_each(|((c, f), record)| {
                let (i, j) = (c.i as usize, c.j as usize);
                let kin = D::kinematics(p, i, j);
                let law = materials.contact_law(p.material[i], p.material[j]);
                let dashpot = Dashpot::of(&damping, law.damping_ratio, law.kn, law.kt, || {
                    effective_mass(p, i, j)
                });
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
                *f = out.force;
                // A pair that neither touches nor touched last step keeps its record as it is:
                // most candidates do not touch, and writing their records every step would
                // cost more than the contact law.
                let touched = record.touching();
                if touched || out.record.touching() || record.holds_step_energy() {
                    let mut now = out.record;
                    now.event_energy = contact_event_energy::<D>(
                        &kin,
                        p.radius[i] + p.radius[j],
                        law.kn,
                        touched,
                        clock.dt,
                    );
                    *record = now.following(record, clock.dt);
                }
            });
    }
}
