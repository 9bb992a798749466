//! Packings: density targets, determinism, regular lattices, region containment.

use glam::DVec3;
use rockcut_systems::packing::{pack, PackingKind, Region};
use rockcut_systems::params::Dimension;

fn random(r_min: f64, r_max: f64, seed: u64) -> PackingKind {
    PackingKind::Random {
        r_min,
        r_max,
        seed,
        solid_fraction: None,
    }
}

#[test]
fn random_packings_meet_the_porosity_targets_without_significant_overlap() {
    // r_max/r_min = 1.5: porosity ≤ 0.18 in 2D and ≤ 0.40 in 3D.
    let cases = [
        (Dimension::D2, DVec3::new(0.06, 0.06, 0.0), 0.18, 3.5),
        (Dimension::D3, DVec3::new(0.025, 0.025, 0.025), 0.40, 5.5),
    ];
    for (dim, max, porosity, coordination) in cases {
        let region = Region::Box {
            min: DVec3::ZERO,
            max,
        };
        let p = pack(dim, &region, &random(1e-3, 1.5e-3, 1), 0.05);
        let s = p.stats;
        assert!(
            s.bulk_porosity <= porosity,
            "{dim:?} bulk porosity {}",
            s.bulk_porosity
        );
        // The walls loosen the outer layer: the whole region is a little more porous.
        assert!(
            s.porosity >= s.bulk_porosity,
            "{dim:?} porosity {} < bulk {}",
            s.porosity,
            s.bulk_porosity
        );
        assert!(
            s.max_overlap_ratio <= 0.011,
            "{dim:?} largest overlap {}·r_min",
            s.max_overlap_ratio
        );
        assert!(
            s.mean_coordination >= coordination,
            "{dim:?} coordination {}",
            s.mean_coordination
        );
        for (x, r) in p.positions.iter().zip(&p.radii) {
            assert!(region.contains(*x, *r, dim), "particle at {x} sticks out");
            assert!((1e-3..=1.5e-3).contains(r));
        }
    }
}

#[test]
fn same_seed_same_packing_and_another_seed_another() {
    let region = Region::Box {
        min: DVec3::ZERO,
        max: DVec3::new(0.02, 0.03, 0.0),
    };
    let a = pack(Dimension::D2, &region, &random(5e-4, 7.5e-4, 42), 0.05);
    let b = pack(Dimension::D2, &region, &random(5e-4, 7.5e-4, 42), 0.05);
    let c = pack(Dimension::D2, &region, &random(5e-4, 7.5e-4, 43), 0.05);
    assert_eq!(a.positions, b.positions);
    assert_eq!(a.radii, b.radii);
    assert_ne!(a.positions, c.positions);
}

#[test]
fn regular_lattices_have_their_analytic_coordination_and_density() {
    let r = 1e-3;
    // Hexagonal: 6 neighbours inside, solid fraction π/(2√3) ≈ 0.907 away from the edges.
    let hex = pack(
        Dimension::D2,
        &Region::Box {
            min: DVec3::ZERO,
            max: DVec3::new(0.1, 0.1, 0.0),
        },
        &PackingKind::Regular { radius: r },
        0.01,
    );
    assert!(hex.stats.mean_coordination > 5.7 && hex.stats.mean_coordination <= 6.0);
    assert!(
        hex.stats.porosity < 0.12,
        "hexagonal porosity {}",
        hex.stats.porosity
    );
    // Face-centred cubic: 12 neighbours inside, solid fraction π/(3√2) ≈ 0.740.
    let fcc = pack(
        Dimension::D3,
        &Region::Box {
            min: DVec3::ZERO,
            max: DVec3::splat(0.03),
        },
        &PackingKind::Regular { radius: r },
        0.01,
    );
    assert!(
        fcc.stats.mean_coordination > 10.0 && fcc.stats.mean_coordination <= 12.0,
        "{}",
        fcc.stats.mean_coordination
    );
    assert!(fcc.stats.max_overlap_ratio < 1e-9);
}

#[test]
fn cylinders_and_discs_hold_their_particles() {
    let cases = [
        (
            Dimension::D3,
            Region::Cylinder {
                center: DVec3::splat(0.01),
                axis: rockcut_systems::packing::Axis::Y,
                radius: 0.008,
                length: 0.02,
            },
        ),
        (
            Dimension::D2,
            Region::Disc {
                center: DVec3::new(0.02, 0.02, 0.0),
                radius: 0.02,
            },
        ),
    ];
    for (dim, region) in cases {
        let p = pack(dim, &region, &random(5e-4, 7.5e-4, 3), 0.05);
        assert!(p.positions.len() > 300);
        for (x, r) in p.positions.iter().zip(&p.radii) {
            assert!(region.contains(*x, *r, dim));
        }
        assert!(p.stats.porosity < if dim == Dimension::D2 { 0.2 } else { 0.42 });
    }
}
