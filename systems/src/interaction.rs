//! What bonds and contacts share: the kinematics of a particle pair at its contact point, the
//! tangential displacement history, the resulting pair force, and the deterministic parallel
//! gather of pair forces onto particles.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::bond_moments::BondMoments;
use crate::bonds::Bonds;
use crate::contacts::Contacts;

use crate::dim::Dim;
use crate::parallel::PAIRS_PER_TASK;
use crate::particles::Particles;

/// Geometry and relative motion of particle j with respect to particle i.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct PairKinematics {
    /// Unit vector from the centre of i to the centre of j.
    pub normal: DVec3,
    /// Centre distance (m).
    pub distance: f64,
    /// Velocity of j's surface relative to i's surface at the contact point (m/s), including
    /// the rotation of both particles.
    pub relative_velocity: DVec3,
}

impl PairKinematics {
    #[inline]
    pub fn of(p: &Particles, i: usize, j: usize) -> Self {
        let d = p.position[j] - p.position[i];
        let distance = d.length();
        let normal = if distance > 0.0 {
            d * (1.0 / distance)
        } else {
            DVec3::X
        };
        // Surface velocities at the contact point, with lever arms +r_i n and −r_j n:
        // (v_j + ω_j × (−r_j n)) − (v_i + ω_i × r_i n) = v_j − v_i − (r_i ω_i + r_j ω_j) × n.
        let spin = p.angular_velocity[i] * p.radius[i] + p.angular_velocity[j] * p.radius[j];
        let relative_velocity = p.velocity[j] - p.velocity[i] - spin.cross(normal);
        Self {
            normal,
            distance,
            relative_velocity,
        }
    }

    /// [`PairKinematics::of`] for discs in the x–y plane, spinning about z only: the same
    /// result with the z arithmetic left out.
    #[inline]
    pub fn of_planar(p: &Particles, i: usize, j: usize) -> Self {
        let (xi, xj) = (p.position[i], p.position[j]);
        let (dx, dy) = (xj.x - xi.x, xj.y - xi.y);
        let distance = (dx * dx + dy * dy).sqrt();
        let (nx, ny) = if distance > 0.0 {
            let inv = 1.0 / distance;
            (dx * inv, dy * inv)
        } else {
            (1.0, 0.0)
        };
        // spin ẑ × n = (−spin·n_y, spin·n_x, 0).
        let spin = p.angular_velocity[i].z * p.radius[i] + p.angular_velocity[j].z * p.radius[j];
        let (vi, vj) = (p.velocity[i], p.velocity[j]);
        Self {
            normal: DVec3::new(nx, ny, 0.0),
            distance,
            relative_velocity: DVec3::new(vj.x - vi.x + spin * ny, vj.y - vi.y - spin * nx, 0.0),
        }
    }

    /// Normal relative velocity (m/s), positive when the particles separate.
    #[inline]
    pub fn normal_velocity<D: Dim>(&self) -> f64 {
        D::dot(self.relative_velocity, self.normal)
    }
}

/// Advances the tangential relative displacement u_t of a pair by one step: the stored vector is
/// projected onto the current tangent plane (it follows the rotation of the pair; the length it
/// loses is of second order in the rotation per step), then the tangential part of the relative
/// velocity times Δt is added.
#[inline]
pub fn advance_shear<D: Dim>(
    shear: DVec3,
    normal: DVec3,
    relative_velocity: DVec3,
    dt: f64,
) -> DVec3 {
    // Projecting the sum is projecting each term: P(u) + P(v)·Δt = P(u + v·Δt).
    D::tangential(shear + relative_velocity * dt, normal)
}

/// The tangential histories for a new list of candidates of a rigid body (particles, or
/// (particle, element) pairs; both lists ascending): a candidate that was one before keeps its
/// history, a new one starts from zero.
pub fn carry_shear<K: Ord + Copy>(old: &[K], old_shear: &[DVec3], new: &[K]) -> Vec<DVec3> {
    let mut k = 0;
    new.iter()
        .map(|&i| {
            while k < old.len() && old[k] < i {
                k += 1;
            }
            if k < old.len() && old[k] == i {
                old_shear[k]
            } else {
                DVec3::ZERO
            }
        })
        .collect()
}

/// What a force law computed for one contact in the last step, kept for the stages after the
/// Forces stage (heat, wear): the normal and tangential force, the slip velocity, whether the
/// contact slides, and the friction work done since the heat model last collected it.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactRecord {
    /// Normal force (N; 2D per m of thickness), positive in tension, negative in compression.
    pub normal_force: f64,
    /// Tangential force on particle i (N).
    pub tangential_force: DVec3,
    /// Tangential velocity of j's surface relative to i's at the contact point (m/s).
    pub slip_velocity: DVec3,
    /// Whether the tangential force sits on the Coulomb limit μ|Fn|.
    pub sliding: bool,
    /// Friction work |F_T·v_T|·Δt of the sliding steps since it was last collected (J; 2D per
    /// m of thickness): the heat source of eq (4) before the fraction χ is taken.
    pub friction_work: f64,
    /// The dashpots' force on particle i in this step (N): the energy ledger takes its power
    /// over the step's mean relative velocity.
    pub dashpot_force: DVec3,
    /// The tangential spring energy the Coulomb limit took in this step (J): ½ kt (|u*|² − |u|²)
    /// between the trial and the limited displacement, and at separation what the spring
    /// held. The friction work of the discrete slider, to which |F_T·v_T|·Δt is the first-order
    /// estimate that eq (4) uses.
    pub slip_energy: f64,
    /// Strain energy a bond held when it broke, in the step it broke (J); else 0.
    pub released_energy: f64,
    /// The energy the explicit step created as the contact started or ended between two steps
    /// (J; negative when lost); see [`crate::contacts::contact_event_energy`].
    pub event_energy: f64,
}

impl ContactRecord {
    /// The rate of frictional dissipation |F_T·v_T| (W) while the contact slides, else 0.
    #[inline]
    pub fn friction_power(&self) -> f64 {
        if self.sliding {
            self.tangential_force.dot(self.slip_velocity).abs()
        } else {
            0.0
        }
    }

    /// Whether the pair overlapped in the record's step: it has a normal force, or a dashpot
    /// holds its spring off (the global viscous dashpot holds a separating contact's force at
    /// zero).
    #[inline]
    pub fn touching(&self) -> bool {
        self.normal_force != 0.0 || self.dashpot_force != DVec3::ZERO
    }

    /// Whether the record holds a one-step energy (a parting's slip, a contact event) that the
    /// next step must clear even if the pair no longer touches.
    #[inline]
    pub fn holds_step_energy(&self) -> bool {
        self.slip_energy != 0.0 || self.event_energy != 0.0
    }

    /// This step's record, with the friction work carried over from `previous` and this
    /// step's added.
    #[inline]
    pub fn following(mut self, previous: &ContactRecord, dt: f64) -> Self {
        self.friction_work = previous.friction_work + self.friction_power() * dt;
        self
    }
}

/// Reduced mass of a pair (kg).
#[inline]
pub fn effective_mass(p: &Particles, i: usize, j: usize) -> f64 {
    p.mass[i] * p.mass[j] / (p.mass[i] + p.mass[j])
}

/// Force and torques a pair interaction exerts; j receives −`on_i`. Both lever arms lie along the
/// normal (r_i n and −r_j n), so the torques are r_i·(n × F_t) on i and r_j·(n × F_t) on j.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairForce {
    /// Force on particle i (N).
    pub on_i: DVec3,
    /// n × F_t: the torque per metre of lever arm (N).
    pub moment_per_radius: DVec3,
}

impl PairForce {
    /// A pair force from its normal part `normal_force` (positive = tension, pulling i towards j)
    /// and its tangential part `tangential_on_i` (force on i), applied at the contact point.
    #[inline]
    pub fn new<D: Dim>(kin: &PairKinematics, normal_force: f64, tangential_on_i: DVec3) -> Self {
        Self {
            on_i: D::in_plane(kin.normal * normal_force + tangential_on_i),
            moment_per_radius: D::cross(kin.normal, tangential_on_i),
        }
    }

    /// Torque on a particle of radius `r` on either side: lever arm × force, with arm_i = r_i n
    /// and force F on i, arm_j = −r_j n and force −F on j (N·m).
    #[inline]
    pub fn torque(&self, r: f64) -> DVec3 {
        self.moment_per_radius * r
    }
}

/// For each particle, the pair interactions it takes part in (compressed sparse rows). An entry
/// is `pair_index << 1 | side`, side 0 when the particle is i and 1 when it is j.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Incidence {
    offsets: Vec<u32>,
    entries: Vec<u32>,
}

impl Incidence {
    pub fn build(particle_count: usize, pairs: impl Iterator<Item = [u32; 2]> + Clone) -> Self {
        let mut offsets = vec![0u32; particle_count + 1];
        for [i, j] in pairs.clone() {
            offsets[i as usize + 1] += 1;
            offsets[j as usize + 1] += 1;
        }
        for k in 0..particle_count {
            offsets[k + 1] += offsets[k];
        }
        let mut fill = offsets.clone();
        let mut entries = vec![0u32; offsets[particle_count] as usize];
        for (k, [i, j]) in pairs.enumerate() {
            let k = k as u32;
            entries[fill[i as usize] as usize] = k << 1;
            fill[i as usize] += 1;
            entries[fill[j as usize] as usize] = (k << 1) | 1;
            fill[j as usize] += 1;
        }
        Self { offsets, entries }
    }

    /// Pair indices of particle `i` with the side it takes (0: i, 1: j).
    #[inline]
    pub fn of(&self, i: usize) -> impl Iterator<Item = (usize, u32)> + '_ {
        self.entries[self.range(i)]
            .iter()
            .map(|&e| ((e >> 1) as usize, e & 1))
    }

    /// Where particle `i`'s entries lie (empty for a particle beyond an empty incidence, such as
    /// that of `Bonds::default()`).
    fn range(&self, i: usize) -> std::ops::Range<usize> {
        match self.offsets.get(i..i + 2) {
            Some(w) => w[0] as usize..w[1] as usize,
            None => 0..0,
        }
    }

    /// Adds to `out[p]`, for every particle p, `value(p, pair, side)` of each pair p takes part
    /// in, in parallel over particles and in a fixed order (independent of the thread count).
    pub fn accumulate(&self, out: &mut [f64], value: impl Fn(usize, usize, u32) -> f64 + Sync) {
        out.par_iter_mut()
            .enumerate()
            .with_min_len(PAIRS_PER_TASK)
            .for_each(|(i, o)| {
                for (k, side) in self.of(i) {
                    *o += value(i, k, side);
                }
            });
    }

    /// Adds the pair forces of particle `i` to `force` and their torque on it (radius `r`) to
    /// `torque`, in the incidence's fixed order.
    #[inline]
    fn add_to(
        &self,
        i: usize,
        r: f64,
        pair_forces: &[PairForce],
        force: &mut DVec3,
        torque: &mut DVec3,
    ) {
        let mut moment = DVec3::ZERO;
        for (k, side) in self.of(i) {
            let pf = &pair_forces[k];
            if side == 0 {
                *force += pf.on_i;
            } else {
                *force -= pf.on_i;
            }
            moment += pf.moment_per_radius;
        }
        *torque += moment * r;
    }

    /// The sum of the pair moments `moment_on_i` on particle `i`: each pair's on its i, its
    /// opposite on its j (N·m).
    #[inline]
    fn moment_on(&self, i: usize, moment_on_i: &[DVec3]) -> DVec3 {
        let mut sum = DVec3::ZERO;
        for (k, side) in self.of(i) {
            if side == 0 {
                sum += moment_on_i[k];
            } else {
                sum -= moment_on_i[k];
            }
        }
        sum
    }
}

/// PairForces stage, after the bond and contact laws: sets every particle's force and torque
/// to the sum of its bonds' and contacts' pair forces, and of its bonds' moments where
/// [`crate::bond_moments`] gives them. One pass over the particles, in parallel and in a fixed
/// order (results do not depend on the thread count); it is also the accumulators' reset
/// (YADE's ForceResetter), so the systems after it add to a step's own forces.
pub fn apply_pair_forces(
    mut assembly: Query<(&mut Particles, &Bonds, &Contacts, Option<&BondMoments>)>,
) {
    for (mut particles, bonds, contacts, moments) in &mut assembly {
        let Particles {
            force,
            torque,
            radius,
            ..
        } = &mut *particles;
        force
            .par_iter_mut()
            .zip(torque.par_iter_mut())
            .enumerate()
            .with_min_len(PAIRS_PER_TASK)
            .for_each(|(i, (f, t))| {
                (*f, *t) = (DVec3::ZERO, DVec3::ZERO);
                let r = radius[i];
                bonds.incidence.add_to(i, r, &bonds.forces, f, t);
                contacts.incidence.add_to(i, r, &contacts.forces, f, t);
                if let Some(m) = moments {
                    *t += bonds.incidence.moment_on(i, &m.moment_on_i);
                }
            });
    }
}
