//! Wear in the Rerun viewer: every worn tool's wear map under `tools/<name>/wear`, each vertex
//! coloured by its depth below the initial surface (blue 0 to red the deepest so far), its
//! deepest wear as `tools/<name>/max_depth_mm`, and its shape's version (the reshapes so far),
//! so that the core logs its mesh anew after each reshape.

use bevy_ecs::prelude::*;

use rockcut_systems::params::Dimension;
use rockcut_systems::tools::{Tool, ToolFacets};
use rockcut_systems::wear::ToolWear;

use crate::view::rerun_log::{colormap, RerunLogger, RerunSet};

/// Adds wear's system to a Rerun frame.
pub fn add_wear_view(frame: &mut Schedule) {
    frame.add_systems(log_wear_maps.in_set(RerunSet::Style));
}

/// A frame's wear maps: in 3D a copy of the tool's mesh in the world (hide the body to see
/// it), in 2D points at the outline's vertices. `deepest` is the deepest wear of any tool on
/// the frames so far (m), the top of the colour scale.
fn log_wear_maps(
    mut logger: ResMut<RerunLogger>,
    dim: Res<Dimension>,
    tools: Query<(Entity, &Tool, &ToolFacets, &ToolWear)>,
    mut deepest: Local<f64>,
) {
    *deepest = tools
        .iter()
        .map(|t| t.3.max_depth())
        .fold(*deepest, f64::max);
    let top = deepest.max(1e-30);
    let rec = logger.rec.clone();
    for (entity, tool, facets, wear) in &tools {
        logger.style.shapes.insert(entity, wear.counts.reshapes);
        let surface = &facets.surface;
        let path = format!("tools/{}", tool.name);
        let colors = wear.depth.iter().map(|&z| colormap(z / top));
        let world = surface.vertices.iter().map(|&v| tool.to_world(v));
        let map = match *dim {
            Dimension::D2 => {
                let spacing = surface
                    .shortest_edges()
                    .into_iter()
                    .fold(f64::INFINITY, f64::min);
                rec.log(
                    format!("{path}/wear"),
                    &rerun::Points2D::new(world.map(|x| [x.x as f32, x.y as f32]))
                        .with_colors(colors)
                        .with_radii([0.5 * spacing as f32])
                        .with_draw_order(32.0),
                )
            }
            Dimension::D3 => rec.log(
                format!("{path}/wear"),
                &rerun::Mesh3D::new(world.map(|x| x.as_vec3().to_array()))
                    .with_triangle_indices(surface.facets.iter().copied())
                    .with_vertex_colors(colors),
            ),
        };
        let result = map.and_then(|_| {
            rec.log(
                format!("{path}/max_depth_mm"),
                &rerun::Scalars::single(1e3 * wear.max_depth()),
            )
        });
        logger.check(result);
    }
}
