//! The `rockcut` command line.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand};

use rockcut::error::AppError;
use rockcut::lab::calibrate::{self, StrengthPriority};
use rockcut::lab::calibrate_command::{self, CalibrateCommand, SweepCommand};
use rockcut::lab::conductivity;
use rockcut::lab::series;
use rockcut::lab::{parse_radii, LabOverrides, LabTest};
use rockcut::run::checkpoint_file::CheckpointEvery;
use rockcut::run::RerunMode;
use rockcut::run::{resume_run, run_scene, RunOptions, RunSummary};
use rockcut::scene::check_report::check_report;
use rockcut::scene::edit::Setting;
use rockcut::scene::material_file::MaterialFile;
use rockcut::scene::SceneFile;
use rockcut::study::{self, Study, Vary};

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
    Check(CheckArgs),
    /// Run a scene and write summary.json, force CSVs and optionally a Rerun recording.
    Run(RunArgs),
    /// Continue a run killed or stopped with Ctrl-C from its checkpoint.rcp, with the options it
    /// was started with; it ends as the uninterrupted run would have, bit for bit.
    Resume(ResumeArgs),
    /// A virtual laboratory test of a rock material file: E, ν and σc (ucs) or σt (brazilian),
    /// with summary.json, curve.csv and curve.png; or the effective thermal conductivity
    /// (conductivity), with summary.json, profile.csv and profile.png.
    Lab(LabArgs),
    /// Tabulate the dimensionless relationships (E, ν against kt/kn; σc, σt against Rt/Rn) for a
    /// material file's packing, as JSON and PNG plots.
    Sweep(SweepArgs),
    /// Find kn, kt, Rn, Rt that give target E, ν, σc, σt for a radius range, and write them as a
    /// material file.
    Calibrate(CalibrateArgs),
    /// Write the standard pick and disc meshes (STL, OBJ) into a folder.
    Assets(AssetsArgs),
    /// Summarise a saved Rerun recording: entities, rows, timelines, particles in the last frame.
    Inspect(InspectArgs),
    /// Carry a rock material file over to another radius range of the same ratio r_max/r_min
    /// by the similarity rule (2D: Rn, Rt ∝ r̄; 3D: kn, kt ∝ r̄, Rn, Rt ∝ r̄²), its laboratory
    /// specimens scaled alike; check it with `rockcut lab`.
    Scale(ScaleArgs),
    /// Write one self-contained HTML report of a run folder (RUN_DIR/report.html): forces,
    /// temperatures, wear, fragments, specific energy, a still of the rock and the run facts,
    /// beside the scene's reference values.
    Report(ReportArgs),
    /// A parameter study: every combination of the varied values runs as its own case folder
    /// (at most --jobs at once); then study.csv and plots of mean and peak cutting force,
    /// specific energy, peak tool temperature and worn volume against the values. Finished
    /// cases are skipped when run again.
    Study(StudyArgs),
    /// The cutting-force validation (docs/validation.md): speed and depth sweeps of the 2D and
    /// 3D pick scenes as studies, then validation.md with the tables, the quasi-static speed,
    /// the exponent of force against depth beside the theories, and plots. Hours on 2 cores;
    /// finished cases are kept when run again.
    Validate(ValidateArgs),
    /// Measure particle-steps per second of bonded blocks and of the shipped cutting scenes,
    /// and packing time (docs/performance.md).
    Bench(BenchArgs),
}

#[derive(clap::Args)]
struct CheckArgs {
    scene: PathBuf,
    /// Change one value of the scene as `run --set` does, PATH=VALUE (RON); repeatable.
    #[arg(long = "set", value_name = "PATH=VALUE")]
    settings: Vec<Setting>,
}

#[derive(clap::Args)]
struct RunArgs {
    scene: PathBuf,
    /// Output folder [default: runs/<scene name>].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Number of steps, overriding the scene's end.
    #[arg(long)]
    steps: Option<u64>,
    /// Worker threads [default: all cores].
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
    /// off, save (recording.rrd in the output folder), or connect[=URL] to a running viewer.
    #[arg(long, default_value = "off")]
    rerun: String,
    /// No progress line.
    #[arg(long)]
    quiet: bool,
    /// Change one value of the scene, PATH=VALUE (RON), e.g. tools.pick.friction=0.5 or
    /// time.end=Seconds(0.002); repeatable. Lists step by index or by name (tools.pick).
    #[arg(long = "set", value_name = "PATH=VALUE")]
    settings: Vec<Setting>,
    /// Save the complete state every T (5000steps, 90s, 10min, 2h of wall-clock time) as
    /// checkpoint.rcp, so that `rockcut resume` continues a killed run; Ctrl-C always saves.
    #[arg(long, value_name = "T")]
    checkpoint_every: Option<CheckpointEvery>,
    /// Write ParaView frames every N steps: vtk/*.vtu (particles), vtk/*.vtp (broken bonds,
    /// tool surfaces) and run.pvd (the time series to open).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    vtk: Option<u64>,
}

#[derive(clap::Args)]
struct ResumeArgs {
    run_dir: PathBuf,
    /// Worker threads [default: all cores]; the result does not depend on them.
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
    /// No progress line.
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct LabArgs {
    #[arg(value_enum)]
    test: LabKind,
    material: PathBuf,
    /// Output folder [default: runs/<material>_<test>].
    #[arg(long)]
    out: Option<PathBuf>,
    /// conductivity: the rock's conductivity to calibrate the conductivity factor for,
    /// k=VALUE in W/(m·K), e.g. k=2.5; the factor is verified by a second run.
    #[arg(long)]
    target: Option<String>,
    /// conductivity with --target: write the material file with the factor found here (the
    /// input file itself only when named).
    #[arg(long)]
    write: Option<PathBuf>,
    /// Axial strain rate (1/s), overriding lab.strain_rate.
    #[arg(long)]
    strain_rate: Option<f64>,
    /// Specimen width (UCS, conductivity) or diameter (Brazilian) in m, overriding the file's.
    #[arg(long)]
    size: Option<f64>,
    /// Radius range r_min..r_max (m) of a random packing, overriding the file's.
    #[arg(long)]
    radii: Option<String>,
    /// Packing seed, overriding the file's.
    #[arg(long)]
    seed: Option<u64>,
    /// Specimens (seeds s, s+1, …) whose mean and scatter are reported, overriding
    /// lab.specimens.
    #[arg(long)]
    specimens: Option<usize>,
    /// Bond gap tolerance (fraction of the pair's mean radius), overriding bond_gap.
    #[arg(long)]
    bond_gap: Option<f64>,
    /// off, save (recording.rrd in the output folder), or connect[=URL].
    #[arg(long, default_value = "off")]
    rerun: String,
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
    #[arg(long)]
    quiet: bool,
}

#[derive(clap::Args)]
struct SweepArgs {
    material: PathBuf,
    /// Output JSON [default: assets/relationships_2d.json or _3d.json].
    #[arg(long)]
    out: Option<PathBuf>,
    /// kt/kn values of the elastic sweep [default: 0.05,0.1,0.2,0.35,0.5,0.75,1,1.5].
    #[arg(long, value_delimiter = ',')]
    kt_over_kn: Option<Vec<f64>>,
    /// Rt/Rn values of the strength sweep [default: 0.25,0.5,1,2,4,8].
    #[arg(long, value_delimiter = ',')]
    rt_over_rn: Option<Vec<f64>>,
    /// Bonds that carry moments: the radius ratio λ and, optionally, the moment-contribution
    /// factor β (default 1), e.g. `--moments 1.0,0.4` (docs/bond_moments.md); overrides the
    /// material's micro.moments.
    #[arg(long, value_delimiter = ',')]
    moments: Option<Vec<f64>>,
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
}

#[derive(clap::Args)]
struct CalibrateArgs {
    /// 2 or 3.
    #[arg(long)]
    dim: u8,
    /// Radius range r_min..r_max (m).
    #[arg(long)]
    radii: String,
    /// Targets, e.g. E=18.69GPa,nu=0.23,sigma_c=127.8MPa,sigma_t=12.3MPa.
    #[arg(long)]
    target: String,
    /// Material file whose density, friction, damping, bond gap, bond moments and laboratory
    /// specimens are kept [default: density 2650 kg/m³, friction 0.5, the table's bond gap and
    /// moments, three specimens 48 (2D) or 24–29 (3D) mean radii wide].
    #[arg(long)]
    base: Option<PathBuf>,
    /// Bonds that carry moments: the radius ratio λ and, optionally, the moment-contribution
    /// factor β (default 1), e.g. `--moments 1.0,0.4` (docs/bond_moments.md); overrides the
    /// base's micro.moments; the table must have been made with the same.
    #[arg(long, value_delimiter = ',')]
    moments: Option<Vec<f64>>,
    /// Relationships table [default: assets/relationships_2d.json or _3d.json].
    #[arg(long)]
    table: Option<PathBuf>,
    /// Material file to write [default: runs/calibrated_2d.ron or _3d.ron].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Name of the material in the file [default: the file's stem].
    #[arg(long)]
    name: Option<String>,
    /// Fix Rt/Rn instead of choosing it from the σc/σt relationship.
    #[arg(long)]
    rt_over_rn: Option<f64>,
    /// Fix kt/kn instead of choosing it for the target ν (ν then follows and is reported):
    /// for when ν and σc/σt cannot both be met and the strengths matter more.
    #[arg(long)]
    kt_over_kn: Option<f64>,
    /// The strength to match when σc/σt is out of the packing's reach or Rt/Rn is fixed
    /// (balanced: their geometric mean).
    #[arg(long, value_enum, default_value = "tensile")]
    priority: Priority,
    /// Relative tolerance of every target.
    #[arg(long, default_value_t = 0.03)]
    tolerance: f64,
    /// Verification runs at most.
    #[arg(long, default_value_t = 8)]
    iterations: usize,
    /// Packing seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Specimens per test of each verification run (seeds s, s+1, …), overriding the base's
    /// lab.specimens [default without --base: 3].
    #[arg(long)]
    specimens: Option<usize>,
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
}

#[derive(clap::Args)]
struct AssetsArgs {
    #[arg(long, default_value = "assets")]
    out: PathBuf,
}

#[derive(clap::Args)]
struct InspectArgs {
    recording: PathBuf,
}

#[derive(clap::Args)]
struct ScaleArgs {
    material: PathBuf,
    /// Radius range r_min..r_max (m).
    #[arg(long)]
    radii: String,
    /// Material file to write.
    #[arg(long)]
    out: PathBuf,
    /// Name of the material in the file [default: the file's stem].
    #[arg(long)]
    name: Option<String>,
}

#[derive(clap::Args)]
struct ReportArgs {
    run_dir: PathBuf,
    /// Report file [default: RUN_DIR/report.html].
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct StudyArgs {
    /// The scene whose values are varied.
    #[arg(required_unless_present = "collect")]
    scene: Option<PathBuf>,
    /// FIELD=V1,V2,… (RON values, as `run --set`), e.g. tools.pick.friction=0.3,0.4,0.5;
    /// repeatable: the cases are all combinations.
    #[arg(long = "vary", value_name = "FIELD=V1,V2,…")]
    varies: Vec<Vary>,
    /// Cases run at once.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Worker threads of each case [default: the cores shared among the jobs].
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
    /// Study folder [default: runs/<scene name>_study].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the case folders, cases.txt and study.sbatch (a Slurm job array, one case per
    /// task) instead of running; collect afterwards with --collect.
    #[arg(long)]
    emit_slurm: bool,
    /// Build study.csv and the plots from the case folders of a study folder, run here or
    /// on a cluster.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["scene", "varies", "emit_slurm"])]
    collect: Option<PathBuf>,
}

#[derive(clap::Args)]
struct ValidateArgs {
    /// The folder holding pick_cut_2d.ron and pick_cut_3d.ron.
    #[arg(long, default_value = "scenes")]
    scenes: PathBuf,
    /// Output folder [default: runs/validation].
    #[arg(long)]
    out: Option<PathBuf>,
    /// Run only these sweeps (speed_2d, depth_2d, speed_3d, depth_3d); repeatable.
    #[arg(long)]
    only: Vec<String>,
    /// Cases run at once.
    #[arg(long, default_value_t = 1)]
    jobs: usize,
    /// Worker threads of each case [default: the cores shared among the jobs].
    #[arg(long, value_parser = at_least_one)]
    threads: Option<usize>,
}

#[derive(clap::Args)]
struct BenchArgs {
    /// Print the step rows as JSON.
    #[arg(long)]
    json: bool,
    /// Particle counts of the blocks to measure.
    #[arg(long, value_delimiter = ',', default_value = "10000,100000")]
    sizes: Vec<usize>,
    /// Time no block, only the scenes.
    #[arg(long)]
    no_blocks: bool,
    /// Thread counts to measure.
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    threads: Vec<usize>,
    /// Bond gaps of the block (surface gap bonded, in mean radii; the shipped sandstones
    /// bond at 1.0).
    #[arg(long, value_delimiter = ',', default_value = "0.05,1.0")]
    gaps: Vec<f64>,
    /// Cutting scenes to time: `quick` (the shipped cutting scenes at test scale), `full`
    /// (the paper's four at full scale: minutes of packing), `none`, or scene files.
    #[arg(long, value_delimiter = ',', default_value = "quick")]
    scenes: Vec<String>,
    /// Steps timed per scene, once its tool touches the rock (enough to hold several
    /// reshapes and neighbour-list rebuilds).
    #[arg(long, default_value_t = 1000)]
    scene_steps: usize,
    /// Also measure the cost of a tool, of heat and of Rerun logging on the block, and of
    /// checkpoints on a cut.
    #[arg(long)]
    overheads: bool,
    /// Also time each block with bonds carrying moments of these radius ratios (e.g. 1.0).
    #[arg(long, value_delimiter = ',')]
    moments: Vec<f64>,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum LabKind {
    Ucs,
    Brazilian,
    Conductivity,
}

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
enum Priority {
    Tensile,
    Compressive,
    /// Their geometric mean.
    Balanced,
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

/// A count of at least 1 (`--threads`).
fn at_least_one(text: &str) -> Result<usize, String> {
    match text.parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("\"{text}\": give a whole number of at least 1")),
    }
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, AppError> {
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        builder = builder.num_threads(n);
    }
    builder
        .build()
        .map_err(|e| AppError(format!("cannot start the worker threads: {e}")))
}

fn check(path: &std::path::Path, settings: &[Setting]) -> Result<(), AppError> {
    let file = SceneFile::load_with(path, settings)?;
    for w in &file.warnings {
        eprintln!("warning: {w}");
    }
    for line in check_report(&file)? {
        println!("{line}");
    }
    Ok(())
}

/// One line on a finished (or interrupted) run.
fn report_run(out: &std::path::Path, summary: &RunSummary) {
    println!(
        "{}: {} steps of {} particles in {:.1} s ({:.2} M particle-steps/s), {} of {} bonds broken{}",
        out.display(),
        summary.steps,
        summary.particles,
        summary.wall_seconds,
        summary.particle_steps_per_s / 1e6,
        summary.bonds_broken,
        summary.bonds_initial,
        if summary.completed {
            String::new()
        } else {
            format!(" (interrupted: continue with `rockcut resume {}`)", out.display())
        }
    );
}

/// `rockcut check`.
fn check_command(args: CheckArgs) -> Result<(), AppError> {
    let CheckArgs { scene, settings } = args;
    check(&scene, &settings)
}

/// `rockcut run`.
fn run_command(args: RunArgs, stop: &'static AtomicBool) -> Result<(), AppError> {
    let RunArgs {
        scene,
        out,
        steps,
        threads,
        rerun,
        quiet,
        settings,
        checkpoint_every,
        vtk,
    } = args;
    let mode = parse_rerun(&rerun)?;
    let file = SceneFile::load_with(&scene, &settings)?;
    for w in &file.warnings {
        eprintln!("warning: {w}");
    }
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&file.scene.name));
    let opts = RunOptions {
        out: out.clone(),
        steps,
        rerun: mode,
        progress: !quiet,
        checkpoint_every,
        vtk_every: vtk,
    };
    let summary = thread_pool(threads)?.install(|| run_scene(&file, &opts, stop))?;
    report_run(&out, &summary);
    Ok(())
}

/// `rockcut resume`.
fn resume_command(args: ResumeArgs, stop: &'static AtomicBool) -> Result<(), AppError> {
    let ResumeArgs {
        run_dir,
        threads,
        quiet,
    } = args;
    let summary = thread_pool(threads)?.install(|| resume_run(&run_dir, !quiet, stop))?;
    report_run(&run_dir, &summary);
    Ok(())
}

/// `rockcut lab`.
fn lab_command(args: LabArgs, stop: &'static AtomicBool) -> Result<(), AppError> {
    let LabArgs {
        test,
        material,
        out,
        target,
        write,
        strain_rate,
        size,
        radii,
        seed,
        specimens,
        bond_gap,
        rerun,
        threads,
        quiet,
    } = args;
    let mode = parse_rerun(&rerun)?;
    let overrides = LabOverrides {
        strain_rate,
        size,
        radii: radii.as_deref().map(parse_radii).transpose()?,
        seed,
        specimens,
        bond_gap,
    };
    let test = match test {
        LabKind::Ucs => LabTest::Ucs,
        LabKind::Brazilian => LabTest::Brazilian,
        LabKind::Conductivity => {
            if !matches!(mode, RerunMode::Off) {
                return Err(AppError(
                    "--rerun: the conductivity test makes no recording; leave it out".into(),
                ));
            }
            let command: Vec<String> = std::env::args().skip(1).collect();
            let cmd = conductivity::ConductivityCommand {
                material,
                out,
                target,
                write,
                overrides,
                progress: !quiet,
                command_line: format!("rockcut {}", command.join(" ")),
            };
            return conductivity_command(&cmd, threads, stop);
        }
    };
    if target.is_some() || write.is_some() {
        return Err(AppError(
            "--target and --write belong to the conductivity test (rockcut lab conductivity FILE --target k=2.5); calibrate E, nu and the strengths with rockcut calibrate".into(),
        ));
    }
    let cmd = series::SeriesCommand {
        material,
        test,
        out,
        overrides,
        rerun: mode,
        progress: !quiet,
    };
    let (series, out) = thread_pool(threads)?.install(|| series::run_command(&cmd, stop))?;
    println!("{}", series.report());
    println!("outputs in {}", out.display());
    Ok(())
}

/// `rockcut lab conductivity`.
fn conductivity_command(
    cmd: &conductivity::ConductivityCommand,
    threads: Option<usize>,
    stop: &'static AtomicBool,
) -> Result<(), AppError> {
    let outcome = thread_pool(threads)?
        .install(|| conductivity::run_command(cmd, &Default::default(), stop))?;
    println!("{}", outcome.report);
    println!("outputs in {}", outcome.out.display());
    if outcome.calibration.as_ref().is_some_and(|c| !c.verified) {
        eprintln!(
            "warning: the verification run is not within {:.0} % of the target",
            100.0 * conductivity::VERIFY_TOLERANCE
        );
    }
    Ok(())
}

/// `rockcut sweep`.
fn sweep_command(args: SweepArgs, stop: &'static AtomicBool) -> Result<(), AppError> {
    let SweepArgs {
        material,
        out,
        kt_over_kn,
        rt_over_rn,
        moments,
        threads,
    } = args;
    let cmd = SweepCommand {
        material,
        out,
        kt_over_kn,
        rt_over_rn,
        moments,
    };
    let out = thread_pool(threads)?
        .install(|| calibrate_command::run_sweep(&cmd, stop, |line| println!("{line}")))?;
    println!("wrote {} and its plots", out.display());
    Ok(())
}

/// `rockcut calibrate`.
fn calibrate_command(args: CalibrateArgs, stop: &'static AtomicBool) -> Result<(), AppError> {
    let command: Vec<String> = std::env::args().skip(1).collect();
    let cmd = CalibrateCommand {
        dim: args.dim,
        radii: args.radii,
        target: args.target,
        base: args.base,
        moments: args.moments,
        table: args.table,
        out: args.out,
        name: args.name,
        rt_over_rn: args.rt_over_rn,
        kt_over_kn: args.kt_over_kn,
        priority: match args.priority {
            Priority::Tensile => StrengthPriority::Tensile,
            Priority::Compressive => StrengthPriority::Compressive,
            Priority::Balanced => StrengthPriority::Balanced,
        },
        tolerance: args.tolerance,
        iterations: args.iterations,
        seed: args.seed,
        specimens: args.specimens,
        command_line: format!("rockcut {}", command.join(" ")),
    };
    let outcome = thread_pool(args.threads)?
        .install(|| calibrate_command::run_calibrate(&cmd, stop, |line| println!("{line}")))?;
    println!("{}", outcome.comparison);
    println!("wrote {}", outcome.out.display());
    if !outcome.converged {
        eprintln!(
            "warning: not every target is within {:.0} %; see the notes above",
            100.0 * cmd.tolerance
        );
    }
    Ok(())
}

/// `rockcut assets`.
fn assets_command(args: AssetsArgs) -> Result<(), AppError> {
    let AssetsArgs { out } = args;
    std::fs::create_dir_all(&out)
        .map_err(|e| AppError(format!("{}: cannot create: {e}", out.display())))?;
    for (name, bytes) in rockcut::scene::tool_shapes::standard_assets() {
        let path = out.join(name);
        rockcut::files::write_atomic(&path, &bytes)
            .map_err(|e| AppError(format!("{}: cannot write: {e}", path.display())))?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

/// `rockcut inspect`.
fn inspect_command(args: InspectArgs) -> Result<(), AppError> {
    let InspectArgs { recording } = args;
    rockcut::view::recording::read_summary(&recording).map(|s| {
        println!(
            "{}",
            serde_json::to_string_pretty(&s).expect("summary serialises")
        );
    })
}

/// `rockcut scale`.
fn scale_command(args: ScaleArgs) -> Result<(), AppError> {
    let ScaleArgs {
        material,
        radii,
        out,
        name,
    } = args;
    let file = MaterialFile::load(&material)?;
    let (r_min, r_max) = parse_radii(&radii)?;
    let mut scaled = calibrate::scaled(&file.material, r_min, r_max)?;
    scaled.name = name.unwrap_or_else(|| {
        out.file_stem()
            .map_or("material".into(), |s| s.to_string_lossy().into_owned())
    });
    let header = format!(
                "Written by: rockcut scale {} --radii {radii} --out {}\n{} scaled to radii {r_min:e}..{r_max:e} m by similarity (scenes/materials/README.md); measure it with `rockcut lab ucs` and `rockcut lab brazilian`.\n",
                material.display(),
                out.display(),
                file.material.name
            );
    rockcut::files::write_atomic(
        &out,
        rockcut::scene::material_file::to_ron(&scaled, &header).as_bytes(),
    )
    .map_err(|e| AppError(format!("{}: cannot write: {e}", out.display())))?;
    println!("{}", out.display());
    Ok(())
}

/// `rockcut report`.
fn report_command(args: ReportArgs) -> Result<(), AppError> {
    let ReportArgs { run_dir, out } = args;
    rockcut::view::report::write_report(&run_dir, out.as_deref()).map(|path| {
        println!("{}", path.display());
    })
}

/// `rockcut study`.
fn study_command(args: StudyArgs) -> Result<(), AppError> {
    let StudyArgs {
        scene,
        varies,
        jobs,
        threads,
        out,
        emit_slurm,
        collect,
    } = args;
    if let Some(dir) = collect {
        let table = study::collect(&dir)?;
        println!("{}\n{}", table.text(), dir.join("study.csv").display());
        return Ok(());
    }
    let scene = scene.expect("clap requires a scene without --collect");
    let study = Study::plan(&scene, varies)?;
    let name = SceneFile::load(&scene)?.scene.name;
    let dir = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("{name}_study")));
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = threads.unwrap_or((cores / jobs.max(1)).max(1));
    if emit_slurm {
        let script = study::emit_slurm(&study, &dir, jobs, threads)?;
        println!(
            "{} cases; submit with `sbatch {}`, then `rockcut study --collect {}`",
            study.cases.len(),
            script.display(),
            dir.display()
        );
        return Ok(());
    }
    let table = study::run_study(&study, &dir, jobs, threads)?;
    println!("{}\n{}", table.text(), dir.join("study.csv").display());
    Ok(())
}

/// `rockcut validate`.
fn validate_command(args: ValidateArgs) -> Result<(), AppError> {
    let out = args.out.unwrap_or_else(rockcut::validate::default_out);
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let threads = args.threads.unwrap_or((cores / args.jobs.max(1)).max(1));
    let page = rockcut::validate::validate(&args.scenes, &out, &args.only, args.jobs, threads)?;
    println!("{page}{}", out.join("validation.md").display());
    Ok(())
}

/// `rockcut bench`.
fn bench_command(args: BenchArgs) -> Result<(), AppError> {
    let BenchArgs {
        json,
        sizes,
        no_blocks,
        threads,
        gaps,
        scenes,
        scene_steps,
        overheads,
        moments,
    } = args;
    rockcut::bench::run(
        &rockcut::bench::BenchPlan {
            sizes: if no_blocks { Vec::new() } else { sizes },
            threads,
            gaps,
            scenes: rockcut::bench::scene_list(&scenes),
            scene_steps,
            overheads,
            moments,
        },
        json,
    )
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // Ctrl-C ends a run cleanly at its next step: the outputs of the steps done are written and
    // a checkpoint is saved; the command then exits with 130.
    let stop = stop_on_ctrl_c();
    let result = match cli.command {
        Command::Check(args) => check_command(args),
        Command::Run(args) => run_command(args, stop),
        Command::Resume(args) => resume_command(args, stop),
        Command::Lab(args) => lab_command(args, stop),
        Command::Sweep(args) => sweep_command(args, stop),
        Command::Calibrate(args) => calibrate_command(args, stop),
        Command::Assets(args) => assets_command(args),
        Command::Inspect(args) => inspect_command(args),
        Command::Scale(args) => scale_command(args),
        Command::Report(args) => report_command(args),
        Command::Study(args) => study_command(args),
        Command::Validate(args) => validate_command(args),
        Command::Bench(args) => bench_command(args),
    };
    match result {
        Ok(()) if stop.load(Ordering::Relaxed) => ExitCode::from(130),
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// A flag that Ctrl-C raises: the running simulation ends at its next step and what it finished
/// is kept. A second Ctrl-C (or one while a scene is still packing) quits at once.
fn stop_on_ctrl_c() -> &'static AtomicBool {
    static STOP: AtomicBool = AtomicBool::new(false);
    let _ = ctrlc::set_handler(|| {
        if STOP.swap(true, Ordering::Relaxed) {
            eprintln!("\nquit");
            std::process::exit(130);
        }
        eprintln!("\nstopping at the next step (Ctrl-C again to quit now)");
    });
    &STOP
}
