//! Supports: particles whose motion is prescribed — held fixed (a clamped base, a far face
//! against a rig's frame) or moved at a constant velocity — and the reaction they carry, like
//! YADE's `blockedDOFs`, LIGGGHTS' `fix freeze` or PFC's fixed velocities.
//!
//! After the leapfrog update every held particle is put back on its prescribed path:
//! x(t) = x₀ + v·t exactly (a fixed particle keeps its position bit for bit), v = v_s, ω = 0.
//! The support supplies whatever force holds it there. Newton's second law for a held particle
//! with zero acceleration gives that force as −F, F being everything else acting on it (pairs,
//! walls, tools, gravity): the reaction on the rock is R = −Σ F, its moment about the support's
//! reference point c(t) is M = Σ (xᵢ − c) × (−Fᵢ) − Tᵢ, and the support's work on the rock is
//! W = Σ R·v_s Δt.

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::dim::{Dim, Planar, Spatial};
use crate::params::{Dimension, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::stages::ParticleMotion;
use crate::{Simulation, Stage};

/// One support: its particles, their prescribed velocity and where each started.
#[derive(Component, Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Support {
    pub name: String,
    /// Particle slots, ascending and distinct.
    pub particles: Vec<u32>,
    /// Prescribed velocity of every particle (m/s; zero: held fixed).
    pub velocity: DVec3,
    /// Each particle's position at t = 0 (m).
    pub start: Vec<DVec3>,
    /// The point moments are taken about at t = 0: the particles' centroid (m).
    pub reference: DVec3,
}

impl Support {
    /// A support holding `particles` (any order) of `p` where they are now, moving at
    /// `velocity`.
    pub fn new(
        name: impl Into<String>,
        mut particles: Vec<u32>,
        velocity: DVec3,
        p: &Particles,
    ) -> Self {
        particles.sort_unstable();
        particles.dedup();
        let start: Vec<DVec3> = particles.iter().map(|&i| p.position[i as usize]).collect();
        let reference = start.iter().sum::<DVec3>() / start.len().max(1) as f64;
        Self {
            name: name.into(),
            particles,
            velocity,
            start,
            reference,
        }
    }
}

/// What a support did in the last step: the reaction force and moment it exerts on the rock
/// (N, N·m about its reference point now) and its work on the rock since the start (J; 2D per m
/// of thickness).
#[derive(
    Component, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize,
)]
pub struct SupportLoad {
    pub force: DVec3,
    pub moment: DVec3,
    pub work: f64,
}

/// The support entities in the order the scene lists them.
#[derive(Resource, Clone, Debug, Default)]
pub struct SupportOrder(pub Vec<Entity>);

/// Supports as a physics: one entity per support (in [`SupportOrder`]) and the system that
/// holds their particles after each leapfrog update.
pub struct SupportPhysics(pub Vec<Support>);

impl Physics for SupportPhysics {
    fn build(self, sim: &mut Simulation) {
        let order = self
            .0
            .into_iter()
            .map(|s| sim.world.spawn((s, SupportLoad::default())).id())
            .collect();
        sim.world.insert_resource(SupportOrder(order));
        sim.save_component::<Support>()
            .save_component::<SupportLoad>()
            .rebuilt::<SupportOrder>();
        match *sim.world.resource::<Dimension>() {
            Dimension::D2 => add_hold::<Planar>(&mut sim.schedule),
            Dimension::D3 => add_hold::<Spatial>(&mut sim.schedule),
        }
    }
}

fn add_hold<D: Dim>(schedule: &mut Schedule) {
    schedule.add_systems(
        hold_supports::<D>
            .after(ParticleMotion)
            .in_set(Stage::Integration),
    );
}

/// Integration stage, after the leapfrog update: every support's reaction from the forces its
/// particles felt, then its particles back on their prescribed path.
pub fn hold_supports<D: Dim>(
    clock: Res<SimClock>,
    mut assembly: Query<&mut Particles>,
    mut supports: Query<(&Support, &mut SupportLoad)>,
) {
    // The clock has advanced: `clock.time` is the time of the positions just computed.
    let (t_new, dt) = (clock.time, clock.dt);
    for mut particles in &mut assembly {
        let p = &mut *particles;
        for (support, mut load) in &mut supports {
            // The forces were those at the start of the step, where the particles stood then.
            let shift = support.velocity * (t_new - dt);
            let centre = support.reference + shift;
            let (mut force, mut moment) = (DVec3::ZERO, DVec3::ZERO);
            for (&i, &x0) in support.particles.iter().zip(&support.start) {
                let i = i as usize;
                let reaction = -D::in_plane(p.force[i]);
                force += reaction;
                moment += D::cross(x0 + shift - centre, reaction) - D::about_normal(p.torque[i]);
            }
            let work = load.work + D::dot(force, support.velocity) * dt;
            *load = SupportLoad {
                force,
                moment,
                work,
            };
            for (&i, &x0) in support.particles.iter().zip(&support.start) {
                let i = i as usize;
                p.position[i] = x0 + support.velocity * t_new;
                p.velocity[i] = support.velocity;
                p.angular_velocity[i] = DVec3::ZERO;
            }
        }
    }
}
