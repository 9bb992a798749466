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
    let wear = worn
        .physics
        .get::<rockcut::run::wear_summary::WearSummary>()
        .expect("the scene wears");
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
    assert!(
        worn.physics
            .get::<rockcut::run::heat_output::HeatSummary>()
            .unwrap()
            .balance_error
            < 1e-4
    );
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
    // small_pick_3d with a copper pick worn 1 500 times faster than real: its 1 mm tip recedes
    // by about a fifth of its radius in the 1 ms cut (0.24 mm measured; at 1 000 times it was
    // 0.22 mm under the old step set by the tool, 0.15 mm under today's set by the rock).
    let text = include_str!("scenes/small_pick_3d.ron");
    let end = text.rfind(')').unwrap();
    let wear = "    wear: (acceleration: 1.5e3, resolution_m: 0.5e-3,\n        tools: { \"pick\": (material: \"../../scenes/materials/tools/copper.ron\") }),\n";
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

/// small_disc_3d with an H13 ring worn `acceleration` times faster than real.
fn wearing_disc(acceleration: &str) -> SceneFile {
    let text = include_str!("scenes/small_disc_3d.ron");
    let end = text.rfind(')').unwrap();
    let wear = format!("    wear: (acceleration: {acceleration}, resolution_m: 0.5e-3,\n        tools: {{ \"disc\": (material: \"../../scenes/materials/tools/steel_h13.ron\") }}),\n");
    let text = format!("{}{wear})\n", &text[..end]);
    SceneFile::parse(Path::new("tests/scenes/small_disc_3d.ron"), text).unwrap()
}

#[test]
fn a_rolling_disc_is_refined_and_worn_only_on_its_rim() {
    let file = wearing_disc("1.0e5");
    let ready = ready(&file).unwrap();
    let (_, facets) = tool_wear(&ready.sim);
    let zone_facets = facets.surface.facets.len();
    let whole_facets = facets.surface.refined(0.5e-3).facets.len();
    assert!(
        2 * zone_facets < whole_facets,
        "the rim zone holds {zone_facets} facets, the whole disc refined {whole_facets}"
    );
    let dir = tempfile::tempdir().unwrap();
    let summary = run(&file, dir.path());
    let wear = &summary
        .physics
        .get::<rockcut::run::wear_summary::WearSummary>()
        .expect("wear")
        .tools[0];
    eprintln!("{wear:?}");
    assert!(wear.volume_error < 1e-6, "{}", wear.volume_error);
    assert_eq!(wear.mesh_closed, Some(true));
    assert_eq!(wear.self_intersections, Some(0));
    // The 40 mm disc's rim, 1.5 mm into the rock: the zone starts 3 mm inside it.
    let read = |name: &str| std::fs::read_to_string(dir.path().join(name)).unwrap();
    let mut worn_radii = Vec::new();
    for line in read("wear_depth_disc.csv").lines().skip(1) {
        let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
        if v[3] > 0.0 {
            worn_radii.push(v[0].hypot(v[1]));
        }
    }
    let innermost = worn_radii.iter().cloned().fold(f64::INFINITY, f64::min);
    assert!(!worn_radii.is_empty() && innermost > 0.017, "{innermost}");
    // The ring loses radius, no more than its deepest wear.
    let radial = wear
        .radial_wear_m
        .expect("a rolling disc has a radial wear");
    assert!(
        radial > 0.0 && radial <= wear.max_depth_m * 1.001,
        "radial {radial:e} against deepest {:e}",
        wear.max_depth_m
    );
    // Per metre of cut: the worn volume over S and the distance rolled since the first wear,
    // no more than the 17 mm the disc rolls in all.
    let length = wear.cut_length_m.unwrap();
    assert!(length > 5e-3 && length < 17.01e-3, "{length}");
    let per_metre = wear.worn_volume_per_m_m3.unwrap();
    assert!((per_metre * 1.0e5 * length / wear.worn_volume_m3 - 1.0).abs() < 1e-9);
    // The exported ring profile: the section through the axle, initial and worn.
    let profile = read("wear_profile_disc.csv");
    assert!(profile.starts_with("outline,radius0_m,z0_m,radius1_m,z1_m\n"));
    assert!(profile.contains("\ninitial,") && profile.contains("\nworn,"));
}
