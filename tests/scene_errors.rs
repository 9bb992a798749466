//! Bad scene files give errors that name the file, the line and column, and the fix.

use std::path::Path;

use rockcut::scene::setup::ready;
use rockcut::scene::{SceneError, SceneFile};

const GOOD: &str = include_str!("scenes/small_compression_2d.ron");

fn parse(text: &str) -> Result<SceneFile, SceneError> {
    SceneFile::parse(Path::new("bad.ron"), text.to_owned())
}

/// The error for `text` with `from` replaced by `to`, checked to point at `line`.
fn error(from: &str, to: &str, line: usize) -> String {
    assert!(GOOD.contains(from), "test fixture lacks {from:?}");
    let text = GOOD.replacen(from, to, 1);
    let err = match parse(&text) {
        Err(e) => e,
        Ok(file) => match ready(&file) {
            Err(e) => e,
            Ok(_) => panic!("{to:?} was accepted"),
        },
    };
    let shown = err.to_string();
    assert!(shown.starts_with("bad.ron:"), "{shown}");
    assert_eq!(err.line, line, "{shown}");
    assert!(err.column > 0, "{shown}");
    shown
}

fn line_of(needle: &str) -> usize {
    GOOD.lines()
        .position(|l| l.contains(needle))
        .expect("needle")
        + 1
}

#[test]
fn the_good_scene_parses() {
    let file = parse(GOOD).unwrap();
    assert_eq!(file.scene.name, "small_compression_2d");
}

#[test]
fn unknown_field_is_named_with_a_fix() {
    let e = error(
        "friction: 0.5)",
        "friction: 0.5, colour: 3)",
        line_of("\"sandstone\": (density"),
    );
    assert!(
        e.contains("colour") && e.contains("remove it or correct its spelling"),
        "{e}"
    );
}

#[test]
fn missing_field_is_named_with_a_fix() {
    let e = error("kt: 0.3222e10, ", "", line_of("\"sandstone\": (density"));
    assert!(e.contains("kt") && e.contains("add the field"), "{e}");
}

#[test]
fn negative_radius_is_rejected_where_it_stands() {
    let e = error(
        "r_min: 0.25e-3",
        "r_min: -0.25e-3",
        line_of("packing: Random"),
    );
    assert!(
        e.contains("-0.00025") && e.contains("greater than 0"),
        "{e}"
    );
}

#[test]
fn r_min_above_r_max_says_swap_them() {
    let e = error(
        "r_min: 0.25e-3, r_max: 0.375e-3",
        "r_min: 0.375e-3, r_max: 0.25e-3",
        line_of("packing: Random"),
    );
    assert!(e.contains("swap them"), "{e}");
}

#[test]
fn negative_kt_is_rejected() {
    let e = error(
        "kt: 0.3222e10",
        "kt: -1.0",
        line_of("\"sandstone\": (density"),
    );
    assert!(e.contains("at least 0"), "{e}");
}

#[test]
fn unknown_material_lists_the_known_ones() {
    let e = error(
        "material: \"sandstone\"",
        "material: \"granite\"",
        line_of("material: \"sandstone\""),
    );
    assert!(
        e.contains("\"granite\"") && e.contains("\"sandstone\""),
        "{e}"
    );
}

#[test]
fn dt_above_the_critical_step_gives_the_limit() {
    let e = error(
        "dt: Auto(safety: 0.5)",
        "dt: Fixed(1.0e-5)",
        line_of("dt: Auto"),
    );
    assert!(
        e.contains("exceeds the critical time step") && e.contains("Auto(safety: 0.5)"),
        "{e}"
    );
}

#[test]
fn bad_safety_factor_and_damping_are_rejected() {
    let e = error("safety: 0.5", "safety: 1.5", line_of("dt: Auto"));
    assert!(e.contains("(0, 1]"), "{e}");
    let e = error(
        "coefficient: 0.7",
        "coefficient: 1.2",
        line_of("damping: Local"),
    );
    assert!(e.contains("[0, 1)"), "{e}");
}

#[test]
fn inverted_box_and_zero_normal_are_rejected() {
    let e = error(
        "max: (0.01, 0.02, 0.0)",
        "max: (-0.01, 0.02, 0.0)",
        line_of("shape: Box"),
    );
    assert!(e.contains("must exceed min"), "{e}");
    let e = error(
        "normal: (0.0, 1.0, 0.0)",
        "normal: (0.0, 0.0, 0.0)",
        line_of("normal: (0.0, 1.0, 0.0)"),
    );
    assert!(e.contains("zero normal"), "{e}");
}

#[test]
fn wall_names_must_be_usable_as_file_names() {
    let e = error(
        "name: \"top\"",
        "name: \"top/../x\"",
        line_of("name: \"top\""),
    );
    assert!(e.contains("letters, digits"), "{e}");
}

#[test]
fn syntax_errors_point_at_the_place() {
    let e = error(
        "density: 2650.0",
        "density: 26x50.0",
        line_of("\"sandstone\": (density"),
    );
    assert!(e.contains("bad.ron:"), "{e}");
}

#[test]
fn a_missing_file_is_named() {
    let err = SceneFile::load(Path::new("no/such/scene.ron")).unwrap_err();
    assert!(
        err.to_string()
            .starts_with("no/such/scene.ron: cannot read"),
        "{err}"
    );
}

/// A scene in a temporary folder that takes its material from `material` (a file beside it).
fn scene_with_material_file(material: &str) -> Result<SceneFile, SceneError> {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rock.ron"), material).unwrap();
    let scene = GOOD.replacen(
        "materials: {",
        "material_files: { \"filed\": \"rock.ron\" },\n    materials: {",
        1,
    );
    assert_ne!(scene, GOOD, "the fixture has a materials map");
    let path = dir.path().join("scene.ron");
    std::fs::write(&path, &scene).unwrap();
    SceneFile::load(&path)
}

const MATERIAL_2D: &str = "RockMaterial(name: \"rock\", dimension: D2,
    micro: (density: 2650.0, kn: 1.6e10, kt: 3.2e9, rn: 2.9e4, rt: 2.9e4, friction: 0.5),
    packing: Random(r_min: 1.0e-3, r_max: 1.5e-3, seed: 1))";

#[test]
fn a_material_file_joins_the_scene_materials() {
    let file = scene_with_material_file(MATERIAL_2D).unwrap();
    let m = &file.scene.materials["filed"];
    assert_eq!((m.kn.0, m.rn.0), (1.6e10, 2.9e4));
}

#[test]
fn material_file_errors_name_the_material_file_and_the_fix() {
    let wrong_dimension = MATERIAL_2D.replace("D2", "D3");
    let e = scene_with_material_file(&wrong_dimension)
        .unwrap_err()
        .to_string();
    assert!(e.contains("is a D3 material but the scene is D2"), "{e}");
    assert!(e.contains("scene.ron:"), "{e}");

    let typo = MATERIAL_2D.replace("friction", "fricton");
    let e = scene_with_material_file(&typo).unwrap_err().to_string();
    assert!(e.contains("rock.ron:2:"), "{e}");
    assert!(e.contains("fricton"), "{e}");

    let bad_lab = MATERIAL_2D.replace(
        "seed: 1))",
        "seed: 1), lab: (strain_rate: 0.1, stop_fraction: 1.5))",
    );
    let e = scene_with_material_file(&bad_lab).unwrap_err().to_string();
    assert!(e.contains("stop_fraction = 1.5 must lie in (0, 1)"), "{e}");

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("scene.ron");
    std::fs::write(
        &path,
        GOOD.replacen(
            "materials: {",
            "material_files: { \"x\": \"missing.ron\" },\n    materials: {",
            1,
        ),
    )
    .unwrap();
    let e = SceneFile::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("missing.ron") && e.contains("cannot read the material file"),
        "{e}"
    );
}

#[test]
fn calibration_targets_and_radius_ranges_are_checked() {
    use rockcut::lab::calibrate::parse_targets;
    use rockcut::lab::parse_radii;
    let t = parse_targets("E=18.69GPa,nu=0.23,sigma_c=127.8MPa,sigma_t=12.3MPa").unwrap();
    assert_eq!(
        (
            t.young_modulus_pa,
            t.poisson_ratio,
            t.compressive_strength_pa,
            t.tensile_strength_pa
        ),
        (18.69e9, 0.23, 127.8e6, 12.3e6)
    );
    for (bad, says) in [
        ("E=18.69GPa,nu=0.23,sigma_c=127.8MPa", "sigma_t"),
        ("E=18.69GPa,nu=0.6,sigma_c=1MPa,sigma_t=1MPa", "below 0.5"),
        ("E=18.69GJ,nu=0.2,sigma_c=1MPa,sigma_t=1MPa", "unit \"GJ\""),
        ("Young=1GPa", "unknown property"),
    ] {
        let e = parse_targets(bad).unwrap_err().to_string();
        assert!(e.contains(says), "{bad}: {e}");
    }
    assert_eq!(parse_radii("1e-3..1.5e-3").unwrap(), (1e-3, 1.5e-3));
    assert!(parse_radii("1.5e-3..1e-3").is_err() && parse_radii("1mm").is_err());
}

#[test]
fn a_specimen_packed_finer_than_its_material_file_is_warned_about() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("rock.ron"), MATERIAL_2D).unwrap();
    let scene = GOOD
        .replacen(
            "materials: {",
            "material_files: { \"filed\": \"rock.ron\" },\n    materials: {",
            1,
        )
        .replacen("material: \"sandstone\"", "material: \"filed\"", 1);
    let path = dir.path().join("scene.ron");
    std::fs::write(&path, &scene).unwrap();
    let file = SceneFile::load(&path).unwrap();
    assert_eq!(file.warnings.len(), 1, "{:?}", file.warnings);
    assert!(
        file.warnings[0].contains("rockcut calibrate --radii"),
        "{}",
        file.warnings[0]
    );
}

#[test]
fn every_shipped_scene_and_material_file_reads() {
    for dir in [
        "scenes",
        "scenes/materials",
        "scenes/materials/tools",
        "assets",
    ] {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "ron") {
                let text = std::fs::read_to_string(&path).unwrap();
                if text.contains("ToolMaterial(") {
                    rockcut::scene::tool_material::ToolMaterial::load(&path)
                        .unwrap_or_else(|e| panic!("{e}"));
                } else if text.contains("RockMaterial(") {
                    rockcut::scene::material_file::MaterialFile::load(&path)
                        .unwrap_or_else(|e| panic!("{e}"));
                } else {
                    let file = SceneFile::load(&path).unwrap_or_else(|e| panic!("{e}"));
                    assert!(
                        file.warnings.is_empty(),
                        "{}: {:?}",
                        path.display(),
                        file.warnings
                    );
                }
            }
        }
    }
}

/// A specimen of a filed material is bonded with the material's bond gap (its micro parameters
/// hold for that bond network); a scene that sets another one is warned.
#[test]
fn a_specimen_takes_its_material_files_bond_gap_unless_it_sets_one() {
    let gapped = MATERIAL_2D.replace("seed: 1))", "seed: 1), bond_gap: 1.0)");
    let load = |packing_line: &str| {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("rock.ron"), &gapped).unwrap();
        let scene = GOOD
            .replacen(
                "materials: {",
                "material_files: { \"filed\": \"rock.ron\" },\n    materials: {",
                1,
            )
            .replacen("material: \"sandstone\"", "material: \"filed\"", 1)
            .replacen(
                "packing: Random(r_min: 0.25e-3, r_max: 0.375e-3, seed: 1),",
                packing_line,
                1,
            );
        let path = dir.path().join("scene.ron");
        std::fs::write(&path, &scene).unwrap();
        SceneFile::load(&path).unwrap()
    };
    let radii = "packing: Random(r_min: 1.0e-3, r_max: 1.5e-3, seed: 1),";
    let file = load(radii);
    assert_eq!(file.scene.specimens[0].bond_gap(), 1.0);
    assert!(file.warnings.is_empty(), "{:?}", file.warnings);
    let file = load(&format!("{radii} bond_gap: 0.05,"));
    assert_eq!(file.scene.specimens[0].bond_gap(), 0.05);
    assert_eq!(file.warnings.len(), 1, "{:?}", file.warnings);
    assert!(
        file.warnings[0].contains("bond_gap 0.05") && file.warnings[0].contains("bond_gap 1"),
        "{}",
        file.warnings[0]
    );
}

const HEAT: &str = include_str!("scenes/small_pick_heat_2d.ron");

/// The error of the heat scene with `from` replaced by `to`.
fn heat_error(from: &str, to: &str) -> String {
    assert!(HEAT.contains(from), "test fixture lacks {from:?}");
    let text = HEAT.replacen(from, to, 1);
    let path = Path::new("tests/scenes/bad_heat.ron");
    match SceneFile::parse(path, text) {
        Err(e) => e.to_string(),
        Ok(file) => match ready(&file) {
            Err(e) => e.to_string(),
            Ok(_) => panic!("{to:?} was accepted"),
        },
    }
}

#[test]
fn heat_section_errors_name_the_material_or_tool_and_the_fix() {
    let e = heat_error(
        ",\n            thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 800.0))",
        ")",
    );
    assert!(
        e.contains("material \"sandstone\" has no thermal properties")
            && e.contains("add thermal: ("),
        "{e}"
    );
    let e = heat_error("\"pick\": (\n", "\"drill\": (\n");
    assert!(
        e.contains("tool \"pick\" has no thermal body") && e.contains("heat.tools"),
        "{e}"
    );
    let e = heat_error("steel_42crmo4.ron", "steel_42crmo4.ron.missing");
    assert!(e.contains("cannot read the tool material file"), "{e}");
    let e = heat_error("node_spacing: 0.5e-3", "node_spacing: 1e-7");
    assert!(e.contains("use a spacing of at least"), "{e}");
    let e = heat_error("heat: (", "heat: (thermal_step: Every(0), ");
    assert!(e.contains("Every(0) never runs"), "{e}");
    let e = heat_error("heat: (", "heat: (chi: 1.5, ");
    assert!(e.contains("1.5 must lie in [0, 1]"), "{e}");
    let e = heat_error("heat: (", "heat: (ambient_c: -300, ");
    assert!(e.contains("below absolute zero"), "{e}");
    // A horizon that would run a million cycles is refused before the cut, not after it.
    let e = heat_error(
        "heat: (",
        "heat: (horizon: (duration_s: 3600.0, duty: Cycle(on_s: 1e-3, off_s: 2e-3)), ",
    );
    assert!(
        e.contains("heat.horizon") && e.contains("more than") && e.contains("longer on_s + off_s"),
        "{e}"
    );
    let e = heat_error("heat: (", "heat: (horizon: (duration_s: -5.0), ");
    assert!(e.contains("-5"), "{e}");
}

/// `rockcut check` refuses what `rockcut run` refuses before its first step, with the same
/// message: here the physics sections' refusals, which come only once their plugins are built.
#[test]
fn check_refuses_what_run_refuses_in_the_physics_sections() {
    let rockcut = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_rockcut"))
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} was accepted");
        String::from_utf8(out.stderr).unwrap()
    };
    let dir = tempfile::tempdir().unwrap();
    let wear = include_str!("scenes/small_pick_wear_2d.ron");
    for (k, (fixture, from, to, expected)) in [
        (
            HEAT,
            "steel_42crmo4.ron",
            "steel_42crmo4.ron.missing",
            "steel_42crmo4.ron.missing",
        ),
        (
            HEAT,
            "node_spacing: 0.5e-3",
            "node_spacing: 1e-7",
            "a lattice spacing of 1e-7 m",
        ),
        // A 2D outline of about 5 cm cut into 1 nm segments, past the vertex limit.
        (
            wear,
            "acceleration: 1.0e4",
            "acceleration: 1.0e4, resolution_m: 1e-9",
            "give resolution_m of at least",
        ),
    ]
    .into_iter()
    .enumerate()
    {
        assert!(fixture.contains(from), "test fixture lacks {from:?}");
        // Beside the fixture, so that its material paths resolve.
        let scene = format!(
            "tests/scenes/check_against_run_{}_{k}.ron",
            std::process::id()
        );
        std::fs::write(&scene, fixture.replacen(from, to, 1)).unwrap();
        let out = dir.path().join(k.to_string());
        let checked = rockcut(&["check", &scene]);
        let run = rockcut(&["run", &scene, "--quiet", "--out", out.to_str().unwrap()]);
        std::fs::remove_file(&scene).unwrap();
        assert!(checked.contains(&scene), "{checked}");
        assert!(checked.contains(expected), "{checked}");
        assert_eq!(checked, run, "{to}");
    }
}
