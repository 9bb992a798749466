//! The thermal horizon: a tool's thermal body continued alone for the seconds to minutes of
//! cutting that set its operating temperature, which a DEM cut of milliseconds cannot reach.
//!
//! As metal-cutting FEM does it, the cut's heat input is averaged in time and applied to a
//! thermal-only model of the tool run to a periodic steady state. While the tool is engaged
//! (the on part of a [`Duty`] cycle) each node takes the mean heat the cut's contacts gave it
//! and conducts to the rock through their mean conductance; always it conducts inside (the
//! body's links), convects to the air from its surface and conducts to its holder. Backward
//! Euler, C(Tⁿ⁺¹ − Tⁿ)/Δt = −K·Tⁿ⁺¹ + b, is unconditionally stable and L-stable, so a step
//! can be a good part of a second: the two matrices (engaged and free) are factored once by
//! faer's sparse Cholesky and each step is two triangular solves.

use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use faer::{MatMut, Side};
use glam::DVec3;

use super::ToolThermal;

/// When the tool takes heat.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Duty {
    /// Always engaged (a disc cutter, whose ring takes the heat averaged around its rim).
    Continuous,
    /// Engaged for `on_s`, then free for `off_s`, over and over: a pick's pass through the rock
    /// in each revolution of its cutterhead, a rig's cut and return.
    Cycle { on_s: f64, off_s: f64 },
}

impl Duty {
    /// The fraction of the time the tool is engaged.
    pub fn engaged_fraction(&self) -> f64 {
        match *self {
            Duty::Continuous => 1.0,
            Duty::Cycle { on_s, off_s } => on_s / (on_s + off_s),
        }
    }
}

/// The heat a tool takes while engaged, node by node: the cut's mean.
#[derive(Clone, Debug, PartialEq)]
pub struct EngagedLoad {
    /// Mean heat input (W; 2D W per m of thickness).
    pub power_w: Vec<f64>,
    /// Mean conductance to the rock (W/K; 2D per m).
    pub rock_conductance_w_per_k: Vec<f64>,
}

impl EngagedLoad {
    /// What the cut's contacts gave each node of `body`, averaged over `engaged_s` of contact.
    pub fn of(body: &ToolThermal, engaged_s: f64) -> Self {
        let mean = |v: &[f64]| v.iter().map(|x| x / engaged_s).collect();
        Self {
            power_w: mean(&body.received.heat_j),
            rock_conductance_w_per_k: mean(&body.received.conductance_j_per_k),
        }
    }

    /// The total heat input (W).
    pub fn total_power_w(&self) -> f64 {
        self.power_w.iter().sum()
    }

    /// The same load with its total power scaled to `total_w`.
    pub fn scaled_to(&self, total_w: f64) -> Self {
        let f = total_w / self.total_power_w();
        Self {
            power_w: self.power_w.iter().map(|p| p * f).collect(),
            rock_conductance_w_per_k: self.rock_conductance_w_per_k.clone(),
        }
    }

    /// The load of a tool that spins about the axle through `point` along `axis` (body frame):
    /// over many turns every point of a ring at the same radius and axial position takes the
    /// same, so each ring's input (rings one node spacing wide and deep) is shared among its
    /// surface nodes by their surface area.
    pub fn around_axle(&self, body: &ToolThermal, point: DVec3, axis: DVec3) -> Self {
        let axis = axis.normalize();
        let ring_of = |x: DVec3| {
            let along = (x - point).dot(axis);
            let radial = (x - point - along * axis).length();
            (
                (radial / body.spacing).round() as i64,
                (along / body.spacing).round() as i64,
            )
        };
        let mut rings = std::collections::BTreeMap::<(i64, i64), [f64; 3]>::new();
        for (n, &x) in body.nodes.iter().enumerate() {
            let ring = rings.entry(ring_of(x)).or_default();
            ring[0] += self.power_w[n];
            ring[1] += self.rock_conductance_w_per_k[n];
            ring[2] += body.surface_area[n];
        }
        let share = |n: usize, k: usize| {
            let ring = rings[&ring_of(body.nodes[n])];
            if ring[2] > 0.0 {
                ring[k] * body.surface_area[n] / ring[2]
            } else {
                0.0
            }
        };
        let nodes = 0..body.nodes.len();
        Self {
            power_w: nodes.clone().map(|n| share(n, 0)).collect(),
            rock_conductance_w_per_k: nodes.map(|n| share(n, 1)).collect(),
        }
    }
}

/// The part of a tool that sits in its holder (a pick's shank, a disc's hub).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum HolderAt {
    /// The surface nodes at least (1 − fraction) of the farthest node's distance from `point`
    /// (the pick's apex, where the heat enters).
    FarFrom { point: DVec3, fraction: f64 },
    /// The surface nodes within `fraction` of the largest radius of the axle through `point`
    /// along `axis` (a disc's hub).
    Axle {
        point: DVec3,
        axis: DVec3,
        fraction: f64,
    },
}

/// The holder: a contact coefficient over the held surface, to a body at a temperature.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Holder {
    pub at: HolderAt,
    /// W/(m²·K)
    pub coefficient_w_per_m2_k: f64,
    /// °C
    pub temperature_c: f64,
}

impl Holder {
    /// The conductance of each node of `body` to the holder (W/K; 2D per m).
    pub fn conductances(&self, body: &ToolThermal) -> Vec<f64> {
        let (point, axis, fraction) = match self.at {
            HolderAt::FarFrom { point, fraction } => (point, None, fraction),
            HolderAt::Axle {
                point,
                axis,
                fraction,
            } => (point, Some(axis.normalize()), fraction),
        };
        let distance = |x: DVec3| match axis {
            None => x.distance(point),
            Some(a) => (x - point).reject_from_normalized(a).length(),
        };
        let largest = body.nodes.iter().map(|&x| distance(x)).fold(0.0, f64::max);
        body.nodes
            .iter()
            .zip(&body.surface_area)
            .map(|(&x, &area)| {
                let d = distance(x);
                let inside = match axis {
                    None => d >= (1.0 - fraction) * largest,
                    Some(_) => d <= fraction * largest,
                };
                if inside {
                    self.coefficient_w_per_m2_k * area
                } else {
                    0.0
                }
            })
            .collect()
    }
}

/// What a horizon runs: how long, the duty, the surroundings and the step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonSetup {
    pub duration_s: f64,
    pub duty: Duty,
    /// Convection coefficient of the tool's surface (W/(m²·K)) and the air's temperature (°C).
    pub convection_w_per_m2_k: f64,
    pub ambient_c: f64,
    /// The fresh rock's temperature (°C).
    pub rock_c: f64,
    pub holder: Holder,
    /// Backward-Euler steps per engaged and per free part of a cycle (per fiftieth of the
    /// duration when continuous).
    pub steps_per_phase: usize,
    /// The run stops once the rise still to come (extrapolated from the last two cycles) is
    /// below this (K).
    pub tolerance_k: f64,
}

/// The most cycles a horizon runs (a duty cycle far shorter than the duration is refused).
pub const MAX_CYCLES: f64 = 1.0e5;

/// One sample of the horizon: t (s), peak, capacity-weighted mean and the peak of the heated
/// nodes (°C).
pub type HorizonSample = [f64; 4];

/// The horizon's result.
#[derive(Clone, Debug, PartialEq)]
pub struct Horizon {
    /// After every step.
    pub samples: Vec<HorizonSample>,
    /// Every node's temperature at the end (°C).
    pub temperature: Vec<f64>,
    /// Every node's mean temperature over the engaged part of the last cycle (°C): the
    /// temperature the tool wears at.
    pub engaged_temperature: Vec<f64>,
    /// When the periodic steady state was reached (s), if it was.
    pub steady_at_s: Option<f64>,
    /// The hottest temperature of the last cycle (°C).
    pub peak_c: f64,
    /// When the hottest temperature of a cycle first reached 90 % of its rise to `peak_c` (s),
    /// if the steady state was reached.
    pub time_to_90_s: Option<f64>,
    /// The heat that entered while engaged, the heat convected and the heat given to the
    /// holder and to the rock (J; 2D per m).
    pub heat_in_j: f64,
    pub heat_out_j: f64,
}

/// A factored backward-Euler step: (C/Δt + K) Tⁿ⁺¹ = C/Δt·Tⁿ + b.
struct Step {
    dt: f64,
    engaged: bool,
    factor: faer::sparse::linalg::solvers::Llt<usize, f64>,
}

/// Runs the thermal body `body` (from its present temperatures) under `load` while engaged.
pub fn run_horizon(
    body: &ToolThermal,
    load: &EngagedLoad,
    setup: &HorizonSetup,
) -> Result<Horizon, String> {
    let n = body.nodes.len();
    let holder = setup.holder.conductances(body);
    let convection: Vec<f64> = body
        .surface_area
        .iter()
        .map(|a| setup.convection_w_per_m2_k * a)
        .collect();
    let phases = phases(setup)?;
    let steps: Vec<Step> = phases
        .iter()
        .map(|&(length, engaged)| {
            let dt = length / setup.steps_per_phase as f64;
            let diagonal = |k: usize| {
                body.capacity[k] / dt
                    + convection[k]
                    + holder[k]
                    + if engaged {
                        load.rock_conductance_w_per_k[k]
                    } else {
                        0.0
                    }
            };
            factor(body, diagonal).map(|factor| Step {
                dt,
                engaged,
                factor,
            })
        })
        .collect::<Result<_, _>>()?;
    let heated: Vec<usize> = (0..n).filter(|&k| load.power_w[k] > 0.0).collect();
    let mut state = State::new(body, &heated, load.total_power_w());
    let cycle_s: f64 = phases.iter().map(|p| p.0).sum();
    let mut cycle_ends: Vec<(Vec<f64>, f64)> = Vec::new();
    let mut steady_at_s = None;
    while state.t < setup.duration_s * (1.0 - 1e-12) && steady_at_s.is_none() {
        state.engaged_sum = vec![0.0; n];
        state.engaged_time = 0.0;
        let cycle_start = state.samples.len();
        for step in &steps {
            for _ in 0..setup.steps_per_phase {
                state.advance(step, body, load, &convection, &holder, setup);
            }
        }
        state.cycle_peaks.push((
            state.t - cycle_s,
            state.samples[cycle_start..]
                .iter()
                .map(|s| s[1])
                .fold(f64::NEG_INFINITY, f64::max),
        ));
        let mean = state.samples.last().map_or(f64::NAN, |s| s[2]);
        cycle_ends.push((state.temperature.clone(), mean));
        if settled(&cycle_ends, setup.tolerance_k) {
            steady_at_s = Some(state.t);
        }
    }
    Ok(state.finish(steady_at_s))
}

/// The parts of one cycle: (length (s), engaged).
fn phases(setup: &HorizonSetup) -> Result<Vec<(f64, bool)>, String> {
    let phases = match setup.duty {
        Duty::Continuous => vec![(setup.duration_s / 50.0, true)],
        Duty::Cycle { on_s, off_s } => vec![(on_s, true), (off_s, false)],
    };
    let cycle: f64 = phases.iter().map(|p| p.0).sum();
    if !(phases.iter().all(|p| p.0 > 0.0 && p.0.is_finite()) && setup.duration_s > 0.0) {
        return Err(format!(
            "the horizon needs a positive duration and duty; got {} s and {:?}",
            setup.duration_s, setup.duty
        ));
    }
    if setup.duration_s / cycle > MAX_CYCLES || setup.steps_per_phase == 0 {
        return Err(format!(
            "a duty cycle of {cycle:e} s over {} s needs more than {MAX_CYCLES} cycles (or no step): use a longer cycle or a shorter duration",
            setup.duration_s
        ));
    }
    Ok(phases)
}

/// C/Δt + convection + holder (+ rock) on the diagonal, the links' conductances as the graph
/// Laplacian, factored as L·Lᵀ.
fn factor(
    body: &ToolThermal,
    diagonal: impl Fn(usize) -> f64,
) -> Result<faer::sparse::linalg::solvers::Llt<usize, f64>, String> {
    let n = body.nodes.len();
    let mut entries: Vec<Triplet<usize, usize, f64>> =
        (0..n).map(|k| Triplet::new(k, k, diagonal(k))).collect();
    for &(a, b, h) in &body.links {
        let (a, b) = (a as usize, b as usize);
        entries.push(Triplet::new(a, a, h));
        entries.push(Triplet::new(b, b, h));
        entries.push(Triplet::new(a.max(b), a.min(b), -h));
    }
    let matrix = SparseColMat::<usize, f64>::try_new_from_triplets(n, n, &entries)
        .map_err(|e| format!("the horizon's matrix: {e:?}"))?;
    matrix
        .sp_cholesky(Side::Lower)
        .map_err(|e| format!("the horizon's matrix does not factor: {e:?}"))
}

/// Whether the last cycles have settled. Each cycle's change, of every node and of the
/// capacity-weighted mean, is extrapolated as a geometric series from the change before it; the
/// rise still to come must be below `tolerance_k` for both. The mean carries the slowest mode
/// (the whole body filling with heat), which the hottest nodes' fast settling would hide.
fn settled(cycle_ends: &[(Vec<f64>, f64)], tolerance_k: f64) -> bool {
    let k = cycle_ends.len();
    if k < 3 {
        return false;
    }
    let largest_change = |a: &[f64], b: &[f64]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max)
    };
    let to_come = |last: f64, before: f64| {
        let ratio = last / before.max(f64::MIN_POSITIVE);
        if last < 1e-9 * tolerance_k {
            0.0
        } else if ratio < 1.0 {
            last * ratio / (1.0 - ratio)
        } else {
            f64::INFINITY
        }
    };
    let [a, b, c] = [&cycle_ends[k - 3], &cycle_ends[k - 2], &cycle_ends[k - 1]];
    let nodes = to_come(largest_change(&c.0, &b.0), largest_change(&b.0, &a.0));
    let mean = to_come((c.1 - b.1).abs(), (b.1 - a.1).abs());
    nodes.max(mean) < tolerance_k
}

/// The horizon as it runs.
struct State<'a> {
    t: f64,
    temperature: Vec<f64>,
    heated: &'a [usize],
    samples: Vec<HorizonSample>,
    cycle_peaks: Vec<(f64, f64)>,
    engaged_sum: Vec<f64>,
    engaged_time: f64,
    capacity_total: f64,
    capacity: &'a [f64],
    /// The load's total power (W).
    engaged_power_w: f64,
    heat_in_j: f64,
    heat_out_j: f64,
}

impl<'a> State<'a> {
    fn new(body: &'a ToolThermal, heated: &'a [usize], engaged_power_w: f64) -> Self {
        let mut state = Self {
            t: 0.0,
            temperature: body.temperature.clone(),
            heated,
            samples: Vec::new(),
            cycle_peaks: Vec::new(),
            engaged_sum: vec![0.0; body.nodes.len()],
            engaged_time: 0.0,
            capacity_total: body.capacity.iter().sum(),
            capacity: &body.capacity,
            engaged_power_w,
            heat_in_j: 0.0,
            heat_out_j: 0.0,
        };
        state.sample();
        state
    }

    /// One backward-Euler step; the heat in and out is counted at the new temperatures, as
    /// the scheme applies it.
    fn advance(
        &mut self,
        step: &Step,
        body: &ToolThermal,
        load: &EngagedLoad,
        convection: &[f64],
        holder: &[f64],
        setup: &HorizonSetup,
    ) {
        let n = self.temperature.len();
        let mut rhs: Vec<f64> = (0..n)
            .map(|k| {
                let mut b = body.capacity[k] / step.dt * self.temperature[k]
                    + convection[k] * setup.ambient_c
                    + holder[k] * setup.holder.temperature_c;
                if step.engaged {
                    b += load.power_w[k] + load.rock_conductance_w_per_k[k] * setup.rock_c;
                }
                b
            })
            .collect();
        step.factor
            .solve_in_place(MatMut::from_column_major_slice_mut(&mut rhs, n, 1));
        self.temperature = rhs;
        let mut out = 0.0;
        for k in 0..n {
            let t = self.temperature[k];
            out += convection[k] * (t - setup.ambient_c)
                + holder[k] * (t - setup.holder.temperature_c);
            if step.engaged {
                out += load.rock_conductance_w_per_k[k] * (t - setup.rock_c);
            }
        }
        if step.engaged {
            self.heat_in_j += self.engaged_power_w * step.dt;
            for (sum, t) in self.engaged_sum.iter_mut().zip(&self.temperature) {
                *sum += t * step.dt;
            }
            self.engaged_time += step.dt;
        }
        self.heat_out_j += out * step.dt;
        self.t += step.dt;
        self.sample();
    }

    fn sample(&mut self) {
        let peak = self
            .temperature
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        let mean = self
            .temperature
            .iter()
            .zip(self.capacity)
            .map(|(t, c)| t * c)
            .sum::<f64>()
            / self.capacity_total;
        let contact = self
            .heated
            .iter()
            .map(|&k| self.temperature[k])
            .fold(f64::NAN, f64::max);
        self.samples.push([self.t, peak, mean, contact]);
    }

    fn finish(self, steady_at_s: Option<f64>) -> Horizon {
        let peak_c = self.cycle_peaks.last().map_or(f64::NAN, |c| c.1);
        let start = self.samples[0][1];
        let time_to_90_s = steady_at_s.and_then(|_| {
            let target = start + 0.9 * (peak_c - start);
            self.samples.iter().find(|s| s[1] >= target).map(|s| s[0])
        });
        let engaged_temperature = if self.engaged_time > 0.0 {
            self.engaged_sum
                .iter()
                .map(|s| s / self.engaged_time)
                .collect()
        } else {
            self.temperature.clone()
        };
        Horizon {
            samples: self.samples,
            temperature: self.temperature,
            engaged_temperature,
            steady_at_s,
            peak_c,
            time_to_90_s,
            heat_in_j: self.heat_in_j,
            heat_out_j: self.heat_out_j,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::heat::{HeatLedger, HeatParameters, Partition, ThermalInterval, ThermalSolid};
    use crate::tool_geometry::ToolSurface;
    use crate::tools::ToolFacets;

    /// Over a short horizon the implicit steps give what the cut's own explicit conduction
    /// (`ToolThermal::conduct`, 2 % sub-steps) gives with the heat added every 10 µs.
    #[test]
    fn the_implicit_horizon_matches_the_explicit_scheme() {
        let outline = ToolSurface::polyline(vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(0.01, 0.0, 0.0),
            DVec3::new(0.01, 0.01, 0.0),
            DVec3::new(0.0, 0.01, 0.0),
        ])
        .unwrap();
        let steel = ThermalSolid {
            density: 7850.0,
            conductivity: 42.6,
            specific_heat: 473.0,
        };
        let facets = ToolFacets::new(outline, 1e-3);
        let body = ToolThermal::build(&facets, 0.5e-3, steel, None, 20.0).unwrap();
        let n = body.nodes.len();
        let power: Vec<f64> = (0..n)
            .map(|k| if body.nodes[k].y > 0.0095 { 200.0 } else { 0.0 })
            .collect();
        let load = EngagedLoad {
            power_w: power.clone(),
            rock_conductance_w_per_k: vec![0.0; n],
        };
        let (duration, h_air) = (0.5, 1000.0);
        let setup = HorizonSetup {
            duration_s: duration,
            duty: Duty::Continuous,
            convection_w_per_m2_k: h_air,
            ambient_c: 20.0,
            rock_c: 20.0,
            holder: Holder {
                at: HolderAt::FarFrom {
                    point: DVec3::ZERO,
                    fraction: 0.1,
                },
                coefficient_w_per_m2_k: 0.0,
                temperature_c: 20.0,
            },
            steps_per_phase: 400,
            tolerance_k: 0.0,
        };
        let implicit = run_horizon(&body, &load, &setup).unwrap();
        let params = HeatParameters {
            initial_c: 20.0,
            ambient_c: 20.0,
            chi: 1.0,
            partition: Partition::ToolFraction(1.0),
            rock_convection: 0.0,
            tool_convection: h_air,
            interval: ThermalInterval::Every(1),
            substep_fraction: 0.02,
        };
        let mut explicit = body.clone();
        let mut ledger = HeatLedger::default();
        let dt = 1e-5;
        for _ in 0..(duration / dt).round() as usize {
            let heated = explicit.temperature.iter_mut().zip(&explicit.capacity);
            for ((t, c), p) in heated.zip(&power) {
                *t += p * dt / c;
            }
            explicit.conduct(&params, &mut ledger, dt);
        }
        let rise = implicit.temperature.iter().cloned().fold(0.0, f64::max) - 20.0;
        let worst = (0..n)
            .map(|k| (implicit.temperature[k] - explicit.temperature[k]).abs())
            .fold(0.0, f64::max);
        assert!(rise > 5.0, "a rise of {rise} K");
        assert!(worst < 1e-3 * rise, "{worst} K apart of a {rise} K rise");
        assert!((implicit.samples.last().unwrap()[0] - duration).abs() < 1e-9);
    }
}
