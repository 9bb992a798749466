//! A material's `fracture` entry: the softening bonds of `rockcut_systems::softening`, which
//! spend the rock's fracture energy before they break; its plugin and its summary entry.
//! Absent on every material: the paper's elastic-brittle bonds.

use std::sync::Arc;

use serde::{Deserialize, Serialize};

use rockcut_systems::softening::{BondSoftening, BondSofteningPhysics};
use rockcut_systems::Simulation;

use crate::physics::{AppPhysics, SummaryEntry};
use crate::scene::{Positive, Scene, SceneError, SceneFile};

/// The softening bonds' application side: asked for by a material's `fracture` entry.
pub struct Fracture;

impl AppPhysics for Fracture {
    fn name(&self) -> &'static str {
        "fracture"
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        if let Some(softening) = softening_physics(&file.scene) {
            sim.add_physics(softening);
        }
        Ok(())
    }

    fn summary(&self, sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        FractureSummary::of(sim).map(|s| Arc::new(s) as _)
    }
}

/// `fracture: (energy: G_f)` in a material's micro parameters.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FractureSpec {
    /// G_f (J/m²): the energy a bond spends per unit of its area after its peak,
    /// K_IC²/E from the rock's mode-I fracture toughness and Young's modulus (sandstone
    /// 10–100 J/m², granite 50–150 J/m²; docs/fracture.md).
    pub energy: Positive,
}

/// The softening plugin when a material has a `fracture` entry, with each material's G_f
/// (0 for the others, whose bonds stay brittle).
pub fn softening_physics(scene: &Scene) -> Option<BondSofteningPhysics> {
    let energies: Vec<Option<f64>> = scene
        .materials
        .values()
        .map(|m| m.fracture.map(|f| f.energy.0))
        .collect();
    energies
        .iter()
        .any(Option::is_some)
        .then(|| BondSofteningPhysics {
            fracture_energy: energies.iter().map(|g| g.unwrap_or(0.0)).collect(),
        })
}

/// What the summary says of the softening bonds.
#[derive(Clone, Debug, Serialize)]
pub struct FractureSummary {
    /// Fracture energy spent by all bonds (J; 2D per m of thickness).
    pub spent_j: f64,
    /// Bonds past their peak: softening now or broken after softening.
    pub softened_bonds: usize,
    /// Of those, the ones still holding (0 < D < 1).
    pub softening_now: usize,
}

impl FractureSummary {
    pub fn of(sim: &Simulation) -> Option<Self> {
        let softening = sim.world.get::<BondSoftening>(sim.assembly())?;
        let bonds = &sim.bonds().list;
        let softening_now = softening
            .bonds
            .iter()
            .zip(bonds)
            .filter(|(s, b)| b.intact && s.reached_ratio > 1.0)
            .count();
        Some(Self {
            spent_j: softening.spent(),
            softened_bonds: softening.softened_count(),
            softening_now,
        })
    }
}
