//! Supports: held particles do not move by one bit, a support's reaction balances the load on
//! the rock at rest, a moving support drives its particles and does work, and a checkpoint
//! keeps it.

mod common;

use common::{box_mesh, material};
use glam::{DQuat, DVec3};
use rockcut_systems::bonds::{Bond, BondLaw, Bonds};
use rockcut_systems::params::{ContactLaw, Damping, Dimension, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::supports::{Support, SupportLoad, SupportOrder, SupportPhysics};
use rockcut_systems::tools::{Tool, ToolFacets, ToolMotion};
use rockcut_systems::{AssemblySetup, Simulation};

const R: f64 = 1e-3;
const KN: f64 = 1e8;

/// A 3 × 3 × 3 cube of bonded spheres on a 2R grid, its bottom layer (y = 0) held by
/// `base`, and a rigid plate at rest pressed 1 µm into its top layer.
fn held_cube(base_velocity: DVec3) -> Simulation {
    let centres: Vec<DVec3> = (0..27)
        .map(|k| DVec3::new((k % 3) as f64, ((k / 3) % 3) as f64, (k / 9) as f64) * 2.0 * R)
        .collect();
    let mat = material(KN, 0.5 * KN, 0.5);
    let materials = Materials::new(vec![mat]);
    let particles = Particles::new(
        Dimension::D3,
        centres.clone(),
        vec![R; 27],
        vec![0; 27],
        &materials.list,
    );
    let law = BondLaw {
        kn: KN,
        kt: 0.5 * KN,
        rn: 1e30,
        rt: 1e30,
        damping_ratio: 0.0,
    };
    let mut list = Vec::new();
    for i in 0..27u32 {
        for j in i + 1..27 {
            let d = centres[i as usize].distance(centres[j as usize]);
            if d < 2.1 * R {
                list.push(Bond {
                    i,
                    j,
                    rest_length: d,
                    law: 0,
                    shear: DVec3::ZERO,
                    intact: true,
                });
            }
        }
    }
    let bonds = Bonds::new(27, vec![law], list);
    let plate_law = ContactLaw {
        kn: KN,
        kt: 0.5 * KN,
        friction: 0.5,
        damping_ratio: 0.0,
    };
    // The plate's underside sits 1 µm below the top spheres' surface (y = 4R + R).
    let plate = box_mesh(
        DVec3::new(-2.0 * R, 0.0, -2.0 * R),
        DVec3::new(6.0 * R, 2.0 * R, 6.0 * R),
    );
    let tool = Tool::new(
        "plate",
        plate_law,
        ToolMotion::translation(DVec3::ZERO),
        DVec3::new(0.0, 5.0 * R - 1e-6, 0.0),
        DQuat::IDENTITY,
    );
    let setup = AssemblySetup {
        dimension: Dimension::D3,
        materials,
        particles,
        bonds,
        walls: Vec::new(),
        tools: vec![(tool, ToolFacets::new(plate, 2.0 * R))],
        damping: Damping::Local { coefficient: 0.7 },
        gravity: DVec3::ZERO,
        skin: 0.2 * R,
        dt: 0.0,
    };
    let dt = 0.3 * setup.critical_time_step();
    let setup = AssemblySetup { dt, ..setup };
    let base: Vec<u32> = (0..27u32).filter(|&k| (k / 3) % 3 == 0).collect();
    let mut sim = Simulation::new(setup);
    let support = Support::new("base", base, base_velocity, sim.particles());
    sim.add_physics(SupportPhysics(vec![support]));
    sim
}

fn base_load(sim: &Simulation) -> SupportLoad {
    let e = sim.world.resource::<SupportOrder>().0[0];
    *sim.world.get::<SupportLoad>(e).expect("support load")
}

/// The cube comes to rest under the plate: the base's reaction balances the plate's push on
/// the rock to 1e-9, at every step the reaction, the plate's push and the free particles'
/// unbalanced forces sum to zero, and the held particles keep their positions bit for bit.
#[test]
fn reaction_balances_the_tool_load_at_rest_and_held_particles_stay_put() {
    let mut sim = held_cube(DVec3::ZERO);
    let start: Vec<DVec3> = sim.particles().position.clone();
    let held: Vec<usize> = (0..27).filter(|&k| (k / 3) % 3 == 0).collect();
    for step in 0..20_000 {
        sim.step();
        let p = sim.particles();
        for &i in &held {
            assert_eq!(
                p.position[i], start[i],
                "held particle {i} moved at step {step}"
            );
            assert_eq!(p.velocity[i], DVec3::ZERO);
        }
        let (_, _, tool) = sim.tools()[0];
        let free: DVec3 = (0..27)
            .filter(|k| !held.contains(k))
            .map(|i| p.force[i])
            .sum();
        // The plate's load is the force on the plate: the rock feels −load.
        let residual = base_load(&sim).force - tool.force - free;
        assert!(
            residual.length() <= 1e-9 * tool.force.length().max(1e-30),
            "step {step}: momentum balance off by {residual}"
        );
    }
    let (_, _, tool) = sim.tools()[0];
    let reaction = base_load(&sim).force;
    assert!(tool.force.y > 0.0, "the rock pushes the plate up");
    let imbalance = (reaction - tool.force).length() / tool.force.length();
    assert!(
        imbalance < 1e-9,
        "at rest: reaction {reaction} against plate push {} (off by {imbalance:e})",
        tool.force
    );
    assert_eq!(base_load(&sim).work, 0.0, "a fixed support does no work");
}

/// A support moving at v carries its particles along x₀ + v·t exactly, and its work is the
/// reaction's power integrated over the run.
#[test]
fn moving_support_drives_its_particles_and_does_work() {
    let v = DVec3::new(0.0, 0.01, 0.0);
    let mut sim = held_cube(v);
    let start: Vec<DVec3> = sim.particles().position.clone();
    let mut work = 0.0;
    for _ in 0..2_000 {
        sim.step();
        work += base_load(&sim).force.dot(v) * sim.clock().dt;
    }
    let t = sim.clock().time;
    let p = sim.particles();
    for i in (0..27).filter(|&k| (k / 3) % 3 == 0) {
        assert_eq!(p.position[i], start[i] + v * t, "particle {i} on its path");
        assert_eq!(p.velocity[i], v);
    }
    let load = base_load(&sim);
    assert!(
        load.work > 0.0,
        "pushing the cube into the plate takes work"
    );
    common::assert_close(load.work, work, 1e-12, "support work");
}

/// A checkpoint restores the support and its load: the restored run steps as the original.
#[test]
fn checkpoint_keeps_the_support() {
    let mut a = held_cube(DVec3::new(0.0, 0.01, 0.0));
    for _ in 0..500 {
        a.step();
    }
    let bytes = a.checkpoint().expect("checkpoint");
    let mut b = held_cube(DVec3::new(0.0, 0.01, 0.0));
    b.restore(&bytes).expect("restore");
    assert!(
        b.unregistered_types().is_empty(),
        "{:?}",
        b.unregistered_types()
    );
    for _ in 0..500 {
        a.step();
        b.step();
    }
    assert_eq!(a.particles().position, b.particles().position);
    assert_eq!(base_load(&a), base_load(&b));
}
