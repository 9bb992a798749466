//! The per-dimension facts of `Dimension` against each other and their closed forms.

use glam::DVec3;
use rockcut_systems::params::Dimension;

const BOTH: [Dimension; 2] = [Dimension::D2, Dimension::D3];

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * b.abs()
}

#[test]
fn the_equivalent_diameter_is_that_of_the_particle_of_the_volume() {
    for dim in BOTH {
        for r in [1e-3, 0.37, 2.5] {
            let d = dim.equivalent_diameter(dim.particle_volume(r));
            assert!(close(d, 2.0 * r), "{dim:?}: {d} for r = {r}");
        }
    }
}

#[test]
fn scaling_the_radii_by_size_scaling_keeps_the_groups() {
    let (young, strength, kn, rn, r) = (2.0e10, 1.2e8, 1.6e10, 2.9e4, 1.25e-3);
    for dim in BOTH {
        for s in [0.5, 3.0] {
            let (stiffness, strength_factor) = dim.size_scaling(s);
            let e = dim.modulus_group(young, kn * stiffness, r * s);
            assert!(
                close(e, dim.modulus_group(young, kn, r)),
                "{dim:?} E at s = {s}"
            );
            let sigma = dim.strength_group(strength, rn * strength_factor, r * s);
            assert!(
                close(sigma, dim.strength_group(strength, rn, r)),
                "{dim:?} σ at s = {s}"
            );
        }
    }
    // And the groups do change with the radius where the stiffness is not scaled (3D).
    assert!(!close(
        Dimension::D3.modulus_group(young, kn, 2.0 * r),
        Dimension::D3.modulus_group(young, kn, r)
    ));
}

#[test]
fn the_densest_packings_are_hexagonal_and_face_centred_cubic() {
    let pi = std::f64::consts::PI;
    let hexagonal = pi / (2.0 * 3f64.sqrt());
    let fcc = pi / (3.0 * 2f64.sqrt());
    assert!((Dimension::D2.densest_packing_fraction() - hexagonal).abs() < 1e-4);
    assert!((Dimension::D3.densest_packing_fraction() - fcc).abs() < 1e-4);
}

#[test]
fn a_2d_scene_drops_z() {
    let v = DVec3::new(1.0, 2.0, 3.0);
    assert_eq!(Dimension::D2.in_plane(v), DVec3::new(1.0, 2.0, 0.0));
    assert_eq!(Dimension::D3.in_plane(v), v);
    let extent = DVec3::new(0.3, 0.2, 0.0);
    assert_eq!(Dimension::D2.narrowest_side(extent), 0.2);
    assert_eq!(Dimension::D3.narrowest_side(extent), 0.0);
}
