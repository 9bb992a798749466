//! The tool made of discrete elements (paper sections 5, 7): worn elements are removed exactly
//! past their diameter, a particle sliding under a held load wears the elements it touches by
//! S·k·F_n·s/H, and a small 2D cut with heat and wear closes its energy balance, loses elements
//! and cuts with about the force of the surface tool on the same cut.

#[path = "../systems/tests/common/mod.rs"]
mod common;

use std::path::Path;
use std::sync::atomic::AtomicBool;

use bevy_ecs::prelude::*;
use bevy_ecs::system::RunSystemOnce;
use common::*;
use glam::{DQuat, DVec3};
use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions, RunSummary};
use rockcut::scene::SceneFile;
use rockcut_systems::bonds::Bonds;
use rockcut_systems::heat::{
    HeatLedger, HeatParameters, HeatPlugin, Partition, ThermalInterval, ThermalSolid, ToolThermal,
    SUBSTEP_FRACTION,
};
use rockcut_systems::params::{ContactLaw, Damping, Dimension, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::tool_elements::{ElementToolPhysics, ToolElements};
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolMotion, ToolOrder};
use rockcut_systems::wear::elements::remove_worn_elements;
use rockcut_systems::wear::{
    ElementWear, HardnessCurve, ReshapeRule, ToolWearMaterials, WearMaterial, WearParameters,
    WearPlugin,
};
use rockcut_systems::{AssemblySetup, Simulation, Stage};

/// Element diameter and radius (m).
const D: f64 = 0.5e-3;
const RE: f64 = 0.5 * D;
/// Elements in the row (about).
const ROW: usize = 21;
const KN: f64 = 1e8;
const FRICTION: f64 = 0.5;
const HARDNESS: f64 = 1e9;
const K_WEAR: f64 = 1e-3;
const S: f64 = 10.0;
const DT: f64 = 1e-7;

/// The elements filling the rectangle of [`row_outline`]: one row along x, D apart.
fn row_elements() -> ToolElements {
    let elements = ToolElements::fill(&row_outline(), D).unwrap();
    let y = elements.centres[0].y;
    assert!(elements.centres.iter().all(|c| c.y == y), "one row");
    elements
}

/// A rectangle ROW·D long and D high, its top at y = 0: it holds one row of elements.
fn row_outline() -> ToolFacets {
    let x = 0.5 * ROW as f64 * D;
    let surface = ToolSurface::polyline(vec![
        DVec3::new(-x, -D, 0.0),
        DVec3::new(x, -D, 0.0),
        DVec3::new(x, 0.0, 0.0),
        DVec3::new(-x, 0.0, 0.0),
    ])
    .unwrap();
    ToolFacets::new(surface, 4.0 * D)
}

/// A still row of elements with wear (constant hardness) and, with `heated`, a thermal body at
/// 120 °C whose nodes are the elements, under one particle of radius `r` at `x`.
fn row_under_particle(r: f64, x: DVec3, heated: bool) -> Simulation {
    let law = ContactLaw {
        kn: KN,
        kt: KN,
        friction: FRICTION,
        damping_ratio: 0.0,
    };
    let tool = Tool::new(
        "row",
        law,
        ToolMotion::translation(DVec3::ZERO),
        DVec3::ZERO,
        DQuat::IDENTITY,
    );
    let materials = Materials::new(vec![material(1e9, 1e8, FRICTION)]);
    let particles = Particles::new(Dimension::D2, vec![x], vec![r], vec![0], &materials.list);
    let mut sim = Simulation::new(AssemblySetup {
        dimension: Dimension::D2,
        materials,
        particles,
        bonds: Bonds::default(),
        walls: vec![],
        tools: vec![(tool, row_outline())],
        damping: Damping::None,
        gravity: DVec3::ZERO,
        skin: 0.2 * r,
        dt: DT,
    });
    sim.add_physics(ElementToolPhysics(vec![(0, row_elements())]));
    if heated {
        let steel = ThermalSolid {
            density: 7850.0,
            conductivity: 40.0,
            specific_heat: 475.0,
        };
        let mut body = ToolThermal::build(&row_outline(), D, steel, None, 20.0).unwrap();
        body.temperature.fill(120.0);
        sim.add_physics(HeatPlugin {
            parameters: HeatParameters {
                initial_c: 20.0,
                ambient_c: 20.0,
                chi: 1.0,
                partition: Partition::ToolFraction(0.5),
                rock_convection: 0.0,
                tool_convection: 0.0,
                interval: ThermalInterval::Every(50),
                substep_fraction: SUBSTEP_FRACTION,
            },
            rock: vec![steel],
            tools: vec![body],
            fixed: vec![],
        });
    }
    sim.add_physics(WearPlugin {
        parameters: WearParameters {
            acceleration: S,
            reshape: ReshapeRule {
                interval: 100,
                trigger_fraction: 0.1,
                cap_fraction: 0.25,
                merge_length: 0.1 * D,
                max_slope: 0.5,
            },
        },
        tools: vec![ToolWearMaterials {
            body: WearMaterial {
                coefficient: K_WEAR,
                hardness: HardnessCurve::new(vec![(0.0, HARDNESS)]).unwrap(),
            },
            tip: None,
        }],
        resolution: D,
    });
    sim
}

fn tool_entity(sim: &Simulation) -> Entity {
    sim.world.resource::<ToolOrder>().0[0]
}

#[test]
fn elements_worn_past_their_diameter_are_removed_with_their_nodes_and_heat() {
    // Far from the row: no contact.
    let mut sim = row_under_particle(1e-3, DVec3::new(0.0, 0.01, 0.0), true);
    let e = tool_entity(&sim);
    // Worn areas around the threshold d²: elements 3, 4 and 17 just past it.
    let threshold = D * D;
    let past = [3usize, 4, 17];
    let before = row_elements().centres;
    let n = before.len();
    {
        let mut wear = sim.world.get_mut::<ElementWear>(e).unwrap();
        for (k, w) in wear.worn.iter_mut().enumerate() {
            *w = if past.contains(&k) {
                threshold * (1.0 + 1e-9)
            } else {
                threshold * (1.0 - 1e-9) * (k as f64 / n as f64)
            };
        }
        wear.worn[5] = threshold;
    }
    let body = sim.world.get::<ToolThermal>(e).unwrap();
    let capacity = body.capacity[3];
    sim.world.run_system_once(remove_worn_elements).unwrap();

    let elements = sim.world.get::<ToolElements>(e).unwrap();
    let kept: Vec<DVec3> = (0..n)
        .filter(|k| !past.contains(k))
        .map(|k| before[k])
        .collect();
    assert_eq!(elements.centres, kept, "exactly the elements past d² go");
    let wear = sim.world.get::<ElementWear>(e).unwrap();
    assert_eq!(wear.elements_removed, 3);
    assert_eq!(wear.worn.len(), n - 3);
    assert_eq!(
        wear.worn[3], threshold,
        "element 5, at d², stays (now at index 3)"
    );
    let area = 3.0 * std::f64::consts::PI * D * D / 4.0;
    assert!((wear.removed_volume - area).abs() < 1e-12 * area);
    let body = sim.world.get::<ToolThermal>(e).unwrap();
    assert_eq!(body.nodes, kept, "the thermal nodes follow the elements");
    assert_eq!(body.temperature.len(), n - 3);
    let heat = 3.0 * capacity * (120.0 - 20.0);
    let ledger = sim.world.resource::<HeatLedger>();
    assert!(
        (ledger.worn_away_j - heat).abs() < 1e-9 * heat,
        "worn-away heat {} J against {heat} J",
        ledger.worn_away_j
    );
}

/// The particle, held in place and spun at a constant rate so that its contacts slide at a
/// known speed under a constant load.
#[derive(Resource)]
struct Held(DVec3, f64);

fn hold(held: Res<Held>, mut q: Query<&mut Particles>) {
    for mut p in &mut q {
        p.position[0] = held.0;
        p.velocity[0] = DVec3::ZERO;
        p.angular_velocity[0] = DVec3::new(0.0, 0.0, held.1);
    }
}

#[test]
fn a_particle_sliding_under_a_held_load_wears_the_touched_elements_by_s_k_fn_s_over_h() {
    let (r, overlap, slip_speed) = (2e-3, 1e-4, 1.0);
    // Over the middle element; its neighbours at ±d are touched less deep, the next not.
    let elements = row_elements();
    let middle = elements.centres[elements.centres.len() / 2];
    let centre = middle + DVec3::new(0.0, RE + r - overlap, 0.0);
    let mut sim = row_under_particle(r, centre, false);
    sim.world.insert_resource(Held(centre, slip_speed / r));
    sim.schedule.add_systems(
        hold.in_set(Stage::Integration)
            .after(rockcut_systems::stages::ParticleMotion),
    );
    let steps = 2000u64;
    for _ in 0..steps {
        sim.step();
    }
    let e = tool_entity(&sim);
    let wear = sim.world.get::<ElementWear>(e).unwrap();
    let mut touched = 0;
    for (k, &x) in elements.centres.iter().enumerate() {
        let depth = r + RE - x.distance(centre);
        if depth <= 0.0 {
            assert_eq!(wear.worn[k], 0.0, "element {k} is not touched");
            continue;
        }
        touched += 1;
        let force = KN * depth;
        // The tangential spring sticks until kt·u_t passes μ·F_n, then the contact slides.
        let stuck = (FRICTION * force / (KN * slip_speed * DT)).floor();
        let slid = (steps as f64 - stuck) * slip_speed * DT;
        let expected = S * K_WEAR * force * slid / HARDNESS;
        assert!(
            (wear.worn[k] / expected - 1.0).abs() < 0.01,
            "element {k}: worn {:e} m² against S·k·F_n·s/H = {expected:e} m²",
            wear.worn[k]
        );
    }
    assert_eq!(touched, 3, "the middle element and its two neighbours");
    assert_eq!(wear.elements_removed, 0);
}

fn options(out: &Path) -> RunOptions {
    RunOptions {
        out: out.to_owned(),
        steps: None,
        rerun: RerunMode::Off,
        progress: false,
        ..RunOptions::default()
    }
}

fn run(file: &SceneFile, out: &Path) -> RunSummary {
    run_scene(file, &options(out), &AtomicBool::new(false)).unwrap()
}

fn mean_cutting_force(summary: &RunSummary) -> f64 {
    summary.tools[0].components[0].run_mean_n
}

#[test]
fn a_small_cut_with_elements_balances_its_heat_loses_elements_and_cuts_like_the_surface() {
    let scene = Path::new("tests/scenes/small_pick_elements_2d.ron");
    let file = SceneFile::load(scene).unwrap();
    let out = tempfile::tempdir().unwrap();
    let summary = run(&file, out.path());
    let heat = summary
        .physics
        .get::<rockcut::run::heat_output::HeatSummary>()
        .expect("the scene has heat");
    assert!(
        heat.balance_error < 1e-4,
        "balance error {:e}",
        heat.balance_error
    );
    let wear = summary
        .physics
        .get::<rockcut::run::wear_summary::WearSummary>()
        .expect("the scene has wear");
    assert!(wear.tool_elements_removed > 0, "{wear:?}");
    assert_eq!(
        wear.tools[0].tool_elements_removed,
        wear.tool_elements_removed
    );
    assert_eq!(
        wear.tools[0].thermal_nodes_removed,
        wear.tool_elements_removed
    );
    let csv = std::fs::read_to_string(out.path().join("worn_pick_elements.csv")).unwrap();
    assert!(csv.starts_with("x_m,y_m,radius_m,worn_depth_m\n"));
    let history = std::fs::read_to_string(out.path().join("wear_pick.csv")).unwrap();
    assert!(
        history.starts_with("t,worn_volume_m3,removed_volume_m3,max_depth_m,elements_removed\n")
    );

    // The same cut with the surface tool (unworn: at this acceleration the surface tool wears
    // through its tip, another cut).
    let mut surface = file.clone();
    surface.scene.tools[0].elements = None;
    surface
        .scene
        .sections
        .remove::<rockcut::scene::wear_section::WearSection>();
    let out = tempfile::tempdir().unwrap();
    let reference = run(&surface, out.path());
    let (a, b) = (mean_cutting_force(&summary), mean_cutting_force(&reference));
    assert!(
        a > 0.5 * b && a < 2.0 * b,
        "mean cutting force {a} N/m with elements, {b} N/m with the surface"
    );
}

/// The tool's force history over 3000 steps of the element scene.
fn forces_after(threads: usize) -> Vec<f64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let file = SceneFile::load(Path::new("tests/scenes/small_pick_elements_2d.ron")).unwrap();
        let out = tempfile::tempdir().unwrap();
        let mut opts = options(out.path());
        opts.steps = Some(3000);
        run_scene(&file, &opts, &AtomicBool::new(false)).unwrap();
        let forces = std::fs::read_to_string(out.path().join("forces_pick.csv")).unwrap();
        forces
            .lines()
            .skip(1)
            .flat_map(|l| {
                l.split(',')
                    .map(|v| v.parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .collect()
    })
}

#[test]
fn an_element_cut_is_the_same_on_one_and_two_threads() {
    let one = forces_after(1);
    assert!(
        one.iter().skip(1).any(|&f| f != 0.0),
        "the tool must have cut"
    );
    assert_eq!(one, forces_after(2));
}

#[test]
fn elements_in_a_3d_scene_are_an_error_at_the_field() {
    let path = Path::new("tests/scenes/small_pick_heat_3d.ron");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replacen(
        "friction: 0.4",
        "friction: 0.4,\n         elements: (diameter: 0.5e-3)",
        1,
    );
    assert!(text.contains("elements:"));
    let line = text.lines().position(|l| l.contains("elements:")).unwrap() + 1;
    let e = SceneFile::parse(path, text).unwrap_err();
    assert_eq!(e.line, line, "{e}");
    assert!(e.file.ends_with("small_pick_heat_3d.ron"));
    assert!(e.message.contains("2D only"), "{e}");
    assert!(e.message.contains("remove elements"), "{e}");
}

#[test]
fn a_thermal_node_spacing_other_than_the_element_diameter_is_an_error() {
    let path = Path::new("tests/scenes/small_pick_elements_2d.ron");
    let text = std::fs::read_to_string(path).unwrap();
    let text = text.replace("node_spacing: 0.5e-3", "node_spacing: 0.4e-3");
    let e = SceneFile::parse(path, text).unwrap_err();
    assert!(e.message.contains("remove node_spacing"), "{e}");
}
