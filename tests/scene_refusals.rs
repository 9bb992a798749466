//! Scenes that cannot work are refused before they run, each with the place and the fix: the
//! cases a new user and a set of malformed scenes found (issue 15).

use std::path::Path;
use std::time::{Duration, Instant};

use rockcut::scene::setup::ready;
use rockcut::scene::{SceneError, SceneFile};

const PICK: &str = include_str!("scenes/small_pick_2d.ron");
const PICK_3D: &str = include_str!("scenes/small_pick_3d.ron");

/// The error of `text` with `from` replaced by `to` (parsing, then preparing), within seconds.
fn refusal_in(text: &str, from: &str, to: &str) -> SceneError {
    assert!(text.contains(from), "fixture lacks {from:?}");
    let edited = text.replacen(from, to, 1);
    let started = Instant::now();
    let result = SceneFile::parse(Path::new("bad.ron"), edited).and_then(|f| ready(&f));
    assert!(
        started.elapsed() < Duration::from_secs(20),
        "{to:?} took {:?} to refuse",
        started.elapsed()
    );
    match result {
        Err(e) => {
            assert!(e.line > 0, "{e}: no line");
            e
        }
        Ok(_) => panic!("{to:?} was accepted"),
    }
}

fn refusal(from: &str, to: &str) -> String {
    refusal_in(PICK, from, to).to_string()
}

fn says(message: &str, words: &[&str]) {
    for w in words {
        assert!(message.contains(w), "{message:?} lacks {w:?}");
    }
}

#[test]
fn particles_larger_than_the_specimen_are_refused_at_once() {
    let e = refusal("r_min: 0.3e-3, r_max: 0.45e-3", "r_min: 0.3, r_max: 0.45");
    says(&e, &["smaller than one particle", "use smaller radii"]);
}

#[test]
fn a_specimen_of_a_few_particles_is_refused() {
    let e = refusal("max: (0.02, 0.01, 0.0)", "max: (0.0012, 0.0012, 0.0)");
    says(&e, &["too few for a rock"]);
}

#[test]
fn a_specimen_too_large_for_the_memory_is_refused_with_how_to_allow_it() {
    let e = refusal(
        "r_min: 0.3e-3, r_max: 0.45e-3",
        "r_min: 0.3e-6, r_max: 0.45e-6",
    );
    says(&e, &["particles", "GB", "ROCKCUT_MAX_PARTICLES="]);
}

#[test]
fn a_tool_inside_the_rock_is_refused() {
    let e = refusal(
        "position: (-0.001, 0.008, 0.0)",
        "position: (0.01, 0.008, 0.0)",
    );
    says(
        &e,
        &["tool \"pick\" starts inside the rock", "move its position"],
    );
}

#[test]
fn a_wall_facing_away_from_the_rock_is_refused() {
    let e = refusal("normal: (0.0, 1.0, 0.0)", "normal: (0.0, -1.0, 0.0)");
    says(&e, &["wall \"floor\"", "lie behind it", "flip it"]);
}

#[test]
fn non_finite_vectors_are_refused_where_they_stand() {
    for (from, to, what) in [
        (
            "position: (-0.001, 0.008, 0.0)",
            "position: (NaN, 0.008, 0.0)",
            "position",
        ),
        (
            "velocity: (10.0, 0.0, 0.0)",
            "velocity: (inf, 0.0, 0.0)",
            "velocity",
        ),
        (
            "normal: (0.0, 1.0, 0.0)",
            "normal: (0.0, NaN, 0.0)",
            "normal",
        ),
        (
            "max: (0.02, 0.01, 0.0)",
            "max: (0.02, NaN, 0.0)",
            "shape corner",
        ),
    ] {
        let e = refusal(from, to);
        says(&e, &[what, "not a finite vector"]);
    }
}

#[test]
fn angles_out_of_range_are_refused() {
    let e = refusal("cone_angle_deg: 80.0", "cone_angle_deg: 200.0");
    says(&e, &["cone_angle_deg = 200°", "between 0° and 180°"]);
    let e = refusal("attack_deg: 50.0", "attack_deg: NaN");
    says(&e, &["attack_deg"]);
}

#[test]
fn a_huge_gravity_is_refused() {
    let e = refusal(
        "damping: Viscous",
        "gravity: (0.0, -1e300, 0.0),\n    damping: Viscous",
    );
    says(&e, &["gravity", "m/s²"]);
}

#[test]
fn runs_of_no_steps_or_of_billions_are_refused() {
    let e = refusal("end: Seconds(1.2e-3)", "end: Steps(0)");
    says(&e, &["Steps(0) runs nothing"]);
    let e = refusal("end: Seconds(1.2e-3)", "end: Seconds(1e300)");
    says(&e, &["Seconds(1e300)", "steps"]);
}

#[test]
fn a_scene_name_must_not_leave_the_runs_folder() {
    let e = refusal("name: \"small_pick_2d\"", "name: \"../../etc\"");
    says(&e, &["names its output folder", "letters, digits"]);
}

#[test]
fn range_errors_name_their_field_and_the_fix() {
    let e = refusal("friction: 0.4)", "friction: -0.4)");
    says(&e, &["tools[0].friction", "at least 0", "SI units"]);
    let e = refusal("rn: 0.29e5", "rn: -0.000262");
    says(&e, &["materials.sandstone.rn", "greater than 0"]);
    let e = refusal(
        "damping: Viscous(ratio: 0.1)",
        "damping: Local(coefficient: 83)",
    );
    says(
        &e,
        &["damping.Local.coefficient", "[0, 1)", "not a percentage"],
    );
}

#[test]
fn a_missing_comma_is_placed_after_the_value_before_it() {
    // The comma after the dimension goes missing: ron notices only at `materials` on the next
    // line, but the mistake is at the end of this one.
    let e = refusal_in(PICK, "dimension: D2,", "dimension: D2");
    let line = PICK
        .lines()
        .position(|l| l.contains("dimension: D2"))
        .unwrap()
        + 1;
    assert_eq!(e.line, line, "{e}");
    assert_eq!(e.column, "    dimension: D2".len() + 1, "{e}");
    says(&e.to_string(), &["a comma is missing after this value"]);
}

#[test]
fn a_missing_parenthesis_says_what_may_be_wrong() {
    let e = refusal(
        "motion: Translate(velocity: (10.0, 0.0, 0.0)),",
        "motion: Translate(velocity: (10.0, 0.0, 0.0),",
    );
    let m = e.to_string();
    assert!(m.contains("parenthesis") || m.contains("comma"), "{m}");
}

#[test]
fn a_self_crossing_outline_is_named_as_such() {
    let tool = r#"shape: Polyline(points: [(0.0, 0.0, 0.0), (0.004, 0.004, 0.0), (0.004, 0.0, 0.0), (0.0, 0.004, 0.0)]),"#;
    let from = "shape: Pick(tip_radius: 1.0e-3, cone_angle_deg: 80.0, tip_length: 6.0e-3, body_diameter: 0.01,\n                     body_length: 0.01, attack_deg: 50.0),";
    let e = refusal(from, tool);
    says(&e, &["crosses itself"]);
    assert!(!e.contains("reverse the vertex order"), "{e}");
}

#[test]
fn a_3d_tool_inside_the_rock_is_refused() {
    let e = refusal_in(
        PICK_3D,
        "position: (-0.001, 0.006, 0.004)",
        "position: (0.004, 0.006, 0.004)",
    )
    .to_string();
    says(&e, &["starts inside the rock"]);
}

#[test]
fn supports_that_hold_nothing_or_clash_are_refused() {
    let output = "    output: (";
    let empty = refusal(
        output,
        "    supports: [(name: \"base\", region: Box(min: (1.0, 1.0, 0.0), max: (2.0, 2.0, 0.0)))],\n    output: (",
    );
    says(
        &empty,
        &["support \"base\"", "holds no particle", "enlarge"],
    );
    let clash = refusal(
        output,
        "    supports: [(name: \"base\", region: Face(face: YMin, depth: 1.0e-3)),\n      (name: \"push\", region: Face(face: XMin, depth: 1.0e-3), velocity: (0.1, 0.0, 0.0))],\n    output: (",
    );
    says(
        &clash,
        &["support \"push\"", "another velocity", "disjoint"],
    );
    let named = refusal(
        output,
        "    supports: [(name: \"floor\", region: Face(face: YMin, depth: 1.0e-3))],\n    output: (",
    );
    says(&named, &["another support, wall or tool has this name"]);
    let specimen = refusal(
        output,
        "    supports: [(name: \"base\", region: Face(face: YMin, depth: 1.0e-3, specimen: 3))],\n    output: (",
    );
    says(&specimen, &["specimen 3 does not exist"]);
}

#[test]
fn restitution_outside_its_range_is_refused() {
    let e = refusal(
        "friction: 0.5),\n    },",
        "friction: 0.5, restitution: 1.5),\n    },",
    );
    says(&e, &["coefficient of restitution lies in (0, 1]"]);
}

#[test]
fn fracture_energy_that_is_not_positive_is_refused() {
    let e = refusal(
        "friction: 0.5),\n    },",
        "friction: 0.5, fracture: (energy: 0.0)),\n    },",
    );
    says(&e, &["fracture.energy", "greater than 0"]);
}
