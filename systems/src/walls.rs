//! Rigid planar walls (platens) with prescribed velocity, and their frictional contact with
//! particles. The force the particles exert on each wall is accumulated for output.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::contacts::frictional_contact;
use crate::interaction::PairKinematics;
use crate::params::{ContactLaw, Damping, SimClock};
use crate::particles::Particles;

/// An infinite rigid plane (a line in 2D) moving at constant velocity.
#[derive(Component, Clone, Debug, PartialEq)]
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
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct WallLoad {
    pub force: DVec3,
    pub moment: DVec3,
    pub contacts: usize,
}

/// The wall entities in the order the scene lists them.
#[derive(Resource, Clone, Debug, Default)]
pub struct WallOrder(pub Vec<Entity>);

/// Tangential displacement history of every particle against one wall, indexed by slot.
#[derive(Component, Clone, Debug, Default)]
pub struct WallContacts {
    pub shear: Vec<DVec3>,
}

/// Kinematics stage: places every wall where its prescribed motion puts it at the current time.
pub fn move_walls(clock: Res<SimClock>, mut walls: Query<&mut Wall>) {
    for mut wall in &mut walls {
        wall.point = wall.origin + wall.velocity * clock.time;
    }
}

/// Forces stage: frictional contact of every particle with every wall.
pub fn wall_forces(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    mut assembly: Query<&mut Particles>,
    mut walls: Query<(&Wall, &mut WallLoad, &mut WallContacts)>,
) {
    for mut particles in &mut assembly {
        let n = particles.len();
        let Particles {
            position,
            velocity,
            angular_velocity,
            force,
            torque,
            radius,
            mass,
            ..
        } = &mut *particles;
        for (wall, mut load, mut history) in &mut walls {
            history.shear.resize(n, DVec3::ZERO);
            let (f, m, c) = force
                .par_iter_mut()
                .zip(torque.par_iter_mut())
                .zip(history.shear.par_iter_mut())
                .enumerate()
                .map(|(i, ((f, t), shear))| {
                    let (x, r) = (position[i], radius[i]);
                    let distance = (x - wall.point).dot(wall.normal);
                    if distance >= r {
                        if *shear != DVec3::ZERO {
                            *shear = DVec3::ZERO;
                        }
                        return (DVec3::ZERO, DVec3::ZERO, 0usize);
                    }
                    // The wall plays particle j with zero radius, on the far side of −normal.
                    let toward_wall = -wall.normal;
                    let arm = toward_wall * r;
                    let kin = PairKinematics {
                        normal: toward_wall,
                        distance,
                        relative_velocity: wall.velocity
                            - (velocity[i] + angular_velocity[i].cross(arm)),
                    };
                    let dashpot = damping.normal_dashpot(|| mass[i], wall.law.kn);
                    let out =
                        frictional_contact(&kin, r, 0.0, &wall.law, dashpot, *shear, clock.dt);
                    *shear = out.shear;
                    *f += out.force.on_i;
                    *t += out.force.torque(r);
                    let on_wall = -out.force.on_i;
                    (on_wall, (x + arm - wall.point).cross(on_wall), 1)
                })
                .reduce(
                    || (DVec3::ZERO, DVec3::ZERO, 0),
                    |a, b| (a.0 + b.0, a.1 + b.1, a.2 + b.2),
                );
            *load = WallLoad {
                force: f,
                moment: m,
                contacts: c,
            };
        }
    }
}
