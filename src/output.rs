//! Run outputs: atomic file writing, the wall force history and the run summary.

use std::io::Write;
use std::path::{Path, PathBuf};

use bevy_ecs::prelude::*;
use glam::DVec3;
use serde::Serialize;

use rockcut_systems::params::SimClock;
use rockcut_systems::walls::{Wall, WallLoad, WallOrder};

/// Writes `contents` to `path` through a temporary file in the same folder and a rename, so that
/// a reader (or a crash) never sees a half-written file.
pub fn write_atomic(path: &Path, contents: &[u8]) -> std::io::Result<()> {
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("out");
    let tmp: PathBuf = dir.join(format!(".{name}.partial"));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(contents)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// One wall's force time series: rows of t, F (N) and M (N·m) exerted by the particles.
#[derive(Clone, Debug, Default)]
pub struct WallSeries {
    pub name: String,
    pub normal: DVec3,
    pub rows: Vec<[f64; 7]>,
}

/// Force history of every wall, sampled every `interval` steps (Output stage).
#[derive(Resource, Clone, Debug)]
pub struct ForceHistory {
    pub interval: u64,
    pub walls: Vec<WallSeries>,
}

impl ForceHistory {
    pub fn new(interval: u64) -> Self {
        Self {
            interval,
            walls: Vec::new(),
        }
    }

    pub fn csv(series: &WallSeries) -> String {
        let mut s = String::from("t,fx,fy,fz,mx,my,mz\n");
        for r in &series.rows {
            let cells: Vec<String> = r.iter().map(|v| format!("{v:.9e}")).collect();
            s.push_str(&cells.join(","));
            s.push('\n');
        }
        s
    }

    /// File name of a wall's CSV series.
    pub fn csv_name(series: &WallSeries) -> String {
        format!("forces_{}.csv", series.name)
    }
}

/// Output stage: appends the current wall loads every `interval` steps.
pub fn record_wall_forces(
    clock: Res<SimClock>,
    mut history: ResMut<ForceHistory>,
    order: Res<WallOrder>,
    walls: Query<(&Wall, &WallLoad)>,
) {
    if !clock.step.is_multiple_of(history.interval) {
        return;
    }
    let walls: Vec<_> = order.0.iter().filter_map(|&e| walls.get(e).ok()).collect();
    if history.walls.len() != walls.len() {
        history.walls = walls
            .iter()
            .map(|(w, _)| WallSeries {
                name: w.name.clone(),
                normal: w.normal,
                rows: Vec::new(),
            })
            .collect();
    }
    for (series, (_, load)) in history.walls.iter_mut().zip(walls) {
        let (f, m) = (load.force, load.moment);
        series.rows.push([clock.time, f.x, f.y, f.z, m.x, m.y, m.z]);
    }
}

/// What the summary says of one wall's force history.
#[derive(Clone, Debug, Serialize)]
pub struct WallForceSummary {
    pub name: String,
    pub samples: usize,
    /// Largest |F| (N).
    pub peak_force_n: f64,
    /// Largest force pressing on the wall along its normal, −F·n (N).
    pub peak_normal_force_n: f64,
    /// Mean force vector over the run (N).
    pub mean_force_n: [f64; 3],
    /// Force vector at the last sample (N).
    pub final_force_n: [f64; 3],
}

impl WallForceSummary {
    pub fn of(series: &WallSeries) -> Self {
        let force = |r: &[f64; 7]| DVec3::new(r[1], r[2], r[3]);
        let n = series.rows.len().max(1) as f64;
        let mean = series.rows.iter().map(force).sum::<DVec3>() / n;
        Self {
            name: series.name.clone(),
            samples: series.rows.len(),
            peak_force_n: series
                .rows
                .iter()
                .map(|r| force(r).length())
                .fold(0.0, f64::max),
            peak_normal_force_n: series
                .rows
                .iter()
                .map(|r| -force(r).dot(series.normal))
                .fold(0.0, f64::max),
            mean_force_n: mean.to_array(),
            final_force_n: series
                .rows
                .last()
                .map(|r| force(r).to_array())
                .unwrap_or_default(),
        }
    }
}
