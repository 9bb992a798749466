//! Reading a scene file: its text (with any `--set` applied), the core scene and each
//! physics' section, then every check that needs no packing.

use std::path::Path;

use crate::physics::registry::section_keys;
use crate::scene::edit::Setting;
use crate::scene::{parse_ron, read_text, Scene, SceneError, SceneFile};

impl SceneFile {
    /// Reads, parses and checks a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        Self::load_with(path, &[])
    }

    /// Reads a scene file with `settings` applied to its text (`rockcut run --set`).
    pub fn load_with(path: &Path, settings: &[Setting]) -> Result<Self, SceneError> {
        let text = read_text(path, "scene file")?;
        let text =
            crate::scene::edit::apply_all(&text, settings).map_err(|message| SceneError {
                file: path.to_owned(),
                line: 0,
                column: 0,
                message,
            })?;
        Self::parse(path, text)
    }

    pub fn parse(path: &Path, text: String) -> Result<Self, SceneError> {
        let (core, sections) = crate::physics::registry::split_sections(path, &text)?;
        let mut scene: Scene = parse_ron(path, &core).map_err(with_physics_sections)?;
        scene.sections = sections;
        let mut file = Self {
            path: path.to_owned(),
            text,
            scene,
            warnings: Vec::new(),
        };
        file.include_material_files()?;
        file.read_packing_files()?;
        file.check_references()?;
        crate::scene::checks::check_values(&file)?;
        crate::physics::registry::check_all(&file)?;
        Ok(file)
    }
}

/// An unknown top-level field's error, with the physics sections a scene may also have.
fn with_physics_sections(mut e: SceneError) -> SceneError {
    if e.message.contains("in `Scene`, expected one of") {
        let keys: Vec<String> = section_keys().map(|k| format!("`{k}`")).collect();
        let at = e.message.find(" instead;").unwrap_or(e.message.len());
        e.message
            .insert_str(at, &format!(" (or a physics section: {})", keys.join(", ")));
    }
    e
}
