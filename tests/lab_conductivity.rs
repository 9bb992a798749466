//! The conductivity test of the virtual laboratory: a hexagonal lattice against the closed form
//! of its network, `--target` calibrating the conductivity factor and writing it into the
//! material file, and the errors that say what to fix.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use rockcut::lab::conductivity::{
    parse_target, run_command, run_conductivity_series, ConductivityCommand, ConductivityOptions,
};
use rockcut::scene::material_file::MaterialFile;
use rockcut_systems::heat::conduction::BOND_RADIUS_RATIO;

fn write_material(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(format!("{name}.ron"));
    std::fs::write(&path, text).unwrap();
    path
}

fn command(material: PathBuf, out: PathBuf) -> ConductivityCommand {
    ConductivityCommand {
        material,
        out: Some(out),
        command_line: "rockcut lab conductivity (test)".into(),
        ..ConductivityCommand::default()
    }
}

fn run(
    cmd: &ConductivityCommand,
) -> Result<rockcut::lab::conductivity::ConductivityOutcome, String> {
    run_command(
        cmd,
        &ConductivityOptions::default(),
        &AtomicBool::new(false),
    )
    .map_err(|e| e.0)
}

/// A hexagonal lattice of discs bonded to their six neighbours is a triangular network of
/// conductances g; with a gradient across its rows it conducts k_eff = √3·g per unit thickness,
/// whatever the spacing. The bond pipe of `heat::conduction` gives g = k·2a/d with
/// a = BOND_RADIUS_RATIO·r and d = 2r, so k_eff = √3·k·BOND_RADIUS_RATIO for every radius. The
/// whole section of a prism N discs wide conducts (N − 1)/N of it: its outer columns conduct
/// only on their inner side, which the core flux gauge leaves out. Likewise a face-centred
/// cubic lattice of spheres (Batchelor–O'Brien g = 2k·a = k·r) conducts √2·g/r.
#[test]
fn regular_lattices_conduct_like_their_networks() {
    let dir = tempfile::tempdir().unwrap();
    let (k, factor) = (3.0, 0.7);
    for (dim, radius, columns) in [("D2", 1e-4, 10), ("D2", 3e-4, 14), ("D3", 1e-4, 8)] {
        let width = 2.0 * radius * columns as f64;
        let path = write_material(
            dir.path(),
            "lattice",
            &format!(
                "RockMaterial(name: \"lattice\", dimension: {dim},
                   micro: (density: 2650.0, kn: 1e10, kt: 1e9, rn: 1e12, rt: 1e12, friction: 0.5),
                   packing: Regular(radius: {radius:e}),
                   lab: (ucs_width: {width:e}),
                   thermal: (conductivity_w_per_m_k: {k}, specific_heat_j_per_kg_k: 800.0, conductivity_factor: {factor}))"
            ),
        );
        let out = dir.path().join(format!("out_{dim}_{columns}"));
        let outcome = run(&command(path, out.clone())).expect("conductivity test");
        let r = &outcome.measured.specimens[0];
        let a = BOND_RADIUS_RATIO * radius;
        let expected = if dim == "D2" {
            3f64.sqrt() * k * factor * 2.0 * a / (2.0 * radius)
        } else {
            2f64.sqrt() * 2.0 * k * factor * a / radius
        };
        let measured = r.effective_conductivity_w_per_m_k;
        assert!(
            (measured / expected - 1.0).abs() < 0.02,
            "{dim}, r = {radius}: k_eff = {measured} W/(m K), the network's {expected}"
        );
        if dim == "D2" {
            let whole = r.specimen_conductivity_w_per_m_k;
            let edge = (columns as f64 - 1.0) / columns as f64;
            assert!((whole / (expected * edge) - 1.0).abs() < 0.01, "{whole}");
        }
        assert!(r.heat_flow_mismatch < 1e-3 && (r.plane_flow_over_q - 1.0).abs() < 1e-3);
        assert!(r.gauge_temperatures_c[0] > 20.0 && r.gauge_temperatures_c[1] < 120.0);
        // The outputs: the summary's figures, the profile by height, the plot.
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(
            summary["effective_conductivity_w_per_m_k"].as_f64(),
            Some(measured)
        );
        assert_eq!(summary["conductivity_factor"].as_f64(), Some(factor));
        assert_eq!(summary["solid_conductivity_w_per_m_k"].as_f64(), Some(k));
        let csv = std::fs::read_to_string(out.join("profile.csv")).unwrap();
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert!(rows.len() >= 4);
        assert!(
            rows.windows(2).all(|w| w[1][3] > w[0][3]),
            "temperature rises with height"
        );
        assert!(std::fs::read(out.join("profile.png"))
            .unwrap()
            .starts_with(b"\x89PNG"));
    }
}

/// `--target k=…` finds the factor from one run (k_eff is proportional to it), verifies it on
/// the same specimens, and `--write` puts it into a material file that differs from the input
/// only in the factor's line and a note above it; that file measures within 2 % of the target.
/// Writing into the input itself, when named, replaces the earlier note instead of adding one.
#[test]
fn a_target_conductivity_gives_a_material_file_that_measures_it() {
    let dir = tempfile::tempdir().unwrap();
    for (dim, width, target, specimens) in [("D2", 0.003, 2.5, 2), ("D3", 0.0012, 4.0, 1)] {
        let text = format!(
            "// A small test rock.
RockMaterial(name: \"small\", dimension: {dim},
    micro: (density: 2650.0, kn: 1e10, kt: 1e9, rn: 1e12, rt: 1e12, friction: 0.5),
    packing: Random(r_min: 1.0e-4, r_max: 1.5e-4, seed: 4),   // m
    bond_gap: 0.3,
    lab: (ucs_width: {width}, specimens: {specimens}),
    // the thermal properties
    thermal: (
        conductivity_w_per_m_k: 3.0,
        specific_heat_j_per_kg_k: 800.0,
        conductivity_factor: 1.0,   // calibrated below
    ),
)
"
        );
        let input = write_material(dir.path(), &format!("small_{dim}"), &text);
        let written = dir.path().join(format!("calibrated_{dim}.ron"));
        let cmd = ConductivityCommand {
            target: Some(format!("k={target}")),
            write: Some(written.clone()),
            ..command(input.clone(), dir.path().join(format!("out_{dim}")))
        };
        let outcome = run(&cmd).expect("calibration");
        let c = outcome.calibration.expect("a target was given");
        assert!(c.verified && c.verification_error.abs() < 0.02, "{c:?}");
        assert!(
            (c.at_unit_factor_w_per_m_k / c.measured_w_per_m_k - 1.0).abs() < 1e-12,
            "measured at factor 1"
        );
        assert_eq!(std::fs::read_to_string(&input).unwrap(), text, "input kept");
        let new_text = std::fs::read_to_string(&written).unwrap();
        let changed: Vec<(&str, &str)> = text
            .lines()
            .zip(
                new_text
                    .lines()
                    .filter(|l| !l.contains("// rockcut lab conductivity")),
            )
            .filter(|(a, b)| a != b)
            .collect();
        assert_eq!(
            new_text.lines().count(),
            text.lines().count() + 1,
            "{new_text}"
        );
        assert_eq!(changed.len(), 1, "{changed:?}");
        assert_eq!(
            changed[0].1.trim(),
            format!(
                "conductivity_factor: {:?},   // calibrated below",
                c.factor_found
            )
        );
        let file = MaterialFile::load(&written).unwrap();
        let t = file.material.thermal.unwrap();
        assert_eq!(t.conductivity_factor.0, c.factor_found);
        let again = run_conductivity_series(
            &file,
            &ConductivityOptions::default(),
            &AtomicBool::new(false),
        )
        .unwrap();
        let k = again.effective_conductivity();
        assert!(
            (k / target - 1.0).abs() < 0.02,
            "{dim}: {k} against {target}"
        );
        assert_eq!(again.specimens.len(), specimens);
        if dim == "D3" {
            continue;
        }
        // Calibrating the written file in place (on one of its specimens) keeps one note.
        let mut in_place = ConductivityCommand {
            target: Some(format!("k={}", 0.5 * target)),
            write: Some(written.clone()),
            ..command(written.clone(), dir.path().join(format!("again_{dim}")))
        };
        in_place.overrides.specimens = Some(1);
        let c2 = run(&in_place).unwrap().calibration.unwrap();
        // One specimen's k_eff is within its scatter of the two's mean.
        assert!((c2.factor_found / (0.5 * c.factor_found) - 1.0).abs() < 0.03);
        let third = std::fs::read_to_string(&written).unwrap();
        assert_eq!(third.lines().count(), new_text.lines().count());
        assert_eq!(third.matches("// rockcut lab conductivity").count(), 1);
    }
}

#[test]
fn a_material_without_thermal_properties_or_a_bad_target_is_refused_with_the_fix() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_material(
        dir.path(),
        "cold",
        "RockMaterial(name: \"cold\", dimension: D2,
           micro: (density: 2650.0, kn: 1e10, kt: 1e9, rn: 1e12, rt: 1e12, friction: 0.5),
           packing: Regular(radius: 1e-4), lab: (ucs_width: 0.002))",
    );
    let e = run(&command(path.clone(), dir.path().join("out")))
        .err()
        .unwrap();
    assert!(
        e.contains("no thermal properties")
            && e.contains(
                "thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 800.0)"
            ),
        "{e}"
    );
    assert!(!dir.path().join("out").exists(), "nothing written");
    for bad in ["2.5", "E=2.5", "k=fast", "k=0", "k=-1", "k=inf"] {
        let e = parse_target(bad).err().unwrap().0;
        assert!(e.contains("--target k=2.5"), "{bad}: {e}");
    }
    assert_eq!(parse_target(" k = 2.5 ").unwrap(), 2.5);
    // With thermal properties: --write needs a target, non-positive sizes are refused.
    let path = write_material(
        dir.path(),
        "warm",
        "RockMaterial(name: \"warm\", dimension: D2,
           micro: (density: 2650.0, kn: 1e10, kt: 1e9, rn: 1e12, rt: 1e12, friction: 0.5),
           packing: Regular(radius: 1e-4), lab: (ucs_width: 0.002),
           thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 800.0))",
    );
    let e = run(&ConductivityCommand {
        write: Some(dir.path().join("x.ron")),
        ..command(path.clone(), dir.path().join("out"))
    })
    .err()
    .unwrap();
    assert!(e.contains("--target k="), "{e}");
    let mut cmd = command(path.clone(), dir.path().join("out"));
    cmd.overrides.size = Some(0.0);
    assert!(run(&cmd).err().unwrap().contains("--size 0"));
    let e = MaterialFile::parse(
        Path::new("negative.ron"),
        "RockMaterial(name: \"n\", dimension: D2,
           micro: (density: 2650.0, kn: 1e10, kt: 1e9, rn: 1e12, rt: 1e12, friction: 0.5),
           packing: Regular(radius: 1e-4),
           thermal: (conductivity_w_per_m_k: -3.0, specific_heat_j_per_kg_k: 800.0))"
            .into(),
    )
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("-3"), "{e}");
}
