//! The thermal model in the Rerun viewer: with `color_by: Temperature` the particles take their
//! temperatures' colours, every heated tool is coloured by its surface nodes' temperatures on
//! the same scale (each 3D mesh vertex and each 2D outline segment by its nearest surface node),
//! its peak temperature is logged as `tools/<name>/peak_temperature_c`, and in 2D its thermal
//! nodes are drawn as points under `tools/<name>/temperature`.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::DVec3;

use rockcut_systems::heat::{HeatParameters, Thermal, ToolThermal};
use rockcut_systems::params::Dimension;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets};

use crate::scene::ColorBy;
use crate::view::rerun_log::{colormap, RerunLogger, RerunSet};

/// Adds the thermal model's system to a Rerun frame.
pub fn add_temperature_view(frame: &mut Schedule) {
    frame.add_systems(color_by_temperature.in_set(RerunSet::Style));
}

/// The temperature colour scale: `lo` (blue) to `hi` (red), °C.
#[derive(Clone, Copy, Debug)]
struct TemperatureScale {
    lo: f64,
    hi: f64,
}

impl TemperatureScale {
    fn color(&self, t: f64) -> rerun::Color {
        colormap((t - self.lo) / (self.hi - self.lo).max(1e-9))
    }
}

/// What the colouring keeps from frame to frame.
#[derive(Default)]
struct TemperatureColors {
    /// The highest temperature (°C) of rock and tools on the frames logged so far: the top of
    /// the scale, which starts at the heat section's `initial_c`, so that a colour means the
    /// same temperature on every frame.
    hottest_c: Option<f64>,
    /// For each tool, the points (body frame) it was last coloured at and the surface node
    /// nearest each, found anew when its surface changes.
    nodes: HashMap<Entity, (Vec<DVec3>, Vec<usize>)>,
}

impl TemperatureColors {
    /// This frame's scale, after raising the running maximum to the hottest particle or tool
    /// node now.
    fn scale<'a>(
        &mut self,
        lo: f64,
        rock: Option<&Thermal>,
        tools: impl Iterator<Item = &'a ToolThermal>,
    ) -> TemperatureScale {
        let now = rock
            .into_iter()
            .flat_map(|t| t.temperature.iter())
            .chain(tools.flat_map(|t| t.temperature.iter()))
            .copied()
            .filter(|t| t.is_finite())
            .fold(lo, f64::max);
        let hi = self.hottest_c.map_or(now, |h| h.max(now));
        self.hottest_c = Some(hi);
        TemperatureScale { lo, hi }
    }

    /// The colour of each of `points` (body frame) of a tool: its nearest surface node's.
    fn tool_colors(
        &mut self,
        tool: Entity,
        thermal: &ToolThermal,
        scale: TemperatureScale,
        points: Vec<DVec3>,
    ) -> Vec<rerun::Color> {
        let (at, nodes) = self.nodes.entry(tool).or_default();
        if *at != points {
            *nodes = points
                .iter()
                .map(|&p| thermal.nearest_surface_node(p))
                .collect();
            *at = points;
        }
        nodes
            .iter()
            .map(|&n| scale.color(thermal.temperature[n]))
            .collect()
    }
}

/// The points of a tool's surface that take a colour: its vertices in 3D, the midpoints of its
/// outline's segments in 2D.
fn colored_points(dim: Dimension, surface: &ToolSurface) -> Vec<DVec3> {
    match dim {
        Dimension::D3 => surface.vertices.clone(),
        Dimension::D2 => surface
            .facets
            .iter()
            .map(|f| 0.5 * (surface.vertices[f[0] as usize] + surface.vertices[f[1] as usize]))
            .collect(),
    }
}

/// A frame's style: the particles' and the heated tools' temperature colours, each tool's peak
/// temperature and, in 2D, its thermal nodes.
fn color_by_temperature(
    mut logger: ResMut<RerunLogger>,
    dim: Res<Dimension>,
    heat: Option<Res<HeatParameters>>,
    rock: Query<&Thermal>,
    tools: Query<(Entity, &Tool, &ToolFacets, &ToolThermal)>,
    mut colors: Local<TemperatureColors>,
) {
    let Some(heat) = heat else { return };
    let rock = rock.iter().next();
    let scale = colors.scale(heat.initial_c, rock, tools.iter().map(|t| t.3));
    if let (ColorBy::Temperature, Some(rock)) = (logger.color_by, rock) {
        let particles = rock.temperature.iter().map(|&t| scale.color(t)).collect();
        logger.style.particles = Some(particles);
    }
    let rec = logger.rec.clone();
    for (entity, tool, facets, thermal) in &tools {
        let points = colored_points(*dim, &facets.surface);
        let tool_colors = colors.tool_colors(entity, thermal, scale, points);
        logger.style.tools.insert(entity, tool_colors);
        let path = format!("tools/{}", tool.name);
        let (peak, _) = thermal.peak_and_mean();
        let result = rec.log(
            format!("{path}/peak_temperature_c"),
            &rerun::Scalars::single(peak),
        );
        logger.check(result);
        if *dim == Dimension::D2 {
            let nodes = thermal
                .nodes
                .iter()
                .map(|&v| tool.to_world(v))
                .map(|x| [x.x as f32, x.y as f32]);
            let result = rec.log(
                format!("{path}/temperature"),
                &rerun::Points2D::new(nodes)
                    .with_radii([0.5 * thermal.spacing as f32])
                    .with_colors(thermal.temperature.iter().map(|&t| scale.color(t))),
            );
            logger.check(result);
        }
    }
}
