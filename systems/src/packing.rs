//! Rock specimens filled with particles: a random dense packing of discs or spheres with a radius
//! range and a seed, and regular hexagonal (2D) and face-centred cubic (3D) packings.
//!
//! The random packing draws radii uniformly in [r_min, r_max] until the particles' volume is the
//! target solid fraction of the region, scatters them at random with shrunken radii, and then
//! removes overlaps by repeated geometric relaxation (each overlapping pair is pushed apart along
//! its normal, the smaller particle moving more) while the radii grow back to full size.

use glam::DVec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::interaction::Incidence;
use crate::neighbours::{candidate_pairs, CellGrid};
use crate::params::Dimension;
use crate::rng::SplitMix64;

/// Coordinate axis of a cylinder.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axis {
    X,
    Y,
    Z,
}

impl Axis {
    fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }
}

/// The shape a specimen fills (m). In 2D the z coordinates are ignored.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Region {
    /// Axis-aligned box (a rectangle in 2D).
    Box { min: DVec3, max: DVec3 },
    /// 3D cylinder along `axis`, centred at `center`.
    Cylinder {
        center: DVec3,
        axis: Axis,
        radius: f64,
        length: f64,
    },
    /// 2D disc (a circle in the x–y plane).
    Disc { center: DVec3, radius: f64 },
}

impl Region {
    /// Volume (m³; in 2D area times unit thickness).
    pub fn volume(&self, dim: Dimension) -> f64 {
        use std::f64::consts::PI;
        match *self {
            Region::Box { min, max } => {
                let e = max - min;
                match dim {
                    Dimension::D2 => e.x * e.y,
                    Dimension::D3 => e.x * e.y * e.z,
                }
            }
            Region::Cylinder { radius, length, .. } => PI * radius * radius * length,
            Region::Disc { radius, .. } => PI * radius * radius,
        }
    }

    /// Bounding box (min, max).
    pub fn bounds(&self) -> (DVec3, DVec3) {
        match *self {
            Region::Box { min, max } => (min, max),
            Region::Cylinder {
                center,
                axis,
                radius,
                length,
            } => {
                let mut half = DVec3::splat(radius);
                half[axis.index()] = 0.5 * length;
                (center - half, center + half)
            }
            Region::Disc { center, radius } => {
                let half = DVec3::new(radius, radius, 0.0);
                (center - half, center + half)
            }
        }
    }

    /// The nearest centre to `x` at which a particle of radius `r` lies wholly inside.
    pub fn confine(&self, x: DVec3, r: f64, dim: Dimension) -> DVec3 {
        let d = dim.spatial_dims();
        let mut y = x;
        match *self {
            Region::Box { min, max } => {
                for k in 0..d {
                    y[k] = clamp_centre(y[k], min[k] + r, max[k] - r);
                }
            }
            Region::Cylinder {
                center,
                axis,
                radius,
                length,
            } => {
                let a = axis.index();
                let c = center[a];
                y[a] = clamp_centre(y[a], c - 0.5 * length + r, c + 0.5 * length - r);
                let mut radial = y - center;
                radial[a] = 0.0;
                let reach = (radius - r).max(0.0);
                if radial.length() > reach {
                    let along = y[a];
                    y = center + radial.normalize_or_zero() * reach;
                    y[a] = along;
                }
            }
            Region::Disc { center, radius } => {
                let mut radial = y - center;
                radial.z = 0.0;
                let reach = (radius - r).max(0.0);
                if radial.length() > reach {
                    y = center + radial.normalize_or_zero() * reach;
                }
            }
        }
        if dim == Dimension::D2 {
            y.z = 0.0;
        }
        y
    }

    /// Whether a particle of radius `r` at `x` lies wholly inside (with a small tolerance).
    pub fn contains(&self, x: DVec3, r: f64, dim: Dimension) -> bool {
        let tol = 1e-9 * r.max(1e-12);
        self.confine(x, r, dim).distance(x) <= tol
    }
}

fn clamp_centre(v: f64, lo: f64, hi: f64) -> f64 {
    if lo > hi {
        0.5 * (lo + hi)
    } else {
        v.clamp(lo, hi)
    }
}

/// How a specimen is filled.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum PackingKind {
    /// Random dense packing with radii uniform in [r_min, r_max].
    Random {
        r_min: f64,
        r_max: f64,
        seed: u64,
        /// Solid fraction to aim for; the dimension's default when `None`.
        solid_fraction: Option<f64>,
    },
    /// Hexagonal (2D) or face-centred cubic (3D) lattice of equal radii.
    Regular { radius: f64 },
}

/// Default target solid fraction of random packings with r_max/r_min ≈ 1.5: just below random
/// close packing (≈ 0.84 for polydisperse discs, ≈ 0.64 for spheres), low enough that the relaxation
/// converges in small specimens whose walls loosen the packing.
pub fn default_solid_fraction(dim: Dimension) -> f64 {
    match dim {
        Dimension::D2 => 0.83,
        Dimension::D3 => 0.60,
    }
}

/// Statistics of a packing.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PackingStats {
    pub particles: usize,
    /// 1 − (particle volume)/(region volume).
    pub porosity: f64,
    /// Porosity of the interior, more than 2·r_max from the boundary, where the walls do not
    /// loosen the packing: the fraction of sample points (spacing r_min/5) that no particle covers.
    pub bulk_porosity: f64,
    /// Mean number of neighbours within the bond gap tolerance.
    pub mean_coordination: f64,
    /// Largest remaining overlap over r_min.
    pub max_overlap_ratio: f64,
    /// Relaxation sweeps used (0 for regular packings).
    pub iterations: usize,
}

#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Packing {
    pub positions: Vec<DVec3>,
    pub radii: Vec<f64>,
    pub stats: PackingStats,
}

/// Fills `region` as `kind` says; `gap_ratio` is the bond gap tolerance used to count neighbours.
pub fn pack(dim: Dimension, region: &Region, kind: &PackingKind, gap_ratio: f64) -> Packing {
    let (positions, radii, iterations) = match *kind {
        PackingKind::Random {
            r_min,
            r_max,
            seed,
            solid_fraction,
        } => {
            let phi = solid_fraction.unwrap_or_else(|| default_solid_fraction(dim));
            let (x, r, it) = random_dense(dim, region, r_min, r_max, seed, phi);
            (x, r, it)
        }
        PackingKind::Regular { radius } => {
            let x = lattice(dim, region, radius);
            let r = vec![radius; x.len()];
            (x, r, 0)
        }
    };
    let (positions, radii) = spatially_ordered(positions, radii);
    let stats = measure(dim, region, &positions, &radii, gap_ratio, iterations);
    Packing {
        positions,
        radii,
        stats,
    }
}

/// Reorders particles along a Morton (Z-order) curve over cells of one particle diameter, so that
/// neighbours in space are neighbours in memory: the bond and contact loops then read particle
/// state from cache instead of from random places in memory.
fn spatially_ordered(positions: Vec<DVec3>, radii: Vec<f64>) -> (Vec<DVec3>, Vec<f64>) {
    let cell = 2.0 * radii.iter().cloned().fold(0.0, f64::max);
    if positions.is_empty() || cell <= 0.0 {
        return (positions, radii);
    }
    let lo = positions
        .iter()
        .fold(DVec3::splat(f64::MAX), |a, &b| a.min(b));
    let spread = |mut v: u64| {
        // Spreads the low 21 bits of v so that two zero bits separate each.
        v &= 0x1f_ffff;
        v = (v | (v << 32)) & 0x1f00000000ffff;
        v = (v | (v << 16)) & 0x1f0000ff0000ff;
        v = (v | (v << 8)) & 0x100f00f00f00f00f;
        v = (v | (v << 4)) & 0x10c30c30c30c30c3;
        (v | (v << 2)) & 0x1249249249249249
    };
    let key = |x: DVec3| {
        let c = ((x - lo) / cell).floor().as_u64vec3();
        spread(c.x) | (spread(c.y) << 1) | (spread(c.z) << 2)
    };
    let mut order: Vec<usize> = (0..positions.len()).collect();
    order.sort_by_key(|&i| (key(positions[i]), i));
    (
        order.iter().map(|&i| positions[i]).collect(),
        order.iter().map(|&i| radii[i]).collect(),
    )
}

/// Porosity, coordination and overlap of a packing.
pub fn measure(
    dim: Dimension,
    region: &Region,
    positions: &[DVec3],
    radii: &[f64],
    gap_ratio: f64,
    iterations: usize,
) -> PackingStats {
    let solid: f64 = radii.iter().map(|&r| dim.particle_volume(r)).sum();
    let r_min = radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let r_mean = radii.iter().sum::<f64>() / radii.len().max(1) as f64;
    let pairs = candidate_pairs(positions, radii, gap_ratio * 2.0 * r_mean, dim, |_, _| {
        false
    });
    let mut bonded = 0usize;
    let mut max_overlap = 0.0f64;
    for &[i, j] in &pairs {
        let (i, j) = (i as usize, j as usize);
        let gap = positions[i].distance(positions[j]) - radii[i] - radii[j];
        if gap <= gap_ratio * 0.5 * (radii[i] + radii[j]) {
            bonded += 1;
        }
        max_overlap = max_overlap.max(-gap);
    }
    PackingStats {
        particles: positions.len(),
        porosity: 1.0 - solid / region.volume(dim),
        bulk_porosity: bulk_porosity(dim, region, positions, radii),
        mean_coordination: 2.0 * bonded as f64 / positions.len().max(1) as f64,
        max_overlap_ratio: max_overlap.max(0.0) / r_min,
        iterations,
    }
}

/// Uncovered fraction of a regular grid of sample points in the interior of `region`.
fn bulk_porosity(dim: Dimension, region: &Region, positions: &[DVec3], radii: &[f64]) -> f64 {
    let r_min = radii.iter().cloned().fold(f64::INFINITY, f64::min);
    let r_max = radii.iter().cloned().fold(0.0, f64::max);
    if positions.is_empty() {
        return 1.0;
    }
    let grid = CellGrid::build(positions, 2.0 * r_max, dim);
    let spacing = r_min / 5.0;
    let (lo, hi) = region.bounds();
    let n = ((hi - lo) / spacing).ceil().as_uvec3();
    let nz = if dim == Dimension::D3 { n.z } else { 1 };
    let (inside, empty) = (0..nz * n.y)
        .into_par_iter()
        .map(|row| {
            let (mut inside, mut empty) = (0usize, 0usize);
            let (k, j) = (row / n.y, row % n.y);
            for i in 0..n.x {
                let mut x = lo + (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * spacing;
                if dim == Dimension::D2 {
                    x.z = 0.0;
                }
                if !region.contains(x, 2.0 * r_max, dim) {
                    continue;
                }
                inside += 1;
                let mut covered = false;
                grid.for_each_near(x, |p| {
                    let p = p as usize;
                    covered |= x.distance_squared(positions[p]) < radii[p] * radii[p];
                });
                empty += usize::from(!covered);
            }
            (inside, empty)
        })
        .reduce(|| (0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
    if inside == 0 {
        f64::NAN
    } else {
        empty as f64 / inside as f64
    }
}

/// Random dense packing; returns centres, radii and the relaxation sweeps used.
fn random_dense(
    dim: Dimension,
    region: &Region,
    r_min: f64,
    r_max: f64,
    seed: u64,
    solid_fraction: f64,
) -> (Vec<DVec3>, Vec<f64>, usize) {
    let mut rng = SplitMix64::new(seed);
    let target = solid_fraction * region.volume(dim);
    let mut radii = Vec::new();
    let mut solid = 0.0;
    while solid < target {
        let r = rng.uniform(r_min, r_max);
        solid += dim.particle_volume(r);
        radii.push(r);
    }
    let positions = place_centres(&mut rng, dim, region, &radii);
    let mut relaxation = Relaxation::new(dim, region, positions, radii, r_min);
    let sweeps = relaxation.run();
    (relaxation.positions, relaxation.radii, sweeps)
}

/// The radii start at this fraction of their size.
const START_SCALE: f64 = 0.6;

/// A centre for each of `radii`, drawn uniformly where the particle at [`START_SCALE`] of its
/// size lies inside `region`. A particle that finds no place in the region (one larger than the
/// region) starts at the region's centre, so that the placement always ends.
fn place_centres(
    rng: &mut SplitMix64,
    dim: Dimension,
    region: &Region,
    radii: &[f64],
) -> Vec<DVec3> {
    const PLACEMENT_TRIES: usize = 10_000;
    let (lo, hi) = region.bounds();
    let centre = 0.5 * (lo + hi);
    radii
        .iter()
        .map(|&r| {
            (0..PLACEMENT_TRIES)
                .map(|_| {
                    let x = DVec3::new(
                        rng.uniform(lo.x, hi.x),
                        rng.uniform(lo.y, hi.y),
                        rng.uniform(lo.z, hi.z),
                    );
                    if dim == Dimension::D2 {
                        x.with_z(0.0)
                    } else {
                        x
                    }
                })
                .find(|&x| region.contains(x, START_SCALE * r, dim))
                .unwrap_or(centre)
        })
        .collect()
}

// Radii grow from START_SCALE to 1 over GROWTH sweeps, then relaxation continues until the
// largest overlap is below TOLERANCE·r_min. Where the packing has jammed (the largest overlap
// fell by less than a fifth over STALL_WINDOW sweeps), the most overlapped REMOVE_FRACTION of
// the particles are taken out and relaxation goes on.
const GROWTH: usize = 200;
const TOLERANCE: f64 = 1e-2;
const STALL_WINDOW: usize = 400;
const REMOVE_FRACTION: f64 = 0.002;
const MAX_SWEEPS: usize = 100_000;
const MOMENTUM: f64 = 0.9;
const STEP: f64 = 0.3;

/// Each particle's volume (2D: area per m).
fn volumes(dim: Dimension, radii: &[f64]) -> Vec<f64> {
    radii.iter().map(|&r| dim.particle_volume(r)).collect()
}

/// The overlap relaxation of a random packing: heavy-ball descent on the overlaps, with the
/// candidate pairs kept until a particle has moved a quarter of the skin.
struct Relaxation<'a> {
    dim: Dimension,
    region: &'a Region,
    positions: Vec<DVec3>,
    radii: Vec<f64>,
    momentum: Vec<DVec3>,
    volume: Vec<f64>,
    r_min: f64,
    skin: f64,
    /// The positions the candidate pairs were found at; empty when they must be found again.
    reference: Vec<DVec3>,
    pairs: Vec<[u32; 2]>,
    incidence: Incidence,
}

impl<'a> Relaxation<'a> {
    fn new(
        dim: Dimension,
        region: &'a Region,
        positions: Vec<DVec3>,
        radii: Vec<f64>,
        r_min: f64,
    ) -> Self {
        Self {
            dim,
            region,
            momentum: vec![DVec3::ZERO; positions.len()],
            volume: volumes(dim, &radii),
            positions,
            radii,
            r_min,
            skin: 0.5 * r_min,
            reference: Vec::new(),
            pairs: Vec::new(),
            incidence: Incidence::default(),
        }
    }

    /// Relaxes until the largest overlap is below the tolerance; the sweeps it took.
    fn run(&mut self) -> usize {
        let mut window_start_worst = f64::INFINITY;
        let mut sweeps = 0;
        while sweeps < MAX_SWEEPS {
            sweeps += 1;
            let scale =
                (START_SCALE + (1.0 - START_SCALE) * sweeps as f64 / GROWTH as f64).min(1.0);
            let (worst, totals) = self.sweep(scale);
            if scale < 1.0 {
                continue;
            }
            if worst < TOLERANCE * self.r_min {
                break;
            }
            if (sweeps - GROWTH).is_multiple_of(STALL_WINDOW) {
                if worst > 0.8 * window_start_worst {
                    self.remove_most_overlapped(&totals);
                }
                window_start_worst = worst;
            }
        }
        sweeps
    }

    /// One descent step of every particle with the radii at `scale` of their size; the largest
    /// overlap before it, and each particle's total overlap.
    fn sweep(&mut self, scale: f64) -> (f64, Vec<f64>) {
        let moved_far = self.reference.len() != self.positions.len()
            || self
                .positions
                .par_iter()
                .zip(self.reference.par_iter())
                .any(|(a, b)| a.distance_squared(*b) > 0.25 * self.skin * self.skin);
        if moved_far {
            self.pairs =
                candidate_pairs(&self.positions, &self.radii, self.skin, self.dim, |_, _| {
                    false
                });
            self.incidence = Incidence::build(self.positions.len(), self.pairs.iter().copied());
            self.reference.clone_from(&self.positions);
        }
        let (positions, radii, volume) = (&self.positions, &self.radii, &self.volume);
        let (pairs, incidence, momentum) = (&self.pairs, &self.incidence, &self.momentum);
        let (region, dim) = (self.region, self.dim);
        // Per particle: new centre, its displacement, largest and total overlap.
        let results: Vec<(DVec3, DVec3, f64, f64)> = (0..positions.len())
            .into_par_iter()
            .map(|i| {
                let (xi, ri) = (positions[i], scale * radii[i]);
                let mut push = DVec3::ZERO;
                let (mut worst, mut total) = (0.0f64, 0.0);
                for (k, _) in incidence.of(i) {
                    let [a, b] = pairs[k];
                    let j = if a as usize == i { b } else { a } as usize;
                    let rj = scale * radii[j];
                    let delta = positions[j] - xi;
                    let dist = delta.length();
                    let overlap = ri + rj - dist;
                    if overlap > 0.0 {
                        worst = worst.max(overlap);
                        total += overlap;
                        let n = if dist > 0.0 { delta / dist } else { DVec3::X };
                        // Share the separation by "mass": the smaller particle moves more.
                        let wi = volume[j] / (volume[i] + volume[j]);
                        push -= n * (overlap * wi);
                    }
                }
                // Heavy-ball descent: keep momentum while it still points along the push.
                let mut v = momentum[i] * MOMENTUM + push * STEP;
                if v.dot(push) < 0.0 {
                    v = push * STEP;
                }
                let y = region.confine(xi + v, ri, dim);
                (y, y - xi, worst, total)
            })
            .collect();
        let mut worst = 0.0f64;
        let moves = self.positions.iter_mut().zip(self.momentum.iter_mut());
        for ((x, m), &(y, v, w, _)) in moves.zip(&results) {
            *x = y;
            *m = v;
            worst = worst.max(w);
        }
        (worst, results.into_iter().map(|r| r.3).collect())
    }

    /// Takes out the [`REMOVE_FRACTION`] of the particles with the largest total overlaps
    /// (at least one): the packing has jammed.
    fn remove_most_overlapped(&mut self, totals: &[f64]) {
        let n = self.positions.len();
        let remove = ((REMOVE_FRACTION * n as f64).ceil() as usize).max(1);
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| totals[b].total_cmp(&totals[a]));
        let mut drop = vec![false; n];
        for &i in &order[..remove.min(order.len())] {
            drop[i] = true;
        }
        retain_unmarked(&mut self.positions, &drop);
        retain_unmarked(&mut self.radii, &drop);
        retain_unmarked(&mut self.momentum, &drop);
        self.volume = volumes(self.dim, &self.radii);
        self.reference.clear();
    }
}

fn retain_unmarked<T>(v: &mut Vec<T>, drop: &[bool]) {
    let mut k = 0;
    v.retain(|_| {
        k += 1;
        !drop[k - 1]
    });
}

/// Hexagonal (2D) or face-centred cubic (3D) lattice of touching particles of radius `r`,
/// keeping the sites whose particle lies wholly inside `region`.
fn lattice(dim: Dimension, region: &Region, r: f64) -> Vec<DVec3> {
    let (lo, hi) = region.bounds();
    let mut sites = Vec::new();
    match dim {
        Dimension::D2 => {
            let dy = 3f64.sqrt() * r;
            let rows = ((hi.y - lo.y) / dy).ceil() as usize + 1;
            let cols = ((hi.x - lo.x) / (2.0 * r)).ceil() as usize + 1;
            for row in 0..rows {
                let shift = if row % 2 == 1 { r } else { 0.0 };
                for col in 0..cols {
                    let x = DVec3::new(
                        lo.x + r + shift + 2.0 * r * col as f64,
                        lo.y + r + dy * row as f64,
                        0.0,
                    );
                    sites.push(x);
                }
            }
        }
        Dimension::D3 => {
            let a = 2.0 * 2f64.sqrt() * r;
            let basis = [
                DVec3::ZERO,
                DVec3::new(0.5, 0.5, 0.0),
                DVec3::new(0.5, 0.0, 0.5),
                DVec3::new(0.0, 0.5, 0.5),
            ];
            let n = ((hi - lo) / a).ceil().as_uvec3() + 1;
            for k in 0..n.z {
                for j in 0..n.y {
                    for i in 0..n.x {
                        for b in basis {
                            let cell = DVec3::new(i as f64, j as f64, k as f64) + b;
                            sites.push(lo + DVec3::splat(r) + cell * a);
                        }
                    }
                }
            }
        }
    }
    sites.retain(|&x| region.contains(x, r, dim));
    sites
}
