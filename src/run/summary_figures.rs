//! The figures of a run's `summary.json` that other commands read back (the study's table and
//! the report), read typed: each field is named as [`crate::run::RunSummary`] and its parts write it, so a
//! field renamed or dropped there makes the read fail with the field's name instead of leaving
//! a blank in the table. A figure the run could not give is `null` in the file (serde_json
//! writes a NaN as `null` too): it reads as `None`, but the field must be there.

use std::path::Path;

use serde::de::DeserializeOwned;
use serde::{Deserialize, Deserializer};

use crate::error::AppError;

/// What the study tabulates and the report shows of one run.
#[derive(Clone, Debug, Deserialize)]
pub struct SummaryFigures {
    pub scene: String,
    pub scene_file: String,
    pub version: String,
    pub dimension: String,
    pub completed: bool,
    pub particles: u64,
    pub bonds_initial: u64,
    pub bonds_broken: u64,
    pub steps: u64,
    pub threads: u64,
    #[serde(deserialize_with = "present")]
    pub dt_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub simulated_time_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub wall_seconds: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub particle_steps_per_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub cutting_work_j: Option<f64>,
    pub tools: Vec<ToolFigures>,
    /// Absent without supports.
    #[serde(default)]
    pub supports: Vec<SupportFigures>,
    /// The scene's reference values; null without a `reference` section.
    #[serde(deserialize_with = "present")]
    pub reference: Option<crate::scene::Reference>,
    pub fragments: FragmentFigures,
    #[serde(deserialize_with = "present")]
    pub specific_energy_j_per_m3: Option<f64>,
    /// The rest of the summary, the physics' entries among it: each physics reads its own
    /// ([`SummaryFigures::entry`]).
    #[serde(flatten)]
    pub rest: serde_json::Map<String, serde_json::Value>,
}

/// One tool's forces ([`crate::run::output::ToolForceSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct ToolFigures {
    pub name: String,
    /// Null when the tool never touched the rock.
    #[serde(deserialize_with = "present")]
    pub engagement: Option<EngagementFigures>,
    pub components: Vec<ComponentFigures>,
    #[serde(deserialize_with = "present")]
    pub work_j: Option<f64>,
}

/// When and how the tool cut ([`crate::run::output::Engagement`]).
#[derive(Clone, Debug, Deserialize)]
pub struct EngagementFigures {
    pub rule: RuleFigures,
    #[serde(deserialize_with = "present")]
    pub first_contact_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub transient_travel_m: Option<f64>,
    /// Null when the run ended before the steady cut.
    #[serde(deserialize_with = "present")]
    pub steady_from_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub steady_to_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub steady_travel_m: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub speed_m_per_s: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub lowpass_cutoff_hz: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub mean_contacts: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub contact_fraction: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub longest_gap_m: Option<f64>,
}

/// The steady-cut rule ([`crate::run::steady_cut::SteadyRule`]).
#[derive(Clone, Debug, Deserialize)]
pub struct RuleFigures {
    #[serde(deserialize_with = "present")]
    pub lowpass_wavelength_m: Option<f64>,
}

/// One support's reaction ([`crate::scene::supports_section::SupportSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct SupportFigures {
    pub name: String,
    pub particles: u64,
    #[serde(deserialize_with = "present")]
    pub peak_force_n: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub work_j: Option<f64>,
}

/// One force component of a tool ([`crate::run::output::ComponentStats`]).
#[derive(Clone, Debug, Deserialize)]
pub struct ComponentFigures {
    pub component: String,
    #[serde(deserialize_with = "present")]
    pub run_mean_n: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub run_peak_n: Option<f64>,
    /// Null when the run ended before the steady cut.
    #[serde(deserialize_with = "present")]
    pub steady: Option<SteadyFigures>,
}

/// Over the steady cut ([`crate::run::steady_cut::ForceStats`]).
#[derive(Clone, Debug, Deserialize)]
pub struct SteadyFigures {
    #[serde(deserialize_with = "present")]
    pub mean_n: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub mean_standard_error_n: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub std_n: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub p95_n: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub lowpass_peak_n: Option<f64>,
    pub chip_cycles: u64,
}

/// Detached rock ([`crate::run::output::FragmentSummary`]).
#[derive(Clone, Debug, Deserialize)]
pub struct FragmentFigures {
    pub count: u64,
    pub size_histogram: [u64; 4],
    #[serde(deserialize_with = "present")]
    pub detached_rock_volume_m3: Option<f64>,
}

/// An `Option` field that must be in the file, `null` or not: serde takes a missing `Option`
/// for `None` unless the field has its own reader.
pub fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(
    d: D,
) -> Result<Option<T>, D::Error> {
    Option::<T>::deserialize(d)
}

impl SummaryFigures {
    /// The figures of `dir/summary.json`; `None` when the run wrote none.
    pub fn read(dir: &Path) -> Result<Option<Self>, AppError> {
        let path = dir.join("summary.json");
        let Ok(text) = std::fs::read_to_string(&path) else {
            return Ok(None);
        };
        serde_json::from_str(&text).map(Some).map_err(|e| {
            AppError(format!(
                "{}: {e}; was it written by another version of rockcut? Run the case again",
                path.display()
            ))
        })
    }

    /// The entry `key` of a physics, read as `T`; `None` where the run has none (its physics
    /// was off). A wrong shape is an error with the field's name.
    pub fn entry<T: DeserializeOwned>(&self, key: &str) -> Result<Option<T>, AppError> {
        let Some(value) = self.rest.get(key).filter(|v| !v.is_null()) else {
            return Ok(None);
        };
        T::deserialize(value)
            .map(Some)
            .map_err(|e| AppError(format!("summary.json: `{key}`: {e}; was it written by another version of rockcut? Run it again")))
    }

    /// Each tool's `name` component.
    pub fn components<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a ComponentFigures> {
        self.tools
            .iter()
            .flat_map(move |t| t.components.iter().filter(move |c| c.component == name))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SUMMARY: &str = r#"{"scene": "cut", "scene_file": "scenes/cut.ron", "version": "0.1.0",
        "dimension": "D2", "completed": true, "particles": 500, "bonds_initial": 1400,
        "bonds_broken": 30, "steps": 1000, "threads": 2, "dt_s": 1e-7, "simulated_time_s": 1e-4,
        "wall_seconds": 1.5, "particle_steps_per_s": 3.3e5, "cutting_work_j": 2.0,
        "specific_energy_j_per_m3": null, "heat": null, "reference": null,
        "wear": {"worn_volume_m3": 2e-9, "acceleration": 10.0, "max_depth_m": 1e-4, "tools": []},
        "fragments": {"count": 2, "size_histogram": [1, 1, 0, 0], "detached_rock_volume_m3": 1e-9},
        "energy": null,
        "supports": [{"name": "base", "particles": 40, "peak_force_n": 9.0, "work_j": 0.0}],
        "tools": [{"name": "pick", "work_j": 2.0,
            "engagement": {"rule": {"lowpass_wavelength_m": 2e-3}, "first_contact_s": 1e-5,
                "transient_travel_m": 1e-3, "steady_from_s": null, "steady_to_s": null,
                "steady_travel_m": null, "speed_m_per_s": null, "lowpass_cutoff_hz": null,
                "mean_contacts": null, "contact_fraction": null, "longest_gap_m": 0.0},
            "components": [{"component": "cutting", "run_mean_n": 5.0,
            "run_peak_n": 9.0, "steady": {"mean_n": 6.0, "mean_standard_error_n": null,
            "std_n": 1.0, "p95_n": 8.0, "lowpass_peak_n": 7.5, "chip_cycles": 3}}]}]}"#;

    #[test]
    fn a_summary_reads_with_its_nulls_as_none() {
        let s: SummaryFigures = serde_json::from_str(SUMMARY).unwrap();
        let cutting: Vec<_> = s.components("cutting").collect();
        assert_eq!(cutting.len(), 1);
        let steady = cutting[0].steady.as_ref().unwrap();
        assert_eq!(
            (steady.mean_n, steady.mean_standard_error_n),
            (Some(6.0), None)
        );
        assert!(s.entry::<serde_json::Value>("heat").unwrap().is_none());
        assert!(s.specific_energy_j_per_m3.is_none());
    }

    #[test]
    fn a_renamed_field_of_a_physics_entry_fails_its_read_with_its_name() {
        use crate::run::wear_summary::WearFigures;
        let renamed = SUMMARY.replace("\"worn_volume_m3\"", "\"renamed\"");
        let s: SummaryFigures = serde_json::from_str(&renamed).unwrap();
        let e = s.entry::<WearFigures>("wear").unwrap_err();
        assert!(e.to_string().contains("worn_volume_m3"), "{e}");
        let s: SummaryFigures = serde_json::from_str(SUMMARY).unwrap();
        let wear = s.entry::<WearFigures>("wear").unwrap().unwrap();
        assert_eq!(wear.worn_volume_m3, Some(2e-9));
    }

    #[test]
    fn a_renamed_field_fails_the_read_with_its_name() {
        // A figure of the study's table, one of the report's steady cut, one of its supports.
        for field in ["run_mean_n", "steady_from_s", "peak_force_n"] {
            let renamed = SUMMARY.replace(&format!("\"{field}\""), "\"renamed\"");
            let e = serde_json::from_str::<SummaryFigures>(&renamed).unwrap_err();
            assert!(e.to_string().contains(field), "{field}: {e}");
        }
    }
}
