//! `rockcut study`: cases run as separate processes into their own folders, a deeper cut needs
//! more cutting force across the cases, a second run skips finished cases (and runs a case whose
//! value changed), and a study emitted for
//! Slurm, its cases run one by one as the array tasks would, collects to the same table.

use std::path::Path;
use std::process::Command;

const ROCKCUT: &str = env!("CARGO_BIN_EXE_rockcut");

fn rockcut(args: &[&str]) -> String {
    let out = Command::new(ROCKCUT).args(args).output().unwrap();
    assert!(
        out.status.success(),
        "rockcut {args:?}: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).unwrap()
}

/// study.csv as rows of cells, header first.
fn table(dir: &Path) -> Vec<Vec<String>> {
    let mut reader = csv::Reader::from_path(dir.join("study.csv")).unwrap();
    let mut rows = vec![reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_owned)
        .collect()];
    rows.extend(
        reader
            .records()
            .map(|r| r.unwrap().iter().map(str::to_owned).collect()),
    );
    rows
}

fn column(rows: &[Vec<String>], name: &str) -> Vec<String> {
    let k = rows[0].iter().position(|h| h == name).unwrap();
    rows[1..].iter().map(|r| r[k].clone()).collect()
}

const VARY: [&str; 4] = [
    "--vary",
    "tools.pick.position=(-0.001, 0.009, 0.0),(-0.001, 0.007, 0.0)",
    "--vary",
    "time.end=Seconds(8.0e-4)",
];

#[test]
fn a_study_runs_its_cases_skips_them_when_rerun_and_collects_a_slurm_study() {
    let root = tempfile::tempdir().unwrap();
    let local = root.path().join("local");
    let local_s = local.to_str().unwrap();
    let mut args = vec!["study", "tests/scenes/small_pick_2d.ron"];
    args.extend(VARY);
    args.extend(["--jobs", "2", "--threads", "1", "--out", local_s]);
    rockcut(&args);

    let rows = table(&local);
    assert_eq!(column(&rows, "status"), ["finished", "finished"]);
    assert_eq!(
        column(&rows, "tools.pick.position"),
        ["(-0.001, 0.009, 0.0)", "(-0.001, 0.007, 0.0)"]
    );
    let force: Vec<f64> = column(&rows, "mean_cutting_force_n")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert!(
        force[1] > 1.3 * force[0] && force[0] > 0.0,
        "a 3 mm deep cut needs more cutting force than a 1 mm one: {force:?}"
    );
    assert!(local.join("study_mean_cutting_force_n.png").is_file());

    let summary = local.join("case_001/summary.json");
    let written = std::fs::metadata(&summary).unwrap().modified().unwrap();
    let again = rockcut(&args);
    assert!(again.contains("2 of 2 cases already finished"), "{again}");
    assert_eq!(
        std::fs::metadata(&summary).unwrap().modified().unwrap(),
        written
    );
    // A changed value is a new case: it runs again, the unchanged one is kept.
    let changed: Vec<&str> = args
        .iter()
        .map(|a| {
            if *a == VARY[1] {
                "tools.pick.position=(-0.001, 0.009, 0.0),(-0.001, 0.0075, 0.0)"
            } else {
                a
            }
        })
        .collect();
    let rerun = rockcut(&changed);
    assert!(rerun.contains("1 of 2 cases already finished"), "{rerun}");
    assert_eq!(
        column(&table(&local), "tools.pick.position")[1],
        "(-0.001, 0.0075, 0.0)"
    );

    let cluster = root.path().join("cluster");
    let cluster_s = cluster.to_str().unwrap();
    let mut args = vec!["study", "tests/scenes/small_pick_2d.ron"];
    args.extend(VARY);
    args.extend([
        "--jobs",
        "2",
        "--threads",
        "1",
        "--out",
        cluster_s,
        "--emit-slurm",
    ]);
    rockcut(&args);
    let script = std::fs::read_to_string(cluster.join("study.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=0-1%2"), "{script}");
    let cases = std::fs::read_to_string(cluster.join("cases.txt")).unwrap();
    assert_eq!(cases.lines().count(), 2);
    // The array tasks, one after the other, as Slurm would run them.
    for task in 0..2 {
        let status = Command::new("bash")
            .arg(cluster.join("study.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", task.to_string())
            .env("ROCKCUT", ROCKCUT)
            .status()
            .unwrap();
        assert!(status.success(), "array task {task}");
    }
    rockcut(&["study", "--collect", cluster_s]);
    let collected = table(&cluster);
    for name in [
        "status",
        "tools.pick.position",
        "mean_cutting_force_n",
        "run_peak_cutting_force_n",
    ] {
        assert_eq!(column(&collected, name), column(&rows, name), "{name}");
    }
}

#[test]
fn a_study_refuses_a_field_the_scene_does_not_have_before_running_anything() {
    let root = tempfile::tempdir().unwrap();
    let out = root.path().join("s");
    let run = Command::new(ROCKCUT)
        .args([
            "study",
            "tests/scenes/small_pick_2d.ron",
            "--vary",
            "tools.chisel.friction=0.1,0.2",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success());
    assert!(
        err.contains("tools has no `chisel`") && err.contains("`pick`"),
        "{err}"
    );
    assert!(!out.exists(), "nothing was written");
}
