//! Small hand-made assemblies for the physics tests.
#![allow(dead_code)]

use bevy_ecs::prelude::*;
use glam::DVec3;

use rockcut_systems::bonds::{Bond, BondLaw, Bonds};
use rockcut_systems::params::{Damping, Dimension, Material, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::walls::Wall;
use rockcut_systems::{AssemblySetup, Simulation};

pub const DENSITY: f64 = 2650.0;

pub fn material(kn: f64, kt: f64, friction: f64) -> Material {
    Material {
        density: DENSITY,
        kn,
        kt,
        rn: 1e30,
        rt: 1e30,
        friction,
        contact_damping_ratio: 0.0,
        bond_damping_ratio: 0.0,
    }
}

/// Particles at the given centres and radii, all of `mat`, optionally bonded pairwise as
/// listed (unstressed at their current distance), with no walls and no damping.
pub fn assembly(
    dim: Dimension,
    mat: Material,
    centres: &[DVec3],
    radii: &[f64],
    bonded: &[(u32, u32, BondLaw)],
    walls: Vec<Wall>,
    dt: f64,
) -> Simulation {
    let materials = Materials::new(vec![mat]);
    let particles = Particles::new(
        dim,
        centres.to_vec(),
        radii.to_vec(),
        vec![0; centres.len()],
        &materials.list,
    );
    let laws: Vec<BondLaw> = bonded.iter().map(|b| b.2).collect();
    let list = bonded
        .iter()
        .enumerate()
        .map(|(k, &(i, j, _))| Bond {
            i,
            j,
            rest_length: centres[i as usize].distance(centres[j as usize]),
            law: k as u16,
            shear: DVec3::ZERO,
            intact: true,
        })
        .collect();
    let bonds = Bonds::new(centres.len(), laws, list);
    Simulation::new(AssemblySetup {
        dimension: dim,
        materials,
        particles,
        bonds,
        walls,
        tools: Vec::new(),
        damping: Damping::None,
        gravity: DVec3::ZERO,
        skin: 0.2 * radii.iter().cloned().fold(f64::INFINITY, f64::min),
        dt,
    })
}

/// The closed, outward-wound triangle mesh of the box from `lo` to `hi`.
pub fn box_mesh(lo: DVec3, hi: DVec3) -> rockcut_systems::tool_geometry::ToolSurface {
    let v: Vec<DVec3> = (0..8)
        .map(|k| {
            DVec3::new(
                if k & 1 == 1 { hi.x } else { lo.x },
                if k & 2 == 2 { hi.y } else { lo.y },
                if k & 4 == 4 { hi.z } else { lo.z },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let tris = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    rockcut_systems::tool_geometry::ToolSurface::mesh(v, tris).expect("a box is closed and outward")
}

/// Runs the bond and contact laws of the simulation's dimension once and sets the particles'
/// forces and torques to their sum.
pub fn run_pair_forces(sim: &mut Simulation) {
    use rockcut_systems::bond_forces::bond_forces;
    use rockcut_systems::contacts::contact_forces;
    use rockcut_systems::dim::{Planar, Spatial};
    match *sim.world.resource::<Dimension>() {
        Dimension::D2 => {
            run_once(sim, bond_forces::<Planar>);
            run_once(sim, contact_forces::<Planar>);
        }
        Dimension::D3 => {
            run_once(sim, bond_forces::<Spatial>);
            run_once(sim, contact_forces::<Spatial>);
        }
    }
    run_once(sim, rockcut_systems::interaction::apply_pair_forces);
}

/// Runs the leapfrog update of the simulation's dimension once.
pub fn run_integration(sim: &mut Simulation) {
    use rockcut_systems::dim::{Planar, Spatial};
    use rockcut_systems::integration::integrate;
    match *sim.world.resource::<Dimension>() {
        Dimension::D2 => run_once(sim, integrate::<Planar>),
        Dimension::D3 => run_once(sim, integrate::<Spatial>),
    }
}

/// Runs one system once on the simulation's world.
pub fn run_once<M>(sim: &mut Simulation, system: impl IntoSystem<(), (), M>) {
    use bevy_ecs::system::RunSystemOnce;
    sim.world.run_system_once(system).expect("system runs");
}

pub fn assert_close(actual: f64, expected: f64, rel: f64, what: &str) {
    let err = (actual - expected).abs();
    assert!(
        err <= rel * expected.abs().max(1e-300),
        "{what}: got {actual:e}, expected {expected:e} (relative error {:e} > {rel:e})",
        err / expected.abs().max(1e-300)
    );
}

pub fn assert_vec_close(actual: DVec3, expected: DVec3, rel: f64, what: &str) {
    let err = (actual - expected).length();
    assert!(
        err <= rel * expected.length().max(1e-300),
        "{what}: got {actual}, expected {expected}"
    );
}

/// A 10 mm cube with a corner at the origin, outward, in 12 triangles.
pub fn cube() -> ToolSurface {
    let vertices = (0..8)
        .map(|i| 0.01 * DVec3::new((i & 1) as f64, ((i >> 1) & 1) as f64, ((i >> 2) & 1) as f64))
        .collect();
    let triangles = vec![
        [0, 4, 6],
        [0, 6, 2],
        [1, 3, 7],
        [1, 7, 5],
        [0, 1, 5],
        [0, 5, 4],
        [2, 6, 7],
        [2, 7, 3],
        [0, 2, 3],
        [0, 3, 1],
        [4, 5, 7],
        [4, 7, 6],
    ];
    ToolSurface::mesh(vertices, triangles).expect("a closed outward cube")
}
