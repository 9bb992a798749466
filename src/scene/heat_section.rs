//! The thermal model's side of a scene: the `heat` section and the rocks' `thermal` properties,
//! checked with errors that name the file, the place and the fix, and turned into the
//! [`HeatPlugin`] of `rockcut_systems::heat`. The tools' material files are
//! [`crate::scene::tool_material`]. A scene without a `heat` section runs without the thermal
//! model. Fields and units: `scenes/README.md`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use rockcut_systems::heat::{
    HeatParameters, HeatPlugin, Partition, Thermal, ThermalInterval, ThermalSolid, TipMaterial,
    ToolThermal, SUBSTEP_FRACTION,
};
use rockcut_systems::stages::FrozenMechanics;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::{Simulation, Stage};

use crate::error::AppError;
use crate::physics::{
    parse_section, AppPhysics, SceneSection, SectionParser, StudyMetric, SummaryEntry,
};
use crate::run::csv_log::Logs;
use crate::run::heat_output::{
    record_temperatures, steady_heating_rates, HeatFigures, HeatSummary, TemperatureHistory,
};
use crate::run::horizon_output::{log_horizons, run_horizons, Horizons};
use crate::scene::specimen_slots::SpecimenSlots;
use crate::scene::supports_section::{select, SupportRegion};
use crate::scene::tool_material::{TipSpec, ToolMaterial};
use crate::scene::{
    ColorBy, NonNegative, Positive, SafetyFactor, SceneError, SceneFile, UnitFraction,
};
use crate::view::heat_view::add_temperature_view;
use crate::view::report_kit::ReportRun;

/// The thermal model's application side: the `heat` section, the temperature histories and
/// plots, and the summary's `heat` entry.
pub struct Heat;

impl AppPhysics for Heat {
    fn name(&self) -> &'static str {
        HeatSection::KEY
    }

    fn section(&self) -> Option<SectionParser> {
        Some(parse_section::<HeatSection>)
    }

    fn check(&self, file: &SceneFile) -> Result<(), SceneError> {
        check(file)
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        if let Some(heat) = heat_plugin(file, sim)? {
            sim.add_physics(heat);
        }
        let section = file.scene.section::<HeatSection>();
        if section.is_some_and(|h| h.mechanics == MechanicsSpec::Frozen) {
            sim.world.insert_resource(FrozenMechanics);
        }
        Ok(())
    }

    fn record(&self, file: &SceneFile, sim: &mut Simulation) {
        if file.scene.section::<HeatSection>().is_none() {
            return;
        }
        let interval = file.scene.output.force_interval;
        sim.world.insert_resource(TemperatureHistory::new(interval));
        sim.save_resource::<TemperatureHistory>();
        sim.schedule
            .add_systems(record_temperatures.in_set(Stage::Output));
    }

    fn logs<'w>(&self, world: &'w mut World) -> Logs<'w> {
        match world.get_resource_mut::<TemperatureHistory>() {
            Some(history) => history.into_inner().logs(),
            None => Vec::new(),
        }
    }

    fn series_files(&self, sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        let history = sim.world.get_resource::<TemperatureHistory>();
        history.map_or(Vec::new(), TemperatureHistory::plots)
    }

    /// The thermal horizon (`heat.horizon`): minutes of cutting after the simulated cut.
    fn completed(
        &self,
        file: &SceneFile,
        sim: &mut Simulation,
    ) -> Result<Vec<(String, Vec<u8>)>, AppError> {
        let spec = file
            .scene
            .section::<HeatSection>()
            .and_then(|h| h.horizon.as_ref());
        let rates = steady_heating_rates(sim);
        let Some(horizons) = run_horizons(file, spec, sim, &rates)? else {
            return Ok(Vec::new());
        };
        let files = horizons.files()?;
        sim.world.insert_resource(horizons);
        Ok(files)
    }

    fn log_at_end(&self, sim: &Simulation, rec: &rerun::RecordingStream) {
        if let Some(horizons) = sim.world.get_resource::<Horizons>() {
            let ambient = sim.world.resource::<HeatParameters>().ambient_c;
            log_horizons(rec, horizons, ambient);
        }
    }

    fn summary(&self, sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        HeatSummary::of(sim).map(|s| Arc::new(s) as _)
    }

    fn vtk_particle_fields(&self, sim: &Simulation) -> Vec<(&'static str, Vec<f64>)> {
        match sim.world.get::<Thermal>(sim.assembly()) {
            Some(thermal) => vec![("temperature", thermal.temperature.clone())],
            None => Vec::new(),
        }
    }

    /// The temperature of the nearest thermal node at each vertex.
    fn vtk_tool_fields(
        &self,
        tool: EntityRef,
        surface: &ToolSurface,
    ) -> Vec<(&'static str, Vec<f64>)> {
        let Some(thermal) = tool.get::<ToolThermal>() else {
            return Vec::new();
        };
        let vertices = surface.vertices.iter();
        let t = vertices.map(|&v| thermal.temperature[thermal.nearest_surface_node(v)]);
        vec![("temperature", t.collect())]
    }

    fn study_metrics(&self) -> Vec<StudyMetric> {
        vec![StudyMetric {
            name: "tool_peak_c",
            label: "peak tool temperature (C)",
            read: |s| Ok(s.entry::<HeatFigures>("heat")?.and_then(|h| h.tool_peak_c)),
        }]
    }

    fn log_to_rerun(&self, frame: &mut Schedule) {
        add_temperature_view(frame);
    }

    fn report(&self, run: &ReportRun) -> Result<String, AppError> {
        run.temperatures()
    }
}

impl SceneSection for HeatSection {
    const KEY: &'static str = "heat";
}

/// A rock's thermal properties (a material file's or an inline material's `thermal`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RockThermalSpec {
    /// The solid rock's conductivity (W/(m·K)).
    pub conductivity_w_per_m_k: Positive,
    /// J/(kg·K)
    pub specific_heat_j_per_kg_k: Positive,
    /// Multiplies every particle–particle conductance so that the packing conducts like the
    /// rock (set by `rockcut lab conductivity --target`); 1 leaves the contact laws as they are.
    #[serde(default = "unit")]
    pub conductivity_factor: Positive,
}

fn unit() -> Positive {
    Positive(1.0)
}

/// The scene's `heat` section.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeatSection {
    /// Temperature of rock and tools at t = 0 (°C).
    #[serde(default = "room")]
    pub initial_c: f64,
    /// Temperature of the air (°C).
    #[serde(default = "room")]
    pub ambient_c: f64,
    /// χ of eq (4): the part of the friction work turned into heat (0–1).
    #[serde(default = "unit_fraction")]
    pub chi: UnitFraction,
    #[serde(default)]
    pub partition: PartitionSpec,
    /// W/(m²·K); still air about 5–10, forced air 25–250.
    #[serde(default = "still_air")]
    pub rock_convection_w_per_m2_k: NonNegative,
    #[serde(default = "still_air")]
    pub tool_convection_w_per_m2_k: NonNegative,
    #[serde(default)]
    pub thermal_step: ThermalStepSpec,
    /// The longest conduction sub-step, as a fraction of the shortest relaxation time C/(ΣH +
    /// hA): 0.02 keeps the fastest mode's decay within about 1 %; a steady-state problem may
    /// take up to 0.5.
    #[serde(default = "substep_fraction")]
    pub substep_fraction: SubstepFraction,
    /// Particles held at a temperature throughout (fixed-temperature boundaries): each region
    /// as a support's.
    #[serde(default)]
    pub held: Vec<HeldTemperature>,
    /// `Frozen`: the particles stay where the packing left them and only the thermal problem
    /// advances (the mechanical stages are skipped), as in `rockcut lab conductivity`.
    #[serde(default)]
    pub mechanics: MechanicsSpec,
    /// Every tool of the scene, by name: its thermal material.
    pub tools: BTreeMap<String, ToolHeatSpec>,
    /// After the cut, each tool's thermal body continued alone for seconds to minutes of
    /// cutting (docs/heat.md, "The thermal horizon").
    #[serde(default)]
    pub horizon: Option<crate::run::horizon_output::HorizonSpec>,
}

fn room() -> f64 {
    20.0
}

fn unit_fraction() -> UnitFraction {
    UnitFraction(1.0)
}

fn still_air() -> NonNegative {
    NonNegative(10.0)
}

fn substep_fraction() -> SubstepFraction {
    SubstepFraction(SUBSTEP_FRACTION)
}

/// A conduction sub-step fraction: above 0, at most 0.5 (explicit Euler is stable below 1).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(try_from = "f64")]
pub struct SubstepFraction(pub f64);

impl TryFrom<f64> for SubstepFraction {
    type Error = String;
    fn try_from(v: f64) -> Result<Self, String> {
        if v > 0.0 && v <= 0.5 {
            Ok(Self(v))
        } else {
            Err(format!(
                "{v} is not a sub-step fraction: give a number above 0 and at most 0.5 (default 0.02)"
            ))
        }
    }
}

/// Particles held at a temperature: those of `region` (a support's region) at `temperature_c`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HeldTemperature {
    pub region: SupportRegion,
    /// °C
    pub temperature_c: f64,
}

/// Whether the mechanics run beside the heat.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
pub enum MechanicsSpec {
    #[default]
    Running,
    /// Only the thermal problem advances.
    Frozen,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
pub enum PartitionSpec {
    /// The tool takes e_tool/(e_tool + e_rock), e = √(kρc).
    #[default]
    Effusivity,
    /// The tool takes this fraction of the friction heat.
    ToolFraction(UnitFraction),
}

#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub enum ThermalStepSpec {
    /// N·Δt ≤ safety × the shortest relaxation time and ≤ accuracy × r_min / tool speed.
    Auto {
        safety: SafetyFactor,
        accuracy: SafetyFactor,
    },
    /// A thermal step every N mechanical steps.
    Every(u64),
}

impl Default for ThermalStepSpec {
    fn default() -> Self {
        Self::Auto {
            safety: SafetyFactor(0.5),
            accuracy: SafetyFactor(0.1),
        }
    }
}

/// One tool's thermal body.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolHeatSpec {
    /// Tool material file, relative to the scene file's folder.
    pub material: String,
    /// A second material for the part within `length` (m) of the body origin (a pick's tip).
    #[serde(default)]
    pub tip: Option<TipSpec>,
    /// Spacing of the thermal nodes (m); default the smallest particle diameter.
    #[serde(default)]
    pub node_spacing: Option<Positive>,
}

impl HeatSection {
    pub fn parameters(&self) -> HeatParameters {
        HeatParameters {
            initial_c: self.initial_c,
            ambient_c: self.ambient_c,
            chi: self.chi.0,
            partition: match self.partition {
                PartitionSpec::Effusivity => Partition::Effusivity,
                PartitionSpec::ToolFraction(f) => Partition::ToolFraction(f.0),
            },
            rock_convection: self.rock_convection_w_per_m2_k.0,
            tool_convection: self.tool_convection_w_per_m2_k.0,
            interval: match self.thermal_step {
                ThermalStepSpec::Auto { safety, accuracy } => ThermalInterval::Auto {
                    safety: safety.0,
                    accuracy: accuracy.0,
                },
                ThermalStepSpec::Every(n) => ThermalInterval::Every(n),
            },
            substep_fraction: self.substep_fraction.0,
        }
    }
}

/// Checks the scene's `heat` section against its materials and tools (when it has one).
fn check(file: &SceneFile) -> Result<(), SceneError> {
    let scene = &file.scene;
    let Some(heat) = scene.section::<HeatSection>() else {
        if scene.output.color_by == ColorBy::Temperature {
            return Err(file.error_at(
                "color_by",
                0,
                "color_by: Temperature needs a heat section; add heat: (...) or use color_by: Damage".into(),
            ));
        }
        return Ok(());
    };
    let at = |message: String| file.error_at("heat", 0, message);
    let held = heat.held.iter().enumerate();
    let held = held.map(|(k, h)| (h.temperature_c, format!("held[{k}].temperature_c")));
    let temperatures = [
        (heat.initial_c, "initial_c".into()),
        (heat.ambient_c, "ambient_c".into()),
    ];
    for (value, name) in temperatures.into_iter().chain(held) {
        if !(value.is_finite() && value > -273.15) {
            return Err(at(format!(
                "heat.{name} = {value} °C is below absolute zero or not a number; give a temperature such as 20"
            )));
        }
    }
    if heat.thermal_step == ThermalStepSpec::Every(0) {
        return Err(at(
            "heat.thermal_step: Every(0) never runs; give Every(N) with N ≥ 1, or leave it out for Auto".into(),
        ));
    }
    for (name, m) in &scene.materials {
        if m.thermal.is_none() {
            return Err(at(format!(
                "the scene has a heat section but material \"{name}\" has no thermal properties; add thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 800) to it (or to its material file)"
            )));
        }
    }
    for t in &scene.tools {
        if !heat.tools.contains_key(&t.name) {
            return Err(at(format!(
                "tool \"{}\" has no thermal body; add \"{}\": (material: \"materials/tools/wc_co.ron\") to heat.tools",
                t.name, t.name
            )));
        }
    }
    check_element_nodes(file, heat)?;
    if let Some(horizon) = &heat.horizon {
        crate::run::horizon_output::check(horizon).map_err(|e| at(format!("heat.horizon: {e}")))?;
    }
    if let Some(name) = crate::scene::unknown_tool(scene, heat.tools.keys()) {
        return Err(at(format!(
            "heat.tools names \"{name}\", which is not a tool of this scene; use one of the tools' names"
        )));
    }
    Ok(())
}

/// A tool of elements conducts through its elements: no other thermal node spacing.
fn check_element_nodes(file: &SceneFile, heat: &HeatSection) -> Result<(), SceneError> {
    for (name, spec) in &heat.tools {
        let diameter = crate::scene::element_tools::diameter(file, name);
        let (Some(d), Some(s)) = (diameter, spec.node_spacing) else {
            continue;
        };
        if s.0 != d {
            return Err(file.error_at_or(
                "node_spacing",
                "heat",
                format!(
                    "tool \"{name}\": its thermal nodes are its elements, but heat.tools.\"{name}\".node_spacing = {:e} m differs from the element diameter {d:e} m; remove node_spacing",
                    s.0
                ),
            ));
        }
    }
    Ok(())
}

/// The thermal model of a scene, for `sim` built from it; `None` without a `heat` section.
pub fn heat_plugin(file: &SceneFile, sim: &Simulation) -> Result<Option<HeatPlugin>, SceneError> {
    let Some(heat) = file.scene.section::<HeatSection>() else {
        return Ok(None);
    };
    let rock = file
        .scene
        .materials
        .values()
        .map(|m| {
            let t = m.thermal.expect("checked");
            ThermalSolid {
                density: m.density.0,
                conductivity: t.conductivity_w_per_m_k.0 * t.conductivity_factor.0,
                specific_heat: t.specific_heat_j_per_kg_k.0,
            }
        })
        .collect();
    let r_min = sim
        .particles()
        .radius
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let dir = file.path.parent().unwrap_or(Path::new("."));
    let mut tools = Vec::new();
    for (tool, facets, _) in sim.tools() {
        let spec = &heat.tools[&tool.name];
        let at = |message: String| file.error_at(&format!("\"{}\"", tool.name), 0, message);
        let load = |relative: &str| {
            let path: PathBuf = dir.join(relative);
            ToolMaterial::load(&path).map(|m| m.solid()).map_err(|e| {
                at(format!(
                    "tool \"{}\": thermal material {relative}: {e}",
                    tool.name
                ))
            })
        };
        let body = load(&spec.material)?;
        let tip = match &spec.tip {
            Some(t) => Some(TipMaterial {
                solid: load(&t.material)?,
                length: t.length.0,
            }),
            None => None,
        };
        // A tool of elements conducts through its elements: its nodes are their centres.
        let spacing = crate::scene::element_tools::diameter(file, &tool.name)
            .unwrap_or_else(|| spec.node_spacing.map_or(2.0 * r_min, |s| s.0));
        let thermal = ToolThermal::build(facets, spacing, body, tip, heat.initial_c)
            .map_err(|e| at(format!("tool \"{}\": {e}", tool.name)))?;
        tools.push(thermal);
    }
    Ok(Some(HeatPlugin {
        parameters: heat.parameters(),
        rock,
        tools,
        fixed: held_temperatures(file, heat, sim)?,
    }))
}

/// The particles the `held` regions hold and their temperatures, in the order listed; a
/// region that holds no particle, or a particle held at two temperatures, is refused.
fn held_temperatures(
    file: &SceneFile,
    heat: &HeatSection,
    sim: &Simulation,
) -> Result<Vec<(usize, f64)>, SceneError> {
    let slots = &sim.world.resource::<SpecimenSlots>().0;
    let mut held_at: Vec<Option<f64>> = vec![None; sim.particles().len()];
    let mut fixed = Vec::new();
    for (k, h) in heat.held.iter().enumerate() {
        let at = |m: String| file.error_at_or("held", "heat", format!("heat.held[{k}]: {m}"));
        let particles = select(&h.region, sim.particles(), slots);
        if particles.is_empty() {
            return Err(at("its region holds no particle; move or enlarge it (a Face's depth should be at least a particle diameter)".into()));
        }
        for i in particles.into_iter().map(|i| i as usize) {
            match held_at[i].replace(h.temperature_c) {
                Some(t) if t != h.temperature_c => {
                    return Err(at(format!("particle {i} is also held at {t} °C; a particle has one temperature: make the regions disjoint")))
                }
                Some(_) => {}
                None => fixed.push((i, h.temperature_c)),
            }
        }
    }
    Ok(fixed)
}
