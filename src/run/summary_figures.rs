//! The figures of a run's `summary.json` that other commands read back (the study's table),
//! read typed: each field is named as [`crate::run::RunSummary`] and its parts write it, so a
//! field renamed or dropped there makes the read fail with the field's name instead of leaving
//! a blank in the table. A figure the run could not give is `null` in the file (serde_json
//! writes a NaN as `null` too): it reads as `None`, but the field must be there.

use std::path::Path;

use serde::{Deserialize, Deserializer};

use crate::error::AppError;

/// What the study tabulates of one run.
#[derive(Clone, Debug, Deserialize)]
pub struct SummaryFigures {
    pub completed: bool,
    pub tools: Vec<ToolFigures>,
    #[serde(deserialize_with = "present")]
    pub specific_energy_j_per_m3: Option<f64>,
    /// Null without a `heat` section.
    #[serde(deserialize_with = "present")]
    pub heat: Option<HeatFigures>,
    /// Null without a `wear` section.
    #[serde(deserialize_with = "present")]
    pub wear: Option<WearFigures>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct ToolFigures {
    pub components: Vec<ComponentFigures>,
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
    pub p95_n: Option<f64>,
    #[serde(deserialize_with = "present")]
    pub lowpass_peak_n: Option<f64>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct HeatFigures {
    #[serde(deserialize_with = "present")]
    pub tool_peak_c: Option<f64>,
}

#[derive(Clone, Debug, Deserialize)]
pub struct WearFigures {
    #[serde(deserialize_with = "present")]
    pub worn_volume_m3: Option<f64>,
}

/// An `Option` field that must be in the file, `null` or not: serde takes a missing `Option`
/// for `None` unless the field has its own reader.
fn present<'de, D: Deserializer<'de>, T: Deserialize<'de>>(d: D) -> Result<Option<T>, D::Error> {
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

    const SUMMARY: &str = r#"{"completed": true, "specific_energy_j_per_m3": null, "heat": null,
        "wear": {"worn_volume_m3": 2e-9, "acceleration": 10.0},
        "tools": [{"name": "pick", "components": [{"component": "cutting", "run_mean_n": 5.0,
            "run_peak_n": 9.0, "steady": {"mean_n": 6.0, "mean_standard_error_n": null,
            "p95_n": 8.0, "lowpass_peak_n": 7.5}}]}]}"#;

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
        assert_eq!(s.wear.and_then(|w| w.worn_volume_m3), Some(2e-9));
        assert!(s.heat.is_none() && s.specific_energy_j_per_m3.is_none());
    }

    #[test]
    fn a_renamed_field_fails_the_read_with_its_name() {
        let renamed = SUMMARY.replace("\"run_mean_n\"", "\"mean_of_run_n\"");
        let e = serde_json::from_str::<SummaryFigures>(&renamed).unwrap_err();
        assert!(e.to_string().contains("run_mean_n"), "{e}");
    }
}
