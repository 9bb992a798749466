//! The elastic perfectly brittle bond of eqs (1)–(2): forces, breaking thresholds, moments.

mod common;

use common::*;
use glam::DVec3;
use rockcut_systems::bonds::BondLaw;
use rockcut_systems::params::Dimension;

const KN: f64 = 1.61129e10;
const KT: f64 = 0.3222e10;
const R: f64 = 1e-3;

fn law(rn: f64, rt: f64) -> BondLaw {
    BondLaw {
        kn: KN,
        kt: KT,
        rn,
        rt,
        damping_ratio: 0.0,
    }
}

/// Two touching, bonded particles of radius R along x.
fn pair(dim: Dimension, law: BondLaw) -> rockcut_systems::Simulation {
    assembly(
        dim,
        material(KN, KT, 0.5),
        &[DVec3::ZERO, DVec3::new(2.0 * R, 0.0, 0.0)],
        &[R, R],
        &[(0, 1, law)],
        vec![],
        1e-8,
    )
}

#[test]
fn normal_bond_force_is_kn_times_un_in_tension_and_compression() {
    for dim in [Dimension::D2, Dimension::D3] {
        for un in [1e-7, -2e-7] {
            let mut sim = pair(dim, law(1e30, 1e30));
            sim.particles_mut().position[1].x += un;
            run_pair_forces(&mut sim);
            let p = sim.particles();
            // Tension pulls particle 0 towards 1 (+x); compression pushes it away.
            assert_vec_close(
                p.force[0],
                DVec3::new(KN * un, 0.0, 0.0),
                1e-9,
                "force on 0",
            );
            assert_vec_close(
                p.force[1],
                DVec3::new(-KN * un, 0.0, 0.0),
                1e-9,
                "force on 1",
            );
            assert_eq!(p.torque[0], DVec3::ZERO, "a normal force has no moment");
        }
    }
}

#[test]
fn tangential_bond_force_is_kt_times_ut_with_the_right_moments_and_rotation() {
    for dim in [Dimension::D2, Dimension::D3] {
        let mut sim = pair(dim, law(1e30, 1e30));
        let dt = sim.clock().dt;
        // Particle 1 slides along +y at v for one step: u_t = v·dt.
        let v = 0.01;
        sim.particles_mut().velocity[1] = DVec3::new(0.0, v, 0.0);
        run_pair_forces(&mut sim);
        let ut = v * dt;
        let p = sim.particles();
        assert_vec_close(
            p.force[0],
            DVec3::new(0.0, KT * ut, 0.0),
            1e-9,
            "shear on 0",
        );
        assert_vec_close(
            p.force[1],
            DVec3::new(0.0, -KT * ut, 0.0),
            1e-9,
            "shear on 1",
        );
        // Moment = lever arm × force: (R x̂) × (kt ut ŷ) = R kt ut ẑ on both particles.
        let moment = DVec3::new(0.0, 0.0, R * KT * ut);
        assert_vec_close(p.torque[0], moment, 1e-9, "moment on 0");
        assert_vec_close(p.torque[1], moment, 1e-9, "moment on 1");
        // One integration step: Δω = T·Δt/I with the disc's or the sphere's inertia.
        let (m, torque) = (p.mass[0], p.torque[0]);
        let inertia = match dim {
            Dimension::D2 => 0.5 * m * R * R,
            Dimension::D3 => 0.4 * m * R * R,
        };
        run_integration(&mut sim);
        assert_vec_close(
            sim.particles().angular_velocity[0],
            torque * dt / inertia,
            1e-9,
            "angular velocity of 0",
        );
    }
}

/// The normal force at which the bond is exactly at its strength, then just above it.
#[test]
fn bond_breaks_exactly_when_the_tensile_strength_is_exceeded() {
    let un = 1.8e-6;
    let mut probe = pair(Dimension::D2, law(1e30, 1e30));
    probe.particles_mut().position[1].x += un;
    run_pair_forces(&mut probe);
    let at_strength = probe.particles().force[0].x; // kn·un as the law computes it
    for (rn, survives) in [(at_strength, true), (at_strength * (1.0 - 1e-12), false)] {
        let mut sim = pair(Dimension::D2, law(rn, 1e30));
        sim.particles_mut().position[1].x += un;
        run_pair_forces(&mut sim);
        assert_eq!(
            sim.bonds().list[0].intact,
            survives,
            "Rn = {rn:e}, Fn = {at_strength:e}"
        );
        let f = sim.particles().force[0].x;
        if survives {
            assert_eq!(f, at_strength);
        } else {
            // Broken and separated: an unbonded contact carries no tension.
            assert_eq!(f, 0.0);
        }
    }
}

#[test]
fn bond_breaks_exactly_when_the_shear_strength_is_exceeded() {
    let v = 0.05;
    let mut probe = pair(Dimension::D3, law(1e30, 1e30));
    probe.particles_mut().velocity[1] = DVec3::new(0.0, 0.0, v);
    run_pair_forces(&mut probe);
    let at_strength = probe.particles().force[0].length();
    for (rt, survives) in [(at_strength, true), (at_strength * (1.0 - 1e-12), false)] {
        let mut sim = pair(Dimension::D3, law(1e30, rt));
        sim.particles_mut().velocity[1] = DVec3::new(0.0, 0.0, v);
        run_pair_forces(&mut sim);
        assert_eq!(
            sim.bonds().list[0].intact,
            survives,
            "Rt = {rt:e}, |Ft| = {at_strength:e}"
        );
    }
}

#[test]
fn compression_never_breaks_a_bond() {
    let mut sim = pair(Dimension::D2, law(1.0, 1e30));
    sim.particles_mut().position[1].x -= 1e-5; // kn·un = −1.6e5 N, far beyond Rn = 1 N
    run_pair_forces(&mut sim);
    assert!(sim.bonds().list[0].intact);
    assert_close(
        sim.particles().force[0].x,
        -KN * 1e-5,
        1e-6,
        "compressive force",
    );
}

#[test]
fn a_non_finite_state_is_detected() {
    let mut sim = pair(Dimension::D2, law(1e30, 1e30));
    assert_eq!(sim.particles().first_non_finite(), None);
    sim.particles_mut().velocity[1].y = f64::NAN;
    assert_eq!(sim.particles().first_non_finite(), Some(1));
}
