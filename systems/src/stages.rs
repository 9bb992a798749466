//! The ordered stages of one time step. Each physics places its systems in stages; stages run in
//! the order below, and systems inside a stage run one after another, each using every core
//! through rayon (see ARCHITECTURE.md for what each stage reads and writes).

use bevy_ecs::prelude::*;
use bevy_ecs::schedule::SingleThreadedExecutor;

use crate::bonds::Bonds;
use crate::contacts::Contacts;
use crate::dim::{Dim, Planar, Spatial};
use crate::neighbours::NeighbourList;
use crate::params::{Damping, Dimension, Gravity, Materials, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::{bond_forces, contacts, integration, interaction, neighbours, Simulation};

/// The stages of a step, in execution order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Stage {
    /// Prescribed motion of rigid bodies (walls, tools) at the current time.
    Kinematics,
    /// Verlet list maintenance and the walls' and tools' candidate particles.
    Neighbours,
    /// The particle-pair forces (bonds, then contacts), their sum set as each particle's force
    /// and torque: the accumulators' reset (YADE's ForceResetter).
    PairForces,
    /// Every other system that adds to the particles' force and torque accumulators (walls,
    /// tools, gravity, a user's physics).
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

/// An empty step schedule with the stages in order; physics plugins
/// ([`crate::plugin::Physics`]) fill it.
impl Stage {
    /// Every stage, in execution order.
    pub const ALL: [Stage; 9] = [
        Stage::Kinematics,
        Stage::Neighbours,
        Stage::PairForces,
        Stage::Forces,
        Stage::Integration,
        Stage::Heat,
        Stage::Wear,
        Stage::Reshape,
        Stage::Output,
    ];
}

pub fn stage_schedule() -> Schedule {
    let mut schedule = Schedule::default();
    // Hot systems parallelise internally with rayon; running them one at a time keeps bevy's
    // executor from competing with rayon for the cores.
    schedule.set_executor(SingleThreadedExecutor::new());
    for pair in Stage::ALL.windows(2) {
        schedule.configure_sets(pair[0].before(pair[1]));
    }
    for mechanical in MECHANICAL_STAGES {
        schedule.configure_sets(mechanical.run_if(mechanics_running));
    }
    schedule
}

/// The stages that move the particles, which [`FrozenMechanics`] skips.
const MECHANICAL_STAGES: [Stage; 5] = [
    Stage::Kinematics,
    Stage::Neighbours,
    Stage::PairForces,
    Stage::Forces,
    Stage::Integration,
];

/// The particles stand still: the mechanical stages are skipped and the clock advances by Δt a
/// step. The heat stage runs: the tool contacts of the last step conduct but make no friction
/// heat, the walls' friction heat and the wear (both of the step's sliding) are skipped. A heat-only run (steady
/// conduction, cooling, the conductivity test) inserts it, where a mechanical Δt would be
/// needlessly short.
#[derive(Resource, Clone, Copy, Debug, Default)]
pub struct FrozenMechanics;

/// The run condition of the mechanical stages, and of the later systems that take the step's
/// sliding (the walls' friction heat, the wear): false under [`FrozenMechanics`].
pub fn mechanics_running(frozen: Option<Res<FrozenMechanics>>) -> bool {
    frozen.is_none()
}

/// With [`FrozenMechanics`], the clock's advance that the skipped integration would make.
fn advance_frozen_clock(mut clock: ResMut<SimClock>) {
    clock.time += clock.dt;
    clock.step += 1;
}

/// The particles' leapfrog update in the Integration stage; systems that hold or drive
/// particles run after it.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct ParticleMotion;

/// The bonded particles' mechanics (paper section 4): Verlet neighbours, bonds, frictional
/// contacts, gravity and the leapfrog integration. Every simulation has it; its force and
/// integration systems are monomorphised for the scene's dimension.
pub struct Mechanics;

impl Physics for Mechanics {
    fn build(self, sim: &mut Simulation) {
        sim.save_component::<Particles>()
            .save_component::<Bonds>()
            .save_component::<Contacts>()
            .save_component::<NeighbourList>()
            .save_resource::<SimClock>()
            .rebuilt::<Dimension>()
            .rebuilt::<Materials>()
            .rebuilt::<Damping>()
            .rebuilt::<Gravity>();
        match *sim.world.resource::<Dimension>() {
            Dimension::D2 => add_mechanics::<Planar>(&mut sim.schedule),
            Dimension::D3 => add_mechanics::<Spatial>(&mut sim.schedule),
        }
    }
}

fn add_mechanics<D: Dim>(schedule: &mut Schedule) {
    schedule.add_systems((
        neighbours::update_neighbours.in_set(Stage::Neighbours),
        (
            bond_forces::bond_forces::<D>,
            contacts::contact_forces::<D>,
            interaction::apply_pair_forces,
        )
            .chain()
            .in_set(Stage::PairForces),
        integration::gravity_forces.in_set(Stage::Forces),
        integration::integrate::<D>
            .in_set(ParticleMotion)
            .in_set(Stage::Integration),
        advance_frozen_clock
            .run_if(resource_exists::<FrozenMechanics>)
            .after(Stage::Integration)
            .before(Stage::Heat),
    ));
}
