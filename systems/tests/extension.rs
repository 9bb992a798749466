//! A new physics is a plugin: its parameter, its per-particle state and its system registered
//! in one place (docs/design.md's rolling-resistance example, `rockcut_systems::rolling_resistance`).

mod common;

use common::*;
use glam::DVec3;
use rockcut_systems::params::Dimension;
use rockcut_systems::rolling_resistance::{RollingDissipation, RollingResistance};

#[test]
fn a_physics_plugin_acts_on_the_particles_and_keeps_its_own_state() {
    let c = 1e-10;
    let mut sim = assembly(
        Dimension::D3,
        material(1e8, 1e7, 0.5),
        &[DVec3::ZERO],
        &[1e-3],
        &[],
        vec![],
        1e-5,
    );
    sim.add_physics(RollingResistance { coefficient: c });
    let w0 = 100.0;
    sim.particles_mut().angular_velocity[0] = DVec3::new(0.0, 0.0, w0);
    let inertia = sim.particles().inertia[0];
    let steps = 1000;
    for _ in 0..steps {
        sim.step();
    }
    // Explicit Euler of dω/dt = −(c/I) ω: ω_n = ω₀ (1 − c Δt / I)^n.
    let expected = w0 * (1.0 - c * 1e-5 / inertia).powi(steps);
    let w = sim.particles().angular_velocity[0].z;
    assert_close(w, expected, 1e-9, "spin");
    assert!(expected < 0.9 * w0, "the test must see the torque act");
    // The energy the plugin says it took is the kinetic energy the particle lost.
    let lost = sim
        .world
        .get::<RollingDissipation>(sim.assembly())
        .unwrap()
        .0[0];
    let kinetic = 0.5 * inertia * (w0 * w0 - w * w);
    assert_close(lost, kinetic, 1e-3, "dissipated energy");
}
