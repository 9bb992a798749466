//! The planar pair kinematics (discs) agree with the general ones on in-plane states.

mod common;

use common::*;
use glam::DVec3;
use rockcut_systems::interaction::PairKinematics;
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
