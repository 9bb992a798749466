//! Rigid planar walls (platens) with prescribed velocity, and their frictional contact with
//! particles. The force the particles exert on each wall is accumulated for output.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::contacts::{contact_event_energy, frictional_contact, parting_slip_energy};
use crate::dim::Spatial;
use crate::interaction::{carry_shear, ContactRecord, PairForce, PairKinematics};
use crate::neighbours::NeighbourList;
use crate::parallel::PAIRS_PER_TASK;
use crate::params::{ContactLaw, Damping, Dashpot, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::{Simulation, Stage};

/// An infinite rigid plane (a line in 2D) moving at constant velocity.
#[derive(Component, Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wall {
    pub name: String,
    /// A point on the plane at t = 0 (m).
    pub origin: DVec3,
    /// A point on the plane now (m): origin + velocity·t.
    pub point: DVec3,
    /// Unit normal, pointing to the side where the particles are.
    pub normal: DVec3,
    /// Prescribed velocity (m/s).
    pub velocity: DVec3,
    /// Wall–particle contact law.
    pub law: ContactLaw,
}

impl Wall {
    pub fn new(
        name: impl Into<String>,
        origin: DVec3,
        normal: DVec3,
        velocity: DVec3,
        law: ContactLaw,
    ) -> Self {
        Self {
            name: name.into(),
            origin,
            point: origin,
            normal: normal.normalize(),
            velocity,
            law,
        }
    }
}

/// Force and moment the particles exert on a wall in the last step (N, N·m; the moment is
/// about the wall's current point), and how many particles touch it.
#[derive(
    Component, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize,
)]
pub struct WallLoad {
    pub force: DVec3,
    pub moment: DVec3,
    pub contacts: usize,
    /// Energy the explicit step created as the wall's contacts started and ended in the last
    /// step (J; see [`crate::contacts::contact_event_energy`]).
    pub contact_events: f64,
    /// What the tangential springs of the contacts that parted in the last step let go (J;
    /// friction, see [`crate::contacts::parting_slip_energy`]).
    #[serde(default)]
    pub parting_slip: f64,
}

/// The wall entities in the order the scene lists them.
#[derive(Resource, Clone, Debug, Default)]
pub struct WallOrder(pub Vec<Entity>);

/// The particles that may touch a wall before the next rebuild, and their tangential
/// displacement history. Candidates are the particles closer to the plane than r + 1.5·skin; the
/// list is rebuilt when the particles' Verlet list is, or when the wall has moved more than
/// skin/2 since the last build. Between two builds a particle moves at most a skin (it stays
/// within skin/2 of its Verlet reference on either side) and the wall at most skin/2, so no
/// contact is missed.
#[derive(Component, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct WallContacts {
    /// Candidate particle slots, ascending.
    pub candidates: Vec<u32>,
    /// u_t of each candidate (m).
    pub shear: Vec<DVec3>,
    /// The particles touching the wall in the last step and what the contact law computed for
    /// them (the wall plays particle j; the friction work is that of the step), ascending by
    /// particle.
    pub records: Vec<(u32, ContactRecord)>,
    /// Wall point and particle-list rebuild count at the last build; `None` before the first.
    built: Option<(DVec3, u64)>,
}

impl WallContacts {
    fn refresh(&mut self, wall: &Wall, particles: &Particles, skin: f64, rebuilds: u64) {
        let fresh = self.built.is_some_and(|(point, count)| {
            count == rebuilds && point.distance_squared(wall.point) <= 0.25 * skin * skin
        });
        if fresh {
            return;
        }
        let candidates: Vec<u32> = (0..particles.len() as u32)
            .into_par_iter()
            .filter(|&i| {
                let i = i as usize;
                (particles.position[i] - wall.point).dot(wall.normal)
                    < particles.radius[i] + 1.5 * skin
            })
            .collect();
        self.shear = carry_shear(&self.candidates, &self.shear, &candidates);
        self.candidates = candidates;
        self.built = Some((wall.point, rebuilds));
    }
}

/// Rigid walls as a physics: one entity per wall (in [`WallOrder`]), their motion, candidate
/// refresh and contact forces.
pub struct WallPhysics(pub Vec<Wall>);

impl Physics for WallPhysics {
    fn build(self, sim: &mut Simulation) {
        let order = self
            .0
            .into_iter()
            .map(|wall| {
                sim.world
                    .spawn((wall, WallLoad::default(), WallContacts::default()))
                    .id()
            })
            .collect();
        sim.world.insert_resource(WallOrder(order));
        sim.save_component::<Wall>()
            .save_component::<WallLoad>()
            .save_component::<WallContacts>()
            .rebuilt::<WallOrder>();
        sim.schedule.add_systems((
            move_walls.in_set(Stage::Kinematics),
            refresh_wall_candidates
                .after(crate::neighbours::update_neighbours)
                .in_set(Stage::Neighbours),
            wall_forces.in_set(Stage::Forces),
        ));
    }
}

/// Neighbours stage: refreshes every wall's candidate particles (see [`WallContacts`]).
pub fn refresh_wall_candidates(
    assembly: Query<(&Particles, &NeighbourList)>,
    mut walls: Query<(&Wall, &mut WallContacts)>,
) {
    for (particles, neighbours) in &assembly {
        for (wall, mut history) in &mut walls {
            history.refresh(wall, particles, neighbours.skin, neighbours.rebuilds);
        }
    }
}

/// Kinematics stage: places every wall where its prescribed motion puts it at the current time.
pub fn move_walls(clock: Res<SimClock>, mut walls: Query<&mut Wall>) {
    for mut wall in &mut walls {
        wall.point = wall.origin + wall.velocity * clock.time;
    }
}

/// One wall contact of a step: the particle, the pair force and the record.
type WallStepContact = (usize, PairForce, ContactRecord);

/// One wall candidate's step: its contact, if it touches, and the energies of a contact that
/// starts or parts (the event, and the tangential spring a parting one lets go).
type WallStep = (Option<WallStepContact>, f64, f64);

/// Candidate `i`'s contact with `wall` in this step, its tangential history `shear` advanced;
/// `was_touching` whether it touched at the last step.
fn wall_step(
    wall: &Wall,
    p: &Particles,
    i: usize,
    shear: &mut DVec3,
    was_touching: bool,
    damping: &Damping,
    dt: f64,
) -> WallStep {
    let (x, r) = (p.position[i], p.radius[i]);
    let distance = (x - wall.point).dot(wall.normal);
    // The wall plays particle j with zero radius, on the far side of −normal.
    let toward_wall = -wall.normal;
    let arm = toward_wall * r;
    let kin = PairKinematics {
        normal: toward_wall,
        distance,
        relative_velocity: wall.velocity - (p.velocity[i] + p.angular_velocity[i].cross(arm)),
    };
    let law = &wall.law;
    let event = contact_event_energy::<Spatial>(&kin, r, law.kn, was_touching, dt);
    if distance >= r {
        let slip = parting_slip_energy::<Spatial>(&kin, law.kt, *shear, dt);
        *shear = DVec3::ZERO;
        return (None, event, slip);
    }
    let dashpot = Dashpot::of(damping, law.damping_ratio, law.kn, law.kt, || p.mass[i]);
    let out = frictional_contact::<Spatial>(&kin, r, 0.0, law, dashpot, *shear, dt);
    *shear = out.shear;
    let record = out.record.following(&ContactRecord::default(), dt);
    (Some((i, out.force, record)), event, 0.0)
}

/// Forces stage: frictional contact of every candidate particle with every wall.
pub fn wall_forces(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    mut assembly: Query<&mut Particles>,
    mut walls: Query<(&Wall, &mut WallLoad, &mut WallContacts)>,
) {
    for mut particles in &mut assembly {
        for (wall, mut load, mut history) in &mut walls {
            let p = &*particles;
            let WallContacts {
                candidates,
                shear,
                records: previous,
                ..
            } = &mut *history;
            let previous = &*previous;
            let stepped: Vec<WallStep> = candidates
                .par_iter()
                .zip(shear.par_iter_mut())
                .with_min_len(PAIRS_PER_TASK)
                .map(|(&i, shear)| {
                    let was_touching = previous.binary_search_by_key(&i, |r| r.0).is_ok();
                    wall_step(wall, p, i as usize, shear, was_touching, &damping, clock.dt)
                })
                .collect();
            let contact_events = stepped.iter().map(|s| s.1).sum();
            let parting_slip = stepped.iter().map(|s| s.2).sum();
            let contacts = stepped.into_iter().filter_map(|s| s.0);
            let mut sum = WallLoad {
                contact_events,
                parting_slip,
                ..WallLoad::default()
            };
            let p = &mut *particles;
            history.records.clear();
            for (i, f, record) in contacts {
                history.records.push((i as u32, record));
                p.force[i] += f.on_i;
                p.torque[i] += f.torque(p.radius[i]);
                let contact_point = p.position[i] - wall.normal * p.radius[i];
                sum.force -= f.on_i;
                sum.moment += (contact_point - wall.point).cross(-f.on_i);
                sum.contacts += 1;
            }
            *load = sum;
        }
    }
}
