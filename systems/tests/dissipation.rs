//! Dissipation at the contacts: dashpots from a coefficient of restitution (a particle bouncing
//! on a wall, two particles colliding) and the damping ratio of bonds (a bonded pair's
//! ring-down against the logarithmic decrement).

mod common;

use common::{assembly, assert_close, material};
use glam::DVec3;
use rockcut_systems::bonds::BondLaw;
use rockcut_systems::params::{damping_ratio_of_restitution, ContactLaw, Dimension, SimClock};
use rockcut_systems::walls::Wall;

const KN: f64 = 1e8;
const R: f64 = 1e-3;

fn set_dt(sim: &mut rockcut_systems::Simulation, fraction_of_period: f64) {
    let m = sim.particles().mass[0];
    sim.world.resource_mut::<SimClock>().dt = fraction_of_period * (m / KN).sqrt();
}

/// A particle dropped at 1 m/s on a wall whose contact has restitution e leaves at e·v.
#[test]
fn particle_bouncing_on_a_wall_leaves_at_e_times_its_speed() {
    for dim in [Dimension::D2, Dimension::D3] {
        for e in [0.2, 0.5, 0.8] {
            let law = ContactLaw {
                kn: KN,
                kt: 0.5 * KN,
                friction: 0.5,
                damping_ratio: damping_ratio_of_restitution(e),
            };
            let floor = Wall::new("floor", DVec3::ZERO, DVec3::Y, DVec3::ZERO, law);
            let mut sim = assembly(
                dim,
                material(KN, 0.5 * KN, 0.5),
                &[DVec3::new(0.0, R + 2e-6, 0.0)],
                &[R],
                &[],
                vec![floor],
                0.0,
            );
            // The dashpot force c·v jumps at the step a contact starts and ends, an error of
            // order ζ·ωΔt in e (1 % at e = 0.2 and ωΔt = 0.01): a fine step for the test.
            set_dt(&mut sim, 0.002);
            sim.particles_mut().velocity[0] = DVec3::new(0.0, -1.0, 0.0);
            let mut touched = false;
            for _ in 0..400_000 {
                sim.step();
                let y = sim.particles().position[0].y;
                touched |= y < R;
                if touched && y > R + 1e-6 {
                    break;
                }
            }
            assert!(touched, "the particle must reach the wall");
            let v = sim.particles().velocity[0];
            assert_close(v.y, e, 0.01, &format!("{dim:?}, e = {e}: rebound speed"));
            assert!(v.x.abs() < 1e-12, "a normal impact stays normal");
        }
    }
}

/// Two particles of different sizes meet head-on; their relative speed after the collision is
/// e times that before, and their momentum is unchanged.
#[test]
fn colliding_particles_separate_at_e_times_their_approach_speed() {
    for dim in [Dimension::D2, Dimension::D3] {
        for e in [0.2, 0.5, 0.8] {
            let mut rock = material(KN, 0.5 * KN, 0.5);
            rock.contact_damping_ratio = damping_ratio_of_restitution(e);
            let mut sim = assembly(
                dim,
                rock,
                &[DVec3::ZERO, DVec3::new(1.8 * R + 5e-6, 0.0, 0.0)],
                &[R, 0.8 * R],
                &[],
                vec![],
                0.0,
            );
            set_dt(&mut sim, 0.002);
            sim.particles_mut().velocity[0] = DVec3::new(1.0, 0.0, 0.0);
            sim.particles_mut().velocity[1] = DVec3::new(-0.5, 0.0, 0.0);
            let mut touched = false;
            for _ in 0..400_000 {
                sim.step();
                let p = sim.particles();
                let gap = p.position[0].distance(p.position[1]) - p.radius[0] - p.radius[1];
                touched |= gap < 0.0;
                if touched && gap > 1e-6 {
                    break;
                }
            }
            assert!(touched, "the particles must collide");
            let p = sim.particles();
            let separation = (p.velocity[1] - p.velocity[0]).x;
            assert_close(separation, 1.5 * e, 0.01, &format!("{dim:?}, e = {e}"));
            let momentum = p.velocity[0].x * p.mass[0] + p.velocity[1].x * p.mass[1];
            assert_close(momentum, p.mass[0] - 0.5 * p.mass[1], 1e-9, "momentum");
        }
    }
}

/// A bonded pair stretched and released rings down with the logarithmic decrement of its
/// damping ratio: successive peaks of the stretch fall by exp(2πζ/√(1 − ζ²)).
#[test]
fn bonded_pair_rings_down_with_the_ratios_logarithmic_decrement() {
    for dim in [Dimension::D2, Dimension::D3] {
        for zeta in [0.02, 0.1] {
            let law = BondLaw {
                kn: KN,
                kt: 0.5 * KN,
                rn: 1e30,
                rt: 1e30,
                damping_ratio: zeta,
            };
            let mut sim = assembly(
                dim,
                material(KN, 0.5 * KN, 0.5),
                &[DVec3::ZERO, DVec3::new(2.0 * R, 0.0, 0.0)],
                &[R, R],
                &[(0, 1, law)],
                vec![],
                0.0,
            );
            set_dt(&mut sim, 0.005);
            let rest = 2.0 * R;
            sim.particles_mut().position[1].x = rest + 1e-6;
            let mut peaks = Vec::new();
            let mut previous = [0.0, 1e-6];
            for _ in 0..200_000 {
                sim.step();
                let p = sim.particles();
                let stretch = p.position[1].x - p.position[0].x - rest;
                if previous[1] > previous[0] && previous[1] > stretch && previous[1] > 0.0 {
                    peaks.push(previous[1]);
                }
                previous = [previous[1], stretch];
                if peaks.len() == 4 {
                    break;
                }
            }
            assert_eq!(peaks.len(), 4, "four peaks of the ring-down");
            let measured = (peaks[0] / peaks[3]).ln() / 3.0;
            let expected = 2.0 * std::f64::consts::PI * zeta / (1.0 - zeta * zeta).sqrt();
            assert_close(measured, expected, 0.02, &format!("{dim:?}, ζ = {zeta}"));
        }
    }
}

/// A restitution of 1 (ζ = 0) is the elastic contact: no dashpot at all.
#[test]
fn restitution_one_is_the_elastic_contact() {
    assert_eq!(damping_ratio_of_restitution(1.0), 0.0);
    // e = 0.5: ζ = ln 2 / √(π² + ln² 2).
    let l = 2f64.ln();
    assert_close(
        damping_ratio_of_restitution(0.5),
        l / (std::f64::consts::PI.powi(2) + l * l).sqrt(),
        1e-15,
        "ζ(0.5)",
    );
}
