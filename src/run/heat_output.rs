//! Outputs of the thermal model: each tool's temperature history (CSV and PNG), the rock's,
//! and the `heat` part of the run summary with its energy balance.

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use rockcut_systems::heat::{
    balance_error, rock_peak, stored_heat, HeatLedger, Thermal, ToolThermal,
};
use rockcut_systems::params::SimClock;
use rockcut_systems::tools::{Tool, ToolOrder};
use rockcut_systems::Simulation;

use crate::error::AppError;
use crate::run::csv_log::{header, CsvLog, Logs};
use crate::run::horizon_output::{Horizons, ToolHorizonSummary};
use crate::run::output::{ForceHistory, ToolForceSummary};
use crate::run::steady_cut::SteadyRule;
use crate::run::summary_figures::present;
use crate::view::plot::{LinePlot, Series};
use crate::view::report_kit::{
    figure, level, num, or_nan, series, table, time_span, Columns, ReportRun, BLUE, GREY, ORANGE,
    RED,
};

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

/// The rate at which each tool's contacts heated it over its steady cut (W; 2D W per m),
/// where it has one and a thermal body.
pub fn steady_heating_rates(sim: &Simulation) -> Vec<Option<f64>> {
    let forces = sim.world.resource::<ForceHistory>();
    let temperatures = sim.world.get_resource::<TemperatureHistory>();
    let rule = sim.world.resource::<SteadyRule>();
    forces
        .tools
        .iter()
        .zip(sim.tools())
        .enumerate()
        .map(|(k, (t, (_, _, load)))| {
            let e = ToolForceSummary::of(t, &load, rule).engagement?;
            let series = temperatures?.tools.get(k)?;
            series.received_rate(e.steady_from_s?, e.steady_to_s?)
        })
        .collect()
}

/// The report's temperatures: the tools' and the rock's, the heat balance, the histories and
/// each tool's thermal horizon.
impl ReportRun {
    pub(crate) fn temperatures(&self) -> Result<String, AppError> {
        let Some(heat) = self.figures.entry::<HeatFigures>("heat")? else {
            return Ok(String::new());
        };
        let mut html = String::from("<h2>Temperatures</h2>\n");
        let band = self.figures.reference.as_ref().and_then(|r| r.tool_peak_c);
        let mut rows = vec![
            (
                "peak tool temperature".into(),
                num(or_nan(heat.tool_peak_c), "°C"),
            ),
            (
                "peak rock temperature".into(),
                num(or_nan(heat.rock_peak_c), "°C"),
            ),
            (
                "friction heat generated".into(),
                num(or_nan(heat.generated_j), "J"),
            ),
            (
                "of it into the tools".into(),
                num(or_nan(heat.tool_contacts_j), "J"),
            ),
            (
                "energy balance error".into(),
                num(or_nan(heat.balance_error), ""),
            ),
        ];
        if let Some((lo, hi)) = band {
            rows.push((
                "reference peak tool temperature".into(),
                format!("{lo}–{hi} °C"),
            ));
        }
        for t in &heat.tools {
            let at = t.hottest_node_m.map_or(String::new(), |p| {
                let mm = p.map(|v| format!("{:.1}", or_nan(v) * 1e3));
                format!(" at ({}) mm, body frame", mm.join(", "))
            });
            rows.push((
                format!("tool {} hottest node", t.name),
                format!("{}{at}", num(or_nan(t.peak_c), "°C")),
            ));
        }
        html.push_str(&table(&rows));
        html.push_str(&self.temperature_plots(band));
        html.push_str(&self.horizons(&heat.horizon, band));
        Ok(html)
    }

    /// Each tool's thermal horizon (`heat.horizon`): its operating temperature after minutes of
    /// cutting beside the reference band, and the wear rate at it.
    fn horizons(&self, horizons: &[HorizonFigures], band: Option<(f64, f64)>) -> String {
        let mut html = String::new();
        for h in horizons {
            let name = h.name.as_str();
            let duty = h.duty_s.map_or("always engaged".into(), |(on, off)| {
                format!("{:.3} s engaged, {:.3} s free", or_nan(on), or_nan(off))
            });
            let steady = match h.steady_at_s {
                Some(t) => format!(
                    "steady after {t:.0} s (90 % after {:.0} s)",
                    or_nan(h.time_to_90_s)
                ),
                None => "not steady at the end".into(),
            };
            let mut rows = vec![
                ("duration of cutting".into(), num(or_nan(h.duration_s), "s")),
                ("duty".into(), duty),
                (
                    "heat input while engaged".into(),
                    format!(
                        "{} (the mean over the {})",
                        num(
                            or_nan(h.engaged_power_w),
                            if self.per_metre() { "W/m" } else { "W" }
                        ),
                        h.input_averaged_over
                    ),
                ),
                (
                    "peak after 60 s".into(),
                    num(or_nan(h.peak_at_60_s_c), "°C"),
                ),
                (
                    "peak after 300 s".into(),
                    num(or_nan(h.peak_at_300_s_c), "°C"),
                ),
                ("peak of the last cycle".into(), num(or_nan(h.peak_c), "°C")),
                ("state".into(), steady),
            ];
            if let Some((lo, hi)) = band {
                rows.push(("reference".into(), format!("{lo}–{hi} °C")));
            }
            if let Some(w) = &h.wear {
                rows.push((
                    "wear at the operating temperature".into(),
                    format!(
                        "×{:.3} of the cut's rate ({:.0} °C against {:.0} °C at the worn surface)",
                        or_nan(w.softening_factor),
                        or_nan(w.operating_temperature_c),
                        or_nan(w.cut_temperature_c)
                    ),
                ));
            }
            html.push_str(&format!("<h3>Tool {name}: thermal horizon</h3>\n"));
            html.push_str(&table(&rows));
            if let Some(plot) = self.horizon_plot(name, band) {
                html.push_str(&figure(
                    plot.svg(),
                    "The tool's thermal body continued alone under the cut's mean heat input in its duty cycle.",
                ));
            }
        }
        html
    }

    fn horizon_plot(&self, name: &str, band: Option<(f64, f64)>) -> Option<LinePlot> {
        let c = Columns::read(&self.dir.join(format!("temperature_{name}_horizon.csv")))?;
        let mut lines = vec![
            series("peak", c.points("t", "peak_c", (1.0, 1.0)), RED),
            series("mean", c.points("t", "mean_c", (1.0, 1.0)), BLUE),
        ];
        let span = time_span(&lines[0].points);
        if let Some((lo, hi)) = band {
            lines.push(level("reference range", lo, span, GREY));
            lines.push(level("", hi, span, GREY));
        }
        Some(LinePlot {
            title: format!("tool {name}: thermal horizon"),
            x_label: "time of cutting (s)".into(),
            y_label: "temperature (°C)".into(),
            series: lines,
        })
    }

    /// Each tool's temperature history, beside the reference band `band` (°C) where there is one.
    fn temperature_plots(&self, band: Option<(f64, f64)>) -> String {
        let mut html = String::new();
        for tool in &self.figures.tools {
            let name = tool.name.as_str();
            let Some(c) = Columns::read(&self.dir.join(format!("temperature_{name}.csv"))) else {
                continue;
            };
            let mut lines = vec![
                series("peak", c.points("t", "peak_c", (1e3, 1.0)), RED),
                series(
                    "contact surface peak",
                    c.points("t", "contact_peak_c", (1e3, 1.0)),
                    ORANGE,
                ),
                series("mean", c.points("t", "mean_c", (1e3, 1.0)), BLUE),
            ];
            let span = time_span(&lines[0].points);
            if let Some((lo, hi)) = band {
                lines.push(level("reference range", lo, span, GREY));
                lines.push(level("", hi, span, GREY));
            }
            let plot = LinePlot {
                title: format!("tool {name}: temperature"),
                x_label: "time (ms)".into(),
                y_label: "temperature (°C)".into(),
                series: lines,
            };
            html.push_str(&figure(
                plot.svg(),
                "Hottest tool node, hottest node touching the rock, and mean.",
            ));
        }
        html
    }
}

/// The thermal model's balance and temperatures ([`crate::run::heat_output::HeatSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct HeatFigures {
    #[serde(deserialize_with = "present")]
    pub tool_peak_c: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub rock_peak_c: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub generated_j: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub tool_contacts_j: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub balance_error: Option<f64>,
    pub tools: Vec<ToolHeatFigures>,
    /// Left out of the file without `heat.horizon`.
    #[serde(default)]
    pub horizon: Vec<HorizonFigures>,
}

/// One tool's thermal body ([`crate::run::heat_output::ToolHeatSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct ToolHeatFigures {
    pub name: String,
    #[serde(deserialize_with = "present")]
    pub peak_c: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub hottest_node_m: Option<[Option<f64>; 3]>,
}

/// One tool's thermal horizon ([`crate::run::horizon_output::ToolHorizonSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct HorizonFigures {
    pub name: String,
    #[serde(deserialize_with = "present")]
    pub duration_s: Option<f64>,
    /// Engaged and free seconds of the duty cycle; null when always engaged.
    #[serde(deserialize_with = "present")]
    pub duty_s: Option<(Option<f64>, Option<f64>)>,
    #[serde(deserialize_with = "present")]
    pub engaged_power_w: Option<f64>,
    pub input_averaged_over: String,
    #[serde(deserialize_with = "present")]
    pub peak_c: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub peak_at_60_s_c: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub peak_at_300_s_c: Option<f64>,
    /// Null when not steady at the end.
    #[serde(deserialize_with = "present")]
    pub steady_at_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub time_to_90_s: Option<f64>,
    /// Null without a `wear` section.
    #[serde(deserialize_with = "present")]
    pub wear: Option<HotWearFigures>,
}

/// Wear at the horizon's temperature ([`crate::run::horizon_output::HotWear`]).
#[derive(Clone, Debug, Deserialize)]
pub struct HotWearFigures {
    #[serde(deserialize_with = "present")]
    pub softening_factor: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub operating_temperature_c: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub cut_temperature_c: Option<f64>,
}
