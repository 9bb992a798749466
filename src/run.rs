//! `rockcut run`: steps a scene with progress, streams it to Rerun and writes the outputs.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use serde::Serialize;

use rockcut_systems::fragments::Clusters;
use rockcut_systems::packing::PackingStats;
use rockcut_systems::{Simulation, Stage};

use crate::element_output::log_element_tools_to_rerun;
use crate::heat_output::{record_temperatures, HeatSummary, TemperatureHistory};
use crate::output::{
    record_forces, write_atomic, EndState, ForceHistory, FragmentSummary, ToolForceSummary,
    WallForceSummary,
};
use crate::rerun_log::{attach_logger, close_stream, open_stream};
use crate::scene::SceneFile;
use crate::setup::{ready, Ready};
use crate::wear_output::{record_wear, worn_tool_files, WearHistory, WearSummary};

/// Where the Rerun stream goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RerunMode {
    Off,
    /// `recording.rrd` in the output folder.
    Save,
    /// A running viewer at this gRPC URL.
    Connect(String),
}

impl RerunMode {
    pub const DEFAULT_URL: &'static str = "rerun+http://127.0.0.1:9876/proxy";
}

pub struct RunOptions {
    pub out: PathBuf,
    /// Overrides the scene's step count.
    pub steps: Option<u64>,
    pub rerun: RerunMode,
    /// Show a progress line on standard error.
    pub progress: bool,
}

#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub scene: String,
    /// The scene file run; its text, with any `--set` applied, is `scene.ron` in the run folder.
    pub scene_file: String,
    /// rockcut's version.
    pub version: String,
    pub dimension: String,
    pub completed: bool,
    pub particles: usize,
    pub bonds_initial: usize,
    pub bonds_broken: usize,
    pub dt_s: f64,
    pub critical_dt_s: f64,
    pub steps: u64,
    pub simulated_time_s: f64,
    pub wall_seconds: f64,
    pub particle_steps_per_s: f64,
    pub threads: usize,
    pub neighbour_rebuilds: u64,
    pub packings: Vec<PackingStats>,
    pub walls: Vec<WallForceSummary>,
    pub tools: Vec<ToolForceSummary>,
    pub fragments: FragmentSummary,
    /// Work of all tools on the rock (J; 2D per m of thickness).
    pub cutting_work_j: f64,
    /// Cutting work per volume of detached rock (J/m³); null when nothing was detached.
    pub specific_energy_j_per_m3: Option<f64>,
    /// The thermal model's energy balance and temperatures; null when the scene has no heat.
    pub heat: Option<HeatSummary>,
    /// Tool wear and reshaping; null when the scene has no wear.
    pub wear: Option<WearSummary>,
    pub recording: Option<String>,
    /// The scene's `reference` values, for the report.
    pub reference: Option<crate::scene::Reference>,
}

/// An application error, already worded for the user.
#[derive(Debug)]
pub struct AppError(pub String);

impl std::fmt::Display for AppError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for AppError {}

impl From<crate::scene::SceneError> for AppError {
    fn from(e: crate::scene::SceneError) -> Self {
        AppError(e.to_string())
    }
}

fn io_error(path: &Path, what: &str, e: std::io::Error) -> AppError {
    AppError(format!("{}: cannot {what}: {e}", path.display()))
}

/// Runs a scene to its end (or until `stop` is raised) and writes the outputs into `opts.out`:
/// `summary.json`, `forces_<wall>.csv` and, with `RerunMode::Save`, `recording.rrd`.
pub fn run_scene(
    file: &SceneFile,
    opts: &RunOptions,
    stop: &AtomicBool,
) -> Result<RunSummary, AppError> {
    std::fs::create_dir_all(&opts.out)
        .map_err(|e| io_error(&opts.out, "create the output folder", e))?;
    // A summary left by an earlier run here must not pass for this run's if this one fails.
    let summary_path = opts.out.join("summary.json");
    if summary_path.exists() {
        std::fs::remove_file(&summary_path).map_err(|e| io_error(&summary_path, "remove", e))?;
    }
    let Ready {
        mut sim,
        tool_frames,
        packings,
        critical_dt,
        steps: scene_steps,
    } = ready(file)?;
    let scene_copy = opts.out.join("scene.ron");
    write_atomic(&scene_copy, file.text.as_bytes())
        .map_err(|e| io_error(&scene_copy, "write", e))?;
    let scene = &file.scene;
    let steps = opts.steps.unwrap_or(scene_steps);
    let dt = sim.clock().dt;
    let initial_clusters = Clusters::of(sim.particles().len(), sim.bonds());
    sim.world
        .insert_resource(ForceHistory::new(scene.output.force_interval, tool_frames));
    sim.schedule
        .add_systems(record_forces.in_set(Stage::Output));
    if scene.heat.is_some() {
        sim.world
            .insert_resource(TemperatureHistory::new(scene.output.force_interval));
        sim.schedule
            .add_systems(record_temperatures.in_set(Stage::Output));
    }
    if scene.wear.is_some() {
        sim.world
            .insert_resource(WearHistory::new(scene.output.force_interval));
        sim.schedule.add_systems(record_wear.in_set(Stage::Output));
    }
    let export_interval = scene.wear.as_ref().and_then(|w| w.export_interval);

    let recording_path = opts.out.join("recording.rrd");
    let rec = open_stream(&opts.rerun, &recording_path)?;
    if let Some(rec) = &rec {
        attach_logger(
            &mut sim,
            rec.clone(),
            scene.output.rerun_interval,
            scene.output.color_by,
        )?;
        sim.schedule
            .add_systems(log_element_tools_to_rerun.in_set(Stage::Output));
    }

    let mut progress = Progress::new(steps, opts.progress);
    let started = Instant::now();
    let mut last_flush = Instant::now();
    let mut completed = true;
    for _ in 0..steps {
        if stop.load(Ordering::Relaxed) {
            completed = false;
            break;
        }
        sim.step();
        progress.update(&sim);
        let step = sim.clock().step;
        if step.is_multiple_of(1000) || step == steps {
            if let Some(i) = sim.particles().first_non_finite() {
                progress.finish();
                write_series(&sim, &opts.out)?;
                return Err(AppError(format!(
                    "the run went unstable: at step {step} particle {i} has a non-finite position or velocity; \
                     use a smaller time step (dt: Auto(safety: 0.3)) or check the stiffnesses; \
                     the force histories up to here are in {}",
                    opts.out.display()
                )));
            }
        }
        if export_interval.is_some_and(|n| step.is_multiple_of(n)) {
            let files = worn_tool_files(&sim, &format!("_{step:08}"), false);
            write_files(&opts.out, &files)?;
        }
        if last_flush.elapsed() > Duration::from_secs(10) {
            write_series(&sim, &opts.out)?;
            last_flush = Instant::now();
        }
    }
    progress.finish();
    let wall_seconds = started.elapsed().as_secs_f64();
    write_series(&sim, &opts.out)?;
    write_files(&opts.out, &worn_tool_files(&sim, "", true))?;

    let clock = sim.clock();
    // Particles are laid out specimen after specimen; each specimen's rock has its own porosity.
    let specimen_ends: Vec<(usize, f64)> = packings
        .iter()
        .scan(0, |end, p| {
            *end += p.particles;
            let porosity = if p.bulk_porosity.is_finite() {
                p.bulk_porosity
            } else {
                p.porosity
            };
            Some((*end, porosity))
        })
        .collect();
    let porosity_of = |i: usize| {
        specimen_ends
            .iter()
            .find(|(end, _)| i < *end)
            .map_or(0.0, |&(_, p)| p)
    };
    let end_state = EndState::of(
        scene.dimension,
        sim.particles(),
        sim.bonds(),
        &initial_clusters,
        porosity_of,
    );
    let fragments = FragmentSummary::of(&end_state);
    write_files(
        &opts.out,
        &[
            (
                "fragments.csv".into(),
                end_state.fragments_csv().into_bytes(),
            ),
            (
                "particles_end.csv".into(),
                end_state.particles_csv(sim.particles()).into_bytes(),
            ),
        ],
    )?;
    let history = sim.world.resource::<ForceHistory>();
    let tools: Vec<ToolForceSummary> = history
        .tools
        .iter()
        .zip(sim.tools())
        .map(|(t, (_, _, load))| ToolForceSummary::of(t, load.work, scene.output.steady_from))
        .collect();
    let cutting_work_j: f64 = tools.iter().map(|t| t.work_j).sum();
    let specific_energy_j_per_m3 = (fragments.detached_rock_volume_m3 > 0.0 && !tools.is_empty())
        .then(|| cutting_work_j / fragments.detached_rock_volume_m3);
    let summary = RunSummary {
        scene: scene.name.clone(),
        scene_file: file.path.display().to_string(),
        version: env!("CARGO_PKG_VERSION").into(),
        dimension: format!("{:?}", scene.dimension),
        completed,
        particles: sim.particles().len(),
        bonds_initial: sim.bonds().list.len(),
        bonds_broken: sim.bonds().broken_count(),
        dt_s: dt,
        critical_dt_s: critical_dt,
        steps: clock.step,
        simulated_time_s: clock.time,
        wall_seconds,
        particle_steps_per_s: sim.particles().len() as f64 * clock.step as f64
            / wall_seconds.max(1e-9),
        threads: rayon::current_num_threads(),
        neighbour_rebuilds: sim.neighbours().rebuilds,
        packings,
        walls: history.walls.iter().map(WallForceSummary::of).collect(),
        tools,
        fragments,
        cutting_work_j,
        specific_energy_j_per_m3,
        heat: HeatSummary::of(&sim),
        wear: WearSummary::of(&sim),
        recording: (opts.rerun == RerunMode::Save).then(|| recording_path.display().to_string()),
        reference: scene.reference.clone(),
    };
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    let path = opts.out.join("summary.json");
    write_atomic(&path, json.as_bytes()).map_err(|e| io_error(&path, "write", e))?;
    // The outputs are on disk before the stream is flushed, so an absent viewer loses nothing.
    if let Some(rec) = rec {
        close_stream(&mut sim, rec, &opts.rerun);
    }
    Ok(summary)
}

fn write_series(sim: &Simulation, out: &Path) -> Result<(), AppError> {
    let history = sim.world.resource::<ForceHistory>();
    for (name, contents) in history.files() {
        let path = out.join(name);
        write_atomic(&path, contents.as_bytes()).map_err(|e| io_error(&path, "write", e))?;
    }
    if let Some(temperatures) = sim.world.get_resource::<TemperatureHistory>() {
        write_files(out, &temperatures.files())?;
    }
    if let Some(wear) = sim.world.get_resource::<WearHistory>() {
        write_files(out, &wear.files())?;
    }
    Ok(())
}

fn write_files(out: &Path, files: &[(String, Vec<u8>)]) -> Result<(), AppError> {
    for (name, contents) in files {
        let path = out.join(name);
        write_atomic(&path, contents).map_err(|e| io_error(&path, "write", e))?;
    }
    Ok(())
}

/// A progress line with ETA and throughput, redrawn at most twice a second on a terminal and
/// printed every 10 % otherwise.
pub(crate) struct Progress {
    total: u64,
    enabled: bool,
    terminal: bool,
    started: Instant,
    last: Instant,
    last_decile: u64,
}

impl Progress {
    pub(crate) fn new(total: u64, enabled: bool) -> Self {
        Self {
            total,
            enabled,
            terminal: std::io::stderr().is_terminal(),
            started: Instant::now(),
            last: Instant::now(),
            last_decile: 0,
        }
    }

    pub(crate) fn update(&mut self, sim: &Simulation) {
        if !self.enabled {
            return;
        }
        let step = sim.clock().step;
        let decile = step * 10 / self.total.max(1);
        let due = if self.terminal {
            self.last.elapsed() > Duration::from_millis(500)
        } else {
            decile > self.last_decile
        };
        if !due {
            return;
        }
        self.last = Instant::now();
        self.last_decile = decile;
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = step as f64 / elapsed.max(1e-9);
        let eta = (self.total.saturating_sub(step)) as f64 / rate.max(1e-9);
        let frac = step as f64 / self.total.max(1) as f64;
        let filled = (frac * 30.0) as usize;
        let line = format!(
            "[{}{}] {:5.1}%  step {}/{}  t = {:.3e} s  {:.2} M particle-steps/s  ETA {:.0} s  broken bonds {}",
            "#".repeat(filled),
            " ".repeat(30 - filled.min(30)),
            100.0 * frac,
            step,
            self.total,
            sim.clock().time,
            rate * sim.particles().len() as f64 / 1e6,
            eta,
            sim.bonds().broken_count(),
        );
        if self.terminal {
            eprint!("\r{line}");
        } else {
            eprintln!("{line}");
        }
    }

    pub(crate) fn finish(&self) {
        if self.enabled && self.terminal {
            eprintln!();
        }
    }
}
