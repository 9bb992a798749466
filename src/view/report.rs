//! `rockcut report RUN_DIR`: one self-contained HTML file of a run (figures inline as SVG, the
//! rock's picture as an embedded PNG, no network): run facts, tool forces in the global and the
//! tool frame, each physics' section (supports, energy, temperatures, wear: `AppPhysics::report`),
//! fragments, specific energy and a still of the rock at the end, each beside the scene's
//! `reference` values where it gives them.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use crate::error::AppError;
use crate::files::write_atomic;
use crate::physics::registry::REGISTRY;
use crate::run::summary_figures::{EngagementFigures, SteadyFigures, ToolFigures};
use crate::view::plot::{png_of, LinePlot, Series};
use crate::view::report_kit::{
    escape, figure, img, level, mean_with_error, num, or_nan, series, table, time_span, Columns,
    ReportRun, BLUE, GREEN, GREY, RED,
};

/// Writes the report of the run in `run_dir` to `out` (default `run_dir/report.html`).
pub fn write_report(run_dir: &Path, out: Option<&Path>) -> Result<PathBuf, AppError> {
    let run = ReportRun::open(run_dir)?;
    let html = run.html()?;
    let path = out.map_or_else(|| run_dir.join("report.html"), Path::to_owned);
    write_atomic(&path, html.as_bytes())
        .map_err(|e| AppError(format!("{}: cannot write the report: {e}", path.display())))?;
    Ok(path)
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

impl ReportRun {
    fn html(&self) -> Result<String, AppError> {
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
        for physics in REGISTRY {
            body.push_str(&physics.report(self)?);
        }
        body.push_str(&self.fragments());
        body.push_str(&self.still());
        Ok(format!(
            "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
             <title>rockcut report: {}</title>\n<style>{}</style></head>\n<body>\n{body}</body></html>\n",
            escape(name),
            STYLE
        ))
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
