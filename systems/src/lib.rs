//! rockcut-systems: the physics of rockcut as ECS components and systems.
//!
//! The crate knows nothing of files, command lines or viewers. A [`Simulation`] holds a bevy
//! [`World`](bevy_ecs::world::World) with one granular assembly entity (components
//! [`Particles`](particles::Particles), [`Bonds`](bonds::Bonds),
//! [`Contacts`](contacts::Contacts), [`NeighbourList`](neighbours::NeighbourList)), one entity per
//! wall, and the resources of [`params`]; its schedule runs the [`Stage`](stages::Stage)s in order.

pub mod benchmark;
pub mod bond_forces;
pub mod bond_lanes;
pub mod bond_moments;
pub mod bonds;
pub mod checkpoint;
pub mod contacts;
pub mod dim;
pub mod energy;
pub mod fragments;
pub mod heat;
pub mod integration;
pub mod interaction;
pub mod neighbours;
pub mod packing;
pub mod parallel;
pub mod params;
pub mod particles;
pub mod plugin;
pub mod rng;
pub mod rolling_resistance;
pub mod simulation;
pub mod softening;
pub mod stages;
pub mod supports;
pub mod timestep;
pub mod tool_elements;
pub mod tool_geometry;
pub mod tools;
pub mod walls;
pub mod wear;

pub use plugin::Physics;
pub use simulation::{AssemblySetup, Simulation};
pub use stages::Stage;
