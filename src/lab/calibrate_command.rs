//! `rockcut sweep` and `rockcut calibrate` from their command-line values: the values checked,
//! the base material and the relationships table found, the sweep or the calibration run and
//! its files written.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use rockcut_systems::params::Dimension;

use crate::error::AppError;
use crate::lab::calibrate::{self, CalibrationRequest, Relationships, StrengthPriority};
use crate::lab::{parse_radii, LabOverrides, LabTest};
use crate::scene::material_file::{MaterialFile, RockMaterial};
use crate::scene::{BondRadiusRatio, MomentSpec, UnitFraction};

/// The shipped relationships table of a dimension.
pub fn default_table(dim: Dimension) -> PathBuf {
    PathBuf::from(match dim {
        Dimension::D2 => "assets/relationships_2d.json",
        Dimension::D3 => "assets/relationships_3d.json",
    })
}

/// `rockcut sweep`'s values.
pub struct SweepCommand {
    pub material: PathBuf,
    /// The table to write [default: [`default_table`]].
    pub out: Option<PathBuf>,
    pub kt_over_kn: Option<Vec<f64>>,
    pub rt_over_rn: Option<Vec<f64>>,
    /// `--moments λ[,β]`.
    pub moments: Option<Vec<f64>>,
}

/// Runs the sweep and writes its table and plots; the table's path. Ctrl-C ends the running
/// lab test; the rows finished before it make the table.
pub fn run_sweep(
    cmd: &SweepCommand,
    stop: &AtomicBool,
    report: impl FnMut(&str),
) -> Result<PathBuf, AppError> {
    let mut file = MaterialFile::load(&cmd.material)?;
    if let Some(values) = &cmd.moments {
        file.material.micro.moments = Some(parse_moments(values)?);
    }
    let mut plan = calibrate::SweepPlan::default();
    for (given, into) in [
        (&cmd.kt_over_kn, &mut plan.kt_over_kn),
        (&cmd.rt_over_rn, &mut plan.rt_over_rn),
    ] {
        if let Some(values) = given {
            let mut sorted = values.clone();
            sorted.sort_by(f64::total_cmp);
            if values.len() < 2
                || sorted != *values
                || values.iter().any(|v| !(v.is_finite() && *v > 0.0))
            {
                return Err(AppError("--kt-over-kn and --rt-over-rn take at least two positive values in increasing order, e.g. 0.1,0.5,1".into()));
            }
            into.clone_from(values);
        }
    }
    let out = cmd
        .out
        .clone()
        .unwrap_or_else(|| default_table(file.material.dimension));
    let table = calibrate::sweep(&file.material, &plan, stop, report)?;
    calibrate::write_table(&table, &out)?;
    Ok(out)
}

/// `--moments λ[,β]`: bonds that carry moments.
pub fn parse_moments(values: &[f64]) -> Result<MomentSpec, AppError> {
    let refuse = |why: String| {
        AppError(format!(
            "--moments {}: {why}; give the radius ratio and optionally the moment-contribution factor, e.g. --moments 1.0,0.4",
            values.iter().map(f64::to_string).collect::<Vec<_>>().join(",")
        ))
    };
    let (&ratio, beta) = match values {
        [ratio] => (ratio, 1.0),
        [ratio, beta] => (ratio, *beta),
        _ => return Err(refuse("one or two values".into())),
    };
    Ok(MomentSpec {
        radius_ratio: BondRadiusRatio::try_from(ratio).map_err(refuse)?,
        moment_contribution: UnitFraction::try_from(beta)
            .map_err(|e| refuse(format!("moment_contribution {e}")))?,
    })
}

/// `rockcut calibrate`'s values (their meanings: `rockcut calibrate --help`).
pub struct CalibrateCommand {
    pub dim: u8,
    pub radii: String,
    pub target: String,
    pub base: Option<PathBuf>,
    pub moments: Option<Vec<f64>>,
    pub table: Option<PathBuf>,
    pub out: Option<PathBuf>,
    pub name: Option<String>,
    pub rt_over_rn: Option<f64>,
    pub kt_over_kn: Option<f64>,
    pub priority: StrengthPriority,
    pub tolerance: f64,
    pub iterations: usize,
    pub seed: u64,
    pub specimens: Option<usize>,
    /// The command line, written into the material file's header.
    pub command_line: String,
}

/// What a calibration wrote.
pub struct CalibrateOutcome {
    pub out: PathBuf,
    /// Target against achieved, per property.
    pub comparison: String,
    pub converged: bool,
}

/// Runs the calibration and writes the material file. Ctrl-C ends the running verification
/// run; the best finished one is written.
pub fn run_calibrate(
    cmd: &CalibrateCommand,
    stop: &AtomicBool,
    report: impl FnMut(&str),
) -> Result<CalibrateOutcome, AppError> {
    let dim = match cmd.dim {
        2 => Dimension::D2,
        3 => Dimension::D3,
        other => return Err(AppError(format!("--dim {other}: use 2 or 3"))),
    };
    let request = cmd.request()?;
    // Without --table: the shipped table, from the source tree when run there (a sweep may
    // have renewed it), else the copy built into the binary.
    let table = match &cmd.table {
        Some(path) => Relationships::load(path)?,
        None if default_table(dim).exists() => Relationships::load(&default_table(dim))?,
        None => Relationships::shipped(dim),
    };
    let out = cmd.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(match dim {
            Dimension::D2 => "calibrated_2d.ron",
            Dimension::D3 => "calibrated_3d.ron",
        })
    });
    let base = cmd.base_material(dim, &table, &out)?;
    let (material, calibration) = calibrate::calibrate(&base, &table, &request, stop, report)?;
    calibrate::write_calibration(&material, &calibration, &out, &cmd.command_line)?;
    Ok(CalibrateOutcome {
        out,
        comparison: calibrate::comparison(&calibration),
        converged: calibration.converged,
    })
}

impl CalibrateCommand {
    /// The targets, ratios, priority and stopping rule, checked.
    fn request(&self) -> Result<CalibrationRequest, AppError> {
        if !(self.tolerance > 0.0 && self.tolerance < 1.0) || self.iterations == 0 {
            return Err(AppError(
                "--tolerance must lie in (0, 1) and --iterations be at least 1".into(),
            ));
        }
        for (flag, value, example) in [
            ("--rt-over-rn", self.rt_over_rn, 4.0),
            ("--kt-over-kn", self.kt_over_kn, 0.15),
        ] {
            if value.is_some_and(|v| !(v.is_finite() && v > 0.0)) {
                return Err(AppError(format!(
                    "{flag} {}: give a positive ratio, e.g. {flag} {example}",
                    value.unwrap_or_default()
                )));
            }
        }
        Ok(CalibrationRequest {
            target: calibrate::parse_targets(&self.target)?,
            rt_over_rn: self.rt_over_rn,
            kt_over_kn: self.kt_over_kn,
            priority: self.priority,
            tolerance: self.tolerance,
            max_iterations: self.iterations,
        })
    }

    /// The material to start from: `--base`, or the table's bond network and bond law, with
    /// `--moments`, the radii, seed and specimens applied, named after `out` unless `--name`
    /// is given.
    fn base_material(
        &self,
        dim: Dimension,
        table: &Relationships,
        out: &Path,
    ) -> Result<RockMaterial, AppError> {
        let (r_min, r_max) = parse_radii(&self.radii)?;
        let mut base = match &self.base {
            Some(path) => {
                let file = MaterialFile::load(path)?;
                if file.material.dimension != dim {
                    return Err(AppError(format!(
                        "{}: the base material is {:?} but --dim is {}",
                        path.display(),
                        file.material.dimension,
                        dim.spatial_dims()
                    )));
                }
                file.material
            }
            None => {
                let mut base =
                    calibrate::default_base(dim, r_min, r_max, self.seed, table.bond_gap);
                base.micro.moments = table.moments();
                base
            }
        };
        if let Some(values) = &self.moments {
            base.micro.moments = Some(parse_moments(values)?);
        }
        LabOverrides {
            radii: Some((r_min, r_max)),
            seed: Some(self.seed),
            specimens: self.specimens,
            ..Default::default()
        }
        .apply(&mut base, LabTest::Ucs)?;
        base.name = self.name.clone().unwrap_or_else(|| {
            out.file_stem()
                .map_or("calibrated".into(), |s| s.to_string_lossy().into_owned())
        });
        Ok(base)
    }
}
