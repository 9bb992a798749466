//! The application side of each physics.
//!
//! A physics of the physics crate (`rockcut_systems`) is a plugin; here it is one
//! [`AppPhysics`]: its scene section (parsed and checked with the place of an error), the
//! plugin it builds, the histories and files it writes, its summary entry and its VTK and
//! Rerun contributions. A physics whose section is absent adds nothing. Adding one is a module
//! and a line in [`registry::REGISTRY`], which the scene, `ready`, the run and its summary loop
//! over.

use std::any::Any;
use std::fmt;
use std::path::Path;
use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::Serialize;

use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::Simulation;

use crate::error::AppError;
use crate::run::csv_log::Logs;
use crate::run::summary_figures::SummaryFigures;
use crate::scene::{SceneError, SceneFile};
use crate::view::report_kit::ReportRun;

pub mod registry;
pub mod rolling_resistance;
pub mod sections;

pub use sections::{SceneSection, Section};

/// Reads a top-level scene section from the scene's text (everything but the section blanked,
/// so that an error's line and column are those of the file).
pub type SectionParser = fn(&Path, &str) -> Result<Section, SceneError>;

/// The application side of one physics.
pub trait AppPhysics: Sync {
    /// Its name: its scene section's key where it has one, and its summary entry's key.
    fn name(&self) -> &'static str;

    /// The reader of its top-level scene section; `None` for a physics asked for elsewhere (in
    /// a material or a tool).
    fn section(&self) -> Option<SectionParser> {
        None
    }

    /// Checks what the scene asks of it against the rest of the scene (run by `check` and
    /// before every run).
    fn check(&self, _file: &SceneFile) -> Result<(), SceneError> {
        Ok(())
    }

    /// Adds its plugin to the simulation `ready` builds, where the scene asks for it.
    fn build(&self, _file: &SceneFile, _sim: &mut Simulation) -> Result<(), SceneError> {
        Ok(())
    }

    /// Adds the recorders of its histories to a run (saved in its checkpoints).
    fn record(&self, _file: &SceneFile, _sim: &mut Simulation) {}

    /// Its histories' files, appended as the run goes and read back on a resume.
    fn logs<'w>(&self, _world: &'w mut World) -> Logs<'w> {
        Vec::new()
    }

    /// Files written after a step of a run (snapshots at the physics' own interval).
    fn step_files(&self, _file: &SceneFile, _sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        Vec::new()
    }

    /// Files written at the end of a run, completed or interrupted.
    fn end_files(&self, _sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        Vec::new()
    }

    /// What it does at the end of a completed run, before the summary is written: the files it
    /// writes.
    fn completed(
        &self,
        _file: &SceneFile,
        _sim: &mut Simulation,
    ) -> Result<Vec<(String, Vec<u8>)>, AppError> {
        Ok(Vec::new())
    }

    /// Logs what it has at the end of a run to the Rerun stream, before it closes.
    fn log_at_end(&self, _sim: &Simulation, _rec: &rerun::RecordingStream) {}

    /// Files written whole at each flush of a run (plots, ledgers).
    fn series_files(&self, _sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        Vec::new()
    }

    /// Its entry in `summary.json`; `None` (no entry) when it is off.
    fn summary(&self, _sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        None
    }

    /// Its per-particle fields in the VTK frames: (name, one value per particle).
    fn vtk_particle_fields(&self, _sim: &Simulation) -> Vec<(&'static str, Vec<f64>)> {
        Vec::new()
    }

    /// Its fields on a tool's surface in the VTK frames: (name, one value per vertex).
    fn vtk_tool_fields(
        &self,
        _tool: EntityRef,
        _surface: &ToolSurface,
    ) -> Vec<(&'static str, Vec<f64>)> {
        Vec::new()
    }

    /// The results of a run that a study tabulates and plots for it.
    fn study_metrics(&self) -> Vec<StudyMetric> {
        Vec::new()
    }

    /// Its section of `rockcut report`, from the run folder's summary and files.
    fn report(&self, _run: &ReportRun) -> Result<String, AppError> {
        Ok(String::new())
    }

    /// Adds its systems to the Rerun frame of a run that streams (`view::rerun_log`): in
    /// `RerunSet::Style` to colour the core's drawing, in `RerunSet::Draw` for its own.
    fn log_to_rerun(&self, _frame: &mut Schedule) {}
}

/// A result of a run that a study tabulates and plots: its column, its axis label, and how it is
/// read from the run's summary (`None` where the run has no such result).
pub struct StudyMetric {
    pub name: &'static str,
    pub label: &'static str,
    pub read: fn(&SummaryFigures) -> Result<Option<f64>, AppError>,
}

/// The [`SectionParser`] of `T`.
pub fn parse_section<T: SceneSection>(path: &Path, text: &str) -> Result<Section, SceneError> {
    let value: T = crate::scene::parse_ron_under(path, text, T::KEY)?;
    Ok(Arc::new(value))
}

/// A physics' entry in the summary: serialised as JSON, read back typed with
/// [`SummaryEntries::get`].
pub trait SummaryEntry: Any + Send + Sync + fmt::Debug {
    fn json(&self) -> serde_json::Value;
    fn as_any(&self) -> &dyn Any;
}

impl<T: Serialize + Send + Sync + fmt::Debug + 'static> SummaryEntry for T {
    fn json(&self) -> serde_json::Value {
        serde_json::to_value(self).expect("summary entries serialise")
    }

    fn as_any(&self) -> &dyn Any {
        self
    }
}

/// The summary entries of the physics that are on, in registry order.
#[derive(Clone, Debug, Default)]
pub struct SummaryEntries(Vec<(&'static str, Arc<dyn SummaryEntry>)>);

impl SummaryEntries {
    /// `entries`: each physics' name and entry.
    pub fn new(entries: Vec<(&'static str, Arc<dyn SummaryEntry>)>) -> Self {
        Self(entries)
    }

    /// The entry of type `T`, where its physics is on.
    pub fn get<T: 'static>(&self) -> Option<&T> {
        self.0.iter().find_map(|(_, e)| e.as_any().downcast_ref())
    }
}

impl Serialize for SummaryEntries {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        use serde::ser::SerializeMap;
        let mut map = s.serialize_map(Some(self.0.len()))?;
        for (key, entry) in &self.0 {
            map.serialize_entry(key, &entry.json())?;
        }
        map.end()
    }
}
