//! O(N) neighbour search: a uniform cell grid builds a Verlet list of candidate pairs closer than
//! r_i + r_j + skin; the list is rebuilt as soon as any particle has moved more than skin/2 since
//! the last build, so no contact can appear between rebuilds without being listed.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::bonds::Bonds;
use crate::contacts::Contacts;
use crate::parallel::PARTICLES_PER_TASK;
use crate::params::Dimension;
use crate::particles::Particles;

/// Particles sorted into cubic cells (squares in 2D) by counting sort.
pub struct CellGrid {
    origin: DVec3,
    cell: f64,
    dims: [usize; 3],
    /// `cell_start[c]..cell_start[c + 1]` indexes `sorted` for the particles of cell c.
    cell_start: Vec<u32>,
    sorted: Vec<u32>,
}

impl CellGrid {
    /// A grid with cells of at least `min_cell` (m), over the particles' bounding box. Where that
    /// box would need more than about 8 cells per particle, the grid covers the bulk instead
    /// ([`bulk_box`]: a few fragments thrown far off would otherwise coarsen every cell), and
    /// the particles outside it fall into its boundary cells; only if the bulk itself is that
    /// sparse do the cells grow, to keep memory O(N).
    pub fn build(positions: &[DVec3], min_cell: f64, dim: Dimension) -> Self {
        let d = dim.spatial_dims();
        let budget = (8 * positions.len()).max(64) as f64;
        let cells_over = |(lo, hi): (DVec3, DVec3)| -> f64 {
            let extent = (hi - lo).max(DVec3::splat(min_cell));
            extent.to_array()[..d]
                .iter()
                .map(|e| e / min_cell)
                .product()
        };
        let mut bounds = bounding_box(positions);
        if cells_over(bounds) > budget {
            bounds = bulk_box(positions, d);
        }
        let (lo, hi) = bounds;
        let extent = (hi - lo).max(DVec3::splat(min_cell));
        let volume: f64 = extent.to_array()[..d].iter().product();
        let cell = min_cell.max((volume / budget).powf(1.0 / d as f64));
        let mut dims = [1usize; 3];
        for (k, n) in dims.iter_mut().enumerate().take(d) {
            *n = (extent[k] / cell).floor() as usize + 1;
        }
        let mut grid = Self {
            origin: lo,
            cell,
            dims,
            cell_start: Vec::new(),
            sorted: Vec::new(),
        };
        let cells: Vec<u32> = positions.iter().map(|&x| grid.cell_of(x) as u32).collect();
        let ncell = dims[0] * dims[1] * dims[2];
        let mut start = vec![0u32; ncell + 1];
        for &c in &cells {
            start[c as usize + 1] += 1;
        }
        for c in 0..ncell {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut sorted = vec![0u32; positions.len()];
        for (i, &c) in cells.iter().enumerate() {
            sorted[fill[c as usize] as usize] = i as u32;
            fill[c as usize] += 1;
        }
        grid.cell_start = start;
        grid.sorted = sorted;
        grid
    }

    /// The cells' edge (m).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    fn coords(&self, x: DVec3) -> [usize; 3] {
        cell_coords(x, self.origin, self.cell, self.dims)
    }

    fn cell_of(&self, x: DVec3) -> usize {
        let [a, b, c] = self.coords(x);
        (c * self.dims[1] + b) * self.dims[0] + a
    }

    /// Calls `f` with every particle in the cell of `x` and its neighbouring cells.
    pub fn for_each_near(&self, x: DVec3, mut f: impl FnMut(u32)) {
        let c = self.coords(x);
        let range = |k: usize| c[k].saturating_sub(1)..=(c[k] + 1).min(self.dims[k] - 1);
        for z in range(2) {
            for y in range(1) {
                for xx in range(0) {
                    let cell = (z * self.dims[1] + y) * self.dims[0] + xx;
                    let (s, e) = (self.cell_start[cell], self.cell_start[cell + 1]);
                    for &j in &self.sorted[s as usize..e as usize] {
                        f(j);
                    }
                }
            }
        }
    }
}

/// The smallest box holding every particle (zero without particles).
fn bounding_box(positions: &[DVec3]) -> (DVec3, DVec3) {
    if positions.is_empty() {
        return (DVec3::ZERO, DVec3::ZERO);
    }
    let start = (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN));
    positions
        .iter()
        .fold(start, |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

/// The part of each of the first `d` axes between the particles' 0.5 % and 99.5 % quantiles
/// (the particles' box on the others). Cell coordinates clamp into the grid monotonically on each
/// axis, so two particles within a cell of each other outside it still fall into the same or
/// neighbouring boundary cells, and the search stays complete.
fn bulk_box(positions: &[DVec3], d: usize) -> (DVec3, DVec3) {
    let (mut lo, mut hi) = bounding_box(positions);
    let n = positions.len();
    let (low, high) = (n / 200, n - 1 - n / 200);
    let mut values: Vec<f64> = Vec::with_capacity(n);
    for k in 0..d {
        values.clear();
        values.extend(positions.iter().map(|x| x[k]));
        lo[k] = *values.select_nth_unstable_by(low, f64::total_cmp).1;
        hi[k] = *values.select_nth_unstable_by(high, f64::total_cmp).1;
    }
    (lo, hi)
}

/// Integer coordinates of the cell of `x` in a grid of `dims` cells of edge `cell` from
/// `origin`, clamped into the grid.
pub fn cell_coords(x: DVec3, origin: DVec3, cell: f64, dims: [usize; 3]) -> [usize; 3] {
    let mut c = [0usize; 3];
    for k in 0..3 {
        let v = ((x[k] - origin[k]) / cell).floor();
        c[k] = (v.max(0.0) as usize).min(dims[k] - 1);
    }
    c
}

/// All pairs (i < j) with centre distance below r_i + r_j + `margin`, sorted by (i, j) and
/// without those `exclude` rejects. Parallel, and independent of the thread count.
pub fn candidate_pairs(
    positions: &[DVec3],
    radii: &[f64],
    margin: f64,
    dim: Dimension,
    exclude: impl Fn(usize, usize) -> bool + Sync,
) -> Vec<[u32; 2]> {
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    let grid = CellGrid::build(positions, 2.0 * r_max + margin, dim);
    const CHUNK: usize = 2048;
    let chunks: Vec<Vec<[u32; 2]>> = (0..positions.len().div_ceil(CHUNK))
        .into_par_iter()
        .map(|c| {
            let mut out = Vec::new();
            let mut near = Vec::new();
            for i in c * CHUNK..((c + 1) * CHUNK).min(positions.len()) {
                near.clear();
                let (xi, ri) = (positions[i], radii[i]);
                grid.for_each_near(xi, |j| {
                    let j = j as usize;
                    if j > i {
                        let reach = ri + radii[j] + margin;
                        if xi.distance_squared(positions[j]) < reach * reach && !exclude(i, j) {
                            near.push(j as u32);
                        }
                    }
                });
                near.sort_unstable();
                out.extend(near.iter().map(|&j| [i as u32, j]));
            }
            out
        })
        .collect();
    chunks.concat()
}

/// Verlet-list bookkeeping of an assembly.
#[derive(Component, Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct NeighbourList {
    /// Verlet skin (m): pairs closer than r_i + r_j + skin are listed.
    pub skin: f64,
    /// Positions at the last rebuild; empty before the first.
    reference: Vec<DVec3>,
    /// Number of rebuilds so far.
    pub rebuilds: u64,
}

impl NeighbourList {
    pub fn new(skin: f64) -> Self {
        Self {
            skin,
            reference: Vec::new(),
            rebuilds: 0,
        }
    }

    /// Whether some particle moved more than skin/2 since the last rebuild.
    pub fn needs_rebuild(&self, positions: &[DVec3]) -> bool {
        if self.reference.len() != positions.len() {
            return true;
        }
        let limit = 0.25 * self.skin * self.skin;
        positions
            .par_iter()
            .zip(self.reference.par_iter())
            .with_min_len(PARTICLES_PER_TASK)
            .any(|(a, b)| a.distance_squared(*b) > limit)
    }

    /// Rebuilds the unbonded candidate list of `contacts`.
    pub fn rebuild(
        &mut self,
        dim: Dimension,
        particles: &Particles,
        bonds: Option<&Bonds>,
        contacts: &mut Contacts,
    ) {
        let pairs = candidate_pairs(
            &particles.position,
            &particles.radius,
            self.skin,
            dim,
            |i, j| bonds.is_some_and(|b| b.bonded(i, j)),
        );
        contacts.replace(particles.len(), pairs);
        self.reference.clone_from(&particles.position);
        self.rebuilds += 1;
    }
}

/// Neighbours stage: rebuilds the Verlet list when the skin criterion says so.
pub fn update_neighbours(
    dim: Res<Dimension>,
    mut assembly: Query<(
        &Particles,
        Option<&Bonds>,
        &mut Contacts,
        &mut NeighbourList,
    )>,
) {
    for (particles, bonds, mut contacts, mut list) in &mut assembly {
        if list.needs_rebuild(&particles.position) {
            list.rebuild(*dim, particles, bonds, &mut contacts);
        }
    }
}
