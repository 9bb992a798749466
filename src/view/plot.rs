//! Line plots, drawn with plotters: PNG images (laboratory curves, histories, study plots) and
//! SVG (figures of the HTML report). Text is set in DejaVu Sans, shipped in `assets/fonts`, so
//! no system font is needed.

use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

/// One line of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub color: [u8; 3],
}

#[derive(Clone, Debug)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
}

pub(crate) const WIDTH: u32 = 960;
pub(crate) const HEIGHT: u32 = 640;
const LEFT: u32 = 110;
/// Of `LEFT`, the blank strip left of the axis description.
const LEFT_MARGIN: u32 = 12;
const RIGHT: u32 = 30;
const TOP: u32 = 50;
const BOTTOM: u32 = 80;

/// Width over height of the plotting area: a frame of this aspect draws lengths to scale.
pub const PLOT_ASPECT: f64 = (WIDTH - LEFT - RIGHT) as f64 / (HEIGHT - TOP - BOTTOM) as f64;

/// The font every plot is set in, registered once per process.
pub(crate) fn register_font() {
    static FONT: Once = Once::new();
    FONT.call_once(|| {
        let bytes = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
        plotters::style::register_font("sans-serif", FontStyle::Normal, bytes)
            .unwrap_or_else(|_| panic!("the shipped DejaVu Sans font is a valid TrueType font"));
    });
}

/// RGB pixels drawn by `draw` on a white canvas of `width` × `height`, as a PNG file.
pub(crate) fn png_of(
    width: u32,
    height: u32,
    draw: impl FnOnce(DrawingArea<BitMapBackend, Shift>),
) -> Vec<u8> {
    register_font();
    let mut pixels = vec![255u8; (width * height * 3) as usize];
    draw(BitMapBackend::with_buffer(&mut pixels, (width, height)).into_drawing_area());
    let mut out = Vec::new();
    let mut encoder = png::Encoder::new(&mut out, width, height);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    let mut writer = encoder.write_header().expect("PNG header to memory");
    writer
        .write_image_data(&pixels)
        .expect("PNG data to memory");
    drop(writer);
    out
}

/// SVG text drawn by `draw` on a canvas of `width` × `height`.
pub(crate) fn svg_of(
    width: u32,
    height: u32,
    draw: impl FnOnce(DrawingArea<SVGBackend, Shift>),
) -> String {
    register_font();
    let mut out = String::new();
    draw(SVGBackend::with_string(&mut out, (width, height)).into_drawing_area());
    out
}

impl LinePlot {
    /// The plot with axes from 0 (or below) to a little above the data.
    pub fn png(&self) -> Vec<u8> {
        self.png_framed(self.frame())
    }

    /// The plot of the box [x0, x1] × [y0, y1]; lines leave it where they cross its edge. A
    /// non-finite point breaks a series' line.
    pub fn png_framed(&self, frame: [f64; 4]) -> Vec<u8> {
        png_of(WIDTH, HEIGHT, |area| self.draw(area, frame))
    }

    /// The plot as SVG, axes as [`LinePlot::png`]'s.
    pub fn svg(&self) -> String {
        let frame = self.frame();
        svg_of(WIDTH, HEIGHT, |area| self.draw(area, frame))
    }

    fn frame(&self) -> [f64; 4] {
        let finite = self
            .series
            .iter()
            .flat_map(|s| s.points.iter())
            .filter(|(x, y)| x.is_finite() && y.is_finite());
        let (mut x0, mut x1, mut y0, mut y1) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
        for &(x, y) in finite {
            (x0, x1, y0, y1) = (x0.min(x), x1.max(x), y0.min(y), y1.max(y));
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0 + 1.0;
        }
        [x0, x1, y0, y1 + 0.05 * (y1 - y0)]
    }

    /// Draws the plot; drawing into memory cannot fail, so a backend error is a bug.
    fn draw<DB: DrawingBackend>(&self, area: DrawingArea<DB, Shift>, [x0, x1, y0, y1]: [f64; 4]) {
        let drawn = (|| -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
            area.fill(&WHITE)?;
            area.draw_text(
                &self.title,
                &("sans-serif", 20).into_font().color(&BLACK),
                (LEFT as i32, 14),
            )?;
            let mut chart = ChartBuilder::on(&area)
                .margin_top(TOP)
                .margin_right(RIGHT)
                .margin_left(LEFT_MARGIN)
                .x_label_area_size(BOTTOM)
                .y_label_area_size(LEFT - LEFT_MARGIN)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart
                .configure_mesh()
                .x_desc(self.x_label.as_str())
                .y_desc(self.y_label.as_str())
                .x_label_formatter(&|v| tick_label(*v))
                .y_label_formatter(&|v| tick_label(*v))
                .label_style(("sans-serif", 15))
                .axis_desc_style(("sans-serif", 17))
                .light_line_style(WHITE)
                .bold_line_style(RGBColor(225, 225, 225))
                .draw()?;
            for s in &self.series {
                let color = RGBColor(s.color[0], s.color[1], s.color[2]);
                let style = color.stroke_width(2);
                let mut labelled = false;
                for segment in visible_segments(&s.points, [x0, x1, y0, y1]) {
                    let drawn = chart.draw_series(LineSeries::new(segment, style))?;
                    if !labelled && !s.label.is_empty() {
                        drawn.label(s.label.as_str()).legend(move |(x, y)| {
                            PathElement::new([(x, y), (x + 24, y)], color.stroke_width(2))
                        });
                        labelled = true;
                    }
                }
            }
            if self.series.iter().any(|s| !s.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .position(SeriesLabelPosition::UpperLeft)
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(200, 200, 200))
                    .label_font(("sans-serif", 15))
                    .draw()?;
            }
            area.present()
        })();
        drawn.unwrap_or_else(|e| panic!("drawing a plot into memory failed: {e:?}"));
    }
}

/// The runs of a line inside the box, each a list of points: a non-finite point breaks the
/// line, and a segment crossing the box's edge is cut there.
fn visible_segments(points: &[(f64, f64)], frame: [f64; 4]) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for w in points.windows(2) {
        let ((xa, ya), (xb, yb)) = (w[0], w[1]);
        let finite = xa.is_finite() && ya.is_finite() && xb.is_finite() && yb.is_finite();
        match finite.then(|| clip(frame, (xa, ya), (xb, yb))).flatten() {
            Some((a, b)) => {
                if !open || runs.last().and_then(|r| r.last()) != Some(&a) {
                    runs.push(vec![a]);
                }
                runs.last_mut().expect("just pushed").push(b);
                open = b == (xb, yb);
            }
            None => open = false,
        }
    }
    if points.len() == 1 && points[0].0.is_finite() && points[0].1.is_finite() {
        runs.push(vec![points[0]]);
    }
    runs
}

/// A tick label: plain decimals for 10⁻³ ≤ |v| < 10⁵, else one-digit scientific notation.
pub(crate) fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if (1e-3..1e5).contains(&a) {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_owned()
    } else {
        format!("{v:.1e}")
    }
}

/// The part of segment ab inside the box (Liang–Barsky), if any.
fn clip(
    [x0, x1, y0, y1]: [f64; 4],
    a: (f64, f64),
    b: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - x0),
        (dx, x1 - a.0),
        (-dy, a.1 - y0),
        (dy, y1 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else {
            let r = q / p;
            if p < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    (t0 <= t1).then_some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_break_at_gaps_and_are_cut_at_the_frame() {
        let nan = f64::NAN;
        let pts = [(0.0, 0.0), (1.0, 1.0), (nan, nan), (2.0, 0.0), (4.0, 0.0)];
        let runs = visible_segments(&pts, [0.0, 3.0, -1.0, 2.0]);
        assert_eq!(
            runs,
            vec![vec![(0.0, 0.0), (1.0, 1.0)], vec![(2.0, 0.0), (3.0, 0.0)]]
        );
    }

    #[test]
    fn draws_a_png_with_ink_in_its_series_colour() {
        let plot = LinePlot {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![Series {
                label: "line".into(),
                points: vec![(0.0, 0.0), (1.0, 1.0)],
                color: [200, 0, 0],
            }],
        };
        let png = plot.png();
        let decoder = png::Decoder::new(std::io::Cursor::new(png));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        reader.next_frame(&mut buf).unwrap();
        let red = buf
            .chunks(3)
            .filter(|p| p[0] == 200 && p[1] == 0 && p[2] == 0)
            .count();
        assert!(red > 500, "{red} red pixels");
        assert!(plot.svg().contains("<svg"));
    }
}
