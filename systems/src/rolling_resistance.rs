//! A linear rolling resistance: a torque T = −c·ω on every particle, and the energy it has
//! taken from each (docs/design.md's example of adding a physics as a plugin).

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use crate::params::SimClock;
use crate::{particles::Particles, Physics, Simulation, Stage};

/// The plugin: its one parameter.
pub struct RollingResistance {
    /// c (N·m·s)
    pub coefficient: f64,
}

#[derive(Resource)]
struct RollingCoefficient(f64);

/// Energy dissipated by rolling resistance, per particle (J; 2D per m of thickness).
#[derive(Component, Clone, Debug, Default, Serialize, Deserialize)]
pub struct RollingDissipation(pub Vec<f64>);

impl RollingDissipation {
    /// Over all particles (J).
    pub fn total(&self) -> f64 {
        self.0.iter().sum()
    }
}

impl Physics for RollingResistance {
    fn build(self, sim: &mut Simulation) {
        let n = sim.particles().len();
        let assembly = sim.assembly();
        sim.world
            .entity_mut(assembly)
            .insert(RollingDissipation(vec![0.0; n]));
        sim.save_component::<RollingDissipation>();
        sim.world
            .insert_resource(RollingCoefficient(self.coefficient));
        sim.rebuilt::<RollingCoefficient>();
        sim.schedule
            .add_systems(rolling_resistance.in_set(Stage::Forces));
    }
}

/// Forces stage: T −= c·ω on each particle, and c·|ω|²·Δt booked as dissipated.
fn rolling_resistance(
    c: Res<RollingCoefficient>,
    clock: Res<SimClock>,
    mut assembly: Query<(&mut Particles, &mut RollingDissipation)>,
) {
    for (mut p, mut lost) in &mut assembly {
        let p = &mut *p;
        let torques = p.torque.iter_mut().zip(&p.angular_velocity);
        for ((t, w), e) in torques.zip(&mut lost.0) {
            *t -= c.0 * *w;
            *e += c.0 * w.length_squared() * clock.dt;
        }
    }
}
