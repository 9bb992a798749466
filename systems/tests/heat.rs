//! The thermal model against analytic solutions: two particles equilibrating, a chain decaying
//! in its Fourier modes, steady conduction through a lattice, convective cooling, a particle
//! sliding on a tool heating by χ·μ·F_n·s split by the partition, and the tool's thermal body.

mod common;

use bevy_ecs::prelude::*;
use common::*;
use glam::DVec3;
use rockcut_systems::bonds::BondLaw;
use rockcut_systems::heat::conduction::BOND_RADIUS_RATIO;
use rockcut_systems::heat::{
    balance_error, stored_heat, HeatLedger, HeatParameters, HeatPlugin, Partition, Thermal,
    ThermalInterval, ThermalSolid, ToolThermal, SUBSTEP_FRACTION,
};
use rockcut_systems::params::{ContactLaw, Dimension, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::stages::FrozenMechanics;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolMotion};
use rockcut_systems::{bonds::Bonds, AssemblySetup, Simulation, Stage};

const R: f64 = 1e-3;
const K: f64 = 3.0; // W/(m·K)
const C: f64 = 800.0; // J/(kg·K)

fn sandstone() -> ThermalSolid {
    ThermalSolid {
        density: DENSITY,
        conductivity: K,
        specific_heat: C,
    }
}

fn parameters(interval: u64, rock_h: f64) -> HeatParameters {
    HeatParameters {
        initial_c: 20.0,
        ambient_c: 20.0,
        chi: 1.0,
        partition: Partition::Effusivity,
        rock_convection: rock_h,
        tool_convection: 0.0,
        interval: ThermalInterval::Every(interval),
        substep_fraction: SUBSTEP_FRACTION,
    }
}

fn strong() -> BondLaw {
    BondLaw {
        kn: 1e9,
        kt: 1e8,
        rn: 1e30,
        rt: 1e30,
        damping_ratio: 0.0,
    }
}

/// Particles at `centres`, bonded as listed, with heat on and a thermal step every step of
/// `dt` (s), the mechanics frozen ([`FrozenMechanics`]).
fn thermal_assembly(
    dim: Dimension,
    centres: &[DVec3],
    bonded: &[(u32, u32)],
    fixed: Vec<(usize, f64)>,
    rock_h: f64,
    dt: f64,
) -> Simulation {
    let radii = vec![R; centres.len()];
    let bonds: Vec<_> = bonded.iter().map(|&(i, j)| (i, j, strong())).collect();
    let mut sim = assembly(
        dim,
        material(1e9, 1e8, 0.5),
        centres,
        &radii,
        &bonds,
        vec![],
        dt,
    );
    sim.add_physics(HeatPlugin {
        parameters: parameters(1, rock_h),
        rock: vec![sandstone()],
        tools: vec![],
        fixed,
    });
    sim.world.insert_resource(FrozenMechanics);
    sim
}

fn thermal(sim: &Simulation) -> &Thermal {
    sim.world
        .get::<Thermal>(sim.assembly())
        .expect("heat is on")
}

fn thermal_mut(sim: &mut Simulation) -> Mut<'_, Thermal> {
    let e = sim.assembly();
    sim.world.get_mut::<Thermal>(e).expect("heat is on")
}

/// The conductance of an intact bond between equal particles at distance 2R, by the formulas
/// of `heat::conduction` written out: 3D Batchelor–O'Brien 2·k·a, 2D pipe k·2a/d.
fn bond_conductance(dim: Dimension) -> f64 {
    let a = BOND_RADIUS_RATIO * R;
    match dim {
        Dimension::D3 => 2.0 * K * a,
        Dimension::D2 => K * 2.0 * a / (2.0 * R),
    }
}

#[test]
fn two_particles_equilibrate_to_the_capacity_weighted_mean_exponentially() {
    for dim in [Dimension::D2, Dimension::D3] {
        let mut sim = thermal_assembly(
            dim,
            &[DVec3::ZERO, DVec3::new(2.0 * R, 0.0, 0.0)],
            &[(0, 1)],
            vec![],
            0.0,
            1e-3,
        );
        thermal_mut(&mut sim).temperature = vec![120.0, 20.0];
        let c = thermal(&sim).capacity[0];
        let rate = bond_conductance(dim) * (2.0 / c);
        let steps = (1.5 / (rate * 1e-3)) as usize; // 1.5 decay times
        for _ in 0..steps {
            sim.step();
        }
        let t = &thermal(&sim).temperature;
        let time = sim.clock().time;
        assert_close(0.5 * (t[0] + t[1]), 70.0, 1e-12, "the mean is conserved");
        assert_close(
            t[0] - t[1],
            100.0 * (-rate * time).exp(),
            0.01,
            "the difference decays as exp[−H(1/C₁+1/C₂)t]",
        );
        assert!(t[0] - t[1] < 30.0, "the test must see the decay");
    }
}

#[test]
fn an_insulated_chain_decays_in_its_fourier_modes() {
    let n = 12;
    let centres: Vec<DVec3> = (0..n)
        .map(|i| DVec3::new(2.0 * R * i as f64, 0.0, 0.0))
        .collect();
    let bonded: Vec<(u32, u32)> = (0..n as u32 - 1).map(|i| (i, i + 1)).collect();
    for dim in [Dimension::D2, Dimension::D3] {
        for mode in [1, 3] {
            let mut sim = thermal_assembly(dim, &centres, &bonded, vec![], 0.0, 2e-3);
            let shape =
                |i: usize| (std::f64::consts::PI * mode as f64 * (i as f64 + 0.5) / n as f64).cos();
            thermal_mut(&mut sim).temperature = (0..n).map(|i| 20.0 + 10.0 * shape(i)).collect();
            let c = thermal(&sim).capacity[0];
            // Eigenvalue of the chain's Laplacian with insulated (Neumann) ends.
            let lambda = 2.0 * bond_conductance(dim) / c
                * (1.0 - (std::f64::consts::PI * mode as f64 / n as f64).cos());
            let steps = (1.0 / (lambda * 2e-3)) as usize;
            for _ in 0..steps {
                sim.step();
            }
            let t = &thermal(&sim).temperature;
            let amplitude = 10.0 * (-lambda * sim.clock().time).exp();
            for (i, ti) in t.iter().enumerate() {
                let expected = 20.0 + amplitude * shape(i);
                assert!(
                    (ti - expected).abs() < 0.01 * amplitude,
                    "{dim:?} mode {mode}, particle {i}: {ti} against {expected}"
                );
            }
        }
    }
}

#[test]
fn steady_conduction_through_a_lattice_matches_its_network_conductance() {
    // A square (cubic) lattice of touching particles bonded to their nearest neighbours: each
    // column is a chain of `ny − 1` conductances in series between a hot and a cold row held
    // at fixed temperatures, so the block conducts columns·H/(ny − 1).
    for dim in [Dimension::D2, Dimension::D3] {
        let (nx, ny, nz) = match dim {
            Dimension::D2 => (4, 8, 1),
            Dimension::D3 => (3, 6, 3),
        };
        let index = |x: usize, y: usize, z: usize| (z * ny + y) * nx + x;
        let mut centres = vec![DVec3::ZERO; nx * ny * nz];
        let mut bonded = Vec::new();
        for z in 0..nz {
            for y in 0..ny {
                for x in 0..nx {
                    centres[index(x, y, z)] = 2.0 * R * DVec3::new(x as f64, y as f64, z as f64);
                    let i = index(x, y, z) as u32;
                    if x + 1 < nx {
                        bonded.push((i, index(x + 1, y, z) as u32));
                    }
                    if y + 1 < ny {
                        bonded.push((i, index(x, y + 1, z) as u32));
                    }
                    if z + 1 < nz {
                        bonded.push((i, index(x, y, z + 1) as u32));
                    }
                }
            }
        }
        let mut fixed = Vec::new();
        for z in 0..nz {
            for x in 0..nx {
                fixed.push((index(x, 0, z), 20.0));
                fixed.push((index(x, ny - 1, z), 120.0));
            }
        }
        let mut sim = thermal_assembly(dim, &centres, &bonded, fixed, 0.0, 0.05);
        for _ in 0..4000 {
            sim.step();
        }
        let before = *sim.world.resource::<HeatLedger>();
        for _ in 0..100 {
            sim.step();
        }
        let after = *sim.world.resource::<HeatLedger>();
        let measured = (after.boundary_in_j - before.boundary_in_j) / (100.0 * 0.05);
        let columns = (nx * nz) as f64;
        let expected = columns * bond_conductance(dim) / (ny - 1) as f64 * 100.0;
        assert_close(measured, expected, 0.01, "steady heat flow (W)");
        let t = &thermal(&sim).temperature;
        let middle = 20.0 + 100.0 * 3.0 / (ny - 1) as f64;
        assert_close(t[index(1, 3, 0)], middle, 0.01, "a linear profile");
        assert!(balance_error(&sim) < 1e-9, "{}", balance_error(&sim));
    }
}

#[test]
fn a_lone_particle_cools_by_convection_as_exp_of_minus_hat_over_c() {
    for dim in [Dimension::D2, Dimension::D3] {
        let h = 50.0;
        let mut sim = thermal_assembly(dim, &[DVec3::ZERO], &[], vec![], h, 0.01);
        thermal_mut(&mut sim).temperature[0] = 220.0;
        let initial_excess = stored_heat(&sim);
        sim.step();
        let area = thermal(&sim).exposed_area[0];
        let surface = match dim {
            Dimension::D2 => 2.0 * std::f64::consts::PI * R,
            Dimension::D3 => 4.0 * std::f64::consts::PI * R * R,
        };
        assert_close(area, surface, 1e-12, "a lone particle is exposed all round");
        let c = thermal(&sim).capacity[0];
        let rate = h * area / c;
        let steps = (1.0 / (rate * 0.01)) as usize;
        for _ in 1..steps {
            sim.step();
        }
        let t = thermal(&sim).temperature[0];
        assert_close(
            t - 20.0,
            200.0 * (-rate * sim.clock().time).exp(),
            0.01,
            "excess temperature",
        );
        let ledger = sim.world.resource::<HeatLedger>();
        assert_close(
            ledger.convected_j,
            initial_excess - stored_heat(&sim),
            1e-9,
            "heat lost = heat convected",
        );
    }
}

#[test]
fn a_buried_particle_is_not_exposed_and_a_face_particle_half_exposed() {
    // A hexagonal patch: the centre disc is surrounded, an edge disc of a straight row sees
    // half the sky.
    let mut centres = vec![DVec3::ZERO];
    for k in 0..6 {
        let a = k as f64 * std::f64::consts::PI / 3.0;
        centres.push(2.0 * R * DVec3::new(a.cos(), a.sin(), 0.0));
    }
    let areas = rockcut_systems::heat::exposure::exposed_areas(
        Dimension::D2,
        &centres,
        &vec![R; centres.len()],
    );
    assert_eq!(areas[0], 0.0, "the surrounded disc");
    let row: Vec<DVec3> = (-5..=5)
        .map(|i| DVec3::new(2.0 * R * i as f64, 0.0, 0.0))
        .collect();
    let below: Vec<DVec3> = row
        .iter()
        .map(|x| *x - DVec3::new(R, 3f64.sqrt() * R, 0.0))
        .collect();
    let all: Vec<DVec3> = row.iter().chain(&below).cloned().collect();
    let areas =
        rockcut_systems::heat::exposure::exposed_areas(Dimension::D2, &all, &vec![R; all.len()]);
    let perimeter = 2.0 * std::f64::consts::PI * R;
    // Of the 16 rays, the 8 pointing down meet the row below and the two nearest the horizon
    // graze the row's own neighbours: 6 stay open (a flat face's exposure taken as 3/8, not ½).
    assert_close(
        areas[5],
        perimeter * 6.0 / 16.0,
        1e-12,
        "a disc on a flat free face",
    );
}

/// A flat plate tool 20 × 4 mm (2D section) or 20 × 4 × 20 mm (3D box) with its top face at
/// y = 0, moving along +x at `speed`; the particle rests on it, pressed `overlap` deep.
fn plate_and_particle(
    dim: Dimension,
    overlap: f64,
    speed: f64,
    partition: Partition,
) -> Simulation {
    let (w, t) = (0.01, 0.004);
    let surface = match dim {
        Dimension::D2 => ToolSurface::polyline(vec![
            DVec3::new(-w, -t, 0.0),
            DVec3::new(w, -t, 0.0),
            DVec3::new(w, 0.0, 0.0),
            DVec3::new(-w, 0.0, 0.0),
        ])
        .unwrap(),
        Dimension::D3 => box_mesh(DVec3::new(-w, -t, -w), DVec3::new(w, 0.0, w)),
    };
    let facets = ToolFacets::new(surface, 4.0 * R);
    let law = ContactLaw {
        kn: 1e8,
        kt: 1e8,
        friction: 0.5,
        damping_ratio: 0.0,
    };
    let tool = Tool::new(
        "plate",
        law,
        ToolMotion::translation(DVec3::new(speed, 0.0, 0.0)),
        DVec3::ZERO,
        glam::DQuat::IDENTITY,
    );
    // A rock that does not conduct: the particle is adiabatic, its only heat the friction's.
    let rock = ThermalSolid {
        conductivity: 1e-12,
        ..sandstone()
    };
    let carbide = ThermalSolid {
        density: 14_700.0,
        conductivity: 90.0,
        specific_heat: 220.0,
    };
    let body = ToolThermal::build(&facets, 1e-3, carbide, None, 20.0).unwrap();
    let materials = Materials::new(vec![material(1e9, 1e8, 0.5)]);
    let particles = Particles::new(
        dim,
        vec![DVec3::new(0.0, R - overlap, 0.0)],
        vec![R],
        vec![0],
        &materials.list,
    );
    let mut sim = Simulation::new(AssemblySetup {
        dimension: dim,
        materials,
        particles,
        bonds: Bonds::default(),
        walls: vec![],
        tools: vec![(tool, facets)],
        damping: rockcut_systems::params::Damping::None,
        gravity: DVec3::ZERO,
        skin: 0.2 * R,
        dt: 1e-7,
    });
    sim.add_physics(HeatPlugin {
        parameters: HeatParameters {
            partition,
            ..parameters(50, 0.0)
        },
        rock: vec![rock],
        tools: vec![body],
        fixed: vec![],
    });
    // The particle is held where it is: the load stays kn·overlap and it slips at the tool speed.
    sim.schedule.add_systems(
        hold_particle
            .in_set(Stage::Integration)
            .after(rockcut_systems::stages::ParticleMotion),
    );
    sim
}

fn hold_particle(mut q: Query<&mut Particles>) {
    for mut p in &mut q {
        p.position[0] = DVec3::new(0.0, p.position[0].y, 0.0);
        p.velocity[0] = DVec3::ZERO;
        p.angular_velocity[0] = DVec3::ZERO;
    }
}

#[test]
fn a_particle_sliding_on_a_tool_heats_both_by_chi_mu_fn_s_split_by_the_partition() {
    let (overlap, speed, steps) = (1e-5, 2.0, 2000);
    for dim in [Dimension::D2, Dimension::D3] {
        for (partition, tool_share) in [
            (Partition::ToolFraction(0.3), Some(0.3)),
            (Partition::Effusivity, None),
        ] {
            let mut sim = plate_and_particle(dim, overlap, speed, partition);
            let held_y = sim.particles().position[0].y;
            for _ in 0..steps {
                sim.step();
                sim.particles_mut().position[0].y = held_y;
            }
            // The tangential spring kt·u_t grows by kt·v·Δt a step until it reaches μ·F_n; from
            // then on the contact slides with |F_T| = μ·F_n at slip speed v.
            let (fn_, dt) = (1e8 * overlap, sim.clock().dt);
            let stuck = (0.5 * fn_ / (1e8 * speed * dt)).floor();
            let generated = 0.5 * fn_ * speed * dt * (steps as f64 - stuck);
            let ledger = *sim.world.resource::<HeatLedger>();
            assert_close(ledger.generated_j, generated, 0.01, "χ·μ·F_n·s");
            let e_tool = (90.0f64 * 14_700.0 * 220.0).sqrt();
            let e_rock = (1e-12f64 * DENSITY * C).sqrt();
            let share = tool_share.unwrap_or(e_tool / (e_tool + e_rock));
            let t = thermal(&sim);
            let rock_heat = t.capacity[0] * (t.temperature[0] - 20.0);
            let tool_heat = stored_heat(&sim) - rock_heat;
            assert_close(
                tool_heat,
                share * ledger.generated_j,
                1e-6,
                "the tool's share",
            );
            assert_close(
                stored_heat(&sim),
                ledger.generated_j,
                1e-9,
                "stored = generated",
            );
            assert!(balance_error(&sim) < 1e-9);
        }
    }
}

#[test]
fn a_tool_body_holds_its_exact_heat_capacity_and_surface() {
    let half = 0.01;
    let square = ToolSurface::polyline(vec![
        DVec3::new(-half, -half, 0.0),
        DVec3::new(half, -half, 0.0),
        DVec3::new(half, half, 0.0),
        DVec3::new(-half, half, 0.0),
    ])
    .unwrap();
    let facets = ToolFacets::new(square, 2e-3);
    let steel = ThermalSolid {
        density: 7850.0,
        conductivity: 42.6,
        specific_heat: 473.0,
    };
    let body = ToolThermal::build(&facets, 1e-3, steel, None, 20.0).unwrap();
    assert_eq!(body.nodes.len(), 400, "a 20 mm square at 1 mm spacing");
    let capacity: f64 = body.capacity.iter().sum();
    assert_close(capacity, steel.volumetric_heat() * 4e-4, 1e-12, "ρc·A");
    let area: f64 = body.surface_area.iter().sum();
    assert_close(area, 0.08, 1e-12, "the perimeter");
    // A k·A/L lattice conducts like the solid: the square's links carry k per unit thickness.
    assert!(body.links.iter().all(|l| (l.2 - 42.6).abs() < 1e-9));
    assert_eq!(body.links.len(), 2 * 20 * 19);
    let corner = body.nearest_surface_node(DVec3::new(half, half, 0.0));
    assert!(body.nodes[corner].distance(DVec3::new(half, half, 0.0)) < 1e-3);
}
