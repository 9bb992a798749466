//! The bond law in SIMD lanes gives the scalar law's results bit for bit, in 2D and 3D, and
//! leaves to the scalar law exactly the bonds that break, are broken or have coincident centres;
//! the moment step in lanes is the scalar one's bit for bit; the bond pass keeps every dashpot
//! the damping and the bond laws ask for.

mod common;

use common::*;
use glam::DVec3;
use rayon::prelude::*;
use rockcut_systems::bond_forces::bond_forces;
use rockcut_systems::bond_lanes::bond_law_four;
use rockcut_systems::bond_moments::{BondMomentPhysics, BondMoments};
use rockcut_systems::bonds::{bond_law, Bond, BondLaw, Bonds};
use rockcut_systems::dim::{Dim, Planar, Spatial};
use rockcut_systems::interaction::{effective_mass, ContactRecord};
use rockcut_systems::params::{Damping, Dashpot, Dimension, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::rng::SplitMix64;
use rockcut_systems::{AssemblySetup, Simulation};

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
            let out = bond_law_four::<D>(&p, four, &laws, DT, None);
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

/// The bond pass (`bond_forces`) on the random bonds under `damping`, with a bond damping
/// ratio `ratio` on the first law: each bond that holds carries the scalar law's force with the
/// dashpots `Dashpot::of` gives it, bit for bit, whether the pass took the lanes or not.
/// Returns how many bonds held with a dashpot force.
fn bond_pass_matches_the_scalar_law<D: Dim>(dim: Dimension, damping: Damping, ratio: f64) -> usize {
    let (p, bonds, mut laws) = random_bonds(dim, 9);
    laws[0].damping_ratio = ratio;
    let before = bonds.clone();
    let materials = Materials::new(vec![material(1e8, 3e7, 0.5)]);
    let mut sim = Simulation::new(AssemblySetup {
        dimension: dim,
        materials,
        particles: p.clone(),
        bonds: Bonds::new(p.len(), laws.clone(), bonds),
        walls: Vec::new(),
        tools: Vec::new(),
        damping,
        gravity: DVec3::ZERO,
        skin: 1e-4,
        dt: DT,
    });
    run_once(&mut sim, bond_forces::<D>);
    let after = sim.bonds();
    let mut damped = 0;
    for (k, bond) in before.iter().enumerate() {
        let (i, j) = (bond.i as usize, bond.j as usize);
        let kin = D::kinematics(&p, i, j);
        let law = &laws[bond.law as usize];
        let dashpot = Dashpot::of(&damping, law.damping_ratio, law.kn, law.kt, || {
            effective_mass(&p, i, j)
        });
        let scalar = bond_law::<D>(&kin, bond, law, dashpot, DT);
        if !(bond.intact && kin.distance > 0.0 && scalar.intact) {
            continue;
        }
        let bits = |v: DVec3| v.to_array().map(f64::to_bits);
        assert_eq!(
            bits(after.forces[k].on_i),
            bits(scalar.force.on_i),
            "bond {k}"
        );
        assert_eq!(bits(after.list[k].shear), bits(scalar.shear), "bond {k}");
        damped += usize::from(scalar.dashpot_force != DVec3::ZERO);
    }
    damped
}

#[test]
fn the_bond_pass_keeps_the_dashpots_that_the_damping_and_the_laws_ask_for() {
    for dim in [Dimension::D2, Dimension::D3] {
        let pass = |damping, ratio| match dim {
            Dimension::D2 => bond_pass_matches_the_scalar_law::<Planar>(dim, damping, ratio),
            Dimension::D3 => bond_pass_matches_the_scalar_law::<Spatial>(dim, damping, ratio),
        };
        assert_eq!(pass(Damping::None, 0.0), 0, "{dim:?}: no dashpots");
        assert_eq!(pass(Damping::Local { coefficient: 0.7 }, 0.0), 0, "{dim:?}");
        let viscous = pass(Damping::Viscous { ratio: 0.1 }, 0.0);
        let own_ratio = pass(Damping::None, 0.2);
        assert!(viscous > 100, "{dim:?}: {viscous} bonds damped by Viscous");
        assert!(
            own_ratio > 50,
            "{dim:?}: {own_ratio} bonds damped by their law"
        );
    }
}

/// The moments of `bonds`, with random rotations (about z only for discs): some large enough to
/// break their bond by the combined criterion.
fn random_moments(dim: Dimension, p: &Particles, bonds: &Bonds, seed: u64) -> BondMoments {
    let physics = BondMomentPhysics {
        radius_ratio: vec![0.5],
        moment_contribution: vec![1.0],
    };
    let mut moments = physics.moments_of(dim, p, bonds);
    let mut rng = SplitMix64::new(seed + 2);
    for (bending, twist) in moments.bending.iter_mut().zip(&mut moments.twist) {
        let mut angle = || rng.uniform(-3e-3, 3e-3);
        *bending = match dim {
            Dimension::D2 => DVec3::new(0.0, 0.0, angle()),
            Dimension::D3 => DVec3::new(angle(), angle(), angle()),
        };
        if dim == Dimension::D3 {
            *twist = rng.uniform(-0.02, 0.02);
        }
    }
    moments
}

/// With moments, every lane that holds carries the scalar moment step's rotation and moment
/// bit for bit, and every lane left to the scalar law is one that its force law or its moments
/// break (or broken, or of coincident centres), with its moment state untouched. Returns how
/// many lanes held and how many the moments broke.
fn moment_lanes_match_the_scalar_step<D: Dim>(dim: Dimension) -> (usize, usize) {
    let materials = Materials::new(vec![material(1e8, 3e7, 0.5)]);
    let (mut held, mut broken_by_moment) = (0, 0);
    for seed in 0..5 {
        let (p, list, laws) = random_bonds(dim, seed);
        let bonds = Bonds::new(p.len(), laws.clone(), list.clone());
        let before = random_moments(dim, &p, &bonds, seed);
        let (mut lanes, mut scalar) = (before.clone(), before.clone());
        let mut holds = vec![false; list.len()];
        {
            let mut lane_chunks: Vec<_> = lanes.per_chunk(4).collect();
            let mut scalar_chunks: Vec<_> = scalar.per_chunk(4).collect();
            for (c, four) in list.chunks_exact(4).enumerate() {
                let four: &[Bond; 4] = four.try_into().unwrap();
                let out = bond_law_four::<D>(&p, four, &laws, DT, Some(&mut lane_chunks[c]));
                for (k, bond) in four.iter().enumerate() {
                    let (law, mut bond) = (&laws[bond.law as usize], *bond);
                    let kin = D::kinematics(&p, bond.i as usize, bond.j as usize);
                    let scalar_law = bond_law::<D>(&kin, &bond, law, Dashpot::default(), DT);
                    let law_holds = bond.intact && kin.distance > 0.0 && scalar_law.intact;
                    let mut moment_holds = true;
                    if law_holds {
                        bond.shear = scalar_law.shear;
                        let mut record = ContactRecord::default();
                        let moment = scalar_chunks[c].bond(k);
                        moment_holds = !moment.after_force_law::<D>(
                            &p,
                            (&mut bond, law),
                            &mut record,
                            &materials,
                            DT,
                        );
                        broken_by_moment += usize::from(!moment_holds);
                    }
                    holds[4 * c + k] = law_holds && moment_holds;
                    assert_eq!(out.holds[k], holds[4 * c + k], "lane {k} of {four:?}");
                }
            }
        }
        let bits = |v: DVec3| v.to_array().map(f64::to_bits);
        for (b, &holds) in holds.iter().enumerate() {
            let expected = if holds { &scalar } else { &before };
            assert_eq!(
                bits(lanes.bending[b]),
                bits(expected.bending[b]),
                "bond {b}"
            );
            assert_eq!(
                lanes.twist[b].to_bits(),
                expected.twist[b].to_bits(),
                "bond {b}"
            );
            let on_i = (lanes.moment_on_i[b], expected.moment_on_i[b]);
            assert_eq!(bits(on_i.0), bits(on_i.1), "bond {b}");
            held += usize::from(holds);
        }
    }
    (held, broken_by_moment)
}

#[test]
fn spatial_moment_lanes_are_the_scalar_moment_step_bit_for_bit() {
    let (held, broken) = moment_lanes_match_the_scalar_step::<Spatial>(Dimension::D3);
    assert!(
        held > 500 && broken > 100,
        "{held} held, {broken} broken by moments"
    );
}

#[test]
fn planar_moment_lanes_are_the_scalar_moment_step_bit_for_bit() {
    let (held, broken) = moment_lanes_match_the_scalar_step::<Planar>(Dimension::D2);
    assert!(
        held > 500 && broken > 100,
        "{held} held, {broken} broken by moments"
    );
}
