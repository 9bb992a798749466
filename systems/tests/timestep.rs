//! The critical time step: the closed form of its bound, and a disc squeezed between two stiff
//! walls that stays bounded at the bound's step and grows past the true limit.

mod common;

use common::{assembly, material};
use glam::DVec3;
use rockcut_systems::params::{ContactLaw, Dimension, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::timestep::critical_time_step;
use rockcut_systems::walls::Wall;

const R: f64 = 1e-3;
const K_ROCK: f64 = 1e8;

fn wall_law(kn: f64, kt: f64) -> ContactLaw {
    ContactLaw {
        kn,
        kt,
        friction: 0.5,
        damping_ratio: 0.0,
    }
}

/// One disc of the rock material (kt = 0, so its stiffest spring is kn).
fn one_disc() -> (Particles, Materials, f64) {
    let materials = Materials::new(vec![material(K_ROCK, 0.0, 0.5)]);
    let particles = Particles::new(
        Dimension::D2,
        vec![DVec3::ZERO],
        vec![R],
        vec![0],
        &materials.list,
    );
    let mass = particles.mass[0];
    (particles, materials, mass)
}

/// Δt = 2/ω with ω² = (2·Z·k_rock + Σ (k_wall − 2·k_rock) over the walls stiffer than two rock
/// springs) / m, Z = 6 in 2D; a disc's tangential spring counts three times (1 + m r²/I = 3).
#[test]
fn the_bound_counts_each_wall_once_and_only_past_two_rock_springs() {
    let (particles, materials, m) = one_disc();
    let dt =
        |walls: &[ContactLaw]| critical_time_step(Dimension::D2, &particles, &materials, walls);
    let rock_only = 2.0 / (12.0 * K_ROCK / m).sqrt();
    assert!((dt(&[]) / rock_only - 1.0).abs() < 1e-12);
    // A wall no stiffer than two rock springs leaves the step as it is.
    assert_eq!(dt(&[wall_law(2.0 * K_ROCK, 0.0)]), dt(&[]));
    // A stiff tool: its normal spring, then its tangential one driving the spin.
    let stiff = 50.0 * K_ROCK;
    let expected = |k_walls: f64| 2.0 / ((12.0 * K_ROCK + k_walls) / m).sqrt();
    let one = dt(&[wall_law(stiff, 0.0)]);
    assert!((one / expected(stiff - 2.0 * K_ROCK) - 1.0).abs() < 1e-12);
    let spinning = dt(&[wall_law(stiff, stiff)]);
    assert!((spinning / expected(3.0 * stiff - 2.0 * K_ROCK) - 1.0).abs() < 1e-12);
    // Two stiff walls add both; a soft one beside them adds nothing.
    let two = dt(&[
        wall_law(stiff, 0.0),
        wall_law(K_ROCK, 0.0),
        wall_law(stiff, 0.0),
    ]);
    assert!((two / expected(2.0 * (stiff - 2.0 * K_ROCK)) - 1.0).abs() < 1e-12);
}

/// A disc of the rock material squeezed between two walls of normal stiffness `k_wall` (pressed
/// δ into each), started δ/100 off centre at rest; its offset |x| over each of `steps` undamped
/// steps of `dt`, stopping early once it passes δ/2 (the linear range ends at δ).
fn squeezed_disc_offsets(k_wall: f64, dt: f64, steps: usize) -> Vec<f64> {
    let law = wall_law(k_wall, 0.0);
    let walls = vec![
        Wall::new(
            "left",
            DVec3::new(-R + DELTA, 0.0, 0.0),
            DVec3::X,
            DVec3::ZERO,
            law,
        ),
        Wall::new(
            "right",
            DVec3::new(R - DELTA, 0.0, 0.0),
            -DVec3::X,
            DVec3::ZERO,
            law,
        ),
    ];
    let start = DVec3::new(0.01 * DELTA, 0.0, 0.0);
    let rock = material(K_ROCK, 0.0, 0.5);
    let mut sim = assembly(Dimension::D2, rock, &[start], &[R], &[], walls, dt);
    let mut offsets = Vec::new();
    for _ in 0..steps {
        sim.step();
        let x = sim.particles().position[0].x.abs();
        offsets.push(x);
        if x.is_nan() || x >= 0.5 * DELTA {
            break;
        }
    }
    offsets
}

const DELTA: f64 = 1e-6;

/// Between two walls the disc oscillates at ω² = 2·k_wall/m. At the bound's step its swing keeps
/// its size over 20 000 steps; past the true limit 2/ω it grows fifty-fold within a few hundred.
/// A bound that left out the walls (the rock's 2/√(12 k_rock/m), 13 times the true limit here)
/// would fail the first part.
#[test]
fn a_disc_between_stiff_walls_is_stable_at_the_bound_and_not_past_the_limit() {
    let k_wall = 1000.0 * K_ROCK;
    let (particles, materials, m) = one_disc();
    let law = wall_law(k_wall, 0.0);
    let bound = critical_time_step(Dimension::D2, &particles, &materials, &[law, law]);
    let limit = 2.0 / (2.0 * k_wall / m).sqrt();
    assert!(bound < limit);
    let largest = |x: &[f64]| x.iter().fold(0.0f64, |a, &v| a.max(v));
    let at_bound = squeezed_disc_offsets(k_wall, 0.99 * bound, 20_000);
    assert_eq!(
        at_bound.len(),
        20_000,
        "left the linear range at the bound's step"
    );
    let growth = largest(&at_bound[18_000..]) / largest(&at_bound[..2_000]);
    assert!(
        (growth - 1.0).abs() < 0.01,
        "the swing changed {growth}× at the bound's step"
    );
    let past_limit = squeezed_disc_offsets(k_wall, 1.05 * limit, 2_000);
    assert!(
        past_limit.len() < 2_000,
        "still within δ/2 after 2000 steps past the limit"
    );
}
