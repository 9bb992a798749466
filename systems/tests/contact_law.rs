//! Unbonded contacts: compressive-only normal force, Coulomb friction, energy conservation.

mod common;

use common::*;
use glam::DVec3;
use rockcut_systems::params::{ContactLaw, Dimension, Gravity};
use rockcut_systems::walls::Wall;

const KN: f64 = 1e8;
const KT: f64 = 5e7;
const R: f64 = 1e-3;

#[test]
fn tangential_force_grows_as_kt_ut_until_it_slides_at_mu_fn() {
    let mu = 0.4;
    let overlap = 1e-6;
    for dim in [Dimension::D2, Dimension::D3] {
        let mut sim = assembly(
            dim,
            material(KN, KT, mu),
            &[DVec3::ZERO, DVec3::new(2.0 * R - overlap, 0.0, 0.0)],
            &[R, R],
            &[],
            vec![],
            1e-7,
        );
        let dt = sim.clock().dt;
        let v = 0.1;
        let limit = mu * KN * overlap;
        let mut slid = false;
        for k in 1..=200 {
            sim.particles_mut().velocity[1] = DVec3::new(0.0, v, 0.0);
            run_pair_forces(&mut sim);
            let f = sim.particles().force[0];
            assert_close(f.x, -KN * overlap, 1e-6, "normal force (repulsive)");
            let elastic = KT * v * dt * k as f64;
            let expected = elastic.min(limit);
            assert_close(
                f.y,
                expected,
                1e-6,
                &format!("tangential force at step {k}"),
            );
            slid |= elastic > limit;
        }
        assert!(slid, "the test must reach the Coulomb limit");
    }
}

#[test]
fn separated_particles_feel_no_force() {
    let mut sim = assembly(
        Dimension::D3,
        material(KN, KT, 0.5),
        &[DVec3::ZERO, DVec3::new(2.0 * R + 1e-7, 0.0, 0.0)],
        &[R, R],
        &[],
        vec![],
        1e-7,
    );
    run_pair_forces(&mut sim);
    assert_eq!(sim.particles().force[0], DVec3::ZERO);
}

/// A spinning-free sphere (disc) launched along a frictional floor slides, decelerating at μg,
/// until it rolls without slipping at 5/7 (2/3 for a disc) of its launch speed.
#[test]
fn sliding_particle_on_a_frictional_wall_starts_rolling_at_the_analytic_speed() {
    let mu = 0.3;
    let g = 9.81;
    for (dim, ratio) in [(Dimension::D3, 5.0 / 7.0), (Dimension::D2, 2.0 / 3.0)] {
        let law = ContactLaw {
            kn: 1e7,
            kt: 1e7,
            friction: mu,
            damping_ratio: 0.0,
        };
        let floor = Wall::new("floor", DVec3::ZERO, DVec3::Y, DVec3::ZERO, law);
        let m = DENSITY * dim.particle_volume(R);
        let rest = m * g / law.kn; // static overlap under gravity
        let mut sim = assembly(
            dim,
            material(KN, KT, mu),
            &[DVec3::new(0.0, R - rest, 0.0)],
            &[R],
            &[],
            vec![floor],
            2e-6,
        );
        sim.world.insert_resource(Gravity(DVec3::new(0.0, -g, 0.0)));
        let v0 = 0.1;
        sim.particles_mut().velocity[0] = DVec3::new(v0, 0.0, 0.0);
        // Slip ends at t = v0 (1 − ratio)/(μ g); run well past it.
        let t_slip = v0 * (1.0 - ratio) / (mu * g);
        let steps = (2.0 * t_slip / sim.clock().dt) as usize;
        for _ in 0..steps {
            sim.step();
        }
        let p = sim.particles();
        assert_close(p.velocity[0].x, ratio * v0, 5e-3, "rolling speed");
        // Rolling without slipping: v = −ω_z R.
        assert_close(
            -p.angular_velocity[0].z * R,
            p.velocity[0].x,
            5e-3,
            "no slip",
        );
    }
}

/// Head-on and oblique collisions of frictionless particles, no damping: the kinetic energy
/// after the collision equals the energy before.
#[test]
fn undamped_elastic_collision_conserves_energy() {
    for dim in [Dimension::D2, Dimension::D3] {
        for offset in [0.0, 0.7 * R] {
            let mut sim = assembly(
                dim,
                material(KN, 0.0, 0.0),
                // Just apart along x, so that they meet after a few hundred steps.
                &[
                    DVec3::ZERO,
                    DVec3::new(
                        ((1.8 * R).powi(2) - offset * offset).sqrt() + 5e-6,
                        offset,
                        0.0,
                    ),
                ],
                &[R, 0.8 * R],
                &[],
                vec![],
                0.0,
            );
            let dt = 0.05 * {
                let p = sim.particles();
                (p.mass[1] / KN).sqrt()
            };
            sim.world
                .resource_mut::<rockcut_systems::params::SimClock>()
                .dt = dt;
            sim.particles_mut().velocity[0] = DVec3::new(1.0, 0.0, 0.0);
            sim.particles_mut().velocity[1] = DVec3::new(-0.5, 0.0, 0.0);
            let before = sim.particles().kinetic_energy();
            let mut touched = false;
            for _ in 0..20_000 {
                sim.step();
                let p = sim.particles();
                let gap = p.position[0].distance(p.position[1]) - p.radius[0] - p.radius[1];
                touched |= gap < 0.0;
                if touched && gap > 1e-5 {
                    break;
                }
            }
            assert!(touched, "the particles must collide");
            let after = sim.particles().kinetic_energy();
            let drift = (after - before).abs() / before;
            assert!(
                drift < 1e-3,
                "{dim:?}, offset {offset}: energy drift {drift:e}"
            );
            // Momentum is conserved exactly by pairwise forces.
            let p = sim.particles();
            let momentum = p.velocity[0] * p.mass[0] + p.velocity[1] * p.mass[1];
            assert_vec_close(
                momentum,
                DVec3::new(p.mass[0] - 0.5 * p.mass[1], 0.0, 0.0),
                1e-9,
                "momentum",
            );
        }
    }
}
