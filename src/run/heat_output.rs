//! Outputs of the thermal model: each tool's temperature history (CSV and PNG), the rock's,
//! and the `heat` part of the run summary with its energy balance.

use bevy_ecs::prelude::*;
use serde::Serialize;

use rockcut_systems::heat::{
    balance_error, rock_peak, stored_heat, HeatLedger, Thermal, ToolThermal,
};
use rockcut_systems::params::SimClock;
use rockcut_systems::tools::{Tool, ToolOrder};
use rockcut_systems::Simulation;

use crate::run::csv_log::{header, CsvLog, Logs};
use crate::run::horizon_output::{Horizons, ToolHorizonSummary};
use crate::view::plot::{LinePlot, Series};

/// One tool's temperature history: rows of t (s), peak, capacity-weighted mean and the peak
/// of the nodes its contacts heated in that step (°C; NaN when nothing touched it), and the heat
/// its contacts gave it since the start (J; 2D per m).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ToolTemperatures {
    pub name: String,
    pub rows: CsvLog<5>,
}

/// Temperatures sampled every `interval` steps (Output stage).
#[derive(Resource, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct TemperatureHistory {
    pub interval: u64,
    pub tools: Vec<ToolTemperatures>,
    /// t (s), rock peak and capacity-weighted mean (°C).
    pub rock: CsvLog<3>,
}

impl TemperatureHistory {
    pub fn new(interval: u64) -> Self {
        Self {
            interval,
            tools: Vec::new(),
            rock: CsvLog::default(),
        }
    }

    /// `temperature_<tool>.csv` of every tool and `temperature_rock.csv`.
    pub fn logs(&mut self) -> Logs<'_> {
        let mut out: Logs = Vec::new();
        for t in &mut self.tools {
            let columns = header(&["t", "peak_c", "mean_c", "contact_peak_c", "received_j"]);
            out.push((format!("temperature_{}.csv", t.name), columns, &mut t.rows));
        }
        let columns = header(&["t", "peak_c", "mean_c"]);
        out.push(("temperature_rock.csv".into(), columns, &mut self.rock));
        out
    }

    /// `temperature_<tool>.png` of every tool: (file name, contents).
    pub fn plots(&self) -> Vec<(String, Vec<u8>)> {
        self.tools
            .iter()
            .map(|t| (format!("temperature_{}.png", t.name), self.plot(t).png()))
            .collect()
    }

    fn plot(&self, t: &ToolTemperatures) -> LinePlot {
        let line = |label: &str, col: usize, color: [u8; 3]| Series {
            label: label.into(),
            points: t
                .rows
                .iter()
                .filter(|r| r[col].is_finite())
                .map(|r| (1e3 * r[0], r[col]))
                .collect(),
            color,
        };
        LinePlot {
            title: format!("tool {} temperature", t.name),
            x_label: "time (ms)".into(),
            y_label: "temperature (°C)".into(),
            series: vec![
                line("peak", 1, [214, 39, 40]),
                line("contact surface peak", 3, [255, 127, 14]),
                line("mean", 2, [31, 119, 180]),
                Series {
                    label: "rock peak".into(),
                    points: self.rock.iter().map(|r| (1e3 * r[0], r[1])).collect(),
                    color: [127, 127, 127],
                },
            ],
        }
    }
}

/// Output stage: samples the temperatures.
pub fn record_temperatures(
    clock: Res<SimClock>,
    mut history: ResMut<TemperatureHistory>,
    assembly: Query<&Thermal>,
    order: Res<ToolOrder>,
    tools: Query<(&Tool, &ToolThermal)>,
) {
    if !clock.step.is_multiple_of(history.interval) {
        return;
    }
    for thermal in &assembly {
        let total: f64 = thermal.capacity.iter().sum();
        let mean = thermal
            .temperature
            .iter()
            .zip(&thermal.capacity)
            .map(|(t, c)| t * c)
            .sum::<f64>()
            / total;
        history.rock.push([clock.time, rock_peak(thermal), mean]);
    }
    let bodies: Vec<_> = order.0.iter().filter_map(|&e| tools.get(e).ok()).collect();
    if history.tools.len() != bodies.len() {
        history.tools = bodies
            .iter()
            .map(|(tool, _)| ToolTemperatures {
                name: tool.name.clone(),
                rows: CsvLog::default(),
            })
            .collect();
    }
    for (series, (_, body)) in history.tools.iter_mut().zip(bodies) {
        let (peak, mean) = body.peak_and_mean();
        let contact = body
            .contact_nodes
            .iter()
            .map(|&n| body.temperature[n as usize])
            .fold(f64::NAN, f64::max);
        let received = body.received.heat_j.iter().sum();
        series
            .rows
            .push([clock.time, peak, mean, contact, received]);
    }
}

impl ToolTemperatures {
    /// The mean rate at which the contacts heated the tool between `from` and `to` (s; W, 2D
    /// W per m), from the rows nearest them; `None` when the rows do not span a step of time.
    pub fn received_rate(&self, from: f64, to: f64) -> Option<f64> {
        let at = |t: f64| {
            self.rows
                .iter()
                .min_by(|a, b| (a[0] - t).abs().total_cmp(&(b[0] - t).abs()))
        };
        let (a, b) = (at(from)?, at(to)?);
        (b[0] > a[0]).then(|| (b[4] - a[4]) / (b[0] - a[0]))
    }
}

/// The `heat` part of the run summary (J; 2D per m of thickness; °C).
#[derive(Clone, Debug, Serialize)]
pub struct HeatSummary {
    /// Friction heat generated: χ times the friction work at sliding contacts.
    pub generated_j: f64,
    /// The part of it generated at tool–rock contacts (the rest at rock–rock and wall contacts).
    pub tool_contacts_j: f64,
    /// Heat held by rock and tools above the initial temperature.
    pub stored_j: f64,
    pub convected_j: f64,
    /// |generated − stored − convected| / generated.
    pub balance_error: f64,
    pub tool_peak_c: Option<f64>,
    pub rock_peak_c: f64,
    /// Mechanical steps per thermal step, and the thermal step (s).
    pub thermal_interval_steps: u64,
    pub thermal_dt_s: f64,
    pub thermal_steps: u64,
    pub tools: Vec<ToolHeatSummary>,
    /// Each tool's thermal horizon, when the scene asks for one (`heat.horizon`).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub horizon: Vec<ToolHorizonSummary>,
}

#[derive(Clone, Debug, Serialize)]
pub struct ToolHeatSummary {
    pub name: String,
    pub nodes: usize,
    pub node_spacing_m: f64,
    pub peak_c: f64,
    pub mean_c: f64,
    /// The body-frame position of the hottest node (m).
    pub hottest_node_m: [f64; 3],
}

impl HeatSummary {
    /// The summary of a simulation with the thermal model on, else `None`.
    pub fn of(sim: &Simulation) -> Option<Self> {
        let thermal = sim.world.get::<Thermal>(sim.assembly())?;
        let ledger = *sim.world.resource::<HeatLedger>();
        let tools: Vec<ToolHeatSummary> = sim
            .world
            .resource::<ToolOrder>()
            .0
            .iter()
            .filter_map(|&e| {
                let entity = sim.world.entity(e);
                let (tool, body) = (entity.get::<Tool>()?, entity.get::<ToolThermal>()?);
                let (peak_c, mean_c) = body.peak_and_mean();
                let hottest = (0..body.nodes.len())
                    .max_by(|&a, &b| body.temperature[a].total_cmp(&body.temperature[b]))
                    .expect("a tool body has nodes");
                Some(ToolHeatSummary {
                    name: tool.name.clone(),
                    nodes: body.nodes.len(),
                    node_spacing_m: body.spacing,
                    peak_c,
                    mean_c,
                    hottest_node_m: body.nodes[hottest].to_array(),
                })
            })
            .collect();
        Some(Self {
            generated_j: ledger.generated_j,
            tool_contacts_j: ledger.tool_contacts_j,
            stored_j: stored_heat(sim),
            convected_j: ledger.convected_j,
            balance_error: balance_error(sim),
            tool_peak_c: tools.iter().map(|t| t.peak_c).reduce(f64::max),
            rock_peak_c: rock_peak(thermal),
            thermal_interval_steps: ledger.interval,
            thermal_dt_s: ledger.thermal_dt(&sim.clock()),
            thermal_steps: ledger.thermal_steps,
            tools,
            horizon: sim
                .world
                .get_resource::<Horizons>()
                .map_or(Vec::new(), |h| {
                    h.0.iter().map(|t| t.summary.clone()).collect()
                }),
        })
    }
}
