//! The virtual laboratory's conductivity test: the UCS specimen of a material file (prism in 2D,
//! cylinder in 3D), packed and bonded as a scene would be, conducts heat between its bottom and
//! top layers held at two temperatures; its effective conductivity calibrates the material's
//! `conductivity_factor` so that the packing conducts like the rock.
//!
//! - The particles whose surface lies within one largest radius of the bottom or top face are
//!   held at the cold and the hot temperature; the others start on the linear profile between
//!   them. The particles stand still at their packed positions (no mechanics), nothing
//!   convects, and only the thermal problem advances (the mechanical stages skipped). The held
//!   layers and the frozen mechanics are the test scene's `heat` section ([`conductivity_heat`]):
//!   the test's simulation comes from `ready`, as every scene's.
//! - It runs in windows of the specimen's slowest relaxation time L²ρc/(π²k) until the heat
//!   the hot layer gives and the cold layer takes agree within 0.1 % and the measured
//!   conductivity has changed by less than 0.1 % since the previous window. (Agreement of the
//!   two flows alone is not enough: the profile's odd modes — the boundary layers settling —
//!   change both flows alike.)
//! - k_eff = j / (ΔT/Δy): ΔT/Δy between two gauge layers at 1/4 and 3/4 of the height (mean
//!   temperature over mean height of the particles within one largest radius of each), so that
//!   the contact resistance of the held layers is not counted, as the UCS test's strain gauges
//!   leave out the platens' compliance; j the heat flux in the specimen's core, from the flows
//!   of the pairs crossing planes between the gauges, weighted across the section (see
//!   [`CORE_INNER`]), so that the less conducting layer along the specimen's sides is not
//!   counted either. The whole section's q / (A · ΔT/Δy) — q the mean of the two flows, A the
//!   width × 1 m (2D) or πD²/4 (3D) — is reported beside it: it grows with the specimen's width
//!   (sandstone_3d: 3.99, 4.81, 5.12 W/(m·K) at D = 12, 24, 48 mm) where the core's does not
//!   (5.14 ± 0.29, 5.54 ± 0.05, 5.55).
//!
//! Every conductance is proportional to the solid's conductivity times the factor, so k_eff is
//! too: `--target k=VALUE` sets the factor to VALUE / k_eff(factor 1) and verifies it by a second
//! run on the same specimens.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use serde::Serialize;

use rockcut_systems::heat::{pair_conductances, HeatLedger, Thermal};
use rockcut_systems::packing::PackingStats;
use rockcut_systems::parallel::on_pool_worker;
use rockcut_systems::params::{Dimension, SimClock};
use rockcut_systems::particles::Particles;
use rockcut_systems::Simulation;

use crate::csv_table::table_with_header;
use crate::error::AppError;
use crate::files::{write_atomic, write_files_into};
use crate::lab::series::{specimen_files, specimen_folder, specimen_series, Scatter, COLORS};
use crate::lab::{specimen_simulation_with, LabOverrides, LabTest, Specimen};
use crate::scene::heat_section::{
    HeatSection, HeldTemperature, MechanicsSpec, PartitionSpec, RockThermalSpec, SubstepFraction,
    ThermalStepSpec,
};
use crate::scene::material_file::{to_ron, MaterialFile};
use crate::scene::specimen_slots::SpecimenSlots;
use crate::scene::supports_section::{select, Face, SupportRegion};
use crate::scene::{NonNegative, Positive, UnitFraction};
use crate::view::plot::{LinePlot, Series};

/// Relative agreement of the heat flows in and out, and relative change of k_eff between two
/// windows, at which the specimen is taken to be steady.
pub const STEADY_TOLERANCE: f64 = 1e-3;

/// Thermal steps per window.
const STEPS_PER_WINDOW: u64 = 100;

/// A `--target` run's verification must come within this fraction of the target.
pub const VERIFY_TOLERANCE: f64 = 0.02;

/// Significant digits of the factor written into the material file (the verification runs
/// with the rounded value).
const FACTOR_DIGITS: i32 = 4;

/// How a conductivity test is carried out.
#[derive(Clone, Debug)]
pub struct ConductivityOptions {
    /// Temperatures of the bottom and the top layer (°C).
    pub cold_c: f64,
    pub hot_c: f64,
    /// Windows (each [`STEPS_PER_WINDOW`] thermal steps of the specimen's slowest relaxation
    /// time) before the test gives up on reaching a steady state.
    pub max_windows: usize,
    pub progress: bool,
}

impl Default for ConductivityOptions {
    fn default() -> Self {
        Self {
            cold_c: 20.0,
            hot_c: 120.0,
            max_windows: 40,
            progress: false,
        }
    }
}

/// The specimen's cross-section and the core the bulk heat flux is measured in.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Section {
    /// The particles' extent across the specimen: 2D width, 3D diameter (m).
    pub extent_m: f64,
    /// W·1 m (2D) or πD²/4 (3D), from the extent (m²).
    pub area_m2: f64,
    /// ∫w dA of the core's lateral weight w (m²): 1 within [`CORE_INNER`] of the half-width or
    /// radius from the axis, falling to 0 at [`CORE_OUTER`].
    pub core_area_m2: f64,
}

/// The core flux gauge's lateral weight, as fractions of the half-width (2D) or radius (3D):
/// 1 up to `CORE_INNER`, a raised cosine down to 0 at `CORE_OUTER`. The outer quarter, where the
/// packing meets the specimen's sides and conducts less, is left out, as the gauges leave out
/// the held layers; the smooth fall keeps the sampling of a lattice's regularly spaced bonds
/// from biasing the sum.
pub const CORE_INNER: f64 = 0.25;
pub const CORE_OUTER: f64 = 0.75;

fn core_weight(s: f64) -> f64 {
    let s = s.abs();
    if s <= CORE_INNER {
        1.0
    } else if s >= CORE_OUTER {
        0.0
    } else {
        0.5 * (1.0 + (std::f64::consts::PI * (s - CORE_INNER) / (CORE_OUTER - CORE_INNER)).cos())
    }
}

/// ∫w ds over [−1, 1] (2D) or 2π∫w s ds over [0, 1] (3D), by the midpoint rule.
fn core_weight_integral(dim: Dimension) -> f64 {
    let n = 100_000;
    let h = 1.0 / n as f64;
    let sum: f64 = (0..n)
        .map(|k| {
            let s = (k as f64 + 0.5) * h;
            match dim {
                Dimension::D2 => 2.0 * core_weight(s),
                Dimension::D3 => 2.0 * std::f64::consts::PI * s * core_weight(s),
            }
        })
        .sum();
    sum * h
}

/// Horizontal planes between the gauges through which the core flux is averaged.
const FLUX_PLANES: usize = 16;

/// One height bin of the temperature profile.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct ProfileBin {
    pub from_m: f64,
    pub to_m: f64,
    /// Mean height and temperature of the particles in the bin.
    pub height_m: f64,
    pub temperature_c: f64,
    pub particles: usize,
}

/// What a conductivity test measured on one specimen; its `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ConductivityResult {
    pub test: &'static str,
    pub material: String,
    pub dimension: Dimension,
    /// Specimen width or diameter, height, thickness (m; 2D thickness 1).
    pub specimen_size_m: [f64; 3],
    pub packing: PackingStats,
    pub particles: usize,
    pub bonds: usize,
    /// The solid rock's conductivity k (W/(m·K)).
    pub solid_conductivity_w_per_m_k: f64,
    /// The factor the particle conductances were multiplied by.
    pub conductivity_factor: f64,
    /// k_eff = j / (ΔT/Δy): the bulk's, from the heat flux j in the specimen's core (W/(m·K)).
    pub effective_conductivity_w_per_m_k: f64,
    /// k_eff / (k · factor): what the packing makes of the particles' conductivity.
    pub ratio_to_particle_conductivity: f64,
    /// q / (A ΔT/Δy) over the whole section, the sides' less conducting layer included: the
    /// specimen's, lower than the bulk's by a layer of about half a radius on each side.
    pub specimen_conductivity_w_per_m_k: f64,
    pub section: Section,
    /// Heat flux in the core, the mean over the planes between the gauges (W/m²).
    pub core_heat_flux_w_per_m2: f64,
    /// The heat flow through those planes over q: 1 when steady (a check of the conductances).
    pub plane_flow_over_q: f64,
    /// Bottom and top temperature (°C).
    pub boundary_temperatures_c: [f64; 2],
    /// Particles held at the bottom and at the top.
    pub fixed_particles: [usize; 2],
    /// Heat the hot layer gave and the cold layer took per second over the last window (W;
    /// 2D per m of thickness), their mean, and their difference over the mean.
    pub heat_flow_in_w: f64,
    pub heat_flow_out_w: f64,
    pub heat_flow_w: f64,
    pub heat_flow_mismatch: f64,
    /// Relative change of k_eff over the last window.
    pub last_window_change: f64,
    /// Mean height (m) and temperature (°C) of the lower and the upper gauge layer, and their
    /// particle counts.
    pub gauge_heights_m: [f64; 2],
    pub gauge_temperatures_c: [f64; 2],
    pub gauge_particles: [usize; 2],
    /// ΔT/Δy between the gauges (K/m).
    pub temperature_gradient_k_per_m: f64,
    pub windows: usize,
    pub steps: u64,
    pub thermal_dt_s: f64,
    pub simulated_time_s: f64,
    pub wall_seconds: f64,
    #[serde(skip)]
    pub profile: Vec<ProfileBin>,
}

/// The thermal properties of a material file, or the error that says how to add them.
fn thermal_of(file: &MaterialFile) -> Result<RockThermalSpec, AppError> {
    file.material.thermal.ok_or_else(|| {
        AppError(format!(
            "{}: material \"{}\" has no thermal properties, so its conductivity cannot be measured; add thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 800.0) to it (scenes/materials/README.md)",
            file.path.display(),
            file.material.name
        ))
    })
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    sum / n.max(1) as f64
}

/// The error for temperatures the test cannot hold.
fn check_temperatures(cold: f64, hot: f64) -> Result<(), AppError> {
    if !(cold.is_finite() && hot.is_finite() && cold > -273.15 && hot > cold) {
        return Err(AppError(format!(
            "conductivity test temperatures {cold} and {hot} °C: give a cold and a hotter temperature above absolute zero, e.g. 20 and 120"
        )));
    }
    Ok(())
}

impl Section {
    /// The section of a specimen whose particles extend `extent` across it.
    fn of(dim: Dimension, extent: f64) -> Self {
        let half = 0.5 * extent;
        Self {
            extent_m: extent,
            area_m2: match dim {
                Dimension::D2 => extent,
                Dimension::D3 => std::f64::consts::PI * half * half,
            },
            core_area_m2: core_weight_integral(dim)
                * match dim {
                    Dimension::D2 => half,
                    Dimension::D3 => half * half,
                },
        }
    }
}

/// The specimen's section, and the axis the core is centred on (2D: x of the middle of the
/// extent; 3D: the cylinder's axis, x and z).
fn section_and_axis(p: &Particles, spec: &Specimen, dim: Dimension) -> (Section, [f64; 2]) {
    let n = p.len();
    let (extent, axis) = match dim {
        Dimension::D2 => {
            let lo = (0..n)
                .map(|i| p.position[i].x - p.radius[i])
                .fold(f64::INFINITY, f64::min);
            let hi = (0..n)
                .map(|i| p.position[i].x + p.radius[i])
                .fold(f64::NEG_INFINITY, f64::max);
            let extent = hi - lo;
            (extent, [lo + 0.5 * extent, 0.0])
        }
        Dimension::D3 => {
            let c = 0.5 * spec.size[0];
            let extent = 2.0
                * (0..n)
                    .map(|i| {
                        let x = p.position[i];
                        (x.x - c).hypot(x.z - c) + p.radius[i]
                    })
                    .fold(0.0, f64::max);
            (extent, [c, c])
        }
    };
    (Section::of(dim, extent), axis)
}

/// Where the test holds, gauges and weighs the specimen's particles.
struct Layout {
    dim: Dimension,
    /// The particles' heights (m).
    ys: Vec<f64>,
    r_max: f64,
    r_mean: f64,
    /// From the lowest particle's bottom to the highest one's top (m).
    height: f64,
    section: Section,
    axis: [f64; 2],
    /// The particles held at the cold (bottom) and at the hot (top) temperature.
    bottom: Vec<usize>,
    top: Vec<usize>,
    /// The gauge layers at 1/4 and 3/4 of the height, and their particles' mean heights.
    gauges: [Vec<usize>; 2],
    gauge_y: [f64; 2],
}

impl Layout {
    /// The layout of the specimen `p` whose layers `[bottom, top]` the heat section holds.
    fn of(p: &Particles, spec: &Specimen, dim: Dimension, held: [Vec<usize>; 2]) -> Self {
        let n = p.len();
        let ys: Vec<f64> = p.position.iter().map(|x| x.y).collect();
        let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
        let y_lo = (0..n)
            .map(|i| ys[i] - p.radius[i])
            .fold(f64::INFINITY, f64::min);
        let y_hi = (0..n)
            .map(|i| ys[i] + p.radius[i])
            .fold(f64::NEG_INFINITY, f64::max);
        let (section, axis) = section_and_axis(p, spec, dim);
        let [bottom, top] = held;
        let height = y_hi - y_lo;
        let band = |y0: f64| -> Vec<usize> {
            (0..n)
                .filter(|&i| (ys[i] - y0).abs() <= r_max)
                .filter(|i| !bottom.contains(i) && !top.contains(i))
                .collect()
        };
        let gauges = [band(y_lo + 0.25 * height), band(y_lo + 0.75 * height)];
        let gauge_y = gauges.each_ref().map(|g| mean(g.iter().map(|&i| ys[i])));
        Self {
            dim,
            ys,
            r_max,
            r_mean: mean(p.radius.iter().cloned()),
            height,
            section,
            axis,
            bottom,
            top,
            gauges,
            gauge_y,
        }
    }

    /// Whether the held layers and the gauges found particles, two largest radii apart.
    fn fits(&self) -> bool {
        !(self.bottom.is_empty()
            || self.top.is_empty()
            || self.gauges.iter().any(|g| g.is_empty())
            || self.gauge_y[1] - self.gauge_y[0] < 2.0 * self.r_max)
    }

    /// The mean heights of the cold and the hot layer.
    fn held_heights(&self) -> (f64, f64) {
        (
            mean(self.bottom.iter().map(|&i| self.ys[i])),
            mean(self.top.iter().map(|&i| self.ys[i])),
        )
    }

    /// The distance of `x` from the core's axis over the half-width or radius.
    fn lateral(&self, x: glam::DVec3) -> f64 {
        let half = 0.5 * self.section.extent_m;
        match self.dim {
            Dimension::D2 => (x.x - self.axis[0]) / half,
            Dimension::D3 => (x.x - self.axis[0]).hypot(x.z - self.axis[1]) / half,
        }
    }

    /// The mean temperature of each gauge layer.
    fn gauge_temperatures(&self, temperature: &[f64]) -> [f64; 2] {
        self.gauges
            .each_ref()
            .map(|g| mean(g.iter().map(|&i| temperature[i])))
    }
}

/// The test's `heat` section: the bottom and the top layer (the particles whose surface lies
/// within one largest radius of the specimen's bottom and top face) held at `cold` and `hot`,
/// everything else starting at `cold`; no friction heat, nothing convecting, a thermal step
/// every step at the stable sub-step (a steady state needs no transient accuracy), and the
/// mechanics frozen.
fn conductivity_heat(layers: [SupportRegion; 2], cold: f64, hot: f64) -> HeatSection {
    let [bottom, top] = layers;
    HeatSection {
        initial_c: cold,
        ambient_c: cold,
        chi: UnitFraction(0.0),
        partition: PartitionSpec::Effusivity,
        rock_convection_w_per_m2_k: NonNegative(0.0),
        tool_convection_w_per_m2_k: NonNegative(0.0),
        thermal_step: ThermalStepSpec::Every(1),
        substep_fraction: SubstepFraction(0.5),
        held: vec![
            HeldTemperature {
                region: bottom,
                temperature_c: cold,
            },
            HeldTemperature {
                region: top,
                temperature_c: hot,
            },
        ],
        mechanics: MechanicsSpec::Frozen,
        tools: Default::default(),
        horizon: None,
    }
}

/// The held layers' regions: the bottom and the top face of the specimen, one largest radius
/// of `file`'s packing deep.
fn held_layers(file: &MaterialFile) -> [SupportRegion; 2] {
    let (_, r_max) = file.radius_range();
    [Face::YMin, Face::YMax].map(|face| SupportRegion::Face {
        face,
        depth: Positive(r_max),
        specimen: 0,
    })
}

/// Starts the free particles on the linear profile between the held layers, so that only the
/// boundary layers' settling is left; returns the specimen's heat capacity (J/K).
fn start_on_linear_profile(sim: &mut Simulation, layout: &Layout, cold: f64, hot: f64) -> f64 {
    let (y_cold, y_hot) = layout.held_heights();
    let assembly = sim.assembly();
    let mut t = sim
        .world
        .get_mut::<Thermal>(assembly)
        .expect("the heat plugin is on");
    let t = &mut *t;
    for ((temperature, &fixed), &y) in t.temperature.iter_mut().zip(&t.fixed).zip(&layout.ys) {
        if !fixed {
            let s = ((y - y_cold) / (y_hot - y_cold)).clamp(0.0, 1.0);
            *temperature = cold + (hot - cold) * s;
        }
    }
    t.capacity.iter().sum()
}

/// The specimen's slowest relaxation time: the slowest mode of a slab of length L between held
/// faces decays in L²ρc/(π²k).
struct Relaxation {
    length: f64,
    /// ρc (J/(m³·K)).
    volumetric_heat: f64,
}

impl Relaxation {
    fn of(layout: &Layout, capacity: f64) -> Self {
        let (y_cold, y_hot) = layout.held_heights();
        Self {
            length: y_hot - y_cold,
            volumetric_heat: capacity / (layout.section.area_m2 * layout.height),
        }
    }

    fn time(&self, k: f64) -> f64 {
        self.length * self.length * self.volumetric_heat / (std::f64::consts::PI.powi(2) * k)
    }
}

/// What the test read at the end of a window.
#[derive(Clone, Copy, Debug)]
struct Reading {
    /// Heat the hot layer gave and the cold layer took per second, and their mean (W).
    q_in: f64,
    q_out: f64,
    q: f64,
    gauge_temperatures: [f64; 2],
    /// ΔT/Δy between the gauges (K/m).
    gradient: f64,
    /// q / (A ΔT/Δy): the whole section's conductivity.
    k: f64,
    mismatch: f64,
    /// Relative change of k since the previous window.
    change: f64,
}

/// The specimen set up for the test: its simulation with the heat model, and what the
/// measurement needs of it.
struct ConductivityRun<'a> {
    file: &'a MaterialFile,
    opts: &'a ConductivityOptions,
    thermal: RockThermalSpec,
    spec: Specimen,
    packing: PackingStats,
    sim: Simulation,
    layout: Layout,
    /// The particles' conductivity, the solid's times the factor (W/(m·K)).
    k_particles: f64,
    /// The heat model's pair conductances.
    pairs: Vec<(usize, usize, f64)>,
    relaxation: Relaxation,
}

/// Runs the conductivity test on one specimen of `file`'s material.
pub fn run_conductivity(
    file: &MaterialFile,
    opts: &ConductivityOptions,
    stop: &AtomicBool,
) -> Result<ConductivityResult, AppError> {
    on_pool_worker(|| {
        let mut run = ConductivityRun::new(file, opts)?;
        let started = Instant::now();
        let (reading, windows) = run.run_to_steady(stop)?;
        run.result(reading, windows, started)
    })
}

impl<'a> ConductivityRun<'a> {
    /// Packs and bonds the specimen, holds its layers and starts it on the linear profile.
    fn new(file: &'a MaterialFile, opts: &'a ConductivityOptions) -> Result<Self, AppError> {
        let thermal = thermal_of(file)?;
        let (cold, hot) = (opts.cold_c, opts.hot_c);
        check_temperatures(cold, hot)?;
        let layers = held_layers(file);
        let heat = conductivity_heat(layers, cold, hot);
        let (spec, ready, _) = specimen_simulation_with(file, LabTest::Ucs, |scene| {
            for m in scene.materials.values_mut() {
                m.thermal = Some(thermal);
            }
            scene.sections.insert::<HeatSection>(heat);
        })?;
        let (packing, mut sim) = (ready.packings[0], ready.sim);
        let slots = &sim.world.resource::<SpecimenSlots>().0;
        let held = layers.each_ref().map(|region| {
            let particles = select(region, sim.particles(), slots);
            particles.into_iter().map(|i| i as usize).collect()
        });
        let layout = Layout::of(sim.particles(), &spec, file.material.dimension, held);
        if !layout.fits() {
            return Err(AppError(format!(
                "{}: the specimen ({} particles, {:.4} m high) is too small for the conductivity test's held layers and gauges; use a larger lab.ucs_width (--size) or smaller radii",
                file.path.display(),
                layout.ys.len(),
                layout.height
            )));
        }
        let k_particles = thermal.conductivity_w_per_m_k.0 * thermal.conductivity_factor.0;
        let pairs = pair_conductances(&sim);
        let capacity = start_on_linear_profile(&mut sim, &layout, cold, hot);
        let relaxation = Relaxation::of(&layout, capacity);
        Ok(Self {
            file,
            opts,
            thermal,
            spec,
            packing,
            sim,
            layout,
            k_particles,
            pairs,
            relaxation,
        })
    }

    fn temperatures(&self) -> &[f64] {
        &self
            .sim
            .world
            .get::<Thermal>(self.sim.assembly())
            .expect("the heat plugin is on")
            .temperature
    }

    /// Runs windows of the relaxation time at the latest k_eff until the reading is steady;
    /// returns it and the number of windows.
    fn run_to_steady(&mut self, stop: &AtomicBool) -> Result<(Reading, usize), AppError> {
        let mut k_estimate = self.k_particles;
        let mut previous: Option<f64> = None;
        let mut windows = 0;
        loop {
            if windows == self.opts.max_windows {
                return Err(AppError(format!(
                    "{}: the conductivity test did not reach a steady state in {} steps ({windows} windows of the specimen's slowest relaxation time); check that its particles are bonded into one piece",
                    self.file.path.display(),
                    self.sim.clock().step
                )));
            }
            let (q_in, q_out) = self.run_window(self.relaxation.time(k_estimate), stop)?;
            windows += 1;
            let reading = self.read(q_in, q_out, previous)?;
            if self.opts.progress {
                eprintln!(
                    "window {windows}: heat in {q_in:.5e} W, out {q_out:.5e} W ({:.3} % apart), k_eff {:.5} W/(m K) ({:.3} % change)",
                    100.0 * reading.mismatch,
                    reading.k,
                    100.0 * reading.change
                );
            }
            previous = Some(reading.k);
            k_estimate = reading.k;
            if reading.mismatch > STEADY_TOLERANCE || reading.change > STEADY_TOLERANCE {
                continue;
            }
            return Ok((reading, windows));
        }
    }

    /// Advances [`STEPS_PER_WINDOW`] thermal steps over `window` seconds; returns the heat the
    /// hot layer gave and the cold layer took per second meanwhile.
    fn run_window(&mut self, window: f64, stop: &AtomicBool) -> Result<(f64, f64), AppError> {
        let sim = &mut self.sim;
        sim.world.resource_mut::<SimClock>().dt = window / STEPS_PER_WINDOW as f64;
        let before = (*sim.world.resource::<HeatLedger>(), sim.clock().time);
        for _ in 0..STEPS_PER_WINDOW {
            if stop.load(Ordering::Relaxed) {
                return Err(AppError(
                    "the conductivity test was interrupted before its specimen reached a steady state"
                        .into(),
                ));
            }
            sim.step();
        }
        let ledger = *sim.world.resource::<HeatLedger>();
        let span = sim.clock().time - before.1;
        Ok((
            (ledger.boundary_in_j - before.0.boundary_in_j) / span,
            (ledger.boundary_out_j - before.0.boundary_out_j) / span,
        ))
    }

    /// The gauges and the whole section's conductivity after a window with flows `q_in` and
    /// `q_out`; `previous` is the conductivity after the window before.
    fn read(&self, q_in: f64, q_out: f64, previous: Option<f64>) -> Result<Reading, AppError> {
        let q = 0.5 * (q_in + q_out);
        let t = self.layout.gauge_temperatures(self.temperatures());
        let gauge_y = self.layout.gauge_y;
        let gradient = (t[1] - t[0]) / (gauge_y[1] - gauge_y[0]);
        let k = q / (self.layout.section.area_m2 * gradient);
        if !(k.is_finite() && k > 0.0) {
            return Err(AppError(format!(
                "{}: the conductivity test gave no positive heat flow (in {q_in:e} W, out {q_out:e} W, gradient {gradient:e} K/m); check that the specimen's particles are bonded into one piece",
                self.file.path.display()
            )));
        }
        Ok(Reading {
            q_in,
            q_out,
            q,
            gauge_temperatures: t,
            gradient,
            k,
            mismatch: (q_in - q_out).abs() / q,
            change: previous.map_or(f64::INFINITY, |k0| (k - k0).abs() / k),
        })
    }

    /// The heat flowing down through [`FLUX_PLANES`] planes between the gauges, the mean over
    /// the planes: all of it, and the core's (each pair's flow weighted by [`core_weight`]
    /// where it crosses the plane).
    fn plane_flows(&self) -> (f64, f64) {
        let (ys, gauge_y) = (&self.layout.ys, self.layout.gauge_y);
        let temperatures = self.temperatures();
        let positions = &self.sim.particles().position;
        let (mut total, mut core) = (0.0, 0.0);
        for m in 0..FLUX_PLANES {
            let c = gauge_y[0] + (m as f64 + 0.5) / FLUX_PLANES as f64 * (gauge_y[1] - gauge_y[0]);
            for &(i, j, h) in &self.pairs {
                let (lower, upper) = if ys[i] < ys[j] { (i, j) } else { (j, i) };
                if !(ys[lower] < c && c <= ys[upper]) {
                    continue;
                }
                let f = h * (temperatures[upper] - temperatures[lower]);
                let along = (c - ys[lower]) / (ys[upper] - ys[lower]);
                let crossing = positions[lower].lerp(positions[upper], along);
                total += f;
                core += core_weight(self.layout.lateral(crossing)) * f;
            }
        }
        (total / FLUX_PLANES as f64, core / FLUX_PLANES as f64)
    }

    /// The steady specimen's result: the core's k_eff from the plane flows, checked against
    /// the held layers' flow.
    fn result(
        &self,
        r: Reading,
        windows: usize,
        started: Instant,
    ) -> Result<ConductivityResult, AppError> {
        let (total, core) = self.plane_flows();
        let q = r.q;
        let plane_flow_over_q = total / q;
        if (plane_flow_over_q - 1.0).abs() > 0.01 {
            return Err(AppError(format!(
                "{}: the heat flow through the specimen's planes ({total:.5e} W) differs from the held layers' ({q:.5e} W): the conductivity test's pair conductances no longer match the heat model's (rockcut_systems::heat)",
                self.file.path.display()
            )));
        }
        let flux = core / self.layout.section.core_area_m2;
        let k_bulk = flux / r.gradient;
        let (layout, clock) = (&self.layout, self.sim.clock());
        Ok(ConductivityResult {
            test: "conductivity",
            material: self.file.material.name.clone(),
            dimension: layout.dim,
            specimen_size_m: self.spec.size,
            packing: self.packing,
            particles: layout.ys.len(),
            bonds: self.sim.bonds().list.len(),
            solid_conductivity_w_per_m_k: self.thermal.conductivity_w_per_m_k.0,
            conductivity_factor: self.thermal.conductivity_factor.0,
            effective_conductivity_w_per_m_k: k_bulk,
            ratio_to_particle_conductivity: k_bulk / self.k_particles,
            specimen_conductivity_w_per_m_k: r.k,
            section: layout.section,
            core_heat_flux_w_per_m2: flux,
            plane_flow_over_q,
            boundary_temperatures_c: [self.opts.cold_c, self.opts.hot_c],
            fixed_particles: [layout.bottom.len(), layout.top.len()],
            heat_flow_in_w: r.q_in,
            heat_flow_out_w: r.q_out,
            heat_flow_w: q,
            heat_flow_mismatch: r.mismatch,
            last_window_change: r.change,
            gauge_heights_m: layout.gauge_y,
            gauge_temperatures_c: r.gauge_temperatures,
            gauge_particles: [layout.gauges[0].len(), layout.gauges[1].len()],
            temperature_gradient_k_per_m: r.gradient,
            windows,
            steps: clock.step,
            thermal_dt_s: clock.dt,
            simulated_time_s: clock.time,
            wall_seconds: started.elapsed().as_secs_f64(),
            profile: profile(
                &layout.ys,
                self.temperatures(),
                self.spec.height,
                layout.r_mean,
            ),
        })
    }
}

/// Mean temperature of the particles in bins about a mean diameter high over the specimen's
/// nominal height (the same bins for every specimen of a material); empty bins are left out.
fn profile(ys: &[f64], temperature: &[f64], height: f64, r_mean: f64) -> Vec<ProfileBin> {
    let bins = ((height / (2.0 * r_mean)).round() as usize).clamp(4, 200);
    let width = height / bins as f64;
    let mut sums = vec![(0.0, 0.0, 0usize); bins];
    for (&y, &t) in ys.iter().zip(temperature) {
        let k = ((y / width).floor().max(0.0) as usize).min(bins - 1);
        sums[k].0 += y;
        sums[k].1 += t;
        sums[k].2 += 1;
    }
    sums.iter()
        .enumerate()
        .filter(|(_, s)| s.2 > 0)
        .map(|(k, &(y, t, count))| ProfileBin {
            from_m: k as f64 * width,
            to_m: (k + 1) as f64 * width,
            height_m: y / count as f64,
            temperature_c: t / count as f64,
            particles: count,
        })
        .collect()
}

impl ConductivityResult {
    pub fn profile_csv(&self) -> Vec<u8> {
        let header = [
            "bin_from_m",
            "bin_to_m",
            "height_m",
            "temperature_c",
            "particles",
        ];
        let rows = (self.profile.iter())
            .map(|b| (b.from_m, b.to_m, b.height_m, b.temperature_c, b.particles));
        table_with_header(&header, rows)
    }

    /// The profile's points (height in mm, °C).
    fn profile_points(&self) -> Vec<(f64, f64)> {
        self.profile
            .iter()
            .map(|b| (1e3 * b.height_m, b.temperature_c))
            .collect()
    }

    /// The straight line through the two gauges over the specimen's height (mm, °C).
    fn gauge_line(&self) -> Series {
        let [y0, y1] = self.gauge_heights_m;
        let [t0, t1] = self.gauge_temperatures_c;
        let line = |y: f64| (1e3 * y, t0 + self.temperature_gradient_k_per_m * (y - y0));
        Series {
            label: "gauge gradient".into(),
            points: vec![
                line(0.0),
                (1e3 * y0, t0),
                (1e3 * y1, t1),
                line(self.specimen_size_m[1]),
            ],
            color: [150, 150, 150],
        }
    }

    pub fn plot(&self) -> LinePlot {
        LinePlot {
            title: format!(
                "Conductivity {} ({:?}): k_eff {:.4} W/(m K)",
                self.material, self.dimension, self.effective_conductivity_w_per_m_k
            ),
            x_label: "height (mm)".into(),
            y_label: "temperature (°C)".into(),
            series: vec![
                Series {
                    label: "mean per height bin".into(),
                    points: self.profile_points(),
                    color: COLORS[0],
                },
                self.gauge_line(),
            ],
        }
    }

    fn summary_json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("summary serialises")
    }

    /// Writes `summary.json` (with `extra` merged into it), `profile.csv` and `profile.png`
    /// into `out`, each atomically.
    fn write_with(&self, out: &Path, extra: &[(&str, serde_json::Value)]) -> Result<(), AppError> {
        write_profile_and_summary(
            out,
            self.summary_json(),
            extra,
            self.profile_csv(),
            self.plot(),
        )
    }

    pub fn write(&self, out: &Path) -> Result<(), AppError> {
        self.write_with(out, &[])
    }

    /// One line for the terminal.
    pub fn report(&self) -> String {
        format!(
            "k_eff = {:.4} W/(m K) = {:.4} x k x factor (k {} W/(m K), factor {}; whole section: {:.4}); {} particles, heat {:.4e} W in, {:.4e} W out, gauges {:.3} / {:.3} C, {} steps in {:.1} s",
            self.effective_conductivity_w_per_m_k,
            self.ratio_to_particle_conductivity,
            self.solid_conductivity_w_per_m_k,
            self.conductivity_factor,
            self.specimen_conductivity_w_per_m_k,
            self.particles,
            self.heat_flow_in_w,
            self.heat_flow_out_w,
            self.gauge_temperatures_c[0],
            self.gauge_temperatures_c[1],
            self.steps,
            self.wall_seconds
        )
    }
}

/// Writes `summary` (with `extra` merged into it) as `summary.json`, and `profile_csv` and
/// `plot` as `profile.csv` and `profile.png`, into `out`, each atomically.
fn write_profile_and_summary(
    out: &Path,
    mut summary: serde_json::Value,
    extra: &[(&str, serde_json::Value)],
    profile_csv: Vec<u8>,
    plot: LinePlot,
) -> Result<(), AppError> {
    for (key, value) in extra {
        summary[*key] = value.clone();
    }
    let summary = serde_json::to_string_pretty(&summary).expect("summary serialises");
    write_files_into(
        out,
        &[
            ("profile.csv", profile_csv),
            ("profile.png", plot.png()),
            ("summary.json", summary.into_bytes()),
        ],
    )
}

/// The conductivity test on `lab.specimens` packings (seeds s, s + 1, …).
#[derive(Clone, Debug)]
pub struct ConductivitySeries {
    pub material: String,
    pub dimension: Dimension,
    pub seeds: Vec<u64>,
    pub specimens: Vec<ConductivityResult>,
}

/// Runs the test on each of the material's `lab.specimens` packings.
pub fn run_conductivity_series(
    file: &MaterialFile,
    opts: &ConductivityOptions,
    stop: &AtomicBool,
) -> Result<ConductivitySeries, AppError> {
    thermal_of(file)?;
    let specimens = specimen_files(file)?;
    let count = specimens.len();
    let mut series = ConductivitySeries {
        material: file.material.name.clone(),
        dimension: file.material.dimension,
        seeds: Vec::new(),
        specimens: Vec::new(),
    };
    for (k, (seed, specimen)) in specimens.into_iter().enumerate() {
        if opts.progress && count > 1 {
            eprintln!("specimen {} of {count} (seed {seed})", k + 1);
        }
        series
            .specimens
            .push(run_conductivity(&specimen, opts, stop)?);
        series.seeds.push(seed);
    }
    Ok(series)
}

/// The `summary.json` of several specimens: the mean and scatter, and every specimen's own.
#[derive(Serialize)]
struct SeriesSummary<'a> {
    test: &'static str,
    material: &'a str,
    dimension: Dimension,
    specimens: usize,
    seeds: &'a [u64],
    /// Means over the specimens.
    effective_conductivity_w_per_m_k: f64,
    solid_conductivity_w_per_m_k: f64,
    conductivity_factor: f64,
    ratio_to_particle_conductivity: f64,
    specimen_conductivity_w_per_m_k: f64,
    particles: f64,
    heat_flow_w: f64,
    steps: u64,
    wall_seconds: f64,
    scatter: std::collections::BTreeMap<&'static str, Scatter>,
    specimen_folders: Vec<String>,
    specimen_summaries: Vec<serde_json::Value>,
}

impl ConductivitySeries {
    /// The mean k_eff over the specimens (W/(m·K)).
    pub fn effective_conductivity(&self) -> f64 {
        self.mean(|r| r.effective_conductivity_w_per_m_k)
    }

    fn mean(&self, f: impl Fn(&ConductivityResult) -> f64) -> f64 {
        mean(self.specimens.iter().map(f))
    }

    /// The factor the specimens were measured with.
    pub fn factor(&self) -> f64 {
        self.specimens[0].conductivity_factor
    }

    fn scatter(&self, f: fn(&ConductivityResult) -> f64) -> Scatter {
        Scatter::of(self.specimens.iter().map(f).collect()).expect("at least one specimen")
    }

    fn overlay(&self) -> LinePlot {
        let mut series: Vec<Series> = self
            .specimens
            .iter()
            .zip(&self.seeds)
            .enumerate()
            .map(|(k, (r, &seed))| specimen_series(k, seed, r.profile_points()))
            .collect();
        if let [single] = self.specimens.as_slice() {
            series.push(single.gauge_line());
        }
        LinePlot {
            title: format!(
                "Conductivity {} ({:?}): k_eff {:.4} W/(m K), {} specimens",
                self.material,
                self.dimension,
                self.effective_conductivity(),
                self.specimens.len()
            ),
            x_label: "height (mm)".into(),
            y_label: "temperature (°C)".into(),
            series,
        }
    }

    /// The specimens' profiles side by side on their common bins, and their mean.
    fn profile_csv(&self) -> Vec<u8> {
        let mut bins: std::collections::BTreeMap<u64, (f64, f64, Vec<Option<f64>>)> =
            Default::default();
        let n = self.specimens.len();
        for (k, r) in self.specimens.iter().enumerate() {
            for b in &r.profile {
                let entry = bins
                    .entry(b.from_m.to_bits())
                    .or_insert_with(|| (b.from_m, b.to_m, vec![None; n]));
                entry.2[k] = Some(b.temperature_c);
            }
        }
        let seeds: Vec<String> = (self.seeds.iter())
            .map(|seed| format!("temperature_c_seed_{seed}"))
            .collect();
        let mut header = vec!["bin_from_m", "bin_to_m", "mean_temperature_c"];
        header.extend(seeds.iter().map(String::as_str));
        let mut rows: Vec<_> = bins.into_values().collect();
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        let rows = rows.into_iter().map(|(from, to, values)| {
            let m = mean(values.iter().flatten().cloned());
            [vec![Some(from), Some(to), Some(m)], values].concat()
        });
        table_with_header(&header, rows)
    }

    /// Writes the results into `out`: one specimen's as [`ConductivityResult::write`], several
    /// each into `specimen_<seed>/` and the mean, scatter, profiles and an overlay into `out`.
    /// `extra` goes into the top `summary.json`.
    pub fn write(&self, out: &Path, extra: &[(&str, serde_json::Value)]) -> Result<(), AppError> {
        if let [single] = self.specimens.as_slice() {
            return single.write_with(out, extra);
        }
        let mut folders = Vec::new();
        for (r, &seed) in self.specimens.iter().zip(&self.seeds) {
            let folder = specimen_folder(out, seed);
            r.write(&folder)?;
            folders.push(folder.display().to_string());
        }
        let scatter = [
            (
                "effective_conductivity_w_per_m_k",
                self.scatter(|r| r.effective_conductivity_w_per_m_k),
            ),
            (
                "ratio_to_particle_conductivity",
                self.scatter(|r| r.ratio_to_particle_conductivity),
            ),
        ]
        .into_iter()
        .collect();
        let summary = SeriesSummary {
            test: "conductivity",
            material: &self.material,
            dimension: self.dimension,
            specimens: self.specimens.len(),
            seeds: &self.seeds,
            effective_conductivity_w_per_m_k: self.effective_conductivity(),
            solid_conductivity_w_per_m_k: self.specimens[0].solid_conductivity_w_per_m_k,
            conductivity_factor: self.factor(),
            ratio_to_particle_conductivity: self.mean(|r| r.ratio_to_particle_conductivity),
            specimen_conductivity_w_per_m_k: self.mean(|r| r.specimen_conductivity_w_per_m_k),
            particles: self.mean(|r| r.particles as f64),
            heat_flow_w: self.mean(|r| r.heat_flow_w),
            steps: self.specimens.iter().map(|r| r.steps).sum(),
            wall_seconds: self.specimens.iter().map(|r| r.wall_seconds).sum(),
            scatter,
            specimen_folders: folders,
            specimen_summaries: self.specimens.iter().map(|r| r.summary_json()).collect(),
        };
        write_profile_and_summary(
            out,
            serde_json::to_value(&summary).expect("summary serialises"),
            extra,
            self.profile_csv(),
            self.overlay(),
        )
    }

    /// A few lines for the terminal.
    pub fn report(&self) -> String {
        if let [single] = self.specimens.as_slice() {
            return format!(
                "conductivity test of {} ({:?}): {}",
                self.material,
                self.dimension,
                single.report()
            );
        }
        let mut s = format!(
            "conductivity test of {} ({:?}), {} specimens:\n",
            self.material,
            self.dimension,
            self.specimens.len()
        );
        for (r, seed) in self.specimens.iter().zip(&self.seeds) {
            s.push_str(&format!("  seed {seed}: {}\n", r.report()));
        }
        let k = self.scatter(|r| r.effective_conductivity_w_per_m_k);
        s.push_str(&format!(
            "  mean k_eff = {:.4} ± {:.4} W/(m K) ({:.2} %), {:.4} x k x factor",
            k.mean,
            k.std,
            100.0 * k.variation(),
            self.mean(|r| r.ratio_to_particle_conductivity)
        ));
        s
    }
}

/// Parses `--target k=VALUE` (W/(m·K)).
pub fn parse_target(text: &str) -> Result<f64, AppError> {
    let bad = |why: &str| {
        AppError(format!(
            "--target {text}: {why}; give the rock's conductivity in W/(m·K) as --target k=2.5"
        ))
    };
    let (key, value) = text
        .split_once('=')
        .ok_or_else(|| bad("expected k=VALUE"))?;
    if key.trim() != "k" {
        return Err(bad(&format!(
            "unknown property \"{}\" (the conductivity test measures k)",
            key.trim()
        )));
    }
    let value: f64 = value
        .trim()
        .parse()
        .map_err(|_| bad(&format!("\"{}\" is not a number", value.trim())))?;
    if !(value.is_finite() && value > 0.0) {
        return Err(bad("the conductivity must be positive"));
    }
    Ok(value)
}

/// `x` rounded to `digits` significant digits.
fn round_significant(x: f64, digits: i32) -> f64 {
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}

/// A `--target` calibration of the conductivity factor.
#[derive(Clone, Debug, Serialize)]
pub struct TargetCalibration {
    pub target_w_per_m_k: f64,
    /// The factor of the first run and its k_eff (mean over the specimens).
    pub measured_factor: f64,
    pub measured_w_per_m_k: f64,
    /// k_eff at factor 1 (k_eff is proportional to the factor).
    pub at_unit_factor_w_per_m_k: f64,
    /// target / k_eff(factor 1), rounded to four significant digits.
    pub factor_found: f64,
    /// k_eff of the verification run with the factor found, and its error against the target.
    pub verification_w_per_m_k: f64,
    pub verification_error: f64,
    pub verified: bool,
    pub tolerance: f64,
    /// The material file written with the factor found.
    pub written_to: Option<String>,
}

impl TargetCalibration {
    pub fn report(&self) -> String {
        format!(
            "target k = {} W/(m K): k_eff = {:.4} at factor 1, factor {} gives {:.4} W/(m K) ({:+.2} %, {})",
            self.target_w_per_m_k,
            self.at_unit_factor_w_per_m_k,
            self.factor_found,
            self.verification_w_per_m_k,
            100.0 * self.verification_error,
            if self.verified {
                "verified"
            } else {
                "NOT within the tolerance"
            }
        )
    }
}

/// `file`'s material with conductivity factor `factor`.
fn with_factor(file: &MaterialFile, factor: f64) -> MaterialFile {
    let mut f = file.clone();
    if let Some(t) = f.material.thermal.as_mut() {
        t.conductivity_factor = Positive(factor);
    }
    f
}

/// Measures `file` (overrides applied), derives the factor that gives `target` and verifies it
/// on the same specimens. Returns the measurement, the verification and the calibration.
pub fn calibrate_conductivity(
    file: &MaterialFile,
    target: f64,
    opts: &ConductivityOptions,
    stop: &AtomicBool,
) -> Result<(ConductivitySeries, ConductivitySeries, TargetCalibration), AppError> {
    let measured = run_conductivity_series(file, opts, stop)?;
    let k = measured.effective_conductivity();
    let f0 = measured.factor();
    let unit = k / f0;
    let factor = round_significant(target / unit, FACTOR_DIGITS);
    if opts.progress {
        eprintln!("k_eff {k:.5} W/(m K) at factor {f0}: verifying factor {factor}");
    }
    let verification = run_conductivity_series(&with_factor(file, factor), opts, stop)?;
    let v = verification.effective_conductivity();
    let error = v / target - 1.0;
    let calibration = TargetCalibration {
        target_w_per_m_k: target,
        measured_factor: f0,
        measured_w_per_m_k: k,
        at_unit_factor_w_per_m_k: unit,
        factor_found: factor,
        verification_w_per_m_k: v,
        verification_error: error,
        verified: error.abs() <= VERIFY_TOLERANCE,
        tolerance: VERIFY_TOLERANCE,
        written_to: None,
    };
    Ok((measured, verification, calibration))
}

/// The code of a RON line, without its `//` comment.
fn code_part(line: &str) -> &str {
    line.split("//").next().unwrap_or("")
}

/// The start of the comment line this command leaves above the factor.
const NOTE_MARK: &str = "// rockcut lab conductivity";

/// `text` with its one `conductivity_factor` value replaced by `factor` and `note` as a comment
/// line above it (in place of an earlier note of this command), everything else as it was;
/// `None` if the text has no single `conductivity_factor: number` on a line.
fn edit_factor(text: &str, factor: f64, note: &str) -> Option<String> {
    const KEY: &str = "conductivity_factor";
    let lines: Vec<&str> = text.split_inclusive('\n').collect();
    let hits: Vec<usize> = (0..lines.len())
        .filter(|&k| code_part(lines[k]).contains(KEY))
        .collect();
    let &[k] = hits.as_slice() else {
        return None;
    };
    let line = lines[k];
    let key_at = code_part(line).find(KEY)? + KEY.len();
    let after_key = &line[key_at..];
    let colon = after_key.find(':')?;
    if !after_key[..colon].trim().is_empty() {
        return None;
    }
    let value_from = key_at + colon + 1;
    let value_from =
        value_from + (line[value_from..].len() - line[value_from..].trim_start().len());
    let value_len = line[value_from..]
        .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | 'e' | 'E' | '+' | '-')))
        .unwrap_or(line.len() - value_from);
    if value_len == 0 {
        return None;
    }
    let indent = &line[..line.len() - line.trim_start().len()];
    let mut out = String::with_capacity(text.len() + note.len() + 8);
    let replaces_note = k > 0 && lines[k - 1].trim_start().starts_with(NOTE_MARK);
    for (i, l) in lines.iter().enumerate() {
        if i == k - usize::from(replaces_note) {
            out.push_str(&format!("{indent}{note}\n"));
            if replaces_note {
                continue;
            }
        }
        if i == k {
            out.push_str(&line[..value_from]);
            out.push_str(&format!("{factor:?}"));
            out.push_str(&line[value_from + value_len..]);
        } else {
            out.push_str(l);
        }
    }
    Some(out)
}

/// The text of `file`'s material file with conductivity factor `factor`: the file as it is with
/// only the factor's line changed and `note` above it, or, where the file does not write the
/// factor, the material rewritten by [`to_ron`] under the file's header comment and `note`.
/// The text is checked to read back as the file's material with the new factor.
pub fn material_text_with_factor(
    file: &MaterialFile,
    factor: f64,
    note: &str,
) -> Result<String, AppError> {
    let note = format!("{NOTE_MARK}{}", note.trim_start_matches(NOTE_MARK));
    // The file's own material, not the one the command line's overrides changed.
    let original = MaterialFile::parse(&file.path, file.text.clone())?;
    let expected = format!("{:?}", with_factor(&original, factor).material);
    let reads_back = |text: &str| {
        MaterialFile::parse(&file.path, text.to_owned())
            .is_ok_and(|f| format!("{:?}", f.material) == expected)
    };
    if let Some(text) = edit_factor(&file.text, factor, &note) {
        if reads_back(&text) {
            return Ok(text);
        }
    }
    let header: String = file
        .text
        .lines()
        .take_while(|l| l.trim_start().starts_with("//"))
        .map(|l| {
            let c = l.trim_start().trim_start_matches("//");
            format!("{}\n", c.strip_prefix(' ').unwrap_or(c))
        })
        .collect();
    let header = format!("{header}{}", note.trim_start_matches("// "));
    let text = to_ron(&with_factor(&original, factor).material, &header);
    if reads_back(&text) {
        Ok(text)
    } else {
        Err(AppError(format!(
            "{}: the material with conductivity factor {factor} does not read back; nothing written",
            file.path.display()
        )))
    }
}

/// What `rockcut lab conductivity` was asked to do.
#[derive(Clone, Debug, Default)]
pub struct ConductivityCommand {
    pub material: PathBuf,
    /// Output folder [default: runs/<material>_conductivity].
    pub out: Option<PathBuf>,
    /// `k=VALUE`.
    pub target: Option<String>,
    /// Material file to write with the factor found (needs a target).
    pub write: Option<PathBuf>,
    pub overrides: LabOverrides,
    pub progress: bool,
    /// The command line, for the note written beside the factor.
    pub command_line: String,
}

/// What a `rockcut lab conductivity` command did.
pub struct ConductivityOutcome {
    pub out: PathBuf,
    pub measured: ConductivitySeries,
    pub calibration: Option<TargetCalibration>,
    /// Lines for the terminal.
    pub report: String,
}

/// The error of a request the command cannot carry out.
fn check_command(cmd: &ConductivityCommand, target: Option<f64>) -> Result<(), AppError> {
    if cmd.write.is_some() && target.is_none() {
        return Err(AppError(
            "--write needs a target to find the factor for: add --target k=VALUE (W/(m·K)), e.g. --target k=2.5".into(),
        ));
    }
    if cmd.write.is_some() && cmd.overrides.radii.is_some() {
        return Err(AppError(
            "--write keeps the file's packing, but --radii measures another one: drop --radii, or recalibrate the micro parameters for those radii first (rockcut calibrate --radii) and measure that file".into(),
        ));
    }
    if cmd.overrides.strain_rate.is_some() {
        return Err(AppError(
            "--strain-rate: the conductivity test loads nothing; leave it out".into(),
        ));
    }
    Ok(())
}

/// Runs `rockcut lab conductivity`: checks the request, measures (and with a target calibrates
/// and verifies), writes the outputs and, with `--write`, the material file.
pub fn run_command(
    cmd: &ConductivityCommand,
    opts: &ConductivityOptions,
    stop: &AtomicBool,
) -> Result<ConductivityOutcome, AppError> {
    let mut file = MaterialFile::load(&cmd.material)?;
    thermal_of(&file)?;
    let target = cmd.target.as_deref().map(parse_target).transpose()?;
    check_command(cmd, target)?;
    cmd.overrides.apply(&mut file.material, LabTest::Ucs)?;
    let out = cmd.out.clone().unwrap_or_else(|| {
        PathBuf::from("runs").join(format!("{}_conductivity", file.material.name))
    });
    let opts = ConductivityOptions {
        progress: cmd.progress,
        ..opts.clone()
    };
    let Some(target) = target else {
        let measured = run_conductivity_series(&file, &opts, stop)?;
        measured.write(&out, &[])?;
        let report = measured.report();
        return Ok(ConductivityOutcome {
            out,
            measured,
            calibration: None,
            report,
        });
    };
    calibrate_command(cmd, &file, target, &opts, stop, out)
}

/// `rockcut lab conductivity --target`: calibrates and verifies the factor, writes the
/// outputs (the verification's into `verification/`) and, with `--write`, the material file
/// if the verification came within the tolerance, else the error that says so.
fn calibrate_command(
    cmd: &ConductivityCommand,
    file: &MaterialFile,
    target: f64,
    opts: &ConductivityOptions,
    stop: &AtomicBool,
    out: PathBuf,
) -> Result<ConductivityOutcome, AppError> {
    let (measured, verification, mut calibration) =
        calibrate_conductivity(file, target, opts, stop)?;
    let mut report = format!(
        "{}\nverification: {}\n{}",
        measured.report(),
        verification.report(),
        calibration.report()
    );
    let mut write_error = None;
    if let Some(path) = &cmd.write {
        if calibration.verified {
            let specimens = measured.specimens.len();
            let line = write_factor(cmd, file, path, specimens, &mut calibration)?;
            report.push_str(&line);
        } else {
            write_error = Some(AppError(format!(
                "the verification run gave {:.4} W/(m·K), {:+.2} % from the target {target} (tolerance {:.0} %); {} not written",
                calibration.verification_w_per_m_k,
                100.0 * calibration.verification_error,
                100.0 * VERIFY_TOLERANCE,
                path.display()
            )));
        }
    }
    let extra = [(
        "target",
        serde_json::to_value(&calibration).expect("serialises"),
    )];
    measured.write(&out, &extra)?;
    verification.write(&out.join("verification"), &[])?;
    if let Some(e) = write_error {
        return Err(e);
    }
    Ok(ConductivityOutcome {
        out,
        measured,
        calibration: Some(calibration),
        report,
    })
}

/// Writes `file`'s material with the verified factor found to `path` (the file itself or
/// another), with a note of the command and the calibration above the factor, and records it
/// in `calibration`; returns the report's line about it.
fn write_factor(
    cmd: &ConductivityCommand,
    file: &MaterialFile,
    path: &Path,
    specimens: usize,
    calibration: &mut TargetCalibration,
) -> Result<String, AppError> {
    let note = format!(
        "{}: k_eff = {:.4} W/(m·K) at factor 1 ({} specimens), factor {} gives {:.4} ({:+.2} %)",
        cmd.command_line
            .trim_start_matches("rockcut lab conductivity"),
        calibration.at_unit_factor_w_per_m_k,
        specimens,
        calibration.factor_found,
        calibration.verification_w_per_m_k,
        100.0 * calibration.verification_error
    );
    let text = material_text_with_factor(file, calibration.factor_found, &note)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .map_err(|e| AppError(format!("{}: cannot create: {e}", dir.display())))?;
    }
    let same = |a: &Path, b: &Path| matches!((a.canonicalize(), b.canonicalize()), (Ok(a), Ok(b)) if a == b);
    let in_place = same(path, &cmd.material);
    write_atomic(path, text.as_bytes())
        .map_err(|e| AppError(format!("{}: cannot write: {e}", path.display())))?;
    calibration.written_to = Some(path.display().to_string());
    Ok(format!(
        "\n{} {} with conductivity_factor {}",
        if in_place { "updated" } else { "wrote" },
        path.display(),
        calibration.factor_found
    ))
}
