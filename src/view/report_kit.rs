//! The parts of `rockcut report` that every section uses: the run folder and its summary, a
//! CSV file's columns, number and table formatting, figures and colours. Each physics writes
//! its own section with them (`AppPhysics::report`).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use base64::Engine as _;
use plotters::prelude::RGBColor;

use crate::error::AppError;
use crate::run::summary_figures::SummaryFigures;
use crate::scene::Reference;
use crate::view::plot::Series;

pub const BLUE: [u8; 3] = [31, 119, 180];

pub const RED: [u8; 3] = [214, 39, 40];

pub const GREEN: [u8; 3] = [44, 160, 44];

pub const ORANGE: [u8; 3] = [255, 127, 14];

pub const GREY: [u8; 3] = [120, 120, 120];

pub const PURPLE: [u8; 3] = [148, 103, 189];

pub const BROWN: [u8; 3] = [140, 86, 75];

/// Points per plotted line at most; longer histories keep each bucket's extremes.
pub const MAX_POINTS: usize = 3000;

/// A CSV file's columns by header name.
pub struct Columns {
    header: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Columns {
    pub fn read(path: &Path) -> Option<Self> {
        let mut reader = csv::Reader::from_path(path).ok()?;
        let header = reader.headers().ok()?.iter().map(str::to_owned).collect();
        let rows = reader
            .records()
            .filter_map(Result::ok)
            .map(|r| r.iter().map(|v| v.parse().unwrap_or(f64::NAN)).collect())
            .collect();
        Some(Self { header, rows })
    }

    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let k = self.header.iter().position(|h| h == name)?;
        Some(self.rows.iter().map(|r| r[k]).collect())
    }

    /// Column `y` against column `x` scaled, as plot points.
    pub fn points(&self, x: &str, y: &str, (sx, sy): (f64, f64)) -> Vec<(f64, f64)> {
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
pub fn decimate(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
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

pub fn series(label: &str, points: Vec<(f64, f64)>, color: [u8; 3]) -> Series {
    Series {
        label: label.into(),
        points,
        color,
    }
}

/// A horizontal line at `y` across [x0, x1], e.g. a reference value.
pub fn level(label: &str, y: f64, (x0, x1): (f64, f64), color: [u8; 3]) -> Series {
    series(label, vec![(x0, y), (x1, y)], color)
}

pub fn time_span(points: &[(f64, f64)]) -> (f64, f64) {
    let x1 = points.iter().map(|p| p.0).fold(0.0, f64::max);
    (0.0, x1)
}

/// A figure the run could not give (null in the summary) as NaN, which [`num`] shows as "–".
pub fn or_nan(figure: Option<f64>) -> f64 {
    figure.unwrap_or(f64::NAN)
}

/// A steady mean with its standard error, when it is known.
pub fn mean_with_error(mean: f64, error: f64, unit: &str) -> String {
    if error.is_finite() {
        format!("{} ± {}", num(mean, ""), num(error, unit))
    } else {
        num(mean, unit)
    }
}

pub fn figure(svg: String, caption: &str) -> String {
    format!("<figure>{svg}<figcaption>{caption}</figcaption></figure>\n")
}

pub fn escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// A number with four significant digits and its unit.
pub fn num(v: f64, unit: &str) -> String {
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

pub fn table(rows: &[(String, String)]) -> String {
    let mut html = String::from("<table>\n");
    for (k, v) in rows {
        let _ = writeln!(html, "<tr><th>{}</th><td>{}</td></tr>", escape(k), v);
    }
    html.push_str("</table>\n");
    html
}

pub fn img(png: &[u8]) -> String {
    format!(
        "<img alt=\"figure\" src=\"data:image/png;base64,{}\">",
        base64::engine::general_purpose::STANDARD.encode(png)
    )
}

/// A colour from the viridis-like ramp for t in [0, 1].
pub fn ramp(t: f64) -> RGBColor {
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

/// A finished (or interrupted) run's folder, for its report.
pub struct ReportRun {
    pub dir: PathBuf,
    /// Its summary.json.
    pub figures: SummaryFigures,
}

impl ReportRun {
    pub fn open(dir: &Path) -> Result<Self, AppError> {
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
    pub fn reference(&self, value: impl Fn(&Reference) -> Option<f64>) -> Option<f64> {
        self.figures.reference.as_ref().and_then(value)
    }

    /// 2D forces are per metre of thickness.
    pub fn per_metre(&self) -> bool {
        self.figures.dimension == "D2"
    }

    /// A reference force on the scale of the run's forces: N in 3D; in 2D N/m, the force
    /// spread over the reference width (none without one).
    pub fn on_run_scale(&self, reference_n: f64) -> Option<f64> {
        match (self.per_metre(), self.reference(|r| r.width_m)) {
            (false, _) => Some(reference_n),
            (true, Some(w)) if w > 0.0 => Some(reference_n / w),
            (true, _) => None,
        }
    }
}

#[cfg(test)]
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
