//! A tool material file (`scenes/materials/tools/`): the thermal properties the heat model
//! needs and the Archard data the wear model needs, and a tool's tip of another material. Both
//! the `heat` and the `wear` sections read them.

use std::path::Path;

use serde::Deserialize;

use rockcut_systems::heat::ThermalSolid;
use rockcut_systems::wear::{HardnessCurve, WearMaterial, PA_PER_HV};

use crate::scene::{parse_ron, read_text, Positive, SceneError};

/// A tool material file (`scenes/materials/tools/`).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ToolMaterial {
    pub name: String,
    /// kg/m³
    pub density: Positive,
    pub conductivity_w_per_m_k: Positive,
    pub specific_heat_j_per_kg_k: Positive,
    /// Archard wear data, needed when the scene has a `wear` section.
    #[serde(default)]
    pub wear: Option<WearData>,
}

impl ToolMaterial {
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        parse_ron(path, &read_text(path, "tool material file")?)
    }

    pub fn solid(&self) -> ThermalSolid {
        ThermalSolid {
            density: self.density.0,
            conductivity: self.conductivity_w_per_m_k.0,
            specific_heat: self.specific_heat_j_per_kg_k.0,
        }
    }
}

/// A tool material file's `wear` data.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WearData {
    /// Archard's dimensionless wear constant k (eq 5): about 1e-2–1e-1 for two-body abrasion,
    /// 1e-3–1e-2 three-body, 1e-7–1e-3 adhesive.
    pub coefficient: Positive,
    /// Vickers hardness against temperature: (°C, HV) in ascending temperature.
    pub hardness_hv: Vec<(f64, f64)>,
}

impl WearData {
    pub fn material(&self) -> Result<WearMaterial, String> {
        let points = self
            .hardness_hv
            .iter()
            .map(|&(t, hv)| (t, hv * PA_PER_HV))
            .collect();
        Ok(WearMaterial {
            coefficient: self.coefficient.0,
            hardness: HardnessCurve::new(points)?,
        })
    }
}

/// A tool's tip of another material: its material file and its length from the apex (m).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TipSpec {
    pub material: String,
    pub length: Positive,
}
