//! The thermal model in small 2D and 3D pick cuts: the energy balance closes, the heat comes
//! from the tool's work, the tool heats where it touches the rock, the outputs are written, and
//! the temperatures do not depend on the thread count.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions};
use rockcut::scene::heat_section::heat_plugin;
use rockcut::scene::setup::prepare;
use rockcut::scene::SceneFile;
use rockcut_systems::heat::{Thermal, ToolThermal};
use rockcut_systems::tools::ToolOrder;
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
        let heat = summary.heat.expect("the scene has a heat section");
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
        assert!(csv.starts_with("t,peak_c,mean_c,contact_peak_c\n"));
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
        let prepared = prepare(&file).unwrap();
        let steps = prepared.steps / 2;
        let mut sim = Simulation::new(prepared.setup);
        let heat = heat_plugin(&file, &sim).unwrap().unwrap();
        sim.add_physics(heat);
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
