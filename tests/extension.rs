//! A new physics is one system added to one stage: the README's rolling-resistance example.

mod common;

use bevy_ecs::prelude::*;
use common::*;
use glam::DVec3;
use rockcut_systems::params::Dimension;
use rockcut_systems::{particles::Particles, Stage};

const C: f64 = 1e-10; // N·m·s

fn rolling_resistance(mut assembly: Query<&mut Particles>) {
    for mut p in &mut assembly {
        let p = &mut *p;
        for (t, w) in p.torque.iter_mut().zip(&p.angular_velocity) {
            *t -= C * *w;
        }
    }
}

#[test]
fn a_system_added_to_the_forces_stage_acts_on_the_particles() {
    let mut sim = assembly(
        Dimension::D3,
        material(1e8, 1e7, 0.5),
        &[DVec3::ZERO],
        &[1e-3],
        &[],
        vec![],
        1e-5,
    );
    sim.schedule
        .add_systems(rolling_resistance.in_set(Stage::Forces));
    let w0 = 100.0;
    sim.particles_mut().angular_velocity[0] = DVec3::new(0.0, 0.0, w0);
    let inertia = sim.particles().inertia[0];
    let steps = 1000;
    for _ in 0..steps {
        sim.step();
    }
    // Explicit Euler of dω/dt = −(C/I) ω: ω_n = ω₀ (1 − C Δt / I)^n.
    let expected = w0 * (1.0 - C * 1e-5 / inertia).powi(steps);
    assert_close(
        sim.particles().angular_velocity[0].z,
        expected,
        1e-9,
        "spin",
    );
    assert!(expected < 0.9 * w0, "the test must see the torque act");
}
