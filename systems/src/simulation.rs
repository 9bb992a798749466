//! A simulation: the ECS world of one assembly and its walls, and the step schedule.

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::bonds::{bond_neighbours, Bonds};
use crate::checkpoint::CheckpointRegistry;
use crate::contacts::Contacts;
use crate::neighbours::{candidate_pairs, NeighbourList};
use crate::parallel::on_pool_worker;
use crate::params::{Damping, Dimension, Gravity, Materials, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::stages::{stage_schedule, Mechanics};
use crate::timestep::{critical_time_step, free_spin_time_step};
use crate::tools::{Tool, ToolFacets, ToolLoad, ToolOrder, ToolPhysics};
use crate::walls::{Wall, WallLoad, WallOrder, WallPhysics};

/// Everything needed to start a run; times and lengths in SI units.
#[derive(Clone)]
pub struct AssemblySetup {
    pub dimension: Dimension,
    pub materials: Materials,
    pub particles: Particles,
    pub bonds: Bonds,
    pub walls: Vec<Wall>,
    pub tools: Vec<(Tool, ToolFacets)>,
    pub damping: Damping,
    pub gravity: DVec3,
    /// Verlet skin (m).
    pub skin: f64,
    /// Time step (s).
    pub dt: f64,
}

impl AssemblySetup {
    /// The critical time step of this setup (s): the particles' (see [`critical_time_step`])
    /// and that of every freely spinning tool (see [`free_spin_time_step`]).
    pub fn critical_time_step(&self) -> f64 {
        let wall_laws: Vec<_> = self
            .walls
            .iter()
            .map(|w| w.law)
            .chain(self.tools.iter().map(|(t, _)| t.law))
            .collect();
        let particles =
            critical_time_step(self.dimension, &self.particles, &self.materials, &wall_laws);
        self.tools
            .iter()
            .filter_map(|(tool, facets)| free_spin_time_step(self.dimension, tool, facets))
            .fold(particles, f64::min)
    }
}

/// Bonds between the particles `range` of `particles` closer than the gap tolerance
/// (`gap_ratio` times the pair's mean radius).
pub fn bond_range(
    dim: Dimension,
    particles: &Particles,
    materials: &Materials,
    range: std::ops::Range<usize>,
    gap_ratio: f64,
) -> Vec<crate::bonds::Bond> {
    let start = range.start;
    let sub = &particles.position[range.clone()];
    let radii = &particles.radius[range];
    let r_mean = radii.iter().sum::<f64>() / radii.len().max(1) as f64;
    let margin = gap_ratio * r_mean * 2.0;
    let pairs: Vec<[u32; 2]> = candidate_pairs(sub, radii, margin, dim, |_, _| false)
        .into_iter()
        .map(|[i, j]| [i + start as u32, j + start as u32])
        .collect();
    bond_neighbours(particles, materials.list.len(), &pairs, gap_ratio)
}

pub struct Simulation {
    pub world: World,
    pub schedule: Schedule,
    assembly: Entity,
    /// What checkpoints save; each physics declares its state as it registers it.
    pub(crate) checkpoints: CheckpointRegistry,
}

impl Simulation {
    pub fn new(setup: AssemblySetup) -> Self {
        let mut world = World::new();
        world.insert_resource(setup.dimension);
        world.insert_resource(setup.materials);
        world.insert_resource(setup.damping);
        world.insert_resource(Gravity(setup.gravity));
        world.insert_resource(SimClock::new(setup.dt));
        let mut neighbours = NeighbourList::new(setup.skin);
        let mut contacts = Contacts::default();
        neighbours.rebuild(
            setup.dimension,
            &setup.particles,
            Some(&setup.bonds),
            &mut contacts,
        );
        let assembly = world
            .spawn((setup.particles, setup.bonds, contacts, neighbours))
            .id();
        let mut sim = Self {
            world,
            schedule: stage_schedule(),
            assembly,
            checkpoints: CheckpointRegistry::default(),
        };
        sim.add_physics(Mechanics)
            .add_physics(WallPhysics(setup.walls))
            .add_physics(ToolPhysics(setup.tools));
        sim
    }

    /// Adds a physics (see [`Physics`]); call before the first step.
    pub fn add_physics(&mut self, physics: impl Physics) -> &mut Self {
        physics.build(self);
        self
    }

    /// The entity holding the assembly's per-particle components.
    pub fn assembly(&self) -> Entity {
        self.assembly
    }

    /// Advances the state by one time step, on a worker of the current thread pool.
    pub fn step(&mut self) {
        let (schedule, world) = (&mut self.schedule, &mut self.world);
        on_pool_worker(|| schedule.run(world));
    }

    pub fn clock(&self) -> SimClock {
        *self.world.resource::<SimClock>()
    }

    pub fn particles(&self) -> &Particles {
        self.world
            .get::<Particles>(self.assembly)
            .expect("assembly entity")
    }

    pub fn particles_mut(&mut self) -> Mut<'_, Particles> {
        self.world
            .get_mut::<Particles>(self.assembly)
            .expect("assembly entity")
    }

    pub fn bonds(&self) -> &Bonds {
        self.world
            .get::<Bonds>(self.assembly)
            .expect("assembly entity")
    }

    pub fn contacts(&self) -> &Contacts {
        self.world
            .get::<Contacts>(self.assembly)
            .expect("assembly entity")
    }

    pub fn neighbours(&self) -> &NeighbourList {
        self.world
            .get::<NeighbourList>(self.assembly)
            .expect("assembly entity")
    }

    /// Every wall with its last load, in creation order.
    pub fn walls(&self) -> Vec<(&Wall, WallLoad)> {
        self.world
            .resource::<WallOrder>()
            .0
            .iter()
            .map(|&e| {
                let w = self.world.entity(e);
                (
                    w.get::<Wall>().expect("wall"),
                    *w.get::<WallLoad>().expect("wall load"),
                )
            })
            .collect()
    }

    /// Every tool with its facets and last load, in creation order.
    pub fn tools(&self) -> Vec<(&Tool, &ToolFacets, ToolLoad)> {
        self.world
            .resource::<ToolOrder>()
            .0
            .iter()
            .map(|&e| {
                let t = self.world.entity(e);
                (
                    t.get::<Tool>().expect("tool"),
                    t.get::<ToolFacets>().expect("tool facets"),
                    *t.get::<ToolLoad>().expect("tool load"),
                )
            })
            .collect()
    }
}
