//! Rock material files (RON): a calibrated set of micro parameters, the packing they were
//! calibrated on, the laboratory specimens that measure them and, once measured, the macro
//! properties they give. Cutting scenes use them through `material_files`; `rockcut lab` and
//! `rockcut calibrate` read and write them. Fields and units: `scenes/materials/README.md`.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use rockcut_systems::packing::PackingKind;
use rockcut_systems::params::Dimension;

use crate::scene::{
    parse_ron, DampingSpec, MaterialSpec, NonNegative, PackingSpec, Positive, SceneError,
};

/// Sizes and loading of the virtual laboratory tests.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct LabSpec {
    /// UCS specimen: width of the 2D prism or diameter of the 3D cylinder (m).
    pub ucs_width: f64,
    /// UCS specimen height (m); 0 means twice the width (a 2:1 specimen).
    pub ucs_height: f64,
    /// Brazilian disc (2D) or cylinder (3D) diameter (m).
    pub brazilian_diameter: f64,
    /// Brazilian cylinder thickness in 3D (m); 0 means half the diameter. 2D is unit thickness.
    pub brazilian_thickness: f64,
    /// Axial strain rate imposed by the two platens (1/s); each platen moves at rate·height/2.
    pub strain_rate: f64,
    /// A UCS test ends once the load has fallen below this fraction of its peak.
    pub stop_fraction: f64,
    /// Specimens per test (packing seeds s, s+1, …); the properties are their means.
    pub specimens: usize,
    /// The time step as a fraction of the critical one, as a scene's `Auto(safety)`. E and ν do
    /// not depend on it; a specimen's strengths change with it as with its packing seed
    /// (docs/laboratory.md, "the time step").
    pub dt_safety: f64,
}

impl Default for LabSpec {
    fn default() -> Self {
        Self {
            ucs_width: 0.04,
            ucs_height: 0.0,
            brazilian_diameter: 0.04,
            brazilian_thickness: 0.0,
            strain_rate: 0.125,
            stop_fraction: 0.5,
            specimens: 1,
            dt_safety: 0.9,
        }
    }
}

impl LabSpec {
    pub fn ucs_height(&self) -> f64 {
        if self.ucs_height > 0.0 {
            self.ucs_height
        } else {
            2.0 * self.ucs_width
        }
    }

    pub fn brazilian_thickness(&self) -> f64 {
        if self.brazilian_thickness > 0.0 {
            self.brazilian_thickness
        } else {
            0.5 * self.brazilian_diameter
        }
    }

    fn check(&self) -> Result<(), String> {
        let positive = [
            ("ucs_width", self.ucs_width),
            ("brazilian_diameter", self.brazilian_diameter),
            ("strain_rate", self.strain_rate),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("lab.{name} = {v} must be a finite number above 0"));
            }
        }
        for (name, v) in [
            ("ucs_height", self.ucs_height),
            ("brazilian_thickness", self.brazilian_thickness),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "lab.{name} = {v} must be ≥ 0 (0 picks the default)"
                ));
            }
        }
        if self.specimens == 0 {
            return Err(
                "lab.specimens = 0: give at least 1 (3 to 5 average out the packing's scatter)"
                    .into(),
            );
        }
        if !(self.stop_fraction > 0.0 && self.stop_fraction < 1.0) {
            return Err(format!(
                "lab.stop_fraction = {} must lie in (0, 1); 0.5 is a sound choice",
                self.stop_fraction
            ));
        }
        if !(self.dt_safety > 0.0 && self.dt_safety <= 1.0) {
            return Err(format!(
                "lab.dt_safety = {} must lie in (0, 1]: the step is that fraction of the critical one (0.9 by default)",
                self.dt_safety
            ));
        }
        Ok(())
    }
}

/// Macro properties measured by the laboratory tests (SI).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MacroProperties {
    pub young_modulus_pa: f64,
    pub poisson_ratio: f64,
    pub compressive_strength_pa: f64,
    pub tensile_strength_pa: f64,
}

/// A rock material file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RockMaterial {
    pub name: String,
    pub dimension: Dimension,
    /// Micro parameters (paper section 6): density, kn, kt, Rn, Rt, friction.
    pub micro: MaterialSpec,
    /// The packing the micro parameters hold for (its radius range above all).
    pub packing: PackingSpec,
    #[serde(default = "crate::scene::default_bond_gap")]
    pub bond_gap: NonNegative,
    #[serde(default = "crate::scene::default_damping")]
    pub damping: DampingSpec,
    #[serde(default)]
    pub lab: LabSpec,
    /// What the laboratory tests gave for these micro parameters (written by `rockcut calibrate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured: Option<MacroProperties>,
    /// Thermal properties of the rock (needed by scenes with a `heat` section).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thermal: Option<crate::scene::heat_section::RockThermalSpec>,
}

/// A material file with its path and text, so that errors can point into it.
#[derive(Clone, Debug)]
pub struct MaterialFile {
    pub path: PathBuf,
    pub text: String,
    pub material: RockMaterial,
}

impl MaterialFile {
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        Self::parse(path, crate::scene::read_text(path, "material file")?)
    }

    pub fn parse(path: &Path, text: String) -> Result<Self, SceneError> {
        let material: RockMaterial = parse_ron(path, &text).map_err(|mut e| {
            if e.message.contains("found `Scene`") {
                e.message.push_str(
                    "; this is a scene file, and a material file is wanted here (scenes/materials/README.md)",
                );
            }
            e
        })?;
        let file = Self {
            path: path.to_owned(),
            text,
            material,
        };
        file.material
            .lab
            .check()
            .map_err(|m| crate::scene::error_at(&file.path, &file.text, "lab", 0, m))?;
        Ok(file)
    }

    /// The radius range the micro parameters were calibrated for (m).
    pub fn radius_range(&self) -> (f64, f64) {
        radius_range(&self.material.packing.0)
    }
}

/// (r_min, r_max) of a packing (m).
pub fn radius_range(packing: &PackingKind) -> (f64, f64) {
    match *packing {
        PackingKind::Random { r_min, r_max, .. } => (r_min, r_max),
        PackingKind::Regular { radius } => (radius, radius),
    }
}

/// The RON text of a material file: `header` as comment lines, then the material as `ron`
/// writes it (the fields' units are in scenes/materials/README.md and on the fields here).
pub fn to_ron(m: &RockMaterial, header: &str) -> String {
    let comment: String = header.lines().map(|l| format!("// {l}\n")).collect();
    let config = ron::ser::PrettyConfig::new().struct_names(true);
    let body = crate::scene::ron_options()
        .to_string_pretty(m, config)
        .expect("a material serialises: its fields are numbers, names and plain enums");
    format!("{comment}{body}\n")
}

/// Micro parameters with a positive check, for code that builds materials.
pub fn micro(density: f64, kn: f64, kt: f64, rn: f64, rt: f64, friction: f64) -> MaterialSpec {
    MaterialSpec {
        density: Positive(density),
        kn: Positive(kn),
        kt: NonNegative(kt),
        rn: Positive(rn),
        rt: Positive(rt),
        friction: NonNegative(friction),
        thermal: None,
        moments: None,
        restitution: None,
        bond_damping_ratio: None,
        fracture: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A material with every optional field set, as a person would write it.
    const FULL: &str = "RockMaterial(name: \"full\", dimension: D3,
        micro: (density: 2650.0, kn: 1.370048231978227e10, kt: 3.4e9, rn: 4.1e4, rt: 2.0e5,
                friction: 0.5, moments: (radius_ratio: 0.8, moment_contribution: 0.25),
                restitution: 0.3, bond_damping_ratio: 0.05, fracture: (energy: 40.0),
                thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 800.0)),
        packing: Random(r_min: 1.0e-3, r_max: 1.5e-3, seed: 4, solid_fraction: 0.62),
        bond_gap: 1.0, damping: Viscous(ratio: 0.1),
        lab: (ucs_width: 0.024, strain_rate: 0.25, specimens: 2, dt_safety: 0.7),
        measured: (young_modulus_pa: 1.86199e10, poisson_ratio: 0.2284,
                   compressive_strength_pa: 1.27376e8, tensile_strength_pa: 1.22133e7),
        thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 880.0,
                  conductivity_factor: 0.5393))";

    fn parse(text: String) -> RockMaterial {
        MaterialFile::parse(Path::new("full.ron"), text)
            .expect("parses")
            .material
    }

    /// What `to_ron` writes reads back to the same material, to the last bit: writing the
    /// material read back gives the same text, and the header stays as comments.
    #[test]
    fn a_written_material_reads_back_the_same() {
        let material = parse(FULL.to_owned());
        let text = to_ron(&material, "written by a test\nsecond line");
        assert!(text.starts_with("// written by a test\n// second line\nRockMaterial("));
        let again = parse(text.clone());
        assert_eq!(to_ron(&again, "written by a test\nsecond line"), text);
        assert_eq!(
            again.micro.kn.0.to_bits(),
            1.370048231978227e10f64.to_bits()
        );
        assert_eq!(again.micro.fracture.map(|f| f.energy.0), Some(40.0));
        assert_eq!(again.lab.dt_safety, 0.7);
        assert_eq!(
            again.damping,
            DampingSpec::Viscous {
                ratio: crate::scene::Fraction(0.1)
            }
        );
    }

    /// Fields left out stay out, and read back as their defaults.
    #[test]
    fn a_written_material_leaves_out_what_is_absent() {
        let minimal = "RockMaterial(name: \"m\", dimension: D2,
            micro: (density: 2650.0, kn: 1e10, kt: 2e9, rn: 4e4, rt: 4e4, friction: 0.5),
            packing: Random(r_min: 1e-3, r_max: 1.5e-3))";
        let text = to_ron(&parse(minimal.to_owned()), "");
        for absent in [
            "measured",
            "thermal",
            "moments",
            "fracture",
            "restitution",
            "solid_fraction",
            "None",
        ] {
            assert!(!text.contains(absent), "{absent} written:\n{text}");
        }
        assert_eq!(parse(text).lab, LabSpec::default());
    }
}
