//! Outputs of the wear model: each tool's wear history (CSV and PNG), the worn tool as a mesh
//! (STL and OBJ; 2D an OBJ polyline and a CSV of its points), a picture of the initial and worn
//! profiles; the `wear` part of the run summary is `wear_summary`.

use bevy_ecs::prelude::*;
use glam::DVec3;

use rockcut_systems::params::{Dimension, SimClock};
use rockcut_systems::tool_elements::ToolElements;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolOrder};
use rockcut_systems::wear::{ElementWear, ToolWear};
use rockcut_systems::Simulation;

use crate::csv_table::table_with_header;
use crate::run::csv_log::{header, CsvLog, Logs};
use crate::run::element_output::worn_elements_csv;
use crate::scene::mesh_io::{obj_text, stl_bytes};
use crate::view::plot::{LinePlot, Series, PLOT_ASPECT};

/// One tool's wear history: rows of t (s), worn volume, volume taken off the surface (m³; 2D
/// m² per m), deepest wear (m), elements removed (a tool of elements; 0 for a surface).
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ToolWearHistory {
    pub name: String,
    pub rows: CsvLog<5>,
}

/// Wear sampled every `interval` steps (Output stage).
#[derive(Resource, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct WearHistory {
    pub interval: u64,
    pub tools: Vec<ToolWearHistory>,
}

impl WearHistory {
    pub fn new(interval: u64) -> Self {
        Self {
            interval,
            tools: Vec::new(),
        }
    }

    /// `wear_<tool>.csv` of every tool.
    pub fn logs(&mut self) -> Logs<'_> {
        let columns = header(&[
            "t",
            "worn_volume_m3",
            "removed_volume_m3",
            "max_depth_m",
            "elements_removed",
        ]);
        self.tools
            .iter_mut()
            .map(|t| {
                (
                    format!("wear_{}.csv", t.name),
                    columns.clone(),
                    &mut t.rows as _,
                )
            })
            .collect()
    }

    /// `wear_<tool>.png` of every tool: (file name, contents).
    pub fn plots(&self) -> Vec<(String, Vec<u8>)> {
        let mut out = Vec::new();
        for t in &self.tools {
            let plot = LinePlot {
                title: format!("tool {} wear", t.name),
                x_label: "time (ms)".into(),
                y_label: "deepest wear (mm)".into(),
                series: vec![Series {
                    label: "max depth".into(),
                    points: t.rows.iter().map(|r| (1e3 * r[0], 1e3 * r[3])).collect(),
                    color: [214, 39, 40],
                }],
            };
            out.push((format!("wear_{}.png", t.name), plot.png()));
        }
        out
    }
}

/// What the wear recorder reads of a tool: its surface wear or its elements' wear.
type WornTool = (
    &'static Tool,
    Option<&'static ToolWear>,
    Option<(&'static ToolElements, &'static ElementWear)>,
);

/// Output stage: every `interval` steps, a row per tool.
pub fn record_wear(
    clock: Res<SimClock>,
    mut history: ResMut<WearHistory>,
    order: Res<ToolOrder>,
    tools: Query<WornTool>,
) {
    if !clock.step.is_multiple_of(history.interval) {
        return;
    }
    let history = &mut *history;
    for (k, &e) in order.0.iter().enumerate() {
        let Ok((tool, wear, elements)) = tools.get(e) else {
            continue;
        };
        let row = match (wear, elements) {
            (Some(w), _) => [w.worn_volume, w.removed_volume, w.max_depth(), 0.0],
            (None, Some((el, w))) => [
                w.worn_volume,
                w.removed_volume,
                w.max_depth(el.diameter()),
                w.elements_removed as f64,
            ],
            (None, None) => continue,
        };
        if history.tools.len() <= k {
            history.tools.push(ToolWearHistory {
                name: tool.name.clone(),
                rows: CsvLog::default(),
            });
        }
        history.tools[k]
            .rows
            .push([clock.time, row[0], row[1], row[2], row[3]]);
    }
}

/// The worn tools' files: `worn_<tool><suffix>.stl` and `.obj` (3D) or `.obj` and `.csv`
/// (2D, the section as a closed polyline), and with `profiles` `wear_profile_<tool>.png`.
pub fn worn_tool_files(sim: &Simulation, suffix: &str, profiles: bool) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for (tool, facets, _) in sim.tools() {
        if let Some(csv) = worn_elements_csv(sim, &tool.name) {
            let name = format!("worn_{}{suffix}_elements.csv", tool.name);
            out.push((name, csv));
            continue;
        }
        let Some(wear) = tool_wear(sim, &tool.name) else {
            continue;
        };
        let s = &facets.surface;
        let name = format!("worn_{}{suffix}", tool.name);
        let comment = format!(
            "tool {} worn at t = {:.6e} s (body frame, m)",
            tool.name,
            sim.clock().time
        );
        match s.dimension {
            Dimension::D3 => {
                out.push((format!("{name}.stl"), stl_bytes(s, &comment)));
                out.push((format!("{name}.obj"), obj_text(s, &comment).into_bytes()));
            }
            Dimension::D2 => {
                out.push((
                    format!("{name}.obj"),
                    polyline_obj(s, &comment).into_bytes(),
                ));
                out.push((format!("{name}.csv"), polyline_csv(s)));
            }
        }
        if profiles {
            let profile = Profile::through_deepest(&wear.initial, facets, wear);
            out.push((
                format!("wear_profile_{}.png", tool.name),
                profile.plot(tool, wear),
            ));
            out.push((format!("wear_profile_{}.csv", tool.name), profile.csv()));
            out.push((
                format!("wear_depth_{}.csv", tool.name),
                depth_csv(s, &wear.depth),
            ));
        }
    }
    out
}

fn tool_wear<'a>(sim: &'a Simulation, name: &str) -> Option<&'a ToolWear> {
    sim.world
        .resource::<ToolOrder>()
        .0
        .iter()
        .find(|&&e| sim.world.get::<Tool>(e).is_some_and(|t| t.name == name))
        .and_then(|&e| sim.world.get::<ToolWear>(e))
}

/// A 2D section as an OBJ closed line (`l` element through every vertex and back to the first).
fn polyline_obj(s: &ToolSurface, comment: &str) -> String {
    let mut text = format!("# {comment}\n");
    for v in &s.vertices {
        text.push_str(&format!("v {:.9e} {:.9e} 0\n", v.x, v.y));
    }
    text.push('l');
    for k in 1..=s.vertices.len() {
        text.push_str(&format!(" {k}"));
    }
    text.push_str(" 1\n");
    text
}

/// The wear map: every vertex of the worn surface (body frame) with its wear depth, the
/// distance it has receded from the initial surface.
fn depth_csv(s: &ToolSurface, depth: &[f64]) -> Vec<u8> {
    let rows = s
        .vertices
        .iter()
        .zip(depth)
        .map(|(v, &d)| (v.x, v.y, v.z, d));
    table_with_header(&["x_m", "y_m", "z_m", "depth_m"], rows)
}

fn polyline_csv(s: &ToolSurface) -> Vec<u8> {
    table_with_header(&["x_m", "y_m"], s.vertices.iter().map(|v| (v.x, v.y)))
}

/// The initial and worn outlines around the deepest wear: 2D the section, 3D the section
/// through the deepest vertex normal to the body z axis (a pick's cutting plane), or through the
/// body z axis when that vertex lies far from it (a disc's rim).
struct Profile {
    plane: SectionPlane,
    deepest: DVec3,
    reach: f64,
    initial: Vec<(f64, f64)>,
    worn: Vec<(f64, f64)>,
}

impl Profile {
    fn through_deepest(initial: &ToolFacets, now: &ToolFacets, wear: &ToolWear) -> Self {
        let deepest = wear
            .depth
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map_or(DVec3::ZERO, |(v, _)| now.surface.vertices[v]);
        let plane = SectionPlane::through(deepest, initial.surface.reach());
        Self {
            initial: plane.section(&initial.surface),
            worn: plane.section(&now.surface),
            plane,
            deepest,
            reach: initial.surface.reach(),
        }
    }

    /// The outlines as CSV, one row per segment (m, in the plane's axes; 2D consecutive points
    /// of the closed section).
    fn csv(&self) -> Vec<u8> {
        let (u, v) = self.plane.labels;
        let header = [
            format!("{u}0_m"),
            format!("{v}0_m"),
            format!("{u}1_m"),
            format!("{v}1_m"),
        ];
        let mut cells = vec!["outline"];
        cells.extend(header.iter().map(String::as_str));
        let rows = [("initial", &self.initial), ("worn", &self.worn)]
            .into_iter()
            .flat_map(|(name, points)| {
                points.windows(2).map(move |pair| {
                    let ((a, b), (c, d)) = (pair[0], pair[1]);
                    (name, a, b, c, d)
                })
            })
            .filter(|&(_, a, b, c, d)| [a, b, c, d].iter().all(|x| x.is_finite()));
        table_with_header(&cells, rows)
    }

    /// The outlines drawn to scale around the deepest wear.
    fn plot(&self, tool: &Tool, wear: &ToolWear) -> Vec<u8> {
        // Eight times the deepest wear, and at least a fiftieth of the tool (a disc's ring tip).
        let half = (8.0 * wear.max_depth()).max(0.02 * self.reach);
        let centre = self.plane.coordinates(self.deepest);
        let frame = [
            centre.0 - half * PLOT_ASPECT,
            centre.0 + half * PLOT_ASPECT,
            centre.1 - half,
            centre.1 + half,
        ]
        .map(|v| 1e3 * v);
        let mm = |pts: &[(f64, f64)]| pts.iter().map(|&(x, y)| (1e3 * x, 1e3 * y)).collect();
        let plot = LinePlot {
            title: format!(
                "tool {}: initial and worn profile, deepest wear {:.3} mm",
                tool.name,
                1e3 * wear.max_depth()
            ),
            x_label: format!("{} (mm, body frame)", self.plane.labels.0),
            y_label: format!("{} (mm)", self.plane.labels.1),
            series: vec![
                Series {
                    label: "initial".into(),
                    points: mm(&self.initial),
                    color: [120, 120, 120],
                },
                Series {
                    label: "worn".into(),
                    points: mm(&self.worn),
                    color: [214, 39, 40],
                },
            ],
        };
        plot.png_framed(frame)
    }
}

/// A plane in the body frame with two in-plane axes.
struct SectionPlane {
    origin: DVec3,
    normal: DVec3,
    u: DVec3,
    v: DVec3,
    labels: (&'static str, &'static str),
}

impl SectionPlane {
    fn through(p: DVec3, reach: f64) -> Self {
        let radial = DVec3::new(p.x, p.y, 0.0);
        if radial.length() > 0.5 * reach {
            let r = radial.normalize();
            Self {
                origin: DVec3::ZERO,
                normal: DVec3::Z.cross(r),
                u: r,
                v: DVec3::Z,
                labels: ("radius", "z"),
            }
        } else {
            Self {
                origin: DVec3::new(0.0, 0.0, p.z),
                normal: DVec3::Z,
                u: DVec3::X,
                v: DVec3::Y,
                labels: ("x", "y"),
            }
        }
    }

    fn coordinates(&self, x: DVec3) -> (f64, f64) {
        let d = x - self.origin;
        (d.dot(self.u), d.dot(self.v))
    }

    /// The outline of `s` in this plane as point pairs separated by NaN (2D: the section's
    /// closed polyline).
    fn section(&self, s: &ToolSurface) -> Vec<(f64, f64)> {
        let mut pts = Vec::new();
        if s.dimension == Dimension::D2 {
            pts.extend(s.vertices.iter().map(|&x| self.coordinates(x)));
            pts.push(self.coordinates(s.vertices[0]));
            return pts;
        }
        for k in 0..s.facets.len() {
            let c = s.corners(k);
            let side: Vec<f64> = c
                .iter()
                .map(|&x| (x - self.origin).dot(self.normal))
                .collect();
            let mut cut = Vec::new();
            for e in 0..3 {
                let (a, b) = (e, (e + 1) % 3);
                if (side[a] < 0.0) != (side[b] < 0.0) {
                    let t = side[a] / (side[a] - side[b]);
                    cut.push(self.coordinates(c[a].lerp(c[b], t)));
                }
            }
            if cut.len() == 2 {
                pts.extend([cut[0], cut[1], (f64::NAN, f64::NAN)]);
            }
        }
        pts
    }
}
