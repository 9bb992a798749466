//! Bonds that carry a moment (the `bond_moments` plugin): the closed-form moment–rotation
//! stiffness and breaking moment of a bonded pair in pure bending and pure twist, a cantilever
//! of bonded particles against Euler–Bernoulli, and the paper's law unchanged without moments.

mod common;

use std::f64::consts::PI;

use bevy_ecs::prelude::*;
use common::*;
use glam::DVec3;
use rockcut_systems::benchmark::{block_particles, bonded_block};
use rockcut_systems::bond_moments::{BondMomentPhysics, BondMoments};
use rockcut_systems::bonds::BondLaw;
use rockcut_systems::params::{Damping, Dimension};
use rockcut_systems::particles::Particles;
use rockcut_systems::{Simulation, Stage};

const R: f64 = 1e-3;
const LAMBDA: f64 = 0.8;
const DT: f64 = 1e-8;

/// kn, kt (N/m per m of thickness in 2D, N/m in 3D), Rn and Rt (N/m or N) of the test bonds.
fn stiffness(dim: Dimension) -> (f64, f64) {
    match dim {
        Dimension::D2 => (1.6e10, 4.0e9),
        Dimension::D3 => (2.4e7, 6.0e6),
    }
}

/// The section of a bond of radius R̄ = λR, from its geometry: area A, second moment I and
/// polar moment J of a disc (3D) or of a strip of width 2R̄ and unit thickness (2D).
fn section(dim: Dimension) -> (f64, f64, f64) {
    let rb = LAMBDA * R;
    match dim {
        Dimension::D3 => (PI * rb * rb, PI * rb.powi(4) / 4.0, PI * rb.powi(4) / 2.0),
        Dimension::D2 => (2.0 * rb, (2.0 * rb).powi(3) / 12.0, f64::NAN),
    }
}

/// Two touching particles of radius R along x, bonded with moments (moment-contribution factor
/// `beta`), held in place (huge mass and inertia) and spun at ±w about `axis` so that their
/// relative rotation grows by 2w per unit time with no relative sliding at the bond.
fn spun_pair(dim: Dimension, axis: DVec3, w: f64, (rn, rt): (f64, f64), beta: f64) -> Simulation {
    let (kn, kt) = stiffness(dim);
    let law = BondLaw {
        kn,
        kt,
        rn,
        rt,
        damping_ratio: 0.0,
    };
    let mut sim = assembly(
        dim,
        material(kn, kt, 0.5),
        &[DVec3::ZERO, DVec3::new(2.0 * R, 0.0, 0.0)],
        &[R, R],
        &[(0, 1, law)],
        vec![],
        DT,
    );
    sim.add_physics(BondMomentPhysics {
        radius_ratio: vec![LAMBDA],
        moment_contribution: vec![beta],
    });
    {
        let mut p = sim.particles_mut();
        p.mass = vec![1e30; 2];
        p.inertia = vec![1e30; 2];
        p.angular_velocity = vec![-w * axis, w * axis];
    }
    sim
}

/// Steps until the bond breaks; returns the steps taken with it intact and the largest moment
/// on particle 1 about `axis` seen while it held.
fn turn_until_broken(sim: &mut Simulation, axis: DVec3, max_steps: usize) -> (usize, f64) {
    let mut peak: f64 = 0.0;
    for k in 0..max_steps {
        sim.step();
        if !sim.bonds().list[0].intact {
            return (k, peak);
        }
        peak = peak.max(-sim.particles().torque[1].dot(axis));
    }
    panic!("the bond held for {max_steps} steps");
}

#[test]
fn pure_bending_gives_kn_i_over_a_and_breaks_at_the_tensile_strength_times_i_over_r() {
    for (dim, beta) in [
        (Dimension::D2, 1.0),
        (Dimension::D3, 1.0),
        (Dimension::D3, 0.5),
    ] {
        let (kn, _) = stiffness(dim);
        let (a, i, _) = section(dim);
        let w = 20.0;
        // Strong enough to hold for about 1000 steps at β = 1.
        let rn = kn * LAMBDA * R * 2.0 * w * DT * 1000.5;
        let axis = match dim {
            Dimension::D2 => DVec3::Z,
            Dimension::D3 => DVec3::Y,
        };
        let mut sim = spun_pair(dim, axis, w, (rn, 1e30), beta);
        for _ in 0..100 {
            sim.step();
        }
        // Stiffness per area kn/A on the section's second moment: M = (kn/A)·I·θ.
        let theta = 2.0 * w * DT * 100.0;
        let expected = kn / a * i * theta;
        let p = sim.particles();
        assert_close(
            -p.torque[1].dot(axis),
            expected,
            1e-9,
            "bending moment on 1",
        );
        assert_close(p.torque[0].dot(axis), expected, 1e-9, "bending moment on 0");
        assert_eq!(p.force[0], DVec3::ZERO, "pure bending: no force");
        // Breaks when the edge stress β·M·R̄/I reaches σ̄ = Rn/A.
        let m_break = rn / a * i / (beta * LAMBDA * R);
        let (held, peak) = turn_until_broken(&mut sim, axis, 10_000_000);
        let step_moment = kn / a * i * 2.0 * w * DT;
        assert!(
            peak <= m_break && peak > m_break - 1.01 * step_moment,
            "{dim:?}: held up to {peak:e} N·m for {held} steps, breaking moment {m_break:e}"
        );
        let moments = sim.world.get::<BondMoments>(sim.assembly()).unwrap();
        assert_eq!(moments.broken_by_moment, 1);
        assert_eq!(
            sim.particles().torque[1],
            DVec3::ZERO,
            "a broken bond has no moment"
        );
    }
}

#[test]
fn pure_twist_gives_kt_j_over_a_and_breaks_at_the_shear_strength_times_j_over_r() {
    let dim = Dimension::D3;
    let (_, kt) = stiffness(dim);
    let (a, _, j) = section(dim);
    let w = 20.0;
    let rt = kt * LAMBDA * R * 2.0 * w * DT * 1000.5;
    let mut sim = spun_pair(dim, DVec3::X, w, (1e30, rt), 1.0);
    for _ in 0..100 {
        sim.step();
    }
    let theta = 2.0 * w * DT * 100.0;
    let expected = kt / a * j * theta;
    assert_close(
        -sim.particles().torque[1].x,
        expected,
        1e-9,
        "twisting moment on 1",
    );
    let t = sim.particles().torque[1];
    assert!(t.y == 0.0 && t.z == 0.0, "pure twist bends nothing: {t}");
    let m_break = rt / a * j / (LAMBDA * R);
    let (held, peak) = turn_until_broken(&mut sim, DVec3::X, 10_000_000);
    let step_moment = kt / a * j * 2.0 * w * DT;
    assert!(
        peak <= m_break && peak > m_break - 1.01 * step_moment,
        "held up to {peak:e} N·m for {held} steps, breaking moment {m_break:e}"
    );
}

/// A transverse force on one particle, added in the Forces stage.
#[derive(Resource)]
struct TipLoad {
    particle: usize,
    force: DVec3,
}

fn tip_load(load: Res<TipLoad>, mut assembly: Query<&mut Particles>) {
    for mut p in &mut assembly {
        p.force[load.particle] += load.force;
    }
}

/// A straight chain of n + 1 bonded particles of radius R along x, the first one clamped, a
/// force P along y on the last one, relaxed under local damping until it is static: its tip
/// deflection against δ = P·L³/(3·E·I) with L = 2nR and the bonds' modulus E = (kn/A)·2R.
fn cantilever_deflection(dim: Dimension, n: usize, load: f64) -> (f64, f64) {
    let (kn, kt) = stiffness(dim);
    let law = BondLaw {
        kn,
        kt,
        rn: 1e30,
        rt: 1e30,
        damping_ratio: 0.0,
    };
    let centres: Vec<DVec3> = (0..=n)
        .map(|k| DVec3::new(2.0 * R * k as f64, 0.0, 0.0))
        .collect();
    let bonded: Vec<(u32, u32, BondLaw)> = (0..n as u32).map(|k| (k, k + 1, law)).collect();
    let mut sim = assembly(
        dim,
        material(kn, kt, 0.5),
        &centres,
        &vec![R; n + 1],
        &bonded,
        vec![],
        1.0,
    );
    sim.add_physics(BondMomentPhysics {
        radius_ratio: vec![LAMBDA],
        moment_contribution: vec![1.0],
    });
    let p = sim.particles();
    let moments = sim.world.get::<BondMoments>(sim.assembly()).unwrap();
    let dt = 0.5
        * rockcut_systems::bond_moments::combined_time_step(
            (2.0 * p.mass[1] / (dim.max_coordination() * kn)).sqrt(),
            rockcut_systems::bond_moments::rotation_time_step(dim, p, moments, sim.bonds()),
        );
    sim.world
        .resource_mut::<rockcut_systems::params::SimClock>()
        .dt = dt;
    sim.world
        .insert_resource(Damping::Local { coefficient: 0.7 });
    sim.world.insert_resource(TipLoad {
        particle: n,
        force: DVec3::Y * load,
    });
    sim.schedule.add_systems(tip_load.in_set(Stage::Forces));
    {
        let mut p = sim.particles_mut();
        p.mass[0] = 1e30;
        p.inertia[0] = 1e30;
    }
    let (a, i, _) = section(dim);
    let length = 2.0 * R * n as f64;
    let modulus = kn / a * 2.0 * R;
    let expected = load * length.powi(3) / (3.0 * modulus * i);
    let mut last = f64::NAN;
    for round in 0..200 {
        for _ in 0..2000 {
            sim.step();
        }
        let y = sim.particles().position[n].y;
        if (y - last).abs() < 1e-6 * expected && round > 5 {
            return (y, expected);
        }
        last = y;
    }
    panic!("{dim:?}: the cantilever did not come to rest (tip at {last:e} m)");
}

#[test]
fn a_cantilever_of_bonded_particles_deflects_as_euler_bernoulli_predicts() {
    for dim in [Dimension::D2, Dimension::D3] {
        let load = match dim {
            Dimension::D2 => 2.0e2,
            Dimension::D3 => 0.04,
        };
        let (tip, expected) = cantilever_deflection(dim, 12, load);
        let error = (tip - expected) / expected;
        println!(
            "{dim:?}: tip {tip:e} m, Euler–Bernoulli {expected:e} m ({:+.2} %)",
            100.0 * error
        );
        assert!(
            error.abs() < 0.05,
            "{dim:?}: tip deflection {tip:e} m, Euler–Bernoulli {expected:e} m ({:+.2} %)",
            100.0 * error
        );
    }
}

/// The positions of a bonded block squeezed between platens until bonds break, with or without
/// the plugin at radius ratio 0.
fn squeezed_block(dim: Dimension, plugin: bool) -> (Vec<DVec3>, usize) {
    let setup = bonded_block(dim, block_particles(dim, 250, 3), 1.0);
    let mut sim = Simulation::new(setup);
    if plugin {
        sim.add_physics(BondMomentPhysics {
            radius_ratio: vec![0.0],
            moment_contribution: vec![1.0],
        });
    }
    for _ in 0..12_000 {
        sim.step();
    }
    (sim.particles().position.clone(), sim.bonds().broken_count())
}

#[test]
fn without_moments_the_paper_law_is_unchanged_bit_for_bit() {
    for dim in [Dimension::D2, Dimension::D3] {
        let (plain, broken) = squeezed_block(dim, false);
        let (with_zero_moments, broken_too) = squeezed_block(dim, true);
        assert!(broken > 0, "{dim:?}: the block should crack");
        assert_eq!(broken, broken_too, "{dim:?}: same bonds broken");
        assert!(
            plain == with_zero_moments,
            "{dim:?}: positions differ with moments of radius 0"
        );
    }
}

/// A checkpoint keeps the bonds' accumulated rotations: a pair turned halfway to breaking,
/// saved and restored into a fresh simulation, breaks at the same step as the original.
#[test]
fn a_checkpoint_keeps_the_bond_rotations() {
    let dim = Dimension::D3;
    let (kn, _) = stiffness(dim);
    let w = 20.0;
    let rn = kn * LAMBDA * R * 2.0 * w * DT * 200.5;
    let mut original = spun_pair(dim, DVec3::Y, w, (rn, 1e30), 1.0);
    for _ in 0..100 {
        original.step();
    }
    let saved = original.checkpoint().expect("checkpoint");
    let mut restored = spun_pair(dim, DVec3::Y, w, (rn, 1e30), 1.0);
    assert!(restored.unregistered_types().is_empty());
    restored.restore(&saved).expect("restore");
    let (a, _) = turn_until_broken(&mut original, DVec3::Y, 1000);
    let (b, _) = turn_until_broken(&mut restored, DVec3::Y, 1000);
    assert_eq!(a, b, "steps to breaking after the checkpoint");
    assert!(
        (95..=105).contains(&a),
        "broke {a} steps after the checkpoint"
    );
}
