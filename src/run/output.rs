//! Run outputs: atomic file writing, the wall force history and the run summary.

use std::path::Path;

use bevy_ecs::prelude::*;
use glam::DVec3;
use serde::Serialize;

use rockcut_systems::bonds::Bonds;
use rockcut_systems::fragments::Clusters;
use rockcut_systems::params::Dimension;
use rockcut_systems::params::SimClock;
use rockcut_systems::particles::Particles;
use rockcut_systems::supports::{Support, SupportLoad, SupportOrder};
use rockcut_systems::tools::{Tool, ToolLoad, ToolOrder};
use rockcut_systems::walls::{Wall, WallLoad, WallOrder};

use crate::csv_table::table;
use crate::run::csv_log::{header, CsvLog, Log, Logs};
use crate::run::steady_cut::{lowpass, phases, ForceStats, Sample, SteadyRule};
use crate::scene::tool_frame::ToolFrame;

/// What `rockcut run` writes into a run folder, by name or by extension.
const RUN_OUTPUT_NAMES: [&str; 5] = [
    "summary.json",
    "scene.ron",
    "checkpoint.rcp",
    "report.html",
    "run.pvd",
];
const RUN_OUTPUT_EXTENSIONS: [&str; 7] = ["csv", "png", "stl", "obj", "rrd", "vtu", "vtp"];

/// Makes `out` ready for a new run: created, and the outputs of an earlier run there removed
/// (only when it is a run folder: one holding a `summary.json` or a `scene.ron`), so that no
/// old file passes for this run's.
pub fn clear_run_folder(out: &Path) -> Result<(), crate::error::AppError> {
    let io = |what: &str, path: &Path, e: std::io::Error| {
        crate::error::AppError(format!("{}: cannot {what}: {e}", path.display()))
    };
    std::fs::create_dir_all(out).map_err(|e| io("create the output folder", out, e))?;
    let is_run_folder = ["summary.json", "scene.ron"]
        .iter()
        .any(|n| out.join(n).exists());
    if !is_run_folder {
        return Ok(());
    }
    let entries = std::fs::read_dir(out).map_err(|e| io("list", out, e))?;
    for entry in entries.flatten() {
        let path = entry.path();
        let name = entry.file_name().to_string_lossy().into_owned();
        let ours = RUN_OUTPUT_NAMES.contains(&name.as_str())
            || path
                .extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| RUN_OUTPUT_EXTENSIONS.contains(&e));
        if ours && path.is_file() {
            std::fs::remove_file(&path).map_err(|e| io("remove the old output", &path, e))?;
        } else if name == crate::run::vtk_output::VTK_FOLDER && path.is_dir() {
            std::fs::remove_dir_all(&path).map_err(|e| io("remove the old output", &path, e))?;
        }
    }
    Ok(())
}

/// A 64-bit FNV-1a hash of every particle's position, velocity and spin, bit for bit, as hex:
/// two runs with equal digests ended in the same state.
pub fn state_digest(particles: &Particles) -> String {
    let mut hash: u64 = 0xcbf2_9ce4_8422_2325;
    let vectors = particles
        .position
        .iter()
        .chain(&particles.velocity)
        .chain(&particles.angular_velocity);
    for v in vectors {
        for x in v.to_array() {
            for byte in x.to_bits().to_le_bytes() {
                hash ^= u64::from(byte);
                hash = hash.wrapping_mul(0x0100_0000_01b3);
            }
        }
    }
    format!("{hash:016x}")
}

/// One wall's force time series: rows of t, F (N) and M (N·m) exerted by the particles.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct WallSeries {
    pub name: String,
    pub normal: DVec3,
    pub rows: CsvLog<7>,
}

impl WallSeries {
    /// `forces_<name>.csv`.
    fn log(&mut self) -> Log<'_> {
        let columns = header(&["t", "fx", "fy", "fz", "mx", "my", "mz"]);
        (format!("forces_{}.csv", self.name), columns, &mut self.rows)
    }
}

/// One tool's force history: the global rows as for a wall, and the force in the tool's frame.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ToolSeries {
    pub series: WallSeries,
    pub frame: ToolFrame,
    /// Rows of t, the three frame components (N), the tool's travel (m) and its contact count.
    pub frame_rows: CsvLog<6>,
    /// Where the tool's reference point was at the last sample.
    pub last_position: Option<DVec3>,
}

impl ToolSeries {
    /// The engagement part of each sample, for the steady-cut rule.
    pub fn samples(&self) -> Vec<Sample> {
        self.frame_rows
            .iter()
            .map(|r| Sample {
                t: r[0],
                travel_m: r[4],
                contacts: r[5],
            })
            .collect()
    }
}

/// Force history of every wall and tool, sampled every `interval` steps (Output stage).
#[derive(Resource, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ForceHistory {
    pub interval: u64,
    pub walls: Vec<WallSeries>,
    pub tools: Vec<ToolSeries>,
    /// The supports' reactions on the rock (force and moment about the held particles'
    /// centroid), as for a wall.
    #[serde(default)]
    pub supports: Vec<WallSeries>,
}

impl ForceHistory {
    pub fn new(interval: u64, frames: Vec<ToolFrame>) -> Self {
        Self {
            interval,
            walls: Vec::new(),
            supports: Vec::new(),
            tools: frames
                .into_iter()
                .map(|frame| ToolSeries {
                    series: WallSeries::default(),
                    frame,
                    frame_rows: CsvLog::default(),
                    last_position: None,
                })
                .collect(),
        }
    }

    /// Each CSV file of the history: `forces_<name>.csv` of every wall, tool and support, and
    /// `forces_<tool>_tool_frame.csv`.
    pub fn logs(&mut self) -> Logs<'_> {
        let global = WallSeries::log;
        let mut out: Logs = self.walls.iter_mut().map(global).collect();
        for t in &mut self.tools {
            let [a, b, c] = &t.frame.labels;
            let columns = header(&["t", a, b, c, "travel_m", "contacts"]);
            let name = format!("forces_{}_tool_frame.csv", t.series.name);
            out.push((name, columns, &mut t.frame_rows));
            out.push(global(&mut t.series));
        }
        out.extend(self.supports.iter_mut().map(global));
        out
    }
}

/// Output stage: appends the current wall, tool and support loads every `interval` steps.
#[allow(clippy::too_many_arguments)]
pub fn record_forces(
    clock: Res<SimClock>,
    mut history: ResMut<ForceHistory>,
    order: Res<WallOrder>,
    walls: Query<(&Wall, &WallLoad)>,
    tool_order: Res<ToolOrder>,
    tools: Query<(&Tool, &ToolLoad)>,
    support_order: Option<Res<SupportOrder>>,
    supports: Query<(&Support, &SupportLoad)>,
) {
    if !clock.step.is_multiple_of(history.interval) {
        return;
    }
    let history = &mut *history;
    for (t, (tool, load)) in history
        .tools
        .iter_mut()
        .zip(tool_order.0.iter().filter_map(|&e| tools.get(e).ok()))
    {
        let (f, m) = (load.force, load.moment);
        t.series.name.clone_from(&tool.name);
        t.series
            .rows
            .push([clock.time, f.x, f.y, f.z, m.x, m.y, m.z]);
        let [a, b, c] = t.frame.components(tool, f);
        let step = t
            .last_position
            .map_or(0.0, |p| (tool.position - p).length());
        t.last_position = Some(tool.position);
        let travel = t.frame_rows.last().map_or(0.0, |r| r[4]) + step;
        t.frame_rows
            .push([clock.time, a, b, c, travel, load.contacts as f64]);
    }
    let walls: Vec<_> = order.0.iter().filter_map(|&e| walls.get(e).ok()).collect();
    if history.walls.len() != walls.len() {
        history.walls = walls
            .iter()
            .map(|(w, _)| WallSeries {
                name: w.name.clone(),
                normal: w.normal,
                rows: CsvLog::default(),
            })
            .collect();
    }
    for (series, (_, load)) in history.walls.iter_mut().zip(walls) {
        let (f, m) = (load.force, load.moment);
        series.rows.push([clock.time, f.x, f.y, f.z, m.x, m.y, m.z]);
    }
    let Some(support_order) = support_order else {
        return;
    };
    let supports: Vec<_> = support_order
        .0
        .iter()
        .filter_map(|&e| supports.get(e).ok())
        .collect();
    if history.supports.len() != supports.len() {
        history.supports = supports
            .iter()
            .map(|(s, _)| WallSeries {
                name: s.name.clone(),
                normal: DVec3::ZERO,
                rows: CsvLog::default(),
            })
            .collect();
    }
    for (series, (_, load)) in history.supports.iter_mut().zip(supports) {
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

impl WallSeries {
    /// The force of row `r` (N).
    fn force(r: &[f64; 7]) -> DVec3 {
        DVec3::new(r[1], r[2], r[3])
    }

    /// Largest |F| over the series (N).
    pub fn peak_force(&self) -> f64 {
        self.rows
            .iter()
            .map(|r| Self::force(r).length())
            .fold(0.0, f64::max)
    }

    /// Mean force vector over the series (N).
    pub fn mean_force(&self) -> DVec3 {
        self.rows.iter().map(Self::force).sum::<DVec3>() / self.rows.len().max(1) as f64
    }
}

impl WallForceSummary {
    pub fn of(series: &WallSeries) -> Self {
        Self {
            name: series.name.clone(),
            samples: series.rows.len(),
            peak_force_n: series.peak_force(),
            peak_normal_force_n: series
                .rows
                .iter()
                .map(|r| -WallSeries::force(r).dot(series.normal))
                .fold(0.0, f64::max),
            mean_force_n: series.mean_force().to_array(),
            final_force_n: series
                .rows
                .last()
                .map(|r| WallSeries::force(r).to_array())
                .unwrap_or_default(),
        }
    }
}

/// One force component of a tool: over the whole run, over the start-up transient and over the
/// steady cut (N; 2D per m of thickness).
#[derive(Clone, Debug, Serialize)]
pub struct ComponentStats {
    pub component: String,
    pub run_mean_n: f64,
    /// The largest value of the run, the first impact included.
    pub run_peak_n: f64,
    /// The largest value from the first contact to the steady cut; null without contact.
    pub transient_peak_n: Option<f64>,
    /// Over the steady cut; null when the run ends before it.
    pub steady: Option<ForceStats>,
}

/// Where a tool's cut was steady, by the rule of [`crate::run::steady_cut`].
#[derive(Clone, Debug, Serialize)]
pub struct Engagement {
    pub rule: SteadyRule,
    pub first_contact_s: f64,
    pub transient_travel_m: f64,
    /// The steady cut's start and end (s) and the tool's travel over it (m); null without one.
    pub steady_from_s: Option<f64>,
    pub steady_to_s: Option<f64>,
    pub steady_travel_m: Option<f64>,
    /// Mean speed over the steady cut (m/s) and the low-pass cut-off it gives (Hz).
    pub speed_m_per_s: Option<f64>,
    pub lowpass_cutoff_hz: Option<f64>,
    /// Mean number of particles touching the tool over the steady cut.
    pub mean_contacts: Option<f64>,
    /// The share of the steady cut's samples in which the tool touches rock.
    pub contact_fraction: Option<f64>,
    /// The longest travel without contact between the first contact and the last (m): the
    /// stretches a chip's fracture leaves the tool in air.
    pub longest_gap_m: f64,
}

/// What the summary says of one tool.
#[derive(Clone, Debug, Serialize)]
pub struct ToolForceSummary {
    pub name: String,
    pub samples: usize,
    /// The phases of the cut; null when the tool never touched the rock.
    pub engagement: Option<Engagement>,
    pub components: Vec<ComponentStats>,
    /// Work the tool did on the rock (J; 2D per m of thickness).
    pub work_j: f64,
    /// The deepest overlap of any particle with the tool over the run, in its radii (elastic
    /// contact: a few hundredths; see `ToolLoad::max_penetration_r`).
    pub max_penetration_r: f64,
}

impl ToolForceSummary {
    /// `load` is the tool's load at the end of the run.
    pub fn of(t: &ToolSeries, load: &ToolLoad, rule: &SteadyRule) -> Self {
        let rows = &t.frame_rows;
        let samples = t.samples();
        let phases = phases(&samples, rule);
        let steady = phases.as_ref().and_then(|p| p.steady.clone());
        let speed = steady.as_ref().and_then(|s| {
            let (a, b) = (&rows[s.start], &rows[s.end - 1]);
            (b[0] > a[0]).then(|| (b[4] - a[4]) / (b[0] - a[0]))
        });
        let sample_dt = match rows.as_slice() {
            [a, b, ..] => b[0] - a[0],
            _ => 0.0,
        };
        let cutoff = speed
            .filter(|&v| v > 0.0 && sample_dt > 0.0)
            .map(|v| v / rule.lowpass_wavelength_m);
        let components = (0..3)
            .map(|c| {
                let values: Vec<f64> = rows.iter().map(|r| r[c + 1]).collect();
                let peak = |range: std::ops::Range<usize>| {
                    values[range].iter().copied().fold(f64::MIN, f64::max)
                };
                ComponentStats {
                    component: t.frame.labels[c].clone(),
                    run_mean_n: values.iter().sum::<f64>() / values.len().max(1) as f64,
                    run_peak_n: peak(0..values.len()).max(0.0),
                    transient_peak_n: phases
                        .as_ref()
                        .filter(|p| !p.transient.is_empty())
                        .map(|p| peak(p.transient.clone())),
                    steady: steady.clone().map(|range| {
                        let lowpassed = cutoff
                            .map_or_else(|| values.clone(), |fc| lowpass(&values, sample_dt, fc));
                        ForceStats::of(&values, &lowpassed, range)
                    }),
                }
            })
            .collect();
        let engagement = phases.map(|p| {
            let time = |i: usize| rows[i][0];
            let travel = |i: usize| rows[i][4];
            Engagement {
                rule: *rule,
                first_contact_s: time(p.transient.start),
                transient_travel_m: travel(p.transient.end.min(rows.len() - 1))
                    - travel(p.transient.start),
                steady_from_s: steady.as_ref().map(|s| time(s.start)),
                steady_to_s: steady.as_ref().map(|s| time(s.end - 1)),
                steady_travel_m: steady.as_ref().map(|s| travel(s.end - 1) - travel(s.start)),
                speed_m_per_s: speed,
                lowpass_cutoff_hz: cutoff,
                mean_contacts: steady
                    .as_ref()
                    .map(|s| rows[s.clone()].iter().map(|r| r[5]).sum::<f64>() / s.len() as f64),
                contact_fraction: steady.as_ref().map(|s| {
                    rows[s.clone()].iter().filter(|r| r[5] > 0.0).count() as f64 / s.len() as f64
                }),
                longest_gap_m: longest_gap(&rows[p.transient.start..]),
            }
        });
        Self {
            name: t.series.name.clone(),
            samples: rows.len(),
            engagement,
            components,
            work_j: load.work,
            max_penetration_r: load.max_penetration_r,
        }
    }

    /// The steady mean of component `c` (0 cutting, 1 normal, 2 side), when there is one.
    pub fn steady_mean(&self, c: usize) -> Option<f64> {
        self.components[c].steady.as_ref().map(|s| s.mean_n)
    }
}

/// The longest travel between two samples touching rock, over `rows` (t, force, travel,
/// contacts rows) that start at a contact (m).
fn longest_gap(rows: &[[f64; 6]]) -> f64 {
    let mut touching = rows.iter().filter(|r| r[5] > 0.0).map(|r| r[4]);
    let Some(first) = touching.next() else {
        return 0.0;
    };
    touching
        .scan(first, |last, x| Some(x - std::mem::replace(last, x)))
        .fold(0.0, f64::max)
}

/// Rock detached during the run: clusters of particles no longer bonded to the rock they started
/// in (particles that started unbonded do not count).
#[derive(Clone, Debug, Serialize)]
pub struct FragmentSummary {
    /// Detached clusters (single loose particles included).
    pub count: usize,
    /// How many detached clusters hold 1, 2–9, 10–99 and 100 or more particles.
    pub size_histogram: [usize; 4],
    /// The largest detached clusters' particle counts, largest first (at most 10).
    pub largest: Vec<usize>,
    /// Volume of the detached particles (m³; 2D per m of thickness).
    pub detached_solid_volume_m3: f64,
    /// That volume as rock: each particle's volume divided by (1 − porosity of its specimen) (m³).
    pub detached_rock_volume_m3: f64,
}

impl FragmentSummary {
    /// The fragments of `rock` (the end state against the clusters at the start).
    pub fn of(rock: &EndState) -> Self {
        let sizes: Vec<usize> = rock.fragments.iter().map(|f| f.particles).collect();
        let mut histogram = [0usize; 4];
        for &s in &sizes {
            histogram[match s {
                1 => 0,
                2..=9 => 1,
                10..=99 => 2,
                _ => 3,
            }] += 1;
        }
        Self {
            count: sizes.len(),
            size_histogram: histogram,
            largest: sizes.iter().take(10).copied().collect(),
            detached_solid_volume_m3: rock.fragments.iter().map(|f| f.solid_volume_m3).sum(),
            detached_rock_volume_m3: rock.fragments.iter().map(|f| f.rock_volume_m3).sum(),
        }
    }
}

/// One detached fragment: a cluster of particles held by intact bonds that has left the rock.
#[derive(Clone, Debug)]
pub struct Fragment {
    pub particles: usize,
    pub solid_volume_m3: f64,
    /// The solid volume as rock: each particle's volume over (1 − its specimen's porosity).
    pub rock_volume_m3: f64,
}

impl Fragment {
    /// Diameter of the disc (2D) or sphere (3D) of the fragment's rock volume (m).
    pub fn equivalent_size_m(&self, dim: Dimension) -> f64 {
        dim.equivalent_diameter(self.rock_volume_m3)
    }
}

/// The rock at the end of a run: every particle's cluster and whether it has been detached,
/// and the detached fragments, largest first.
pub struct EndState {
    pub dimension: Dimension,
    pub clusters: Clusters,
    pub detached: Vec<bool>,
    pub fragments: Vec<Fragment>,
}

impl EndState {
    /// The clusters now against `initial` (those at the start); `porosity_of` gives the
    /// porosity of the specimen a particle belongs to.
    pub fn of(
        dim: Dimension,
        particles: &Particles,
        bonds: &Bonds,
        initial: &Clusters,
        porosity_of: impl Fn(usize) -> f64,
    ) -> Self {
        let clusters = Clusters::of(particles.len(), bonds);
        let detached = clusters.detached_since(initial);
        let mut per_label = std::collections::BTreeMap::<u32, Fragment>::new();
        for i in (0..particles.len()).filter(|&i| detached[i]) {
            let f = per_label.entry(clusters.label[i]).or_insert(Fragment {
                particles: 0,
                solid_volume_m3: 0.0,
                rock_volume_m3: 0.0,
            });
            let v = dim.particle_volume(particles.radius[i]);
            f.particles += 1;
            f.solid_volume_m3 += v;
            f.rock_volume_m3 += v / (1.0 - porosity_of(i));
        }
        let mut fragments: Vec<Fragment> = per_label.into_values().collect();
        fragments.sort_by(|a, b| b.solid_volume_m3.total_cmp(&a.solid_volume_m3));
        Self {
            dimension: dim,
            clusters,
            detached,
            fragments,
        }
    }

    /// `fragments.csv`: one row per detached fragment, largest first.
    pub fn fragments_csv(&self) -> Vec<u8> {
        table(self.fragments.iter().map(|f| FragmentRow {
            particles: f.particles,
            solid_volume_m3: f.solid_volume_m3,
            rock_volume_m3: f.rock_volume_m3,
            equivalent_size_m: f.equivalent_size_m(self.dimension),
        }))
    }

    /// `particles_end.csv`: every particle's position, radius, cluster and whether it is
    /// detached, for pictures of the rock at the end.
    pub fn particles_csv(&self, particles: &Particles) -> Vec<u8> {
        table((0..particles.len()).map(|i| {
            let p = particles.position[i];
            ParticleRow {
                x_m: p.x,
                y_m: p.y,
                z_m: p.z,
                radius_m: particles.radius[i],
                cluster: self.clusters.label[i],
                detached: u8::from(self.detached[i]),
            }
        }))
    }
}

/// A row of `fragments.csv`.
#[derive(Serialize, Default)]
struct FragmentRow {
    particles: usize,
    solid_volume_m3: f64,
    rock_volume_m3: f64,
    equivalent_size_m: f64,
}

/// A row of `particles_end.csv`.
#[derive(Serialize, Default)]
struct ParticleRow {
    x_m: f64,
    y_m: f64,
    z_m: f64,
    radius_m: f64,
    cluster: u32,
    detached: u8,
}
