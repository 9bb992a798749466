//! The thermal model in small 2D and 3D pick cuts: the energy balance closes, the heat comes
//! from the tool's work, the tool heats where it touches the rock, the outputs are written, and
//! the temperatures do not depend on the thread count.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions};
use rockcut::scene::setup::ready;
use rockcut::scene::SceneFile;
use rockcut_systems::heat::{HeatLedger, Thermal, ToolThermal};
use rockcut_systems::stages::FrozenMechanics;
use rockcut_systems::tools::{ToolContacts, ToolOrder};
use rockcut_systems::Simulation;

fn options(out: &Path, steps: Option<u64>) -> RunOptions {
    RunOptions {
        out: out.to_owned(),
        steps,
        rerun: RerunMode::Off,
        progress: false,
        ..RunOptions::default()
    }
}

#[test]
fn a_small_cut_closes_its_energy_balance_and_heats_the_tool_at_its_tip() {
    for (scene, steps) in [
        ("tests/scenes/small_pick_heat_2d.ron", None),
        ("tests/scenes/small_pick_heat_3d.ron", Some(4000)),
    ] {
        let out = tempfile::tempdir().unwrap();
        let file = SceneFile::load(Path::new(scene)).unwrap();
        let summary =
            run_scene(&file, &options(out.path(), steps), &AtomicBool::new(false)).unwrap();
        let heat = summary
            .physics
            .get::<rockcut::run::heat_output::HeatSummary>()
            .cloned()
            .expect("the scene has a heat section");
        assert!(heat.generated_j > 0.0, "{scene}: friction made heat");
        assert!(
            heat.balance_error < 1e-4,
            "{scene}: |generated − stored − convected|/generated = {:e}",
            heat.balance_error
        );
        // All the energy comes from the tool: friction heat cannot exceed its work on the rock.
        assert!(
            heat.generated_j < summary.tools[0].work_j,
            "{scene}: heat {} J against work {} J",
            heat.generated_j,
            summary.tools[0].work_j
        );
        let tool = &heat.tools[0];
        assert!(
            tool.peak_c > 20.0 && tool.peak_c > tool.mean_c,
            "{scene}: {tool:?}"
        );
        // The hottest node is in the tip that cuts: within its 6 mm (5 mm in 3D) of the apex.
        let apex_distance = tool
            .hottest_node_m
            .iter()
            .map(|x| x * x)
            .sum::<f64>()
            .sqrt();
        assert!(
            apex_distance < 6e-3,
            "{scene}: hottest node {apex_distance} m from the apex"
        );
        let csv = std::fs::read_to_string(out.path().join("temperature_pick.csv")).unwrap();
        assert!(csv.starts_with("t,peak_c,mean_c,contact_peak_c,received_j\n"));
        assert!(csv.lines().count() > 10);
        let png = std::fs::read(out.path().join("temperature_pick.png")).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        assert!(out.path().join("temperature_rock.csv").exists());
    }
}

/// The particle and tool-node temperatures after half the steps of `scene` on `threads`
/// threads.
fn temperatures(scene: &str, threads: usize) -> (Vec<f64>, Vec<f64>) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let file = SceneFile::load(Path::new(scene)).unwrap();
        let ready = ready(&file).unwrap();
        let steps = ready.steps / 2;
        let mut sim = ready.sim;
        for _ in 0..steps {
            sim.step();
        }
        let rock = sim.world.get::<Thermal>(sim.assembly()).unwrap();
        let tool = sim.world.resource::<ToolOrder>().0[0];
        let body = sim.world.get::<ToolThermal>(tool).unwrap();
        (rock.temperature.clone(), body.temperature.clone())
    })
}

#[test]
fn temperatures_are_the_same_on_one_and_two_threads() {
    let scene = "tests/scenes/small_pick_heat_2d.ron";
    let one = temperatures(scene, 1);
    let two = temperatures(scene, 2);
    assert!(one.1.iter().any(|&t| t > 20.0), "the tool must have heated");
    assert_eq!(one, two);
}

/// `heat.horizon` continues the small 2D cut's pick for a minute of cutting in a cycle of
/// 5 ms engaged and 15 ms free: the horizon's files are written, its heat balance closes, the
/// tool ends far hotter than the cut left it, and the engaged input is the cut's mean.
#[test]
fn a_thermal_horizon_continues_the_cut_to_a_minute_of_cutting() {
    use rockcut::scene::edit::Setting;
    let out = tempfile::tempdir().unwrap();
    let setting: Setting = "heat.horizon=(duration_s: 60.0, duty: Cycle(on_s: 0.005, off_s: 0.015), steps_per_phase: 10)"
        .parse()
        .unwrap();
    let file =
        SceneFile::load_with(Path::new("tests/scenes/small_pick_heat_2d.ron"), &[setting]).unwrap();
    let summary = run_scene(&file, &options(out.path(), None), &AtomicBool::new(false)).unwrap();
    let heat = summary
        .physics
        .get::<rockcut::run::heat_output::HeatSummary>()
        .cloned()
        .expect("heat");
    let horizon = &heat.horizon[0];
    assert_eq!(horizon.name, "pick");
    assert_eq!(horizon.duty_s, Some((0.005, 0.015)));
    assert!((horizon.engaged_fraction - 0.25).abs() < 1e-12);
    assert!((horizon.duration_s - 60.0).abs() < 1e-6 || horizon.steady);
    // Whole cycles: the heat in is a quarter of the engaged power over the duration.
    let expected_in = 0.25 * horizon.engaged_power_w * horizon.duration_s;
    assert!((horizon.heat_in_j - expected_in).abs() < 1e-9 * expected_in);
    assert!(horizon.heat_out_j > 0.0 && horizon.heat_out_j < horizon.heat_in_j);
    // The cut's pick reached a few degrees; a minute of it, far more.
    let cut_peak = heat.tools[0].peak_c;
    assert!(
        horizon.peak_c > cut_peak + 20.0,
        "{} against {cut_peak}",
        horizon.peak_c
    );
    assert!(horizon.peak_at_60_s_c.is_some());
    let csv = std::fs::read_to_string(out.path().join("temperature_pick_horizon.csv")).unwrap();
    assert!(csv.starts_with("t,peak_c,mean_c,contact_peak_c\n"));
    assert!(csv.lines().count() > 1000);
    for name in ["temperature_pick_horizon.png", "horizon_pick.vtu"] {
        assert!(
            out.path().join(name).metadata().unwrap().len() > 100,
            "{name}"
        );
    }
    let json = std::fs::read_to_string(out.path().join("summary.json")).unwrap();
    assert!(json.contains("\"horizon\""));
    // The input's total is the contacts' heating rate over the steady cut, as the tool's
    // temperature history records it (`received_j`).
    assert_eq!(horizon.input_averaged_over, "steady cut");
    let engagement = summary.tools[0].engagement.as_ref().unwrap();
    let (from, to) = (
        engagement.steady_from_s.unwrap(),
        engagement.steady_to_s.unwrap(),
    );
    let history = std::fs::read_to_string(out.path().join("temperature_pick.csv")).unwrap();
    let rows: Vec<[f64; 2]> = history
        .lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            [v[0], v[4]]
        })
        .collect();
    let nearest = |t: f64| {
        *rows
            .iter()
            .min_by(|a, b| (a[0] - t).abs().total_cmp(&(b[0] - t).abs()))
            .unwrap()
    };
    let (a, b) = (nearest(from), nearest(to));
    let rate = (b[1] - a[1]) / (b[0] - a[0]);
    assert!(
        (horizon.engaged_power_w - rate).abs() < 1e-6 * rate,
        "{} against {rate}",
        horizon.engaged_power_w
    );
}

/// A cut frozen mid-way ([`FrozenMechanics`]) while its pick slides on the rock keeps
/// conducting its heat but makes no more: the pick's contacts of the last step, sliding, make
/// no friction heat, its tool–contact heat stays what the cut made, while the thermal steps go
/// on, the pick's temperatures change by conduction and the clock advances by Δt a step with the
/// particles standing still.
#[test]
fn a_frozen_cut_conducts_but_makes_no_more_friction_heat() {
    let file = SceneFile::load(Path::new("tests/scenes/small_pick_heat_2d.ron")).unwrap();
    let ready = ready(&file).unwrap();
    let steps = ready.steps / 2;
    let mut sim = ready.sim;
    let tool = sim.world.resource::<ToolOrder>().0[0];
    let sliding_work = |sim: &Simulation| -> f64 {
        let contacts = sim.world.get::<ToolContacts>(tool).unwrap();
        contacts
            .records
            .iter()
            .map(|r| r.record.friction_work)
            .sum()
    };
    for _ in 0..steps {
        sim.step();
    }
    for _ in 0..steps {
        if sliding_work(&sim) > 0.0 {
            break;
        }
        sim.step();
    }
    assert!(sliding_work(&sim) > 0.0, "the pick slides on the rock");
    let ledger = |sim: &Simulation| *sim.world.resource::<HeatLedger>();
    let tool_temperatures = |sim: &Simulation| {
        sim.world
            .get::<ToolThermal>(tool)
            .unwrap()
            .temperature
            .clone()
    };
    let (cut, hot) = (ledger(&sim), tool_temperatures(&sim));
    sim.world.insert_resource(FrozenMechanics);
    let (positions, clock) = (sim.particles().position.clone(), sim.clock());
    let frozen_steps = 10 * cut.interval;
    for _ in 0..frozen_steps {
        sim.step();
    }
    let frozen = ledger(&sim);
    assert_eq!(frozen.tool_contacts_j, cut.tool_contacts_j);
    assert_eq!(frozen.thermal_steps, cut.thermal_steps + 10);
    assert_ne!(tool_temperatures(&sim), hot, "the pick conducts");
    assert_eq!(sim.particles().position, positions);
    assert_eq!(sim.clock().step, clock.step + frozen_steps);
}
