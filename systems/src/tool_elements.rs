//! A 2D tool made of discrete elements (paper sections 5, 7): a rigid clump of equal discs
//! filling the tool's section, each touched by the rock particles as one disc touches another.
//! It is the paper's representation of a worn tool, beside the surface one of [`crate::tools`]:
//! the tool's shape changes by losing elements ([`crate::wear::elements`]), and heat conducts
//! between neighbouring elements, which are the nodes of its thermal body
//! ([`crate::heat::ToolThermal`] built with a node spacing equal to the element diameter).
//!
//! The discs' centres are the cells of a square lattice of spacing d (the diameter) inside the
//! section ([`lattice_centres`]), so neighbouring elements touch. The tool entity keeps its
//! [`Tool`] (motion, contact law), its [`ToolFacets`] (the section's outline: bounds and
//! drawing, not contact), its [`ToolLoad`] and its [`ToolContacts`], whose records are written
//! as for a surface tool, with the element index as the facet; [`ToolElements`] and
//! [`ElementContacts`] are added, and the surface tool's candidate and force systems skip it.
//!
//! Contact: each (particle, element) pair closer than r + d/2 takes the frictional contact law
//! of particle pairs ([`frictional_contact`]) with the tool's kn, kt and μ, the element playing
//! particle j, rigidly moving with the tool. A particle may touch two elements at once (where
//! neighbouring discs meet), each contact with its own tangential history.

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3};
use rayon::prelude::*;

use crate::contacts::frictional_contact;
use crate::dim::Spatial;
use crate::heat::tool_body::lattice_centres;
use crate::interaction::{carry_shear, ContactRecord, PairForce, PairKinematics};
use crate::neighbours::NeighbourList;
use crate::params::{Damping, Dashpot, Dimension, SimClock};
use crate::particles::Particles;
use crate::plugin::Physics;
use crate::tools::{
    Tool, ToolContactRecord, ToolContacts, ToolFacets, ToolLoad, ToolOrder, ToolTouch,
};
use crate::{Simulation, Stage};

/// The discrete elements of a tool, in its body frame, with the lattice that finds the
/// elements near a point. A component on the tool's entity.
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ToolElements {
    /// Disc centres, body frame (m); in the lattice's order.
    pub centres: Vec<DVec3>,
    /// Disc radius d/2 (m).
    pub radius: f64,
    grid: ElementGrid,
}

impl ToolElements {
    /// Fills the 2D section of `facets` with discs of diameter `diameter` on a square lattice
    /// of that spacing.
    pub fn fill(facets: &ToolFacets, diameter: f64) -> Result<Self, String> {
        if facets.surface.dimension != Dimension::D2 {
            return Err(
                "a tool of discrete elements is 2D only; use the surface tool in 3D".into(),
            );
        }
        let centres = lattice_centres(facets, diameter)?;
        if centres.is_empty() {
            return Err(format!(
                "elements of diameter {diameter:e} m do not fit in the tool's section; use a diameter below its thickness"
            ));
        }
        Ok(Self::new(centres, 0.5 * diameter))
    }

    /// Elements of radius `radius` at body-frame `centres`, which must lie on a square lattice
    /// of spacing 2·radius.
    pub fn new(centres: Vec<DVec3>, radius: f64) -> Self {
        Self {
            grid: ElementGrid::build(&centres, 2.0 * radius),
            centres,
            radius,
        }
    }

    pub fn diameter(&self) -> f64 {
        2.0 * self.radius
    }

    /// Removes the elements flagged in `remove` (one flag per element); returns the new index
    /// of every old element (`u32::MAX` for a removed one). The others keep their order.
    pub fn remove(&mut self, remove: &[bool]) -> Vec<u32> {
        assert_eq!(remove.len(), self.centres.len(), "one flag per element");
        let mut renumber = vec![u32::MAX; remove.len()];
        let mut kept = Vec::with_capacity(remove.len());
        for (k, (&x, &out)) in self.centres.iter().zip(remove).enumerate() {
            if !out {
                renumber[k] = kept.len() as u32;
                kept.push(x);
            }
        }
        *self = Self::new(kept, self.radius);
        renumber
    }

    /// The elements whose centres lie within `reach` of body-frame point `q`, ascending.
    fn near(&self, q: DVec3, reach: f64) -> Vec<u32> {
        let reach2 = reach * reach;
        let mut found = self.grid.within(q, reach);
        found.retain(|&e| self.centres[e as usize].distance_squared(q) <= reach2);
        found.sort_unstable();
        found
    }
}

/// The elements' lattice cells (x fastest): each holds at most one element.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
struct ElementGrid {
    origin: DVec3,
    spacing: f64,
    dims: [usize; 2],
    cells: Vec<u32>,
}

impl ElementGrid {
    fn build(centres: &[DVec3], spacing: f64) -> Self {
        if centres.is_empty() {
            return Self::default();
        }
        let lo = centres
            .iter()
            .fold(DVec3::splat(f64::MAX), |a, &c| a.min(c));
        let hi = centres
            .iter()
            .fold(DVec3::splat(f64::MIN), |a, &c| a.max(c));
        let origin = lo - DVec3::splat(0.5 * spacing);
        let dims = [0, 1].map(|k| ((hi[k] - lo[k]) / spacing).round() as usize + 1);
        let mut grid = Self {
            origin,
            spacing,
            dims,
            cells: vec![u32::MAX; dims[0] * dims[1]],
        };
        for (e, &c) in centres.iter().enumerate() {
            let [i, j] = grid.cell_of(c).expect("a centre lies in its own grid");
            grid.cells[j * dims[0] + i] = e as u32;
        }
        grid
    }

    fn cell_of(&self, x: DVec3) -> Option<[usize; 2]> {
        let c = [0, 1].map(|k| ((x[k] - self.origin[k]) / self.spacing).floor() as i64);
        (0..2)
            .all(|k| c[k] >= 0 && (c[k] as usize) < self.dims[k])
            .then(|| c.map(|v| v as usize))
    }

    /// The elements in the cells overlapping the square of half-side `reach` around `q`.
    fn within(&self, q: DVec3, reach: f64) -> Vec<u32> {
        if self.cells.is_empty() {
            return Vec::new();
        }
        let range = |k: usize| {
            let lo = ((q[k] - reach - self.origin[k]) / self.spacing)
                .floor()
                .max(0.0) as usize;
            let hi = ((q[k] + reach - self.origin[k]) / self.spacing).floor();
            let hi = hi.min(self.dims[k] as f64 - 1.0);
            (lo, hi)
        };
        let ((x0, x1), (y0, y1)) = (range(0), range(1));
        if x1 < 0.0 || y1 < 0.0 {
            return Vec::new();
        }
        let mut found = Vec::new();
        for j in y0..=y1 as usize {
            for i in x0..=x1 as usize {
                let e = self.cells[j * self.dims[0] + i];
                if e != u32::MAX {
                    found.push(e);
                }
            }
        }
        found
    }
}

/// The (particle, element) pairs that may touch before the next refresh and their tangential
/// history, ascending by (particle, element). Candidates are the pairs closer than
/// r + d/2 + 1.5·skin, refreshed on the same rule as a surface tool's ([`ToolContacts`]): when
/// the particles' Verlet list is rebuilt or a tool point has moved more than skin/2.
#[derive(Component, Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct ElementContacts {
    pub pairs: Vec<(u32, u32)>,
    /// u_t of each pair (m).
    pub shear: Vec<DVec3>,
    built: Option<(DVec3, DQuat, u64)>,
}

impl ElementContacts {
    fn refresh(
        &mut self,
        tool: &Tool,
        facets: &ToolFacets,
        elements: &ToolElements,
        particles: &Particles,
        skin: f64,
        rebuilds: u64,
    ) {
        let fresh = self.built.is_some_and(|(position, rotation, count)| {
            let turned = (rotation.inverse() * tool.rotation).to_axis_angle().1.abs();
            let moved = position.distance(tool.position) + turned * facets.reach_bound();
            count == rebuilds && moved <= 0.5 * skin
        });
        if fresh {
            return;
        }
        let margin = 1.5 * skin;
        let r_max = particles.radius.iter().cloned().fold(0.0, f64::max);
        let (lo, hi) = tool.world_bounds(facets);
        let (lo, hi) = (lo - (r_max + margin), hi + (r_max + margin));
        let to_body = tool.rotation.inverse();
        let pairs: Vec<(u32, u32)> = (0..particles.len() as u32)
            .into_par_iter()
            .flat_map_iter(|i| {
                let x = particles.position[i as usize];
                let near = if x.cmpge(lo).all() && x.cmple(hi).all() {
                    let reach = particles.radius[i as usize] + elements.radius + margin;
                    elements.near(to_body * (x - tool.position), reach)
                } else {
                    Vec::new()
                };
                near.into_iter().map(move |e| (i, e))
            })
            .collect();
        self.shear = carry_shear(&self.pairs, &self.shear, &pairs);
        self.pairs = pairs;
        self.built = Some((tool.position, tool.rotation, rebuilds));
    }

    /// Follows a removal of elements (`renumber` from [`ToolElements::remove`]): the pairs of
    /// removed elements go, the others keep their history.
    pub fn renumber(&mut self, renumber: &[u32]) {
        let (pairs, shear) = self
            .pairs
            .iter()
            .zip(&self.shear)
            .filter_map(|(&(i, e), &u)| {
                let e = renumber[e as usize];
                (e != u32::MAX).then_some(((i, e), u))
            })
            .unzip();
        self.pairs = pairs;
        self.shear = shear;
    }
}

/// Tools made of discrete elements as a physics: `ToolElements` on the listed tools (by their
/// index in [`ToolOrder`]) and their candidate and force systems.
pub struct ElementToolPhysics(pub Vec<(usize, ToolElements)>);

impl Physics for ElementToolPhysics {
    fn build(self, sim: &mut Simulation) {
        let order = sim.world.resource::<ToolOrder>().0.clone();
        for (k, elements) in self.0 {
            sim.world
                .entity_mut(order[k])
                .insert((elements, ElementContacts::default()));
        }
        sim.save_component::<ToolElements>()
            .save_component::<ElementContacts>();
        sim.schedule.add_systems((
            refresh_element_candidates
                .after(crate::neighbours::update_neighbours)
                .in_set(Stage::Neighbours),
            element_tool_forces
                .after(crate::walls::wall_forces)
                .in_set(Stage::Forces),
        ));
    }
}

/// Neighbours stage: refreshes every element tool's candidate pairs.
pub fn refresh_element_candidates(
    assembly: Query<(&Particles, &NeighbourList)>,
    mut tools: Query<(&Tool, &ToolFacets, &ToolElements, &mut ElementContacts)>,
) {
    for (particles, neighbours) in &assembly {
        for (tool, facets, elements, mut contacts) in &mut tools {
            contacts.refresh(
                tool,
                facets,
                elements,
                particles,
                neighbours.skin,
                neighbours.rebuilds,
            );
        }
    }
}

/// One element contact of the step: the force on the particle, the element's velocity at the
/// contact point, and the record.
type ElementContact = (PairForce, DVec3, ToolContactRecord);

/// The contact of particle `i` with element `e` of `tool`, if they touch; `shear` is the
/// pair's u_t, advanced.
fn element_contact(
    tool: &Tool,
    elements: &ToolElements,
    p: &Particles,
    (i, e): (usize, usize),
    shear: &mut DVec3,
    damping: &Damping,
    clock: &SimClock,
) -> Option<ElementContact> {
    let (r, re) = (p.radius[i], elements.radius);
    let centre = tool.to_world(elements.centres[e]);
    let d = centre - p.position[i];
    let distance = d.length();
    if distance >= r + re || distance == 0.0 {
        *shear = DVec3::ZERO;
        return None;
    }
    let n = d / distance;
    // The contact point on the element's surface; the element moves with the rigid tool, so
    // its surface there moves at the tool's velocity at that point.
    let point = centre - n * re;
    let tool_velocity = tool.velocity_at(point, clock.time);
    let kin = PairKinematics {
        normal: n,
        distance,
        relative_velocity: tool_velocity - (p.velocity[i] + p.angular_velocity[i].cross(n * r)),
    };
    let law = &tool.law;
    let dashpot = Dashpot::of(damping, law.damping_ratio, law.kn, law.kt, || p.mass[i]);
    let out = frictional_contact::<Spatial>(&kin, r, re, &tool.law, dashpot, *shear, clock.dt);
    *shear = out.shear;
    let touch = ToolTouch {
        normal: -n,
        overlap: r + re - distance,
        point,
        body_point: tool.rotation.inverse() * (point - tool.position),
        facet: e as u32,
    };
    let record = ToolContactRecord {
        particle: i as u32,
        touch,
        record: out.record.following(&ContactRecord::default(), clock.dt),
    };
    Some((out.force, tool_velocity, record))
}

/// Forces stage: frictional contact of every candidate pair of every element tool. The pair
/// forces are added to the particles and the tool's load in the pairs' order, so the result
/// does not depend on the thread count.
pub fn element_tool_forces(
    clock: Res<SimClock>,
    damping: Res<Damping>,
    mut assembly: Query<&mut Particles>,
    mut tools: Query<(
        &Tool,
        &ToolElements,
        &mut ElementContacts,
        &mut ToolLoad,
        &mut ToolContacts,
    )>,
) {
    for mut particles in &mut assembly {
        for (tool, elements, mut pairs, mut load, mut history) in &mut tools {
            let p = &*particles;
            let ElementContacts { pairs, shear, .. } = &mut *pairs;
            let contacts: Vec<ElementContact> = pairs
                .par_iter()
                .zip(shear.par_iter_mut())
                .with_min_len(64)
                .filter_map(|(&(i, e), shear)| {
                    let pair = (i as usize, e as usize);
                    element_contact(tool, elements, p, pair, shear, &damping, &clock)
                })
                .collect();
            let records = &mut history.records;
            crate::tools::apply_contacts(
                tool,
                contacts,
                &mut particles,
                &mut load,
                records,
                clock.dt,
            );
        }
    }
}
