//! `rockcut bench`: step rates of bonded blocks under platen compression (2D and 3D, several
//! sizes, bond networks and thread counts) and of the shipped cutting scenes, packing times, and
//! the cost of a tool, of heat, of wear and of Rerun logging, with each scene's time per stage.

mod block_scene;
mod checkpoint_cost;
mod stage_profile;

use std::path::{Path, PathBuf};
use std::time::Instant;

use bevy_ecs::prelude::*;
use bevy_ecs::system::RunSystemOnce;
use serde::Serialize;

use rockcut_systems::benchmark::block_particles;
use rockcut_systems::heat::exposure::exposed_areas;
use rockcut_systems::heat::{
    thermal_step, tool_contact_heat, wall_contact_heat, HeatLedger, EXPOSURE_INTERVAL,
};
use rockcut_systems::params::{Dimension, SimClock};
use rockcut_systems::particles::Particles;
use rockcut_systems::Simulation;

use self::block_scene::block_simulation;
use self::stage_profile::{add_stage_clock, reset_stage_clock, shares, stage_times, StageTime};
use crate::error::AppError;
use crate::scene::setup::ready;
use crate::scene::wear_section::WearSection;
use crate::scene::{ColorBy, SceneFile};
use crate::view::rerun_log::attach_logger;

/// One measured configuration.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// `block` for the compressed block, else the scene's name.
    pub case: String,
    pub dim: u8,
    pub particles: usize,
    /// Bonds at the start of the timing, intact or broken.
    pub bonds: usize,
    /// The block's bond gap (surface gap bonded, in mean radii); null for a scene.
    pub bond_gap: Option<f64>,
    /// Intact bonds per particle, each bond counted at both its particles.
    pub bonds_per_particle: f64,
    pub threads: usize,
    /// Steps timed (best of five batches of a fifth each).
    pub steps: usize,
    pub ms_per_step: f64,
    /// The time per step over every step taken, the warm-up and the slower batches included:
    /// the steps the stage times cover.
    pub mean_ms_per_step: f64,
    pub particle_steps_per_s: f64,
    /// Intact bonds × steps per second.
    pub bond_steps_per_s: f64,
    /// The optional physics the case runs (heat, wear).
    pub physics: Vec<String>,
    /// Whether a tool touched the rock before the timing began; null for the block.
    pub engaged: Option<bool>,
    /// A scene's time per step in each stage over the timed steps; empty for the block.
    pub stages: Vec<StageTime>,
}

/// What to measure.
pub struct BenchPlan {
    /// Block sizes (particles); none to time only scenes.
    pub sizes: Vec<usize>,
    pub threads: Vec<usize>,
    pub gaps: Vec<f64>,
    pub scenes: Vec<PathBuf>,
    /// Steps timed per scene row.
    pub scene_steps: usize,
    /// Also measure the cost of a tool, heat, Rerun logging and checkpoints (a few minutes more).
    pub overheads: bool,
    /// Radius ratios of bond moments to time each block with, besides the paper's bond law.
    pub moments: Vec<f64>,
}

/// The shipped scenes that cut rock, at the scale the paper's scenes are quick (`*_quick`) and
/// at full scale: `quick`, `full`, `none`, or file paths. Shipped scenes are looked up in
/// `scenes/` of the working directory; those not there are skipped with a warning.
pub fn scene_list(choice: &[String]) -> Vec<PathBuf> {
    const QUICK: [&str; 8] = [
        "pick_cut_2d",
        "pick_cut_3d",
        "cutterhead_2d",
        "disc_cut_3d",
        "lab_pick_2d_quick",
        "roadheader_pick_wear_2d_quick",
        "lab_pick_3d_quick",
        "disc_linear_cut_3d_quick",
    ];
    const FULL: [&str; 4] = [
        "lab_pick_2d",
        "roadheader_pick_wear_2d",
        "lab_pick_3d",
        "disc_linear_cut_3d",
    ];
    let shipped = |names: &[&str]| -> Vec<PathBuf> {
        let paths = names
            .iter()
            .map(|n| Path::new("scenes").join(format!("{n}.ron")));
        paths
            .filter(|p| {
                let found = p.exists();
                if !found {
                    eprintln!(
                        "bench: {} not found, skipped (run from the source tree, or name scene files with --scenes)",
                        p.display()
                    );
                }
                found
            })
            .collect()
    };
    choice
        .iter()
        .flat_map(|c| match c.as_str() {
            "quick" => shipped(&QUICK),
            "full" => shipped(&FULL),
            "none" => Vec::new(),
            path => vec![PathBuf::from(path)],
        })
        .collect()
}

/// Steps per second of `sim`: the best of five batches of `steps`/5 steps after a short
/// warm-up, since the rate on a shared machine varies from batch to batch.
fn steps_per_second(sim: &mut Simulation, steps: usize) -> f64 {
    timed_steps(sim, steps).best
}

/// The rates of [`steps_per_second`]'s batches.
struct StepRates {
    /// The best batch's steps per second.
    best: f64,
    /// Steps per second over every step taken, the warm-up included.
    mean: f64,
}

fn timed_steps(sim: &mut Simulation, steps: usize) -> StepRates {
    let started = Instant::now();
    const WARM_UP: usize = 5;
    for _ in 0..WARM_UP {
        sim.step();
    }
    let batch = (steps / 5).max(1);
    let best = (0..5)
        .map(|_| {
            let started = Instant::now();
            for _ in 0..batch {
                sim.step();
            }
            batch as f64 / started.elapsed().as_secs_f64()
        })
        .fold(0.0, f64::max);
    let mean = (WARM_UP + 5 * batch) as f64 / started.elapsed().as_secs_f64();
    StepRates { best, mean }
}

fn pool(threads: usize) -> Result<rayon::ThreadPool, AppError> {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| AppError(format!("cannot start {threads} threads: {e}")))
}

/// A row for `sim` timed over `steps` steps on `threads` threads.
fn measure(
    case: &str,
    sim: &mut Simulation,
    threads: usize,
    steps: usize,
    bond_gap: Option<f64>,
    physics: Vec<String>,
) -> Result<BenchRow, AppError> {
    let particles = sim.particles().len();
    let dim = sim.world.resource::<Dimension>().spatial_dims() as u8;
    let rates = pool(threads)?.install(|| timed_steps(sim, steps));
    let sps = rates.best;
    let intact = sim.bonds().intact_count();
    Ok(BenchRow {
        case: case.into(),
        dim,
        particles,
        bonds: sim.bonds().list.len(),
        bond_gap,
        bonds_per_particle: 2.0 * intact as f64 / particles.max(1) as f64,
        threads,
        steps: 5 * (steps / 5).max(1),
        ms_per_step: 1e3 / sps,
        mean_ms_per_step: 1e3 / rates.mean,
        particle_steps_per_s: sps * particles as f64,
        bond_steps_per_s: sps * intact as f64,
        physics,
        engaged: None,
        stages: Vec::new(),
    })
}

fn header() -> String {
    format!(
        "{:<44} {:>3} {:>9} {:>8} {:>5} {:>7} {:>8} {:>9} {:>17} {:>17}",
        "case",
        "dim",
        "particles",
        "bonds",
        "gap",
        "bonds/p",
        "threads",
        "ms/step",
        "particle-steps/s",
        "bond-steps/s"
    )
}

/// The row's case with its physics and whether it cut.
fn label(row: &BenchRow) -> String {
    let mut case = row.case.clone();
    if !row.physics.is_empty() {
        case += &format!(" (+{})", row.physics.join(", "));
    }
    if row.engaged == Some(false) {
        case += " [not cutting yet]";
    }
    case
}

fn line(row: &BenchRow) -> String {
    let case = label(row);
    format!(
        "{:<44} {:>3} {:>9} {:>8} {:>5} {:>7.2} {:>8} {:>9.3} {:>17.3e} {:>17.3e}",
        case,
        row.dim,
        row.particles,
        row.bonds,
        row.bond_gap.map_or("-".into(), |g| format!("{g}")),
        row.bonds_per_particle,
        row.threads,
        row.ms_per_step,
        row.particle_steps_per_s,
        row.bond_steps_per_s
    )
}

pub fn run(plan: &BenchPlan, json: bool) -> Result<(), AppError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let most = *plan.threads.iter().max().unwrap_or(&1);
    let say = |s: String| {
        if json {
            eprintln!("{s}");
        } else {
            println!("{s}");
        }
    };
    say(format!(
        "rockcut bench on {cores} cores: bonded blocks (r = 1–1.5 mm) under platen compression and cutting scenes, best of 5 batches"
    ));
    say(header());
    let mut rows = Vec::new();
    let mut notes = Vec::new();
    for dim in [Dimension::D2, Dimension::D3] {
        for &n in &plan.sizes {
            let started = Instant::now();
            let particles = pool(most)?.install(|| block_particles(dim, n, 1));
            notes.push(format!(
                "packing {} {} took {:.1} s ({most} threads)",
                particles.len(),
                if dim == Dimension::D2 {
                    "discs"
                } else {
                    "spheres"
                },
                started.elapsed().as_secs_f64()
            ));
            for &gap in &plan.gaps {
                if plan.overheads && gap == plan.gaps[0] {
                    notes.extend(overhead_notes(dim, &particles, gap, most)?);
                }
                let steps = (2.0e7 / particles.len() as f64).clamp(20.0, 2000.0) as usize;
                for &t in &plan.threads {
                    let mut sim =
                        pool(most)?.install(|| block_simulation(dim, &particles, gap, None))?;
                    let row = measure("block", &mut sim, t, steps, Some(gap), Vec::new())?;
                    say(line(&row));
                    rows.push(row);
                    for &ratio in &plan.moments {
                        let mut sim = pool(most)?
                            .install(|| block_simulation(dim, &particles, gap, Some(ratio)))?;
                        let physics = vec![format!("moments {ratio}")];
                        let row = measure("block", &mut sim, t, steps, Some(gap), physics)?;
                        say(line(&row));
                        rows.push(row);
                    }
                }
            }
        }
    }
    for path in &plan.scenes {
        for row in scene_rows(path, &plan.threads, plan.scene_steps, &mut notes)? {
            say(line(&row));
            rows.push(row);
        }
    }
    for n in &notes {
        say(n.clone());
    }
    if plan.overheads {
        say(rerun_overhead()?);
        if let Some(note) = checkpoint_cost::checkpoint_overhead(most)? {
            say(note);
        }
    }
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&rows).expect("rows serialise")
        );
    }
    Ok(())
}

/// Rows for one scene: prepared as `rockcut run` prepares it, run until its first tool touches
/// the rock, then timed on each thread count with the time of each stage. A scene with a wear
/// section is timed again without it, and a note says what wear adds to its step.
fn scene_rows(
    path: &Path,
    threads: &[usize],
    steps: usize,
    notes: &mut Vec<String>,
) -> Result<Vec<BenchRow>, AppError> {
    let file = SceneFile::load(path)?;
    let mut rows = timed_scene(&file, threads, steps, notes)?;
    if file.scene.section::<WearSection>().is_some() {
        let mut without = file.clone();
        without.scene.sections.remove::<WearSection>();
        let plain = timed_scene(&without, threads, steps, notes)?;
        for (worn, sharp) in rows.iter().zip(&plain) {
            notes.push(wear_note(&file.scene.name, worn, sharp));
        }
        rows.extend(plain);
    }
    Ok(rows)
}

/// The rows of one prepared scene (see [`scene_rows`]); the notes say when it was engaged, what
/// the whole run would take and where each row's step went.
fn timed_scene(
    file: &SceneFile,
    threads: &[usize],
    steps: usize,
    notes: &mut Vec<String>,
) -> Result<Vec<BenchRow>, AppError> {
    let most = *threads.iter().max().unwrap_or(&1);
    let started = Instant::now();
    let mut ready = pool(most)?.install(|| ready(file))?;
    let prepared_s = started.elapsed().as_secs_f64();
    let started = Instant::now();
    const MAX_APPROACH_S: f64 = 90.0;
    let limit = (ready.steps / 2).max(1);
    let engaged = pool(most)?.install(|| run_until_engaged(&mut ready.sim, limit, MAX_APPROACH_S));
    let name = &file.scene.name;
    notes.push(format!(
        "{name}: prepared in {prepared_s:.1} s; {} after {} steps ({:.1} s)",
        if engaged {
            "a tool touched the rock"
        } else {
            "no tool touched the rock yet"
        },
        ready.sim.clock().step,
        started.elapsed().as_secs_f64()
    ));
    let physics: Vec<String> = file.scene.sections.keys().map(str::to_owned).collect();
    add_stage_clock(&mut ready.sim);
    let mut rows = Vec::new();
    for &t in threads {
        reset_stage_clock(&mut ready.sim);
        let mut row = measure(name, &mut ready.sim, t, steps, None, physics.clone())?;
        row.engaged = Some(engaged);
        row.stages = stage_times(&ready.sim);
        notes.push(format!(
            "{} on {}, time per stage: {}",
            label(&row),
            threads_label(t),
            shares(&row.stages)
        ));
        rows.push(row);
    }
    if let Some(fastest) = rows.iter().map(|r| r.ms_per_step).reduce(f64::min) {
        notes.push(format!(
            "{name}: its {} steps would take {} at its fastest rate above",
            ready.steps,
            duration(ready.steps as f64 * fastest / 1e3)
        ));
    }
    Ok(rows)
}

/// What wear adds to a step of `scene`: the row with wear against the row without it (same
/// thread count), in the stages wear changes: Wear (accumulating), Reshape, and the tool
/// contacts (Neighbours and Forces: the search over the surface the wear section refines). The
/// other stages do not depend on wear; comparing whole steps would add this machine's noise.
fn wear_note(scene: &str, worn: &BenchRow, sharp: &BenchRow) -> String {
    let stage = |row: &BenchRow, name: &str| {
        row.stages
            .iter()
            .find(|t| t.stage == name)
            .map_or(0.0, |t| t.ms_per_step)
    };
    let contacts = |row: &BenchRow| stage(row, "Neighbours") + stage(row, "Forces");
    let base: f64 = sharp.stages.iter().map(|t| t.ms_per_step).sum();
    let percent = |ms: f64| 100.0 * ms / base;
    let (accumulate, reshape) = (stage(worn, "Wear"), stage(worn, "Reshape"));
    let refined = contacts(worn) - contacts(sharp);
    format!(
        "{scene} on {}: wear adds {:+.1} % to a step: accumulating {:+.1} %, reshaping {:+.1} %, tool contacts on the refined surface {:+.1} %",
        threads_label(worn.threads),
        percent(accumulate + reshape + refined),
        percent(accumulate),
        percent(reshape),
        percent(refined)
    )
}

/// "1 thread", "2 threads".
fn threads_label(threads: usize) -> String {
    if threads == 1 {
        "1 thread".into()
    } else {
        format!("{threads} threads")
    }
}

/// `seconds` in seconds below a minute, else in minutes.
fn duration(seconds: f64) -> String {
    if seconds < 60.0 {
        format!("{seconds:.0} s")
    } else {
        format!("{:.1} min", seconds / 60.0)
    }
}

/// Steps `sim` until some tool has a particle in contact, at most `limit` steps and `seconds` of
/// wall time; whether one has.
fn run_until_engaged(sim: &mut Simulation, limit: u64, seconds: f64) -> bool {
    let touching = |sim: &Simulation| sim.tools().iter().any(|(_, _, load)| load.contacts > 0);
    let started = Instant::now();
    for _ in 0..limit {
        if touching(sim) || started.elapsed().as_secs_f64() > seconds {
            break;
        }
        sim.step();
    }
    touching(sim)
}

/// The cost of a pick pressed into the block of `particles` bonded at `gap` and of heat, as
/// notes.
fn overhead_notes(
    dim: Dimension,
    particles: &Particles,
    gap: f64,
    threads: usize,
) -> Result<Vec<String>, AppError> {
    let count = particles.len();
    let mut notes = Vec::new();
    let (overhead, touching) = pool(threads)?.install(|| tool_overhead(dim, particles, gap))?;
    notes.push(format!(
        "a pick pressed into the {count}-particle block ({touching} particles touching it): {:+.1} % time per step ({threads} threads)",
        100.0 * overhead
    ));
    for every in [Some(100), None] {
        let (overhead, n) = pool(threads)?.install(|| heat_overhead(dim, particles, gap, every))?;
        notes.push(format!(
            "heat on ({count}-particle block, a thermal step every {n} steps{}): {:+.1} % time per step ({threads} threads)",
            if every.is_none() { ", automatic" } else { ", as in a cut" },
            100.0 * overhead
        ));
    }
    Ok(notes)
}

/// How much longer a step takes with a standard pick pressed into the side of the block
/// ([`block_scene::pressed_pick`]; relative: 0.05 is 5 % slower), and how many particles touch
/// the pick at the end.
pub fn tool_overhead(
    dim: Dimension,
    particles: &Particles,
    gap: f64,
) -> Result<(f64, usize), AppError> {
    let steps = (1.0e7 / particles.len() as f64).clamp(20.0, 1000.0) as usize;
    let base = steps_per_second(&mut block_simulation(dim, particles, gap, None)?, steps);
    let mut scene = block_scene::block_scene(dim, particles, gap, None);
    scene.tools.push(block_scene::pressed_pick(dim, particles));
    let mut sim = block_scene::simulation_of(scene)?;
    let with = steps_per_second(&mut sim, steps);
    Ok((base / with - 1.0, sim.tools()[0].2.contacts))
}

/// How much longer a step takes with the thermal model on ([`block_scene::heated`]; a thermal
/// step every `every` steps, automatic when `None`), and the mechanical steps per thermal step
/// it ran with. Timing whole steps with and without heat drowns a few per cent in this
/// machine's noise, so each part is timed on its own, best of five, and set against the best
/// mechanical step: the thermal step once every N steps, the exposure update at most every
/// `EXPOSURE_INTERVAL` thermal steps, and the per-step exchange at wall and tool contacts.
pub fn heat_overhead(
    dim: Dimension,
    particles: &Particles,
    gap: f64,
    every: Option<u64>,
) -> Result<(f64, u64), AppError> {
    let step = 1.0 / steps_per_second(&mut block_simulation(dim, particles, gap, None)?, 200);
    let scene = block_scene::block_scene(dim, particles, gap, None);
    let mut sim = block_scene::simulation_of(block_scene::heated(scene, every))?;
    for _ in 0..20 {
        sim.step();
    }
    let n = sim.world.resource::<HeatLedger>().interval;
    let best = |sim: &mut Simulation, run: &dyn Fn(&mut Simulation)| {
        (0..5)
            .map(|_| {
                let started = Instant::now();
                run(sim);
                started.elapsed().as_secs_f64()
            })
            .fold(f64::INFINITY, f64::min)
    };
    let thermal = best(&mut sim, &|sim| {
        sim.world.resource_mut::<SimClock>().step = n;
        sim.world
            .run_system_once(thermal_step)
            .expect("thermal step runs");
    });
    let contacts = best(&mut sim, &|sim| {
        sim.world.run_system_once(tool_contact_heat).expect("runs");
        sim.world.run_system_once(wall_contact_heat).expect("runs");
    });
    let exposure = best(&mut sim, &|sim| {
        let p = sim.particles();
        let _ = exposed_areas(dim, &p.position, &p.radius);
    });
    let per_step = thermal / n as f64 + exposure / (EXPOSURE_INTERVAL * n) as f64 + contacts;
    Ok((per_step / step, n))
}

/// The step rate of a 10k-disc block with and without the Rerun logger at its default
/// interval, saving to a temporary file.
fn rerun_overhead() -> Result<String, AppError> {
    let particles = block_particles(Dimension::D2, 10_000, 2);
    let block = || block_simulation(Dimension::D2, &particles, 0.05, None);
    let interval = crate::scene::OutputSpec::default().rerun_interval;
    let steps = 2000;
    let base = steps_per_second(&mut block()?, steps);
    let dir = std::env::temp_dir().join(format!("rockcut-bench-{}", std::process::id()));
    std::fs::create_dir_all(&dir).map_err(|e| AppError(format!("{}: {e}", dir.display())))?;
    let path = dir.join("bench.rrd");
    let rec = rerun::RecordingStreamBuilder::new("rockcut-bench")
        .save(&path)
        .map_err(|e| AppError(format!("{}: {e}", path.display())))?;
    let mut logged = block()?;
    attach_logger(
        &mut logged,
        rec.clone(),
        (interval, ColorBy::Damage),
        |_| {},
    )?;
    let with_log = steps_per_second(&mut logged, steps);
    let _ = rec.flush_blocking();
    let _ = std::fs::remove_dir_all(&dir);
    Ok(format!(
        "Rerun logging every {interval} steps (10k discs, saving .rrd): {:.1} % slower ({:.0} vs {:.0} steps/s)",
        100.0 * (base / with_log - 1.0),
        with_log,
        base
    ))
}
