//! The ordered stages of one time step. Each physics is a system placed in one stage; stages
//! run in the order below, and systems inside a stage run one after another, each using every
//! core through rayon (see ARCHITECTURE.md for what each stage reads and writes).

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::SingleThreadedExecutor;

use crate::{bonds, contacts, integration, neighbours, tools, walls};

/// The stages of a step, in execution order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Prescribed motion of rigid bodies (walls, tools) at the current time.
    Kinematics,
    /// Verlet list maintenance.
    Neighbours,
    /// Every system that adds to the particles' force and torque accumulators.
    Forces,
    /// Time integration; consumes the accumulators and advances the clock.
    Integration,
    /// Thermal problem (staggered after the mechanical one).
    Heat,
    /// Tool wear.
    Wear,
    /// Tool reshaping from accumulated wear.
    Reshape,
    /// Observers: loggers, recorders, monitors. They read state and change none.
    Output,
}

/// The schedule of one step with rockcut's built-in physics. Add a new physics with
/// `schedule.add_systems(my_system.in_set(Stage::Forces))`: nothing else changes.
pub fn physics_schedule() -> Schedule {
    let mut schedule = Schedule::default();
    // Hot systems parallelise internally with rayon; running them one at a time keeps bevy's
    // executor from competing with rayon for the cores.
    schedule.set_executor(SingleThreadedExecutor::new());
    schedule.configure_sets(
        (
            Stage::Kinematics,
            Stage::Neighbours,
            Stage::Forces,
            Stage::Integration,
            Stage::Heat,
            Stage::Wear,
            Stage::Reshape,
            Stage::Output,
        )
            .chain(),
    );
    schedule.add_systems((
        (walls::move_walls, tools::move_tools).in_set(Stage::Kinematics),
        neighbours::update_neighbours.in_set(Stage::Neighbours),
        (
            bonds::bond_forces,
            contacts::contact_forces,
            walls::wall_forces,
            tools::tool_forces,
            integration::gravity_forces,
        )
            .chain()
            .in_set(Stage::Forces),
        (integration::integrate, tools::spin_free_tools)
            .chain()
            .in_set(Stage::Integration),
    ));
    schedule
}
