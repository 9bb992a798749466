//! A physics added in one file on each side (docs/design.md's rolling resistance): its scene
//! section read with errors at their place, its plugin built, its history written as a CSV
//! file and its summary entry, with nothing else of the application touched.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use rockcut::physics::rolling_resistance::RollingSummary;
use rockcut::run::{run_scene, RunOptions};
use rockcut::scene::edit::{apply, Setting};
use rockcut::scene::setup::ready;
use rockcut::scene::SceneFile;

const SCENE: &str = include_str!("scenes/small_pick_2d.ron");
/// Into the cut: the pick meets the block after about 5 000 steps.
const STEPS: u64 = 10_000;

/// The small pick scene with `rolling_resistance` set to `section` (RON).
fn with_section(section: &str) -> String {
    let setting: Setting = format!("rolling_resistance={section}").parse().unwrap();
    apply(SCENE, &setting).unwrap()
}

fn parse(text: String) -> Result<SceneFile, rockcut::scene::SceneError> {
    SceneFile::parse(Path::new("rolling.ron"), text)
}

#[test]
fn the_section_adds_the_plugin_its_history_and_its_summary_entry() {
    let file = parse(with_section("(coefficient: 1.0e-9)")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out: dir.path().to_owned(),
        steps: Some(STEPS),
        ..RunOptions::default()
    };
    let summary = run_scene(&file, &opts, &AtomicBool::new(false)).unwrap();
    let entry = summary.physics.get::<RollingSummary>().expect("the entry");
    let dissipated = entry.dissipated_j;
    assert!(
        dissipated > 0.0,
        "the torque must act on spinning particles"
    );
    let json: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.path().join("summary.json")).unwrap()).unwrap();
    assert!(json["rolling_resistance"]["dissipated_j"].is_f64());
    let mut csv = csv::Reader::from_path(dir.path().join("rolling_resistance.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .records()
        .map(|r| r.unwrap().iter().map(|c| c.parse().unwrap()).collect())
        .collect();
    // force_interval 20: a row every 20 steps, the last at the run's last step.
    assert_eq!(rows.len() as u64, STEPS / 20);
    assert_eq!(rows.last().unwrap()[1], dissipated);
    assert!(
        rows.windows(2).all(|w| w[1][1] >= w[0][1]),
        "dissipation only grows"
    );
}

#[test]
fn without_the_section_there_is_no_rolling_resistance() {
    let file = parse(SCENE.to_owned()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let opts = RunOptions {
        out: dir.path().to_owned(),
        steps: Some(20),
        ..RunOptions::default()
    };
    let summary = run_scene(&file, &opts, &AtomicBool::new(false)).unwrap();
    let json = serde_json::to_value(&summary).unwrap();
    assert!(json["rolling_resistance"].is_null());
    assert!(!dir.path().join("rolling_resistance.csv").exists());
}

#[test]
fn its_state_is_declared_for_checkpoints() {
    let file = parse(with_section("(coefficient: 1.0e-9)")).unwrap();
    let sim = ready(&file).unwrap().sim;
    assert_eq!(sim.unregistered_types(), Vec::<String>::new());
}

#[test]
fn a_bad_section_is_refused_at_its_place() {
    let line_of =
        |text: &str, needle: &str| text.lines().position(|l| l.contains(needle)).unwrap() + 1;
    let text = with_section("(coefficient: -1.0)");
    let err = parse(text.clone()).unwrap_err();
    assert_eq!(err.line, line_of(&text, "coefficient"), "{err}");
    assert!(
        err.message.starts_with("rolling_resistance.coefficient"),
        "{err}"
    );
    let text = with_section("(coeficient: 1.0e-9)");
    let err = parse(text.clone()).unwrap_err();
    assert_eq!(err.line, line_of(&text, "coeficient"), "{err}");
    assert!(err.message.contains("coeficient"), "{err}");
    let twice = "    rolling_resistance: (coefficient: 1.0e-9),\n    rolling_resistance: (coefficient: 2.0e-9),\n    time:";
    let text = SCENE.replacen("    time:", twice, 1);
    let err = parse(text.clone()).unwrap_err();
    assert_eq!(err.line, line_of(&text, "2.0e-9"), "{err}");
    assert!(err.message.contains("twice"), "{err}");
}

#[test]
fn a_misspelt_section_is_named_with_the_physics_sections() {
    let text = SCENE.replacen(
        "    time:",
        "    rolling_resistence: (coefficient: 1.0e-9),\n    time:",
        1,
    );
    let err = parse(text).unwrap_err();
    assert!(err.message.contains("`rolling_resistance`"), "{err}");
    assert!(err.message.contains("`heat`"), "{err}");
}
