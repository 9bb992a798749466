//! The bond law in SIMD lanes gives the scalar law's results bit for bit, in 2D and 3D, and
//! leaves to the scalar law exactly the bonds that break, are broken or have coincident centres.

mod common;

use common::*;
use glam::DVec3;
use rockcut_systems::bond_lanes::bond_law_four;
use rockcut_systems::bonds::{bond_law, Bond, BondLaw};
use rockcut_systems::dim::{Dim, Planar, Spatial};
use rockcut_systems::params::{Dashpot, Dimension};
use rockcut_systems::particles::Particles;
use rockcut_systems::rng::SplitMix64;

const DT: f64 = 1e-7;

/// Forty particles with random state (in the plane for `dim` = D2) and 400 bonds between them:
/// random rest lengths around the centre distance (some stretched past their strength), random
/// shear, one in eight already broken, two laws, and one pair of coincident centres.
fn random_bonds(dim: Dimension, seed: u64) -> (Particles, Vec<Bond>, Vec<BondLaw>) {
    let mut rng = SplitMix64::new(seed);
    let planar = dim == Dimension::D2;
    let mut vector = |s: f64| {
        let v = DVec3::new(rng.uniform(-s, s), rng.uniform(-s, s), rng.uniform(-s, s));
        if planar {
            v.with_z(0.0)
        } else {
            v
        }
    };
    let mut centres: Vec<DVec3> = (0..40).map(|_| vector(5e-3)).collect();
    centres[39] = centres[38];
    let radii: Vec<f64> = (0..40).map(|k| 1e-3 + 1e-5 * k as f64).collect();
    let mat = material(1e8, 3e7, 0.5);
    let mut p = Particles::new(dim, centres, radii, vec![0; 40], &[mat]);
    for k in 0..40 {
        p.velocity[k] = vector(1.0);
        let spin = vector(300.0);
        p.angular_velocity[k] = if planar {
            DVec3::new(0.0, 0.0, spin.x)
        } else {
            spin
        };
    }
    let laws = vec![
        BondLaw {
            kn: 1e8,
            kt: 3e7,
            rn: 150.0,
            rt: 300.0,
            damping_ratio: 0.0,
        },
        BondLaw {
            kn: 5e7,
            kt: 2e7,
            rn: 1e30,
            rt: 1e30,
            damping_ratio: 0.0,
        },
    ];
    let mut rng = SplitMix64::new(seed + 1);
    let bonds = (0..400)
        .map(|k| {
            let (i, j) = if k == 0 {
                (38, 39)
            } else {
                let i = (rng.uniform(0.0, 39.0) as u32).min(38);
                let j = i + 1 + (rng.uniform(0.0, (39 - i) as f64) as u32).min(38 - i);
                (i, j)
            };
            let distance = p.position[i as usize].distance(p.position[j as usize]);
            let shear = DVec3::new(
                rng.uniform(-3e-6, 3e-6),
                rng.uniform(-3e-6, 3e-6),
                if planar {
                    0.0
                } else {
                    rng.uniform(-3e-6, 3e-6)
                },
            );
            Bond {
                i,
                j,
                rest_length: distance - rng.uniform(-3e-6, 3e-6),
                law: (k % 2) as u16,
                shear,
                intact: k % 8 != 7,
            }
        })
        .collect();
    (p, bonds, laws)
}

/// Every lane that holds carries the scalar law's shear and force bit for bit; every lane left
/// to the scalar law is one the scalar law breaks, or a broken bond, or coincident centres.
/// Returns how many lanes held and how many were left to the scalar law.
fn lanes_match_the_scalar_law<D: Dim>(dim: Dimension) -> (usize, usize) {
    let (mut held, mut left) = (0, 0);
    for seed in 0..5 {
        let (p, bonds, laws) = random_bonds(dim, seed);
        for four in bonds.chunks_exact(4) {
            let four: &[Bond; 4] = four.try_into().unwrap();
            let out = bond_law_four::<D>(&p, four, &laws, DT);
            for (k, bond) in four.iter().enumerate() {
                let kin = D::kinematics(&p, bond.i as usize, bond.j as usize);
                let scalar =
                    bond_law::<D>(&kin, bond, &laws[bond.law as usize], Dashpot::default(), DT);
                let holds = bond.intact && kin.distance > 0.0 && scalar.intact;
                assert_eq!(out.holds[k], holds, "lane {k} of {four:?}");
                if !holds {
                    left += 1;
                    continue;
                }
                held += 1;
                let bits = |v: DVec3| v.to_array().map(f64::to_bits);
                assert_eq!(bits(out.shear[k]), bits(scalar.shear), "shear");
                assert_eq!(bits(out.force[k].on_i), bits(scalar.force.on_i), "force");
                assert_eq!(
                    bits(out.force[k].moment_per_radius),
                    bits(scalar.force.moment_per_radius),
                    "moment per radius"
                );
            }
        }
    }
    (held, left)
}

#[test]
fn spatial_lanes_are_the_scalar_bond_law_bit_for_bit() {
    let (held, left) = lanes_match_the_scalar_law::<Spatial>(Dimension::D3);
    assert!(held > 1000 && left > 300, "{held} held, {left} left");
}

#[test]
fn planar_lanes_are_the_scalar_bond_law_bit_for_bit() {
    let (held, left) = lanes_match_the_scalar_law::<Planar>(Dimension::D2);
    assert!(held > 1000 && left > 300, "{held} held, {left} left");
}
