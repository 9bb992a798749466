//! The wear model's side of a scene: the `wear` section, checked with errors that name the file,
//! the place and the fix, and turned into the [`WearPlugin`] of `rockcut_systems::wear`. The
//! tools' Archard data (constant, hardness against temperature) are in their material files,
//! [`crate::scene::tool_material`]. A scene without a `wear` section runs without wear. Fields
//! and units: `scenes/README.md`.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::Deserialize;

use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::wear::{ReshapeRule, ToolWear, ToolWearMaterials, WearParameters, WearPlugin};
use rockcut_systems::{Simulation, Stage};

use crate::error::AppError;
use crate::physics::{
    parse_section, AppPhysics, SceneSection, SectionParser, StudyMetric, SummaryEntry,
};
use crate::run::csv_log::Logs;
use crate::run::wear_output::{record_wear, worn_tool_files, WearHistory};
use crate::run::wear_summary::{WearFigures, WearSummary};
use crate::scene::heat_section::HeatSection;
use crate::view::report_kit::ReportRun;
use crate::view::wear_view::add_wear_view;

use crate::scene::tool_material::{TipSpec, ToolMaterial};
use crate::scene::{Positive, SceneError, SceneFile, UnitFraction};

/// The wear model's application side: the `wear` section, the wear histories, plots and worn
/// tools, and the summary's `wear` entry.
pub struct Wear;

impl AppPhysics for Wear {
    fn name(&self) -> &'static str {
        WearSection::KEY
    }

    fn section(&self) -> Option<SectionParser> {
        Some(parse_section::<WearSection>)
    }

    fn check(&self, file: &SceneFile) -> Result<(), SceneError> {
        check(file)
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        if let Some(wear) = wear_plugin(file, sim)? {
            sim.add_physics(wear);
        }
        Ok(())
    }

    fn record(&self, file: &SceneFile, sim: &mut Simulation) {
        if file.scene.section::<WearSection>().is_none() {
            return;
        }
        let interval = file.scene.output.force_interval;
        sim.world.insert_resource(WearHistory::new(interval));
        sim.save_resource::<WearHistory>();
        sim.schedule.add_systems(record_wear.in_set(Stage::Output));
    }

    fn logs<'w>(&self, world: &'w mut World) -> Logs<'w> {
        match world.get_resource_mut::<WearHistory>() {
            Some(history) => history.into_inner().logs(),
            None => Vec::new(),
        }
    }

    fn series_files(&self, sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        let history = sim.world.get_resource::<WearHistory>();
        history.map_or(Vec::new(), WearHistory::plots)
    }

    fn step_files(&self, file: &SceneFile, sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        let every = file
            .scene
            .section::<WearSection>()
            .and_then(|w| w.export_interval);
        let step = sim.clock().step;
        match every {
            Some(n) if step.is_multiple_of(n) => {
                worn_tool_files(sim, &format!("_{step:08}"), false)
            }
            _ => Vec::new(),
        }
    }

    fn end_files(&self, sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        worn_tool_files(sim, "", true)
    }

    fn summary(&self, sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        WearSummary::of(sim).map(|s| Arc::new(s) as _)
    }

    /// The wear depth at each vertex.
    fn vtk_tool_fields(
        &self,
        tool: EntityRef,
        _surface: &ToolSurface,
    ) -> Vec<(&'static str, Vec<f64>)> {
        match tool.get::<ToolWear>() {
            Some(wear) => vec![("wear_depth", wear.depth.clone())],
            None => Vec::new(),
        }
    }

    fn study_metrics(&self) -> Vec<StudyMetric> {
        vec![StudyMetric {
            name: "worn_volume_mm3",
            label: "worn volume (mm3)",
            read: |s| {
                let wear = s.entry::<WearFigures>("wear")?;
                Ok(wear.and_then(|w| w.worn_volume_m3).map(|v| v * 1e9))
            },
        }]
    }

    fn log_to_rerun(&self, frame: &mut Schedule) {
        add_wear_view(frame);
    }

    fn report(&self, run: &ReportRun) -> Result<String, AppError> {
        run.wear()
    }
}

impl SceneSection for WearSection {
    const KEY: &'static str = "wear";
}

/// The scene's `wear` section.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WearSection {
    /// S: every worn volume is multiplied by it, so that one simulated cut shows the wear of
    /// many (the paper's scaled wear constant). 1 is real time.
    #[serde(default = "unit")]
    pub acceleration: Positive,
    /// The longest tool edge (m) after refinement: wear is resolved on the surface's vertices.
    /// Default: the smallest particle radius.
    #[serde(default)]
    pub resolution_m: Option<Positive>,
    #[serde(default)]
    pub reshape: ReshapeSpec,
    /// Write the worn tool (STL and OBJ; 2D an OBJ polyline and a CSV) every this many steps,
    /// besides at the end.
    #[serde(default)]
    pub export_interval: Option<u64>,
    /// Each tool's wear material, by name; a tool left out takes its material (and tip) from
    /// the heat section.
    #[serde(default)]
    pub tools: BTreeMap<String, ToolWearSpec>,
}

fn unit() -> Positive {
    Positive(1.0)
}

/// When the worn volume is taken off the surface.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReshapeSpec {
    /// Every this many steps…
    #[serde(default = "default_interval")]
    pub interval: u64,
    /// …or when a vertex's pending recession passes this fraction of its shortest edge.
    #[serde(default = "default_trigger")]
    pub trigger: UnitFraction,
    /// The longest move of a vertex in one reshape, as a fraction of its shortest edge.
    #[serde(default = "default_cap")]
    pub cap: UnitFraction,
    /// The steepest slope of the worn surface against the initial one: worn volume spreads
    /// to the neighbours of a vertex that would sink deeper, so that craters stay wider than
    /// the particles that dig them.
    #[serde(default = "default_slope")]
    pub max_slope: Positive,
}

fn default_slope() -> Positive {
    Positive(0.5)
}

fn default_interval() -> u64 {
    100
}

fn default_trigger() -> UnitFraction {
    UnitFraction(0.1)
}

fn default_cap() -> UnitFraction {
    UnitFraction(0.25)
}

impl Default for ReshapeSpec {
    fn default() -> Self {
        Self {
            interval: default_interval(),
            trigger: default_trigger(),
            cap: default_cap(),
            max_slope: default_slope(),
        }
    }
}

/// One tool's wear materials (the same files as its thermal body's).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolWearSpec {
    /// Tool material file, relative to the scene file's folder; it needs `wear` data.
    pub material: String,
    #[serde(default)]
    pub tip: Option<TipSpec>,
}

/// Checks the scene's `wear` section against its tools (when it has one).
fn check(file: &SceneFile) -> Result<(), SceneError> {
    let scene = &file.scene;
    let Some(wear) = scene.section::<WearSection>() else {
        return Ok(());
    };
    let at = |message: String| file.error_at("wear", 0, message);
    let r = wear.reshape;
    if r.interval == 0 {
        return Err(at(
            "wear.reshape.interval = 0 never reshapes; give 1 or more steps (100 is a sound choice)"
                .into(),
        ));
    }
    if r.cap.0 == 0.0 || r.trigger.0 == 0.0 {
        return Err(at(
            "wear.reshape.cap and wear.reshape.trigger must be above 0 (0.25 and 0.1 are sound choices)"
                .into(),
        ));
    }
    if wear.export_interval == Some(0) {
        return Err(at(
            "wear.export_interval = 0 writes nothing; give a step count or leave it out".into(),
        ));
    }
    for t in &scene.tools {
        let from_heat = scene
            .section::<HeatSection>()
            .is_some_and(|h| h.tools.contains_key(&t.name));
        if !wear.tools.contains_key(&t.name) && !from_heat {
            return Err(at(format!(
                "tool \"{}\" has no wear material; add \"{}\": (material: \"materials/tools/wc_co.ron\") to wear.tools",
                t.name, t.name
            )));
        }
    }
    if let Some(name) = crate::scene::unknown_tool(scene, wear.tools.keys()) {
        return Err(at(format!(
            "wear.tools names \"{name}\", which is not a tool of this scene; use one of the tools' names"
        )));
    }
    Ok(())
}

/// The wear model of a scene, for `sim` built from it; `None` without a `wear` section.
pub fn wear_plugin(file: &SceneFile, sim: &Simulation) -> Result<Option<WearPlugin>, SceneError> {
    let Some(wear) = file.scene.section::<WearSection>() else {
        return Ok(None);
    };
    let dir = file.path.parent().unwrap_or(Path::new("."));
    let mut tools = Vec::new();
    for (tool, _, _) in sim.tools() {
        let name = &tool.name;
        let at = |message: String| file.error_at(&format!("\"{name}\""), 0, message);
        let (material, tip) = match (wear.tools.get(name), file.scene.section::<HeatSection>()) {
            (Some(spec), _) => (spec.material.clone(), spec.tip.clone()),
            (None, Some(heat)) => {
                let spec = &heat.tools[name];
                (spec.material.clone(), spec.tip.clone())
            }
            (None, None) => unreachable!("checked"),
        };
        let load = |relative: &str| {
            let path = dir.join(relative);
            let m = ToolMaterial::load(&path)
                .map_err(|e| at(format!("tool \"{name}\": wear material {relative}: {e}")))?;
            let data = m.wear.as_ref().ok_or_else(|| {
                at(format!(
                    "tool \"{name}\": {} has no wear data; add wear: (coefficient: 1.0e-4, hardness_hv: [(20.0, 1600.0)]) to it",
                    path.display()
                ))
            })?;
            data.material()
                .map_err(|e| at(format!("tool \"{name}\": {}: {e}", path.display())))
        };
        tools.push(ToolWearMaterials {
            body: load(&material)?,
            tip: match tip {
                Some(t) => Some((load(&t.material)?, t.length.0)),
                None => None,
            },
        });
    }
    let r_min = sim
        .particles()
        .radius
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let resolution = wear.resolution_m.map_or(r_min, |r| r.0);
    let plugin = WearPlugin {
        parameters: WearParameters {
            acceleration: wear.acceleration.0,
            reshape: ReshapeRule {
                interval: wear.reshape.interval,
                trigger_fraction: wear.reshape.trigger.0,
                cap_fraction: wear.reshape.cap.0,
                merge_length: 0.25 * resolution,
                max_slope: wear.reshape.max_slope.0,
            },
        },
        tools,
        resolution,
    };
    check_refinement(file, sim, &plugin, r_min)?;
    Ok(Some(plugin))
}

/// The most vertices a tool's refined surface may have: about 150 bytes each (surface, grid,
/// wear state and its copy at the start), so 2·10⁶ is 300 MB per tool.
const MAX_WEAR_VERTICES: f64 = 2.0e6;

/// Refuses a resolution that would refine a tool past [`MAX_WEAR_VERTICES`], before building it.
fn check_refinement(
    file: &SceneFile,
    sim: &Simulation,
    plugin: &WearPlugin,
    r_min: f64,
) -> Result<(), SceneError> {
    let estimates = plugin.refined_vertex_estimates(sim);
    for ((tool, _, _), estimate) in sim.tools().into_iter().zip(estimates) {
        let Some(vertices) = estimate.filter(|&n| n > MAX_WEAR_VERTICES) else {
            continue;
        };
        // Vertices go as h⁻¹ along a 2D outline and as h⁻² over a 3D surface.
        let power = file.scene.dimension.spatial_dims() as f64 - 1.0;
        let coarsest = plugin.resolution * (vertices / MAX_WEAR_VERTICES).powf(1.0 / power);
        return Err(file.error_at_or(
            "resolution_m",
            "wear",
            format!(
                "wear.resolution_m = {:.3e} m refines tool \"{}\" to about {vertices:.2e} vertices, past the \
                 {MAX_WEAR_VERTICES:.0e} a tool may have; give resolution_m of at least {coarsest:.2e} m \
                 (left out, it is the smallest particle radius, {r_min:.2e} m)",
                plugin.resolution, tool.name
            ),
        ));
    }
    Ok(())
}
