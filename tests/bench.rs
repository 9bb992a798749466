//! `rockcut bench` on a small scene with wear: it times the scene with and without its wear
//! section, splits each step by stage, and says what wear adds.

use std::process::Command;

#[test]
fn the_bench_times_a_wearing_scene_by_stage_and_against_the_sharp_tool() {
    let out = Command::new(env!("CARGO_BIN_EXE_rockcut"))
        .args([
            "bench",
            "--no-blocks",
            "--threads",
            "1",
            "--scene-steps",
            "300",
            "--scenes",
            "tests/scenes/small_pick_wear_2d.ron",
            "--json",
        ])
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stderr}");
    let rows: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    let rows = rows.as_array().unwrap();
    assert_eq!(rows.len(), 2, "with and without wear: {stdout}");
    let wears =
        |r: &serde_json::Value| r["physics"].as_array().unwrap().iter().any(|p| p == "wear");
    assert!(wears(&rows[0]) && !wears(&rows[1]), "{stdout}");
    for row in rows {
        let stages = row["stages"].as_array().unwrap();
        let total: f64 = stages
            .iter()
            .map(|s| s["ms_per_step"].as_f64().unwrap())
            .sum();
        // The stages add up to the steps they timed, less what runs between the marks of one
        // step and the next; the best batch is no slower than the mean.
        let (best, mean) = (
            row["ms_per_step"].as_f64().unwrap(),
            row["mean_ms_per_step"].as_f64().unwrap(),
        );
        assert!(
            total > 0.7 * mean && total < 1.05 * mean,
            "stages {total} ms against {mean} ms a step over the same steps"
        );
        assert!(
            best <= mean * (1.0 + 1e-9),
            "best batch {best} ms, mean {mean} ms"
        );
    }
    let reshape = |r: &serde_json::Value| {
        r["stages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["stage"] == "Reshape")
            .unwrap()["ms_per_step"]
            .as_f64()
            .unwrap()
    };
    // 300 steps hold reshapes (every 100 steps at the most).
    assert!(reshape(&rows[0]) > 0.0 && reshape(&rows[1]) < reshape(&rows[0]));
    assert!(
        stderr.contains("small_pick_wear_2d on 1 thread: wear adds"),
        "{stderr}"
    );
}
