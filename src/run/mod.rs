//! `rockcut run` and `rockcut resume`: steps a scene with progress, streams it to Rerun, writes
//! the outputs as it goes and checkpoints it so that a killed run can be continued.

pub mod blocking;
pub mod checkpoint_file;
pub mod csv_log;
pub mod element_output;
pub mod heat_output;
pub mod horizon_output;
pub mod output;
pub mod steady_cut;
pub mod summary_figures;
pub mod vtk_output;
pub mod wear_output;
pub mod wear_summary;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use serde::Serialize;

use rockcut_systems::fragments::Clusters;
use rockcut_systems::packing::PackingStats;
use rockcut_systems::parallel::on_pool_worker;
use rockcut_systems::tools::{Tool, ToolLoad, ToolOrder};
use rockcut_systems::{Simulation, Stage};

use crate::error::{io_error, AppError};
use crate::files::write_atomic;
use crate::physics::registry::{summaries, REGISTRY};
use crate::physics::SummaryEntries;
use crate::progress::Progress;
use crate::run::checkpoint_file::{CheckpointEvery, CheckpointFile, CHECKPOINT_NAME};
use crate::run::csv_log::{flush_all, reload_all, Logs};
use crate::run::output::{
    clear_run_folder, record_forces, state_digest, EndState, ForceHistory, FragmentSummary,
    ToolForceSummary, WallForceSummary,
};
use crate::run::steady_cut::SteadyRule;
use crate::run::vtk_output::{VtkFrame, VtkSeries};
use crate::scene::setup::{ready, Ready};
use crate::scene::{SceneFile, SteadySpec};
pub use crate::view::rerun_log::RerunMode;
use crate::view::rerun_log::{attach_logger, close_stream, open_stream, RerunLogger};

#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out: PathBuf,
    /// Overrides the scene's step count.
    pub steps: Option<u64>,
    pub rerun: RerunMode,
    /// Show a progress line on standard error.
    pub progress: bool,
    /// How often the complete state is saved for `rockcut resume` (it is also saved when the run
    /// is interrupted).
    pub checkpoint_every: Option<CheckpointEvery>,
    /// Steps between ParaView (VTK) frames.
    pub vtk_every: Option<u64>,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            out: PathBuf::from("runs/run"),
            steps: None,
            rerun: RerunMode::Off,
            progress: false,
            checkpoint_every: None,
            vtk_every: None,
        }
    }
}

/// Where a run stands; `summary.json` says it from the first moment of the run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStatus {
    /// Still running (or killed while running: the figures are those of the last flush).
    Running,
    /// Stopped by Ctrl-C; `rockcut resume` continues it.
    Interrupted,
    /// Stopped because the state went non-finite.
    Unstable,
    Completed,
}

#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub scene: String,
    /// The scene file run; its text, with any `--set` applied, is `scene.ron` in the run folder.
    pub scene_file: String,
    /// rockcut's version.
    pub version: String,
    pub dimension: String,
    pub status: RunStatus,
    pub completed: bool,
    pub particles: usize,
    pub bonds_initial: usize,
    pub bonds_broken: usize,
    pub dt_s: f64,
    pub critical_dt_s: f64,
    pub steps: u64,
    /// The steps the run was asked for.
    pub steps_planned: u64,
    pub simulated_time_s: f64,
    /// Wall-clock time of the stepping, over every resumed part.
    pub wall_seconds: f64,
    /// Of this part of the run (since its start or its last resume).
    pub particle_steps_per_s: f64,
    pub threads: usize,
    /// The step a resumed run continued from; null for a run from the start.
    pub resumed_from_step: Option<u64>,
    /// A hash of every particle's position, velocity and spin bits: equal digests, equal runs.
    pub state_digest: String,
    pub neighbour_rebuilds: u64,
    pub packings: Vec<PackingStats>,
    pub walls: Vec<WallForceSummary>,
    pub tools: Vec<ToolForceSummary>,
    pub fragments: FragmentSummary,
    /// Work of all tools on the rock (J; 2D per m of thickness).
    pub cutting_work_j: f64,
    /// Cutting work per volume of detached rock (J/m³); null when nothing was detached.
    pub specific_energy_j_per_m3: Option<f64>,
    /// Each physics' entry by its name (`heat`, `wear`, `energy`, `fracture`, …); absent where
    /// the scene does not ask for it.
    #[serde(flatten)]
    pub physics: SummaryEntries,
    pub recording: Option<String>,
    /// The scene's `reference` values, for the report.
    pub reference: Option<crate::scene::Reference>,
}

/// Runs a scene to its end (or until `stop` is raised) and writes the outputs into `opts.out`:
/// `summary.json` (from the start, marked running until the end), `forces_<wall>.csv`, and
/// with the options a Rerun recording, VTK frames and checkpoints.
pub fn run_scene(
    file: &SceneFile,
    opts: &RunOptions,
    stop: &AtomicBool,
) -> Result<RunSummary, AppError> {
    on_pool_worker(|| {
        clear_run_folder(&opts.out)?;
        write_preparing_summary(file, &opts.out)?;
        let mut run = Run::start(file, opts, None)?;
        run.attach_outputs()?;
        run.go(stop)
    })
}

/// Continues the run in `dir` from its checkpoint, with the options it was started with
/// (`progress` and `threads` are this call's).
pub fn resume_run(dir: &Path, progress: bool, stop: &AtomicBool) -> Result<RunSummary, AppError> {
    on_pool_worker(|| {
        let checkpoint = CheckpointFile::read(dir)?;
        let file = SceneFile::parse(&checkpoint.scene_path, checkpoint.scene_text.clone())?;
        let opts = RunOptions {
            out: dir.to_owned(),
            progress,
            ..checkpoint.options()
        };
        let mut run = Run::start(&file, &opts, Some(&checkpoint))?;
        run.sim
            .restore(&checkpoint.state)
            .map_err(|e| AppError(format!("{}: {e}", dir.join(CHECKPOINT_NAME).display())))?;
        run.reload_histories()?;
        run.attach_outputs()?;
        run.go(stop)
    })
}

/// The steady-cut rule of a scene: its `output.steady` lengths, each left out a multiple of the
/// mean particle diameter.
fn steady_rule(spec: &SteadySpec, radii: &[f64]) -> SteadyRule {
    let diameter = 2.0 * radii.iter().sum::<f64>() / radii.len().max(1) as f64;
    let default = SteadyRule::for_particle_diameter(diameter);
    SteadyRule {
        window_m: spec.window_m.map_or(default.window_m, |v| v.0),
        settle_m: spec.settle_m.map_or(default.settle_m, |v| v.0),
        lowpass_wavelength_m: spec
            .lowpass_wavelength_m
            .map_or(default.lowpass_wavelength_m, |v| v.0),
    }
}

/// A run in progress: the simulation with its output systems, and what the summary needs.
struct Run<'a> {
    sim: Simulation,
    file: &'a SceneFile,
    opts: RunOptions,
    packings: Vec<PackingStats>,
    critical_dt: f64,
    steps: u64,
    steady_rule: SteadyRule,
    initial_clusters: Clusters,
    resumed_from_step: Option<u64>,
    /// Wall-clock seconds of the parts of the run before this one.
    earlier_wall_seconds: f64,
    rec: Option<rerun::RecordingStream>,
    recording_path: PathBuf,
    vtk: Option<VtkSeries>,
    /// The VTK frames of the parts of the run before this one.
    earlier_vtk_frames: Vec<VtkFrame>,
}

impl<'a> Run<'a> {
    /// The scene built and its recorders added; `resumed` is the checkpoint it continues from.
    fn start(
        file: &'a SceneFile,
        opts: &RunOptions,
        resumed: Option<&CheckpointFile>,
    ) -> Result<Self, AppError> {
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
        let initial_clusters = Clusters::of(sim.particles().len(), sim.bonds());
        let interval = scene.output.force_interval;
        sim.world
            .insert_resource(ForceHistory::new(interval, tool_frames));
        sim.save_resource::<ForceHistory>();
        sim.schedule
            .add_systems(record_forces.in_set(Stage::Output));
        for physics in REGISTRY {
            physics.record(file, &mut sim);
        }
        sim.rebuilt::<RerunLogger>();
        let steady_rule = steady_rule(&scene.output.steady, &sim.particles().radius);
        sim.world.insert_resource(steady_rule);
        sim.rebuilt::<SteadyRule>();
        let resumed_from_step = resumed.map(|c| c.step);
        let recording_path = opts.out.join(match resumed_from_step {
            None => "recording.rrd".to_owned(),
            Some(step) => format!("recording_from_step_{step}.rrd"),
        });
        Ok(Self {
            sim,
            file,
            opts: opts.clone(),
            packings,
            critical_dt,
            steps: opts.steps.unwrap_or(scene_steps),
            steady_rule,
            initial_clusters,
            resumed_from_step,
            earlier_wall_seconds: resumed.map_or(0.0, |c| c.wall_seconds),
            rec: None,
            recording_path,
            vtk: None,
            earlier_vtk_frames: resumed.map_or(Vec::new(), |c| c.vtk_frames.clone()),
        })
    }

    /// The Rerun stream and the VTK series, from the state the run starts (or resumes) at.
    fn attach_outputs(&mut self) -> Result<(), AppError> {
        let output = &self.file.scene.output;
        self.rec = open_stream(&self.opts.rerun, &self.recording_path)?;
        if let Some(rec) = &self.rec {
            let style = (output.rerun_interval, output.color_by);
            attach_logger(&mut self.sim, rec.clone(), style, |frame| {
                for physics in REGISTRY {
                    physics.log_to_rerun(frame);
                }
            })?;
        }
        if let Some(every) = self.opts.vtk_every {
            let mut vtk = VtkSeries::open(
                &self.opts.out,
                every,
                std::mem::take(&mut self.earlier_vtk_frames),
            )?;
            vtk.write_frame_if_due(&self.sim, &self.initial_clusters, REGISTRY)?;
            self.vtk = Some(vtk);
        }
        Ok(())
    }

    /// Steps to the end or to `stop`, writing outputs as it goes, then the final outputs.
    fn go(mut self, stop: &AtomicBool) -> Result<RunSummary, AppError> {
        let out = self.opts.out.clone();
        let first_step = self.sim.clock().step;
        if self.resumed_from_step.is_some() && first_step >= self.steps {
            return Err(AppError(format!(
                "{}: the run already has its {} steps; nothing to resume",
                out.display(),
                self.steps
            )));
        }
        let mut progress = Progress::new(self.steps, self.opts.progress);
        progress.starting_at(first_step);
        let started = Instant::now();
        let mut last_flush = Instant::now();
        let mut last_checkpoint = (Instant::now(), first_step);
        self.write_summary(RunStatus::Running, 0.0)?;
        let mut status = RunStatus::Completed;
        while self.sim.clock().step < self.steps {
            if stop.load(Ordering::Relaxed) {
                status = RunStatus::Interrupted;
                break;
            }
            self.sim.step();
            progress.update(&self.sim);
            let step = self.sim.clock().step;
            if let Some(problem) = self.non_finite_state(step) {
                progress.finish();
                self.write_series()?;
                let seconds = started.elapsed().as_secs_f64();
                self.write_summary(RunStatus::Unstable, seconds)?;
                return Err(AppError(format!(
                    "the run went unstable: at step {step} {problem}; \
                     use a smaller time step (dt: Auto(safety: 0.3)) or check the stiffnesses; \
                     the outputs up to here are in {}",
                    out.display()
                )));
            }
            for physics in REGISTRY {
                write_files(&out, &physics.step_files(self.file, &self.sim))?;
            }
            if let Some(vtk) = &mut self.vtk {
                vtk.write_frame_if_due(&self.sim, &self.initial_clusters, REGISTRY)?;
            }
            if last_flush.elapsed() > Duration::from_secs(10) {
                self.write_series()?;
                self.write_summary(RunStatus::Running, started.elapsed().as_secs_f64())?;
                last_flush = Instant::now();
            }
            let due = self.opts.checkpoint_every.is_some_and(|every| {
                every.is_due(last_checkpoint.0.elapsed(), step - last_checkpoint.1)
            });
            if due {
                // The histories' new rows, then the state: the summary and the plots wait for
                // the next flush, so that a checkpoint costs the state and not the history.
                self.append_histories()?;
                self.write_checkpoint(started.elapsed().as_secs_f64())?;
                last_checkpoint = (Instant::now(), step);
            }
        }
        progress.finish();
        self.finish(status, started.elapsed().as_secs_f64())
    }

    /// The end of a run, completed or interrupted after `seconds`: the histories, worn tools and
    /// end state written, the checkpoint kept for a resume or removed, the summary, the stream
    /// closed.
    fn finish(mut self, status: RunStatus, seconds: f64) -> Result<RunSummary, AppError> {
        let out = self.opts.out.clone();
        self.write_series()?;
        for physics in REGISTRY {
            write_files(&out, &physics.end_files(&self.sim))?;
        }
        self.write_end_state()?;
        if status == RunStatus::Completed {
            for physics in REGISTRY {
                write_files(&out, &physics.completed(self.file, &mut self.sim)?)?;
            }
        }
        let checkpoint = out.join(CHECKPOINT_NAME);
        if status == RunStatus::Interrupted {
            self.write_checkpoint(seconds)?;
        } else if checkpoint.exists() {
            std::fs::remove_file(&checkpoint).map_err(|e| io_error(&checkpoint, "remove", e))?;
        }
        let summary = self.write_summary(status, seconds)?;
        // The outputs are on disk before the stream is flushed, so an absent viewer loses nothing.
        if let Some(rec) = self.rec.take() {
            for physics in REGISTRY {
                physics.log_at_end(&self.sim, &rec);
            }
            close_stream(&mut self.sim, rec, &self.opts.rerun);
        }
        Ok(summary)
    }

    /// What is non-finite in the state after `step`, if anything: the tools' loads every step,
    /// the particles every 100 steps.
    fn non_finite_state(&self, step: u64) -> Option<String> {
        let world = &self.sim.world;
        let unstable_tool = world.resource::<ToolOrder>().0.iter().find_map(|&e| {
            let load = world.get::<ToolLoad>(e)?;
            let finite = load.force.is_finite() && load.moment.is_finite() && load.work.is_finite();
            (!finite).then(|| world.get::<Tool>(e).map_or("?", |t| t.name.as_str()))
        });
        if let Some(name) = unstable_tool {
            return Some(format!("the force on tool \"{name}\" is not finite"));
        }
        if step.is_multiple_of(100) || step == self.steps {
            if let Some(i) = self.sim.particles().first_non_finite() {
                return Some(format!(
                    "particle {i} has a non-finite position or velocity"
                ));
            }
        }
        None
    }

    fn write_checkpoint(&mut self, seconds: f64) -> Result<(), AppError> {
        let state = self
            .sim
            .checkpoint()
            .map_err(|e| AppError(format!("cannot write the checkpoint: {e}")))?;
        CheckpointFile {
            // Absolute, so that `resume` finds the scene's material and mesh files from any
            // folder.
            scene_path: std::path::absolute(&self.file.path)
                .unwrap_or_else(|_| self.file.path.clone()),
            scene_text: self.file.text.clone(),
            step: self.sim.clock().step,
            steps: self.steps,
            rerun: self.opts.rerun.clone(),
            checkpoint_every: self.opts.checkpoint_every,
            vtk_every: self.opts.vtk_every,
            vtk_frames: self.vtk.as_ref().map_or(Vec::new(), |v| v.frames.clone()),
            wall_seconds: self.earlier_wall_seconds + seconds,
            state,
        }
        .write(&self.opts.out)
    }

    /// The histories' rows since the last call, appended to their CSV files.
    fn append_histories(&mut self) -> Result<(), AppError> {
        self.each_history(flush_all)
    }

    /// The histories' rows that the checkpoint left out, read back from their CSV files.
    fn reload_histories(&mut self) -> Result<(), AppError> {
        self.each_history(reload_all)
    }

    /// `apply` on the logs of each history the run records, with the output folder.
    fn each_history(
        &mut self,
        apply: impl Fn(&Path, Logs) -> Result<(), AppError>,
    ) -> Result<(), AppError> {
        let (out, world) = (&self.opts.out, &mut self.sim.world);
        apply(out, world.resource_mut::<ForceHistory>().logs())?;
        REGISTRY
            .iter()
            .try_for_each(|physics| apply(out, physics.logs(world)))
    }

    /// The histories appended, and their plots and the energy ledger written whole.
    fn write_series(&mut self) -> Result<(), AppError> {
        self.append_histories()?;
        REGISTRY
            .iter()
            .try_for_each(|physics| write_files(&self.opts.out, &physics.series_files(&self.sim)))
    }

    fn end_state(&self) -> EndState {
        // Particles are laid out specimen after specimen; each specimen's rock has its own
        // porosity.
        let specimen_ends: Vec<(usize, f64)> = self
            .packings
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
        EndState::of(
            self.file.scene.dimension,
            self.sim.particles(),
            self.sim.bonds(),
            &self.initial_clusters,
            porosity_of,
        )
    }

    fn write_end_state(&self) -> Result<(), AppError> {
        let end_state = self.end_state();
        write_files(
            &self.opts.out,
            &[
                ("fragments.csv".into(), end_state.fragments_csv()),
                (
                    "particles_end.csv".into(),
                    end_state.particles_csv(self.sim.particles()),
                ),
            ],
        )
    }

    /// The summary of the state now, written to `summary.json`; `seconds` of stepping in this
    /// part of the run.
    fn write_summary(&self, status: RunStatus, seconds: f64) -> Result<RunSummary, AppError> {
        let summary = self.summary(status, seconds);
        let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
        let path = self.opts.out.join("summary.json");
        write_atomic(&path, json.as_bytes()).map_err(|e| io_error(&path, "write", e))?;
        Ok(summary)
    }

    fn summary(&self, status: RunStatus, seconds: f64) -> RunSummary {
        let (sim, scene) = (&self.sim, &self.file.scene);
        let clock = sim.clock();
        let fragments = FragmentSummary::of(&self.end_state());
        let history = sim.world.resource::<ForceHistory>();
        let tools: Vec<ToolForceSummary> = history
            .tools
            .iter()
            .zip(sim.tools())
            .map(|(t, (_, _, load))| ToolForceSummary::of(t, &load, &self.steady_rule))
            .collect();
        let cutting_work_j: f64 = tools.iter().map(|t| t.work_j).sum();
        let specific_energy_j_per_m3 = (fragments.detached_rock_volume_m3 > 0.0
            && !tools.is_empty())
        .then(|| cutting_work_j / fragments.detached_rock_volume_m3);
        let steps_here = clock.step - self.resumed_from_step.unwrap_or(0);
        RunSummary {
            scene: scene.name.clone(),
            scene_file: self.file.path.display().to_string(),
            version: env!("CARGO_PKG_VERSION").into(),
            dimension: format!("{:?}", scene.dimension),
            status,
            completed: status == RunStatus::Completed,
            particles: sim.particles().len(),
            bonds_initial: sim.bonds().list.len(),
            bonds_broken: sim.bonds().broken_count(),
            dt_s: clock.dt,
            critical_dt_s: self.critical_dt,
            steps: clock.step,
            steps_planned: self.steps,
            simulated_time_s: clock.time,
            wall_seconds: self.earlier_wall_seconds + seconds,
            particle_steps_per_s: sim.particles().len() as f64 * steps_here as f64
                / seconds.max(1e-9),
            threads: rayon::current_num_threads(),
            resumed_from_step: self.resumed_from_step,
            state_digest: state_digest(sim.particles()),
            neighbour_rebuilds: sim.neighbours().rebuilds,
            packings: self.packings.clone(),
            walls: history.walls.iter().map(WallForceSummary::of).collect(),
            tools,
            fragments,
            cutting_work_j,
            specific_energy_j_per_m3,
            physics: summaries(sim),
            recording: (self.opts.rerun == RerunMode::Save)
                .then(|| self.recording_path.display().to_string()),
            reference: scene.reference.clone(),
        }
    }
}

/// The summary of a run still preparing (packing, bonding): a run killed then leaves it.
fn write_preparing_summary(file: &SceneFile, out: &Path) -> Result<(), AppError> {
    let json = serde_json::json!({
        "scene": file.scene.name,
        "scene_file": file.path.display().to_string(),
        "version": env!("CARGO_PKG_VERSION"),
        "status": "preparing",
        "completed": false,
    });
    let path = out.join("summary.json");
    let text = serde_json::to_string_pretty(&json).expect("summary serialises");
    write_atomic(&path, text.as_bytes()).map_err(|e| io_error(&path, "write", e))
}

fn write_files(out: &Path, files: &[(String, Vec<u8>)]) -> Result<(), AppError> {
    for (name, contents) in files {
        let path = out.join(name);
        write_atomic(&path, contents).map_err(|e| io_error(&path, "write", e))?;
    }
    Ok(())
}
