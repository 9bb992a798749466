//! The virtual rock laboratory (paper section 6): unconfined compression (UCS) and Brazilian
//! tests on specimens made by the project's packing, loaded between two rigid frictionless
//! platens at a constant axial strain rate.
//!
//! - UCS: a 2:1 prism (2D) or cylinder (3D). The axial strain is measured on the specimen by two
//!   gauge layers at 1/4 and 3/4 of its height, the lateral strain by the particles on its sides
//!   in the middle half (so the platen contacts' compliance is not in E or ν). E is the
//!   least-squares slope of stress against axial strain over the linear part of the loading
//!   branch: from 10 % of the peak stress to 50 % of it or to the first broken bond, whichever
//!   comes first (a side particle breaking loose moves the side gauge by a fraction of a radius,
//!   which is not the specimen's elastic strain); ν the slope of lateral against axial strain over
//!   the same points; σc the peak axial stress.
//! - Brazilian: a disc (2D) or a cylinder lying on its side (3D), σt = 2F/(πDt) with F the peak
//!   platen force until the disc splits (its second-largest bonded piece holds a fifth of the
//!   particles) and t the thickness (1 m in 2D).

pub mod calibrate;
pub mod calibrate_command;
pub mod conductivity;
pub mod series;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use glam::DVec3;
use serde::Serialize;

use rockcut_systems::fragments::Clusters;
use rockcut_systems::packing::{Axis, PackingKind, PackingStats, Region};
use rockcut_systems::parallel::on_pool_worker;
use rockcut_systems::params::Dimension;
use rockcut_systems::particles::Particles;
use rockcut_systems::{AssemblySetup, Simulation};

use crate::csv_table::table;
use crate::error::AppError;
use crate::files::write_files_into;
use crate::progress::Progress;
use crate::scene::material_file::{MaterialFile, RockMaterial};
use crate::scene::setup::{prepare, with_physics, Ready};
use crate::scene::{
    ColorBy, DtSpec, EndSpec, OutputSpec, SafetyFactor, Scene, SceneFile, ShapeSpec, SpecimenSpec,
    TimeSpec, WallSpec,
};
use crate::view::plot::{LinePlot, Series};
use crate::view::rerun_log::RerunMode;
use crate::view::rerun_log::{attach_logger, close_stream, open_stream};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum LabTest {
    Ucs,
    Brazilian,
}

/// How a laboratory run is carried out.
#[derive(Clone, Debug)]
pub struct LabOptions {
    pub rerun: RerunMode,
    /// Where the recording goes with `RerunMode::Save`.
    pub recording: Option<PathBuf>,
    pub progress: bool,
    /// The run ends at this platen strain (total platen approach / specimen height) even if the
    /// specimen has not failed.
    pub max_platen_strain: f64,
}

impl Default for LabOptions {
    fn default() -> Self {
        Self {
            rerun: RerunMode::Off,
            recording: None,
            progress: false,
            max_platen_strain: 0.05,
        }
    }
}

/// One sample of a laboratory curve.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct CurvePoint {
    pub time_s: f64,
    /// Platen approach / specimen height (1).
    pub platen_strain: f64,
    /// Axial strain between the gauge layers, compression positive (UCS only).
    pub axial_strain: f64,
    /// Lateral strain of the specimen's sides, expansion positive (UCS only).
    pub lateral_strain: f64,
    /// Mean force of the two platens (N; 2D per m of thickness).
    pub force_n: f64,
    /// Axial stress F/A (UCS) or 2F/(πDt) (Brazilian) (Pa).
    pub stress_pa: f64,
    pub bonds_broken: usize,
}

/// What a laboratory test measured; the `summary.json` of `rockcut lab`.
#[derive(Clone, Debug, Serialize)]
pub struct LabResult {
    pub test: LabTest,
    pub material: String,
    pub dimension: Dimension,
    /// Whether the specimen failed (the load fell below the stop fraction of its peak).
    pub failed: bool,
    /// Whether the run went to its end (false: interrupted).
    pub completed: bool,
    /// Specimen width or diameter, height, thickness (m; 2D thickness 1).
    pub specimen_size_m: [f64; 3],
    pub packing: PackingStats,
    pub particles: usize,
    pub bonds_initial: usize,
    pub bonds_broken: usize,
    /// Of those, the bonds broken by their moments' share of the stress (bonds that carry
    /// moments only; null without).
    pub bonds_broken_by_moment: Option<u64>,
    pub strain_rate_per_s: f64,
    pub platen_speed_m_per_s: f64,
    pub dt_s: f64,
    pub steps: u64,
    pub wall_seconds: f64,
    /// UCS: E (Pa) and ν from the loading branch; null for a Brazilian test.
    pub young_modulus_pa: Option<f64>,
    pub poisson_ratio: Option<f64>,
    /// UCS: σc, the peak axial stress (Pa).
    pub peak_stress_pa: Option<f64>,
    /// Brazilian: σt = 2F/(πDt) at the peak force (Pa).
    pub tensile_strength_pa: Option<f64>,
    pub peak_force_n: f64,
    pub platen_strain_at_peak: f64,
    /// UCS: gauge strain at the peak.
    pub axial_strain_at_peak: Option<f64>,
    /// Stress at which the first bond broke (Pa; crack initiation), if one did before the peak.
    pub damage_onset_stress_pa: Option<f64>,
    /// Stress window of the E and ν fit, as fractions of the peak.
    pub fit_window: [f64; 2],
    pub fit_points: usize,
    /// Brazilian: fraction of the broken bonds within D/6 of the loaded diameter — near 1 when
    /// the disc splits along it, as a Brazilian test should.
    pub broken_near_loaded_diameter: Option<f64>,
    #[serde(skip)]
    pub curve: Vec<CurvePoint>,
}

/// A test also ends once the platen strain exceeds this multiple of the strain at the peak and
/// is more than `PLATEAU_STRAIN` beyond it, without the load having come back above the peak.
const PLATEAU_FACTOR: f64 = 2.5;
const PLATEAU_STRAIN: f64 = 0.005;

/// A specimen has split when its second-largest piece (particles held by intact bonds) holds at
/// least this fraction of its particles.
const SPLIT_FRACTION: f64 = 0.2;

/// The E and ν fit runs from `FIT_FROM` of the peak stress to `FIT_TO` of it or to the first
/// broken bond, whichever comes first; if damage begins so early that the window holds fewer
/// than `MIN_FIT_POINTS` samples, it runs to `FIT_TO` regardless (the reported window says so).
const FIT_FROM: f64 = 0.1;
const FIT_TO: f64 = 0.5;
const MIN_FIT_POINTS: usize = 20;

fn split(sim: &Simulation) -> bool {
    let clusters = Clusters::of(sim.particles().len(), sim.bonds());
    let mut sizes = clusters.sizes;
    sizes.sort_unstable_by(|a, b| b.cmp(a));
    sizes
        .get(1)
        .is_some_and(|&s| s as f64 >= SPLIT_FRACTION * sim.particles().len() as f64)
}

/// A Brazilian disc's load drop is its failure only once its centre has cracked: a broken bond
/// within this fraction of the diameter from the disc's axis. Drops from particles breaking
/// away under a platen leave the centre intact, and the platen reloads the disc.
const CENTRAL_CRACK_RADIUS: f64 = 0.25;

fn centre_cracked(sim: &Simulation, centre: DVec3, diameter: f64) -> bool {
    let p = sim.particles();
    sim.bonds().list.iter().filter(|b| !b.intact).any(|b| {
        let mid = 0.5 * (p.position[b.i as usize] + p.position[b.j as usize]);
        (mid - centre).truncate().length() <= CENTRAL_CRACK_RADIUS * diameter
    })
}

/// Brazilian tensile strength σt = 2F/(πDt) (Pa) from the peak force F (N), the diameter D and
/// the thickness t (m).
pub fn brazilian_tensile_strength(force: f64, diameter: f64, thickness: f64) -> f64 {
    2.0 * force / (std::f64::consts::PI * diameter * thickness)
}

/// Least-squares slope of y against x.
pub fn slope(points: &[(f64, f64)]) -> Option<f64> {
    let n = points.len() as f64;
    if points.len() < 3 {
        return None;
    }
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx) * (x - mx)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// Specimen geometry: the region it fills, its height between the platens (m) and its width or
/// diameter, height and thickness (m; 1 in 2D).
pub(crate) struct Specimen {
    pub(crate) region: Region,
    pub(crate) height: f64,
    pub(crate) size: [f64; 3],
}

fn specimen(material: &RockMaterial, test: LabTest) -> Specimen {
    let lab = &material.lab;
    match (test, material.dimension) {
        (LabTest::Ucs, Dimension::D2) => {
            let (w, h) = (lab.ucs_width, lab.ucs_height());
            Specimen {
                region: Region::Box {
                    min: DVec3::ZERO,
                    max: DVec3::new(w, h, 0.0),
                },
                height: h,
                size: [w, h, 1.0],
            }
        }
        (LabTest::Ucs, Dimension::D3) => {
            let (d, h) = (lab.ucs_width, lab.ucs_height());
            Specimen {
                region: Region::Cylinder {
                    center: DVec3::new(0.5 * d, 0.5 * h, 0.5 * d),
                    axis: Axis::Y,
                    radius: 0.5 * d,
                    length: h,
                },
                height: h,
                size: [d, h, d],
            }
        }
        (LabTest::Brazilian, Dimension::D2) => {
            let d = lab.brazilian_diameter;
            Specimen {
                region: Region::Disc {
                    center: DVec3::new(0.5 * d, 0.5 * d, 0.0),
                    radius: 0.5 * d,
                },
                height: d,
                size: [d, d, 1.0],
            }
        }
        (LabTest::Brazilian, Dimension::D3) => {
            let (d, t) = (lab.brazilian_diameter, lab.brazilian_thickness());
            Specimen {
                region: Region::Cylinder {
                    center: DVec3::new(0.5 * d, 0.5 * d, 0.5 * t),
                    axis: Axis::Z,
                    radius: 0.5 * d,
                    length: t,
                },
                height: d,
                size: [d, d, t],
            }
        }
    }
}

/// The scene of a laboratory test: the specimen between a bottom and a top platen that approach
/// each other at rate·height/2 each.
fn lab_scene(material: &RockMaterial, test: LabTest, spec: &Specimen) -> Scene {
    let v = 0.5 * material.lab.strain_rate * spec.height;
    let platen = |name: &str, y: f64, sign: f64| WallSpec {
        name: name.to_owned(),
        point: DVec3::new(0.0, y, 0.0),
        normal: DVec3::new(0.0, sign, 0.0),
        velocity: DVec3::new(0.0, sign * v, 0.0),
        kn: material.micro.kn,
        kt: crate::scene::NonNegative(0.0),
        friction: crate::scene::NonNegative(0.0),
        restitution: None,
    };
    Scene {
        name: format!(
            "{}_{}",
            material.name,
            match test {
                LabTest::Ucs => "ucs",
                LabTest::Brazilian => "brazilian",
            }
        ),
        dimension: material.dimension,
        materials: [("rock".to_owned(), material.micro)].into(),
        material_files: Default::default(),
        damping: material.damping,
        gravity: DVec3::ZERO,
        specimens: vec![SpecimenSpec {
            material: "rock".into(),
            shape: ShapeSpec(spec.region),
            packing: crate::scene::packing_file::SpecimenPacking::Packed(material.packing.0),
            bond_gap: Some(material.bond_gap),
        }],
        walls: vec![platen("bottom", 0.0, 1.0), platen("top", spec.height, -1.0)],
        tools: Vec::new(),
        supports: Vec::new(),
        time: TimeSpec {
            dt: DtSpec::Auto {
                safety: SafetyFactor(material.lab.dt_safety),
            },
            end: EndSpec::Steps(0),
        },
        output: OutputSpec {
            color_by: ColorBy::Damage,
            ..OutputSpec::default()
        },
        sections: Default::default(),
        reference: None,
    }
}

/// Particle groups whose mean positions measure the specimen's strains (UCS).
struct Gauges {
    bottom: Vec<usize>,
    top: Vec<usize>,
    /// 2D: the left and right sides; 3D: every side particle (radial gauge).
    left: Vec<usize>,
    right: Vec<usize>,
    axial_length0: f64,
    lateral_width0: f64,
    dimension: Dimension,
    axis: DVec3,
}

impl Gauges {
    fn new(p: &Particles, spec: &Specimen, dim: Dimension) -> Self {
        let h = spec.height;
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let band = |y0: f64| -> Vec<usize> {
            (0..p.len())
                .filter(|&i| (p.position[i].y - y0).abs() <= r_max)
                .collect()
        };
        let (bottom, top) = (band(0.25 * h), band(0.75 * h));
        let middle = |i: &usize| (p.position[*i].y - 0.5 * h).abs() <= 0.25 * h;
        let half_width = 0.5 * spec.size[0];
        let axis = DVec3::new(
            half_width,
            0.0,
            if dim == Dimension::D3 {
                half_width
            } else {
                0.0
            },
        );
        let (left, right): (Vec<usize>, Vec<usize>) = match dim {
            Dimension::D2 => (
                (0..p.len())
                    .filter(middle)
                    .filter(|&i| p.position[i].x - p.radius[i] < r_max)
                    .collect(),
                (0..p.len())
                    .filter(middle)
                    .filter(|&i| p.position[i].x + p.radius[i] > 2.0 * half_width - r_max)
                    .collect(),
            ),
            Dimension::D3 => (
                (0..p.len())
                    .filter(middle)
                    .filter(|&i| radial(p.position[i], axis) + p.radius[i] > half_width - r_max)
                    .collect(),
                Vec::new(),
            ),
        };
        let mut g = Self {
            bottom,
            top,
            left,
            right,
            axial_length0: 0.0,
            lateral_width0: 0.0,
            dimension: dim,
            axis,
        };
        (g.axial_length0, g.lateral_width0) = g.lengths(p);
        g
    }

    /// Distance between the gauge layers and the specimen's width (2D) or mean side radius (3D).
    fn lengths(&self, p: &Particles) -> (f64, f64) {
        let mean = |set: &[usize], f: &dyn Fn(usize) -> f64| {
            set.iter().map(|&i| f(i)).sum::<f64>() / set.len().max(1) as f64
        };
        let axial =
            mean(&self.top, &|i| p.position[i].y) - mean(&self.bottom, &|i| p.position[i].y);
        let lateral = match self.dimension {
            Dimension::D2 => {
                mean(&self.right, &|i| p.position[i].x) - mean(&self.left, &|i| p.position[i].x)
            }
            Dimension::D3 => mean(&self.left, &|i| radial(p.position[i], self.axis)),
        };
        (axial, lateral)
    }

    /// (axial strain, compression positive; lateral strain, expansion positive).
    fn strains(&self, p: &Particles) -> (f64, f64) {
        let (a, l) = self.lengths(p);
        (1.0 - a / self.axial_length0, l / self.lateral_width0 - 1.0)
    }

    fn usable(&self) -> bool {
        !self.bottom.is_empty()
            && !self.top.is_empty()
            && !self.left.is_empty()
            && (self.dimension == Dimension::D3 || !self.right.is_empty())
    }
}

/// Distance of `x` from the specimen's vertical axis through `axis` (3D).
fn radial(x: DVec3, axis: DVec3) -> f64 {
    DVec3::new(x.x - axis.x, 0.0, x.z - axis.z).length()
}

/// The specimen of `test` as a scene, built by the road every scene takes (`prepare`, then
/// `with_physics`), with its platens seated on it in between; and the height between them (m).
pub(crate) fn specimen_simulation(
    file: &MaterialFile,
    test: LabTest,
) -> Result<(Specimen, Ready, f64), AppError> {
    specimen_simulation_with(file, test, |_| {})
}

/// [`specimen_simulation`] of the test's scene after `complete` added to it (the conductivity
/// test's heat section).
pub(crate) fn specimen_simulation_with(
    file: &MaterialFile,
    test: LabTest,
    complete: impl FnOnce(&mut Scene),
) -> Result<(Specimen, Ready, f64), AppError> {
    let spec = specimen(&file.material, test);
    let mut scene = lab_scene(&file.material, test, &spec);
    complete(&mut scene);
    // Errors of the generated scene point into the material file, where its fields come from.
    let scene_file = SceneFile {
        path: file.path.clone(),
        text: file.text.clone(),
        scene,
        warnings: Vec::new(),
    };
    let mut prepared = prepare(&scene_file)?;
    let loaded_height = seat_platens(&mut prepared.setup);
    Ok((spec, with_physics(&scene_file, prepared)?, loaded_height))
}

/// Runs one laboratory test of `file`'s material.
pub fn run_lab(
    file: &MaterialFile,
    test: LabTest,
    opts: &LabOptions,
    stop: &AtomicBool,
) -> Result<LabResult, AppError> {
    on_pool_worker(|| {
        let (spec, ready, loaded_height) = specimen_simulation(file, test)?;
        let (packing, mut sim) = (ready.packings[0], ready.sim);
        let dt = sim.clock().dt;
        let rig = Rig::new(file, test, spec, &sim, loaded_height)?;
        let max_steps =
            (opts.max_platen_strain / (file.material.lab.strain_rate * dt)).ceil() as u64;
        let rec = match (&opts.rerun, &opts.recording) {
            (RerunMode::Off, _) => None,
            (mode, path) => {
                let path = path
                    .clone()
                    .unwrap_or_else(|| PathBuf::from("recording.rrd"));
                open_stream(mode, &path)?
            }
        };
        if let Some(rec) = &rec {
            let style = ((max_steps / 300).max(1), ColorBy::Damage);
            attach_logger(&mut sim, rec.clone(), style, |_| {})?;
        }
        let started = Instant::now();
        let loading = rig.load(&mut sim, opts, stop, max_steps)?;
        let wall_seconds = started.elapsed().as_secs_f64();
        let result = rig.result(&sim, loading, packing, wall_seconds);
        if let Some(rec) = rec {
            close_stream(&mut sim, rec, &opts.rerun);
        }
        Ok(result)
    })
}

/// Moves the platens onto the specimen's outermost particles, so that the loading starts at
/// once (a packing leaves up to a particle's size of space below the shape's faces); the height
/// between them (m).
fn seat_platens(setup: &mut AssemblySetup) -> f64 {
    let p = &setup.particles;
    let (bottom, top) = (0..p.len()).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| {
        (
            lo.min(p.position[i].y - p.radius[i]),
            hi.max(p.position[i].y + p.radius[i]),
        )
    });
    for (wall, y) in setup.walls.iter_mut().zip([bottom, top]) {
        wall.origin.y = y;
        wall.point = wall.origin;
    }
    top - bottom
}

/// A test's fixed facts, which every sample of its loading reads.
struct Rig<'a> {
    file: &'a MaterialFile,
    test: LabTest,
    spec: Specimen,
    /// The UCS specimen's strain gauges.
    gauges: Option<Gauges>,
    loaded_height: f64,
    /// The area the load is spread over for the stress (m², 2D per m).
    area: f64,
    /// The Brazilian disc's axis, in the x–y plane of the loading.
    disc_centre: DVec3,
    bonds_initial: usize,
}

/// The loading's record: the curve, its peak, and whether the specimen failed and the test ran
/// to its end.
struct Loading {
    curve: Vec<CurvePoint>,
    peak: CurvePoint,
    failed: bool,
    completed: bool,
}

impl<'a> Rig<'a> {
    fn new(
        file: &'a MaterialFile,
        test: LabTest,
        spec: Specimen,
        sim: &Simulation,
        loaded_height: f64,
    ) -> Result<Self, AppError> {
        let dim = file.material.dimension;
        let gauges = (test == LabTest::Ucs).then(|| Gauges::new(sim.particles(), &spec, dim));
        if gauges.as_ref().is_some_and(|g| !g.usable()) {
            return Err(AppError(format!(
                "{}: the UCS specimen ({} particles) is too small to place strain gauges; use a larger lab.ucs_width or smaller radii",
                file.path.display(),
                sim.particles().len()
            )));
        }
        let area = match (test, dim) {
            (LabTest::Ucs, Dimension::D2) => spec.size[0],
            (LabTest::Ucs, Dimension::D3) => std::f64::consts::PI * 0.25 * spec.size[0].powi(2),
            (LabTest::Brazilian, _) => 0.5 * std::f64::consts::PI * spec.size[0] * spec.size[2],
        };
        Ok(Self {
            file,
            test,
            disc_centre: DVec3::new(0.5 * spec.size[0], 0.5 * spec.size[0], 0.0),
            spec,
            gauges,
            loaded_height,
            area,
            bonds_initial: sim.bonds().list.len(),
        })
    }

    /// Steps the platens together until the specimen fails, `max_steps` pass or `stop` is set,
    /// sampling the curve every 2·10⁻⁶ of platen strain (a few thousand points before a
    /// typical peak).
    fn load(
        &self,
        sim: &mut Simulation,
        opts: &LabOptions,
        stop: &AtomicBool,
        max_steps: u64,
    ) -> Result<Loading, AppError> {
        let material = &self.file.material;
        let strain_step = material.lab.strain_rate * sim.clock().dt;
        let sample_every = ((2e-6 / strain_step).floor() as u64).max(1);
        let expected_steps = expected_failure_strain(self.test, material)
            .map_or(max_steps, |strain| {
                ((1.3 * strain / strain_step).ceil() as u64).clamp(1, max_steps)
            });
        let mut progress = Progress::new(expected_steps, opts.progress).up_to(max_steps);
        let mut loading = Loading {
            curve: Vec::new(),
            peak: CurvePoint::default(),
            failed: false,
            completed: true,
        };
        let mut broken_at_last_check = 0;
        for step in 1..=max_steps {
            if stop.load(Ordering::Relaxed) {
                loading.completed = false;
                break;
            }
            sim.step();
            progress.update(sim);
            if step % sample_every != 0 {
                continue;
            }
            if let Some(i) = sim.particles().first_non_finite() {
                return Err(AppError(format!(
                    "{}: the {:?} test went unstable at step {step} (particle {i}); lower the stiffness or check the micro parameters",
                    self.file.path.display(),
                    self.test
                )));
            }
            let point = self.sample(sim);
            loading.curve.push(point);
            if point.force_n > loading.peak.force_n {
                loading.peak = point;
            }
            if self.past_failure(sim, &point, &loading.peak) {
                loading.failed = true;
                break;
            }
            // A Brazilian disc has failed once it has split: after that its halves, squeezed
            // flat between the platens, may carry more than the splitting load, which is σt's.
            if self.test == LabTest::Brazilian && point.bonds_broken != broken_at_last_check {
                broken_at_last_check = point.bonds_broken;
                if split(sim) {
                    loading.failed = true;
                    break;
                }
            }
        }
        progress.finish();
        Ok(loading)
    }

    /// The platens' load, stress and strain now.
    fn sample(&self, sim: &Simulation) -> CurvePoint {
        let walls = sim.walls();
        let force = -0.5
            * walls
                .iter()
                .map(|(w, load)| load.force.dot(w.normal))
                .sum::<f64>();
        let approach: f64 = walls
            .iter()
            .map(|(w, _)| (w.point - w.origin).length())
            .sum();
        let (axial_strain, lateral_strain) = self
            .gauges
            .as_ref()
            .map_or((0.0, 0.0), |g| g.strains(sim.particles()));
        CurvePoint {
            time_s: sim.clock().time,
            platen_strain: approach / self.loaded_height,
            axial_strain,
            lateral_strain,
            force_n: force,
            stress_pa: force / self.area,
            bonds_broken: sim.bonds().broken_count(),
        }
    }

    /// Failure: with bonds broken, the load has dropped well below its peak or has not come
    /// back to it for a long stretch of strain (a residual plateau). A Brazilian disc's load
    /// also drops when a particle under a platen breaks away; that is no failure unless the
    /// centre has cracked, and the platen reloads the disc.
    fn past_failure(&self, sim: &Simulation, point: &CurvePoint, peak: &CurvePoint) -> bool {
        let plateau = point.platen_strain > PLATEAU_FACTOR * peak.platen_strain
            && point.platen_strain - peak.platen_strain > PLATEAU_STRAIN;
        let dropped = point.force_n < self.file.material.lab.stop_fraction * peak.force_n
            && (self.test == LabTest::Ucs
                || centre_cracked(sim, self.disc_centre, self.spec.size[0]));
        (plateau || dropped) && point.bonds_broken * 200 >= self.bonds_initial
    }

    /// Of a Brazilian disc's broken bonds, the fraction within a sixth of its diameter of the
    /// loaded diameter.
    fn broken_near_loaded_diameter(&self, sim: &Simulation) -> Option<f64> {
        (self.test == LabTest::Brazilian).then(|| {
            let d = self.spec.size[0];
            let broken: Vec<f64> = sim
                .bonds()
                .broken_midpoints(sim.particles())
                .map(|m| m.x)
                .collect();
            let near = broken
                .iter()
                .filter(|&&x| (x - 0.5 * d).abs() <= d / 6.0)
                .count();
            near as f64 / broken.len().max(1) as f64
        })
    }

    fn result(
        &self,
        sim: &Simulation,
        loading: Loading,
        packing: PackingStats,
        wall_seconds: f64,
    ) -> LabResult {
        let (test, spec, material) = (self.test, &self.spec, &self.file.material);
        let peak = loading.peak;
        let fit = ElasticFit::of(test, &loading.curve, &peak);
        let strain_rate = material.lab.strain_rate;
        LabResult {
            broken_near_loaded_diameter: self.broken_near_loaded_diameter(sim),
            test,
            material: material.name.clone(),
            dimension: material.dimension,
            failed: loading.failed,
            completed: loading.completed,
            specimen_size_m: spec.size,
            packing,
            particles: sim.particles().len(),
            bonds_initial: self.bonds_initial,
            bonds_broken: sim.bonds().broken_count(),
            bonds_broken_by_moment: sim
                .world
                .get::<rockcut_systems::bond_moments::BondMoments>(sim.assembly())
                .map(|m| m.broken_by_moment),
            strain_rate_per_s: strain_rate,
            platen_speed_m_per_s: 0.5 * strain_rate * spec.height,
            dt_s: sim.clock().dt,
            steps: sim.clock().step,
            wall_seconds,
            young_modulus_pa: fit.young,
            poisson_ratio: fit.poisson,
            peak_stress_pa: (test == LabTest::Ucs).then_some(peak.stress_pa),
            tensile_strength_pa: (test == LabTest::Brazilian)
                .then(|| brazilian_tensile_strength(peak.force_n, spec.size[0], spec.size[2])),
            peak_force_n: peak.force_n,
            platen_strain_at_peak: peak.platen_strain,
            axial_strain_at_peak: (test == LabTest::Ucs).then_some(peak.axial_strain),
            damage_onset_stress_pa: fit.damage_onset,
            fit_window: fit.window,
            fit_points: fit.points,
            curve: loading.curve,
        }
    }
}

/// E and ν fitted to the loading branch between [`FIT_FROM`] and [`FIT_TO`] of the peak stress,
/// before the first bond breaks where that leaves [`MIN_FIT_POINTS`].
struct ElasticFit {
    young: Option<f64>,
    poisson: Option<f64>,
    /// The stress at which the first bond broke.
    damage_onset: Option<f64>,
    /// The fitted stretch, as fractions of the peak stress.
    window: [f64; 2],
    points: usize,
}

impl ElasticFit {
    fn of(test: LabTest, curve: &[CurvePoint], peak: &CurvePoint) -> Self {
        let loading_branch = || curve.iter().take_while(|c| c.time_s <= peak.time_s);
        let damage_onset = loading_branch()
            .find(|c| c.bonds_broken > 0)
            .map(|c| c.stress_pa);
        let in_window = |c: &&CurvePoint| {
            c.stress_pa >= FIT_FROM * peak.stress_pa && c.stress_pa <= FIT_TO * peak.stress_pa
        };
        let mut loading: Vec<&CurvePoint> = loading_branch()
            .take_while(|c| c.bonds_broken == 0)
            .filter(in_window)
            .collect();
        if loading.len() < MIN_FIT_POINTS {
            loading = loading_branch().filter(in_window).collect();
        }
        let window = [
            FIT_FROM,
            loading
                .iter()
                .map(|c| c.stress_pa / peak.stress_pa)
                .fold(FIT_FROM, f64::max),
        ];
        let (young, poisson) = match test {
            LabTest::Ucs => {
                let stress: Vec<_> = loading
                    .iter()
                    .map(|c| (c.axial_strain, c.stress_pa))
                    .collect();
                let lateral: Vec<_> = loading
                    .iter()
                    .map(|c| (c.axial_strain, c.lateral_strain))
                    .collect();
                (slope(&stress), slope(&lateral))
            }
            LabTest::Brazilian => (None, None),
        };
        Self {
            young,
            poisson,
            damage_onset,
            window,
            points: loading.len(),
        }
    }
}

impl LabResult {
    /// The curve as CSV, one row per sample.
    pub fn curve_csv(&self) -> Vec<u8> {
        table(self.curve.iter().copied())
    }

    /// The stress–strain (UCS) or stress–platen strain (Brazilian) plot.
    pub fn plot(&self) -> LinePlot {
        let mpa = |c: &CurvePoint| c.stress_pa / 1e6;
        match self.test {
            LabTest::Ucs => LinePlot {
                title: format!("UCS {} ({:?})", self.material, self.dimension),
                x_label: "strain (%)".into(),
                y_label: "axial stress σ (MPa)".into(),
                series: vec![
                    Series {
                        label: "axial (gauges)".into(),
                        points: self
                            .curve
                            .iter()
                            .map(|c| (100.0 * c.axial_strain, mpa(c)))
                            .collect(),
                        color: [31, 119, 180],
                    },
                    Series {
                        label: "lateral (sides)".into(),
                        points: self
                            .curve
                            .iter()
                            .map(|c| (-100.0 * c.lateral_strain, mpa(c)))
                            .collect(),
                        color: [214, 39, 40],
                    },
                    Series {
                        label: "platens".into(),
                        points: self
                            .curve
                            .iter()
                            .map(|c| (100.0 * c.platen_strain, mpa(c)))
                            .collect(),
                        color: [150, 150, 150],
                    },
                ],
            },
            LabTest::Brazilian => LinePlot {
                title: format!("Brazilian {} ({:?})", self.material, self.dimension),
                x_label: "platen strain (%)".into(),
                y_label: "σt = 2F/(πDt) (MPa)".into(),
                series: vec![Series {
                    label: "platens".into(),
                    points: self
                        .curve
                        .iter()
                        .map(|c| (100.0 * c.platen_strain, mpa(c)))
                        .collect(),
                    color: [31, 119, 180],
                }],
            },
        }
    }

    /// Writes `summary.json`, `curve.csv` and `curve.png` into `out`, each atomically.
    pub fn write(&self, out: &Path) -> Result<(), AppError> {
        write_files_into(
            out,
            &[
                ("curve.csv", self.curve_csv()),
                ("curve.png", self.plot().png()),
                (
                    "summary.json",
                    serde_json::to_string_pretty(self)
                        .expect("summary serialises")
                        .into_bytes(),
                ),
            ],
        )
    }
}

/// Command-line changes to a material file's specimen, packing and loading.
#[derive(Clone, Copy, Debug, Default)]
pub struct LabOverrides {
    pub strain_rate: Option<f64>,
    /// UCS width or Brazilian diameter (m).
    pub size: Option<f64>,
    pub radii: Option<(f64, f64)>,
    pub seed: Option<u64>,
    pub specimens: Option<usize>,
    pub bond_gap: Option<f64>,
}

impl LabOverrides {
    pub fn apply(&self, m: &mut RockMaterial, test: LabTest) -> Result<(), AppError> {
        if let Some(rate) = self.strain_rate {
            if !(rate.is_finite() && rate > 0.0) {
                return Err(AppError(format!(
                    "--strain-rate {rate}: give a positive rate in 1/s, e.g. 0.5"
                )));
            }
            m.lab.strain_rate = rate;
        }
        if let Some(size) = self.size {
            if !(size.is_finite() && size > 0.0) {
                return Err(AppError(format!(
                    "--size {size}: give a positive size in m"
                )));
            }
            match test {
                LabTest::Ucs => m.lab.ucs_width = size,
                LabTest::Brazilian => m.lab.brazilian_diameter = size,
            }
        }
        if let Some(gap) = self.bond_gap {
            if !(gap.is_finite() && gap >= 0.0) {
                return Err(AppError(format!(
                    "--bond-gap {gap}: give a gap tolerance ≥ 0 as a fraction of the mean radius, e.g. 0.05"
                )));
            }
            m.bond_gap = crate::scene::NonNegative(gap);
        }
        if let Some(n) = self.specimens {
            if n == 0 {
                return Err(AppError(
                    "--specimens 0: give at least 1 (3 to 5 average out the packing's scatter)"
                        .into(),
                ));
            }
            m.lab.specimens = n;
        }
        if self.radii.is_some() || self.seed.is_some() {
            let (r0, r1, s0, fraction) = match m.packing.0 {
                PackingKind::Random {
                    r_min,
                    r_max,
                    seed,
                    solid_fraction,
                } => (r_min, r_max, seed, solid_fraction),
                PackingKind::Regular { radius } => (radius, radius, 0, None),
            };
            let (r_min, r_max) = self.radii.unwrap_or((r0, r1));
            m.packing.0 = PackingKind::Random {
                r_min,
                r_max,
                seed: self.seed.unwrap_or(s0),
                solid_fraction: fraction,
            };
        }
        Ok(())
    }
}

/// Parses a radius range `r_min..r_max` (m).
pub fn parse_radii(text: &str) -> Result<(f64, f64), AppError> {
    let bad = || {
        AppError(format!(
            "radius range \"{text}\": expected r_min..r_max in metres with 0 < r_min ≤ r_max, e.g. 1e-3..1.5e-3"
        ))
    };
    let (a, b) = text.split_once("..").ok_or_else(bad)?;
    let (a, b): (f64, f64) = (
        a.trim().parse().map_err(|_| bad())?,
        b.trim().parse().map_err(|_| bad())?,
    );
    if a > 0.0 && a <= b && b.is_finite() {
        Ok((a, b))
    } else {
        Err(bad())
    }
}

impl LabResult {
    /// A few lines for the terminal.
    pub fn report(&self) -> String {
        let mut s = format!(
            "{:?} test of {} ({:?}): {} particles, {} of {} bonds broken{}, {} steps in {:.1} s{}\n",
            self.test,
            self.material,
            self.dimension,
            self.particles,
            self.bonds_broken,
            self.bonds_initial,
            self.bonds_broken_by_moment
                .map_or(String::new(), |n| format!(" ({n} by their moments)")),
            self.steps,
            self.wall_seconds,
            if self.failed {
                ""
            } else {
                " — the specimen did not fail"
            }
        );
        let opt = |v: Option<f64>, scale: f64, unit: &str| {
            v.map_or("n/a".to_owned(), |v| format!("{:.4} {unit}", v / scale))
        };
        match self.test {
            LabTest::Ucs => s.push_str(&format!(
                "  E = {}   nu = {}   sigma_c = {}   (peak at {:.3} % gauge strain; first bond broke at {}; E and nu fitted over {:.0}-{:.0} % of the peak)",
                opt(self.young_modulus_pa, 1e9, "GPa"),
                opt(self.poisson_ratio, 1.0, ""),
                opt(self.peak_stress_pa, 1e6, "MPa"),
                100.0 * self.axial_strain_at_peak.unwrap_or(f64::NAN),
                opt(self.damage_onset_stress_pa, 1e6, "MPa"),
                100.0 * self.fit_window[0],
                100.0 * self.fit_window[1],
            )),
            LabTest::Brazilian => s.push_str(&format!(
                "  sigma_t = 2F/(pi D t) = {}   (peak force {:.4e} N)",
                opt(self.tensile_strength_pa, 1e6, "MPa"),
                self.peak_force_n
            )),
        }
        s
    }
}

/// The platen strain near which a specimen is expected to fail, from the macro properties the
/// material file records (`measured`), for the progress line; `None` without them. UCS: σc/E;
/// Brazilian: about 3·σt/E (the disc's platen strain at its peak in the shipped calibrations).
fn expected_failure_strain(test: LabTest, material: &RockMaterial) -> Option<f64> {
    let m = material.measured.as_ref()?;
    let strength = match test {
        LabTest::Ucs => m.compressive_strength_pa,
        LabTest::Brazilian => 3.0 * m.tensile_strength_pa,
    };
    (m.young_modulus_pa > 0.0 && strength > 0.0).then(|| strength / m.young_modulus_pa)
}
