//! The planar pair arithmetic (discs) agrees with the general one on in-plane states: the
//! kinematics to rounding, the bond and contact laws bit for bit.

mod common;

use common::*;
use glam::DVec3;
use rockcut_systems::bonds::{bond_law, Bond, BondLaw};
use rockcut_systems::contacts::frictional_contact;
use rockcut_systems::dim::{Planar, Spatial};
use rockcut_systems::interaction::PairKinematics;
use rockcut_systems::params::ContactLaw;
use rockcut_systems::params::Dimension;
use rockcut_systems::rng::SplitMix64;

#[test]
fn planar_kinematics_equal_the_general_ones_in_the_plane() {
    let mut rng = SplitMix64::new(4);
    let mut u = |s: f64| rng.uniform(-s, s);
    for _ in 0..200 {
        let centres = [
            DVec3::new(u(1e-3), u(1e-3), 0.0),
            DVec3::new(u(1e-3), u(1e-3), 0.0),
        ];
        let mut sim = assembly(
            Dimension::D2,
            material(1e8, 1e7, 0.5),
            &centres,
            &[4e-4, 6e-4],
            &[],
            vec![],
            1e-7,
        );
        {
            let mut p = sim.particles_mut();
            for k in 0..2 {
                p.velocity[k] = DVec3::new(u(1.0), u(1.0), 0.0);
                p.angular_velocity[k] = DVec3::new(0.0, 0.0, u(100.0));
            }
        }
        let p = sim.particles();
        let (a, b) = (
            PairKinematics::of(p, 0, 1),
            PairKinematics::of_planar(p, 0, 1),
        );
        assert_vec_close(b.normal, a.normal, 1e-12, "normal");
        assert_close(b.distance, a.distance, 1e-12, "distance");
        assert_vec_close(
            b.relative_velocity,
            a.relative_velocity,
            1e-12,
            "relative velocity",
        );
    }
}

/// The x and y components of a planar result equal the general one's bit for bit, and its z
/// component is zero.
fn assert_same_in_plane(planar: DVec3, general: DVec3, what: &str) {
    assert_eq!(
        (planar.x, planar.y),
        (general.x, general.y),
        "{what}: in-plane components"
    );
    assert_eq!(planar.z, 0.0, "{what}: out-of-plane component");
    assert_eq!(general.z, 0.0, "{what}: general out-of-plane component");
}

#[test]
fn planar_bond_and_contact_laws_equal_the_general_ones_bit_for_bit() {
    let mut rng = SplitMix64::new(9);
    let mut u = |s: f64| rng.uniform(-s, s);
    let bond_law_params = BondLaw {
        kn: 1e10,
        kt: 2e9,
        rn: 3e4,
        rt: 3e4,
        damping_ratio: 0.0,
    };
    let contact = ContactLaw {
        kn: 1e10,
        kt: 2e9,
        friction: 0.5,
        damping_ratio: 0.0,
    };
    let dt = 1e-7;
    // Both dashpots on, so that the planar arithmetic of each is checked.
    let dashpot = rockcut_systems::params::Dashpot {
        normal: 30.0,
        tangential: 20.0,
        viscous: 10.0,
    };
    for _ in 0..500 {
        let normal = {
            let a = u(std::f64::consts::PI);
            DVec3::new(a.cos(), a.sin(), 0.0)
        };
        let kin = PairKinematics {
            normal,
            distance: 2e-3 + u(2e-6),
            relative_velocity: DVec3::new(u(1.0), u(1.0), 0.0),
        };
        let bond = Bond {
            i: 0,
            j: 1,
            rest_length: 2e-3,
            law: 0,
            shear: DVec3::new(u(1e-6), u(1e-6), 0.0),
            intact: true,
        };
        let (p, g) = (
            bond_law::<Planar>(&kin, &bond, &bond_law_params, dashpot, dt),
            bond_law::<Spatial>(&kin, &bond, &bond_law_params, dashpot, dt),
        );
        assert_eq!(p.intact, g.intact, "bond breaks alike");
        assert_same_in_plane(p.shear, g.shear, "bond shear");
        assert_same_in_plane(p.force.on_i, g.force.on_i, "bond force");
        assert_eq!(
            p.force.moment_per_radius.z, g.force.moment_per_radius.z,
            "bond moment"
        );
        let (p, g) = (
            frictional_contact::<Planar>(&kin, 1e-3, 1e-3, &contact, dashpot, bond.shear, dt),
            frictional_contact::<Spatial>(&kin, 1e-3, 1e-3, &contact, dashpot, bond.shear, dt),
        );
        assert_same_in_plane(p.shear, g.shear, "contact shear");
        assert_same_in_plane(p.force.on_i, g.force.on_i, "contact force");
        assert_same_in_plane(
            p.record.slip_velocity,
            g.record.slip_velocity,
            "slip velocity",
        );
        assert_eq!(p.record.sliding, g.record.sliding, "sliding alike");
        assert_eq!(
            p.force.moment_per_radius.z, g.force.moment_per_radius.z,
            "contact moment"
        );
    }
}
