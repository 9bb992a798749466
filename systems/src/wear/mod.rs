//! Tool wear (paper section 5, eqs 5–7) as a physics plugin: Archard's law with a hardness that
//! falls with temperature, accelerated by a scale factor, accumulated on the tool surface's
//! vertices, and the tool reshaped as it wears.
//!
//! Wear stage, every step: each sliding tool–rock contact of the step wears the volume
//! ΔV = S·(k/H(T))·|F_n|·|v_T|·Δt (eq 5 integrated over the step as in eq 7, with the contact's
//! force in place of p_n times its area), S the acceleration, k the material's dimensionless
//! wear constant, H(T) its hardness at the temperature of the tool node the contact heats (the
//! heat model's, or the room temperature without it). ΔV goes to the contacted facet's corners
//! by the contact point's barycentric weights.
//!
//! Reshape stage: every M steps, or as soon as a vertex's pending recession passes a fraction
//! of its shortest edge, every vertex moves inward along its normal by its pending volume over
//! the surface it stands for ([`reshape`]); the facet grid, the pseudo-normals and the tool's
//! thermal nodes follow. Contact and heat see the new shape from the next step.

pub mod elements;
pub mod remesh;
pub mod reshape;
pub mod zone;

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::heat::{HeatLedger, HeatParameters, ToolThermal};
use crate::params::SimClock;
use crate::plugin::Physics;
use crate::stages::mechanics_running;
use crate::tool_elements::ToolElements;
use crate::tool_geometry::ToolSurface;
use crate::tools::{Tool, ToolContacts, ToolFacets, ToolOrder};
use crate::{Simulation, Stage};

pub use elements::ElementWear;
pub use reshape::{recede, self_intersections, self_intersections_where, Recession, ReshapeRule};
pub use zone::WearZone;

/// 1 HV (kgf/mm²) in Pa.
pub const PA_PER_HV: f64 = 9.806_65e6;

/// The shortest edge the refined surface keeps, as a fraction of the resolution.
const MIN_EDGE: f64 = 0.3;

/// The temperature wear is evaluated at without the thermal model (°C).
pub const ROOM_C: f64 = 20.0;

/// Hardness against temperature: (°C, Pa) points in ascending temperature, interpolated
/// linearly and held at the end values beyond them.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct HardnessCurve {
    points: Vec<(f64, f64)>,
}

impl HardnessCurve {
    /// Checks that there is at least one point, temperatures strictly ascend and hardnesses are
    /// positive.
    pub fn new(points: Vec<(f64, f64)>) -> Result<Self, String> {
        if points.is_empty() {
            return Err("the hardness curve has no point; give at least one (°C, HV)".into());
        }
        for w in points.windows(2) {
            if w[1].0 <= w[0].0 {
                return Err(format!(
                    "the hardness curve's temperatures must ascend: {} °C follows {} °C",
                    w[1].0, w[0].0
                ));
            }
        }
        if let Some(&(t, h)) = points.iter().find(|p| !(p.1 > 0.0 && p.0.is_finite())) {
            return Err(format!(
                "the hardness at {t} °C is {h}; hardnesses must be positive numbers"
            ));
        }
        Ok(Self { points })
    }

    /// H(T) (Pa).
    pub fn at(&self, t_c: f64) -> f64 {
        let p = &self.points;
        let k = p.partition_point(|q| q.0 <= t_c);
        if k == 0 {
            return p[0].1;
        }
        if k == p.len() {
            return p[k - 1].1;
        }
        let ((t0, h0), (t1, h1)) = (p[k - 1], p[k]);
        h0 + (h1 - h0) * (t_c - t0) / (t1 - t0)
    }
}

/// A tool material's wear data.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WearMaterial {
    /// Archard's dimensionless wear constant k of eq (5).
    pub coefficient: f64,
    pub hardness: HardnessCurve,
}

impl WearMaterial {
    /// k/H(T): worn volume per unit of normal force times slip (m³/(N·m) = 1/Pa).
    pub fn volume_per_work(&self, t_c: f64) -> f64 {
        self.coefficient / self.hardness.at(t_c)
    }
}

/// A tool's wear materials: its body's and, within `length` of the body origin, its tip's (the
/// same split the thermal body uses).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ToolWearMaterials {
    pub body: WearMaterial,
    pub tip: Option<(WearMaterial, f64)>,
}

impl ToolWearMaterials {
    /// The material at body-frame point `p`.
    pub fn at(&self, p: DVec3) -> &WearMaterial {
        match &self.tip {
            Some((tip, length)) if p.length() <= *length => tip,
            _ => &self.body,
        }
    }
}

/// The wear model's parameters.
#[derive(Resource, Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WearParameters {
    /// S: multiplies every worn volume so that one simulated cut shows the wear of many.
    pub acceleration: f64,
    pub reshape: ReshapeRule,
}

/// The wear state of one tool, a component on its entity. Volumes are m³ (2D m² per m of
/// thickness).
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ToolWear {
    pub materials: ToolWearMaterials,
    /// Worn volume not yet taken off the surface, per vertex of the current surface.
    pub pending: Vec<f64>,
    /// Total volume worn since the start.
    pub worn_volume: f64,
    /// Volume the reshaping has taken off the surface (the enclosed volume lost).
    pub removed_volume: f64,
    /// The enclosed volume at the start.
    pub initial_volume: f64,
    /// The surface at the start, to measure the wear depth against.
    pub initial: ToolFacets,
    /// Distance of each current vertex inside the initial surface (m), as of the last reshape.
    pub depth: Vec<f64>,
    /// Reshapes done, vertex moves shortened (by the cap or to keep a facet from flipping),
    /// reshapes undone because a facet would have flipped, 2D segments merged.
    pub counts: ReshapeCounts,
    /// Thermal nodes cut away with the worn material.
    pub nodes_removed: usize,
    /// The part of the surface refined to the wear resolution, the part that meets the rock.
    #[serde(default)]
    pub zone: WearZone,
    vertex_area: Vec<f64>,
    shortest_edge: Vec<f64>,
    steps_since_reshape: u64,
    due: bool,
}

/// What the reshaping did, counted over the run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ReshapeCounts {
    pub reshapes: u64,
    pub limited_moves: u64,
    /// Of the limited moves, those the cap shortened.
    #[serde(default)]
    pub capped_moves: u64,
    pub undone: u64,
    pub merged_segments: u64,
}

impl ToolWear {
    pub fn new(materials: ToolWearMaterials, facets: &ToolFacets, zone: WearZone) -> Self {
        let surface = &facets.surface;
        Self {
            materials,
            pending: vec![0.0; surface.vertices.len()],
            worn_volume: 0.0,
            removed_volume: 0.0,
            initial_volume: surface.enclosed(),
            initial: facets.clone(),
            depth: vec![0.0; surface.vertices.len()],
            counts: ReshapeCounts::default(),
            nodes_removed: 0,
            zone,
            vertex_area: surface.vertex_areas(),
            shortest_edge: surface.shortest_edges(),
            steps_since_reshape: 0,
            due: false,
        }
    }

    /// The deepest point of wear (m).
    pub fn max_depth(&self) -> f64 {
        self.depth.iter().cloned().fold(0.0, f64::max)
    }

    /// The shortest edge at any vertex that has receded (m): the cap on a reshape's move is a
    /// fraction of it. `None` before the first recession.
    pub fn shortest_worn_edge(&self) -> Option<f64> {
        (0..self.depth.len())
            .filter(|&v| self.depth[v] > 0.0)
            .map(|v| self.shortest_edge[v])
            .reduce(f64::min)
    }

    /// A rim's radial wear (m), as a gauge reads it: the largest loss of the rim's outer radius
    /// in any sector of about four edges' arc (the outermost vertex of the sector now against
    /// the outermost at the start). `None` for a tool refined whole, or once 2D segments have
    /// merged (the vertices are no longer the initial ones).
    pub fn radial_wear(&self, now: &ToolSurface) -> Option<f64> {
        let start = &self.initial.surface.vertices;
        if start.len() != now.vertices.len() {
            return None;
        }
        let WearZone::Rim {
            axle_point, axle, ..
        } = self.zone
        else {
            return None;
        };
        let across = axle.any_orthonormal_vector();
        let angle = |p: DVec3| {
            let d = p - axle_point;
            d.dot(axle.cross(across)).atan2(d.dot(across))
        };
        let in_zone: Vec<usize> = (0..start.len())
            .filter(|&v| self.zone.contains(start[v]))
            .collect();
        let mut edges: Vec<f64> = in_zone.iter().map(|&v| self.shortest_edge[v]).collect();
        edges.sort_by(f64::total_cmp);
        let rim = in_zone
            .iter()
            .filter_map(|&v| self.zone.radius(start[v]))
            .fold(0.0, f64::max);
        let sector = 4.0 * edges.get(edges.len() / 2)? / rim;
        let sectors = (std::f64::consts::TAU / sector).floor().max(1.0) as usize;
        let mut outer = vec![(0.0_f64, 0.0_f64); sectors];
        for &v in &in_zone {
            let turn = (angle(start[v]) / std::f64::consts::TAU).rem_euclid(1.0);
            let k = ((turn * sectors as f64) as usize).min(sectors - 1);
            let (r0, r) = (
                self.zone.radius(start[v])?,
                self.zone.radius(now.vertices[v])?,
            );
            outer[k] = (outer[k].0.max(r0), outer[k].1.max(r));
        }
        Some(outer.iter().map(|(r0, r)| r0 - r).fold(0.0, f64::max))
    }

    /// The surface each vertex stands for (m²; 2D m per m), kept current by the reshapes.
    pub fn vertex_areas(&self) -> &[f64] {
        &self.vertex_area
    }

    /// Volume worn but not yet taken off the surface.
    pub fn pending_volume(&self) -> f64 {
        self.pending.iter().sum()
    }

    /// Adds `volume` at vertex `v`; flags a reshape when its pending recession crosses the
    /// trigger fraction of its shortest edge (a vertex whose move was capped stays above it
    /// and waits for the interval).
    fn deposit(&mut self, v: usize, volume: f64, trigger_fraction: f64) {
        let threshold = trigger_fraction * self.shortest_edge[v] * self.vertex_area[v];
        let below = self.pending[v] <= threshold;
        self.pending[v] += volume;
        if below && self.pending[v] > threshold {
            self.due = true;
        }
    }

    /// Recomputes the area and shortest edge of the vertices around `moved` (those sharing a
    /// facet with one).
    fn refresh_vertex_measures(&mut self, facets: &ToolFacets, moved: &[usize]) {
        let (s, topology) = (&facets.surface, &facets.topology);
        let corners = s.corner_count();
        let mut around: Vec<usize> = moved
            .iter()
            .flat_map(|&v| topology.facets_at(v))
            .flat_map(|&k| s.facets[k as usize][..corners].iter().map(|&u| u as usize))
            .collect();
        around.sort_unstable();
        around.dedup();
        for v in around {
            let mut area = 0.0;
            let mut shortest = f64::INFINITY;
            for &k in topology.facets_at(v) {
                let f = s.facets[k as usize];
                area += s.facet_size(k as usize) / corners as f64;
                for &u in &f[..corners] {
                    if u as usize != v {
                        shortest = shortest.min(s.vertices[v].distance(s.vertices[u as usize]));
                    }
                }
            }
            self.vertex_area[v] = area;
            self.shortest_edge[v] = shortest;
        }
    }
}

/// The wear model: one [`ToolWearMaterials`] per tool in [`ToolOrder`]. Building it refines
/// each surface tool's surface where it can meet the rock ([`zone`]) so that no edge there is
/// longer than `resolution` (m), and collapses the edges shorter than [`MIN_EDGE`] of it
/// ([`remesh`]): wear is resolved on the vertices. A tool made of elements wears element by
/// element instead ([`elements`]).
pub struct WearPlugin {
    pub parameters: WearParameters,
    pub tools: Vec<ToolWearMaterials>,
    pub resolution: f64,
}

impl WearPlugin {
    /// For each tool of `sim` in [`ToolOrder`], about how many vertices its refined surface
    /// would have ([`ToolSurface::refined_vertex_estimate`] over its [`WearZone`]); `None` for
    /// a tool made of elements, which is not refined. Building allocates them, so a scene can
    /// be refused first.
    pub fn refined_vertex_estimates(&self, sim: &Simulation) -> Vec<Option<f64>> {
        let p = sim.particles();
        sim.world
            .resource::<ToolOrder>()
            .0
            .iter()
            .map(|&e| {
                let entity = sim.world.entity(e);
                if entity.contains::<ToolElements>() {
                    return None;
                }
                let facets = entity.get::<ToolFacets>().expect("a tool has facets");
                let tool = entity.get::<Tool>().expect("a tool");
                let zone = WearZone::of(tool, &facets.surface, &p.position, &p.radius);
                Some(
                    facets
                        .surface
                        .refined_vertex_estimate(self.resolution, &|x| zone.contains(x)),
                )
            })
            .collect()
    }
}

impl Physics for WearPlugin {
    fn build(self, sim: &mut Simulation) {
        let order = sim.world.resource::<ToolOrder>().0.clone();
        assert_eq!(
            order.len(),
            self.tools.len(),
            "wear materials for every tool"
        );
        let (positions, radii) = {
            let p = sim.particles();
            (p.position.clone(), p.radius.clone())
        };
        for (e, materials) in order.into_iter().zip(self.tools) {
            let mut entity = sim.world.entity_mut(e);
            if let Some(elements) = entity.get::<ToolElements>() {
                let wear = ElementWear::new(materials, elements);
                entity.insert(wear);
                continue;
            }
            let facets = entity.get::<ToolFacets>().expect("a tool has facets");
            // Cells about twice the refined facets' size keep a few facets in each.
            let cell = facets.grid.cell().min(2.0 * self.resolution);
            let tool = entity.get::<Tool>().expect("a tool");
            let zone = WearZone::of(tool, &facets.surface, &positions, &radii);
            let refined = facets
                .surface
                .refined_within(self.resolution, &|p| zone.contains(p));
            let refined = remesh::without_short_edges(&refined, MIN_EDGE * self.resolution);
            let refined = ToolFacets::new(refined, cell);
            let wear = ToolWear::new(materials, &refined, zone);
            entity.insert((refined, wear));
        }
        sim.world.insert_resource(self.parameters);
        sim.save_component::<ToolWear>()
            .save_component::<ElementWear>()
            .rebuilt::<WearParameters>();
        sim.schedule.add_systems((
            accumulate_wear
                .run_if(mechanics_running)
                .in_set(Stage::Wear),
            reshape_tools.in_set(Stage::Reshape),
            elements::accumulate_element_wear
                .run_if(mechanics_running)
                .in_set(Stage::Wear),
            elements::remove_worn_elements.in_set(Stage::Reshape),
        ));
    }
}

/// Wear stage: the worn volume of every sliding contact of the step, onto the facet corners.
pub fn accumulate_wear(
    clock: Res<SimClock>,
    params: Res<WearParameters>,
    mut tools: Query<
        (
            &ToolFacets,
            &ToolContacts,
            &mut ToolWear,
            Option<&ToolThermal>,
        ),
        With<Tool>,
    >,
) {
    for (facets, contacts, mut wear, thermal) in &mut tools {
        let surface = &facets.surface;
        let corners = surface.corner_count();
        for (k, rec) in contacts.records.iter().enumerate() {
            if !rec.record.sliding {
                continue;
            }
            let t_c = thermal.map_or(ROOM_C, |b| b.temperature[b.contact_nodes[k] as usize]);
            let point = rec.touch.body_point;
            let slip = rec.record.slip_velocity.length() * clock.dt;
            let volume = params.acceleration
                * wear.materials.at(point).volume_per_work(t_c)
                * rec.record.normal_force.abs()
                * slip;
            wear.worn_volume += volume;
            let facet = rec.touch.facet as usize;
            let weights = surface.barycentric(facet, point);
            for (&v, w) in surface.facets[facet][..corners].iter().zip(weights) {
                wear.deposit(v as usize, w * volume, params.reshape.trigger_fraction);
            }
        }
    }
}

/// Reshape stage: when due, takes each tool's pending wear off its surface and rebuilds what
/// depends on the surface (facet grid, pseudo-normals, thermal nodes).
pub fn reshape_tools(
    params: Res<WearParameters>,
    heat: Option<Res<HeatParameters>>,
    mut ledger: Option<ResMut<HeatLedger>>,
    mut tools: Query<(&mut ToolFacets, &mut ToolWear, Option<&mut ToolThermal>), With<Tool>>,
) {
    let rule = params.reshape;
    for (mut facets, mut wear, thermal) in &mut tools {
        wear.steps_since_reshape += 1;
        // A trigger waits a tenth of the interval at least, so that a stream of vertices
        // passing it one after the other does not reshape every step.
        let triggered = wear.due && wear.steps_since_reshape >= (rule.interval / 10).max(1);
        if !(triggered || wear.steps_since_reshape >= rule.interval) {
            continue;
        }
        wear.steps_since_reshape = 0;
        wear.due = false;
        if wear.pending_volume() <= 0.0 {
            continue;
        }
        let wear = &mut *wear;
        let settled = wear.initial_volume - wear.worn_volume;
        let mut depth = wear.depth.clone();
        let Some((surface, done)) = recede(&facets, &mut wear.pending, &mut depth, settled, &rule)
        else {
            wear.counts.undone += 1;
            continue;
        };
        wear.counts.reshapes += 1;
        wear.counts.limited_moves += done.limited_moves;
        wear.counts.capped_moves += done.capped_moves;
        wear.counts.merged_segments += done.merged_segments;
        wear.removed_volume = wear.initial_volume - surface.enclosed();
        if done.merged_segments > 0 {
            *facets = ToolFacets::new(surface, facets.grid.cell());
            wear.depth = depths(&wear.initial, &facets.surface.vertices);
        } else {
            facets.move_vertices(surface.vertices, &done.moved);
            let moved: Vec<DVec3> = done
                .moved
                .iter()
                .map(|&v| facets.surface.vertices[v])
                .collect();
            for (&v, d) in done.moved.iter().zip(depths(&wear.initial, &moved)) {
                wear.depth[v] = d;
            }
        }
        if done.merged_segments > 0 {
            wear.vertex_area = facets.surface.vertex_areas();
            wear.shortest_edge = facets.surface.shortest_edges();
        } else {
            wear.refresh_vertex_measures(&facets, &done.moved);
        }
        if let Some(mut body) = thermal {
            let reference = heat.as_ref().map_or(ROOM_C, |h| h.initial_c);
            let (removed, heat_j) = body.cut_away(&facets, done.region, reference);
            wear.nodes_removed += removed;
            if let Some(ledger) = ledger.as_mut() {
                ledger.worn_away_j += heat_j;
            }
        }
    }
}

/// How far each of `points` lies inside the surface of `initial` (m; 0 outside it).
pub fn depths(initial: &ToolFacets, points: &[DVec3]) -> Vec<f64> {
    let reach = initial.grid.cell();
    points
        .iter()
        .map(|&x| {
            let mut r = reach;
            loop {
                if let Some(hit) = initial.grid.closest(&initial.surface, x, r) {
                    if hit.distance <= r {
                        let n = initial
                            .pseudo_normals
                            .at(&initial.surface, hit.facet, hit.feature);
                        let inside = (x - hit.point).dot(n) < 0.0;
                        return if inside { hit.distance } else { 0.0 };
                    }
                }
                r *= 2.0;
                if r > 1e3 * reach.max(initial.surface.reach()) {
                    return 0.0;
                }
            }
        })
        .collect()
}
