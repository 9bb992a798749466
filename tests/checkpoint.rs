//! Checkpoint and resume: a restored simulation steps exactly as the original, a run killed
//! with SIGKILL and resumed ends bit for bit as an uninterrupted one (on another thread count),
//! every component and resource is declared, and a foreign checkpoint is refused.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use rockcut::run::checkpoint_file::{CheckpointFile, CHECKPOINT_NAME};
use rockcut::scene::edit::Setting;
use rockcut::scene::setup::ready;
use rockcut::scene::SceneFile;
use rockcut_systems::Simulation;

/// The pick scenes cut at 1–2 m/s; at 10 m/s a few thousand steps already break bonds.
const FAST: &str = "tools.pick.motion.velocity=(10.0, 0.0, 0.0)";

fn simulation(scene: &str, settings: &[&str]) -> Simulation {
    let settings: Vec<Setting> = settings.iter().map(|s| s.parse().unwrap()).collect();
    let file = SceneFile::load_with(Path::new(scene), &settings).unwrap();
    ready(&file).unwrap().sim
}

fn steps(sim: &mut Simulation, n: u64) {
    for _ in 0..n {
        sim.step();
    }
}

/// Steps a scene `total` steps, and a copy restored from its checkpoint at step `at`: both end in
/// the same state, every saved byte equal.
fn restored_steps_alike(scene: &str, settings: &[&str], at: u64, total: u64) {
    let mut original = simulation(scene, settings);
    assert_eq!(
        original.unregistered_types(),
        Vec::<String>::new(),
        "{scene}: state no physics declared saved or rebuilt"
    );
    steps(&mut original, at);
    let saved = original.checkpoint().unwrap();
    steps(&mut original, total - at);

    let mut resumed = simulation(scene, settings);
    resumed.restore(&saved).unwrap();
    assert_eq!(resumed.clock().step, at);
    steps(&mut resumed, total - at);
    assert!(
        original.bonds().broken_count() > 0,
        "{scene}: the tool must be cutting for the test to mean something"
    );
    assert!(
        original.checkpoint().unwrap() == resumed.checkpoint().unwrap(),
        "{scene}: the resumed state differs from the uninterrupted one"
    );
}

#[test]
fn a_restored_2d_cut_with_heat_and_wear_steps_as_the_original() {
    restored_steps_alike("scenes/pick_cut_2d.ron", &[FAST], 6_000, 9_000);
}

#[test]
fn a_restored_2d_cut_with_an_element_tool_steps_as_the_original() {
    restored_steps_alike("tests/scenes/small_pick_elements_2d.ron", &[], 3_000, 5_000);
}

#[test]
fn a_restored_3d_cut_with_heat_and_wear_steps_as_the_original() {
    restored_steps_alike(
        "scenes/pick_cut_3d.ron",
        &["tools.pick.position=(-0.0008, 0.024, 0.015)", FAST],
        1_500,
        2_500,
    );
}

#[test]
fn a_checkpoint_of_another_scene_is_refused() {
    let mut a = simulation("scenes/pick_cut_2d.ron", &[]);
    let saved = a.checkpoint().unwrap();
    let mut b = simulation("scenes/pick_cut_3d.ron", &[]);
    let err = b.restore(&saved).unwrap_err().to_string();
    assert!(err.contains("another scene"), "{err}");
}

fn rockcut(args: &[&str]) -> Command {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_rockcut"));
    cmd.args(args).stdout(Stdio::null()).stderr(Stdio::piped());
    cmd
}

fn run_ok(args: &[&str]) {
    let out = rockcut(args).output().unwrap();
    assert!(
        out.status.success(),
        "rockcut {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// The run's outputs that must not depend on how it was run: its CSVs, its state digest and its
/// tools' summaries.
fn results(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "csv"))
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read(&p).unwrap())
        })
        .collect();
    files.sort();
    let s = summary(dir);
    files.push(("digest".into(), s["state_digest"].to_string().into_bytes()));
    files.push(("steps".into(), s["steps"].to_string().into_bytes()));
    // The steady-cut figures come from the histories, which a resume reads back from the CSVs.
    files.push(("tools".into(), s["tools"].to_string().into_bytes()));
    files
}

/// Runs a scene uninterrupted on one thread, and again on two threads killed (SIGKILL) after
/// its first checkpoint and resumed from another folder: the outputs are the same bytes.
fn killed_and_resumed_run_ends_alike(scene: &str, settings: &[&str], steps: u64) {
    let root = tempfile::tempdir().unwrap();
    let (whole, cut): (PathBuf, PathBuf) = (root.path().join("whole"), root.path().join("cut"));
    let steps = steps.to_string();
    let mut args = vec!["run", scene, "--quiet", "--steps", &steps];
    for s in settings {
        args.extend(["--set", s]);
    }
    let whole_args = [
        &args[..],
        &["--threads", "1", "--out", whole.to_str().unwrap()],
    ]
    .concat();
    run_ok(&whole_args);

    let every = format!("{}steps", steps.parse::<u64>().unwrap() / 4);
    let cut_args = [
        &args[..],
        &["--threads", "2", "--checkpoint-every", &every],
        &["--out", cut.to_str().unwrap()],
    ]
    .concat();
    let mut child = rockcut(&cut_args).spawn().unwrap();
    let started = Instant::now();
    while !cut.join(CHECKPOINT_NAME).exists() {
        assert!(
            child.try_wait().unwrap().is_none(),
            "{scene}: the run ended before its first checkpoint"
        );
        assert!(
            started.elapsed() < Duration::from_secs(300),
            "no checkpoint"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    assert!(
        child.try_wait().unwrap().is_none(),
        "{scene}: the run finished before it could be killed; give it more steps"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let killed = summary(&cut);
    assert_eq!(
        killed["completed"], false,
        "a killed run is marked incomplete"
    );
    assert_eq!(killed["status"], "running");

    // Resumed from another folder: the scene's material files are still found.
    let resume = rockcut(&["resume", cut.to_str().unwrap(), "--quiet"])
        .current_dir(root.path())
        .output()
        .unwrap();
    assert!(
        resume.status.success(),
        "{scene}: resume from another folder: {}",
        String::from_utf8_lossy(&resume.stderr)
    );
    let resumed = summary(&cut);
    assert_eq!(resumed["completed"], true);
    assert!(resumed["resumed_from_step"].as_u64().unwrap() > 0);
    assert!(
        !cut.join(CHECKPOINT_NAME).exists(),
        "a finished run keeps no checkpoint"
    );
    let (a, b) = (results(&whole), results(&cut));
    assert_eq!(
        a.iter().map(|(n, _)| n).collect::<Vec<_>>(),
        b.iter().map(|(n, _)| n).collect::<Vec<_>>()
    );
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{scene}: {name} differs after the kill and resume");
    }
}

#[test]
fn a_killed_2d_cut_resumes_to_the_uninterrupted_result() {
    killed_and_resumed_run_ends_alike("scenes/pick_cut_2d.ron", &[FAST], 24_000);
}

#[test]
fn a_killed_3d_cut_resumes_to_the_uninterrupted_result() {
    killed_and_resumed_run_ends_alike(
        "scenes/pick_cut_3d.ron",
        &["tools.pick.position=(-0.0008, 0.024, 0.015)", FAST],
        3_000,
    );
}

#[test]
fn a_checkpoint_of_another_format_is_refused_with_what_to_do() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    run_ok(&[
        "run",
        "scenes/pick_cut_2d.ron",
        "--quiet",
        "--steps",
        "400",
        "--checkpoint-every",
        "200steps",
        "--out",
        out.to_str().unwrap(),
    ]);
    // A finished run keeps no checkpoint, and resume says it is complete.
    let done = rockcut(&["resume", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&done.stderr).contains("the run is complete"));

    let file = CheckpointFile {
        scene_path: "scenes/pick_cut_2d.ron".into(),
        scene_text: String::new(),
        step: 1,
        steps: 2,
        rerun: rockcut::run::RerunMode::Off,
        checkpoint_every: None,
        vtk_every: None,
        vtk_frames: Vec::new(),
        wall_seconds: 0.0,
        state: Vec::new(),
    };
    file.write(&out).unwrap();
    let path = out.join(CHECKPOINT_NAME);
    let mut bytes = std::fs::read(&path).unwrap();
    let format_at = b"rockcut checkpoint\n".len();
    assert_eq!(
        bytes[format_at],
        rockcut::run::checkpoint_file::CHECKPOINT_FORMAT as u8
    );
    bytes[format_at] += 1;
    std::fs::write(&path, bytes).unwrap();
    let refused = rockcut(&["resume", out.to_str().unwrap()])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&refused.stderr);
    assert!(!refused.status.success());
    let format = rockcut::run::checkpoint_file::CHECKPOINT_FORMAT;
    assert!(
        err.contains(&format!("checkpoint format {}", format + 1))
            && err.contains(&format!("reads format {format}")),
        "{err}"
    );
}

#[test]
fn state_that_no_physics_declared_is_named() {
    #[derive(bevy_ecs::prelude::Resource)]
    struct Forgotten;
    let mut sim = simulation("scenes/pick_cut_2d.ron", &[]);
    sim.world.insert_resource(Forgotten);
    assert_eq!(
        sim.unregistered_types(),
        vec![std::any::type_name::<Forgotten>().to_owned()]
    );
}
