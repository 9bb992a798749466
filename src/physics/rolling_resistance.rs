//! The `rolling_resistance` section: the linear rolling resistance of
//! `rockcut_systems::rolling_resistance` (T = −c·ω on every particle), its
//! `rolling_resistance.csv` history of the energy it dissipated, and its summary entry.
//! Absent: no rolling resistance.

use std::sync::Arc;

use bevy_ecs::prelude::*;
use serde::{Deserialize, Serialize};

use rockcut_systems::params::SimClock;
use rockcut_systems::rolling_resistance::{RollingDissipation, RollingResistance};
use rockcut_systems::{Simulation, Stage};

use crate::physics::{parse_section, AppPhysics, SceneSection, SectionParser, SummaryEntry};
use crate::run::csv_log::{header, CsvLog, Logs};
use crate::scene::{Positive, SceneError, SceneFile};

/// `rolling_resistance: (coefficient: c)`.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RollingResistanceSection {
    /// c (N·m·s; 2D N·s per m of thickness): the torque per unit of spin.
    pub coefficient: Positive,
}

impl SceneSection for RollingResistanceSection {
    const KEY: &'static str = "rolling_resistance";
}

/// The rolling resistance's application side.
pub struct Rolling;

impl AppPhysics for Rolling {
    fn name(&self) -> &'static str {
        RollingResistanceSection::KEY
    }

    fn section(&self) -> Option<SectionParser> {
        Some(parse_section::<RollingResistanceSection>)
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        if let Some(section) = file.scene.section::<RollingResistanceSection>() {
            sim.add_physics(RollingResistance {
                coefficient: section.coefficient.0,
            });
        }
        Ok(())
    }

    fn record(&self, file: &SceneFile, sim: &mut Simulation) {
        if file.scene.section::<RollingResistanceSection>().is_none() {
            return;
        }
        sim.world.insert_resource(RollingHistory {
            interval: file.scene.output.force_interval,
            rows: CsvLog::default(),
        });
        sim.save_resource::<RollingHistory>();
        sim.schedule
            .add_systems(record_rolling_dissipation.in_set(Stage::Output));
    }

    fn logs<'w>(&self, world: &'w mut World) -> Logs<'w> {
        let Some(history) = world.get_resource_mut::<RollingHistory>() else {
            return Vec::new();
        };
        let columns = header(&["t", "dissipated_j"]);
        let rows = &mut history.into_inner().rows;
        vec![("rolling_resistance.csv".into(), columns, rows)]
    }

    fn vtk_particle_fields(&self, sim: &Simulation) -> Vec<(&'static str, Vec<f64>)> {
        match sim.world.get::<RollingDissipation>(sim.assembly()) {
            Some(lost) => vec![("rolling_dissipation_j", lost.0.clone())],
            None => Vec::new(),
        }
    }

    fn summary(&self, sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        let lost = sim.world.get::<RollingDissipation>(sim.assembly())?;
        Some(Arc::new(RollingSummary {
            dissipated_j: lost.total(),
        }))
    }
}

/// The energy the rolling resistance has dissipated, sampled every `interval` steps: rows of
/// t (s) and the total (J).
#[derive(Resource, Clone, Debug, Serialize, Deserialize)]
pub struct RollingHistory {
    interval: u64,
    rows: CsvLog<2>,
}

/// Output stage: a row every `interval` steps.
fn record_rolling_dissipation(
    clock: Res<SimClock>,
    mut history: ResMut<RollingHistory>,
    assembly: Query<&RollingDissipation>,
) {
    if !clock.step.is_multiple_of(history.interval) {
        return;
    }
    for lost in &assembly {
        history.rows.push([clock.time, lost.total()]);
    }
}

/// The summary's `rolling_resistance` entry.
#[derive(Clone, Debug, Serialize)]
pub struct RollingSummary {
    /// Energy dissipated by the rolling resistance (J; 2D per m of thickness).
    pub dissipated_j: f64,
}
