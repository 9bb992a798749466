//! Small pick and disc cuts: bonds break along the tool's path, forces have the right sign,
//! and the run writes the tool's force histories, work and fragments.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use glam::DVec3;
use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions};
use rockcut::scene::setup::prepare;
use rockcut::scene::SceneFile;
use rockcut_systems::Simulation;

/// Runs a scene and returns the initial positions, the simulation at the end, and the steps.
fn cut(scene: &str) -> (Vec<DVec3>, Simulation) {
    let file = SceneFile::load(Path::new(scene)).unwrap();
    let prepared = prepare(&file).unwrap();
    let steps = prepared.steps;
    let mut sim = Simulation::new(prepared.setup);
    let start = sim.particles().position.clone();
    for _ in 0..steps {
        sim.step();
    }
    (start, sim)
}

/// The share of broken bonds whose initial midpoint lies in `zone`.
fn broken_share_in(
    start: &[DVec3],
    sim: &Simulation,
    zone: impl Fn(DVec3) -> bool,
) -> (usize, f64) {
    let broken: Vec<_> = sim.bonds().list.iter().filter(|b| !b.intact).collect();
    let inside = broken
        .iter()
        .filter(|b| zone(0.5 * (start[b.i as usize] + start[b.j as usize])))
        .count();
    (broken.len(), inside as f64 / broken.len().max(1) as f64)
}

#[test]
fn a_3d_pick_breaks_bonds_along_its_path_and_is_resisted() {
    // 16 × 8 × 8 mm block, apex 2 mm deep at z = 4 mm, moving +x.
    let (start, sim) = cut("tests/scenes/small_pick_3d.ron");
    let (broken, share) =
        broken_share_in(&start, &sim, |m| m.y > 0.003 && (m.z - 0.004).abs() < 0.004);
    assert!(broken > 100, "{broken} bonds broke");
    assert!(
        share > 0.8,
        "only {:.0} % of the broken bonds lie along the cut",
        100.0 * share
    );
    let (_, _, load) = sim.tools()[0];
    // Work done on the rock is positive: the tool pushes the rock the way it moves.
    assert!(load.work > 0.0);
}

#[test]
fn a_rolling_disc_breaks_bonds_under_its_edge() {
    // 20 × 10 × 8 mm block, disc edge 1.5 mm deep at z = 4 mm. The zone under the disc (upper
    // half, middle 6 mm) holds 3/8 of the block; damage concentrates there at least 1.5 times
    // more than if it were spread evenly.
    let (start, sim) = cut("tests/scenes/small_disc_3d.ron");
    let (broken, share) =
        broken_share_in(&start, &sim, |m| m.y > 0.005 && (m.z - 0.004).abs() < 0.003);
    assert!(broken > 100, "{broken} bonds broke");
    assert!(
        share > 1.5 * 3.0 / 8.0,
        "only {:.0} % of the broken bonds lie under the disc",
        100.0 * share
    );
    let (tool, _, load) = sim.tools()[0];
    assert!(load.work > 0.0);
    // The disc spun one way all along: ω = v/R about −z.
    assert!((tool.motion.axis - DVec3::new(0.0, 0.0, -1.0)).length() < 1e-12);
    assert!((tool.motion.omega - 10.0 / 0.02).abs() < 1e-9);
}

#[test]
fn a_2d_pick_cut_writes_forces_in_the_tool_frame_work_and_fragments() {
    let out = tempfile::tempdir().unwrap();
    let file = SceneFile::load(Path::new("tests/scenes/small_pick_2d.ron")).unwrap();
    let opts = RunOptions {
        out: out.path().to_owned(),
        steps: None,
        rerun: RerunMode::Off,
        progress: false,
        ..RunOptions::default()
    };
    let summary = run_scene(&file, &opts, &AtomicBool::new(false)).unwrap();
    let frame = std::fs::read_to_string(out.path().join("forces_pick_tool_frame.csv")).unwrap();
    assert!(frame.starts_with("t,cutting,normal,side,travel_m,contacts\n"));
    let global = std::fs::read_to_string(out.path().join("forces_pick.csv")).unwrap();
    assert!(global.starts_with("t,fx,fy,fz,mx,my,mz\n"));
    assert_eq!(frame.lines().count(), global.lines().count());
    let tool = &summary.tools[0];
    let [cutting, normal, side] = [0, 1, 2].map(|k| &tool.components[k]);
    assert_eq!(
        (cutting.component.as_str(), normal.component.as_str()),
        ("cutting", "normal")
    );
    // The rock resists the cut (+cutting) and pushes the pick off the surface (+normal); in 2D
    // there is no side force.
    let steady = |c: &rockcut::run::output::ComponentStats| c.steady.clone().expect("a steady cut");
    assert!(steady(cutting).mean_n > 0.0 && steady(normal).mean_n > 0.0);
    assert!(cutting.run_peak_n > cutting.run_mean_n && steady(cutting).std_n > 0.0);
    assert!(steady(cutting).p95_n >= steady(cutting).p50_n);
    assert!(steady(cutting).lowpass_peak_n <= steady(cutting).peak_n);
    assert_eq!(side.run_peak_n, 0.0);
    // With the pick moving along x, the frame's cutting force is the global −fx.
    let last: Vec<f64> = global
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    let last_frame: Vec<f64> = frame
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert!((last_frame[1] + last[1]).abs() <= 1e-9 * last[1].abs().max(1.0));
    assert!(tool.work_j > 0.0 && summary.cutting_work_j == tool.work_j);
    assert!(summary.fragments.count > 0 && summary.fragments.detached_rock_volume_m3 > 0.0);
    let energy = summary.specific_energy_j_per_m3.expect("rock was detached");
    assert!(
        (energy - tool.work_j / summary.fragments.detached_rock_volume_m3).abs() < 1e-6 * energy
    );
}
