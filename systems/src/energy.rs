//! The energy ledger (PFC's energy tracking, LAMMPS' thermo output): where the work of the
//! tools, walls, supports and gravity went — stored as strain and kinetic energy, or dissipated
//! by friction, dashpots, global damping and the bonds that broke.
//!
//! The ledger runs in the Integration stage just before the leapfrog update, when the step's
//! forces are known and the velocities are still v(t − Δt/2). It predicts v(t + Δt/2) as the
//! update will compute it, and books:
//! - every step, each dissipation over the step: friction (the tangential spring energy the
//!   Coulomb limit took, [`ContactRecord::slip_energy`]), the dashpots
//!   (their force times the step's mean relative velocity), Cundall's local damping f_d·v̄ (f_d = −α|F|·sign v, v̄ the mean of the
//!   two half-step velocities), the strain energy of each bond that broke, and the inputs: the
//!   walls' −F·v_wall and gravity's m g·v̄ (tools and supports keep their own work);
//! - every `interval` steps, the state: kinetic energy ½ m v(t − Δt/2)·v(t + Δt/2) (the
//!   leapfrog's exact discrete kinetic energy: for linear springs it and ½ k x² change by
//!   exactly the work done) and the strain energy ½ kn un² + ½ kt |u_t|² of every bond,
//!   contact, wall and tool contact (with bond moments, ½ k_b |θ_b|² + ½ k_t θ_t²; a softening
//!   bond's at its secant stiffness), and the fracture energy the softening bonds have spent.
//!
//! The balance error is what the books leave unexplained: input − (ΔE_kinetic + ΔE_strain) −
//! dissipated.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::bond_moments::BondMoments;
use crate::bonds::Bonds;
use crate::contacts::Contacts;
use crate::dim::Dim;
use crate::integration::local_damping_force;
use crate::interaction::ContactRecord;
use crate::params::{Damping, Dimension, Gravity, Materials, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::softening::BondSoftening;
use crate::stages::ParticleMotion;
use crate::supports::{Support, SupportLoad};
use crate::tool_elements::ElementContacts;
use crate::tools::{Tool, ToolContacts, ToolLoad};
use crate::walls::{Wall, WallContacts, WallLoad};
use crate::{Simulation, Stage};

/// Every term of the ledger (J; 2D per m of thickness). Inputs and dissipations are totals
/// since the start; stored energies are those of the sample's state.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct EnergyTerms {
    pub time_s: f64,
    pub tool_work: f64,
    pub wall_work: f64,
    pub support_work: f64,
    pub gravity_work: f64,
    pub kinetic_translation: f64,
    pub kinetic_rotation: f64,
    pub strain_bonds: f64,
    /// Unbonded rock contacts, broken bonds included.
    pub strain_contacts: f64,
    pub strain_tools: f64,
    pub strain_walls: f64,
    pub friction_rock_rock: f64,
    pub friction_rock_tool: f64,
    pub friction_rock_wall: f64,
    pub dashpots: f64,
    pub global_damping: f64,
    /// Strain energy the bonds held when they broke.
    pub broken_bonds: f64,
    /// Fracture energy spent by softening bonds (`softening`).
    #[serde(default)]
    pub fracture: f64,
    /// Energy the explicit integration created as rock contacts started and ended between two
    /// steps (negative: lost); see `contacts::contact_event_energy`.
    pub contact_events: f64,
}

impl EnergyTerms {
    pub fn input(&self) -> f64 {
        self.tool_work + self.wall_work + self.support_work + self.gravity_work
    }

    pub fn stored(&self) -> f64 {
        self.kinetic_translation
            + self.kinetic_rotation
            + self.strain_bonds
            + self.strain_contacts
            + self.strain_tools
            + self.strain_walls
    }

    pub fn dissipated(&self) -> f64 {
        self.friction_rock_rock
            + self.friction_rock_tool
            + self.friction_rock_wall
            + self.dashpots
            + self.global_damping
            + self.broken_bonds
            + self.fracture
    }

    /// input + contact events − (stored − stored at the start) − dissipated (J).
    pub fn balance_error(&self, initial: &EnergyTerms) -> f64 {
        self.input() + self.contact_events - (self.stored() - initial.stored()) - self.dissipated()
    }
}

/// The ledger: the running totals and a sample every `interval` steps.
#[derive(Resource, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct EnergyLedger {
    pub interval: u64,
    /// The running totals of the inputs and dissipations (stored terms unused).
    pub totals: EnergyTerms,
    /// The samples, the first at step 0.
    pub samples: Vec<EnergyTerms>,
}

impl EnergyLedger {
    /// The balance error of the last sample, relative to the largest of the input and the
    /// dissipated energy (0 before any work).
    pub fn relative_error(&self) -> f64 {
        let (Some(first), Some(last)) = (self.samples.first(), self.samples.last()) else {
            return 0.0;
        };
        let scale = last.input().abs().max(last.dissipated().abs());
        if scale > 0.0 {
            last.balance_error(first).abs() / scale
        } else {
            0.0
        }
    }
}

/// The ledger as a physics: a sample every `interval` steps.
pub struct EnergyPhysics {
    pub interval: u64,
}

impl Physics for EnergyPhysics {
    fn build(self, sim: &mut Simulation) {
        sim.world.insert_resource(EnergyLedger {
            interval: self.interval.max(1),
            ..EnergyLedger::default()
        });
        sim.save_resource::<EnergyLedger>();
        match *sim.world.resource::<Dimension>() {
            Dimension::D2 => add_ledger::<crate::dim::Planar>(&mut sim.schedule),
            Dimension::D3 => add_ledger::<crate::dim::Spatial>(&mut sim.schedule),
        }
    }
}

fn add_ledger<D: Dim>(schedule: &mut Schedule) {
    schedule.add_systems(
        account_energy::<D>
            .before(ParticleMotion)
            .in_set(Stage::Integration),
    );
}

/// Items a chunk of the deterministic sums holds.
const CHUNK: usize = 4096;

/// A deterministic parallel sum of `f(k)` for k in 0..n: fixed chunks summed in parallel, then
/// in order (the same bits on any thread count).
fn indexed_sum(n: usize, f: impl Fn(usize) -> f64 + Sync) -> f64 {
    (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| (c * CHUNK..((c + 1) * CHUNK).min(n)).map(&f).sum::<f64>())
        .collect::<Vec<f64>>()
        .into_iter()
        .sum()
}

/// [`indexed_sum`] over the items of a slice.
fn chunked_sum<T: Sync>(items: &[T], f: impl Fn(&T) -> f64 + Sync) -> f64 {
    indexed_sum(items.len(), |k| f(&items[k]))
}

/// The step's mean velocity of j's surface relative to i's at their contact (m/s): the two
/// half-step velocities averaged, as the leapfrog credits the step's forces with.
fn mean_relative_velocity(p: &Particles, next: &Prediction, i: usize, j: usize) -> DVec3 {
    let mean = |v: &[DVec3], w: &[DVec3], k: usize| 0.5 * (v[k] + w[k]);
    let d = p.position[j] - p.position[i];
    let n = d / d.length().max(f64::MIN_POSITIVE);
    let (vi, vj) = (
        mean(&p.velocity, &next.velocity, i),
        mean(&p.velocity, &next.velocity, j),
    );
    let wi = mean(&p.angular_velocity, &next.angular_velocity, i);
    let wj = mean(&p.angular_velocity, &next.angular_velocity, j);
    vj - vi - (wi * p.radius[i] + wj * p.radius[j]).cross(n)
}

/// The step's energies of the pair records `records` (pairs `pairs`) (J): friction (the
/// slider's), dashpots (their force over the mean relative velocity), released by broken
/// bonds, created by contact events.
fn pair_losses(
    records: &[ContactRecord],
    pairs: impl Fn(usize) -> (usize, usize) + Sync,
    p: &Particles,
    next: &Prediction,
    dt: f64,
) -> [f64; 4] {
    [
        chunked_sum(records, |r| r.slip_energy),
        indexed_sum(records.len(), |k| {
            let f = records[k].dashpot_force;
            if f == DVec3::ZERO {
                return 0.0;
            }
            let (i, j) = pairs(k);
            f.dot(mean_relative_velocity(p, next, i, j)) * dt
        }),
        chunked_sum(records, |r| r.released_energy),
        chunked_sum(records, |r| r.event_energy),
    ]
}

/// The dashpot loss of a body contact over the step (J): the force on the particle over the
/// body's velocity at the contact less the particle's mean surface velocity there.
fn body_dashpot_loss(
    p: &Particles,
    next: &Prediction,
    i: usize,
    arm: DVec3,
    body_velocity: DVec3,
    f: DVec3,
    dt: f64,
) -> f64 {
    if f == DVec3::ZERO {
        return 0.0;
    }
    let v = 0.5 * (p.velocity[i] + next.velocity[i]);
    let w = 0.5 * (p.angular_velocity[i] + next.angular_velocity[i]);
    f.dot(body_velocity - v - w.cross(arm)) * dt
}

/// The velocities the leapfrog update will give each particle, and the local damping and
/// gravity powers (W) over the step; held particles keep their prescribed velocity and feel
/// neither.
struct Prediction {
    velocity: Vec<DVec3>,
    angular_velocity: Vec<DVec3>,
    damping_power: f64,
    gravity_power: f64,
}

fn predict<D: Dim>(
    p: &Particles,
    alpha: f64,
    g: DVec3,
    dt: f64,
    held: &[Option<DVec3>],
) -> Prediction {
    let per_particle: Vec<(DVec3, DVec3, f64, f64)> = (0..p.len())
        .into_par_iter()
        .with_min_len(1024)
        .map(|i| {
            if let Some(v) = held[i] {
                return (v, DVec3::ZERO, 0.0, 0.0);
            }
            let (v, w) = (p.velocity[i], p.angular_velocity[i]);
            let (f, t) = (D::in_plane(p.force[i]), D::about_normal(p.torque[i]));
            let (fd, td) = (
                local_damping_force(f, v, alpha),
                local_damping_force(t, w, alpha),
            );
            let v_new = D::in_plane(v + (f + fd) * (dt / p.mass[i]));
            let w_new = D::about_normal(w + (t + td) * (dt / p.inertia[i]));
            let (v_mean, w_mean) = (0.5 * (v + v_new), 0.5 * (w + w_new));
            // Spins are about z in 2D: their products take the full dot product.
            let damping = D::dot(fd, v_mean) + td.dot(w_mean);
            (v_new, w_new, damping, p.mass[i] * D::dot(g, v_mean))
        })
        .collect();
    let damping_power = chunked_sum(&per_particle, |x| x.2);
    let gravity_power = chunked_sum(&per_particle, |x| x.3);
    let (velocity, angular_velocity) = per_particle.iter().map(|x| (x.0, x.1)).unzip();
    Prediction {
        velocity,
        angular_velocity,
        damping_power,
        gravity_power,
    }
}

/// The rock's stored energies at the step's state: (kinetic translation, kinetic rotation,
/// bonds, contacts).
fn rock_energies<D: Dim>(
    p: &Particles,
    predicted: &Prediction,
    (bonds, contacts): (&Bonds, &Contacts),
    materials: &Materials,
    (moments, softening): (Option<&BondMoments>, Option<&BondSoftening>),
) -> [f64; 4] {
    let translation = indexed_sum(p.len(), |i| {
        0.5 * p.mass[i] * D::dot(p.velocity[i], predicted.velocity[i])
    });
    let rotation = indexed_sum(p.len(), |i| {
        0.5 * p.inertia[i] * p.angular_velocity[i].dot(predicted.angular_velocity[i])
    });
    let contact_energy = |i: u32, j: u32, shear: DVec3| {
        let (i, j) = (i as usize, j as usize);
        let un = p.position[i].distance(p.position[j]) - p.radius[i] - p.radius[j];
        if un >= 0.0 {
            return 0.0;
        }
        let law = materials.contact_law(p.material[i], p.material[j]);
        0.5 * (law.kn * un * un + law.kt * D::length_squared(shear))
    };
    let strain_bonds = indexed_sum(bonds.list.len(), |k| {
        let b = &bonds.list[k];
        if !b.intact {
            return 0.0;
        }
        let law = &bonds.laws[b.law as usize];
        let distance = p.position[b.i as usize].distance(p.position[b.j as usize]);
        let moment = moments.map_or(0.0, |m| {
            let s = &m.sections[k];
            s.moment_energy(m.bending[k], m.twist[k])
        });
        let springs = match softening {
            Some(s) => s.strain_energy::<D>(k, b, law, distance),
            None => {
                let un = distance - b.rest_length;
                0.5 * (law.kn * un * un + law.kt * D::length_squared(b.shear))
            }
        };
        springs + moment
    });
    let broken = indexed_sum(bonds.list.len(), |k| {
        let b = &bonds.list[k];
        if b.intact {
            0.0
        } else {
            contact_energy(b.i, b.j, b.shear)
        }
    });
    let unbonded = chunked_sum(&contacts.list, |c| contact_energy(c.i, c.j, c.shear));
    [translation, rotation, strain_bonds, broken + unbonded]
}

type RockView<'a> = (
    &'a Particles,
    &'a Bonds,
    &'a Contacts,
    Option<&'a BondMoments>,
    Option<&'a BondSoftening>,
);

type ToolView<'a> = (
    &'a Tool,
    &'a ToolLoad,
    &'a ToolContacts,
    Option<&'a ElementContacts>,
);

/// The walls' share of the step: their work, contact events, friction and dashpot losses into
/// `t`; returns their contacts' strain energy now (J).
fn book_walls(
    t: &mut EnergyTerms,
    walls: &Query<(&Wall, &WallLoad, &WallContacts)>,
    p: &Particles,
    predicted: &Prediction,
    dt: f64,
) -> f64 {
    let mut strain = 0.0;
    for (wall, load, wc) in walls {
        t.wall_work -= load.force.dot(wall.velocity) * dt;
        t.contact_events += load.contact_events;
        t.friction_rock_wall += load.parting_slip;
        for (i, r) in &wc.records {
            t.friction_rock_wall += r.slip_energy;
            let i = *i as usize;
            let arm = -wall.normal * p.radius[i];
            t.dashpots +=
                body_dashpot_loss(p, predicted, i, arm, wall.velocity, r.dashpot_force, dt);
            let overlap = p.radius[i] - (p.position[i] - wall.point).dot(wall.normal);
            strain += 0.5 * wall.law.kn * overlap * overlap;
        }
        strain += 0.5 * wall.law.kt * wc.shear.iter().map(|u| u.length_squared()).sum::<f64>();
    }
    strain
}

/// The tools' share of the step: contact events, friction and dashpot losses into `t`;
/// returns their work so far and their contacts' strain energy now (J).
fn book_tools(
    t: &mut EnergyTerms,
    tools: &Query<ToolView>,
    p: &Particles,
    predicted: &Prediction,
    time: f64,
    dt: f64,
) -> (f64, f64) {
    let (mut work, mut strain) = (0.0, 0.0);
    for (tool, load, tc, elements) in tools {
        work += load.work;
        t.contact_events += load.contact_events;
        t.friction_rock_tool += load.parting_slip;
        for r in &tc.records {
            t.friction_rock_tool += r.record.slip_energy;
            let i = r.particle as usize;
            let arm = -r.touch.normal * p.radius[i];
            let v_tool = tool.velocity_at(r.touch.point, time);
            t.dashpots +=
                body_dashpot_loss(p, predicted, i, arm, v_tool, r.record.dashpot_force, dt);
            strain += 0.5 * tool.law.kn * r.touch.overlap * r.touch.overlap;
        }
        let shear = elements.map_or(&tc.shear, |e| &e.shear);
        strain += 0.5 * tool.law.kt * shear.iter().map(|u| u.length_squared()).sum::<f64>();
    }
    (work, strain)
}

/// Integration stage, before the leapfrog update: the step's dissipations and inputs, and on
/// sample steps the state's energies (see the module's documentation).
#[allow(clippy::too_many_arguments)]
pub fn account_energy<D: Dim>(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    gravity: Res<Gravity>,
    materials: Res<Materials>,
    mut ledger: ResMut<EnergyLedger>,
    assembly: Query<RockView>,
    walls: Query<(&Wall, &WallLoad, &WallContacts)>,
    tools: Query<ToolView>,
    supports: Query<(&Support, &SupportLoad)>,
) {
    let dt = clock.dt;
    for (p, bonds, contacts, moments, softening) in &assembly {
        let mut held = vec![None; p.len()];
        for (s, _) in &supports {
            for &i in &s.particles {
                held[i as usize] = Some(s.velocity);
            }
        }
        let predicted = predict::<D>(p, damping.local_coefficient(), gravity.0, dt, &held);
        let rock = [
            pair_losses(
                &contacts.records,
                |k| (contacts.list[k].i as usize, contacts.list[k].j as usize),
                p,
                &predicted,
                dt,
            ),
            pair_losses(
                &bonds.records,
                |k| (bonds.list[k].i as usize, bonds.list[k].j as usize),
                p,
                &predicted,
                dt,
            ),
        ];
        let mut t = ledger.totals;
        t.friction_rock_rock += rock[0][0] + rock[1][0];
        t.dashpots += rock[0][1] + rock[1][1];
        t.broken_bonds += rock[0][2] + rock[1][2];
        t.contact_events += rock[0][3] + rock[1][3];
        t.global_damping -= predicted.damping_power * dt;
        t.gravity_work += predicted.gravity_power * dt;
        let strain_walls = book_walls(&mut t, &walls, p, &predicted, dt);
        let (tool_work, strain_tools) = book_tools(&mut t, &tools, p, &predicted, clock.time, dt);
        ledger.totals = t;
        if !clock.step.is_multiple_of(ledger.interval) {
            continue;
        }
        let [kt, kr, sb, sc] = rock_energies::<D>(
            p,
            &predicted,
            (bonds, contacts),
            &materials,
            (moments, softening),
        );
        let sample = EnergyTerms {
            time_s: clock.time,
            tool_work,
            support_work: supports.iter().map(|(_, l)| l.work).sum(),
            kinetic_translation: kt,
            kinetic_rotation: kr,
            strain_bonds: sb,
            strain_contacts: sc,
            strain_tools,
            strain_walls,
            fracture: softening.map_or(0.0, BondSoftening::spent),
            ..t
        };
        ledger.samples.push(sample);
    }
}
