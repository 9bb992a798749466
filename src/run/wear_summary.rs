//! The `wear` part of the run summary: per tool the worn volume, the reshaping's counts and
//! checks, the worn volume per metre of cut, a disc's radial wear and where on the tool the wear
//! lies; for a tool made of elements, what its elements lost. And the report's wear section.

use std::fmt::Write as _;

use bevy_ecs::prelude::*;
use glam::DVec3;
use plotters::prelude::*;
use serde::{Deserialize, Serialize};

use rockcut_systems::heat::ToolThermal;
use rockcut_systems::params::Dimension;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolOrder};
use rockcut_systems::wear::{
    self_intersections, self_intersections_where, ToolWear, WearParameters,
};
use rockcut_systems::Simulation;

use crate::error::AppError;
use crate::run::element_output::element_wear;
use crate::run::summary_figures::present;
use crate::run::wear_output::WearHistory;
use crate::view::plot::{svg_of, LinePlot};
use crate::view::report_kit::{
    escape, figure, img, num, or_nan, ramp, series, table, Columns, ReportRun, PURPLE, RED,
};

/// One tool's wear in `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct ToolWearSummary {
    pub name: String,
    pub worn_volume_m3: f64,
    pub removed_volume_m3: f64,
    pub pending_volume_m3: f64,
    pub max_depth_m: f64,
    pub thermal_nodes_removed: usize,
    pub reshapes: u64,
    /// Vertex moves shortened by the cap or to keep a facet from flipping.
    pub limited_moves: u64,
    /// Of those, the moves the cap shortened (the rest: to keep a path clear or a facet from
    /// flipping).
    pub capped_moves: u64,
    /// Reshapes undone because the exact-volume scale would have flipped a facet.
    pub undone_reshapes: u64,
    /// 2D: segments merged as a blunting tip shrank them.
    pub merged_segments: u64,
    /// |initial − enclosed − (worn − pending)| / worn: the volume the surface lost against
    /// the volume worn.
    pub volume_error: f64,
    /// A tool of elements: the elements worn away (0 for a surface tool).
    pub tool_elements_removed: usize,
    /// The shortest edge at a worn vertex (m; null for an unworn surface or elements): the
    /// reshape's cap on a move is a fraction of it.
    pub shortest_worn_edge_m: Option<f64>,
    /// Whether the worn surface is still closed, outward and free of degenerate facets (null
    /// for a tool of elements).
    pub mesh_closed: Option<bool>,
    /// Pairs of facets of the worn surface that cut through each other, found among the facets
    /// the wear has moved (0 when sound; null for a tool of elements).
    pub self_intersections: Option<usize>,
    /// The distance the tool has travelled since it first wore (m; null before it wears).
    pub cut_length_m: Option<f64>,
    /// The worn volume per metre of that cut at real time, the acceleration taken out (m³/m).
    pub worn_volume_per_m_m3: Option<f64>,
    /// A rolling tool's radial wear, as simulated (m): the largest loss of its rim's radius,
    /// as a gauge reads it (`ToolWear::radial_wear`; null for a tool refined whole).
    pub radial_wear_m: Option<f64>,
    /// Where on the tool the wear lies (null before it wears, and for a tool of elements).
    pub pattern: Option<WearPattern>,
}

/// Where the wear lies on a tool's surface (body frame, m).
#[derive(Clone, Debug, Serialize)]
pub struct WearPattern {
    /// The area worn deeper than `visible_depth_m` (m²; 2D m per m).
    pub worn_area_m2: f64,
    /// [`VISIBLE_DEPTH`] of the deepest wear: shallower counts as unworn in the worn area (m).
    pub visible_depth_m: f64,
    /// The centroid of the material taken off: the vertices weighted by depth times area.
    pub centroid_m: [f64; 3],
    /// The farthest worn vertex from the body origin: on a pick, how far from the apex the
    /// wear reaches.
    pub farthest_m: f64,
}

/// The fraction of the deepest wear below which a vertex counts as unworn in the worn area.
pub const VISIBLE_DEPTH: f64 = 0.05;

impl WearPattern {
    fn of(surface: &ToolSurface, wear: &ToolWear) -> Option<Self> {
        let (depth, area) = (&wear.depth, wear.vertex_areas());
        let deepest = wear.max_depth();
        if deepest <= 0.0 {
            return None;
        }
        let worn: Vec<usize> = (0..depth.len())
            .filter(|&v| depth[v] > VISIBLE_DEPTH * deepest)
            .collect();
        let weight: f64 = worn.iter().map(|&v| depth[v] * area[v]).sum();
        let moment: DVec3 = worn
            .iter()
            .map(|&v| surface.vertices[v] * depth[v] * area[v])
            .sum();
        Some(Self {
            worn_area_m2: worn.iter().map(|&v| area[v]).sum(),
            visible_depth_m: VISIBLE_DEPTH * deepest,
            centroid_m: (moment / weight).to_array(),
            farthest_m: worn
                .iter()
                .map(|&v| surface.vertices[v].length())
                .fold(0.0, f64::max),
        })
    }
}

/// `summary.json` `wear` (volumes m³, 2D m² per m).
#[derive(Clone, Debug, Serialize)]
pub struct WearSummary {
    pub acceleration: f64,
    pub worn_volume_m3: f64,
    pub max_depth_m: f64,
    /// Elements worn away, all tools of elements together.
    pub tool_elements_removed: usize,
    pub tools: Vec<ToolWearSummary>,
}

/// The pairs of facets of a worn tool's surface that cut through each other, found among the
/// facets the wear has moved (the surface at the start is sound; every 10 s of a run writes the
/// summary, and a disc's 85 000 facets scanned whole took seconds).
fn gained_intersections(wear: &ToolWear, facets: &ToolFacets) -> usize {
    let (start, now) = (&wear.initial.surface.vertices, &facets.surface.vertices);
    if start.len() != now.len() {
        return self_intersections(facets).len();
    }
    self_intersections_where(facets, |v| start[v] != now[v]).len()
}

/// Whether `surface` passes the checks a tool surface is built with (closed, outward, no
/// degenerate facet).
fn mesh_closed(surface: &ToolSurface) -> bool {
    let vertices = surface.vertices.clone();
    match surface.dimension {
        Dimension::D3 => ToolSurface::mesh(vertices, surface.facets.clone()).is_ok(),
        Dimension::D2 => ToolSurface::polyline(vertices).is_ok(),
    }
}

/// The distance `tool`'s origin has travelled since its wear history's first row with wear
/// (m), the length of cut its worn volume belongs to, and `worn` (m³) per metre of it at real
/// time (the acceleration taken out; m³/m).
pub fn per_metre(sim: &Simulation, tool: &Tool, worn: f64) -> (Option<f64>, Option<f64>) {
    let length = cut_length(sim, tool);
    let acceleration = sim
        .world
        .get_resource::<WearParameters>()
        .map(|p| p.acceleration);
    let rate = match (length, acceleration) {
        (Some(l), Some(s)) if l > 0.0 => Some(worn / (s * l)),
        _ => None,
    };
    (length, rate)
}

/// The distance `tool`'s origin has travelled since its wear history first shows wear (m).
fn cut_length(sim: &Simulation, tool: &Tool) -> Option<f64> {
    let history = sim.world.get_resource::<WearHistory>()?;
    let rows = &history.tools.iter().find(|t| t.name == tool.name)?.rows;
    let first = rows.iter().find(|r| r[1] > 0.0)?[0];
    let now = sim.clock().time;
    Some(tool.velocity_at(tool.position, now).length() * (now - first))
}

impl WearSummary {
    /// The summary of a simulation with the wear model; `None` without it.
    pub fn of(sim: &Simulation) -> Option<Self> {
        let params = sim.world.get_resource::<WearParameters>()?;
        let tools: Vec<ToolWearSummary> = sim
            .world
            .resource::<ToolOrder>()
            .0
            .iter()
            .filter_map(|&e| {
                if let Some(summary) = element_tool_summary(sim, e) {
                    return Some(summary);
                }
                let (tool, wear) = (sim.world.get::<Tool>(e)?, sim.world.get::<ToolWear>(e)?);
                let facets = sim.world.get::<ToolFacets>(e)?;
                let lost = wear.removed_volume;
                let (cut_length_m, worn_volume_per_m_m3) = per_metre(sim, tool, wear.worn_volume);
                let settled = wear.worn_volume - wear.pending_volume();
                Some(ToolWearSummary {
                    name: tool.name.clone(),
                    worn_volume_m3: wear.worn_volume,
                    removed_volume_m3: lost,
                    pending_volume_m3: wear.pending_volume(),
                    max_depth_m: wear.max_depth(),
                    thermal_nodes_removed: wear.nodes_removed,
                    reshapes: wear.counts.reshapes,
                    limited_moves: wear.counts.limited_moves,
                    capped_moves: wear.counts.capped_moves,
                    undone_reshapes: wear.counts.undone,
                    merged_segments: wear.counts.merged_segments,
                    volume_error: if wear.worn_volume > 0.0 {
                        (lost - settled).abs() / wear.worn_volume
                    } else {
                        0.0
                    },
                    tool_elements_removed: 0,
                    shortest_worn_edge_m: wear.shortest_worn_edge(),
                    mesh_closed: Some(mesh_closed(&facets.surface)),
                    self_intersections: Some(gained_intersections(wear, facets)),
                    cut_length_m,
                    worn_volume_per_m_m3,
                    radial_wear_m: wear.radial_wear(&facets.surface),
                    pattern: WearPattern::of(&facets.surface, wear),
                })
            })
            .collect();
        Some(Self {
            acceleration: params.acceleration,
            worn_volume_m3: tools.iter().map(|t| t.worn_volume_m3).sum(),
            max_depth_m: tools.iter().map(|t| t.max_depth_m).fold(0.0, f64::max),
            tool_elements_removed: tools.iter().map(|t| t.tool_elements_removed).sum(),
            tools,
        })
    }
}

/// The `wear` summary of tool entity `e` when it is made of elements. Worn and removed are
/// areas (m² per m); pending is the wear the remaining elements hold; the volume error is the
/// removal rule's own difference between the wear an element gathers (d² and more) and the
/// area it takes away (π·d²/4).
pub fn element_tool_summary(sim: &Simulation, e: Entity) -> Option<ToolWearSummary> {
    let tool = sim.world.get::<Tool>(e)?;
    let (elements, wear) = element_wear(sim, &tool.name)?;
    let pending: f64 = wear.worn.iter().sum();
    let settled = wear.worn_volume - pending;
    let thermal = sim.world.get::<ToolThermal>(e).is_some();
    let (cut_length_m, worn_volume_per_m_m3) = per_metre(sim, tool, wear.worn_volume);
    Some(ToolWearSummary {
        name: tool.name.clone(),
        worn_volume_m3: wear.worn_volume,
        removed_volume_m3: wear.removed_volume,
        pending_volume_m3: pending,
        max_depth_m: wear.max_depth(elements.diameter()),
        thermal_nodes_removed: if thermal { wear.elements_removed } else { 0 },
        reshapes: 0,
        limited_moves: 0,
        capped_moves: 0,
        undone_reshapes: 0,
        merged_segments: 0,
        volume_error: if wear.worn_volume > 0.0 {
            (wear.removed_volume - settled).abs() / wear.worn_volume
        } else {
            0.0
        },
        tool_elements_removed: wear.elements_removed,
        shortest_worn_edge_m: None,
        mesh_closed: None,
        self_intersections: None,
        cut_length_m,
        worn_volume_per_m_m3,
        radial_wear_m: None,
        pattern: None,
    })
}

/// The report's wear section: each tool's worn volume, depth, pattern and wear map.
impl ReportRun {
    pub(crate) fn wear(&self) -> Result<String, AppError> {
        let Some(wear) = self.figures.entry::<WearFigures>("wear")? else {
            return Ok(String::new());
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
        Ok(html)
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
    let visible = VISIBLE_DEPTH * deepest;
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

/// Tool wear ([`crate::run::wear_summary::WearSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct WearFigures {
    #[serde(deserialize_with = "present")]
    pub acceleration: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub worn_volume_m3: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub max_depth_m: Option<f64>,
    pub tools: Vec<ToolWearFigures>,
}

/// One tool's wear ([`crate::run::wear_summary::ToolWearSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct ToolWearFigures {
    pub name: String,
    #[serde(deserialize_with = "present")]
    pub cut_length_m: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub worn_volume_per_m_m3: Option<f64>,
    /// A rim's radial wear; null for a pick.
    #[serde(deserialize_with = "present")]
    pub radial_wear_m: Option<f64>,
    /// Null while the tool has not worn.
    #[serde(deserialize_with = "present")]
    pub pattern: Option<WearPatternFigures>,
}

/// Where a tool wore ([`crate::run::wear_summary::WearPattern`]).
#[derive(Clone, Debug, Deserialize)]
pub struct WearPatternFigures {
    #[serde(deserialize_with = "present")]
    pub worn_area_m2: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub visible_depth_m: Option<f64>,
    pub centroid_m: [Option<f64>; 3],
    #[serde(deserialize_with = "present")]
    pub farthest_m: Option<f64>,
}
