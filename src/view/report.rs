//! `rockcut report RUN_DIR`: one self-contained HTML file of a run (figures inline as SVG, the
//! rock's picture as an embedded PNG, no network): run facts, tool forces in the global and the
//! tool frame, tool temperatures, wear, fragments, specific energy and a still of the rock at the
//! end, each beside the scene's `reference` values where it gives them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use plotters::prelude::*;

use crate::error::AppError;
use crate::files::write_atomic;
use crate::run::summary_figures::{
    EnergyFigures, EngagementFigures, HorizonFigures, SteadyFigures, SummaryFigures, ToolFigures,
    ToolWearFigures,
};
use crate::scene::Reference;
use crate::view::plot::{png_of, svg_of, LinePlot, Series};

const BLUE: [u8; 3] = [31, 119, 180];
const RED: [u8; 3] = [214, 39, 40];
const GREEN: [u8; 3] = [44, 160, 44];
const ORANGE: [u8; 3] = [255, 127, 14];
const GREY: [u8; 3] = [120, 120, 120];
const PURPLE: [u8; 3] = [148, 103, 189];
const BROWN: [u8; 3] = [140, 86, 75];
/// Points per plotted line at most; longer histories keep each bucket's extremes.
const MAX_POINTS: usize = 3000;

/// Writes the report of the run in `run_dir` to `out` (default `run_dir/report.html`).
pub fn write_report(run_dir: &Path, out: Option<&Path>) -> Result<PathBuf, AppError> {
    let run = Run::open(run_dir)?;
    let html = run.html();
    let path = out.map_or_else(|| run_dir.join("report.html"), Path::to_owned);
    write_atomic(&path, html.as_bytes())
        .map_err(|e| AppError(format!("{}: cannot write the report: {e}", path.display())))?;
    Ok(path)
}

/// A finished (or interrupted) run's folder.
struct Run {
    dir: PathBuf,
    /// Its summary.json.
    figures: SummaryFigures,
}

/// A CSV file's columns by header name.
struct Columns {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Columns {
    fn read(path: &Path) -> Option<Self> {
        let mut reader = csv::Reader::from_path(path).ok()?;
        let header = reader.headers().ok()?.iter().map(str::to_owned).collect();
        let rows = reader
            .records()
            .filter_map(Result::ok)
            .map(|r| r.iter().map(|v| v.parse().unwrap_or(f64::NAN)).collect())
            .collect();
        Some(Self { header, rows })
    }

    fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Column `y` against column `x` scaled, as plot points.
    fn points(&self, x: &str, y: &str, (sx, sy): (f64, f64)) -> Vec<(f64, f64)> {
        match (self.column(x), self.column(y)) {
            (Some(xs), Some(ys)) => {
                let pts: Vec<_> = xs.iter().zip(&ys).map(|(a, b)| (a * sx, b * sy)).collect();
                decimate(&pts, MAX_POINTS)
            }
            _ => Vec::new(),
        }
    }
}

/// At most about `max` points: consecutive buckets each keep their lowest and highest point,
/// so that peaks survive.
fn decimate(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max {
        return points.to_vec();
    }
    let bucket = points.len().div_ceil(max / 2);
    let mut out = Vec::with_capacity(max + 2);
    for chunk in points.chunks(bucket) {
        let lo = chunk
            .iter()
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .expect("non-empty");
        let hi = chunk
            .iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("non-empty");
        if lo.0 <= hi.0 {
            out.extend([*lo, *hi]);
        } else {
            out.extend([*hi, *lo]);
        }
    }
    out
}

fn series(label: &str, points: Vec<(f64, f64)>, color: [u8; 3]) -> Series {
    Series {
        label: label.into(),
        points,
        color,
    }
}

/// A horizontal line at `y` across [x0, x1], e.g. a reference value.
fn level(label: &str, y: f64, (x0, x1): (f64, f64), color: [u8; 3]) -> Series {
    series(label, vec![(x0, y), (x1, y)], color)
}

/// A tool's force components over time as the summary names them (a pick's cutting, normal and
/// side force; a disc's normal, rolling and side force), in kN or kN/m against ms, and the steady
/// means of the first two as level lines over the steady cut.
fn tool_frame_lines(tool: &ToolFigures, c: &Columns) -> Vec<Series> {
    let colors = [BLUE, RED, GREEN];
    let mut lines: Vec<Series> = tool
        .components
        .iter()
        .zip(colors)
        .map(|(component, color)| {
            let name = &component.component;
            series(name, c.points("t", name, (1e3, 1e-3)), color)
        })
        .collect();
    let engagement = tool.engagement.as_ref();
    let window = engagement.and_then(|e| Some((e.steady_from_s?, e.steady_to_s?)));
    if let Some((from, to)) = window {
        for (component, color) in tool.components.iter().zip(colors).take(2) {
            if let Some(mean) = component.steady.as_ref().and_then(|s| s.mean_n) {
                let label = format!("steady mean {}", component.component);
                lines.push(level(&label, mean * 1e-3, (from * 1e3, to * 1e3), color));
            }
        }
    }
    lines
}

fn time_span(points: &[(f64, f64)]) -> (f64, f64) {
    let x1 = points.iter().map(|p| p.0).fold(0.0, f64::max);
    (0.0, x1)
}

/// One place the ledger's input went: its label, its column in energy.csv, its colour and the
/// summary's figure (J).
struct EnergyChannel {
    label: &'static str,
    column: &'static str,
    color: [u8; 3],
    joules: Option<f64>,
}

/// The ledger's channels, the dissipated ones first and the stored change last.
fn energy_channels(e: &EnergyFigures) -> [EnergyChannel; 8] {
    let t = &e.terms;
    let channel = |label, column, color, joules| EnergyChannel {
        label,
        column,
        color,
        joules,
    };
    [
        channel(
            "friction rock–rock",
            "friction_rock_rock",
            BLUE,
            t.friction_rock_rock,
        ),
        channel(
            "friction rock–tool",
            "friction_rock_tool",
            ORANGE,
            t.friction_rock_tool,
        ),
        channel(
            "friction rock–wall",
            "friction_rock_wall",
            GREEN,
            t.friction_rock_wall,
        ),
        channel("dashpots", "dashpots", PURPLE, t.dashpots),
        channel("global damping", "global_damping", RED, t.global_damping),
        channel("broken bonds", "broken_bonds", GREY, t.broken_bonds),
        channel("fracture (softening bonds)", "fracture", BROWN, t.fracture),
        channel(
            "stored (change)",
            "stored_change",
            [0, 0, 0],
            e.stored_change_j,
        ),
    ]
}

/// The input, each channel's share of it and the balance error.
fn energy_table(e: &EnergyFigures, channels: &[EnergyChannel]) -> String {
    let input = or_nan(e.input_j);
    let share = |j: f64| {
        if input > 0.0 {
            format!("{} ({:.1} %)", num(j, "J"), 100.0 * j / input)
        } else {
            num(j, "J")
        }
    };
    let mut rows: Vec<(String, String)> = vec![(
        "input (tools, walls, supports, gravity)".into(),
        num(input, "J"),
    )];
    for c in channels {
        rows.push((c.label.into(), share(or_nan(c.joules))));
    }
    rows.push((
        "balance error".into(),
        format!(
            "{} ({:.2e} of the work)",
            num(or_nan(e.balance_error_j), "J"),
            or_nan(e.balance_error_relative)
        ),
    ));
    table(&rows)
}

/// The channels' histories stacked one on the other, beside the input.
fn energy_plot(c: &Columns, channels: &[EnergyChannel]) -> String {
    let t = c.column("t").unwrap_or_default();
    let mut stack = vec![0.0; t.len()];
    let mut lines = Vec::new();
    for channel in channels {
        let Some(values) = c.column(channel.column) else {
            continue;
        };
        for (s, v) in stack.iter_mut().zip(values) {
            *s += v;
        }
        let points: Vec<(f64, f64)> = t.iter().zip(&stack).map(|(a, b)| (a * 1e3, *b)).collect();
        lines.push(series(
            &format!("+ {}", channel.label),
            decimate(&points, MAX_POINTS),
            channel.color,
        ));
    }
    lines.push(series(
        "input",
        c.points("t", "input", (1e3, 1.0)),
        [0, 0, 0],
    ));
    let plot = LinePlot {
        title: "where the work went".into(),
        x_label: "time (ms)".into(),
        y_label: "energy (J)".into(),
        series: lines,
    };
    figure(plot.svg(), "Each curve adds one channel to those below it; the last stacked curve (stored change) should lie on the input: the gap is the balance error.")
}

/// Where the table's steady cut lies, and how the low-passed peak was filtered.
fn steady_caption(engagement: Option<&EngagementFigures>) -> String {
    let Some(e) = engagement else {
        return "<p>The tool never touched the rock.</p>\n".into();
    };
    let start = format!(
        "first contact at {}; start-up transient over {} of travel",
        num(or_nan(e.first_contact_s) * 1e3, "ms"),
        num(or_nan(e.transient_travel_m) * 1e3, "mm"),
    );
    if e.steady_from_s.is_none() {
        return format!(
            "<p>{start}. <b>No steady cut</b>: the run ends before the tool is fully engaged \
             and settled; run it longer.</p>\n"
        );
    }
    let caption = format!(
        "<p>{start}. Steady cut {}–{} ({} of travel at {}, {} particles touching the tool on \
         average, touching rock in {} % of the samples, longest stretch in air {}); low-passed \
         at {} (speed / {}). Each steady mean is followed by its standard error, the force's \
         correlation over chip cycles allowed for. Rule: docs/validation.md.</p>\n",
        num(or_nan(e.steady_from_s) * 1e3, "ms"),
        num(or_nan(e.steady_to_s) * 1e3, "ms"),
        num(or_nan(e.steady_travel_m) * 1e3, "mm"),
        num(or_nan(e.speed_m_per_s), "m/s"),
        num(or_nan(e.mean_contacts), ""),
        num(or_nan(e.contact_fraction) * 100.0, ""),
        num(or_nan(e.longest_gap_m) * 1e3, "mm"),
        num(or_nan(e.lowpass_cutoff_hz), "Hz"),
        num(or_nan(e.rule.lowpass_wavelength_m) * 1e3, "mm"),
    );
    caption + &intermittency_warning(e)
}

/// A warning where the tool spent most of the steady cut in air: its mean is then that of a few
/// chip events.
fn intermittency_warning(e: &EngagementFigures) -> String {
    let fraction = e.contact_fraction.unwrap_or(1.0);
    let gap = e.longest_gap_m.unwrap_or(0.0);
    let travel = e.steady_travel_m.unwrap_or(f64::INFINITY);
    if fraction >= 0.5 && gap <= 0.25 * travel {
        return String::new();
    }
    format!(
        "<p><b>Intermittent cut</b>: the tool touched rock in {} % of the steady samples and \
         crossed up to {} in air. Its steady means are those of a few chip events; read them \
         with their standard errors, and cut longer or over more packings to narrow them \
         (docs/validation.md).</p>\n",
        num(fraction * 100.0, ""),
        num(gap * 1e3, "mm")
    )
}

/// A figure the run could not give (null in the summary) as NaN, which [`num`] shows as "–".
fn or_nan(figure: Option<f64>) -> f64 {
    figure.unwrap_or(f64::NAN)
}

/// A steady mean with its standard error, when it is known.
fn mean_with_error(mean: f64, error: f64, unit: &str) -> String {
    if error.is_finite() {
        format!("{} ± {}", num(mean, ""), num(error, unit))
    } else {
        num(mean, unit)
    }
}

/// A force's chip cycles over the steady cut and the travel per cycle, e.g. "7 (6.1 mm)".
fn chip_cycles(cycles: f64, steady_travel_m: Option<f64>) -> String {
    match steady_travel_m {
        Some(travel) if cycles >= 1.0 => {
            format!("{cycles:.0} ({})", num(travel / cycles * 1e3, "mm"))
        }
        _ if cycles.is_finite() => format!("{cycles:.0}"),
        _ => "–".into(),
    }
}

fn figure(svg: String, caption: &str) -> String {
    format!("<figure>{svg}<figcaption>{caption}</figcaption></figure>\n")
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A number with four significant digits and its unit.
fn num(v: f64, unit: &str) -> String {
    if !v.is_finite() {
        return "–".into();
    }
    let a = v.abs();
    let s = if a == 0.0 {
        "0".to_owned()
    } else if !(1e-2..1e6).contains(&a) {
        format!("{v:.3e}")
    } else {
        let decimals = (3 - a.log10().floor() as i32).max(0) as usize;
        let s = format!("{v:.decimals$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_owned()
        } else {
            s
        }
    };
    if unit.is_empty() {
        s
    } else {
        format!("{s} {unit}")
    }
}

fn table(rows: &[(String, String)]) -> String {
    let mut html = String::from("<table>\n");
    for (k, v) in rows {
        let _ = writeln!(html, "<tr><th>{}</th><td>{}</td></tr>", escape(k), v);
    }
    html.push_str("</table>\n");
    html
}

impl Run {
    fn open(dir: &Path) -> Result<Self, AppError> {
        let path = dir.join("summary.json");
        let text = std::fs::read_to_string(&path).map_err(|e| {
            AppError(format!(
                "{}: cannot read the run summary ({e}); is {} a folder written by `rockcut run`?",
                path.display(),
                dir.display()
            ))
        })?;
        let figures = serde_json::from_str(&text).map_err(|e: serde_json::Error| {
            let why = match e.classify() {
                serde_json::error::Category::Data => {
                    "; was it written by another version of rockcut? Run it again"
                }
                _ => "",
            };
            AppError(format!("{}: not a run summary: {e}{why}", path.display()))
        })?;
        Ok(Self {
            dir: dir.to_owned(),
            figures,
        })
    }

    /// One of the reference's values, by its field.
    fn reference(&self, value: impl Fn(&Reference) -> Option<f64>) -> Option<f64> {
        self.figures.reference.as_ref().and_then(value)
    }

    fn html(&self) -> String {
        let s = &self.figures;
        let name = &s.scene;
        let mut body = format!("<h1>rockcut run: {}</h1>\n", escape(name));
        if !s.completed {
            body.push_str("<p class=\"warn\">This run was interrupted: the figures cover the steps done.</p>\n");
        }
        if let Some(reference) = &s.reference {
            let note = match &reference.note {
                Some(note) => format!(". {}", escape(note)),
                None => String::new(),
            };
            let _ = writeln!(
                body,
                "<p>Reference values (dashed grey in the plots): {}{note}</p>",
                escape(&reference.source)
            );
        }
        body.push_str(&self.facts());
        body.push_str(&self.forces());
        body.push_str(&self.supports());
        body.push_str(&self.temperatures());
        body.push_str(&self.wear());
        body.push_str(&self.fragments());
        body.push_str(&self.energy());
        body.push_str(&self.still());
        format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
             <title>rockcut report: {}</title>\n<style>{}</style></head>\n<body>\n{body}</body></html>\n",
            escape(name),
            STYLE
        )
    }

    fn facts(&self) -> String {
        let s = &self.figures;
        let count = |n: u64| num(n as f64, "");
        let rows = vec![
            ("scene file".into(), escape(&s.scene_file)),
            ("rockcut version".into(), escape(&s.version)),
            ("dimension".into(), escape(&s.dimension)),
            ("particles".into(), count(s.particles)),
            (
                "bonds (broken of initial)".into(),
                format!("{} of {}", count(s.bonds_broken), count(s.bonds_initial)),
            ),
            ("steps".into(), count(s.steps)),
            ("time step Δt".into(), num(or_nan(s.dt_s), "s")),
            (
                "simulated time".into(),
                num(or_nan(s.simulated_time_s) * 1e3, "ms"),
            ),
            ("wall time".into(), num(or_nan(s.wall_seconds), "s")),
            (
                "particle-steps per second".into(),
                format!(
                    "{} on {} threads",
                    num(or_nan(s.particle_steps_per_s), ""),
                    count(s.threads)
                ),
            ),
            ("cutting work".into(), num(or_nan(s.cutting_work_j), "J")),
            (
                "specific energy (work per detached rock volume)".into(),
                num(or_nan(s.specific_energy_j_per_m3) / 1e6, "MJ/m³"),
            ),
        ];
        format!("<h2>Run</h2>\n{}", table(&rows))
    }

    /// 2D forces are per metre of thickness.
    fn per_metre(&self) -> bool {
        self.figures.dimension == "D2"
    }

    /// A reference force on the scale of the run's forces: N in 3D; in 2D N/m, the force
    /// spread over the reference width (none without one).
    fn on_run_scale(&self, reference_n: f64) -> Option<f64> {
        match (self.per_metre(), self.reference(|r| r.width_m)) {
            (false, _) => Some(reference_n),
            (true, Some(w)) if w > 0.0 => Some(reference_n / w),
            (true, _) => None,
        }
    }

    fn forces(&self) -> String {
        let mut html = String::from("<h2>Tool forces</h2>\n");
        let refs = [
            ("cutting", self.reference(|r| r.cutting_force_n)),
            ("normal", self.reference(|r| r.normal_force_n)),
            ("side", self.reference(|r| r.side_force_n)),
        ];
        let unit = if self.per_metre() { "kN/m" } else { "kN" };
        for tool in &self.figures.tools {
            let name = &tool.name;
            html.push_str(&self.force_table(tool, &refs));
            if let Some(c) = Columns::read(&self.dir.join(format!("forces_{name}_tool_frame.csv")))
            {
                let mut lines = tool_frame_lines(tool, &c);
                let span = lines.first().map_or((0.0, 0.0), |l| time_span(&l.points));
                for (component, value) in refs {
                    if let Some(v) = value.and_then(|v| self.on_run_scale(v)) {
                        lines.push(level(
                            &format!("reference {component}"),
                            v * 1e-3,
                            span,
                            GREY,
                        ));
                    }
                }
                let plot = LinePlot {
                    title: format!("tool {name}: force in the tool frame"),
                    x_label: "time (ms)".into(),
                    y_label: format!("force ({unit})"),
                    series: lines,
                };
                html.push_str(&figure(
                    plot.svg(),
                    "Force of the rock on the tool in the tool's frame, by the components of the table (a pick's cutting force along its motion, normal and side; a disc's normal, rolling and side force); the level lines span the steady cut at the means of the first two; grey: the reference values.",
                ));
            }
            if let Some(c) = Columns::read(&self.dir.join(format!("forces_{name}.csv"))) {
                let mut lines = vec![
                    series("Fx", c.points("t", "fx", (1e3, 1e-3)), BLUE),
                    series("Fy", c.points("t", "fy", (1e3, 1e-3)), RED),
                ];
                if !self.per_metre() {
                    lines.push(series("Fz", c.points("t", "fz", (1e3, 1e-3)), GREEN));
                }
                let plot = LinePlot {
                    title: format!("tool {name}: force in the global frame"),
                    x_label: "time (ms)".into(),
                    y_label: format!("force ({unit})"),
                    series: lines,
                };
                html.push_str(&figure(
                    plot.svg(),
                    "Force of the rock on the tool, global axes.",
                ));
            }
        }
        html
    }

    /// Each support's reaction on the rock over the run; empty without supports.
    fn supports(&self) -> String {
        let list = &self.figures.supports;
        if list.is_empty() {
            return String::new();
        }
        let unit = if self.per_metre() { "kN/m" } else { "kN" };
        let mut html = String::from("<h2>Supports</h2>\n");
        for support in list {
            let name = &support.name;
            html.push_str(&table(&[
                (
                    format!("{name}: held particles"),
                    num(support.particles as f64, ""),
                ),
                (
                    format!("{name}: peak reaction"),
                    num(or_nan(support.peak_force_n) * 1e-3, unit),
                ),
                (
                    format!("{name}: work on the rock"),
                    num(or_nan(support.work_j), "J"),
                ),
            ]));
            let Some(c) = Columns::read(&self.dir.join(format!("forces_{name}.csv"))) else {
                continue;
            };
            let mut lines = vec![
                series("Rx", c.points("t", "fx", (1e3, 1e-3)), BLUE),
                series("Ry", c.points("t", "fy", (1e3, 1e-3)), RED),
            ];
            if !self.per_metre() {
                lines.push(series("Rz", c.points("t", "fz", (1e3, 1e-3)), GREEN));
            }
            let plot = LinePlot {
                title: format!("support {name}: reaction on the rock"),
                x_label: "time (ms)".into(),
                y_label: format!("force ({unit})"),
                series: lines,
            };
            html.push_str(&figure(plot.svg(), "The force the support exerts on the rock to hold its particles on their prescribed path, global axes."));
        }
        html
    }

    fn force_table(&self, tool: &ToolFigures, refs: &[(&str, Option<f64>)]) -> String {
        let unit = if self.per_metre() { "N/m" } else { "N" };
        let width = self.reference(|r| r.width_m).filter(|_| self.per_metre());
        let over_width = width.map_or(String::new(), |w| {
            format!("<th>steady mean × {}</th>", num(w * 1e3, "mm"))
        });
        let mut html = format!(
            "<table><tr><th>tool {}</th><th>steady mean</th><th>std</th><th>95th percentile</th><th>low-passed peak</th><th>chip cycles (length)</th><th>peak of the run</th>{over_width}<th>reference</th></tr>\n",
            escape(&tool.name)
        );
        let steady_travel = tool.engagement.as_ref().and_then(|e| e.steady_travel_m);
        for c in &tool.components {
            let component = c.component.as_str();
            let steady = |value: fn(&SteadyFigures) -> Option<f64>| {
                or_nan(c.steady.as_ref().and_then(value))
            };
            let reference = refs
                .iter()
                .find(|(n, _)| *n == component)
                .and_then(|(_, v)| *v)
                .map_or("–".into(), |v| num(v, "N"));
            let mean = steady(|s| s.mean_n);
            let times_width = width.map_or(String::new(), |w| {
                format!("<td>{}</td>", num(mean * w, "N"))
            });
            let cycles = steady(|s| Some(s.chip_cycles as f64));
            let _ = writeln!(
                html,
                "<tr><th>{component}</th><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td>{times_width}<td>{reference}</td></tr>",
                mean_with_error(mean, steady(|s| s.mean_standard_error_n), unit),
                num(steady(|s| s.std_n), unit),
                num(steady(|s| s.p95_n), unit),
                num(steady(|s| s.lowpass_peak_n), unit),
                chip_cycles(cycles, steady_travel),
                num(or_nan(c.run_peak_n), unit)
            );
        }
        let work_unit = if self.per_metre() { "J/m" } else { "J" };
        let _ = writeln!(
            html,
            "<tr><th>work</th><td colspan=\"8\">{}</td></tr></table>",
            num(or_nan(tool.work_j), work_unit)
        );
        html.push_str(&steady_caption(tool.engagement.as_ref()));
        html
    }

    fn temperatures(&self) -> String {
        let Some(heat) = &self.figures.heat else {
            return String::new();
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
        html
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

    fn wear(&self) -> String {
        let Some(wear) = &self.figures.wear else {
            return String::new();
        };
        let mut html = String::from("<h2>Wear</h2>\n");
        // 2D volumes are per metre of thickness: areas of the section.
        let (scale, worn, unit) = if self.per_metre() {
            (1e6, "worn area of the section", "mm²")
        } else {
            (1e9, "worn volume", "mm³")
        };
        html.push_str(&table(&[
            (
                "wear acceleration".into(),
                num(or_nan(wear.acceleration), "×"),
            ),
            (worn.into(), num(or_nan(wear.worn_volume_m3) * scale, unit)),
            (
                "deepest wear".into(),
                num(or_nan(wear.max_depth_m) * 1e3, "mm"),
            ),
        ]));
        for tool in &self.figures.tools {
            let name = tool.name.as_str();
            if let Some(worn) = wear.tools.iter().find(|t| t.name == name) {
                html.push_str(&self.wear_figures(worn));
            }
            if let Some(c) = Columns::read(&self.dir.join(format!("wear_{name}.csv"))) {
                let plot = LinePlot {
                    title: format!("tool {name}: wear"),
                    x_label: "time (ms)".into(),
                    y_label: format!("{worn} ({unit}), deepest wear (mm)"),
                    series: vec![
                        series(
                            &format!("{worn} ({unit})"),
                            c.points("t", "worn_volume_m3", (1e3, scale)),
                            RED,
                        ),
                        series(
                            "deepest wear (mm)",
                            c.points("t", "max_depth_m", (1e3, 1e3)),
                            PURPLE,
                        ),
                    ],
                };
                html.push_str(&figure(plot.svg(), "Worn volume (Archard, eq. 5, times the acceleration) and the deepest recession of the surface."));
            }
            if let Some(c) = Columns::read(&self.dir.join(format!("wear_depth_{name}.csv"))) {
                html.push_str(&figure(wear_map(name, &c), "Wear map: the vertices of the worn surface around the wear, coloured by how far they have receded (body frame, seen along the axis of least extent)."));
            }
            if let Ok(png) = std::fs::read(self.dir.join(format!("wear_profile_{name}.png"))) {
                html.push_str(&figure(
                    img(&png),
                    "Initial and worn profile through the deepest wear, to scale.",
                ));
            }
        }
        html
    }

    /// One tool's wear per metre of cut, its radial wear and where its wear lies, beside the
    /// reference's figures.
    fn wear_figures(&self, tool: &ToolWearFigures) -> String {
        let name = &tool.name;
        let reference = self.figures.reference.as_ref();
        let mut rows = Vec::new();
        if let Some(l) = tool.cut_length_m {
            rows.push((
                format!("tool {name}: length of cut since the first wear"),
                num(l * 1e3, "mm"),
            ));
        }
        if let Some(rate) = tool.worn_volume_per_m_m3 {
            let unit = if self.per_metre() { "mm²/m" } else { "mm³/m" };
            let mut value = num(rate * 1e9, unit);
            if let Some((lo, hi)) = reference.and_then(|r| r.worn_volume_per_m_m3) {
                let _ = write!(
                    value,
                    " (reference {}–{})",
                    num(lo * 1e9, ""),
                    num(hi * 1e9, unit)
                );
            }
            rows.push((
                format!("tool {name}: worn per metre of cut, real time"),
                value,
            ));
        }
        if let Some(r) = tool.radial_wear_m {
            rows.push((
                format!("tool {name}: radial wear (accelerated)"),
                num(r * 1e3, "mm"),
            ));
        }
        let pattern = tool.pattern.as_ref();
        if let Some((area, p)) = pattern.and_then(|p| Some((p.worn_area_m2?, p))) {
            let visible = or_nan(p.visible_depth_m) * 1e3;
            rows.push((
                format!(
                    "tool {name}: worn area (deeper than {})",
                    num(visible, "mm")
                ),
                num(area * 1e6, if self.per_metre() { "mm" } else { "mm²" }),
            ));
            // Where a pick wears: from its apex, the body origin (a rim's wear goes round it).
            if tool.radial_wear_m.is_none() {
                let c = p.centroid_m.map(|v| or_nan(v) * 1e3);
                rows.push((
                    format!("tool {name}: centroid of the wear (body frame: x cutting direction, y away from the rock)"),
                    format!("({}, {}, {}) mm", num(c[0], ""), num(c[1], ""), num(c[2], "")),
                ));
                rows.push((
                    format!("tool {name}: the wear reaches from the body origin (a pick's apex)"),
                    num(or_nan(p.farthest_m) * 1e3, "mm"),
                ));
            }
        }
        let mut html = table(&rows);
        if let Some(text) = reference.and_then(|r| r.wear_pattern.as_deref()) {
            let _ = writeln!(html, "<p>Reference wear pattern: {}</p>", escape(text));
        }
        html
    }

    fn fragments(&self) -> String {
        let mut html = String::from("<h2>Fragments</h2>\n");
        let fragments = &self.figures.fragments;
        let count = |k: usize| num(fragments.size_histogram[k] as f64, "");
        html.push_str(&table(&[
            ("detached fragments".into(), num(fragments.count as f64, "")),
            (
                "of 1 / 2–9 / 10–99 / ≥ 100 particles".into(),
                format!("{} / {} / {} / {}", count(0), count(1), count(2), count(3)),
            ),
            (
                "detached rock volume".into(),
                num(or_nan(fragments.detached_rock_volume_m3) * 1e6, "cm³"),
            ),
        ]));
        let Some(c) = Columns::read(&self.dir.join("fragments.csv")) else {
            return html;
        };
        let (Some(sizes), Some(volumes)) =
            (c.column("equivalent_size_m"), c.column("rock_volume_m3"))
        else {
            return html;
        };
        let mut by_size: Vec<(f64, f64)> = sizes.into_iter().zip(volumes).collect();
        by_size.sort_by(|a, b| a.0.total_cmp(&b.0));
        let total: f64 = by_size.iter().map(|p| p.1).sum();
        if total <= 0.0 {
            return html;
        }
        let mut passing = 0.0;
        let points = by_size
            .iter()
            .map(|&(d, v)| {
                passing += v;
                (d * 1e3, 100.0 * passing / total)
            })
            .collect();
        let plot = LinePlot {
            title: "fragment size distribution".into(),
            x_label: "equivalent fragment size (mm)".into(),
            y_label: "volume passing (%)".into(),
            series: vec![series("cumulative volume", points, BLUE)],
        };
        html.push_str(&figure(plot.svg(), "Share of the detached rock volume in fragments up to a size (the diameter of the disc or sphere of the fragment's volume)."));
        html
    }

    /// The energy ledger: where the input went, as curves stacked one on the other (each the
    /// sum of the channels below it, the top one the stored change plus everything
    /// dissipated), beside the input; a table of the shares. Empty without a ledger.
    fn energy(&self) -> String {
        let Some(e) = &self.figures.energy else {
            return String::new();
        };
        let Some(c) = Columns::read(&self.dir.join("energy.csv")) else {
            return String::new();
        };
        let channels = energy_channels(e);
        format!(
            "<h2>Energy</h2>\n{}{}",
            energy_table(e, &channels),
            energy_plot(&c, &channels)
        )
    }

    fn still(&self) -> String {
        let Some(c) = Columns::read(&self.dir.join("particles_end.csv")) else {
            return String::new();
        };
        format!(
            "<h2>The rock at the end</h2>\n{}",
            figure(img(&rock_picture(&c)), "Particles at the end of the run (side view, x–y): the rock grey, detached fragments coloured.")
        )
    }
}

fn img(png: &[u8]) -> String {
    format!(
        "<img alt=\"figure\" src=\"data:image/png;base64,{}\">",
        base64::engine::general_purpose::STANDARD.encode(png)
    )
}

/// A colour from the viridis-like ramp for t in [0, 1].
fn ramp(t: f64) -> RGBColor {
    let stops = [
        (68, 1, 84),
        (59, 82, 139),
        (33, 145, 140),
        (94, 201, 98),
        (253, 231, 37),
    ];
    let x = t.clamp(0.0, 1.0) * (stops.len() - 1) as f64;
    let (k, f) = ((x.floor() as usize).min(stops.len() - 2), x.fract());
    let mix = |a: u8, b: u8| (a as f64 + f * (b as f64 - a as f64)).round() as u8;
    let (a, b) = (stops[k], stops[k + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The wear map as SVG: the surface's vertices projected along the body axis of least extent.
fn wear_map(name: &str, c: &Columns) -> String {
    let cols = ["x_m", "y_m", "z_m"].map(|k| c.column(k).unwrap_or_default());
    let depth = c.column("depth_m").unwrap_or_default();
    let extent = |v: &Vec<f64>| {
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
            - v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    let mut axes = [0usize, 1, 2];
    axes.sort_by(|&a, &b| extent(&cols[b]).total_cmp(&extent(&cols[a])));
    let (u, v) = (axes[0].min(axes[1]), axes[0].max(axes[1]));
    let deepest = depth
        .iter()
        .cloned()
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE);
    let pts: Vec<(f64, f64, f64)> = (0..depth.len())
        .map(|i| (cols[u][i] * 1e3, cols[v][i] * 1e3, depth[i]))
        .collect();
    // Framed on the worn vertices (a disc's worn arc, a pick's tip), with the unworn surface
    // around them; the whole surface when nothing has worn.
    let visible = crate::run::wear_summary::VISIBLE_DEPTH * deepest;
    let worn: Vec<&(f64, f64, f64)> = pts.iter().filter(|p| p.2 > visible).collect();
    let framed: Vec<&(f64, f64, f64)> = if worn.is_empty() {
        pts.iter().collect()
    } else {
        worn
    };
    let bounds = |k: usize| {
        let vals = framed.iter().map(|p| if k == 0 { p.0 } else { p.1 });
        let (lo, hi) = vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
            (a.min(x), b.max(x))
        });
        let pad = 0.25 * (hi - lo).max(1e-3);
        (lo - pad)..(hi + pad)
    };
    let names = ["x", "y", "z"];
    svg_of(
        crate::view::plot::WIDTH,
        crate::view::plot::HEIGHT,
        |area| {
            let drawn = (|| -> Result<(), DrawingAreaErrorKind<_>> {
                area.fill(&WHITE)?;
                let mut chart = ChartBuilder::on(&area)
                    .caption(
                        format!("tool {name}: wear depth, deepest {:.3} mm", deepest * 1e3),
                        ("sans-serif", 20),
                    )
                    .margin(12)
                    .x_label_area_size(60)
                    .y_label_area_size(90)
                    .build_cartesian_2d(bounds(0), bounds(1))?;
                chart
                    .configure_mesh()
                    .x_desc(format!("{} (mm, body frame)", names[u]))
                    .y_desc(format!("{} (mm)", names[v]))
                    .label_style(("sans-serif", 15))
                    .axis_desc_style(("sans-serif", 17))
                    .light_line_style(WHITE)
                    .draw()?;
                let (xs, ys) = (bounds(0), bounds(1));
                let mut sorted: Vec<(f64, f64, f64)> = pts
                    .iter()
                    .filter(|p| xs.contains(&p.0) && ys.contains(&p.1))
                    .cloned()
                    .collect();
                sorted.sort_by(|a, b| a.2.total_cmp(&b.2));
                chart.draw_series(sorted.iter().map(|&(x, y, d)| {
                    let color = if d > 0.0 {
                        ramp(d / deepest)
                    } else {
                        RGBColor(210, 210, 210)
                    };
                    Circle::new((x, y), if d > 0.0 { 3 } else { 1 }, color.filled())
                }))?;
                area.present()
            })();
            drawn.unwrap_or_else(|e| panic!("drawing the wear map into memory failed: {e:?}"));
        },
    )
}

/// The rock at the end as a PNG: particles as discs (3D: spheres seen along z, far ones first),
/// the rock grey and each detached fragment in its own colour.
fn rock_picture(c: &Columns) -> Vec<u8> {
    let get = |k: &str| c.column(k).unwrap_or_default();
    let (x, y, z, r) = (get("x_m"), get("y_m"), get("z_m"), get("radius_m"));
    let (cluster, detached) = (get("cluster"), get("detached"));
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    // Framed on the rock still in place, with room above it for the fragments flying off.
    for i in (0..x.len()).filter(|&i| detached[i] < 0.5) {
        (x0, x1) = (x0.min(x[i] - r[i]), x1.max(x[i] + r[i]));
        (y0, y1) = (y0.min(y[i] - r[i]), y1.max(y[i] + r[i]));
    }
    if !x0.is_finite() {
        return png_of(100, 100, |area| {
            area.fill(&WHITE).expect("drawing into memory");
        });
    }
    y1 += 0.25 * (x1 - x0);
    // At most 1400 pixels either way, lengths to scale.
    let scale = 1360.0 / (x1 - x0).max(y1 - y0).max(1e-9);
    let (width, height) = (
        ((x1 - x0) * scale) as u32 + 40,
        ((y1 - y0) * scale) as u32 + 40,
    );
    let mut order: Vec<usize> = (0..x.len()).collect();
    order.sort_by(|&a, &b| z[a].total_cmp(&z[b]));
    png_of(width, height, |area| {
        let drawn = (|| -> Result<(), DrawingAreaErrorKind<_>> {
            area.fill(&WHITE)?;
            for &i in &order {
                let px = (20.0 + (x[i] - x0) * scale) as i32;
                let py = (height as f64 - 20.0 - (y[i] - y0) * scale) as i32;
                let color = if detached[i] > 0.5 {
                    let hue = (cluster[i] * 0.618_034).fract();
                    HSLColor(hue, 0.75, 0.5).to_rgba()
                } else {
                    RGBColor(150, 150, 150).to_rgba()
                };
                let radius = ((r[i] * scale) as i32).max(1);
                area.draw(&Circle::new((px, py), radius, color.filled()))?;
            }
            area.present()
        })();
        drawn.unwrap_or_else(|e| panic!("drawing the rock into memory failed: {e:?}"));
    })
}

const STYLE: &str = "body{font-family:sans-serif;max-width:1000px;margin:2em auto;color:#222}\
h1{font-size:1.6em}h2{margin-top:1.6em;border-bottom:1px solid #ccc}\
table{border-collapse:collapse;margin:0.8em 0}th,td{padding:3px 10px;border-bottom:1px solid #eee;text-align:left}\
th{font-weight:600}figure{margin:1em 0}figure svg,figure img{max-width:100%;height:auto;border:1px solid #eee}\
figcaption{font-size:0.9em;color:#555}.warn{color:#b00}";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_peaks() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, if i == 7_777 { 100.0 } else { 0.0 }))
            .collect();
        let d = decimate(&pts, 300);
        assert!(d.len() <= 302, "{}", d.len());
        assert!(d.contains(&(7_777.0, 100.0)));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }

    #[test]
    fn numbers_keep_four_digits() {
        assert_eq!(num(7000.0, "N"), "7000 N");
        assert_eq!(num(34078.79, "N/m"), "34079 N/m");
        assert_eq!(num(25.8025, "°C"), "25.8 °C");
        assert_eq!(num(0.123456, ""), "0.1235");
        assert_eq!(num(1.5e-7, "s"), "1.500e-7 s");
        assert_eq!(num(f64::NAN, "N"), "–");
        assert_eq!(num(0.0, "N"), "0 N");
        assert_eq!(num(-0.0, ""), "0");
    }
}
