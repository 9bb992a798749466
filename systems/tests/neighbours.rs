//! The cell-grid Verlet list against brute force, and its rebuild criterion.

mod common;

use common::*;
use glam::DVec3;
use rockcut_systems::neighbours::{candidate_pairs, CellGrid};
use rockcut_systems::packing::{pack, PackingKind, Region};
use rockcut_systems::params::Dimension;
use rockcut_systems::rng::SplitMix64;

fn brute_force(x: &[DVec3], r: &[f64], margin: f64) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    for i in 0..x.len() {
        for j in i + 1..x.len() {
            if x[i].distance(x[j]) < r[i] + r[j] + margin {
                out.push([i as u32, j as u32]);
            }
        }
    }
    out
}

fn random_cloud(dim: Dimension, n: usize, seed: u64) -> (Vec<DVec3>, Vec<f64>) {
    let mut rng = SplitMix64::new(seed);
    let side = 0.02;
    let x = (0..n)
        .map(|_| {
            let z = if dim == Dimension::D3 {
                rng.uniform(0.0, side)
            } else {
                0.0
            };
            DVec3::new(rng.uniform(0.0, side), rng.uniform(0.0, side), z)
        })
        .collect();
    let r = (0..n).map(|_| rng.uniform(2e-4, 9e-4)).collect();
    (x, r)
}

#[test]
fn cell_grid_finds_exactly_the_brute_force_pairs() {
    for dim in [Dimension::D2, Dimension::D3] {
        for seed in 0..4 {
            let (x, r) = random_cloud(dim, 1500, seed);
            let margin = 1e-4;
            let grid = candidate_pairs(&x, &r, margin, dim, |_, _| false);
            assert_eq!(grid, brute_force(&x, &r, margin), "{dim:?} seed {seed}");
        }
    }
}

#[test]
fn pairs_are_found_even_when_one_particle_is_far_away() {
    // A far outlier makes the grid coarsen; the result must not change.
    let (mut x, r) = random_cloud(Dimension::D3, 800, 9);
    x[0] = DVec3::splat(1e3);
    let grid = candidate_pairs(&x, &r, 0.0, Dimension::D3, |_, _| false);
    assert_eq!(grid, brute_force(&x, &r, 0.0));
}

#[test]
fn a_few_far_fragments_leave_the_cells_at_their_size_and_are_still_searched() {
    for dim in [Dimension::D2, Dimension::D3] {
        let (mut x, r) = random_cloud(dim, 1500, 3);
        // Five fragments thrown a kilometre off, two of them touching, one on the far side.
        let z = if dim == Dimension::D3 { 1.0 } else { 0.0 };
        let far = DVec3::new(1e3, 1e3, 1e3 * z);
        x[0] = far;
        x[1] = far + DVec3::new(1e-4, 0.0, 0.0);
        x[2] = far + DVec3::new(0.0, 5e-4, 0.0);
        x[3] = -far;
        x[4] = DVec3::new(-1e3, 0.01, 0.01 * z);
        let min_cell = 2.0 * 9e-4;
        assert_eq!(
            CellGrid::build(&x, min_cell, dim).cell(),
            min_cell,
            "{dim:?}"
        );
        let grid = candidate_pairs(&x, &r, 1e-4, dim, |_, _| false);
        assert_eq!(grid, brute_force(&x, &r, 1e-4), "{dim:?}");
        assert!(grid.contains(&[0, 1]) && grid.contains(&[0, 2]), "{dim:?}");
    }
}

/// Between rebuilds, every touching pair is in the list: particles random-walk by less than
/// skin/2 in total, and the list built at the start still holds every overlapping pair.
#[test]
fn verlet_list_never_misses_a_contact_between_rebuilds() {
    for dim in [Dimension::D2, Dimension::D3] {
        let region = Region::Box {
            min: DVec3::ZERO,
            max: DVec3::new(0.02, 0.02, if dim == Dimension::D3 { 0.02 } else { 0.0 }),
        };
        let packing = pack(
            dim,
            &region,
            &PackingKind::Random {
                r_min: 5e-4,
                r_max: 7.5e-4,
                seed: 5,
                solid_fraction: None,
            },
            0.05,
        );
        let mut sim = assembly(
            dim,
            material(1e8, 1e7, 0.5),
            &packing.positions,
            &packing.radii,
            &[],
            vec![],
            1e-7,
        );
        let skin = sim.neighbours().skin;
        let mut rng = SplitMix64::new(11);
        let rebuilds = sim.neighbours().rebuilds;
        for _ in 0..10 {
            {
                let mut p = sim.particles_mut();
                for x in p.position.iter_mut() {
                    let d = DVec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), 0.0);
                    // 10 steps of at most 0.049·skin each: < skin/2 in total.
                    *x += d.normalize_or_zero() * 0.049 * skin;
                }
            }
            assert!(!sim.neighbours().needs_rebuild(&sim.particles().position));
            let p = sim.particles();
            let listed: std::collections::HashSet<_> =
                sim.contacts().list.iter().map(|c| [c.i, c.j]).collect();
            for pair in brute_force(&p.position, &p.radius, 0.0) {
                assert!(
                    listed.contains(&pair),
                    "{dim:?}: touching pair {pair:?} not in the Verlet list"
                );
            }
        }
        assert_eq!(sim.neighbours().rebuilds, rebuilds);
        // One more push past skin/2 must ask for a rebuild.
        sim.particles_mut().position[0].x += skin; // at least 0.51·skin from where it was
        assert!(sim.neighbours().needs_rebuild(&sim.particles().position));
    }
}
