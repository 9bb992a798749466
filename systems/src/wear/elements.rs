//! Wear of a tool made of discrete elements (paper section 5): Archard's law accumulated per
//! element, and "the tool shape is changed eliminating particles if the accumulated wear
//! exceeds the particle diameter".
//!
//! Wear stage, every step: each sliding contact of the step wears its element by
//! ΔV = S·(k/H(T))·|F_n|·|v_T|·Δt (m² per m of thickness, as [`super::accumulate_wear`]), H at
//! the temperature of the element's thermal node (the element is its node) or the room
//! temperature without the thermal model. The element's wear depth is its worn area over the
//! width of its worn face, the diameter d: w = ΔV/d summed.
//!
//! Reshape stage, every step: every element whose wear depth exceeds d is removed, with its
//! thermal node (its heat above the initial temperature to the ledger's worn-away heat), and
//! its area π·d²/4 is counted as removed. The remaining elements keep their order; contacts and
//! heat see the new set from the next step. The worn area an element gathers (d² when it goes)
//! is more than its area: the rule measures wear by depth, not by volume.

use bevy_ecs::prelude::*;

use super::{ToolWearMaterials, WearParameters, ROOM_C};
use crate::heat::{HeatLedger, HeatParameters, ToolThermal};
use crate::params::SimClock;
use crate::tool_elements::{ElementContacts, ToolElements};
use crate::tools::ToolContacts;

/// The wear state of a tool made of elements, a component on its entity. Areas are m² per m
/// of thickness.
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ElementWear {
    pub materials: ToolWearMaterials,
    /// Worn area gathered by each remaining element, in the elements' order.
    pub worn: Vec<f64>,
    /// Total area worn since the start.
    pub worn_volume: f64,
    /// Area of the elements removed (π·d²/4 each).
    pub removed_volume: f64,
    pub elements_removed: usize,
}

impl ElementWear {
    pub fn new(materials: ToolWearMaterials, elements: &ToolElements) -> Self {
        Self {
            materials,
            worn: vec![0.0; elements.centres.len()],
            worn_volume: 0.0,
            removed_volume: 0.0,
            elements_removed: 0,
        }
    }

    /// Wear depth of each remaining element, worn area over diameter (m).
    pub fn depths(&self, diameter: f64) -> impl Iterator<Item = f64> + '_ {
        self.worn.iter().map(move |w| w / diameter)
    }

    /// The deepest wear of a remaining element (m).
    pub fn max_depth(&self, diameter: f64) -> f64 {
        self.depths(diameter).fold(0.0, f64::max)
    }
}

/// Wear stage: the worn area of every sliding contact of the step, onto its element.
pub fn accumulate_element_wear(
    clock: Res<SimClock>,
    params: Res<WearParameters>,
    mut tools: Query<(
        &ToolElements,
        &ToolContacts,
        &mut ElementWear,
        Option<&ToolThermal>,
    )>,
) {
    for (elements, contacts, mut wear, thermal) in &mut tools {
        for rec in contacts.records.iter().filter(|r| r.record.sliding) {
            let e = rec.touch.facet as usize;
            let t_c = thermal.map_or(ROOM_C, |b| b.temperature[e]);
            let slip = rec.record.slip_velocity.length() * clock.dt;
            let volume = params.acceleration
                * wear.materials.at(elements.centres[e]).volume_per_work(t_c)
                * rec.record.normal_force.abs()
                * slip;
            wear.worn_volume += volume;
            wear.worn[e] += volume;
        }
    }
}

/// Reshape stage: removes the elements worn deeper than their diameter, with their thermal
/// nodes and contact pairs. The last elements of a tool are never removed (the tool would
/// vanish); their wear keeps accumulating.
pub fn remove_worn_elements(
    heat: Option<Res<HeatParameters>>,
    mut ledger: Option<ResMut<HeatLedger>>,
    mut tools: Query<(
        &mut ToolElements,
        &mut ElementContacts,
        &mut ElementWear,
        Option<&mut ToolThermal>,
    )>,
) {
    for (mut elements, mut contacts, mut wear, thermal) in &mut tools {
        let d = elements.diameter();
        let remove: Vec<bool> = wear.depths(d).map(|w| w > d).collect();
        let removed = remove.iter().filter(|&&r| r).count();
        if removed == 0 || removed == remove.len() {
            continue;
        }
        let renumber = elements.remove(&remove);
        contacts.renumber(&renumber);
        let mut k = 0;
        wear.worn.retain(|_| {
            k += 1;
            !remove[k - 1]
        });
        wear.elements_removed += removed;
        wear.removed_volume += removed as f64 * std::f64::consts::PI * d * d / 4.0;
        if let Some(mut body) = thermal {
            let reference = heat.as_ref().map_or(ROOM_C, |h| h.initial_c);
            let heat_j = body.remove_nodes(&remove, reference);
            if let Some(ledger) = ledger.as_mut() {
                ledger.worn_away_j += heat_j;
            }
        }
    }
}
