//! Calibration of micro parameters (paper section 6, after Huang 1999): dimensionless
//! relationships between micro parameters and macro properties, tabulated by sweeps of virtual
//! laboratory tests, inverted for target properties and refined by verification runs.
//!
//! Dimensionless groups, with r̄ = (r_min + r_max)/2:
//! - 2D (unit thickness; kn in Pa, Rn in N/m): E/kn and ν against kt/kn; σc·r̄/Rn and σt·r̄/Rn
//!   against Rt/Rn.
//! - 3D (kn in N/m, Rn in N): E·r̄/kn and ν against kt/kn; σc·r̄²/Rn and σt·r̄²/Rn against Rt/Rn.
//!
//! They hold for a packing of a given radius ratio r_max/r_min, packing algorithm, bond gap,
//! friction and damping, whatever its size, so parameters scale to other element sizes as
//! 2D: kn, kt unchanged, Rn, Rt ∝ r̄; 3D: kn, kt ∝ r̄, Rn, Rt ∝ r̄².

use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};

use serde::{Deserialize, Serialize};

use rockcut_systems::packing::{PackingKind, PackingStats};
use rockcut_systems::params::Dimension;

use crate::error::AppError;
use crate::lab::series::{run_lab_series, LabSeries, Scatter};
use crate::lab::{run_lab, LabOptions, LabTest};
use crate::scene::material_file::{radius_range, MacroProperties, MaterialFile, RockMaterial};
use crate::scene::{NonNegative, PackingSpec, Positive};
use crate::view::plot::{LinePlot, Series};

/// Mean radius r̄ of a packing (m).
pub fn mean_radius(packing: &PackingKind) -> f64 {
    let (a, b) = radius_range(packing);
    0.5 * (a + b)
}

/// kn from E and the modulus group (inverse of [`modulus_group`], which is linear in 1/kn).
fn kn_for(dim: Dimension, young: f64, group: f64, r: f64) -> f64 {
    dim.modulus_group(young, 1.0, r) / group
}

/// Rn from a strength and its group (inverse of [`strength_group`], linear in 1/Rn).
fn rn_for(dim: Dimension, strength: f64, group: f64, r: f64) -> f64 {
    dim.strength_group(strength, 1.0, r) / group
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ElasticRow {
    pub kt_over_kn: f64,
    /// E/kn (2D) or E·r̄/kn (3D).
    pub modulus_group: f64,
    pub poisson_ratio: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StrengthRow {
    pub rt_over_rn: f64,
    /// σc·r̄/Rn (2D) or σc·r̄²/Rn (3D).
    pub compressive_group: f64,
    /// σt·r̄/Rn (2D) or σt·r̄²/Rn (3D).
    pub tensile_group: f64,
}

/// The dimensionless relationships of one packing, with what they were made with.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Relationships {
    pub dimension: Dimension,
    pub definitions: String,
    pub r_min_m: f64,
    pub r_max_m: f64,
    pub seed: u64,
    pub bond_gap: f64,
    /// The bonds' moment radius ratio λ (`micro.moments`); 0: the paper's bond law, no moments.
    #[serde(default)]
    pub moment_radius_ratio: f64,
    /// Their moment-contribution factor β (1 without moments).
    #[serde(default = "full_contribution")]
    pub moment_contribution: f64,
    pub friction: f64,
    pub damping: String,
    pub strain_rate_per_s: f64,
    pub ucs_specimen_m: [f64; 3],
    pub brazilian_specimen_m: [f64; 3],
    pub ucs_packing: PackingStats,
    pub brazilian_packing: PackingStats,
    pub elastic: Vec<ElasticRow>,
    /// kt/kn of the strength sweep.
    pub strength_kt_over_kn: f64,
    /// Specimens (seeds) whose mean strengths each strength row holds.
    #[serde(default = "one_specimen")]
    pub strength_specimens: usize,
    pub strength: Vec<StrengthRow>,
}

/// Tables written before bonds carried moments: the paper's law.
fn full_contribution() -> f64 {
    1.0
}

/// Tables written before series of specimens hold one specimen per row.
fn one_specimen() -> usize {
    1
}

/// Linear interpolation of y at x in rows sorted by x; clamped at the ends.
fn interpolate(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    let n = xs.len();
    if x <= xs[0] {
        return ys[0];
    }
    if x >= xs[n - 1] {
        return ys[n - 1];
    }
    let k = xs.windows(2).position(|w| x <= w[1]).unwrap_or(n - 2);
    let t = (x - xs[k]) / (xs[k + 1] - xs[k]);
    ys[k] + t * (ys[k + 1] - ys[k])
}

impl Relationships {
    /// The bond moments the table was made with, as a material's `micro.moments`.
    pub fn moments(&self) -> Option<crate::scene::MomentSpec> {
        (self.moment_radius_ratio > 0.0).then_some(crate::scene::MomentSpec {
            radius_ratio: crate::scene::BondRadiusRatio(self.moment_radius_ratio),
            moment_contribution: crate::scene::UnitFraction(self.moment_contribution),
        })
    }

    fn elastic_columns(&self) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        (
            self.elastic.iter().map(|r| r.kt_over_kn).collect(),
            self.elastic.iter().map(|r| r.modulus_group).collect(),
            self.elastic.iter().map(|r| r.poisson_ratio).collect(),
        )
    }

    pub fn modulus_group_at(&self, kt_over_kn: f64) -> f64 {
        let (x, e, _) = self.elastic_columns();
        interpolate(&x, &e, kt_over_kn)
    }

    pub fn poisson_at(&self, kt_over_kn: f64) -> f64 {
        let (x, _, nu) = self.elastic_columns();
        interpolate(&x, &nu, kt_over_kn)
    }

    /// kt/kn that gives ν, on the branch where ν falls as kt/kn grows (from the largest ν on;
    /// with almost no shear stiffness a loose packing is a mechanism and ν means little);
    /// clamped to the table's range.
    pub fn kt_over_kn_for(&self, poisson: f64) -> f64 {
        let (x, _, nu) = self.elastic_columns();
        let top = (0..nu.len())
            .max_by(|&a, &b| nu[a].total_cmp(&nu[b]))
            .unwrap_or(0);
        // Reversed so that ν increases along the rows.
        let (nu_r, x_r): (Vec<f64>, Vec<f64>) =
            nu[top..].iter().rev().zip(x[top..].iter().rev()).unzip();
        interpolate(&nu_r, &x_r, poisson)
    }

    /// The range of ν the falling branch of the table covers.
    pub fn poisson_range(&self) -> (f64, f64) {
        let nu: Vec<f64> = self.elastic.iter().map(|e| e.poisson_ratio).collect();
        let top = nu.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        (nu[nu.len() - 1].min(top), top)
    }

    /// (σc group, σt group) at Rt/Rn, interpolated in log Rt/Rn.
    pub fn strength_groups_at(&self, rt_over_rn: f64) -> (f64, f64) {
        let x: Vec<f64> = self.strength.iter().map(|r| r.rt_over_rn.ln()).collect();
        let c: Vec<f64> = self.strength.iter().map(|r| r.compressive_group).collect();
        let t: Vec<f64> = self.strength.iter().map(|r| r.tensile_group).collect();
        let l = rt_over_rn.ln();
        (interpolate(&x, &c, l), interpolate(&x, &t, l))
    }

    /// Rt/Rn of the table row whose σc/σt is nearest `ratio`, refined between rows where the
    /// ratio passes through it.
    pub fn rt_over_rn_for_ratio(&self, ratio: f64) -> f64 {
        let rows: Vec<(f64, f64)> = self
            .strength
            .iter()
            .map(|r| (r.rt_over_rn, r.compressive_group / r.tensile_group))
            .collect();
        for w in rows.windows(2) {
            let ((x0, q0), (x1, q1)) = (w[0], w[1]);
            if (q0 - ratio) * (q1 - ratio) <= 0.0 && q0 != q1 {
                let t = (ratio - q0) / (q1 - q0);
                return (x0.ln() + t * (x1.ln() - x0.ln())).exp();
            }
        }
        rows.iter()
            .min_by(|a, b| (a.1 - ratio).abs().total_cmp(&(b.1 - ratio).abs()))
            .map_or(1.0, |r| r.0)
    }

    /// d ln(σc/σt) / d ln(Rt/Rn) between the table's first and last strength rows.
    pub fn mean_ratio_slope(&self) -> f64 {
        let (first, last) = (&self.strength[0], &self.strength[self.strength.len() - 1]);
        let ratio = |r: &StrengthRow| r.compressive_group / r.tensile_group;
        (ratio(last) / ratio(first)).ln() / (last.rt_over_rn / first.rt_over_rn).ln()
    }

    /// Range of σc/σt over the table.
    pub fn ratio_range(&self) -> (f64, f64) {
        self.strength
            .iter()
            .map(|r| r.compressive_group / r.tensile_group)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| {
                (a.min(q), b.max(q))
            })
    }

    /// The shipped table of `dim`, built into the binary so that `calibrate` works wherever it
    /// runs.
    pub fn shipped(dim: Dimension) -> Self {
        let text = match dim {
            Dimension::D2 => include_str!("../../assets/relationships_2d.json"),
            Dimension::D3 => include_str!("../../assets/relationships_3d.json"),
        };
        serde_json::from_str(text).expect("the shipped relationships tables parse")
    }

    pub fn load(path: &Path) -> Result<Self, AppError> {
        let text = std::fs::read_to_string(path).map_err(|e| {
            AppError(format!(
                "{}: cannot read the relationships table: {e}; make it with `rockcut sweep`",
                path.display()
            ))
        })?;
        Self::parse(path, &text)
    }

    fn parse(path: &Path, text: &str) -> Result<Self, AppError> {
        let table: Self = serde_json::from_str(text).map_err(|e| {
            AppError(format!(
                "{}: not a relationships table: {e}",
                path.display()
            ))
        })?;
        if table.elastic.len() < 2 || table.strength.len() < 2 {
            return Err(AppError(format!(
                "{}: the table needs at least two elastic and two strength rows",
                path.display()
            )));
        }
        Ok(table)
    }

    /// Plots of the two relationships.
    pub fn plots(&self) -> [LinePlot; 2] {
        let dim = match self.dimension {
            Dimension::D2 => ("E/kn", "σ r/Rn"),
            Dimension::D3 => ("E r/kn", "σ r²/Rn"),
        };
        [
            LinePlot {
                title: format!("elastic relationships ({:?})", self.dimension),
                x_label: "kt/kn".into(),
                y_label: format!("{} and ν", dim.0),
                series: vec![
                    Series {
                        label: dim.0.into(),
                        points: self
                            .elastic
                            .iter()
                            .map(|r| (r.kt_over_kn, r.modulus_group))
                            .collect(),
                        color: [31, 119, 180],
                    },
                    Series {
                        label: "ν".into(),
                        points: self
                            .elastic
                            .iter()
                            .map(|r| (r.kt_over_kn, r.poisson_ratio))
                            .collect(),
                        color: [214, 39, 40],
                    },
                ],
            },
            LinePlot {
                title: format!(
                    "strength relationships ({:?}, kt/kn = {})",
                    self.dimension, self.strength_kt_over_kn
                ),
                x_label: "log10 Rt/Rn".into(),
                y_label: dim.1.into(),
                series: vec![
                    Series {
                        label: "compressive".into(),
                        points: self
                            .strength
                            .iter()
                            .map(|r| (r.rt_over_rn.log10(), r.compressive_group))
                            .collect(),
                        color: [31, 119, 180],
                    },
                    Series {
                        label: "tensile".into(),
                        points: self
                            .strength
                            .iter()
                            .map(|r| (r.rt_over_rn.log10(), r.tensile_group))
                            .collect(),
                        color: [214, 39, 40],
                    },
                ],
            },
        ]
    }
}

/// A material in memory, for runs that do not come from a file.
fn in_memory(material: RockMaterial) -> MaterialFile {
    MaterialFile {
        path: format!("<{}>", material.name).into(),
        text: String::new(),
        material,
    }
}

/// λ of the material's moment-carrying bonds, 0 without moments.
fn moment_radius_ratio(m: &RockMaterial) -> f64 {
    m.micro.moments.map_or(0.0, |s| s.radius_ratio.0)
}

/// β of the material's moment-carrying bonds (1 without moments, where it has no effect).
fn moment_contribution(m: &RockMaterial) -> f64 {
    m.micro.moments.map_or(1.0, |s| s.moment_contribution.0)
}

fn with_micro(base: &RockMaterial, kn: f64, kt: f64, rn: f64, rt: f64) -> RockMaterial {
    let mut m = base.clone();
    m.micro.kn = Positive(kn);
    m.micro.kt = NonNegative(kt);
    m.micro.rn = Positive(rn);
    m.micro.rt = Positive(rt);
    m
}

/// What the verification runs of a material measured: the means over `lab.specimens`
/// specimens of each test, and their sample standard deviations.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Measurement {
    pub mean: MacroProperties,
    pub std: MacroProperties,
    pub specimens: usize,
}

/// E, ν, σc and σt of a material: a UCS and a Brazilian series of `lab.specimens` each.
pub fn measure(material: &RockMaterial, stop: &AtomicBool) -> Result<Measurement, AppError> {
    let file = in_memory(material.clone());
    let opts = LabOptions::default();
    let ucs = run_lab_series(&file, LabTest::Ucs, &opts, stop)?;
    let bt = run_lab_series(&file, LabTest::Brazilian, &opts, stop)?;
    if !(ucs.completed() && bt.completed()) {
        return Err(AppError("interrupted".into()));
    }
    let missing = |what: &str| {
        AppError(format!(
            "the verification run of {} gave no {what}; the specimen may be too small or the rate too high",
            material.name
        ))
    };
    for r in ucs.specimens.iter().chain(&bt.specimens) {
        if !r.failed {
            eprintln!(
                "warning: a {:?} specimen of {} kept its load up to {} platen strain; its peak is taken as the strength",
                r.test, material.name, opts.max_platen_strain
            );
        }
    }
    let [e, nu, c, t] = [
        ucs.scatter(|r| r.young_modulus_pa)
            .ok_or_else(|| missing("E"))?,
        ucs.scatter(|r| r.poisson_ratio)
            .ok_or_else(|| missing("ν"))?,
        ucs.scatter(|r| r.peak_stress_pa)
            .ok_or_else(|| missing("σc"))?,
        bt.scatter(|r| r.tensile_strength_pa)
            .ok_or_else(|| missing("σt"))?,
    ];
    let props = |f: fn(&Scatter) -> f64| MacroProperties {
        young_modulus_pa: f(&e),
        poisson_ratio: f(&nu),
        compressive_strength_pa: f(&c),
        tensile_strength_pa: f(&t),
    };
    Ok(Measurement {
        mean: props(|s| s.mean),
        std: props(|s| s.std),
        specimens: material.lab.specimens,
    })
}

/// The sweep's settings.
#[derive(Clone, Debug)]
pub struct SweepPlan {
    pub kt_over_kn: Vec<f64>,
    pub rt_over_rn: Vec<f64>,
    /// Platen strain of the elastic runs (their bonds do not break).
    pub elastic_strain: f64,
}

impl Default for SweepPlan {
    fn default() -> Self {
        Self {
            kt_over_kn: vec![0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0, 1.5],
            rt_over_rn: vec![0.25, 0.5, 1.0, 2.0, 4.0, 8.0],
            elastic_strain: 1e-3,
        }
    }
}

/// Tabulates the relationships for `base`'s packing: E and ν for each kt/kn (bonds too strong to
/// break), then σc and σt for each Rt/Rn at `base`'s kt/kn. `report` hears of every row. When
/// `stop` is raised the rows finished so far make the table, if there are two of each kind.
pub fn sweep(
    base: &RockMaterial,
    plan: &SweepPlan,
    stop: &AtomicBool,
    mut report: impl FnMut(&str),
) -> Result<Relationships, AppError> {
    let (elastic, ucs_packing) = elastic_rows(base, plan, stop, &mut report)?;
    let (strength, brazilian_packing) = strength_rows(base, plan, stop, &mut report)?;
    if elastic.len() < 2 || strength.len() < 2 {
        return Err(AppError(format!(
            "interrupted after {} of {} elastic and {} of {} strength rows: a table needs two of each, so nothing was written",
            elastic.len(),
            plan.kt_over_kn.len(),
            strength.len(),
            plan.rt_over_rn.len()
        )));
    }
    if elastic.len() < plan.kt_over_kn.len() || strength.len() < plan.rt_over_rn.len() {
        report(&format!(
            "interrupted: the table keeps the {} elastic and {} strength rows finished",
            elastic.len(),
            strength.len()
        ));
    }
    Ok(Relationships::of(
        base,
        elastic,
        strength,
        [
            ucs_packing.expect("two elastic rows"),
            brazilian_packing.expect("two strength rows"),
        ],
    ))
}

/// The elastic rows: E and ν of an unbreakable specimen at each of the plan's kt/kn, and the
/// UCS packing; fewer rows when interrupted.
fn elastic_rows(
    base: &RockMaterial,
    plan: &SweepPlan,
    stop: &AtomicBool,
    report: &mut impl FnMut(&str),
) -> Result<(Vec<ElasticRow>, Option<PackingStats>), AppError> {
    let r = mean_radius(&base.packing.0);
    let (kn, rn) = (base.micro.kn.0, base.micro.rn.0);
    let mut elastic = Vec::new();
    let mut ucs_packing = None;
    for &q in &plan.kt_over_kn {
        let m = with_micro(base, kn, q * kn, 1e6 * rn, 1e6 * rn);
        let opts = LabOptions {
            max_platen_strain: plan.elastic_strain,
            ..LabOptions::default()
        };
        let ucs = run_lab(&in_memory(m), LabTest::Ucs, &opts, stop)?;
        if !ucs.completed {
            break;
        }
        ucs_packing.get_or_insert(ucs.packing);
        let (Some(e), Some(nu)) = (ucs.young_modulus_pa, ucs.poisson_ratio) else {
            return Err(AppError(format!(
                "elastic sweep at kt/kn = {q}: too few points for E and ν"
            )));
        };
        let row = ElasticRow {
            kt_over_kn: q,
            modulus_group: base.dimension.modulus_group(e, kn, r),
            poisson_ratio: nu,
        };
        report(&format!(
            "kt/kn = {q:<5}  E = {:.4} GPa  group = {:.4}  nu = {:.4}",
            e / 1e9,
            row.modulus_group,
            nu
        ));
        elastic.push(row);
    }
    Ok((elastic, ucs_packing))
}

/// The strength rows: σc and σt over the material's specimens at each of the plan's Rt/Rn, and
/// the Brazilian packing; fewer rows when interrupted.
fn strength_rows(
    base: &RockMaterial,
    plan: &SweepPlan,
    stop: &AtomicBool,
    report: &mut impl FnMut(&str),
) -> Result<(Vec<StrengthRow>, Option<PackingStats>), AppError> {
    let r = mean_radius(&base.packing.0);
    let (kn, rn) = (base.micro.kn.0, base.micro.rn.0);
    let mut strength = Vec::new();
    let mut brazilian_packing = None;
    for &q in &plan.rt_over_rn {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let m = with_micro(base, kn, base.micro.kt.0, rn, q * rn);
        let file = in_memory(m);
        let opts = LabOptions::default();
        let ucs = run_lab_series(&file, LabTest::Ucs, &opts, stop)?;
        let bt = run_lab_series(&file, LabTest::Brazilian, &opts, stop)?;
        if !(ucs.completed() && bt.completed()) {
            break;
        }
        if let Some(first) = bt.specimens.first() {
            brazilian_packing.get_or_insert(first.packing);
        }
        let mean = |s: Option<Scatter>| s.map_or(f64::NAN, |s| s.mean);
        let (c, t) = (
            mean(ucs.scatter(|r| r.peak_stress_pa)),
            mean(bt.scatter(|r| r.tensile_strength_pa)),
        );
        let all_failed = |s: &LabSeries| s.specimens.iter().all(|r| r.failed);
        let row = StrengthRow {
            rt_over_rn: q,
            compressive_group: base.dimension.strength_group(c, rn, r),
            tensile_group: base.dimension.strength_group(t, rn, r),
        };
        report(&format!(
            "Rt/Rn = {q:<5}  sigma_c = {:.4} MPa  sigma_t = {:.4} MPa  ratio {:.3}{}",
            c / 1e6,
            t / 1e6,
            c / t,
            match (all_failed(&ucs), all_failed(&bt)) {
                (true, true) => "",
                (false, true) => "  (the UCS specimen kept its load: its largest stress is taken)",
                (true, false) => "  (the Brazilian disc did not split: its largest load is taken)",
                (false, false) => "  (neither specimen failed: their largest loads are taken)",
            }
        ));
        strength.push(row);
    }
    Ok((strength, brazilian_packing))
}

impl Relationships {
    /// The table of `base`'s packing from its rows, with the UCS and Brazilian packings.
    fn of(
        base: &RockMaterial,
        elastic: Vec<ElasticRow>,
        strength: Vec<StrengthRow>,
        [ucs_packing, brazilian_packing]: [PackingStats; 2],
    ) -> Self {
        let dim = base.dimension;
        let (r_min, r_max) = radius_range(&base.packing.0);
        let seed = match base.packing.0 {
            PackingKind::Random { seed, .. } => seed,
            PackingKind::Regular { .. } => 0,
        };
        let l = &base.lab;
        Self {
            dimension: dim,
            definitions: match dim {
                Dimension::D2 => "2D, unit thickness: modulus_group = E/kn (kn in Pa), strength groups = sigma*rbar/Rn (Rn in N/m), rbar = (r_min + r_max)/2",
                Dimension::D3 => "3D: modulus_group = E*rbar/kn (kn in N/m), strength groups = sigma*rbar^2/Rn (Rn in N), rbar = (r_min + r_max)/2",
            }
            .into(),
            r_min_m: r_min,
            r_max_m: r_max,
            seed,
            bond_gap: base.bond_gap.0,
            moment_radius_ratio: moment_radius_ratio(base),
            moment_contribution: moment_contribution(base),
            friction: base.micro.friction.0,
            damping: format!("{:?}", base.damping.to_damping()),
            strain_rate_per_s: l.strain_rate,
            ucs_specimen_m: match dim {
                Dimension::D2 => [l.ucs_width, l.ucs_height(), 1.0],
                Dimension::D3 => [l.ucs_width, l.ucs_height(), l.ucs_width],
            },
            brazilian_specimen_m: match dim {
                Dimension::D2 => [l.brazilian_diameter, l.brazilian_diameter, 1.0],
                Dimension::D3 => [l.brazilian_diameter, l.brazilian_diameter, l.brazilian_thickness()],
            },
            ucs_packing,
            brazilian_packing,
            elastic,
            strength_kt_over_kn: base.micro.kt.0 / base.micro.kn.0,
            strength_specimens: base.lab.specimens,
            strength,
        }
    }
}

/// Which strength to match when σc/σt lies outside what the packing can give (or Rt/Rn is
/// fixed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum StrengthPriority {
    Tensile,
    Compressive,
    /// Their geometric mean: both miss, by about half the ratio's miss each.
    Balanced,
}

/// What `rockcut calibrate` is asked for.
#[derive(Clone, Debug)]
pub struct CalibrationRequest {
    pub target: MacroProperties,
    /// Rt/Rn: `None` picks it from the table's σc/σt relationship.
    pub rt_over_rn: Option<f64>,
    /// kt/kn: `None` picks it for the target ν; fixed, ν is measured but not matched.
    pub kt_over_kn: Option<f64>,
    pub priority: StrengthPriority,
    /// Relative tolerance of every target.
    pub tolerance: f64,
    pub max_iterations: usize,
}

/// One verification run of the calibration.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Iteration {
    pub kn: f64,
    pub kt: f64,
    pub rn: f64,
    pub rt: f64,
    /// Means over the specimens.
    pub achieved: MacroProperties,
    /// Standard deviations over the specimens (0 with one specimen).
    pub scatter: MacroProperties,
    pub specimens: usize,
}

#[derive(Clone, Debug, Serialize)]
pub struct Calibration {
    pub material: RockMaterialSummary,
    pub target: MacroProperties,
    pub achieved: MacroProperties,
    /// Standard deviations of the achieved properties over the specimens.
    pub scatter: MacroProperties,
    pub specimens: usize,
    /// Relative errors (achieved/target − 1) of E, ν, σc, σt.
    pub errors: [f64; 4],
    pub converged: bool,
    /// Why a target cannot be met, when the packing cannot give σc/σt.
    pub notes: Vec<String>,
    pub iterations: Vec<Iteration>,
}

/// The micro parameters found.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct RockMaterialSummary {
    pub kn: f64,
    pub kt: f64,
    pub rn: f64,
    pub rt: f64,
}

fn relative_errors(a: &MacroProperties, t: &MacroProperties) -> [f64; 4] {
    [
        a.young_modulus_pa / t.young_modulus_pa - 1.0,
        a.poisson_ratio / t.poisson_ratio - 1.0,
        a.compressive_strength_pa / t.compressive_strength_pa - 1.0,
        a.tensile_strength_pa / t.tensile_strength_pa - 1.0,
    ]
}

/// The slope d ln(σc/σt) / d ln(Rt/Rn) to step Rt/Rn along: the secant of the last two runs
/// once Rt/Rn has moved between them (it also holds what kt/kn's moves did to the ratio, which
/// the table, made at one kt/kn, does not), if it has the sign of the table's trend; else the
/// table's local slope; else, beyond the table's ends where that is flat, its mean slope.
/// `None` when none is steep enough (|slope| > 0.05) to step along.
fn ratio_slope(runs: &[Iteration], local: f64, mean: f64) -> Option<f64> {
    let ratio = |i: &Iteration| i.achieved.compressive_strength_pa / i.achieved.tensile_strength_pa;
    let secant = match runs {
        [.., a, b] if ((b.rt / b.rn) / (a.rt / a.rn)).ln().abs() > 0.01 => {
            Some((ratio(b) / ratio(a)).ln() / ((b.rt / b.rn) / (a.rt / a.rn)).ln())
        }
        _ => None,
    };
    let steep = |s: f64| s.abs() > 0.05;
    secant
        .filter(|&s| steep(s) && s.signum() == mean.signum())
        .or_else(|| Some(local).filter(|&s| steep(s)))
        .or_else(|| Some(mean).filter(|&s| steep(s)))
}

/// Finds kn, kt, Rn, Rt for `base`'s packing that give the target properties: first from the
/// relationships, then corrected after each verification run (E ∝ kn at fixed kt/kn; ν through
/// the table's slope dν/d(kt/kn); the strengths ∝ Rn at fixed Rt/Rn). Returns the calibrated
/// material (with `measured` filled in) and the record of the runs.
pub fn calibrate(
    base: &RockMaterial,
    table: &Relationships,
    request: &CalibrationRequest,
    stop: &AtomicBool,
    mut report: impl FnMut(&str),
) -> Result<(RockMaterial, Calibration), AppError> {
    check_table(base, table)?;
    let search = Search::new(table, request);
    let mut notes = search.notes(request);
    for note in &notes {
        report(&format!("note: {note}"));
    }
    let mut guess = search.first_guess(base, request);
    let mut iterations: Vec<Iteration> = Vec::new();
    let mut converged = false;
    for k in 0..request.max_iterations {
        let m = guess.material(base);
        let measured = match measure(&m, stop) {
            Ok(measured) => measured,
            // Ctrl-C: the finished runs are kept and the best of them written.
            Err(_) if stop.load(Ordering::Relaxed) && !iterations.is_empty() => {
                let note = format!(
                    "interrupted during run {}: the best of the {} finished runs is written",
                    k + 1,
                    iterations.len()
                );
                report(&format!("note: {note}"));
                notes.push(note);
                break;
            }
            Err(_) if stop.load(Ordering::Relaxed) => {
                return Err(AppError(
                    "calibration interrupted before its first verification run finished; nothing was written".into(),
                ))
            }
            Err(e) => return Err(e),
        };
        let errors = relative_errors(&measured.mean, &search.target);
        report(&guess.line(k, &errors));
        iterations.push(guess.iteration(&measured));
        if search.matched(&errors) {
            converged = true;
            break;
        }
        guess = search.next_guess(guess, &measured.mean, &iterations);
    }
    Ok(search.result(base, iterations, converged, notes))
}

/// Refuses a relationships table made for another dimension, bond gap or bond law than `base`.
fn check_table(base: &RockMaterial, table: &Relationships) -> Result<(), AppError> {
    let dim = base.dimension;
    if table.dimension != dim {
        return Err(AppError(format!(
            "the relationships table is {:?} but the material is {:?}; use the table of the same dimension",
            table.dimension, dim
        )));
    }
    if (table.bond_gap - base.bond_gap.0).abs() > 1e-9 {
        return Err(AppError(format!(
            "the relationships table was made with bond_gap {} but the material has bond_gap {}: the relationships depend on the bond network; make a table for this material with `rockcut sweep` or pick one of the same bond gap",
            table.bond_gap, base.bond_gap.0
        )));
    }
    let (table_law, base_law) = (
        (table.moment_radius_ratio, table.moment_contribution),
        (moment_radius_ratio(base), moment_contribution(base)),
    );
    let differ = (table_law.0 - base_law.0).abs() > 1e-9
        || (table_law.0 > 0.0 && (table_law.1 - base_law.1).abs() > 1e-9);
    if differ {
        let law = |(l, b): (f64, f64)| {
            if l > 0.0 {
                format!("bonds carrying moments (radius_ratio {l}, moment_contribution {b})")
            } else {
                "the paper's bond law (no moments)".to_owned()
            }
        };
        return Err(AppError(format!(
            "the relationships table was made with {} but the material has {}: the relationships depend on the bond law; make a table for this material with `rockcut sweep` or pick one made with the same moments",
            law(table_law),
            law(base_law)
        )));
    }
    Ok(())
}

/// The micro parameters one verification run tries.
#[derive(Clone, Copy, Debug)]
struct Guess {
    kn: f64,
    kt_over_kn: f64,
    rn: f64,
    rt_over_rn: f64,
}

impl Guess {
    fn material(&self, base: &RockMaterial) -> RockMaterial {
        with_micro(
            base,
            self.kn,
            self.kt_over_kn * self.kn,
            self.rn,
            self.rt_over_rn * self.rn,
        )
    }

    fn iteration(&self, measured: &Measurement) -> Iteration {
        Iteration {
            kn: self.kn,
            kt: self.kt_over_kn * self.kn,
            rn: self.rn,
            rt: self.rt_over_rn * self.rn,
            achieved: measured.mean,
            scatter: measured.std,
            specimens: measured.specimens,
        }
    }

    /// The progress line of run `k` (from 0) with the relative errors of E, ν, σc, σt.
    fn line(&self, k: usize, errors: &[f64; 4]) -> String {
        format!(
            "run {}: kn = {:.5e}  kt/kn = {:.4}  Rn = {:.5e}  Rt/Rn = {:.3}  ->  E {:+.1} %  nu {:+.1} %  sigma_c {:+.1} %  sigma_t {:+.1} %",
            k + 1,
            self.kn,
            self.kt_over_kn,
            self.rn,
            self.rt_over_rn,
            100.0 * errors[0],
            100.0 * errors[1],
            100.0 * errors[2],
            100.0 * errors[3]
        )
    }
}

/// What a calibration searches for and how: the target, the table it steps along, which
/// strengths it matches and whether ν is matched.
struct Search<'a> {
    table: &'a Relationships,
    target: MacroProperties,
    tolerance: f64,
    /// ν lies in what kt/kn can give, between these.
    nu_range: (f64, f64),
    /// kt/kn is free, so ν is matched.
    nu_matched: bool,
    /// The table's Rt/Rn range can give the target σc/σt.
    ratio_reachable: bool,
    /// Rt/Rn is free and the table can give σc/σt: both strengths are matched.
    both: bool,
    priority: StrengthPriority,
}

impl<'a> Search<'a> {
    fn new(table: &'a Relationships, request: &CalibrationRequest) -> Self {
        let t = request.target;
        let (q_lo, q_hi) = table.ratio_range();
        let ratio = t.compressive_strength_pa / t.tensile_strength_pa;
        let ratio_reachable = (q_lo * 0.97..=q_hi * 1.03).contains(&ratio);
        // Both strengths are matched when Rt/Rn is free and the table can give their ratio:
        // their geometric mean sets Rn, their ratio Rt/Rn.
        let both = ratio_reachable && request.rt_over_rn.is_none();
        Self {
            table,
            ratio_reachable,
            target: t,
            tolerance: request.tolerance,
            nu_range: table.poisson_range(),
            nu_matched: request.kt_over_kn.is_none(),
            both,
            priority: if both {
                StrengthPriority::Balanced
            } else {
                request.priority
            },
        }
    }

    fn nu_reachable(&self) -> bool {
        (self.nu_range.0..=self.nu_range.1).contains(&self.target.poisson_ratio)
    }

    /// Why a target cannot be met, or is not matched.
    fn notes(&self, request: &CalibrationRequest) -> Vec<String> {
        let (t, table) = (&self.target, self.table);
        let mut notes = Vec::new();
        if self.nu_matched && !self.nu_reachable() {
            notes.push(format!(
                "nu = {} lies outside {:.3}..{:.3}, what kt/kn = {}..{} give for this packing; kt/kn is taken at the nearer end",
                t.poisson_ratio,
                self.nu_range.0,
                self.nu_range.1,
                table.elastic[0].kt_over_kn,
                table.elastic[table.elastic.len() - 1].kt_over_kn
            ));
        }
        if let Some(q) = request.kt_over_kn {
            notes.push(format!(
                "kt/kn is fixed at {q}: nu follows from it (the table gives {:.3}) and is not matched",
                table.poisson_at(q)
            ));
        }
        let ratio = t.compressive_strength_pa / t.tensile_strength_pa;
        let (q_lo, q_hi) = table.ratio_range();
        if !self.ratio_reachable && request.rt_over_rn.is_none() {
            notes.push(format!(
                "sigma_c/sigma_t = {ratio:.2} lies outside {q_lo:.2}..{q_hi:.2}, what Rt/Rn = {}..{} give for this packing: both strengths cannot be met with this bond model; {}",
                table.strength[0].rt_over_rn,
                table.strength[table.strength.len() - 1].rt_over_rn,
                match request.priority {
                    StrengthPriority::Tensile => "the tensile strength is matched",
                    StrengthPriority::Compressive => "the compressive strength is matched",
                    StrengthPriority::Balanced =>
                        "their geometric mean is matched, each missing by about half the ratio's miss",
                }
            ));
        }
        notes
    }

    /// The micro parameters the relationships give for the target.
    fn first_guess(&self, base: &RockMaterial, request: &CalibrationRequest) -> Guess {
        let (t, table) = (&self.target, self.table);
        let dim = base.dimension;
        let r = mean_radius(&base.packing.0);
        let kt_over_kn = request
            .kt_over_kn
            .unwrap_or_else(|| table.kt_over_kn_for(t.poisson_ratio));
        let kn = kn_for(
            dim,
            t.young_modulus_pa,
            table.modulus_group_at(kt_over_kn),
            r,
        );
        let rt_over_rn = request.rt_over_rn.unwrap_or_else(|| {
            table.rt_over_rn_for_ratio(t.compressive_strength_pa / t.tensile_strength_pa)
        });
        let (c_group, t_group) = table.strength_groups_at(rt_over_rn);
        let (rn_tensile, rn_compressive) = (
            rn_for(dim, t.tensile_strength_pa, t_group, r),
            rn_for(dim, t.compressive_strength_pa, c_group, r),
        );
        let rn = match self.priority {
            StrengthPriority::Tensile => rn_tensile,
            StrengthPriority::Compressive => rn_compressive,
            StrengthPriority::Balanced => (rn_tensile * rn_compressive).sqrt(),
        };
        Guess {
            kn,
            kt_over_kn,
            rn,
            rt_over_rn,
        }
    }

    /// Whether a run with these relative errors of E, ν, σc, σt meets the target.
    fn matched(&self, errors: &[f64; 4]) -> bool {
        let matched = |e: f64| e.abs() <= self.tolerance;
        let strengths_ok = match self.priority {
            StrengthPriority::Tensile => matched(errors[3]),
            StrengthPriority::Compressive => matched(errors[2]),
            StrengthPriority::Balanced => matched(errors[2]) && matched(errors[3]),
        };
        let nu_ok = !self.nu_matched || matched(errors[1]) || !self.nu_reachable();
        matched(errors[0]) && nu_ok && strengths_ok
    }

    /// The next run's parameters, from the last one's and what it `achieved`.
    fn next_guess(&self, last: Guess, achieved: &MacroProperties, runs: &[Iteration]) -> Guess {
        let (t, table) = (&self.target, self.table);
        let Guess {
            mut kn,
            mut kt_over_kn,
            mut rn,
            mut rt_over_rn,
        } = last;
        // ν depends on kt/kn alone: step along the table's local slope.
        let h = 0.02;
        let dnu = (table.poisson_at(kt_over_kn + h) - table.poisson_at((kt_over_kn - h).max(0.0)))
            / (kt_over_kn + h - (kt_over_kn - h).max(0.0));
        let old_group = table.modulus_group_at(kt_over_kn);
        if self.nu_matched && dnu < 0.0 {
            let (lo, hi) = (
                table.elastic[0].kt_over_kn,
                table.elastic[table.elastic.len() - 1].kt_over_kn,
            );
            kt_over_kn =
                (kt_over_kn + (t.poisson_ratio - achieved.poisson_ratio) / dnu).clamp(lo, hi);
        }
        // E ∝ kn at fixed kt/kn; the table says how E moves with the new kt/kn.
        kn *= t.young_modulus_pa / achieved.young_modulus_pa * old_group
            / table.modulus_group_at(kt_over_kn);
        // Both strengths ∝ Rn at fixed Rt/Rn (the bond law is homogeneous in force); σc/σt
        // moves with Rt/Rn only, along the table's slope where it has one.
        let (tensile, compressive) = (
            t.tensile_strength_pa / achieved.tensile_strength_pa,
            t.compressive_strength_pa / achieved.compressive_strength_pa,
        );
        rn *= match self.priority {
            StrengthPriority::Tensile => tensile,
            StrengthPriority::Compressive => compressive,
            StrengthPriority::Balanced => (tensile * compressive).sqrt(),
        };
        if self.both {
            let ratio_of = |q: f64| {
                let (c, t) = table.strength_groups_at(q);
                c / t
            };
            let local = (ratio_of(rt_over_rn * 1.1).ln() - ratio_of(rt_over_rn / 1.1).ln())
                / (2.0 * 1.1f64.ln());
            if let Some(slope) = ratio_slope(runs, local, table.mean_ratio_slope()) {
                let step = (compressive / tensile).ln() / slope;
                let (c0, t0) = table.strength_groups_at(rt_over_rn);
                rt_over_rn *= step.clamp(-1.0, 1.0).exp();
                // The strengths move with Rt/Rn too: keep their geometric mean where Rn put it.
                let (c1, t1) = table.strength_groups_at(rt_over_rn);
                rn *= ((c0 * t0) / (c1 * t1)).sqrt();
            }
        }
        Guess {
            kn,
            kt_over_kn,
            rn,
            rt_over_rn,
        }
    }

    /// The largest miss among the matched properties (ν is not one at fixed kt/kn).
    fn score(&self, run: &Iteration) -> f64 {
        relative_errors(&run.achieved, &self.target)
            .iter()
            .enumerate()
            .filter(|&(k, _)| self.nu_matched || k != 1)
            .fold(0.0f64, |m, (_, e)| m.max(e.abs()))
    }

    /// The material of the last run if it converged, else of the best one, and the record.
    fn result(
        &self,
        base: &RockMaterial,
        iterations: Vec<Iteration>,
        converged: bool,
        notes: Vec<String>,
    ) -> (RockMaterial, Calibration) {
        let best = *iterations
            .iter()
            .min_by(|a, b| self.score(a).total_cmp(&self.score(b)))
            .expect("at least one iteration");
        let last = *iterations.last().expect("at least one iteration");
        let chosen = if converged { last } else { best };
        let mut material = with_micro(base, chosen.kn, chosen.kt, chosen.rn, chosen.rt);
        material.measured = Some(chosen.achieved);
        let calibration = Calibration {
            material: RockMaterialSummary {
                kn: chosen.kn,
                kt: chosen.kt,
                rn: chosen.rn,
                rt: chosen.rt,
            },
            target: self.target,
            achieved: chosen.achieved,
            scatter: chosen.scatter,
            specimens: chosen.specimens,
            errors: relative_errors(&chosen.achieved, &self.target),
            converged,
            notes,
            iterations,
        };
        (material, calibration)
    }
}

/// Parses targets such as `E=18.69GPa,nu=0.23,sigma_c=127.8MPa,sigma_t=12.3MPa` (units Pa, kPa,
/// MPa, GPa; a bare number is Pa).
pub fn parse_targets(text: &str) -> Result<MacroProperties, AppError> {
    let example = "E=18.69GPa,nu=0.23,sigma_c=127.8MPa,sigma_t=12.3MPa";
    let (mut e, mut nu, mut c, mut t) = (None, None, None, None);
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (key, value) = item.split_once('=').ok_or_else(|| {
            AppError(format!(
                "--target: \"{item}\" is not key=value; write e.g. {example}"
            ))
        })?;
        let value = value.trim();
        let split = value
            .find(|ch: char| ch.is_ascii_alphabetic() && ch != 'e' && ch != 'E')
            .unwrap_or(value.len());
        let (number, unit) = value.split_at(split);
        let scale = match unit.trim() {
            "" | "Pa" => 1.0,
            "kPa" => 1e3,
            "MPa" => 1e6,
            "GPa" => 1e9,
            other => {
                return Err(AppError(format!(
                    "--target: unit \"{other}\" of {key}: use Pa, kPa, MPa or GPa"
                )))
            }
        };
        let v: f64 = number.trim().parse().map_err(|_| {
            AppError(format!(
                "--target: \"{value}\" of {key} is not a number; write e.g. {example}"
            ))
        })?;
        let slot = match key.trim() {
            "E" => &mut e,
            "nu" => &mut nu,
            "sigma_c" => &mut c,
            "sigma_t" => &mut t,
            other => {
                return Err(AppError(format!(
                    "--target: unknown property \"{other}\"; the properties are E, nu, sigma_c, sigma_t (e.g. {example})"
                )))
            }
        };
        *slot = Some(v * scale);
    }
    let need = |v: Option<f64>, name: &str| {
        v.filter(|v| v.is_finite() && *v > 0.0).ok_or_else(|| {
            AppError(format!(
                "--target needs a positive {name}; write e.g. {example}"
            ))
        })
    };
    let nu = need(nu, "nu")?;
    if nu >= 0.5 {
        return Err(AppError(format!("--target: nu = {nu} must be below 0.5")));
    }
    Ok(MacroProperties {
        young_modulus_pa: need(e, "E")?,
        poisson_ratio: nu,
        compressive_strength_pa: need(c, "sigma_c")?,
        tensile_strength_pa: need(t, "sigma_t")?,
    })
}

/// The material `calibrate` starts from without `--base`: density 2650 kg/m³, μ = 0.5, local
/// damping 0.7, the table's bond gap, three specimens of each test, 48 mean radii wide in 2D;
/// in 3D UCS cylinders 24 and Brazilian cylinders 29 mean radii across (a 3D Brazilian cylinder
/// 24 radii across, five particles thick, splits at a lower and more scattered load).
pub fn default_base(
    dim: Dimension,
    r_min: f64,
    r_max: f64,
    seed: u64,
    bond_gap: f64,
) -> RockMaterial {
    let r = 0.5 * (r_min + r_max);
    let (width, diameter) = match dim {
        Dimension::D2 => (48.0 * r, 48.0 * r),
        Dimension::D3 => (24.0 * r, 28.8 * r),
    };
    RockMaterial {
        name: "calibrated".into(),
        dimension: dim,
        micro: crate::scene::material_file::micro(2650.0, 1.0, 0.0, 1.0, 1.0, 0.5),
        packing: crate::scene::PackingSpec(PackingKind::Random {
            r_min,
            r_max,
            seed,
            solid_fraction: None,
        }),
        bond_gap: NonNegative(bond_gap),
        damping: crate::scene::default_damping(),
        lab: crate::scene::material_file::LabSpec {
            ucs_width: width,
            brazilian_diameter: diameter,
            specimens: 3,
            ..Default::default()
        },
        measured: None,
        thermal: None,
    }
}

/// Writes a relationships table as JSON, with `<stem>_elastic.png` and `<stem>_strength.png`
/// beside it.
pub fn write_table(table: &Relationships, path: &Path) -> Result<(), AppError> {
    let fail =
        |p: &Path, e: std::io::Error| AppError(format!("{}: cannot write: {e}", p.display()));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e))?;
    }
    let json = serde_json::to_string_pretty(table).expect("table serialises");
    crate::files::write_atomic(path, json.as_bytes()).map_err(|e| fail(path, e))?;
    let stem = path.with_extension("");
    for (plot, suffix) in table.plots().iter().zip(["elastic", "strength"]) {
        let png = std::path::PathBuf::from(format!("{}_{suffix}.png", stem.display()));
        crate::files::write_atomic(&png, &plot.png()).map_err(|e| fail(&png, e))?;
    }
    Ok(())
}

/// Target against achieved, one property a line.
pub fn comparison(c: &Calibration) -> String {
    type Row = (&'static str, fn(&MacroProperties) -> f64, &'static str);
    let rows: [Row; 4] = [
        ("E", |p| p.young_modulus_pa / 1e9, "GPa"),
        ("nu", |p| p.poisson_ratio, ""),
        ("sigma_c", |p| p.compressive_strength_pa / 1e6, "MPa"),
        ("sigma_t", |p| p.tensile_strength_pa / 1e6, "MPa"),
    ];
    let mut s = if c.specimens > 1 {
        format!(
            "property   target      achieved (mean ± std of {} specimens)   error\n",
            c.specimens
        )
    } else {
        String::from("property   target      achieved    error\n")
    };
    for ((name, value, unit), e) in rows.iter().zip(c.errors) {
        let spread = if c.specimens > 1 {
            format!("± {:<9.4}", value(&c.scatter))
        } else {
            String::new()
        };
        s.push_str(&format!(
            "{name:<10} {:<9.4} {:<9.4} {spread}{unit:<4} {:+.1} %\n",
            value(&c.target),
            value(&c.achieved),
            100.0 * e
        ));
    }
    s.push_str(&format!(
        "kn = {:.6e}  kt = {:.6e}  Rn = {:.6e}  Rt = {:.6e}",
        c.material.kn, c.material.kt, c.material.rn, c.material.rt
    ));
    s
}

/// Writes the calibrated material file (re-read to check it) and `<file>.calibration.json`.
pub fn write_calibration(
    material: &RockMaterial,
    calibration: &Calibration,
    path: &Path,
    command: &str,
) -> Result<(), AppError> {
    let fail =
        |p: &Path, e: std::io::Error| AppError(format!("{}: cannot write: {e}", p.display()));
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| fail(dir, e))?;
    }
    let mut header = format!("Written by: {command}\n");
    header.push_str(&comparison(calibration));
    for note in &calibration.notes {
        header.push_str(&format!("\nnote: {note}"));
    }
    let text = crate::scene::material_file::to_ron(material, &header);
    MaterialFile::parse(path, text.clone())
        .map_err(|e| AppError(format!("the calibrated material does not read back: {e}")))?;
    crate::files::write_atomic(path, text.as_bytes()).map_err(|e| fail(path, e))?;
    let report = std::path::PathBuf::from(format!("{}.calibration.json", path.display()));
    let json = serde_json::to_string_pretty(calibration).expect("calibration serialises");
    crate::files::write_atomic(&report, json.as_bytes()).map_err(|e| fail(&report, e))
}

/// `material` carried over to packings of radii `r_min..r_max` by the similarity rule of this
/// module's groups (2D: kn, kt unchanged, Rn, Rt ∝ r̄; 3D: kn, kt ∝ r̄, Rn, Rt ∝ r̄²), with its
/// laboratory specimens scaled alike. Its measured properties hold by that rule for a packing
/// of the same radius ratio; they are dropped, to be measured again with `rockcut lab`.
pub fn scaled(material: &RockMaterial, r_min: f64, r_max: f64) -> Result<RockMaterial, AppError> {
    let PackingKind::Random {
        r_min: a,
        r_max: b,
        seed,
        solid_fraction,
    } = material.packing.0
    else {
        return Err(AppError(
            "only a material calibrated on a Random packing can be scaled; recalibrate with `rockcut calibrate`".into(),
        ));
    };
    if !(r_min > 0.0 && r_max >= r_min) {
        return Err(AppError(format!(
            "the radii {r_min}..{r_max} m must be positive and r_min ≤ r_max"
        )));
    }
    if ((r_max / r_min) / (b / a) - 1.0).abs() > 0.01 {
        return Err(AppError(format!(
            "radius ratio {:.3} differs from the material's {:.3}: the dimensionless groups depend on it; keep r_max/r_min or recalibrate with `rockcut calibrate`",
            r_max / r_min,
            b / a
        )));
    }
    let s = (r_min + r_max) / (a + b);
    let (stiffness, strength) = material.dimension.size_scaling(s);
    let mut out = material.clone();
    out.micro.kn = Positive(material.micro.kn.0 * stiffness);
    out.micro.kt = NonNegative(material.micro.kt.0 * stiffness);
    out.micro.rn = Positive(material.micro.rn.0 * strength);
    out.micro.rt = Positive(material.micro.rt.0 * strength);
    out.packing = PackingSpec(PackingKind::Random {
        r_min,
        r_max,
        seed,
        solid_fraction,
    });
    for length in [
        &mut out.lab.ucs_width,
        &mut out.lab.ucs_height,
        &mut out.lab.brazilian_diameter,
        &mut out.lab.brazilian_thickness,
    ] {
        *length *= s;
    }
    out.measured = None;
    Ok(out)
}
