//! The quick variants of the paper's four cutting scenes (sections 7–10) run to their end, and
//! what each is shipped to show holds: the tool does the work its cutting force implies along
//! its path, the pick's thrust and the disc's normal force have the right sign and size against
//! the cutting force, heat and wear concentrate at the contact zone, and the report of a run is
//! a page with its figures.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::OnceLock;

use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions, RunSummary};
use rockcut::scene::edit::Setting;
use rockcut::scene::SceneFile;

/// A finished run: its folder (kept for the test binary's life) and summary.
struct Run {
    dir: tempfile::TempDir,
    summary: RunSummary,
}

fn run(scene: &str) -> Run {
    run_for(scene, None)
}

/// The scene cut short at `end` (RON, e.g. `Seconds(0.002)`) when given: the 3D scenes' first
/// half holds what their tests check, at half the suite's time.
fn run_for(scene: &str, end: Option<&str>) -> Run {
    let settings: Vec<Setting> = end
        .map(|end| format!("time.end={end}").parse().unwrap())
        .into_iter()
        .collect();
    let path = format!("scenes/{scene}.ron");
    let file = SceneFile::load_with(Path::new(&path), &settings).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = RunOptions {
        out: dir.path().to_owned(),
        steps: None,
        rerun: RerunMode::Off,
        progress: false,
        ..RunOptions::default()
    };
    let summary = run_scene(&file, &options, &AtomicBool::new(false)).unwrap();
    assert!(summary.completed, "{scene} ran to its end");
    Run { dir, summary }
}

/// The roadheader run is shared by the heat-and-wear test and the report test.
fn roadheader() -> &'static Run {
    static RUN: OnceLock<Run> = OnceLock::new();
    RUN.get_or_init(|| run("roadheader_pick_wear_2d_quick"))
}

fn component(summary: &RunSummary, name: &str) -> f64 {
    summary.tools[0]
        .components
        .iter()
        .find(|c| c.component == name)
        .unwrap_or_else(|| panic!("a {name} component"))
        .run_mean_n
}

/// The tool's work on the rock against its mean cutting force times the distance its apex
/// travels (`speed` × the run's time): equal when the force is resolved along the motion.
fn assert_work_is_cutting_force_times_path(summary: &RunSummary, speed: f64) {
    let along_path = component(summary, "cutting") * speed * summary.simulated_time_s;
    let work = summary.tools[0].work_j;
    assert!(work > 0.0, "the tool does work on the rock: {work} J");
    let error = (along_path - work).abs() / work;
    assert!(
        error < 0.03,
        "mean cutting force × path {along_path:.4} J against the work {work:.4} J ({:.1} %)",
        100.0 * error
    );
}

/// A run's per-vertex wear map: body-frame positions and depths.
fn wear_map(dir: &Path, tool: &str) -> Vec<([f64; 3], f64)> {
    let text = std::fs::read_to_string(dir.join(format!("wear_depth_{tool}.csv"))).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            ([v[0], v[1], v[2]], v[3])
        })
        .collect()
}

fn distance_from_apex(p: [f64; 3]) -> f64 {
    (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
}

/// Where the deepest wear is: the body-frame point (the apex is the origin).
fn deepest_wear(dir: &Path, tool: &str) -> ([f64; 3], f64) {
    wear_map(dir, tool)
        .into_iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .expect("a wear map with vertices")
}

#[test]
fn lab_pick_2d_cuts_chips_with_its_cutting_force_along_the_arc() {
    let run = run("lab_pick_2d_quick");
    let s = &run.summary;
    // The rig's arm: 0.6 m at 16.6667 1/s.
    assert_work_is_cutting_force_times_path(s, 0.6 * 16.6667);
    assert!(
        component(s, "normal") > 0.0,
        "the rock pushes the pick away"
    );
    assert!(
        s.bonds_broken as f64 > 0.1 * s.bonds_initial as f64,
        "{} of {} bonds broken",
        s.bonds_broken,
        s.bonds_initial
    );
    assert!(s.fragments.count > 10 && s.specific_energy_j_per_m3.unwrap() > 0.0);
}

#[test]
fn roadheader_pick_heats_and_wears_at_the_contact_zone() {
    let run = roadheader();
    let heat = run
        .summary
        .physics
        .get::<rockcut::run::heat_output::HeatSummary>()
        .expect("heat on");
    assert!(
        heat.balance_error.abs() < 1e-9,
        "energy balance {}",
        heat.balance_error
    );
    let peak = heat.tool_peak_c.expect("a tool with a thermal body");
    assert!(peak > 20.5, "the pick warms: {peak} °C");
    // Paper Fig. 12c–d: the temperature and the wear are highest where the pick touches the
    // rock. The frictional heat enters at the carbide tip (the 12 mm next to the apex); the
    // wear is deepest in the front 20 mm that the rock and its chips rub (the steel just past
    // the tip wears faster than the hard carbide), and the shank does not wear.
    let hottest = heat.tools[0].hottest_node_m;
    assert!(
        distance_from_apex(hottest) < 0.012,
        "hottest node {hottest:?} m from the apex"
    );
    let wear = run
        .summary
        .physics
        .get::<rockcut::run::wear_summary::WearSummary>()
        .expect("wear on");
    assert!(wear.worn_volume_m3 > 0.0);
    let (at, depth) = deepest_wear(run.dir.path(), "pick");
    assert!(
        depth > 0.0 && distance_from_apex(at) < 0.02,
        "deepest wear {depth} m at {at:?}"
    );
    let shank_wear = wear_map(run.dir.path(), "pick")
        .into_iter()
        .filter(|(p, _)| distance_from_apex(*p) > 0.03)
        .map(|(_, d)| d)
        .fold(0.0, f64::max);
    assert_eq!(
        shank_wear, 0.0,
        "the shank, 30 mm and more from the apex, does not wear"
    );
    // Five minutes of cutting on the head (heat.horizon): after one minute the pick has risen
    // several times more above the rock's 20 °C than in the 20 ms cut, it is still rising at
    // 300 s, its balance is closed, and the carbide softened a little. (The rise is compared as
    // a ratio: this 485-particle cut's tool heat varies five-fold with a 0.2 % change of Δt,
    // docs/heat.md, and both rises scale with it.)
    let horizon = &heat.horizon[0];
    let at_60 = horizon.peak_at_60_s_c.expect("the horizon reaches 60 s");
    let at_300 = horizon.peak_at_300_s_c.expect("the horizon reaches 300 s");
    let rise = |t: f64| t - 20.0;
    assert!(
        rise(at_60) > 3.0 * rise(peak) && at_300 > at_60,
        "{peak}, {at_60}, {at_300} °C"
    );
    assert!(horizon.heat_out_j > 0.0 && horizon.heat_out_j < horizon.heat_in_j);
    let hot = horizon.wear.expect("the worn pick's rate at temperature");
    assert!(hot.operating_temperature_c > hot.cut_temperature_c);
    assert!(hot.softening_factor > 1.0 && hot.softening_factor < 2.0);
}

#[test]
fn lab_pick_3d_gives_three_force_components_and_wears_its_copper_tip() {
    // 2 ms: the apex in the block for 15 mm of its arc.
    let run = run_for("lab_pick_3d_quick", Some("Seconds(0.002)"));
    let s = &run.summary;
    assert_work_is_cutting_force_times_path(s, 0.6 * 16.6667);
    let (cutting, normal, side) = (
        component(s, "cutting"),
        component(s, "normal"),
        component(s, "side"),
    );
    assert!(normal > 0.0, "thrust {normal} N");
    // The pick cuts mid-width of a symmetric block: the side force averages out.
    assert!(
        side.abs() < 0.25 * cutting,
        "side {side} N against cutting {cutting} N"
    );
    let (at, depth) = deepest_wear(run.dir.path(), "pick");
    assert!(
        depth > 0.0 && distance_from_apex(at) < 0.012,
        "the copper tip (12 mm) wears: {depth} m at {at:?}"
    );
}

#[test]
fn disc_cutter_normal_force_exceeds_its_rolling_force() {
    // 2 ms: the disc rolls 20 mm of its 40.
    let run = run_for("disc_linear_cut_3d_quick", Some("Seconds(0.002)"));
    let s = &run.summary;
    let (rolling, normal) = (component(s, "rolling"), component(s, "normal"));
    // A disc cutter's rolling force is a fraction of its normal force (Rostami's CSM model:
    // the ratio is tan(φ/2) for a contact angle φ, about 0.1–0.2 at 5 mm penetration).
    assert!(
        rolling > 0.0 && normal > 2.0 * rolling,
        "normal {normal} N, rolling {rolling} N"
    );
    assert!(s.bonds_broken > 0);
}

/// The first browser found on PATH.
fn chromium() -> PathBuf {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::var_os("PATH").and_then(|paths| {
                std::env::split_paths(&paths)
                    .map(|d| d.join(name))
                    .find(|p| p.is_file())
            })
        })
        .expect("a headless browser: install Debian's chromium (`apt-get install chromium`); `bash .ci/test` does")
}

#[test]
fn report_renders_in_a_browser_with_its_figures() {
    let run = roadheader();
    let report = rockcut::view::report::write_report(run.dir.path(), None).unwrap();
    let html = std::fs::read_to_string(&report).unwrap();
    for section in [
        "Tool forces",
        "Temperatures",
        "Wear",
        "Fragments",
        "The rock at the end",
    ] {
        assert!(
            html.contains(&format!("<h2>{section}</h2>")),
            "no {section} section"
        );
    }
    assert!(
        html.contains("550–800 °C"),
        "the reference temperature range is shown"
    );
    let summary: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(run.dir.path().join("summary.json")).unwrap(),
    )
    .unwrap();
    let error = &summary["tools"][0]["components"][0]["steady"]["mean_standard_error_n"];
    assert_eq!(
        html.contains(" ± "),
        error.is_number(),
        "a steady mean is shown with its standard error where it has one: {error}"
    );
    for external in ["src=\"http", "href=\"http", "url(", "<script"] {
        assert!(!html.contains(external), "self-contained: no {external}");
    }

    let shot = run.dir.path().join("report.png");
    let status = std::process::Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--hide-scrollbars",
        ])
        .arg("--window-size=1100,2400")
        .arg(format!("--screenshot={}", shot.display()))
        .arg(format!(
            "file://{}",
            std::fs::canonicalize(&report).unwrap().display()
        ))
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut pixels = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut pixels).unwrap();
    let channels = info.color_type.samples();
    let px: Vec<&[u8]> = pixels[..info.buffer_size()].chunks(channels).collect();
    let inked = px
        .iter()
        .filter(|p| p[..3].iter().any(|&c| c < 200))
        .count();
    // The plots' blue lines (31, 119, 180) are drawn.
    let blue = px
        .iter()
        .filter(|p| p[0].abs_diff(31) < 30 && p[1].abs_diff(119) < 30 && p[2].abs_diff(180) < 30)
        .count();
    assert!(
        inked as f64 > 0.02 * px.len() as f64 && blue > 200,
        "the screenshot is blank: {inked} inked and {blue} blue of {} pixels",
        px.len()
    );
}
