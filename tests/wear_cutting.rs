//! Wear in small pick cuts. 2D: the outputs are written, the volume the pick loses is the
//! volume worn, and the worn pick needs a higher thrust than the sharp one on the same cut. 3D:
//! a pick worn hard through a whole cut keeps a sound mesh and the rock out of it.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use rockcut::run::RerunMode;
use rockcut::run::{run_scene, RunOptions, RunSummary};
use rockcut::scene::setup::ready;
use rockcut::scene::SceneFile;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::ToolFacets;
use rockcut_systems::wear::{self_intersections, ToolWear};

fn run(file: &SceneFile, out: &Path) -> RunSummary {
    let options = RunOptions {
        out: out.to_owned(),
        steps: None,
        rerun: RerunMode::Off,
        progress: false,
        ..RunOptions::default()
    };
    run_scene(file, &options, &AtomicBool::new(false)).unwrap()
}

/// The mean thrust: the force component normal to the cutting direction (N/m).
fn thrust(summary: &RunSummary) -> f64 {
    summary.tools[0]
        .components
        .iter()
        .find(|c| c.component == "normal")
        .expect("a normal component")
        .run_mean_n
}

/// The wear scene without wear and with its pick replaced by the closed polyline in
/// `worn_csv` (body frame, x_m,y_m rows), lowered so that it cuts as deep as the sharp pick;
/// with `None` the sharp pick.
fn cut_without_wear(worn_csv: Option<&str>) -> SceneFile {
    let wearing = include_str!("scenes/small_pick_wear_2d.ron");
    let base = &wearing[..wearing.find("    wear: (").unwrap()];
    let base = format!("{base})\n");
    let path = Path::new("tests/scenes/worn_pick.ron");
    let Some(worn_csv) = worn_csv else {
        return SceneFile::parse(path, base).unwrap();
    };
    let worn: Vec<(f64, f64)> = worn_csv
        .lines()
        .skip(1)
        .map(|l| {
            let (x, y) = l.split_once(',').unwrap();
            (x.parse().unwrap(), y.parse().unwrap())
        })
        .collect();
    // The same cut: the worn pick's lowest point as deep as the sharp pick's apex region.
    let lowest = |pts: &mut dyn Iterator<Item = f64>| pts.fold(f64::INFINITY, f64::min);
    let sharp = sharp_section();
    let lift =
        lowest(&mut sharp.vertices.iter().map(|v| v.y)) - lowest(&mut worn.iter().map(|p| p.1));
    let points: Vec<String> = worn
        .iter()
        .map(|(x, y)| format!("({x:e}, {:e}, 0.0)", y + lift))
        .collect();
    let start = base.find("shape: Pick(").unwrap();
    let end =
        start + base[start..].find("attack_deg: 50.0),").unwrap() + "attack_deg: 50.0),".len();
    let text = format!(
        "{}shape: Polyline(points: [{}]),{}",
        &base[..start],
        points.join(", "),
        &base[end..]
    );
    SceneFile::parse(path, text).unwrap()
}

/// The scene's pick section (tests/scenes/small_pick_wear_2d.ron).
fn sharp_section() -> rockcut_systems::tool_geometry::ToolSurface {
    rockcut::scene::tool_shapes::Pick {
        tip_radius: 1.0e-3,
        cone_angle_deg: 80.0,
        tip_length: 6.0e-3,
        body_diameter: 0.01,
        body_length: 0.01,
        attack_deg: 50.0,
        tilt_deg: 0.0,
        segments: 24,
    }
    .section()
    .unwrap()
}

#[test]
fn a_worn_pick_needs_a_higher_thrust_than_a_sharp_one() {
    let wear_out = tempfile::tempdir().unwrap();
    let worn_file = SceneFile::load(Path::new("tests/scenes/small_pick_wear_2d.ron")).unwrap();
    let worn = run(&worn_file, wear_out.path());
    let wear = worn.wear.as_ref().expect("the scene wears");
    let tool = &wear.tools[0];
    assert!(tool.max_depth_m > 0.1e-3, "the tip wore: {tool:?}");
    assert!(
        tool.removed_volume_m3 > 0.5 * tool.worn_volume_m3,
        "{tool:?}"
    );
    let settled = tool.worn_volume_m3 - tool.pending_volume_m3;
    assert!(
        (tool.removed_volume_m3 - settled).abs() <= 1e-9 * tool.worn_volume_m3,
        "volume lost = worn − pending: {tool:?}"
    );
    assert_eq!(tool.undone_reshapes, 0, "{tool:?}");
    assert!(worn.heat.as_ref().unwrap().balance_error < 1e-4);
    for name in [
        "wear_pick.csv",
        "wear_pick.png",
        "worn_pick.obj",
        "worn_pick.csv",
        "wear_profile_pick.png",
    ] {
        assert!(wear_out.path().join(name).exists(), "{name} written");
    }
    let section = std::fs::read_to_string(wear_out.path().join("worn_pick.csv")).unwrap();
    let sharp_out = tempfile::tempdir().unwrap();
    let sharp = run(&cut_without_wear(None), sharp_out.path());
    let blunt_out = tempfile::tempdir().unwrap();
    let blunt = run(&cut_without_wear(Some(&section)), blunt_out.path());
    let (sharp_thrust, blunt_thrust) = (thrust(&sharp), thrust(&blunt));
    assert!(
        blunt_thrust > 1.1 * sharp_thrust,
        "the worn pick pushes harder: {blunt_thrust:.0} N/m against {sharp_thrust:.0} N/m"
    );
    eprintln!("thrust: sharp {sharp_thrust:.0} N/m, worn {blunt_thrust:.0} N/m");
}

#[test]
fn wear_section_errors_name_the_place_and_the_fix() {
    let good = include_str!("scenes/small_pick_wear_2d.ron");
    let error = |from: &str, to: &str| {
        assert!(good.contains(from), "{from}");
        let text = good.replace(from, to);
        let path = Path::new("tests/scenes/bad_wear.ron");
        match SceneFile::parse(path, text) {
            Ok(_) => panic!("{to} was accepted"),
            Err(e) => e.to_string(),
        }
    };
    let e = error(
        "wear: (acceleration: 1.0e4)",
        "wear: (acceleration: 1.0e4, reshape: (interval: 0))",
    );
    assert!(
        e.contains("bad_wear.ron") && e.contains("interval = 0") && e.contains("100"),
        "{e}"
    );
    let e = error(
        "wear: (acceleration: 1.0e4)",
        "wear: (acceleration: 1.0e4, tools: { \"drill\": (material: \"x.ron\") })",
    );
    assert!(
        e.contains("\"drill\"") && e.contains("use one of the tools' names"),
        "{e}"
    );
    let e = error("wear: (acceleration: 1.0e4)", "wear: (acceleration: -1.0)");
    assert!(e.contains("greater than 0"), "{e}");
}

/// The wear of `sim`'s only tool: its state and its surface.
fn tool_wear(sim: &rockcut_systems::Simulation) -> (&ToolWear, &ToolFacets) {
    let e = sim.world.resource::<rockcut_systems::tools::ToolOrder>().0[0];
    let entity = sim.world.entity(e);
    (
        entity.get::<ToolWear>().unwrap(),
        entity.get::<ToolFacets>().unwrap(),
    )
}

#[test]
fn a_3d_pick_worn_through_a_whole_cut_keeps_a_sound_mesh() {
    // small_pick_3d with a copper pick worn a thousand times faster than real: its 1 mm tip
    // recedes by about a fifth of its radius in the 1 ms cut (0.22 mm measured).
    let text = include_str!("scenes/small_pick_3d.ron");
    let end = text.rfind(')').unwrap();
    let wear = "    wear: (acceleration: 1.0e3, resolution_m: 0.5e-3,\n        tools: { \"pick\": (material: \"../../scenes/materials/tools/copper.ron\") }),\n";
    let text = format!("{}{wear})\n", &text[..end]);
    let file = SceneFile::parse(Path::new("tests/scenes/small_pick_3d.ron"), text).unwrap();
    let mut ready = ready(&file).unwrap();
    let sim = &mut ready.sim;
    let mut checked = 0;
    for step in 1..=ready.steps {
        sim.step();
        if step % 2000 != 0 && step != ready.steps {
            continue;
        }
        let (wear, facets) = tool_wear(sim);
        let s = &facets.surface;
        ToolSurface::mesh(s.vertices.clone(), s.facets.clone()).unwrap_or_else(|e| {
            panic!("step {step}: the worn mesh is not closed and outward: {e}")
        });
        let crossing = self_intersections(facets);
        assert!(
            crossing.is_empty(),
            "step {step}: the surface cuts itself: {crossing:?}"
        );
        let lost = wear.initial_volume - s.enclosed();
        let settled = wear.worn_volume - wear.pending_volume();
        assert!(
            (lost - settled).abs() <= 1e-6 * wear.worn_volume,
            "step {step}: volume lost {lost:e} against worn − pending {settled:e}"
        );
        checked += 1;
    }
    let (wear, _) = tool_wear(sim);
    let load = sim.tools()[0].2;
    eprintln!(
        "{checked} checks; worn {:e} m³, pending {:.0} %, {:.2} mm deep, {:?}, max penetration {:.3} r",
        wear.worn_volume,
        100.0 * wear.pending_volume() / wear.worn_volume,
        wear.max_depth() * 1e3,
        wear.counts,
        load.max_penetration_r
    );
    assert!(
        wear.max_depth() > 0.15e-3,
        "the tip wore: {:e} m",
        wear.max_depth()
    );
    assert_eq!(wear.counts.undone, 0, "{:?}", wear.counts);
    assert!(
        load.max_penetration_r < 0.3,
        "particles caught in the worn surface"
    );
}
