//! A tool's `elements` field: the tool made of discrete elements (2D only), checked with errors
//! that name the file, the place and the fix, and turned into the `ElementToolPhysics` of
//! `rockcut_systems::tool_elements`. Fields and units: `scenes/README.md`.

use bevy_ecs::prelude::*;
use serde::Deserialize;

use rockcut_systems::params::Dimension;
use rockcut_systems::tool_elements::{ElementToolPhysics, ToolElements};
use rockcut_systems::Simulation;

use crate::physics::AppPhysics;
use crate::run::element_output::log_element_tools_to_rerun;
use crate::scene::{Positive, SceneError, SceneFile};
use crate::view::rerun_log::RerunSet;

/// The element tools' application side: asked for by a tool's `elements` field.
pub struct ElementTools;

impl AppPhysics for ElementTools {
    fn name(&self) -> &'static str {
        "elements"
    }

    fn check(&self, file: &SceneFile) -> Result<(), SceneError> {
        check(file)
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        if let Some(elements) = element_physics(file, sim)? {
            sim.add_physics(elements);
        }
        Ok(())
    }

    fn log_to_rerun(&self, frame: &mut Schedule) {
        frame.add_systems(log_element_tools_to_rerun.in_set(RerunSet::Draw));
    }
}

/// `elements: (diameter: d)`: the tool's section filled with discs of diameter d (m) on a
/// square lattice of spacing d; the rock touches the discs, wear removes them.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ElementsSpec {
    pub diameter: Positive,
}

/// The tools with elements, with their index in the scene and the occurrence of their
/// `elements` field in the file.
fn element_tools(file: &SceneFile) -> impl Iterator<Item = (usize, usize, ElementsSpec)> + '_ {
    file.scene
        .tools
        .iter()
        .enumerate()
        .filter_map(|(k, t)| t.elements.map(|e| (k, e)))
        .enumerate()
        .map(|(occurrence, (k, e))| (k, occurrence, e))
}

/// The element diameter of tool `name`, when it is made of elements (m): its thermal nodes'
/// spacing.
pub fn diameter(file: &SceneFile, name: &str) -> Option<f64> {
    let tool = file.scene.tools.iter().find(|t| t.name == name)?;
    tool.elements.map(|e| e.diameter.0)
}

/// Checks the tools' `elements`: 2D scenes only (the heat section checks that their thermal
/// nodes are their elements).
fn check(file: &SceneFile) -> Result<(), SceneError> {
    for (k, occurrence, _) in element_tools(file) {
        let name = &file.scene.tools[k].name;
        let at = |message: String| file.error_at("elements", occurrence, message);
        if file.scene.dimension != Dimension::D2 {
            return Err(at(format!(
                "tool \"{name}\": a tool of discrete elements is 2D only; remove elements (the 3D tool is its surface) or make the scene D2"
            )));
        }
    }
    Ok(())
}

/// The element tools of a scene, for `sim` built from it; `None` when no tool has elements.
pub fn element_physics(
    file: &SceneFile,
    sim: &Simulation,
) -> Result<Option<ElementToolPhysics>, SceneError> {
    let tools = sim.tools();
    let mut filled = Vec::new();
    for (k, occurrence, spec) in element_tools(file) {
        let (tool, facets, _) = tools[k];
        let elements = ToolElements::fill(facets, spec.diameter.0).map_err(|e| {
            file.error_at(
                "elements",
                occurrence,
                format!("tool \"{}\": {e}", tool.name),
            )
        })?;
        filled.push((k, elements));
    }
    Ok((!filled.is_empty()).then_some(ElementToolPhysics(filled)))
}
