//! Which particles are which specimen's, for the physics that hold regions of a specimen.

use std::ops::Range;

use bevy_ecs::prelude::Resource;

/// Each specimen's particle slots, inserted by `setup::with_physics` for the physics that find
/// the particles of a specimen's region (supports, heat's held temperatures).
#[derive(Resource, Clone, Debug)]
pub struct SpecimenSlots(pub Vec<Range<usize>>);
