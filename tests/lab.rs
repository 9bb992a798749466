//! The virtual rock laboratory: UCS and Brazilian tests against analytic solutions, their
//! independence of the loading rate, their outputs, and calibration back to known micro
//! parameters.

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;

use rockcut::lab::calibrate::{
    calibrate, measure, sweep, CalibrationRequest, Relationships, StrengthPriority, SweepPlan,
};
use rockcut::lab::series::run_lab_series;
use rockcut::lab::{brazilian_tensile_strength, run_lab, LabOptions, LabResult, LabTest};
use rockcut::scene::material_file::{MaterialFile, RockMaterial};

/// A 2D material file: radii 1–1.5 mm, UCS 30 × 60 mm, Brazilian disc 40 mm, at `rate` (1/s).
fn small_material(kn: f64, kt: f64, rn: f64, rt: f64, rate: f64) -> MaterialFile {
    let text = format!(
        "RockMaterial(name: \"small\", dimension: D2,
           micro: (density: 2650.0, kn: {kn:e}, kt: {kt:e}, rn: {rn:e}, rt: {rt:e}, friction: 0.5),
           packing: Random(r_min: 1.0e-3, r_max: 1.5e-3, seed: 2),
           lab: (ucs_width: 0.03, brazilian_diameter: 0.04, strain_rate: {rate}))"
    );
    MaterialFile::parse(Path::new("small.ron"), text).expect("valid material")
}

/// The 2D gap-0.05 relationships table and a base material of its packing, loaded at `rate`
/// (1/s), whose micro parameters the calibration replaces.
fn gap_005_table_and_base(rate: f64) -> (Relationships, RockMaterial) {
    let table = Relationships::load(Path::new("assets/relationships_2d_gap0.05.json")).unwrap();
    (table, small_material(1.0, 0.0, 1.0, 1.0, rate).material)
}

fn lab(file: &MaterialFile, test: LabTest) -> LabResult {
    run_lab(file, test, &LabOptions::default(), &AtomicBool::new(false)).expect("lab run")
}

/// The material most tests load: kn 1.6e10, kt 8e9, Rn = Rt 6e4, at `rate` (1/s).
fn reference_material(rate: f64) -> MaterialFile {
    small_material(1.6e10, 8.0e9, 6.0e4, 6.0e4, rate)
}

/// The reference material's UCS test at 0.125 1/s, run once for the tests that read it.
fn reference_ucs() -> &'static LabResult {
    static RUN: OnceLock<LabResult> = OnceLock::new();
    RUN.get_or_init(|| lab(&reference_material(0.125), LabTest::Ucs))
}

/// The reference material's Brazilian test at 0.125 1/s, run once for the tests that read it.
fn reference_brazilian() -> &'static LabResult {
    static RUN: OnceLock<LabResult> = OnceLock::new();
    RUN.get_or_init(|| lab(&reference_material(0.125), LabTest::Brazilian))
}

/// A hexagonal lattice of bonded discs with normal and shear springs is isotropic, with
/// E = 2√3 kn (kn + kt)/(3 kn + kt) and ν = (kn − kt)/(3 kn + kt) (plane stress, unit thickness;
/// strain energy of the three bond directions of a cell of area 2√3 r²). A specimen N discs wide
/// is softer by its free edges, by a layer of about one disc: E_N ≈ E (1 − c/N). Specimens 20 and
/// 40 discs wide show that layer halving, and their extrapolation 2 E₄₀ − E₂₀ gives E to 1 %; ν,
/// measured on the free sides, is within 0.015 of the analytic value.
#[test]
fn ucs_of_a_hexagonal_lattice_matches_the_analytic_elastic_constants() {
    let ucs = |kt_over_kn: f64, width: f64| {
        let (kn, kt) = (1.6e10, kt_over_kn * 1.6e10);
        let text = format!(
            "RockMaterial(name: \"hex\", dimension: D2,
               micro: (density: 2650.0, kn: {kn:e}, kt: {kt:e}, rn: 1e12, rt: 1e12, friction: 0.5),
               packing: Regular(radius: 1.0e-3),
               lab: (ucs_width: {width}, strain_rate: 0.125))"
        );
        let file = MaterialFile::parse(Path::new("hex.ron"), text).unwrap();
        let opts = LabOptions {
            max_platen_strain: 5e-4,
            ..LabOptions::default()
        };
        let r = run_lab(&file, LabTest::Ucs, &opts, &AtomicBool::new(false)).unwrap();
        assert_eq!(r.bonds_broken, 0);
        (r.young_modulus_pa.unwrap(), r.poisson_ratio.unwrap())
    };
    for kt_over_kn in [0.0, 0.2, 0.5] {
        let (kn, kt) = (1.0, kt_over_kn);
        let e = 2.0 * 3f64.sqrt() * 1.6e10 * kn * (kn + kt) / (3.0 * kn + kt);
        let nu = (kn - kt) / (3.0 * kn + kt);
        let (e20, _) = ucs(kt_over_kn, 0.04);
        let (e40, nu40) = ucs(kt_over_kn, 0.08);
        let (d20, d40) = (1.0 - e20 / e, 1.0 - e40 / e);
        assert!(
            d20 > 0.0 && (d40 / d20 - 0.5).abs() < 0.1,
            "kt/kn = {kt_over_kn}: the edge deficit goes {d20:.4} -> {d40:.4} from 20 to 40 discs"
        );
        let extrapolated = 2.0 * e40 - e20;
        assert!(
            (extrapolated / e - 1.0).abs() < 0.01,
            "kt/kn = {kt_over_kn}: E extrapolated {extrapolated:.4e}, analytic {e:.4e}"
        );
        assert!(
            (nu40 - nu).abs() < 0.015,
            "kt/kn = {kt_over_kn}: nu = {nu40:.4}, analytic {nu:.4}"
        );
    }
}

/// E and ν come from the linear part of the curve, before the first bond breaks: there the
/// specimen is the same as one whose bonds cannot break, so both give the same E and ν. This
/// dense (bond gap 1.0), shear-strong specimen starts cracking at a quarter of its peak, and a
/// fit up to half the peak would give ν ≈ 0.42 for its elastic 0.21.
#[test]
fn e_and_nu_are_fitted_before_the_first_bond_breaks() {
    let ucs = |rn: f64, max_platen_strain: f64| {
        let text = format!(
            "RockMaterial(name: \"dense\", dimension: D2,
               micro: (density: 2650.0, kn: 1.27e10, kt: 4.0e9, rn: {rn:e}, rt: {:e}, friction: 0.5),
               packing: Random(r_min: 1.0e-3, r_max: 1.5e-3, seed: 3), bond_gap: 1.0,
               lab: (ucs_width: 0.03, strain_rate: 0.125))",
            5.0 * rn
        );
        let file = MaterialFile::parse(Path::new("dense.ron"), text).unwrap();
        let opts = LabOptions {
            max_platen_strain,
            ..LabOptions::default()
        };
        run_lab(&file, LabTest::Ucs, &opts, &AtomicBool::new(false)).unwrap()
    };
    let breakable = ucs(3.0e4, LabOptions::default().max_platen_strain);
    let elastic = ucs(1e12, 5e-4);
    assert_eq!(elastic.bonds_broken, 0);
    let peak = breakable.peak_stress_pa.unwrap();
    let onset = breakable.damage_onset_stress_pa.unwrap();
    assert!(
        onset < 0.5 * peak && breakable.fit_window[1] < 0.5,
        "first bond broke at {onset:.4e} Pa of a {peak:.4e} Pa peak; fit window {:?}",
        breakable.fit_window
    );
    assert!(
        breakable.fit_points >= 20,
        "{} points",
        breakable.fit_points
    );
    let (e_b, e_u) = (
        breakable.young_modulus_pa.unwrap(),
        elastic.young_modulus_pa.unwrap(),
    );
    let (nu_b, nu_u) = (
        breakable.poisson_ratio.unwrap(),
        elastic.poisson_ratio.unwrap(),
    );
    assert!(
        (e_b / e_u - 1.0).abs() < 0.005,
        "E {e_b:.4e} against {e_u:.4e}"
    );
    assert!(
        (nu_b - nu_u).abs() < 0.005,
        "nu {nu_b:.4} against {nu_u:.4}"
    );
}

#[test]
fn brazilian_strength_is_two_f_over_pi_d_t_and_the_disc_splits_along_the_loaded_diameter() {
    // A known case: 10 kN on a 50 mm disc 25 mm thick.
    let sigma = brazilian_tensile_strength(1.0e4, 0.05, 0.025);
    assert!((sigma - 5.092_958e6).abs() < 1.0, "{sigma}");

    let bt = reference_brazilian();
    assert!(bt.failed, "the disc must split");
    let peak = bt.curve.iter().map(|c| c.force_n).fold(0.0, f64::max);
    let expected = 2.0 * peak / (std::f64::consts::PI * 0.04 * 1.0);
    assert_eq!(bt.tensile_strength_pa, Some(expected));
    let near = bt.broken_near_loaded_diameter.unwrap();
    assert!(
        near > 0.5,
        "only {near:.2} of the broken bonds lie near the loaded diameter"
    );
}

#[test]
fn halving_the_loading_rate_changes_e_and_the_strengths_by_less_than_3_percent() {
    let (ucs_a, bt_a) = (reference_ucs(), reference_brazilian());
    let slower = reference_material(0.0625);
    let (ucs_b, bt_b) = (lab(&slower, LabTest::Ucs), lab(&slower, LabTest::Brazilian));
    let change = |a: Option<f64>, b: Option<f64>| (b.unwrap() / a.unwrap() - 1.0).abs();
    for (name, c) in [
        ("E", change(ucs_a.young_modulus_pa, ucs_b.young_modulus_pa)),
        (
            "sigma_c",
            change(ucs_a.peak_stress_pa, ucs_b.peak_stress_pa),
        ),
        (
            "sigma_t",
            change(bt_a.tensile_strength_pa, bt_b.tensile_strength_pa),
        ),
    ] {
        eprintln!(
            "{name} changed by {:.2} % when the rate was halved",
            100.0 * c
        );
        assert!(
            c < 0.03,
            "{name} changed by {:.2} % when the rate was halved",
            100.0 * c
        );
    }
    assert!(ucs_a.failed && ucs_b.failed && bt_a.failed && bt_b.failed);
}

#[test]
fn lab_outputs_hold_the_properties_the_curve_and_a_plot() {
    let ucs = reference_ucs();
    let dir = tempfile::tempdir().unwrap();
    ucs.write(dir.path()).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    for key in ["young_modulus_pa", "poisson_ratio", "peak_stress_pa"] {
        assert!(summary[key].as_f64().is_some_and(|v| v > 0.0), "{key}");
    }
    let csv = std::fs::read_to_string(dir.path().join("curve.csv")).unwrap();
    assert!(csv.starts_with("time_s,platen_strain,axial_strain,lateral_strain,force_n,stress_pa"));
    assert_eq!(csv.lines().count(), ucs.curve.len() + 1);
    let png = std::fs::read(dir.path().join("curve.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // The gauges see less strain than the platens, whose contacts add their compliance.
    let peak = ucs
        .curve
        .iter()
        .max_by(|a, b| a.stress_pa.total_cmp(&b.stress_pa))
        .unwrap();
    assert!(peak.axial_strain < peak.platen_strain);
}

/// Choose micro parameters, measure E, ν, σc, σt, and calibrate from those targets: kn, kt and
/// Rn come back within 5 %. Rt/Rn is given (σc/σt hardly depends on it, see README).
#[test]
fn calibration_recovers_the_micro_parameters_of_measured_properties() {
    let (kn, kt, rn) = (1.2e10, 0.42 * 1.2e10, 5.0e4);
    let truth = small_material(kn, kt, rn, rn, 0.125);
    let stop = AtomicBool::new(false);
    let target = measure(&truth.material, &stop).unwrap().mean;
    let (table, base) = gap_005_table_and_base(0.125);
    let request = CalibrationRequest {
        target,
        rt_over_rn: Some(1.0),
        kt_over_kn: None,
        priority: StrengthPriority::Tensile,
        tolerance: 0.01,
        max_iterations: 6,
    };
    let (material, report) =
        calibrate(&base, &table, &request, &stop, |line| eprintln!("{line}")).unwrap();
    let m = material.micro;
    for (name, got, want) in [("kn", m.kn.0, kn), ("kt", m.kt.0, kt), ("rn", m.rn.0, rn)] {
        assert!(
            (got / want - 1.0).abs() < 0.05,
            "{name} = {got:.4e}, chosen {want:.4e}; runs: {:#?}",
            report.iterations
        );
    }
    assert!(report.errors[0].abs() < 0.01 && report.errors[3].abs() < 0.01);
}

/// A series of two Brazilian discs (seeds 2, 3) is two packings of the material: its mean and
/// sample standard deviation are those of the specimens' own σt, each specimen writes its
/// results into its own folder and the series' summary carries the mean.
#[test]
fn a_series_of_specimens_reports_the_mean_and_scatter_of_its_packings() {
    let mut file = reference_material(0.125);
    file.material.lab.specimens = 2;
    let stop = AtomicBool::new(false);
    let series = run_lab_series(&file, LabTest::Brazilian, &LabOptions::default(), &stop).unwrap();
    assert_eq!(series.seeds, [2, 3]);
    let sigma: Vec<f64> = series
        .specimens
        .iter()
        .map(|r| r.tensile_strength_pa.unwrap())
        .collect();
    assert!(sigma[0] != sigma[1], "{sigma:?}");
    let mean = 0.5 * (sigma[0] + sigma[1]);
    let std = (sigma[0] - sigma[1]).abs() / 2f64.sqrt();
    let scatter = series.scatter(|r| r.tensile_strength_pa).unwrap();
    assert!((scatter.mean / mean - 1.0).abs() < 1e-12 && (scatter.std / std - 1.0).abs() < 1e-12);
    let dir = tempfile::tempdir().unwrap();
    series.write(dir.path()).unwrap();
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["specimens"], 2);
    assert!((summary["tensile_strength_pa"].as_f64().unwrap() / mean - 1.0).abs() < 1e-12);
    for seed in [2, 3] {
        assert!(dir
            .path()
            .join(format!("specimen_{seed}/summary.json"))
            .exists());
    }
    assert!(dir.path().join("curves.png").exists());
}

/// A calibration to the paper's sandstone, strength priority tensile, Rt/Rn free.
fn sandstone_request(tolerance: f64, max_iterations: usize) -> CalibrationRequest {
    CalibrationRequest {
        target: rockcut::scene::material_file::MacroProperties {
            young_modulus_pa: 18.69e9,
            poisson_ratio: 0.23,
            compressive_strength_pa: 127.8e6,
            tensile_strength_pa: 12.3e6,
        },
        rt_over_rn: None,
        kt_over_kn: None,
        priority: StrengthPriority::Tensile,
        tolerance,
        max_iterations,
    }
}

/// The relationships hold for one bond network: a table made with another bond gap than the
/// material's is refused before any run, naming both gaps and the fix.
#[test]
fn calibration_refuses_a_table_of_another_bond_gap() {
    let (table, mut base) = gap_005_table_and_base(0.125);
    base.bond_gap = rockcut::scene::NonNegative(1.0);
    let request = sandstone_request(0.03, 1);
    let err = calibrate(&base, &table, &request, &AtomicBool::new(false), |_| {}).unwrap_err();
    assert!(
        err.0.contains("bond_gap 0.05")
            && err.0.contains("bond_gap 1")
            && err.0.contains("rockcut sweep"),
        "{}",
        err.0
    );
}

/// Ctrl-C during a calibration ends the running verification run; the finished runs are kept
/// and the best of them returned, with a note, instead of losing them all.
#[test]
fn an_interrupted_calibration_keeps_its_finished_runs() {
    // Small specimens loaded fast: only the bookkeeping is under test.
    let (table, mut base) = gap_005_table_and_base(0.5);
    (base.lab.ucs_width, base.lab.brazilian_diameter) = (0.015, 0.02);
    let request = sandstone_request(1e-6, 3);
    let stop = AtomicBool::new(false);
    let (material, calibration) = calibrate(&base, &table, &request, &stop, |line| {
        if line.starts_with("run 1:") {
            stop.store(true, Ordering::Relaxed);
        }
    })
    .unwrap();
    assert_eq!(calibration.iterations.len(), 1);
    assert!(!calibration.converged);
    assert!(calibration
        .notes
        .iter()
        .any(|n| n.contains("interrupted during run 2")));
    assert_eq!(material.micro.kn.0, calibration.iterations[0].kn);
}

/// Ctrl-C during a sweep ends the running lab test: the rows finished before it make the table
/// when there are two of each kind, and otherwise the sweep says that nothing was written.
#[test]
fn an_interrupted_sweep_keeps_its_finished_rows() {
    // Small specimens loaded fast: only the bookkeeping is under test.
    let mut base = reference_material(0.5).material;
    base.lab.ucs_width = 0.015;
    base.lab.brazilian_diameter = 0.02;
    let plan = SweepPlan {
        kt_over_kn: vec![0.2, 0.5],
        rt_over_rn: vec![1.0, 2.0, 4.0],
        ..SweepPlan::default()
    };
    let stop = AtomicBool::new(false);
    let mut strength_rows = 0;
    let mut lines = Vec::new();
    let table = sweep(&base, &plan, &stop, |line| {
        if line.starts_with("Rt/Rn") {
            strength_rows += 1;
            if strength_rows == 2 {
                stop.store(true, Ordering::Relaxed);
            }
        }
        lines.push(line.to_string());
    })
    .unwrap();
    assert_eq!(table.elastic.len(), 2);
    let kept: Vec<f64> = table.strength.iter().map(|r| r.rt_over_rn).collect();
    assert_eq!(kept, [1.0, 2.0]);
    assert!(
        lines.last().unwrap().starts_with("interrupted"),
        "{lines:?}"
    );

    let stop = AtomicBool::new(false);
    let err = sweep(&base, &plan, &stop, |_| stop.store(true, Ordering::Relaxed)).unwrap_err();
    assert!(
        err.0.contains("1 of 2 elastic") && err.0.contains("nothing was written"),
        "{}",
        err.0
    );
}

/// With kt/kn fixed, every verification run keeps it, however far ν is from its target: ν is
/// measured and reported but not matched, and the calibration says so.
#[test]
fn a_calibration_with_fixed_kt_over_kn_keeps_it_and_leaves_nu_unmatched() {
    // Loaded fast: only what the calibration does with kt/kn is under test.
    let (table, base) = gap_005_table_and_base(0.5);
    let mut request = sandstone_request(1e-6, 2);
    request.target.poisson_ratio = 0.05;
    request.kt_over_kn = Some(0.3);
    let stop = AtomicBool::new(false);
    let (_, calibration) = calibrate(&base, &table, &request, &stop, |_| {}).unwrap();
    assert_eq!(calibration.iterations.len(), 2);
    for run in &calibration.iterations {
        assert!((run.kt / run.kn - 0.3).abs() < 1e-12, "{run:?}");
        assert!(run.achieved.poisson_ratio > 0.1, "{run:?}");
    }
    assert!(calibration
        .notes
        .iter()
        .any(|n| n.contains("kt/kn is fixed at 0.3")));
}

/// A σc/σt that the packing cannot give (10.4 against the gap-0.05 table's 3.2–4.4), balanced:
/// after a verification run Rn is set so that the two strengths miss by about equal factors on
/// either side (their geometric mean on target), σc low and σt high.
#[test]
fn a_balanced_calibration_splits_an_unreachable_ratio_between_the_strengths() {
    // Loaded fast: only how the calibration sets Rn is under test.
    let (table, base) = gap_005_table_and_base(0.5);
    let mut request = sandstone_request(1e-6, 2);
    request.priority = StrengthPriority::Balanced;
    let stop = AtomicBool::new(false);
    let (_, calibration) = calibrate(&base, &table, &request, &stop, |_| {}).unwrap();
    let last = calibration.iterations.last().unwrap().achieved;
    let (c, t) = (
        last.compressive_strength_pa / 127.8e6,
        last.tensile_strength_pa / 12.3e6,
    );
    assert!(
        c < 0.8 && t > 1.2,
        "sigma_c {c:.3}, sigma_t {t:.3} of target"
    );
    assert!(
        (c * t - 1.0).abs() < 0.05,
        "sigma_c {c:.3} x sigma_t {t:.3} of target"
    );
}

/// The same 2D material with bonds carrying moments (`micro.moments`).
fn with_moments(radius_ratio: f64, beta: f64) -> Result<MaterialFile, rockcut::scene::SceneError> {
    let text = format!(
        "RockMaterial(name: \"small\", dimension: D2,
           micro: (density: 2650.0, kn: 1e10, kt: 2e9, rn: 3e4, rt: 6e4, friction: 0.5,
                   moments: (radius_ratio: {radius_ratio}, moment_contribution: {beta})),
           packing: Random(r_min: 1.0e-3, r_max: 1.5e-3, seed: 2))"
    );
    MaterialFile::parse(Path::new("small.ron"), text)
}

/// A material file's moments survive writing and reading it again, and a table made with the
/// paper's bond law is refused for a material whose bonds carry moments, naming both laws.
#[test]
fn bond_moments_are_written_with_the_material_and_their_table_must_match() {
    let file = with_moments(0.8, 0.25).expect("valid material");
    let text = rockcut::scene::material_file::to_ron(&file.material, "written by a test");
    let again = MaterialFile::parse(Path::new("again.ron"), text).expect("written file parses");
    let m = again.material.micro.moments.expect("moments kept");
    assert_eq!((m.radius_ratio.0, m.moment_contribution.0), (0.8, 0.25));

    let (table, _) = gap_005_table_and_base(0.125);
    let mut base = again.material;
    base.bond_gap = rockcut::scene::NonNegative(0.05);
    let request = sandstone_request(0.03, 1);
    let err = calibrate(&base, &table, &request, &AtomicBool::new(false), |_| {}).unwrap_err();
    assert!(
        err.0.contains("the paper's bond law")
            && err.0.contains("radius_ratio 0.8")
            && err.0.contains("rockcut sweep"),
        "{}",
        err.0
    );
}

/// A bond wider than its particle is refused with the range and the way back to the paper's law.
#[test]
fn a_bond_radius_ratio_above_one_is_refused() {
    let err = with_moments(1.5, 1.0).unwrap_err().to_string();
    assert!(
        err.contains("small.ron") && err.contains("(0, 1]") && err.contains("remove `moments`"),
        "{err}"
    );
}
