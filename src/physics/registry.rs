//! The physics the application knows, and what loops over them: reading a scene's sections,
//! checking and building them, and collecting their summary entries.

use std::path::Path;

use rockcut_systems::Simulation;

use crate::physics::sections::Sections;
use crate::physics::{AppPhysics, SummaryEntries};
use crate::scene::{SceneError, SceneFile};

/// The physics the application knows, in the order their plugins are added.
pub const REGISTRY: &[&dyn AppPhysics] = &[
    &crate::scene::supports_section::Supports,
    &crate::scene::fracture_section::Fracture,
    &crate::scene::energy_section::Energy,
    &crate::scene::element_tools::ElementTools,
    &crate::scene::heat_section::Heat,
    &crate::scene::wear_section::Wear,
    &crate::physics::rolling_resistance::Rolling,
];

/// The keys of the registry's top-level scene sections.
pub fn section_keys() -> impl Iterator<Item = &'static str> {
    let with_section = REGISTRY.iter().filter(|p| p.section().is_some());
    with_section.map(|p| p.name())
}

/// Splits a scene's text into the core scene's (every physics section blanked) and the
/// physics sections, each read by its physics. Blanking keeps every line and column, so that
/// both name the file's places.
pub fn split_sections(path: &Path, text: &str) -> Result<(String, Sections), SceneError> {
    let Ok(fields) = crate::scene::edit::top_level_fields(text) else {
        // Not valid RON: the core parse says where.
        return Ok((text.to_owned(), Sections::default()));
    };
    let mut core = text.to_owned();
    let mut sections = Sections::default();
    for physics in REGISTRY {
        let Some(parse) = physics.section() else {
            continue;
        };
        for (k, field) in fields
            .iter()
            .filter(|f| f.key == physics.name())
            .enumerate()
        {
            if k > 0 {
                let message = format!("`{}` is given twice; keep one", field.key);
                return Err(crate::scene::error_at(path, text, &field.key, k, message));
            }
            let only_value = blanked(text, |i| !field.value.contains(&i));
            sections.push(physics.name(), parse(path, &only_value)?);
            core = blanked(&core, |i| field.whole.contains(&i));
        }
    }
    Ok((core, sections))
}

/// `text` with every character a space (line ends kept) where `blank(byte offset)` holds.
fn blanked(text: &str, blank: impl Fn(usize) -> bool) -> String {
    let kept = |(i, c): (usize, char)| if c == '\n' || !blank(i) { c } else { ' ' };
    text.char_indices().map(kept).collect()
}

/// Runs every physics' scene checks.
pub fn check_all(file: &SceneFile) -> Result<(), SceneError> {
    REGISTRY.iter().try_for_each(|p| p.check(file))
}

/// Builds every physics the scene asks for onto `sim`.
pub fn build_all(file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
    REGISTRY.iter().try_for_each(|p| p.build(file, sim))
}

/// Every physics' summary entry, in registry order.
pub fn summaries(sim: &Simulation) -> SummaryEntries {
    let entries = REGISTRY
        .iter()
        .filter_map(|p| Some((p.name(), p.summary(sim)?)));
    SummaryEntries::new(entries.collect())
}
