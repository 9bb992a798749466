//! The `rockcut` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::{Parser, Subcommand};

use rockcut::run::{run_scene, AppError, RerunMode, RunOptions};
use rockcut::scene::SceneFile;
use rockcut::setup::prepare;

#[derive(Parser)]
#[command(
    name = "rockcut",
    version,
    about = "Discrete element simulation of rock cutting"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Validate a scene and print what it holds, without running it.
    Check { scene: PathBuf },
    /// Run a scene and write summary.json, force CSVs and optionally a Rerun recording.
    Run {
        scene: PathBuf,
        /// Output folder [default: runs/<scene name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Number of steps, overriding the scene's end.
        #[arg(long)]
        steps: Option<u64>,
        /// Worker threads [default: all cores].
        #[arg(long)]
        threads: Option<usize>,
        /// off, save (recording.rrd in the output folder), or connect[=URL] to a running viewer.
        #[arg(long, default_value = "off")]
        rerun: String,
        /// No progress line.
        #[arg(long)]
        quiet: bool,
    },
    /// Write the standard pick and disc meshes (STL, OBJ) into a folder.
    Assets {
        #[arg(long, default_value = "assets")]
        out: PathBuf,
    },
    /// Summarise a saved Rerun recording: entities, rows, timelines, particles in the last frame.
    Inspect { recording: PathBuf },
    /// Measure particle-steps per second of bonded blocks under compression, and packing time.
    Bench {
        /// Print the step rows as JSON.
        #[arg(long)]
        json: bool,
        /// Particle counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "10000,100000")]
        sizes: Vec<usize>,
        /// Thread counts to measure.
        #[arg(long, value_delimiter = ',', default_value = "1,2")]
        threads: Vec<usize>,
    },
}

fn parse_rerun(arg: &str) -> Result<RerunMode, AppError> {
    match arg {
        "off" => Ok(RerunMode::Off),
        "save" => Ok(RerunMode::Save),
        "connect" => Ok(RerunMode::Connect(RerunMode::DEFAULT_URL.to_owned())),
        _ => match arg.strip_prefix("connect=") {
            Some(url) if !url.is_empty() => Ok(RerunMode::Connect(url.to_owned())),
            _ => Err(AppError(format!(
                "--rerun {arg}: expected off, save, connect or connect=URL (e.g. connect={})",
                RerunMode::DEFAULT_URL
            ))),
        },
    }
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, AppError> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err(AppError("--threads must be at least 1".into()));
        }
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| AppError(format!("cannot start the worker threads: {e}")))
}

fn check(path: &std::path::Path) -> Result<(), AppError> {
    let file = SceneFile::load(path)?;
    let prepared = prepare(&file)?;
    let s = &file.scene;
    let setup = &prepared.setup;
    println!("{}: scene \"{}\" is valid", path.display(), s.name);
    println!("  dimension      {:?}", s.dimension);
    println!("  materials      {}", prepared.material_names.join(", "));
    for (k, (sp, stats)) in s.specimens.iter().zip(&prepared.packings).enumerate() {
        println!(
            "  specimen {k}     {} particles of \"{}\", porosity {:.3} (bulk {:.3}), mean coordination {:.2}, largest overlap {:.2e}·r_min",
            stats.particles, sp.material, stats.porosity, stats.bulk_porosity, stats.mean_coordination, stats.max_overlap_ratio
        );
    }
    println!("  bonds          {}", setup.bonds.list.len());
    for w in &s.walls {
        println!(
            "  wall           {} at {} normal {} moving {} m/s",
            w.name, w.point, w.normal, w.velocity
        );
    }
    println!(
        "  time step      {:.4e} s (critical {:.4e} s), {} steps, {:.4e} s simulated",
        setup.dt,
        prepared.critical_dt,
        prepared.steps,
        setup.dt * prepared.steps as f64
    );
    println!("  damping        {:?}", setup.damping);
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Check { scene } => check(&scene),
        Command::Run {
            scene,
            out,
            steps,
            threads,
            rerun,
            quiet,
        } => (|| {
            let mode = parse_rerun(&rerun)?;
            let file = SceneFile::load(&scene)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&file.scene.name));
            let stop = Arc::new(AtomicBool::new(false));
            let flag = stop.clone();
            // Ctrl-C ends the run cleanly: the outputs of the steps done are still written.
            let _ = ctrlc::set_handler(move || flag.store(true, Ordering::Relaxed));
            let opts = RunOptions {
                out: out.clone(),
                steps,
                rerun: mode,
                progress: !quiet,
            };
            let summary = thread_pool(threads)?.install(|| run_scene(&file, &opts, &stop))?;
            println!(
                "{}: {} steps of {} particles in {:.1} s ({:.2} M particle-steps/s), {} of {} bonds broken{}",
                out.display(),
                summary.steps,
                summary.particles,
                summary.wall_seconds,
                summary.particle_steps_per_s / 1e6,
                summary.bonds_broken,
                summary.bonds_initial,
                if summary.completed { "" } else { " (interrupted)" }
            );
            Ok(())
        })(),
        Command::Assets { out } => (|| {
            std::fs::create_dir_all(&out)
                .map_err(|e| AppError(format!("{}: cannot create: {e}", out.display())))?;
            for (name, bytes) in rockcut::tool_shapes::standard_assets() {
                let path = out.join(name);
                rockcut::output::write_atomic(&path, &bytes)
                    .map_err(|e| AppError(format!("{}: cannot write: {e}", path.display())))?;
                println!("wrote {}", path.display());
            }
            Ok(())
        })(),
        Command::Inspect { recording } => rockcut::recording::read_summary(&recording).map(|s| {
            println!(
                "{}",
                serde_json::to_string_pretty(&s).expect("summary serialises")
            );
        }),
        Command::Bench {
            json,
            sizes,
            threads,
        } => rockcut::bench::run(&sizes, &threads, json),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
