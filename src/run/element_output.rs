//! Outputs of a tool made of discrete elements: the remaining elements with their wear depth
//! (`worn_<tool>_elements.csv`) and the elements in Rerun as 2D points coloured by wear depth
//! over diameter (the tool's line of the `wear` summary is `wear_summary`'s).

use bevy_ecs::prelude::*;

use rockcut_systems::tool_elements::ToolElements;
use rockcut_systems::tools::{Tool, ToolOrder};
use rockcut_systems::wear::ElementWear;
use rockcut_systems::Simulation;

use crate::csv_table::table_with_header;
use crate::view::rerun_log::{colormap, RerunLogger};

/// The element tool `name`'s elements and wear, when it is one with the wear model on.
pub fn element_wear<'a>(
    sim: &'a Simulation,
    name: &str,
) -> Option<(&'a ToolElements, &'a ElementWear)> {
    let &e = sim
        .world
        .resource::<ToolOrder>()
        .0
        .iter()
        .find(|&&e| sim.world.get::<Tool>(e).is_some_and(|t| t.name == name))?;
    Some((
        sim.world.get::<ToolElements>(e)?,
        sim.world.get::<ElementWear>(e)?,
    ))
}

/// `worn_<tool>_elements.csv` of element tool `name`: x, y, radius and wear depth of every
/// remaining element (body frame, m); `None` for a surface tool.
pub fn worn_elements_csv(sim: &Simulation, name: &str) -> Option<Vec<u8>> {
    let (elements, wear) = element_wear(sim, name)?;
    let rows = (elements.centres.iter())
        .zip(wear.depths(elements.diameter()))
        .map(|(x, depth)| (x.x, x.y, elements.radius, depth));
    let header = ["x_m", "y_m", "radius_m", "worn_depth_m"];
    Some(table_with_header(&header, rows))
}

/// A Rerun frame's drawing of every element tool's elements in the world as points
/// under `tools/<name>/elements`, coloured by wear depth over diameter (blue 0, red 1, where
/// an element goes) with the wear model on.
pub fn log_element_tools_to_rerun(
    mut logger: ResMut<RerunLogger>,
    tools: Query<(&Tool, &ToolElements, Option<&ElementWear>)>,
) {
    let rec = logger.rec.clone();
    for (tool, elements, wear) in &tools {
        let d = elements.diameter();
        let points = elements.centres.iter().map(|&c| {
            let x = tool.to_world(c);
            [x.x as f32, x.y as f32]
        });
        let colors: Vec<rerun::Color> = match wear {
            Some(w) => w.depths(d).map(|z| colormap(z / d)).collect(),
            None => vec![colormap(0.0); elements.centres.len()],
        };
        let result = rec.log(
            format!("tools/{}/elements", tool.name),
            &rerun::Points2D::new(points)
                .with_radii([elements.radius as f32])
                .with_colors(colors)
                .with_draw_order(32.0),
        );
        logger.check(result);
    }
}
