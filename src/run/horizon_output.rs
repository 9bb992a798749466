//! The thermal horizon's side of a run (`heat.horizon`): after a completed cut, each tool's
//! thermal body is continued alone for `duration_s` of cutting under the cut's mean heat input
//! in its duty cycle (`rockcut_systems::heat::horizon`). Writes
//! `temperature_<tool>_horizon.csv` and `.png`, the end field as `horizon_<tool>.vtu`, and the
//! summary's `heat.horizon`, with the wear rate at the operating temperature. Fields and
//! units: `scenes/README.md`; the model and its checks: docs/heat.md.

use bevy_ecs::prelude::*;
use glam::DVec3;
use serde::{Deserialize, Serialize};

use rockcut_systems::heat::horizon::{
    run_horizon, Duty, EngagedLoad, Holder, HolderAt, Horizon, HorizonSetup, MAX_CYCLES,
};
use rockcut_systems::heat::{HeatParameters, ToolThermal};
use rockcut_systems::params::Dimension;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolOrder};
use rockcut_systems::wear::ToolWear;
use rockcut_systems::Simulation;

use crate::csv_table::table_with_header;
use crate::error::AppError;
use crate::run::vtk_output::point_field_vtu;
use crate::scene::{NonNegative, Positive, Scene, SceneFile, UnitFraction};
use crate::view::plot::{LinePlot, Series};
use crate::view::rerun_log::colormap;

/// The scene's `heat.horizon`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HorizonSpec {
    /// How long the tool cuts (s of real time).
    pub duration_s: Positive,
    #[serde(default)]
    pub duty: DutySpec,
    #[serde(default)]
    pub holder: HolderSpec,
    /// Backward-Euler steps in each engaged and each free part of a cycle.
    #[serde(default = "forty")]
    pub steps_per_phase: Positive,
    /// Stop once the rise still to come is below this (K).
    #[serde(default = "tenth")]
    pub tolerance_k: Positive,
}

fn forty() -> Positive {
    Positive(40.0)
}

fn tenth() -> Positive {
    Positive(0.1)
}

/// When the tool takes heat.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
pub enum DutySpec {
    /// From the motion: a tool turning on a cutterhead is engaged while its farthest point is
    /// inside the rock's box, for that part of each revolution; a rolling disc always, its heat
    /// spread around its rim; a tool moving straight cuts the block's length and returns at the
    /// same speed.
    #[default]
    Auto,
    Continuous,
    Cycle {
        on_s: Positive,
        off_s: Positive,
    },
}

/// The tool's holder: a contact coefficient over the held part of the surface.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HolderSpec {
    /// W/(m²·K); a dry steel press fit is of order 10³ (Incropera, Fundamentals of Heat and
    /// Mass Transfer, Table 3.1: about 400–10⁵ for metal interfaces in vacuum, steel low).
    #[serde(default = "press_fit")]
    pub coefficient_w_per_m2_k: NonNegative,
    /// °C; default the heat section's ambient.
    #[serde(default)]
    pub temperature_c: Option<f64>,
    /// The part held: the farthest fraction of the body from where the heat enters (a pick's
    /// shank), or a disc's innermost fraction of its radius (its hub).
    #[serde(default = "fifth")]
    pub fraction: UnitFraction,
}

fn press_fit() -> NonNegative {
    NonNegative(2000.0)
}

fn fifth() -> UnitFraction {
    UnitFraction(0.2)
}

impl Default for HolderSpec {
    fn default() -> Self {
        Self {
            coefficient_w_per_m2_k: press_fit(),
            temperature_c: None,
            fraction: fifth(),
        }
    }
}

/// What `run` would refuse at the end of the cut, refused before it: a duty cycle so short
/// that the duration holds more than [`MAX_CYCLES`] of them.
pub fn check(spec: &HorizonSpec) -> Result<(), String> {
    if let DutySpec::Cycle { on_s, off_s } = spec.duty {
        let cycles = spec.duration_s.0 / (on_s.0 + off_s.0);
        if cycles > MAX_CYCLES {
            return Err(format!(
                "{} s of a {} s cycle is {cycles:e} cycles, more than {MAX_CYCLES}; give a longer on_s + off_s or a shorter duration_s",
                spec.duration_s.0,
                on_s.0 + off_s.0
            ));
        }
    }
    Ok(())
}

/// One tool's horizon: its samples and its summary.
#[derive(Clone, Debug)]
pub struct ToolHorizon {
    pub summary: ToolHorizonSummary,
    samples: Vec<[f64; 4]>,
    field: (Vec<DVec3>, Vec<f64>),
}

/// The horizons of a run's tools, kept for the summary.
#[derive(Resource, Clone, Debug, Default)]
pub struct Horizons(pub Vec<ToolHorizon>);

/// summary.json's `heat.horizon[]`.
#[derive(Clone, Debug, Serialize)]
pub struct ToolHorizonSummary {
    pub name: String,
    pub duration_s: f64,
    /// The engaged and free parts of a cycle (s); `None` when always engaged.
    pub duty_s: Option<(f64, f64)>,
    pub engaged_fraction: f64,
    /// The cut's mean heat input while engaged (W; 2D W per m of thickness): its total over the
    /// steady cut (the tool's share among its nodes over the whole cut), or from the first
    /// contact to the end when the run has no steady cut.
    pub engaged_power_w: f64,
    /// Which: "steady cut" or "cut from its first contact".
    pub input_averaged_over: String,
    /// The hottest temperature of the last cycle, and the hottest of the heated nodes (°C).
    pub peak_c: f64,
    pub contact_peak_c: f64,
    pub mean_c: f64,
    /// The hottest temperature after 60 s and after 300 s of cutting (°C), when the horizon
    /// reaches them (the periodic state's peak once it has settled).
    pub peak_at_60_s_c: Option<f64>,
    pub peak_at_300_s_c: Option<f64>,
    pub steady: bool,
    pub steady_at_s: Option<f64>,
    pub time_to_90_s: Option<f64>,
    /// What entered and what left (J; 2D per m).
    pub heat_in_j: f64,
    pub heat_out_j: f64,
    pub wear: Option<HotWear>,
    /// The wall-clock time the horizon took (s).
    pub wall_s: f64,
}

/// Archard's wear at the operating temperature against the cut's own.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct HotWear {
    /// The worn-volume-weighted mean of H(T_cut)/H(T_operating) over the worn surface.
    pub softening_factor: f64,
    /// m³ per m of cut (2D m² per m), at the cut's temperatures and at the operating ones.
    pub rate_at_cut_temperature_m3_per_m: Option<f64>,
    pub rate_at_operating_temperature_m3_per_m: Option<f64>,
    /// The worn-volume-weighted mean contact temperature of each (°C).
    pub cut_temperature_c: f64,
    pub operating_temperature_c: f64,
}

/// Runs the horizon `spec` (the scene's `heat.horizon`, where it has one; `None` otherwise) of
/// every tool with a thermal body. `steady_rates` is, for each tool in [`ToolOrder`], the rate at which its contacts
/// heated it over its steady cut (W), where it has one: the heat input's total while engaged.
pub fn run_horizons(
    file: &SceneFile,
    spec: Option<&HorizonSpec>,
    sim: &Simulation,
    steady_rates: &[Option<f64>],
) -> Result<Option<Horizons>, AppError> {
    let Some(spec) = spec else {
        return Ok(None);
    };
    let mut out = Vec::new();
    for (k, &e) in sim.world.resource::<ToolOrder>().0.iter().enumerate() {
        let entity = sim.world.entity(e);
        let (Some(tool), Some(body)) = (entity.get::<Tool>(), entity.get::<ToolThermal>()) else {
            continue;
        };
        let Some(first) = body.received.first_contact_s else {
            continue;
        };
        let engaged_s = sim.clock().time - first;
        let (setup, mut load) = horizon_setup(&file.scene, spec, sim, tool, body, engaged_s);
        // The steady cut's rate sets the total where both it and the whole cut's are positive
        // (the shares among the nodes are the whole cut's).
        let steady_rate = steady_rates
            .get(k)
            .copied()
            .flatten()
            .filter(|&r| r > 0.0 && load.total_power_w() > 0.0);
        let averaged_over = match steady_rate {
            Some(rate) => {
                load = load.scaled_to(rate);
                "steady cut"
            }
            None => "cut from its first contact",
        };
        let started = std::time::Instant::now();
        let horizon = run_horizon(body, &load, &setup)
            .map_err(|e| AppError(format!("tool \"{}\": the thermal horizon: {e}", tool.name)))?;
        let wear = match (entity.get::<ToolWear>(), entity.get::<ToolFacets>()) {
            (Some(w), Some(f)) => hot_wear(sim, tool, (w, &f.surface), body, &horizon),
            _ => None,
        };
        let mut summary = summary_of(tool, &setup, &load, &horizon, wear);
        summary.wall_s = started.elapsed().as_secs_f64();
        summary.input_averaged_over = averaged_over.into();
        out.push(ToolHorizon {
            summary,
            field: (
                body.nodes.iter().map(|&x| tool.to_world(x)).collect(),
                horizon.temperature.clone(),
            ),
            samples: horizon.samples,
        });
    }
    Ok(Some(Horizons(out)))
}

/// What the horizon of `tool` (its thermal body `body`, engaged for `engaged_s` of the cut)
/// runs: its setup from the scene's `spec` and the heat section, and its load while engaged.
fn horizon_setup(
    scene: &Scene,
    spec: &HorizonSpec,
    sim: &Simulation,
    tool: &Tool,
    body: &ToolThermal,
    engaged_s: f64,
) -> (HorizonSetup, EngagedLoad) {
    let params = *sim.world.resource::<HeatParameters>();
    let spins = tool.motion.free_spin_inertia.is_some() || spins_about_origin(tool);
    let mut load = EngagedLoad::of(body, engaged_s);
    let axle = tool.base_rotation.inverse() * tool.motion.axis;
    let fraction = spec.holder.fraction.0;
    let at = if spins {
        load = load.around_axle(body, DVec3::ZERO, axle);
        HolderAt::Axle {
            point: DVec3::ZERO,
            axis: axle,
            fraction,
        }
    } else {
        HolderAt::FarFrom {
            point: heat_centroid(body, &load),
            fraction,
        }
    };
    let setup = HorizonSetup {
        duration_s: spec.duration_s.0,
        duty: duty_of(spec.duty, scene, tool, spins),
        convection_w_per_m2_k: params.tool_convection,
        ambient_c: params.ambient_c,
        rock_c: params.initial_c,
        holder: Holder {
            at,
            coefficient_w_per_m2_k: spec.holder.coefficient_w_per_m2_k.0,
            temperature_c: spec.holder.temperature_c.unwrap_or(params.ambient_c),
        },
        steps_per_phase: spec.steps_per_phase.0.ceil() as usize,
        tolerance_k: spec.tolerance_k.0,
    };
    (setup, load)
}

/// Whether the tool turns about its own origin as it moves (a rolling disc).
fn spins_about_origin(tool: &Tool) -> bool {
    tool.motion.omega != 0.0 && tool.motion.center.distance(tool.origin) < 1e-9
}

/// The duty a tool cuts in (see [`DutySpec::Auto`]).
fn duty_of(spec: DutySpec, scene: &Scene, tool: &Tool, spins: bool) -> Duty {
    match spec {
        DutySpec::Continuous => Duty::Continuous,
        DutySpec::Cycle { on_s, off_s } => Duty::Cycle {
            on_s: on_s.0,
            off_s: off_s.0,
        },
        DutySpec::Auto if spins => Duty::Continuous,
        DutySpec::Auto => {
            let (lo, hi) = rock_box(scene);
            if tool.motion.omega != 0.0 {
                let period = std::f64::consts::TAU / tool.motion.omega.abs();
                let fraction = engaged_fraction_of_turn(tool, scene.dimension, lo, hi);
                Duty::Cycle {
                    on_s: fraction * period,
                    off_s: (1.0 - fraction) * period,
                }
            } else {
                let v = tool.motion.velocity;
                let along = (hi - lo).dot(v.normalize().abs());
                let cut = along / v.length();
                Duty::Cycle {
                    on_s: cut,
                    off_s: cut,
                }
            }
        }
    }
}

/// The box of the rock as the scene lays it out, its specimens' bounds: the rock a cutterhead
/// meets turn after turn (the particles' box at the end would hold the fragments a cut threw).
fn rock_box(scene: &Scene) -> (DVec3, DVec3) {
    scene.specimens.iter().map(|s| s.shape.0.bounds()).fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(lo, hi), (a, b)| (lo.min(a), hi.max(b)),
    )
}

/// The part of a turn about the cutterhead's axis in which the tool's body origin (a pick's
/// apex) lies inside the box [lo, hi], from the pose at the start (sampled at 3 600 angles).
fn engaged_fraction_of_turn(tool: &Tool, dim: Dimension, lo: DVec3, hi: DVec3) -> f64 {
    let (centre, axis, apex) = (
        tool.motion.center,
        tool.motion.axis.normalize(),
        tool.origin,
    );
    let inside = |x: DVec3| (0..dim.spatial_dims()).all(|k| x[k] >= lo[k] && x[k] <= hi[k]);
    let samples = 3600;
    let engaged = (0..samples)
        .filter(|&k| {
            let turn = glam::DQuat::from_axis_angle(
                axis,
                std::f64::consts::TAU * k as f64 / samples as f64,
            );
            inside(centre + turn * (apex - centre))
        })
        .count();
    engaged as f64 / samples as f64
}

/// The power-weighted mean position of the heated nodes (body frame).
fn heat_centroid(body: &ToolThermal, load: &EngagedLoad) -> DVec3 {
    let total = load.total_power_w();
    body.nodes
        .iter()
        .zip(&load.power_w)
        .map(|(&x, &p)| x * p)
        .sum::<DVec3>()
        / total
}

/// Archard's rate at the horizon's engaged temperatures against the cut's (see [`HotWear`]):
/// each vertex's worn volume (its depth times its area) weighs H at the thermal node nearest
/// it, now and in the horizon.
fn hot_wear(
    sim: &Simulation,
    tool: &Tool,
    (wear, surface): (&ToolWear, &ToolSurface),
    body: &ToolThermal,
    horizon: &Horizon,
) -> Option<HotWear> {
    let vertices = &surface.vertices;
    let areas = wear.vertex_areas();
    let (mut weight, mut ratio, mut t_cut, mut t_op) = (0.0, 0.0, 0.0, 0.0);
    for (v, &x) in vertices.iter().enumerate().take(wear.depth.len()) {
        let w = wear.depth[v] * areas[v] + wear.pending[v];
        if w <= 0.0 {
            continue;
        }
        let node = body.nearest_surface_node(x);
        let material = wear.materials.at(x);
        let (cut, operating) = (body.temperature[node], horizon.engaged_temperature[node]);
        weight += w;
        ratio += w * material.hardness.at(cut) / material.hardness.at(operating);
        t_cut += w * cut;
        t_op += w * operating;
    }
    if weight <= 0.0 {
        return None;
    }
    let softening_factor = ratio / weight;
    let (_, rate) = crate::run::wear_summary::per_metre(sim, tool, wear.worn_volume);
    Some(HotWear {
        softening_factor,
        rate_at_cut_temperature_m3_per_m: rate,
        rate_at_operating_temperature_m3_per_m: rate.map(|r| r * softening_factor),
        cut_temperature_c: t_cut / weight,
        operating_temperature_c: t_op / weight,
    })
}

fn summary_of(
    tool: &Tool,
    setup: &HorizonSetup,
    load: &EngagedLoad,
    horizon: &Horizon,
    wear: Option<HotWear>,
) -> ToolHorizonSummary {
    let last = horizon.samples.last().copied().unwrap_or([0.0; 4]);
    let end = last[0];
    // Past a settled horizon's end the tool stays in its periodic state.
    let peak_at = |t: f64| match (t > end, horizon.steady_at_s) {
        (true, Some(_)) => Some(horizon.peak_c),
        (true, None) => None,
        (false, _) => horizon
            .samples
            .iter()
            .filter(|s| s[0] <= t)
            .map(|s| s[1])
            .reduce(f64::max),
    };
    let cycle = match setup.duty {
        Duty::Continuous => None,
        Duty::Cycle { on_s, off_s } => Some((on_s, off_s)),
    };
    ToolHorizonSummary {
        name: tool.name.clone(),
        duration_s: end,
        duty_s: cycle,
        engaged_fraction: setup.duty.engaged_fraction(),
        engaged_power_w: load.total_power_w(),
        peak_c: horizon.peak_c,
        contact_peak_c: horizon
            .samples
            .iter()
            .rev()
            .take_while(|s| s[0] >= end - cycle.map_or(end / 50.0, |c| c.0 + c.1))
            .map(|s| s[3])
            .fold(f64::NAN, f64::max),
        mean_c: last[2],
        peak_at_60_s_c: peak_at(60.0),
        peak_at_300_s_c: peak_at(300.0),
        steady: horizon.steady_at_s.is_some(),
        steady_at_s: horizon.steady_at_s,
        time_to_90_s: horizon.time_to_90_s,
        heat_in_j: horizon.heat_in_j,
        heat_out_j: horizon.heat_out_j,
        wear,
        wall_s: 0.0,
        input_averaged_over: String::new(),
    }
}

impl Horizons {
    /// Every file of the horizons: (file name, contents).
    pub fn files(&self) -> Result<Vec<(String, Vec<u8>)>, AppError> {
        let mut out = Vec::new();
        for h in &self.0 {
            let name = &h.summary.name;
            let header = ["t", "peak_c", "mean_c", "contact_peak_c"];
            let csv = table_with_header(&header, h.samples.iter().map(|s| s.as_slice()));
            out.push((format!("temperature_{name}_horizon.csv"), csv));
            out.push((format!("temperature_{name}_horizon.png"), h.plot().png()));
            let (points, values) = &h.field;
            out.push((
                format!("horizon_{name}.vtu"),
                point_field_vtu(points, "temperature", values.clone())?,
            ));
        }
        Ok(out)
    }
}

/// Logs each tool's thermal horizon at its end to the recording: the thermal nodes as points
/// under `tools/<name>/horizon_temperature`, coloured from the ambient (blue) to the horizon's
/// hottest node (red), and the peak's history as the scalar series
/// `tools/<name>/horizon_peak_c`, on the `horizon_time` timeline.
pub fn log_horizons(rec: &rerun::RecordingStream, horizons: &Horizons, ambient_c: f64) {
    for h in &horizons.0 {
        let (points, temperature) = &h.field;
        let hottest = temperature.iter().cloned().fold(ambient_c, f64::max);
        let path = format!("tools/{}", h.summary.name);
        let mut logged = Ok(());
        for s in &h.samples {
            rec.set_duration_secs("horizon_time", s[0]);
            logged = logged.and(rec.log(
                format!("{path}/horizon_peak_c"),
                &rerun::Scalars::single(s[1]),
            ));
        }
        let colors: Vec<rerun::Color> = temperature
            .iter()
            .map(|&t| colormap((t - ambient_c) / (hottest - ambient_c).max(1e-9)))
            .collect();
        let points = points.iter().map(|x| x.as_vec3().to_array());
        logged = logged.and(rec.log(
            format!("{path}/horizon_temperature"),
            &rerun::Points3D::new(points).with_colors(colors),
        ));
        if let Err(e) = logged {
            eprintln!(
                "warning: the thermal horizon of tool {} was not logged: {e}",
                h.summary.name
            );
        }
    }
}

impl ToolHorizon {
    fn plot(&self) -> LinePlot {
        let line = |label: &str, col: usize, color: [u8; 3]| Series {
            label: label.into(),
            points: self
                .samples
                .iter()
                .filter(|s| s[col].is_finite())
                .map(|s| (s[0], s[col]))
                .collect(),
            color,
        };
        LinePlot {
            title: format!("tool {}: thermal horizon", self.summary.name),
            x_label: "time of cutting (s)".into(),
            y_label: "temperature (°C)".into(),
            series: vec![
                line("peak", 1, [214, 39, 40]),
                line("heated nodes' peak", 3, [255, 127, 14]),
                line("mean", 2, [31, 119, 180]),
            ],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rockcut_systems::params::ContactLaw;
    use rockcut_systems::tools::ToolMotion;

    /// A pick 0.7 m from its head's axis whose circle dips 8 mm into a wide block is engaged for
    /// 2·acos((R − d)/R) of each turn (the roadheader of the paper's section 8: 4.8 %).
    #[test]
    fn a_pick_on_a_cutterhead_is_engaged_for_its_arc_in_the_rock() {
        let (radius, depth) = (0.7, 0.008);
        let centre = DVec3::new(0.0, radius - depth, 0.0);
        let motion = ToolMotion {
            center: centre,
            axis: DVec3::Z,
            omega: 1.6204,
            ..ToolMotion::translation(DVec3::ZERO)
        };
        let law = ContactLaw {
            kn: 1e9,
            kt: 1e9,
            friction: 0.4,
            damping_ratio: 0.0,
        };
        // The apex on its circle, 0.11 m before the lowest point.
        let apex = centre + DVec3::new(-0.11, -(radius * radius - 0.11 * 0.11f64).sqrt(), 0.0);
        let tool = Tool::new("pick", law, motion, apex, glam::DQuat::IDENTITY);
        let (lo, hi) = (DVec3::new(-1.0, -0.5, 0.0), DVec3::new(1.0, 0.0, 0.0));
        let fraction = engaged_fraction_of_turn(&tool, Dimension::D2, lo, hi);
        let exact = 2.0 * ((radius - depth) / radius).acos() / std::f64::consts::TAU;
        assert!(
            (fraction - exact).abs() < 1.0 / 3600.0 + 1e-12,
            "{fraction} against {exact}"
        );
        assert!((exact - 0.0482).abs() < 1e-3);
    }
}
