//! The wear model against closed forms: a flat tool sliding at constant pressure and speed over
//! a bed of particles wears to S·k·p·v·t/H, a hotter tool (lower H) faster by the hardness
//! ratio, the volume the surface loses equals the volume worn, and heavy wear keeps the mesh
//! closed with no facet turned over.

#[path = "../systems/tests/common/mod.rs"]
mod common;

use bevy_ecs::prelude::*;
use common::*;
use glam::DVec3;
use rockcut_systems::bonds::Bonds;
use rockcut_systems::heat::{
    HeatParameters, HeatPlugin, Partition, ThermalInterval, ThermalSolid, ToolThermal,
    SUBSTEP_FRACTION,
};
use rockcut_systems::params::{ContactLaw, Dimension, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolMotion, ToolOrder};
use rockcut_systems::wear::{
    recede, self_intersections, HardnessCurve, ReshapeRule, ToolWear, ToolWearMaterials,
    WearMaterial, WearParameters, WearPlugin,
};
use rockcut_systems::{AssemblySetup, Simulation, Stage};

const R: f64 = 1e-3;
/// Bed spacing: the particles touch.
const S: f64 = 2.0 * R;
const OVERLAP: f64 = 1e-5;
const KN: f64 = 1e8;
const FRICTION: f64 = 0.5;
const SPEED: f64 = 1.0;
const DT: f64 = 2e-6;
/// The tool slides four bed spacings: every point of the face in the middle sees the same
/// number of particles pass.
const STEPS: u64 = (4.0 * S / SPEED / DT) as u64;
const K_WEAR: f64 = 1e-3;
/// S of each dimension: the wear stays far below the overlap, so that the load does not change.
fn acceleration(dim: Dimension) -> f64 {
    match dim {
        Dimension::D2 => 10.0,
        Dimension::D3 => 0.01,
    }
}
/// The longest edge of the refined plate: 2D fine enough to see each vertex's wear, 3D coarser
/// (its check is of the worn volume) to keep the test short.
fn resolution(dim: Dimension) -> f64 {
    match dim {
        Dimension::D2 => 0.5e-3,
        Dimension::D3 => 1e-3,
    }
}

/// The bed's particles, held where they are: the load on each stays kn·overlap and it slips
/// at the tool's speed.
#[derive(Resource)]
struct Held(Vec<DVec3>);

fn hold_bed(held: Res<Held>, mut q: Query<&mut Particles>) {
    for mut p in &mut q {
        for (i, &x) in held.0.iter().enumerate() {
            p.position[i] = x;
            p.velocity[i] = DVec3::ZERO;
            p.angular_velocity[i] = DVec3::ZERO;
        }
    }
}

/// Half-widths of the bed (x, and z in 3D) and of the plate.
const BED: f64 = 5.0 * S;
const PLATE: f64 = 10.0 * S;

/// A flat plate (top face y = 0, 2·PLATE long and, in 3D, wide) moving along +x under a bed of
/// touching particles pressed OVERLAP into it, with wear (constant hardness `hardness_pa`
/// below 100 °C and half of it above 300 °C) reshaped by `reshape`, and, with `tool_c`, the
/// thermal model with the tool at that temperature.
fn plate_under_bed(dim: Dimension, tool_c: Option<f64>, reshape: ReshapeRule) -> Simulation {
    let surface = match dim {
        Dimension::D2 => ToolSurface::polyline(vec![
            DVec3::new(-PLATE, -0.004, 0.0),
            DVec3::new(PLATE, -0.004, 0.0),
            DVec3::new(PLATE, 0.0, 0.0),
            DVec3::new(-PLATE, 0.0, 0.0),
        ])
        .unwrap(),
        Dimension::D3 => box_mesh(
            DVec3::new(-PLATE, -0.004, -PLATE),
            DVec3::new(PLATE, 0.0, PLATE),
        ),
    };
    let facets = ToolFacets::new(surface, 4.0 * R);
    let law = ContactLaw {
        kn: KN,
        kt: KN,
        friction: FRICTION,
        damping_ratio: 0.0,
    };
    let tool = Tool::new(
        "plate",
        law,
        ToolMotion::translation(DVec3::new(SPEED, 0.0, 0.0)),
        DVec3::ZERO,
        glam::DQuat::IDENTITY,
    );
    let rows: Vec<f64> = match dim {
        Dimension::D2 => vec![0.0],
        Dimension::D3 => bed_coordinates(),
    };
    let centres: Vec<DVec3> = bed_coordinates()
        .into_iter()
        .flat_map(|x| rows.iter().map(move |&z| DVec3::new(x, R - OVERLAP, z)))
        .collect();
    let materials = Materials::new(vec![material(1e9, 1e8, FRICTION)]);
    let n = centres.len();
    let particles = Particles::new(
        dim,
        centres.clone(),
        vec![R; n],
        vec![0; n],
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
        dt: DT,
    });
    if let Some(t) = tool_c {
        let facets = sim.tools()[0].1.clone();
        let steel = ThermalSolid {
            density: 7850.0,
            conductivity: 40.0,
            specific_heat: 475.0,
        };
        sim.add_physics(HeatPlugin {
            parameters: HeatParameters {
                initial_c: t,
                ambient_c: t,
                chi: 1.0,
                partition: Partition::ToolFraction(0.5),
                rock_convection: 0.0,
                tool_convection: 0.0,
                interval: ThermalInterval::Every(50),
                substep_fraction: SUBSTEP_FRACTION,
            },
            rock: vec![ThermalSolid {
                conductivity: 1e-12,
                ..steel
            }],
            tools: vec![ToolThermal::build(&facets, 1e-3, steel, None, t).unwrap()],
            fixed: vec![],
        });
    }
    sim.add_physics(WearPlugin {
        parameters: WearParameters {
            acceleration: acceleration(dim),
            reshape,
        },
        tools: vec![ToolWearMaterials {
            body: WearMaterial {
                coefficient: K_WEAR,
                hardness: HardnessCurve::new(vec![
                    (0.0, HARDNESS),
                    (100.0, HARDNESS),
                    (300.0, 0.5 * HARDNESS),
                ])
                .unwrap(),
            },
            tip: None,
        }],
        resolution: resolution(dim),
    });
    sim.world.insert_resource(Held(centres));
    sim.schedule.add_systems(
        hold_bed
            .in_set(Stage::Integration)
            .after(rockcut_systems::stages::ParticleMotion),
    );
    sim
}

const HARDNESS: f64 = 1e9;

fn rule() -> ReshapeRule {
    ReshapeRule {
        interval: 100,
        trigger_fraction: 0.1,
        cap_fraction: 0.25,
        merge_length: 0.125e-3,
        max_slope: 0.5,
    }
}

/// Bed centres along x (and z): −BED + R … BED − R, S apart.
fn bed_coordinates() -> Vec<f64> {
    let n = (2.0 * BED / S).round() as usize;
    (0..n).map(|k| -BED + R + k as f64 * S).collect()
}

fn wear_of(sim: &Simulation) -> &ToolWear {
    let e = sim.world.resource::<ToolOrder>().0[0];
    sim.world.get::<ToolWear>(e).unwrap()
}

fn facets_of(sim: &Simulation) -> &ToolFacets {
    sim.tools()[0].1
}

/// The wear depth S·k·p·v·t/H of the face under the bed: p = kn·overlap per particle over the
/// area each particle stands for, t the time the contacts slide (after the tangential spring
/// has reached μ·F_n).
fn expected_depth(dim: Dimension, hardness: f64) -> f64 {
    let force = KN * OVERLAP;
    let pressure = match dim {
        Dimension::D2 => force / S,
        Dimension::D3 => force / (S * S),
    };
    let stuck_steps = (FRICTION * force / (KN * SPEED * DT)).floor();
    let sliding_time = (STEPS as f64 - stuck_steps) * DT;
    acceleration(dim) * K_WEAR * pressure * SPEED * sliding_time / hardness
}

/// Vertices of the 2D top face that stayed under the bed all the time (body x in
/// [−BED, BED − travel], away from the bed's edges by a spacing), with their areas.
fn face_under_bed(sim: &Simulation) -> Vec<(usize, f64)> {
    let travel = SPEED * STEPS as f64 * DT;
    let surface = &facets_of(sim).surface;
    let areas = surface.vertex_areas();
    surface
        .vertices
        .iter()
        .enumerate()
        .filter(|(_, x)| x.y.abs() < 1e-6 && x.x > -BED + S && x.x < BED - travel - S)
        .map(|(v, _)| (v, areas[v]))
        .collect()
}

#[test]
fn a_flat_tool_sliding_over_a_bed_wears_to_k_p_v_t_over_h() {
    for dim in [Dimension::D2, Dimension::D3] {
        let mut sim = plate_under_bed(dim, None, rule());
        for _ in 0..STEPS {
            sim.step();
        }
        let wear = wear_of(&sim);
        let expected = expected_depth(dim, HARDNESS);
        match dim {
            Dimension::D2 => {
                // Each vertex of the face in the middle sees the same contacts pass.
                let face = face_under_bed(&sim);
                assert!(face.len() > 10, "{} vertices under the bed", face.len());
                for &(v, _) in &face {
                    assert_close(wear.depth[v], expected, 0.01, "2D: depth at a vertex");
                }
            }
            Dimension::D3 => {
                // Point loads on a grid: the depth is the worn volume over the bed's area.
                let bed_area = (2.0 * BED) * (2.0 * BED);
                assert_close(
                    wear.worn_volume / bed_area,
                    expected,
                    0.01,
                    "3D: mean depth",
                );
                assert!(wear.max_depth() > expected, "the rows sink deepest");
            }
        }
        // The surface has lost exactly the volume worn (less what waits for the next reshape:
        // nothing but rounding, the run ends on a reshape).
        let lost = wear.initial_volume - facets_of(&sim).surface.enclosed();
        assert!(
            wear.pending_volume() < 1e-12 * wear.worn_volume,
            "{dim:?}: all taken off"
        );
        // The enclosed volume is known to its rounding (the secant stops at 1e-14·V): a loss
        // far below V is compared to that.
        let tolerance = 1e-9 * wear.worn_volume + 1e-13 * wear.initial_volume;
        assert!(
            (lost - wear.worn_volume).abs() <= tolerance,
            "{dim:?}: volume lost {lost:e} against worn {:e}",
            wear.worn_volume
        );
        assert_close(wear.removed_volume, lost, 1e-12, "removed volume reported");
    }
}

#[test]
fn a_hotter_tool_wears_faster_by_the_hardness_ratio() {
    // H is 1 GPa up to 100 °C and 0.5 GPa from 300 °C: at 400 °C the tool wears twice as fast.
    // The shape is left as it is, so that both cuts see the same forces.
    let unshaped = ReshapeRule {
        interval: u64::MAX,
        trigger_fraction: 1.0,
        ..rule()
    };
    let worn = |t: f64| {
        let mut sim = plate_under_bed(Dimension::D2, Some(t), unshaped);
        for _ in 0..STEPS {
            sim.step();
        }
        let e = sim.world.resource::<ToolOrder>().0[0];
        let body = sim.world.get::<ToolThermal>(e).unwrap();
        let (peak, _) = body.peak_and_mean();
        let least = body
            .temperature
            .iter()
            .cloned()
            .fold(f64::INFINITY, f64::min);
        (wear_of(&sim).worn_volume, peak, least)
    };
    let (cold, cold_peak, _) = worn(20.0);
    let (hot, _, hot_least) = worn(400.0);
    // The friction heat keeps both on their flat parts of the curve.
    assert!(
        cold_peak < 100.0 && hot_least > 300.0,
        "{cold_peak} {hot_least}"
    );
    assert_close(hot / cold, 2.0, 1e-9, "hot/cold worn volume");
    assert_close(
        cold,
        expected_depth(Dimension::D2, HARDNESS) * (2.0 * BED),
        0.01,
        "the worn volume: depth over the bed's length",
    );
}

/// Heavy wear at a pick's apex, taken off reshape after reshape as the Reshape stage does;
/// returns the worn surface and the reshapes undone.
fn wear_the_tip(surface: ToolSurface, per_reshape: f64, reshapes: usize) -> (ToolSurface, usize) {
    let initial = surface.enclosed();
    let mut pending = vec![0.0; surface.vertices.len()];
    let mut depth = vec![0.0; surface.vertices.len()];
    let mut worn = 0.0;
    let rule = ReshapeRule {
        merge_length: 0.1e-3,
        ..rule()
    };
    let mut facets = ToolFacets::new(surface, 2e-3);
    let mut undone = 0;
    for r in 0..reshapes {
        let s = &facets.surface;
        let near: Vec<usize> = (0..s.vertices.len())
            .filter(|&v| s.vertices[v].length() < 1.5e-3)
            .collect();
        for &v in &near {
            pending[v] += per_reshape / near.len() as f64;
        }
        worn += per_reshape;
        let before = facets.surface.clone();
        // A reshape whose exact-volume scale would break a guard is undone (the wear stays
        // pending): allowed, but not most of the time (measured: see docs/wear.md).
        let Some((after, done)) = recede(&facets, &mut pending, &mut depth, initial - worn, &rule)
        else {
            undone += 1;
            assert!(undone <= reshapes / 2, "{undone} reshapes undone");
            continue;
        };
        if done.merged_segments > 0 {
            facets = ToolFacets::new(after, 2e-3);
        } else {
            facets.move_vertices(after.vertices, &done.moved);
        }
        let surface = &facets.surface;
        // The enclosed volume is known to its rounding, ε·V: a loss far smaller than V is
        // compared to that.
        let lost = initial - surface.enclosed();
        let settled = worn - pending.iter().sum::<f64>();
        assert!(
            (lost - settled).abs() <= 1e-9 * settled + 1e-13 * initial,
            "volume lost {lost:e} against worn − pending {settled:e}"
        );
        if surface.facets.len() == before.facets.len() {
            for k in 0..surface.facets.len() {
                let turn = surface.facet_normal(k).dot(before.facet_normal(k));
                assert!(turn > 0.0, "facet {k} turned over");
            }
        }
        let closed = match surface.dimension {
            Dimension::D3 => ToolSurface::mesh(surface.vertices.clone(), surface.facets.clone()),
            Dimension::D2 => ToolSurface::polyline(surface.vertices.clone()),
        };
        closed.expect("the worn surface is closed, outward and without degenerate facets");
        // Every 25th reshape: the search over all facets costs more than the reshape.
        if (r + 1) % 25 == 0 {
            let crossing = self_intersections(&facets);
            assert!(crossing.is_empty(), "the surface cuts itself: {crossing:?}");
        }
    }
    eprintln!(
        "{:?}: {undone} of {reshapes} reshapes undone",
        facets.surface.dimension
    );
    (facets.surface, undone)
}

#[test]
fn heavy_wear_keeps_the_mesh_closed_and_blunts_the_tip() {
    let pick = rockcut::scene::tool_shapes::Pick {
        tip_radius: 1.0e-3,
        cone_angle_deg: 80.0,
        tip_length: 6.0e-3,
        body_diameter: 0.01,
        body_length: 0.01,
        attack_deg: 50.0,
        tilt_deg: 0.0,
        segments: 24,
    };
    // 3D: 3e-11 m³ a reshape at the 1 mm mesh once had half its reshapes undone (a facet that
    // stood still while a moving one cut through it was not stopped).
    for (surface, per_reshape, undone_allowed) in [
        (pick.section().unwrap().refined(0.25e-3), 6e-9, 50),
        (pick.mesh().unwrap().refined(1e-3), 3e-11, 0),
    ] {
        let dim = surface.dimension;
        let sharp = surface.clone();
        let (worn, undone) = wear_the_tip(surface, per_reshape, 100);
        assert!(
            undone <= undone_allowed,
            "{dim:?}, {per_reshape:e} m³ a reshape: {undone} reshapes undone"
        );
        // The apex has receded into the tool: the point nearest the old apex is now inside by
        // a sizeable fraction of the tip radius.
        let nearest = worn
            .vertices
            .iter()
            .map(|v| v.length())
            .fold(f64::INFINITY, f64::min);
        assert!(
            nearest > 0.1e-3,
            "{dim:?}: the tip blunted ({nearest:e} m from the old apex)"
        );
        assert!(worn.enclosed() < sharp.enclosed());
    }
}
