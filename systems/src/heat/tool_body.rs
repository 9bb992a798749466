//! The thermal body of a rigid tool: its volume (2D section, 3D closed mesh) filled with thermal
//! nodes on a square (cubic) lattice, conduction between face-neighbouring nodes (k·A/L), the
//! surface nodes that take heat from contacts and lose it by convection.

use std::collections::VecDeque;

use bevy_ecs::prelude::*;
use glam::DVec3;

use crate::params::Dimension;
use crate::tools::ToolFacets;

use super::ThermalSolid;

/// The most nodes a tool's thermal body may have; a finer spacing is refused with an error.
pub const MAX_NODES: usize = 2_000_000;

/// A second material for the part of the tool within `length` of its body origin (a pick's
/// carbide tip in a steel body).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TipMaterial {
    pub solid: ThermalSolid,
    /// m
    pub length: f64,
}

/// What a tool's contacts gave each of its thermal nodes, summed since the start.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ContactHeat {
    /// Heat received (J; 2D per m of thickness): the tool's share of the friction heat plus
    /// what conduction across the contact brought from the rock (negative when it took).
    pub heat_j: Vec<f64>,
    /// Σ H·Δt of the contact conductances (J/K; 2D per m): divided by a duration, the mean
    /// conductance to the rock.
    pub conductance_j_per_k: Vec<f64>,
    /// When a contact first heated the tool (s).
    pub first_contact_s: Option<f64>,
}

impl ContactHeat {
    fn zero(nodes: usize) -> Self {
        Self {
            heat_j: vec![0.0; nodes],
            conductance_j_per_k: vec![0.0; nodes],
            first_contact_s: None,
        }
    }
}

/// Thermal nodes of one tool, in its body frame. A component on the tool's entity.
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct ToolThermal {
    /// Lattice spacing h (m).
    pub spacing: f64,
    /// Node centres, body frame (m).
    pub nodes: Vec<DVec3>,
    /// °C
    pub temperature: Vec<f64>,
    /// m·c of each node (J/K; 2D per m of thickness).
    pub capacity: Vec<f64>,
    /// Conductivity of each node's material (W/(m·K)).
    pub conductivity: Vec<f64>,
    /// Effusivity √(kρc) of each node's material (W·s^½/(m²·K)).
    pub effusivity: Vec<f64>,
    /// Node pairs and their conductance (W/K).
    pub links: Vec<(u32, u32, f64)>,
    /// Area a node loses heat through by convection (m²; 2D m per m of thickness); 0 inside.
    pub surface_area: Vec<f64>,
    /// The nodes the tool's contacts of the last step heated.
    pub contact_nodes: Vec<u32>,
    /// What the contacts gave each node since the start: the heat (J, friction share and
    /// conduction from the rock) and Σ H·Δt of their conductance to the rock (J/K). The thermal
    /// horizon reads its mean heat input from them.
    pub received: ContactHeat,
    /// Node index of every lattice cell (`u32::MAX` outside the tool).
    lattice: Vec<u32>,
    origin: DVec3,
    dims: [usize; 3],
}

impl ToolThermal {
    /// Fills the closed surface of `facets` with nodes `spacing` apart, all at `initial_c`.
    /// Capacities are scaled so that the body's heat capacity is ρc times the exact enclosed
    /// volume, and surface areas so that they add up to the exact surface.
    pub fn build(
        facets: &ToolFacets,
        spacing: f64,
        body: ThermalSolid,
        tip: Option<TipMaterial>,
        initial_c: f64,
    ) -> Result<Self, String> {
        let surface = &facets.surface;
        let lattice = Lattice::over(facets, spacing)?;
        let d = lattice.d;
        let inside = classify(facets, &lattice);
        let mut cells = vec![u32::MAX; lattice.count()];
        let mut nodes = Vec::new();
        for (cell, &is_in) in inside.iter().enumerate() {
            if is_in {
                cells[cell] = nodes.len() as u32;
                nodes.push(lattice.centre(cell));
            }
        }
        let (lattice, origin, dims) = (cells, lattice.origin, lattice.dims);
        if nodes.is_empty() {
            return Err(format!(
                "a thermal node spacing of {spacing:e} m places no node inside the tool; use a spacing below its thickness"
            ));
        }
        if nodes.len() > MAX_NODES {
            return Err(format!(
                "{} thermal nodes exceed {MAX_NODES}; use a larger node spacing than {spacing:e} m",
                nodes.len()
            ));
        }
        let solid_of = |x: DVec3| match tip {
            Some(t) if x.length() <= t.length => t.solid,
            _ => body,
        };
        let solids: Vec<ThermalSolid> = nodes.iter().map(|&x| solid_of(x)).collect();
        let node_volume = surface.enclosed() / nodes.len() as f64;
        let mut links = Vec::new();
        for (cell, &n) in lattice.iter().enumerate() {
            if n == u32::MAX {
                continue;
            }
            let c = unflatten(cell, dims);
            for k in 0..d {
                let neighbour = offset(c, k, 1, dims).map(|c| lattice[flatten(c, dims)]);
                if let Some(m) = neighbour.filter(|&m| m != u32::MAX) {
                    let (a, b) = (solids[n as usize], solids[m as usize]);
                    let k_link =
                        2.0 * a.conductivity * b.conductivity / (a.conductivity + b.conductivity);
                    // k·A/L with A = h^(d−1) (per unit thickness in 2D), L = h.
                    links.push((n, m, k_link * spacing.powi(d as i32 - 2)));
                }
            }
        }
        let count = nodes.len();
        let mut body = Self {
            spacing,
            temperature: vec![initial_c; nodes.len()],
            capacity: solids
                .iter()
                .map(|s| s.volumetric_heat() * node_volume)
                .collect(),
            conductivity: solids.iter().map(|s| s.conductivity).collect(),
            effusivity: solids.iter().map(|s| s.effusivity()).collect(),
            surface_area: Vec::new(),
            nodes,
            links,
            contact_nodes: Vec::new(),
            received: ContactHeat::default(),
            lattice,
            origin,
            dims,
        };
        body.spread_surface_area(facets.surface.area());
        body.received = ContactHeat::zero(count);
        Ok(body)
    }

    /// Shares `area` (the exact surface) among the nodes in proportion to their lattice faces
    /// that have no node beyond them.
    fn spread_surface_area(&mut self, area: f64) {
        let exposed = self.exposed_faces();
        let faces: u32 = exposed.iter().sum();
        let per_face = area / faces.max(1) as f64;
        self.surface_area = exposed.iter().map(|&f| f as f64 * per_face).collect();
    }

    /// Each node's lattice faces that have no node beyond them.
    fn exposed_faces(&self) -> Vec<u32> {
        let d = if self.dims[2] == 1 { 2 } else { 3 };
        let mut exposed = vec![0u32; self.nodes.len()];
        for (cell, &n) in self.lattice.iter().enumerate() {
            if n == u32::MAX {
                continue;
            }
            let c = unflatten(cell, self.dims);
            for k in 0..d {
                for step in [-1i64, 1] {
                    let neighbour =
                        offset(c, k, step, self.dims).map(|c| self.lattice[flatten(c, self.dims)]);
                    if neighbour.is_none_or(|m| m == u32::MAX) {
                        exposed[n as usize] += 1;
                    }
                }
            }
        }
        exposed
    }

    /// Removes the nodes in the body-frame box `region` whose centres the (worn) surface of
    /// `facets` no longer holds; returns how many were removed and the heat they carried above
    /// `reference_c` (J). The remaining nodes keep their temperatures and capacities; surface
    /// areas are shared out again over the new surface.
    pub fn cut_away(
        &mut self,
        facets: &ToolFacets,
        region: (DVec3, DVec3),
        reference_c: f64,
    ) -> (usize, f64) {
        let reach = 2.0 * self.spacing;
        let (lo, hi) = (region.0 - reach, region.1 + reach);
        let d = if self.dims[2] == 1 { 2 } else { 3 };
        let outside: Vec<bool> = self
            .nodes
            .iter()
            .map(|&x| {
                (0..d).all(|k| x[k] >= lo[k] && x[k] <= hi[k])
                    && facets
                        .grid
                        .closest(&facets.surface, x, reach)
                        .filter(|hit| hit.distance <= reach)
                        .is_some_and(|hit| {
                            let n =
                                facets
                                    .pseudo_normals
                                    .at(&facets.surface, hit.facet, hit.feature);
                            (x - hit.point).dot(n) >= 0.0
                        })
            })
            .collect();
        let removed = outside.iter().filter(|&&o| o).count();
        if removed == 0 || removed == self.nodes.len() {
            return (0, 0.0);
        }
        let heat = self.remove_nodes(&outside, reference_c);
        self.spread_surface_area(facets.surface.area());
        (removed, heat)
    }

    /// Removes the nodes flagged in `remove` (one flag per node) and returns the heat they
    /// carried above `reference_c` (J). The remaining nodes keep their order, temperatures,
    /// capacities and the links between them; the convective surface is shared out again over
    /// the lattice faces now exposed, at the same area per face as before.
    pub fn remove_nodes(&mut self, remove: &[bool], reference_c: f64) -> f64 {
        assert_eq!(remove.len(), self.nodes.len(), "one flag per node");
        let faces: u32 = self.exposed_faces().iter().sum();
        let per_face = self.surface_area.iter().sum::<f64>() / faces.max(1) as f64;
        let mut heat = 0.0;
        let mut renumber = vec![u32::MAX; self.nodes.len()];
        let mut kept = 0u32;
        for (n, &out) in remove.iter().enumerate() {
            if out {
                heat += self.capacity[n] * (self.temperature[n] - reference_c);
            } else {
                renumber[n] = kept;
                kept += 1;
            }
        }
        let keep = |v: &mut Vec<f64>| {
            let mut k = 0;
            v.retain(|_| {
                k += 1;
                !remove[k - 1]
            });
        };
        keep(&mut self.temperature);
        keep(&mut self.capacity);
        keep(&mut self.conductivity);
        keep(&mut self.effusivity);
        let removed_nodes: Vec<DVec3> = (0..self.nodes.len())
            .filter(|&n| remove[n])
            .map(|n| self.nodes[n])
            .collect();
        let mut k = 0;
        self.nodes.retain(|_| {
            k += 1;
            !remove[k - 1]
        });
        for cell in &mut self.lattice {
            if *cell != u32::MAX {
                *cell = renumber[*cell as usize];
            }
        }
        self.links = self
            .links
            .iter()
            .filter_map(|&(a, b, h)| {
                let (a, b) = (renumber[a as usize], renumber[b as usize]);
                (a != u32::MAX && b != u32::MAX).then_some((a, b, h))
            })
            .collect();
        self.contact_nodes.clear();
        self.surface_area = self
            .exposed_faces()
            .iter()
            .map(|&f| f as f64 * per_face)
            .collect();
        self.received = self.received_kept(removed_nodes, remove);
        heat
    }

    /// The contact records of the nodes kept after removing those flagged in `remove` (the
    /// body already renumbered), each removed node's record added to the surface node now
    /// nearest it, so that the heat the surface took is kept.
    fn received_kept(&self, removed_nodes: Vec<DVec3>, remove: &[bool]) -> ContactHeat {
        let mut kept = ContactHeat {
            first_contact_s: self.received.first_contact_s,
            ..ContactHeat::zero(self.nodes.len())
        };
        let mut moved = 0;
        for (n, &out) in remove.iter().enumerate() {
            let target = if out {
                let target = self.nearest_surface_node(removed_nodes[moved]);
                moved += 1;
                target
            } else {
                n - moved
            };
            kept.heat_j[target] += self.received.heat_j[n];
            kept.conductance_j_per_k[target] += self.received.conductance_j_per_k[n];
        }
        kept
    }

    /// The surface node nearest to a body-frame point (where a contact's heat enters).
    pub fn nearest_surface_node(&self, p: DVec3) -> usize {
        let d = if self.dims[2] == 1 { 2 } else { 3 };
        let mut c = [0usize; 3];
        for k in 0..d {
            let v = ((p[k] - self.origin[k]) / self.spacing).floor();
            c[k] = (v.max(0.0) as usize).min(self.dims[k] - 1);
        }
        let mut best: Option<(f64, usize)> = None;
        for ring in 0..=3i64 {
            for_each_in_ring(c, ring, d, self.dims, |cell| {
                let n = self.lattice[cell];
                if n != u32::MAX && self.surface_area[n as usize] > 0.0 {
                    let dist = self.nodes[n as usize].distance_squared(p);
                    if best.is_none_or(|(b, _)| dist < b) {
                        best = Some((dist, n as usize));
                    }
                }
            });
            if best.is_some() {
                break;
            }
        }
        best.map(|(_, n)| n).unwrap_or_else(|| {
            (0..self.nodes.len())
                .filter(|&n| self.surface_area[n] > 0.0)
                .min_by(|&a, &b| {
                    let (da, db) = (self.nodes[a].distance(p), self.nodes[b].distance(p));
                    da.total_cmp(&db)
                })
                .expect("a tool body has surface nodes")
        })
    }

    /// Heat stored above `reference_c` (J).
    pub fn stored_above(&self, reference_c: f64) -> f64 {
        self.temperature
            .iter()
            .zip(&self.capacity)
            .map(|(t, c)| c * (t - reference_c))
            .sum()
    }

    /// Peak and capacity-weighted mean temperature (°C).
    pub fn peak_and_mean(&self) -> (f64, f64) {
        let peak = self
            .temperature
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max);
        let total: f64 = self.capacity.iter().sum();
        (peak, self.stored_above(0.0) / total)
    }
}

/// A square (2D) or cubic (3D) lattice of spacing h over a tool's box, reaching 2h beyond it on
/// every side; cells are numbered x fastest, then y, then z.
struct Lattice {
    origin: DVec3,
    dims: [usize; 3],
    spacing: f64,
    /// Spatial dimensions (2 or 3).
    d: usize,
}

impl Lattice {
    /// The lattice of spacing `spacing` over the box of `facets`; refused when it would need
    /// far more cells than [`MAX_NODES`].
    fn over(facets: &ToolFacets, spacing: f64) -> Result<Self, String> {
        let dim = facets.surface.dimension;
        let d = dim.spatial_dims();
        let (lo, hi) = facets.grid.bounds();
        let mut origin = lo - DVec3::splat(2.0 * spacing);
        if dim == Dimension::D2 {
            origin.z = 0.0;
        }
        let mut dims = [1usize; 3];
        let mut count = 1usize;
        for (k, n) in dims.iter_mut().enumerate().take(d) {
            *n = ((hi[k] - lo[k]) / spacing).ceil() as usize + 5;
            count = count.saturating_mul(*n);
        }
        if count > MAX_NODES * 4 {
            return Err(format!(
                "a lattice spacing of {spacing:e} m would need about {count} lattice cells; use a spacing of at least {:.1e} m",
                spacing * (count as f64 / MAX_NODES as f64).powf(1.0 / d as f64)
            ));
        }
        Ok(Self {
            origin,
            dims,
            spacing,
            d,
        })
    }

    fn count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    /// The centre of cell `cell` (body frame, m).
    fn centre(&self, cell: usize) -> DVec3 {
        let c = unflatten(cell, self.dims);
        let mut x = self.origin;
        for k in 0..self.d {
            x[k] += (c[k] as f64 + 0.5) * self.spacing;
        }
        x
    }
}

/// The centres of the lattice cells `spacing` apart that lie inside the closed surface of
/// `facets`, in the lattice's order: the thermal nodes of [`ToolThermal::build`] with that
/// spacing, node for node, and the discrete elements of a tool made of elements
/// ([`crate::tool_elements`]).
pub fn lattice_centres(facets: &ToolFacets, spacing: f64) -> Result<Vec<DVec3>, String> {
    let lattice = Lattice::over(facets, spacing)?;
    Ok(classify(facets, &lattice)
        .into_iter()
        .enumerate()
        .filter(|&(_, inside)| inside)
        .map(|(cell, _)| lattice.centre(cell))
        .collect())
}

/// Whether each lattice cell's centre lies inside the surface: cells within 2h of the surface by
/// the pseudo-normal at their closest point, the others by a flood fill from the lattice's
/// border (which lies 2h outside the surface's box, so it is outside).
fn classify(facets: &ToolFacets, lattice: &Lattice) -> Vec<bool> {
    let (dims, d, spacing) = (lattice.dims, lattice.d, lattice.spacing);
    #[derive(Clone, Copy, PartialEq)]
    enum Class {
        Unknown,
        Inside,
        Outside,
    }
    let count = lattice.count();
    let mut class: Vec<Class> = (0..count)
        .map(|cell| {
            let q = lattice.centre(cell);
            match facets.grid.closest(&facets.surface, q, 2.0 * spacing) {
                Some(hit) if hit.distance <= 2.0 * spacing => {
                    let n = facets
                        .pseudo_normals
                        .at(&facets.surface, hit.facet, hit.feature);
                    if (q - hit.point).dot(n) < 0.0 {
                        Class::Inside
                    } else {
                        Class::Outside
                    }
                }
                _ => Class::Unknown,
            }
        })
        .collect();
    let mut queue: VecDeque<usize> = (0..count)
        .filter(|&cell| {
            let c = unflatten(cell, dims);
            (0..d).any(|k| c[k] == 0 || c[k] == dims[k] - 1) && class[cell] == Class::Unknown
        })
        .collect();
    for &cell in &queue {
        class[cell] = Class::Outside;
    }
    while let Some(cell) = queue.pop_front() {
        let c = unflatten(cell, dims);
        for k in 0..d {
            for step in [-1i64, 1] {
                if let Some(nc) = offset(c, k, step, dims) {
                    let n = flatten(nc, dims);
                    if class[n] == Class::Unknown {
                        class[n] = Class::Outside;
                        queue.push_back(n);
                    }
                }
            }
        }
    }
    class.into_iter().map(|c| c != Class::Outside).collect()
}

fn flatten(c: [usize; 3], dims: [usize; 3]) -> usize {
    (c[2] * dims[1] + c[1]) * dims[0] + c[0]
}

fn unflatten(cell: usize, dims: [usize; 3]) -> [usize; 3] {
    [
        cell % dims[0],
        (cell / dims[0]) % dims[1],
        cell / (dims[0] * dims[1]),
    ]
}

fn offset(c: [usize; 3], k: usize, step: i64, dims: [usize; 3]) -> Option<[usize; 3]> {
    let v = c[k] as i64 + step;
    (v >= 0 && (v as usize) < dims[k]).then(|| {
        let mut n = c;
        n[k] = v as usize;
        n
    })
}

/// Calls `f` with every cell on the surface of the (2·ring + 1)-wide box around `c`.
fn for_each_in_ring(
    c: [usize; 3],
    ring: i64,
    d: usize,
    dims: [usize; 3],
    mut f: impl FnMut(usize),
) {
    let span = |k: usize| {
        if k < d {
            -ring..=ring
        } else {
            0..=0
        }
    };
    for dz in span(2) {
        for dy in span(1) {
            for dx in span(0) {
                if dx.abs().max(dy.abs()).max(dz.abs()) != ring {
                    continue;
                }
                let q = [c[0] as i64 + dx, c[1] as i64 + dy, c[2] as i64 + dz];
                if (0..3).all(|k| q[k] >= 0 && (q[k] as usize) < dims[k]) {
                    f(flatten(q.map(|v| v as usize), dims));
                }
            }
        }
    }
}
