//! Checkpoints: the state a simulation keeps between steps, as bytes, restored bit for bit.
//!
//! Each physics says, where it registers its components and resources, which of them are
//! *state* (they change as the run goes: particles, bonds, contact histories, tool poses,
//! temperatures, wear) and which are *rebuilt* from the scene identically on every build
//! (materials, parameters, entity orders). [`Simulation::checkpoint`] encodes the state;
//! [`Simulation::restore`] writes it back into a simulation built from the same scene, which then
//! steps exactly as the original would have. [`Simulation::unregistered_types`] lists what a
//! plugin forgot to declare, so that a test can keep the checkpoint complete.

use std::any::{type_name, TypeId};

use bevy_ecs::component::Mutable;
use bevy_ecs::prelude::*;
use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::Simulation;

/// Why a checkpoint could not be written or read back.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckpointError(pub String);

impl std::fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for CheckpointError {}

type Save = fn(&mut World) -> Result<Vec<u8>, CheckpointError>;
type Load = fn(&mut World, &[u8]) -> Result<(), CheckpointError>;

struct Section {
    name: &'static str,
    type_id: TypeId,
    save: Save,
    load: Load,
}

/// What a simulation saves in its checkpoints and what it rebuilds from its scene.
#[derive(Default)]
pub struct CheckpointRegistry {
    sections: Vec<Section>,
    rebuilt: Vec<TypeId>,
}

impl CheckpointRegistry {
    fn add<T: 'static>(&mut self, save: Save, load: Load) {
        let type_id = TypeId::of::<T>();
        if !self.sections.iter().any(|s| s.type_id == type_id) {
            self.sections.push(Section {
                name: type_name::<T>(),
                type_id,
                save,
                load,
            });
        }
    }

    fn declares(&self, type_id: TypeId) -> bool {
        self.rebuilt.contains(&type_id) || self.sections.iter().any(|s| s.type_id == type_id)
    }
}

fn encode<T: Serialize>(value: &T, name: &str) -> Result<Vec<u8>, CheckpointError> {
    postcard::to_stdvec(value).map_err(|e| CheckpointError(format!("cannot encode {name}: {e}")))
}

fn decode<T: DeserializeOwned>(bytes: &[u8], name: &str) -> Result<T, CheckpointError> {
    postcard::from_bytes(bytes).map_err(|e| {
        CheckpointError(format!(
            "the checkpoint's {name} does not decode ({e}): it was written by another version"
        ))
    })
}

/// Every entity holding `C`, in entity order, with its value.
fn save_component<C>(world: &mut World) -> Result<Vec<u8>, CheckpointError>
where
    C: Component + Serialize,
{
    let mut query = world.query::<(Entity, &C)>();
    let mut held: Vec<(Entity, &C)> = query.iter(world).collect();
    held.sort_by_key(|(e, _)| *e);
    let values: Vec<&C> = held.into_iter().map(|(_, c)| c).collect();
    encode(&values, type_name::<C>())
}

fn load_component<C>(world: &mut World, bytes: &[u8]) -> Result<(), CheckpointError>
where
    C: Component<Mutability = Mutable> + DeserializeOwned,
{
    let name = type_name::<C>();
    let values: Vec<C> = decode(bytes, name)?;
    let mut query = world.query::<(Entity, &mut C)>();
    let mut held: Vec<(Entity, Mut<C>)> = query.iter_mut(world).collect();
    if held.len() != values.len() {
        return Err(CheckpointError(format!(
            "the checkpoint holds {} {name}, the scene builds {}: it is not this scene's",
            values.len(),
            held.len()
        )));
    }
    held.sort_by_key(|(e, _)| *e);
    for ((_, mut c), v) in held.into_iter().zip(values) {
        *c = v;
    }
    Ok(())
}

fn save_resource<R>(world: &mut World) -> Result<Vec<u8>, CheckpointError>
where
    R: Resource + Serialize,
{
    encode(world.resource::<R>(), type_name::<R>())
}

fn load_resource<R>(world: &mut World, bytes: &[u8]) -> Result<(), CheckpointError>
where
    R: Resource + DeserializeOwned,
{
    let value: R = decode(bytes, type_name::<R>())?;
    world.insert_resource(value);
    Ok(())
}

impl Simulation {
    /// Declares the component `C` state, saved in checkpoints.
    pub fn save_component<C>(&mut self) -> &mut Self
    where
        C: Component<Mutability = Mutable> + Serialize + DeserializeOwned,
    {
        self.checkpoints
            .add::<C>(save_component::<C>, load_component::<C>);
        self
    }

    /// Declares the resource `R` state, saved in checkpoints.
    pub fn save_resource<R>(&mut self) -> &mut Self
    where
        R: Resource + Serialize + DeserializeOwned,
    {
        self.checkpoints
            .add::<R>(save_resource::<R>, load_resource::<R>);
        self
    }

    /// Declares the component or resource `T` rebuilt from the scene alike on every build, so
    /// not saved.
    pub fn rebuilt<T: 'static>(&mut self) -> &mut Self {
        self.checkpoints.rebuilt.push(TypeId::of::<T>());
        self
    }

    /// The state of every registered component and resource, encoded.
    pub fn checkpoint(&mut self) -> Result<Vec<u8>, CheckpointError> {
        let mut sections: Vec<(String, Vec<u8>)> = Vec::new();
        for s in &self.checkpoints.sections {
            sections.push((s.name.to_owned(), (s.save)(&mut self.world)?));
        }
        encode(&sections, "the checkpoint")
    }

    /// Writes a [`Simulation::checkpoint`] back into this simulation, which must have been
    /// built from the same scene: its state then is the saved one, bit for bit.
    pub fn restore(&mut self, bytes: &[u8]) -> Result<(), CheckpointError> {
        let sections: Vec<(String, Vec<u8>)> = decode(bytes, "section list")?;
        let expected: Vec<&str> = self.checkpoints.sections.iter().map(|s| s.name).collect();
        let found: Vec<&str> = sections.iter().map(|(n, _)| n.as_str()).collect();
        if expected != found {
            return Err(CheckpointError(format!(
                "the checkpoint holds the state of [{}], this scene builds [{}]: \
                 it was written for another scene or by another version",
                found.join(", "),
                expected.join(", ")
            )));
        }
        for (s, (_, bytes)) in self.checkpoints.sections.iter().zip(&sections) {
            (s.load)(&mut self.world, bytes)?;
        }
        Ok(())
    }

    /// Components and resources in the world that no physics declared as saved or rebuilt
    /// (bevy's own are left out): what a checkpoint would silently lose.
    pub fn unregistered_types(&self) -> Vec<String> {
        let components = self.world.components();
        let mut names: Vec<String> = self
            .world
            .archetypes()
            .iter()
            .flat_map(|a| a.components().iter().copied())
            .chain(self.world.iter_resources().map(|(id, _, _)| id))
            .filter_map(|id| components.get_info(id))
            .filter(|info| {
                info.type_id()
                    .is_some_and(|t| !self.checkpoints.declares(t))
            })
            .map(|info| info.name().to_string())
            .filter(|n| !n.starts_with("bevy_"))
            .collect();
        names.sort();
        names.dedup();
        names
    }
}
