//! Small bonded blocks crushed between platens (2D discs and 3D spheres): the end-to-end run,
//! its outputs and its Rerun recording.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions, RunSummary};
use rockcut::scene::SceneFile;
use rockcut::view::recording::read_summary;

fn run(scene: &str, rerun: RerunMode, out: &Path) -> RunSummary {
    let file = SceneFile::load(Path::new(scene)).expect("scene loads");
    let opts = RunOptions {
        out: out.to_owned(),
        steps: None,
        rerun,
        progress: false,
        ..RunOptions::default()
    };
    run_scene(&file, &opts, &AtomicBool::new(false)).expect("run succeeds")
}

fn forces(csv: &Path) -> Vec<[f64; 7]> {
    let text = std::fs::read_to_string(csv).expect("csv exists");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,fx,fy,fz,mx,my,mz"));
    lines
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|c| c.parse().expect("number")).collect();
            v.try_into().expect("7 columns")
        })
        .collect()
}

/// The block loads up elastically, fails (many bonds break, the platen force drops well below
/// its peak) and the two platens carry opposite forces along the loading axis.
fn assert_block_fractures(summary: &RunSummary, out: &Path) {
    assert!(summary.completed);
    let broken = summary.bonds_broken as f64 / summary.bonds_initial as f64;
    assert!(
        broken > 0.05,
        "only {:.1} % of the bonds broke",
        100.0 * broken
    );
    let bottom = forces(&out.join("forces_bottom.csv"));
    let top = forces(&out.join("forces_top.csv"));
    assert_eq!(bottom.len(), top.len());
    assert_eq!(bottom.len() as u64, summary.steps / 10);
    // The particles push the bottom platen down (−y) and the top one up (+y).
    let peak_index = (0..bottom.len())
        .max_by(|&a, &b| (-bottom[a][2]).total_cmp(&-bottom[b][2]))
        .unwrap();
    let peak = -bottom[peak_index][2];
    assert!(peak > 0.0 && top[peak_index][2] > 0.0);
    // Quasi-static enough that the two platens see nearly the same load at the peak.
    let imbalance = (top[peak_index][2] + bottom[peak_index][2]).abs() / peak;
    assert!(
        imbalance < 0.25,
        "platen forces differ by {:.0} %",
        100.0 * imbalance
    );
    // The peak comes before the end, and the residual strength is far below it.
    assert!(peak_index < bottom.len() * 3 / 4, "no post-peak softening");
    let last = -bottom.last().unwrap()[2];
    assert!(last < 0.6 * peak, "final force {last:e} vs peak {peak:e}");
    // The summary agrees with the CSV.
    let s = summary.walls.iter().find(|w| w.name == "bottom").unwrap();
    assert!((s.peak_normal_force_n - peak).abs() <= 1e-9 * peak);
    // No temporary file is left behind.
    for entry in std::fs::read_dir(out).unwrap() {
        let name = entry.unwrap().file_name().into_string().unwrap();
        assert!(!name.ends_with(".partial"), "left over: {name}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    for key in [
        "particles",
        "bonds_initial",
        "bonds_broken",
        "dt_s",
        "steps",
        "wall_seconds",
        "particle_steps_per_s",
        "walls",
    ] {
        assert!(json.get(key).is_some(), "summary.json lacks {key}");
    }
}

#[test]
fn small_2d_block_breaks_under_compression_and_is_recorded() {
    let out = tempfile::tempdir().unwrap();
    let summary = run(
        "tests/scenes/small_compression_2d.ron",
        RerunMode::Save,
        out.path(),
    );
    assert_block_fractures(&summary, out.path());

    // Read the recording back: every stream is there, on both timelines, for every frame.
    let rec = read_summary(&out.path().join("recording.rrd")).expect("recording reads");
    let frames = (summary.steps / 500 + 1) as usize; // every 500 steps, plus the initial state
    for entity in [
        "particles",
        "broken_bonds",
        "walls/bottom",
        "walls/top",
        "forces/top/fy",
    ] {
        assert_eq!(
            rec.entities.get(entity),
            Some(&frames),
            "rows of {entity}: {:?}",
            rec.entities
        );
    }
    assert!(rec.timelines.contains("step") && rec.timelines.contains("sim_time"));
    assert_eq!(rec.last_particle_count, Some(summary.particles));
    assert_eq!(rec.last_step, Some((summary.steps / 500 * 500) as i64));
}

#[test]
fn small_3d_block_breaks_under_compression() {
    let out = tempfile::tempdir().unwrap();
    let summary = run(
        "tests/scenes/small_compression_3d.ron",
        RerunMode::Off,
        out.path(),
    );
    assert_block_fractures(&summary, out.path());
    assert!(!out.path().join("recording.rrd").exists());
}

#[test]
fn a_stopped_run_still_writes_complete_outputs() {
    let out = tempfile::tempdir().unwrap();
    let file = SceneFile::load(Path::new("tests/scenes/small_compression_2d.ron")).unwrap();
    let opts = RunOptions {
        out: out.path().to_owned(),
        steps: None,
        rerun: RerunMode::Off,
        progress: false,
        ..RunOptions::default()
    };
    // As if Ctrl-C came before the first step.
    let summary = run_scene(&file, &opts, &AtomicBool::new(true)).unwrap();
    assert!(!summary.completed);
    assert_eq!(summary.steps, 0);
    // Nothing has been cut: no rock is detached, though a packing may hold unbonded particles.
    assert_eq!(summary.fragments.count, 0);
    assert_eq!(summary.fragments.detached_rock_volume_m3, 0.0);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(json["completed"], false);
}

#[test]
fn connecting_to_no_viewer_fails_fast_with_a_fix() {
    // A port nothing listens on: bind one, then let it go.
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let out = tempfile::tempdir().unwrap();
    let file = SceneFile::load(Path::new("tests/scenes/small_compression_2d.ron")).unwrap();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let opts = RunOptions {
        out: out.path().to_owned(),
        steps: None,
        rerun: RerunMode::Connect(url.clone()),
        progress: false,
        ..RunOptions::default()
    };
    let err = run_scene(&file, &opts, &AtomicBool::new(false))
        .unwrap_err()
        .to_string();
    assert!(err.contains(&url) && err.contains("--rerun save"), "{err}");
}
