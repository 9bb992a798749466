//! The `energy` section: the energy ledger of `rockcut_systems::energy` (where the tools' work
//! went), its `energy.csv` history and its summary entry. Absent: no ledger.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use rockcut_systems::energy::{EnergyLedger, EnergyPhysics, EnergyTerms};
use rockcut_systems::Simulation;

use crate::physics::{parse_section, AppPhysics, SceneSection, SectionParser, SummaryEntry};
use crate::scene::{Scene, SceneError, SceneFile};

/// The energy ledger's application side.
pub struct Energy;

impl AppPhysics for Energy {
    fn name(&self) -> &'static str {
        EnergySection::KEY
    }

    fn section(&self) -> Option<SectionParser> {
        Some(parse_section::<EnergySection>)
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        if let Some(energy) = energy_physics(&file.scene) {
            sim.add_physics(energy);
        }
        Ok(())
    }

    fn series_files(&self, sim: &Simulation) -> Vec<(String, Vec<u8>)> {
        energy_csv(sim).into_iter().collect()
    }

    fn summary(&self, sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        EnergySummary::of(sim).map(|s| Arc::new(s) as _)
    }
}

impl SceneSection for EnergySection {
    const KEY: &'static str = "energy";
}

/// The scene's `energy` section.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnergySection {
    /// Steps between samples (default: the output's force_interval).
    #[serde(default)]
    pub interval: Option<u64>,
}

/// The ledger plugin of a scene; `None` without an `energy` section.
pub fn energy_physics(scene: &Scene) -> Option<EnergyPhysics> {
    scene.section::<EnergySection>().map(|e| EnergyPhysics {
        interval: e.interval.unwrap_or(scene.output.force_interval).max(1),
    })
}

/// The CSV columns, in the order of [`row`].
const COLUMNS: [&str; 21] = [
    "t",
    "tool_work",
    "wall_work",
    "support_work",
    "gravity_work",
    "kinetic_translation",
    "kinetic_rotation",
    "strain_bonds",
    "strain_contacts",
    "strain_tools",
    "strain_walls",
    "friction_rock_rock",
    "friction_rock_tool",
    "friction_rock_wall",
    "dashpots",
    "global_damping",
    "broken_bonds",
    "fracture",
    "input",
    "stored_change",
    "balance_error",
];

fn row(s: &EnergyTerms, first: &EnergyTerms) -> [f64; 21] {
    [
        s.time_s,
        s.tool_work,
        s.wall_work,
        s.support_work,
        s.gravity_work,
        s.kinetic_translation,
        s.kinetic_rotation,
        s.strain_bonds,
        s.strain_contacts,
        s.strain_tools,
        s.strain_walls,
        s.friction_rock_rock,
        s.friction_rock_tool,
        s.friction_rock_wall,
        s.dashpots,
        s.global_damping,
        s.broken_bonds,
        s.fracture,
        s.input(),
        s.stored() - first.stored(),
        s.balance_error(first),
    ]
}

/// `energy.csv`: one row per sample (J; 2D per m of thickness); `None` without a ledger.
pub fn energy_csv(sim: &Simulation) -> Option<(String, Vec<u8>)> {
    let ledger = sim.world.get_resource::<EnergyLedger>()?;
    let first = ledger.samples.first().copied().unwrap_or_default();
    let mut out = csv::Writer::from_writer(Vec::new());
    out.write_record(COLUMNS).expect("in memory");
    for s in &ledger.samples {
        out.write_record(row(s, &first).iter().map(|v| format!("{v:.9e}")))
            .expect("in memory");
    }
    Some(("energy.csv".into(), out.into_inner().expect("in memory")))
}

/// What the summary says of the ledger: each term at the last sample, the balance error and
/// the shares of the input that each channel took.
#[derive(Clone, Debug, Serialize)]
pub struct EnergySummary {
    pub samples: usize,
    /// The terms at the last sample (J); stored energies are those of that state.
    pub terms: EnergyTerms,
    pub input_j: f64,
    pub stored_change_j: f64,
    pub dissipated_j: f64,
    /// input − stored change − dissipated (J).
    pub balance_error_j: f64,
    /// |balance error| over the larger of the input and the dissipated energy.
    pub balance_error_relative: f64,
    /// Global (Local/Viscous) damping's share of the input.
    pub global_damping_share: f64,
}

impl EnergySummary {
    pub fn of(sim: &Simulation) -> Option<Self> {
        let ledger = sim.world.get_resource::<EnergyLedger>()?;
        let first = ledger.samples.first().copied().unwrap_or_default();
        let last = ledger.samples.last().copied().unwrap_or_default();
        let input = last.input();
        Some(Self {
            samples: ledger.samples.len(),
            terms: last,
            input_j: input,
            stored_change_j: last.stored() - first.stored(),
            dissipated_j: last.dissipated(),
            balance_error_j: last.balance_error(&first),
            balance_error_relative: ledger.relative_error(),
            global_damping_share: if input > 0.0 {
                last.global_damping / input
            } else {
                0.0
            },
        })
    }
}
