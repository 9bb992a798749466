//! Steps the benchmark block, for profiling the step with `perf` without the application:
//!
//! ```text
//! cargo build --release -p rockcut-systems --example step_block
//! perf record -g target/release/examples/step_block 2 100000 1.0 300
//! ```
//!
//! Arguments: dimension (2 or 3), particles, bond gap, steps, and `parts` for the time of each
//! part of the step. Prints the step rate. With `SORT=1` in the environment the particles are
//! renumbered by cell before bonding (the memory-locality experiment); with `FLUNG=N`, N of
//! them are thrown up to a metre off after bonding (fragments in flight, for the neighbour
//! grid; their bonds break in the first step). The packing
//! (most of the time of a short run) is kept in the system's temporary folder for the next run.

use std::time::Instant;

use bevy_ecs::prelude::*;
use bevy_ecs::system::RunSystemOnce;
use glam::DVec3;
use rockcut_systems::benchmark::material;
use rockcut_systems::benchmark::{block_particles, bonded_block};
use rockcut_systems::bond_forces::bond_forces;
use rockcut_systems::bonds::Bonds;
use rockcut_systems::contacts::contact_forces;
use rockcut_systems::contacts::Contacts;
use rockcut_systems::dim::{Dim, Planar, Spatial};
use rockcut_systems::integration::integrate;
use rockcut_systems::interaction::apply_pair_forces;
use rockcut_systems::neighbours::{update_neighbours, NeighbourList};
use rockcut_systems::params::Dimension;
use rockcut_systems::particles::Particles;
use rockcut_systems::Simulation;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |k: usize, default: &str| args.get(k).cloned().unwrap_or(default.into());
    let dim = match arg(0, "2").as_str() {
        "3" => Dimension::D3,
        _ => Dimension::D2,
    };
    let n: usize = arg(1, "100000").parse().expect("particles: a whole number");
    let gap: f64 = arg(2, "0.05").parse().expect("bond gap: a number");
    let steps: usize = arg(3, "300").parse().expect("steps: a whole number");
    let setup = bonded_block(dim, cached_block(dim, n), gap);
    let count = setup.particles.len();
    let bonds = setup.bonds.list.len();
    let mut sim = Simulation::new(setup);
    fling(&mut sim);
    let started = Instant::now();
    for _ in 0..steps {
        sim.step();
    }
    let rate = steps as f64 / started.elapsed().as_secs_f64();
    println!(
        "{count} particles, {bonds} bonds ({:.2} per particle): {:.3e} particle-steps/s",
        2.0 * bonds as f64 / count as f64,
        rate * count as f64
    );
    if arg(4, "") != "parts" {
        return;
    }
    match dim {
        Dimension::D2 => print_parts::<Planar>(&mut sim, steps),
        Dimension::D3 => print_parts::<Spatial>(&mut sim, steps),
    }
}

/// The time per step of each part of the mechanical step, run on its own.
fn print_parts<D: Dim>(sim: &mut Simulation, steps: usize) {
    let mut time = |name: &str, part: &mut dyn FnMut(&mut World)| {
        let started = Instant::now();
        for _ in 0..steps {
            part(&mut sim.world);
        }
        let ms = 1e3 * started.elapsed().as_secs_f64() / steps as f64;
        println!("  {name:<28} {ms:8.3} ms/step");
    };
    time("neighbours (check, rebuild)", &mut |w| {
        w.run_system_once(update_neighbours).unwrap()
    });
    time("neighbour rebuild (forced)", &mut |w| {
        w.run_system_once(rebuild_neighbours).unwrap()
    });
    time("bond law", &mut |w| {
        w.run_system_once(bond_forces::<D>).unwrap()
    });
    time("contact law", &mut |w| {
        w.run_system_once(contact_forces::<D>).unwrap()
    });
    time("pair forces onto particles", &mut |w| {
        w.run_system_once(apply_pair_forces).unwrap()
    });
    time("integration", &mut |w| {
        w.run_system_once(integrate::<D>).unwrap()
    });
}

/// Throws `FLUNG` particles (every 97th) to a metre off along a spiral, when asked.
fn fling(sim: &mut Simulation) {
    let flung: usize = std::env::var("FLUNG").map_or(0, |v| v.parse().expect("FLUNG: a count"));
    let depth = match *sim.world.resource::<Dimension>() {
        Dimension::D2 => 0.0,
        Dimension::D3 => 0.5,
    };
    let mut p = sim.particles_mut();
    let n = p.len();
    for k in 0..flung.min(n / 97) {
        let angle = k as f64;
        let reach = 0.2 + 0.8 * k as f64 / flung as f64;
        let off = DVec3::new(angle.cos(), angle.sin(), depth * angle.cos()) * reach;
        p.position[97 * k] += off;
    }
}

/// Rebuilds the Verlet list whether or not the skin criterion asks for it.
fn rebuild_neighbours(
    dim: Res<Dimension>,
    mut assembly: Query<(&Particles, &Bonds, &mut Contacts, &mut NeighbourList)>,
) {
    for (particles, bonds, mut contacts, mut list) in &mut assembly {
        list.rebuild(*dim, particles, Some(bonds), &mut contacts);
    }
}

/// The block's packing from the temporary folder, packed and stored there the first time.
fn cached_block(dim: Dimension, n: usize) -> Particles {
    let path = std::env::temp_dir().join(format!("step_block_{}d_{n}.txt", dim.spatial_dims()));
    let (positions, radii): (Vec<DVec3>, Vec<f64>) = match std::fs::read_to_string(&path) {
        Ok(text) => text
            .lines()
            .map(|line| {
                let v: Vec<f64> = line
                    .split(' ')
                    .map(|x| x.parse().expect("cached"))
                    .collect();
                (DVec3::new(v[0], v[1], v[2]), v[3])
            })
            .unzip(),
        Err(_) => {
            let started = Instant::now();
            let p = block_particles(dim, n, 1);
            println!(
                "packed {} particles in {:.1} s",
                p.len(),
                started.elapsed().as_secs_f64()
            );
            let text: String = p
                .position
                .iter()
                .zip(&p.radius)
                .map(|(x, r)| format!("{:e} {:e} {:e} {r:e}\n", x.x, x.y, x.z))
                .collect();
            std::fs::write(&path, text).expect("the temporary folder is writable");
            (p.position, p.radius)
        }
    };
    let count = positions.len();
    let (positions, radii) = if std::env::var_os("SORT").is_some() {
        in_cell_order(positions, radii)
    } else {
        (positions, radii)
    };
    Particles::new(dim, positions, radii, vec![0; count], &[material(dim)])
}

/// The particles renumbered by 3 mm cell, row after row: the memory-locality experiment of
/// docs/performance.md (`SORT=1`).
fn in_cell_order(positions: Vec<DVec3>, radii: Vec<f64>) -> (Vec<DVec3>, Vec<f64>) {
    const CELL: f64 = 3e-3;
    const ROW: i64 = 100_000;
    let key = |x: DVec3| {
        let c = (x / CELL).floor();
        (c.z as i64 * ROW + c.y as i64) * ROW + c.x as i64
    };
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by_key(|&i| key(positions[i]));
    (
        order.iter().map(|&i| positions[i]).collect(),
        order.iter().map(|&i| radii[i]).collect(),
    )
}
