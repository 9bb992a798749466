//! The physics sections of a scene, kept by type: `Scene` holds them without knowing which
//! physics there are.

use std::any::Any;
use std::fmt;
use std::sync::Arc;

use serde::de::DeserializeOwned;

/// A scene section of one physics, typed by its [`SceneSection`].
pub type Section = Arc<dyn Any + Send + Sync>;

/// A top-level scene section: its key and its RON schema.
pub trait SceneSection: DeserializeOwned + Send + Sync + 'static {
    const KEY: &'static str;
}

/// The physics sections a scene has, by key.
#[derive(Clone, Default)]
pub struct Sections(Vec<(&'static str, Section)>);

impl Sections {
    pub fn get<T: SceneSection>(&self) -> Option<&T> {
        let (_, s) = self.0.iter().find(|(k, _)| *k == T::KEY)?;
        s.downcast_ref()
    }

    /// Sets (or replaces) section `T`.
    pub fn insert<T: SceneSection>(&mut self, section: T) {
        self.remove::<T>();
        self.0.push((T::KEY, Arc::new(section)));
    }

    pub fn remove<T: SceneSection>(&mut self) {
        self.0.retain(|(k, _)| *k != T::KEY);
    }

    /// The keys of the sections the scene has, in registry order.
    pub fn keys(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.0.iter().map(|(k, _)| *k)
    }

    /// Adds a section read by the physics of `key`.
    pub fn push(&mut self, key: &'static str, section: Section) {
        self.0.push((key, section));
    }
}

impl fmt::Debug for Sections {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list()
            .entries(self.0.iter().map(|(k, _)| k))
            .finish()
    }
}
