//! A series of laboratory specimens: the same test on `lab.specimens` packings of one material
//! (seeds s, s+1, …), as a rock laboratory tests several cores of one rock. Bonded-particle
//! specimens of a few hundred particles scatter (a Brazilian disc's σt by tens of per cent
//! from seed to seed), so the series' mean is the material's property and its standard
//! deviation says how far to trust it.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use serde::Serialize;

use rockcut_systems::packing::PackingKind;
use rockcut_systems::params::Dimension;

use crate::error::AppError;
use crate::files::write_files_into;
use crate::lab::{run_lab, CurvePoint, LabOptions, LabOverrides, LabResult, LabTest};
use crate::scene::material_file::{MaterialFile, RockMaterial};
use crate::view::plot::{LinePlot, Series};
use crate::view::rerun_log::RerunMode;

/// Mean, sample standard deviation and the specimens' values of one property.
#[derive(Clone, Debug, Serialize)]
pub struct Scatter {
    pub mean: f64,
    /// Sample standard deviation (0 for one specimen).
    pub std: f64,
    pub values: Vec<f64>,
}

impl Scatter {
    pub fn of(values: Vec<f64>) -> Option<Self> {
        if values.is_empty() {
            return None;
        }
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        let std = if values.len() > 1 {
            (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
        } else {
            0.0
        };
        Some(Self { mean, std, values })
    }

    /// Standard deviation over mean.
    pub fn variation(&self) -> f64 {
        self.std / self.mean.abs()
    }
}

/// The specimens of one test, in seed order.
#[derive(Clone, Debug)]
pub struct LabSeries {
    pub test: LabTest,
    pub material: String,
    pub dimension: Dimension,
    /// Specimens asked for; fewer ran if the series was interrupted.
    pub requested: usize,
    pub seeds: Vec<u64>,
    pub specimens: Vec<LabResult>,
}

/// The packings of a series: the material's own and the next `n − 1` seeds.
fn specimen_materials(material: &RockMaterial) -> Result<Vec<(u64, RockMaterial)>, String> {
    let n = material.lab.specimens;
    match material.packing.0 {
        PackingKind::Random {
            r_min,
            r_max,
            seed,
            solid_fraction,
        } => Ok((seed..seed + n as u64)
            .map(|s| {
                let mut m = material.clone();
                m.packing.0 = PackingKind::Random {
                    r_min,
                    r_max,
                    seed: s,
                    solid_fraction,
                };
                (s, m)
            })
            .collect()),
        PackingKind::Regular { .. } if n == 1 => Ok(vec![(0, material.clone())]),
        PackingKind::Regular { .. } => Err(format!(
            "lab.specimens = {n}, but a regular packing gives the same specimen every time; use specimens: 1 or a Random packing"
        )),
    }
}

/// The material files of a series' specimens, by seed ([`specimen_materials`]), each with
/// `file`'s path and text, so that errors point into it; the error points at `specimens`.
pub(crate) fn specimen_files(file: &MaterialFile) -> Result<Vec<(u64, MaterialFile)>, AppError> {
    let materials = specimen_materials(&file.material).map_err(|m| {
        AppError::from(crate::scene::error_at(
            &file.path,
            &file.text,
            "specimens",
            0,
            m,
        ))
    })?;
    Ok(materials
        .into_iter()
        .map(|(seed, material)| {
            let specimen = MaterialFile {
                path: file.path.clone(),
                text: file.text.clone(),
                material,
            };
            (seed, specimen)
        })
        .collect())
}

/// Runs `lab.specimens` specimens of `file`'s material one after the other. With a recording,
/// each specimen's goes beside its results (`specimen_<seed>/recording.rrd`) when there are
/// several. An interrupted specimen ends the series; the finished ones are kept.
pub fn run_lab_series(
    file: &MaterialFile,
    test: LabTest,
    opts: &LabOptions,
    stop: &AtomicBool,
) -> Result<LabSeries, AppError> {
    let specimens = specimen_files(file)?;
    let n = specimens.len();
    let mut series = LabSeries {
        test,
        material: file.material.name.clone(),
        dimension: file.material.dimension,
        requested: n,
        seeds: Vec::new(),
        specimens: Vec::new(),
    };
    for (k, (seed, specimen)) in specimens.into_iter().enumerate() {
        if stop.load(Ordering::Relaxed) {
            break;
        }
        let mut o = opts.clone();
        if n > 1 {
            if let Some(r) = &opts.recording {
                let folder = specimen_folder(r.parent().unwrap_or(Path::new(".")), seed);
                std::fs::create_dir_all(&folder)
                    .map_err(|e| AppError(format!("{}: cannot create: {e}", folder.display())))?;
                o.recording = Some(folder.join("recording.rrd"));
            }
            if opts.progress {
                eprintln!("specimen {} of {n} (seed {seed})", k + 1);
            }
        }
        let result = run_lab(&specimen, test, &o, stop)?;
        let completed = result.completed;
        series.seeds.push(seed);
        series.specimens.push(result);
        if !completed {
            break;
        }
    }
    Ok(series)
}

/// Where a specimen of a series writes its results.
pub fn specimen_folder(out: &Path, seed: u64) -> std::path::PathBuf {
    out.join(format!("specimen_{seed}"))
}

/// The `summary.json` of a series of several specimens.
#[derive(Serialize)]
struct SeriesSummary<'a> {
    test: LabTest,
    material: &'a str,
    dimension: Dimension,
    specimens: usize,
    seeds: &'a [u64],
    /// Specimens that failed (the others kept their load to the end of the run).
    failed: usize,
    /// Whether every specimen ran to its end.
    completed: bool,
    /// Means over the specimens.
    young_modulus_pa: Option<f64>,
    poisson_ratio: Option<f64>,
    peak_stress_pa: Option<f64>,
    tensile_strength_pa: Option<f64>,
    scatter: BTreeMap<&'static str, Scatter>,
    /// Folders with each specimen's summary, curve and recording.
    specimen_folders: Vec<String>,
}

/// The colours of a series' specimens in its plots, one after the other.
pub(crate) const COLORS: [[u8; 3]; 6] = [
    [31, 119, 180],
    [214, 39, 40],
    [44, 160, 44],
    [148, 103, 189],
    [255, 127, 14],
    [140, 86, 75],
];

/// The plot series of a series' `k`-th specimen, packed with `seed`, in its colour.
pub(crate) fn specimen_series(k: usize, seed: u64, points: Vec<(f64, f64)>) -> Series {
    Series {
        label: format!("seed {seed}"),
        points,
        color: COLORS[k % COLORS.len()],
    }
}

impl LabSeries {
    /// The scatter of one property over the specimens that measured it.
    pub fn scatter(&self, property: impl Fn(&LabResult) -> Option<f64>) -> Option<Scatter> {
        Scatter::of(self.specimens.iter().filter_map(property).collect())
    }

    fn scatters(&self) -> BTreeMap<&'static str, Scatter> {
        type Property = (&'static str, fn(&LabResult) -> Option<f64>);
        let properties: [Property; 4] = [
            ("young_modulus_pa", |r| r.young_modulus_pa),
            ("poisson_ratio", |r| r.poisson_ratio),
            ("peak_stress_pa", |r| r.peak_stress_pa),
            ("tensile_strength_pa", |r| r.tensile_strength_pa),
        ];
        properties
            .into_iter()
            .filter_map(|(name, f)| self.scatter(f).map(|s| (name, s)))
            .collect()
    }

    /// Whether every specimen asked for ran to its end.
    pub fn completed(&self) -> bool {
        self.specimens.len() == self.requested && self.specimens.iter().all(|r| r.completed)
    }

    /// Every specimen's curve in one plot: stress against gauge strain (UCS) or platen strain
    /// (Brazilian).
    fn plot(&self) -> LinePlot {
        let strain = |c: &CurvePoint| match self.test {
            LabTest::Ucs => c.axial_strain,
            LabTest::Brazilian => c.platen_strain,
        };
        LinePlot {
            title: format!(
                "{:?} {} ({:?}), {} specimens",
                self.test,
                self.material,
                self.dimension,
                self.specimens.len()
            ),
            x_label: match self.test {
                LabTest::Ucs => "axial strain, gauges (%)".into(),
                LabTest::Brazilian => "platen strain (%)".into(),
            },
            y_label: match self.test {
                LabTest::Ucs => "axial stress σ (MPa)".into(),
                LabTest::Brazilian => "σt = 2F/(πDt) (MPa)".into(),
            },
            series: self
                .specimens
                .iter()
                .zip(&self.seeds)
                .enumerate()
                .map(|(k, (r, &seed))| {
                    let points = r
                        .curve
                        .iter()
                        .map(|c| (100.0 * strain(c), c.stress_pa / 1e6));
                    specimen_series(k, seed, points.collect())
                })
                .collect(),
        }
    }

    /// Writes the results into `out`: those of a single specimen as `LabResult::write` does;
    /// for several, each specimen's into `specimen_<seed>/` and the means, scatter and an
    /// overlay of the curves into `out` itself.
    pub fn write(&self, out: &Path) -> Result<(), AppError> {
        if let ([single], 1) = (self.specimens.as_slice(), self.requested) {
            return single.write(out);
        }
        let mut folders = Vec::new();
        for (r, &seed) in self.specimens.iter().zip(&self.seeds) {
            let folder = specimen_folder(out, seed);
            r.write(&folder)?;
            folders.push(folder.display().to_string());
        }
        let scatter = self.scatters();
        let mean = |name: &str| scatter.get(name).map(|s| s.mean);
        let summary = SeriesSummary {
            test: self.test,
            material: &self.material,
            dimension: self.dimension,
            specimens: self.specimens.len(),
            seeds: &self.seeds,
            failed: self.specimens.iter().filter(|r| r.failed).count(),
            completed: self.completed(),
            young_modulus_pa: mean("young_modulus_pa"),
            poisson_ratio: mean("poisson_ratio"),
            peak_stress_pa: mean("peak_stress_pa"),
            tensile_strength_pa: mean("tensile_strength_pa"),
            scatter,
            specimen_folders: folders,
        };
        write_files_into(
            out,
            &[
                ("curves.png", self.plot().png()),
                (
                    "summary.json",
                    serde_json::to_string_pretty(&summary)
                        .expect("summary serialises")
                        .into_bytes(),
                ),
            ],
        )
    }

    /// A few lines for the terminal: each specimen, then the mean ± standard deviation.
    pub fn report(&self) -> String {
        if let ([single], 1) = (self.specimens.as_slice(), self.requested) {
            return single.report();
        }
        let mut s = String::new();
        for (r, seed) in self.specimens.iter().zip(&self.seeds) {
            s.push_str(&format!(
                "seed {seed}: {}\n",
                r.report().replace('\n', "\n  ")
            ));
        }
        let line = |name: &str, scale: f64, unit: &str| {
            self.scatters().get(name).map(|x| {
                format!(
                    "  {name} = {:.4} ± {:.4} {unit} ({:.1} %)\n",
                    x.mean / scale,
                    x.std / scale,
                    100.0 * x.variation()
                )
            })
        };
        s.push_str(&format!(
            "mean ± standard deviation of {} specimens:\n",
            self.specimens.len()
        ));
        for (name, scale, unit) in [
            ("young_modulus_pa", 1e9, "GPa"),
            ("poisson_ratio", 1.0, ""),
            ("peak_stress_pa", 1e6, "MPa"),
            ("tensile_strength_pa", 1e6, "MPa"),
        ] {
            s.push_str(&line(name, scale, unit).unwrap_or_default());
        }
        s.trim_end().to_owned()
    }
}

/// `rockcut lab ucs|brazilian`: a series of one test on a material file, with the command
/// line's changes.
pub struct SeriesCommand {
    pub material: PathBuf,
    pub test: LabTest,
    /// The output folder; default `runs/<material>_<test>`.
    pub out: Option<PathBuf>,
    pub overrides: LabOverrides,
    pub rerun: RerunMode,
    pub progress: bool,
}

/// Runs `cmd`'s series and writes its files; the series and the folder they are in.
pub fn run_command(
    cmd: &SeriesCommand,
    stop: &AtomicBool,
) -> Result<(LabSeries, PathBuf), AppError> {
    let test = cmd.test;
    let mut file = MaterialFile::load(&cmd.material)?;
    cmd.overrides.apply(&mut file.material, test)?;
    let out = cmd.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!(
            "{}_{}",
            file.material.name,
            format!("{test:?}").to_lowercase()
        ))
    });
    let opts = LabOptions {
        rerun: cmd.rerun.clone(),
        recording: Some(out.join("recording.rrd")),
        progress: cmd.progress,
        ..LabOptions::default()
    };
    std::fs::create_dir_all(&out)
        .map_err(|e| AppError(format!("{}: cannot create: {e}", out.display())))?;
    let series = run_lab_series(&file, test, &opts, stop)?;
    series.write(&out)?;
    Ok((series, out))
}
