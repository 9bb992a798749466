//! Rigid cutting tools (picks, disc cutters, any closed mesh or 2D section) with prescribed
//! motion, and their frictional contact with particles (paper sections 4, 7–10).
//!
//! A particle touches a tool at most once: at the closest point of the whole surface (a face,
//! an edge or a vertex), so shared edges are never counted twice and the force is continuous as
//! a particle slides from one facet to the next.

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3};
use rayon::prelude::*;

use crate::contacts::{contact_event_energy, frictional_contact, parting_slip_energy};
use crate::dim::Spatial;
use crate::interaction::{carry_shear, ContactRecord, PairForce, PairKinematics};
use crate::neighbours::NeighbourList;
use crate::params::{ContactLaw, Damping, Dashpot, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::tool_elements::ToolElements;
use crate::tool_geometry::{FacetGrid, PseudoNormals, ToolSurface, Topology};
use crate::{Simulation, Stage};

/// Rigid motion: the tool turns at `omega` (rad/s, right-handed about `axis`) about an axis
/// through `center`, while that centre translates at `velocity` (m/s). A pure translation has
/// `omega` = 0; a cutterhead turns about its own axis; a disc rolling along a line turns about
/// its axle at ω = v/R while the axle moves at v. With `free_spin_inertia` I (kg·m²) the spin is
/// not prescribed but driven by the contact torque about the axis, I dω/dt = M·axis, starting
/// from `omega` (a freely rolling disc).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ToolMotion {
    pub velocity: DVec3,
    /// The rotation centre at t = 0 (m).
    pub center: DVec3,
    /// Unit rotation axis.
    pub axis: DVec3,
    pub omega: f64,
    pub free_spin_inertia: Option<f64>,
}

impl ToolMotion {
    pub fn translation(velocity: DVec3) -> Self {
        Self {
            velocity,
            center: DVec3::ZERO,
            axis: DVec3::Z,
            omega: 0.0,
            free_spin_inertia: None,
        }
    }
}

/// The facets of a tool's surface in its body frame, with the grid that finds the facets near a
/// point and the pseudo-normals that tell inside from outside. A component of its own, so that
/// reshaping can change the surface without touching the tool's motion.
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ToolFacets {
    pub surface: ToolSurface,
    pub grid: FacetGrid,
    pub pseudo_normals: PseudoNormals,
    pub topology: Topology,
    /// At least the surface's reach (its farthest vertex from the body origin, m), kept as
    /// vertices move, so that a step need not pass over them all to know it.
    reach_bound: f64,
}

impl ToolFacets {
    /// `cell` sizes the facet grid (about the largest particle diameter).
    pub fn new(surface: ToolSurface, cell: f64) -> Self {
        Self {
            grid: FacetGrid::build(&surface, cell),
            pseudo_normals: PseudoNormals::of(&surface),
            topology: Topology::of(&surface),
            reach_bound: surface.reach(),
            surface,
        }
    }

    /// An upper bound of [`ToolSurface::reach`], exact until a vertex moves inwards (m).
    pub fn reach_bound(&self) -> f64 {
        self.reach_bound
    }

    /// The same facets with the vertices in `moved` moved to `vertices`: the pseudo-normals
    /// around them are recomputed, and the grid rebuilt only when a moved facet has left the
    /// box it is listed over.
    pub fn move_vertices(&mut self, vertices: Vec<DVec3>, moved: &[usize]) {
        self.surface.vertices = vertices;
        self.reach_bound = moved
            .iter()
            .map(|&v| self.surface.vertices[v].length())
            .fold(self.reach_bound, f64::max);
        let mut changed: Vec<usize> = moved
            .iter()
            .flat_map(|&v| self.topology.facets_at(v).iter().map(|&k| k as usize))
            .collect();
        changed.sort_unstable();
        changed.dedup();
        self.pseudo_normals
            .refresh(&self.surface, &self.topology, &changed);
        if !changed
            .iter()
            .all(|&k| self.grid.still_lists(&self.surface, k))
        {
            self.grid = FacetGrid::build(&self.surface, self.grid.cell());
        }
    }
}

/// A rigid tool body: its contact law, its prescribed motion and its pose, which places its
/// [`ToolFacets`] in the world.
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Tool {
    pub name: String,
    pub law: ContactLaw,
    pub motion: ToolMotion,
    /// World position of the body origin at t = 0 (m).
    pub origin: DVec3,
    /// Body-to-world rotation at t = 0.
    pub base_rotation: DQuat,
    /// Current pose: body origin (m) and body-to-world rotation.
    pub position: DVec3,
    pub rotation: DQuat,
    /// Current spin about the motion's axis (rad/s) and the angle turned so far (rad).
    pub spin: f64,
    pub angle: f64,
}

impl Tool {
    /// A tool at its initial pose.
    pub fn new(
        name: impl Into<String>,
        law: ContactLaw,
        motion: ToolMotion,
        origin: DVec3,
        base_rotation: DQuat,
    ) -> Self {
        Self {
            name: name.into(),
            law,
            origin,
            base_rotation,
            position: origin,
            rotation: base_rotation,
            spin: motion.omega,
            angle: 0.0,
            motion,
        }
    }

    /// Places the tool where its motion puts it at time `t`: a prescribed spin has turned it by
    /// ω·t, a free one by the angle integrated so far.
    pub fn set_time(&mut self, t: f64) {
        let m = self.motion;
        if m.free_spin_inertia.is_none() {
            self.spin = m.omega;
            self.angle = m.omega * t;
        }
        let turn = DQuat::from_axis_angle(m.axis, self.angle);
        let center = m.center + m.velocity * t;
        self.position = center + turn * (self.origin - m.center);
        self.rotation = turn * self.base_rotation;
    }

    /// Velocity of the tool's material point at world position `x` now (m/s); valid after
    /// [`Tool::set_time`] for the same t as `time`.
    pub fn velocity_at(&self, x: DVec3, time: f64) -> DVec3 {
        let m = &self.motion;
        let center = m.center + m.velocity * time;
        m.velocity + (m.axis * self.spin).cross(x - center)
    }

    /// The world-frame box holding the tool's facets now (min, max).
    pub fn world_bounds(&self, facets: &ToolFacets) -> (DVec3, DVec3) {
        let (lo, hi) = facets.grid.bounds();
        (0..8)
            .map(|k| {
                let corner = DVec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                self.to_world(corner)
            })
            .fold(
                (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
                |(a, b), c| (a.min(c), b.max(c)),
            )
    }

    /// World coordinates of a body-frame point.
    pub fn to_world(&self, p: DVec3) -> DVec3 {
        self.position + self.rotation * p
    }
}

/// The tool entities in the order the scene lists them.
#[derive(Resource, Clone, Debug, Default)]
pub struct ToolOrder(pub Vec<Entity>);

/// Force and moment the particles exert on a tool in the last step (N; N·m about the tool's
/// body origin), the touching particles, and the work the tool has done on the rock (J).
#[derive(
    Component, Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize,
)]
pub struct ToolLoad {
    pub force: DVec3,
    pub moment: DVec3,
    pub contacts: usize,
    /// Power delivered to the particles in the last step (W).
    pub power: f64,
    /// Work done on the particles since the start (J).
    pub work: f64,
    /// Energy the explicit step created as the tool's contacts started and ended in the last
    /// step (J; see [`crate::contacts::contact_event_energy`]).
    pub contact_events: f64,
    /// What the tangential springs of the contacts that parted in the last step let go (J;
    /// friction, see [`crate::contacts::parting_slip_energy`]).
    #[serde(default)]
    pub parting_slip: f64,
    /// The deepest overlap of any particle with the tool since the start, in its radii: a
    /// particle whose centre reaches the surface has overlapped 1. Elastic contact keeps it a
    /// few hundredths; more means particles are caught in the surface.
    #[serde(default)]
    pub max_penetration_r: f64,
}

/// The particles that may touch a tool before the next refresh and their tangential history.
/// Candidates are the particles closer than r + 1.5·skin to the tool's surface (found through the
/// tool's world bounding box and then its facet grid); the list is refreshed when the particles'
/// Verlet list is rebuilt or any tool point has moved more than skin/2 since the last refresh.
/// Between refreshes a particle moves at most a skin and the tool at most skin/2, so no contact
/// is missed.
#[derive(Component, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ToolContacts {
    pub candidates: Vec<u32>,
    /// u_t of each candidate (m).
    pub shear: Vec<DVec3>,
    /// The contacts of the last step, ascending by particle.
    pub records: Vec<ToolContactRecord>,
    built: Option<(DVec3, DQuat, u64)>,
}

/// One particle touching a tool in the last step: where, and what the contact law computed
/// (the particle is i, the tool j; the friction work is that of the step).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ToolContactRecord {
    pub particle: u32,
    pub touch: ToolTouch,
    pub record: ContactRecord,
}

/// Where a particle touches a tool.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ToolTouch {
    /// Unit normal from the tool surface towards the particle centre (world frame).
    pub normal: DVec3,
    /// Overlap of particle and tool (m).
    pub overlap: f64,
    /// The contact point on the tool surface, in the world frame (m).
    pub point: DVec3,
    /// The same point in the tool's body frame (m).
    pub body_point: DVec3,
    /// The facet (2D: segment) the point lies on.
    pub facet: u32,
}

impl ToolContacts {
    fn refresh(
        &mut self,
        tool: &Tool,
        facets: &ToolFacets,
        particles: &Particles,
        skin: f64,
        rebuilds: u64,
    ) {
        let fresh = self.built.is_some_and(|(position, rotation, count)| {
            let turned = (rotation.inverse() * tool.rotation).to_axis_angle().1.abs();
            let shifted = position.distance(tool.position);
            // The kept bound on the reach spares a pass over the vertices (a refined disc
            // has 40 000) every step.
            count == rebuilds && shifted + turned * facets.reach_bound() <= 0.5 * skin
        });
        if fresh {
            return;
        }
        let (lo, hi) = tool.world_bounds(facets);
        let r_max = particles.radius.iter().cloned().fold(0.0, f64::max);
        let margin = 1.5 * skin;
        let (lo, hi) = (lo - (r_max + margin), hi + (r_max + margin));
        let candidates: Vec<u32> = (0..particles.len() as u32)
            .into_par_iter()
            .filter(|&i| {
                let i = i as usize;
                let x = particles.position[i];
                x.cmpge(lo).all()
                    && x.cmple(hi).all()
                    && tool_contact_geometry(tool, facets, x, particles.radius[i] + margin, None)
                        .is_some()
            })
            .collect();
        self.shear = carry_shear(&self.candidates, &self.shear, &candidates);
        self.candidates = candidates;
        self.built = Some((tool.position, tool.rotation, rebuilds));
    }
}

/// Rigid tools as a physics: one entity per tool (in [`ToolOrder`]), their motion, candidate
/// refresh, contact forces and free spin.
pub struct ToolPhysics(pub Vec<(Tool, ToolFacets)>);

impl Physics for ToolPhysics {
    fn build(self, sim: &mut Simulation) {
        let order = self
            .0
            .into_iter()
            .map(|(tool, facets)| {
                sim.world
                    .spawn((tool, facets, ToolLoad::default(), ToolContacts::default()))
                    .id()
            })
            .collect();
        sim.world.insert_resource(ToolOrder(order));
        sim.save_component::<Tool>()
            .save_component::<ToolFacets>()
            .save_component::<ToolLoad>()
            .save_component::<ToolContacts>()
            .rebuilt::<ToolOrder>();
        sim.schedule.add_systems((
            move_tools.in_set(Stage::Kinematics),
            refresh_tool_candidates
                .after(crate::neighbours::update_neighbours)
                .in_set(Stage::Neighbours),
            tool_forces
                .after(crate::walls::wall_forces)
                .in_set(Stage::Forces),
            spin_free_tools.in_set(Stage::Integration),
        ));
    }
}

/// Neighbours stage: refreshes every surface tool's candidate particles (see [`ToolContacts`]);
/// tools made of elements have their own ([`crate::tool_elements`]).
pub fn refresh_tool_candidates(
    assembly: Query<(&Particles, &NeighbourList)>,
    mut tools: Query<(&Tool, &ToolFacets, &mut ToolContacts), Without<ToolElements>>,
) {
    for (particles, neighbours) in &assembly {
        for (tool, facets, mut history) in &mut tools {
            history.refresh(
                tool,
                facets,
                particles,
                neighbours.skin,
                neighbours.rebuilds,
            );
        }
    }
}

/// Integration stage: a freely spinning tool turns under the moment the particles exert about
/// its axis (semi-implicit Euler, like the particles).
pub fn spin_free_tools(clock: Res<SimClock>, mut tools: Query<(&mut Tool, &ToolLoad)>) {
    for (mut tool, load) in &mut tools {
        if let Some(inertia) = tool.motion.free_spin_inertia {
            // The load's moment is about the body origin; a free spin turns about an axis
            // through it (the rolling disc's axle).
            let torque = load.moment.dot(tool.motion.axis);
            tool.spin += torque / inertia * clock.dt;
            let turned = tool.spin * clock.dt;
            tool.angle += turned;
        }
    }
}

/// Kinematics stage: every tool at its pose for the current time.
pub fn move_tools(clock: Res<SimClock>, mut tools: Query<&mut Tool>) {
    for mut tool in &mut tools {
        tool.set_time(clock.time);
    }
}

/// Signed distance (m) from the world point `x` to the tool's surface, negative inside it.
pub fn signed_distance(tool: &Tool, facets: &ToolFacets, x: DVec3) -> f64 {
    let q = tool.rotation.inverse() * (x - tool.position);
    let reach = q.length() + 2.0 * facets.reach_bound();
    let Some(hit) = facets.grid.closest(&facets.surface, q, reach) else {
        return f64::INFINITY;
    };
    let facet_normal = facets
        .pseudo_normals
        .at(&facets.surface, hit.facet, hit.feature);
    if (q - hit.point).dot(facet_normal) < 0.0 {
        -hit.distance
    } else {
        hit.distance
    }
}

/// Where a particle of radius `r` at `x` touches `tool`, if it does. Only facets within 2r of
/// the centre are considered: a particle whose centre is deeper than 2r inside a tool (an
/// overlap of over twice its radius, a tool far too soft for its speed) is not seen. `hint`, the
/// facet the particle touched in the step before, speeds the search without changing it.
pub fn tool_contact_geometry(
    tool: &Tool,
    facets: &ToolFacets,
    x: DVec3,
    r: f64,
    hint: Option<u32>,
) -> Option<ToolTouch> {
    let q = tool.rotation.inverse() * (x - tool.position);
    let hint = hint.map(|k| k as usize);
    let hit = facets
        .grid
        .closest_from(&facets.surface, q, 2.0 * r, hint)
        .filter(|h| h.distance <= 2.0 * r)?;
    let facet_normal = facets
        .pseudo_normals
        .at(&facets.surface, hit.facet, hit.feature);
    let outward = q - hit.point;
    let inside = outward.dot(facet_normal) < 0.0;
    let overlap = if inside {
        r + hit.distance
    } else {
        r - hit.distance
    };
    if overlap <= 0.0 {
        return None;
    }
    let normal = if hit.distance > 0.0 {
        if inside {
            -outward / hit.distance
        } else {
            outward / hit.distance
        }
    } else {
        facet_normal
    };
    Some(ToolTouch {
        normal: tool.rotation * normal,
        overlap,
        point: tool.to_world(hit.point),
        body_point: hit.point,
        facet: hit.facet as u32,
    })
}

/// One tool contact of a step: the pair force, the tool's velocity at the contact and the
/// record.
type StepContact = (PairForce, DVec3, ToolContactRecord);

/// One tool candidate's step: its contact, if it touches, and the energies of a contact that
/// starts or parts (the event, and the tangential spring a parting one lets go).
type ToolStep = (Option<StepContact>, f64, f64);

/// Forces stage: frictional contact of every candidate particle with every surface tool.
pub fn tool_forces(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    mut assembly: Query<&mut Particles>,
    mut tools: Query<(&Tool, &ToolFacets, &mut ToolLoad, &mut ToolContacts), Without<ToolElements>>,
) {
    for mut particles in &mut assembly {
        for (tool, facets, mut load, mut history) in &mut tools {
            let p = &*particles;
            let ToolContacts {
                candidates,
                shear,
                records: previous,
                ..
            } = &mut *history;
            let previous = &*previous;
            let stepped: Vec<ToolStep> = candidates
                .par_iter()
                .zip(shear.par_iter_mut())
                .with_min_len(64)
                .map(|(&i, shear)| {
                    let before = previous
                        .binary_search_by_key(&i, |r| r.particle)
                        .ok()
                        .map(|k| &previous[k]);
                    let i = i as usize;
                    let r = p.radius[i];
                    let hint = before.map(|b| b.touch.facet);
                    let Some(touch) = tool_contact_geometry(tool, facets, p.position[i], r, hint)
                    else {
                        let parted = before.map_or((0.0, 0.0), |b| {
                            let slip = parting_slip(tool, p, i, b, *shear, &clock);
                            (parting_energy(tool, facets, p, i, b), slip)
                        });
                        *shear = DVec3::ZERO;
                        return (None, parted.0, parted.1);
                    };
                    let (normal, overlap, point) = (touch.normal, touch.overlap, touch.point);
                    // The tool plays particle j with zero radius beyond the contact point.
                    let arm = -normal * r;
                    let tool_velocity = tool.velocity_at(point, clock.time);
                    let kin = PairKinematics {
                        normal: -normal,
                        distance: r - overlap,
                        relative_velocity: tool_velocity
                            - (p.velocity[i] + p.angular_velocity[i].cross(arm)),
                    };
                    let event = if before.is_some() {
                        0.0
                    } else {
                        contact_event_energy::<Spatial>(&kin, r, tool.law.kn, false, clock.dt)
                    };
                    let law = &tool.law;
                    let dashpot =
                        Dashpot::of(&damping, law.damping_ratio, law.kn, law.kt, || p.mass[i]);
                    let out = frictional_contact::<Spatial>(
                        &kin, r, 0.0, &tool.law, dashpot, *shear, clock.dt,
                    );
                    *shear = out.shear;
                    let record = ToolContactRecord {
                        particle: i as u32,
                        touch,
                        record: out.record.following(&ContactRecord::default(), clock.dt),
                    };
                    (Some((out.force, tool_velocity, record)), event, 0.0)
                })
                .collect();
            load.contact_events = stepped.iter().map(|s| s.1).sum();
            load.parting_slip = stepped.iter().map(|s| s.2).sum();
            let contacts: Vec<_> = stepped.into_iter().filter_map(|s| s.0).collect();
            let records = &mut history.records;
            apply_contacts(tool, contacts, &mut particles, &mut load, records, clock.dt);
        }
    }
}

/// The energy the explicit step created as particle `i`, touching the tool at the last step as
/// `before` says, parted from it in this one (J): −½ kn q′ q (see
/// [`crate::contacts::contact_event_energy`]), with q the gap to the surface now and q′ the
/// last step's overlap.
fn parting_energy(
    tool: &Tool,
    facets: &ToolFacets,
    p: &Particles,
    i: usize,
    before: &ToolContactRecord,
) -> f64 {
    let gap = signed_distance(tool, facets, p.position[i]) - p.radius[i];
    if !gap.is_finite() {
        return 0.0;
    }
    0.5 * tool.law.kn * before.touch.overlap * gap.max(0.0)
}

/// What the tangential spring `shear` of particle `i`, touching the tool at the last step as
/// `before` says, lets go as it parts in this one (J; friction, see
/// [`crate::contacts::parting_slip_energy`]), with the last step's contact normal and point.
fn parting_slip(
    tool: &Tool,
    p: &Particles,
    i: usize,
    before: &ToolContactRecord,
    shear: DVec3,
    clock: &SimClock,
) -> f64 {
    let normal = before.touch.normal;
    let arm = -normal * p.radius[i];
    let kin = PairKinematics {
        normal: -normal,
        distance: p.radius[i],
        relative_velocity: tool.velocity_at(before.touch.point, clock.time)
            - (p.velocity[i] + p.angular_velocity[i].cross(arm)),
    };
    parting_slip_energy::<Spatial>(&kin, tool.law.kt, shear, clock.dt)
}

/// Adds the step's tool contacts (pair force, tool velocity at the contact, record; in
/// ascending particle order) to the particles, sums them into the tool's load and keeps their
/// records.
pub fn apply_contacts(
    tool: &Tool,
    contacts: Vec<(PairForce, DVec3, ToolContactRecord)>,
    p: &mut Particles,
    load: &mut ToolLoad,
    records: &mut Vec<ToolContactRecord>,
    dt: f64,
) {
    let mut sum = ToolLoad {
        work: load.work,
        contact_events: load.contact_events,
        parting_slip: load.parting_slip,
        max_penetration_r: load.max_penetration_r,
        ..ToolLoad::default()
    };
    records.clear();
    for (f, tool_velocity, record) in contacts {
        let (i, point) = (record.particle as usize, record.touch.point);
        sum.max_penetration_r = sum
            .max_penetration_r
            .max(record.touch.overlap / p.radius[i]);
        records.push(record);
        p.force[i] += f.on_i;
        p.torque[i] += f.torque(p.radius[i]);
        sum.force -= f.on_i;
        sum.moment += (point - tool.position).cross(-f.on_i);
        sum.contacts += 1;
        sum.power += f.on_i.dot(tool_velocity);
    }
    sum.work += sum.power * dt;
    *load = sum;
}
