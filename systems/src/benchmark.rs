//! The benchmark specimen: a random dense block of bonded particles (r = 1–1.5 mm, twice as
//! tall as wide) squeezed between two platens, with the paper's 2D sandstone micro parameters or
//! a 3D counterpart of similar stiffness. `rockcut bench` and the profiling example time it.

use glam::DVec3;

use crate::bonds::Bonds;
use crate::packing::{default_solid_fraction, pack, PackingKind, Region};
use crate::params::{ContactLaw, Damping, Dimension, Material, Materials};
use crate::particles::Particles;
use crate::simulation::{bond_range, AssemblySetup};
use crate::walls::Wall;

/// Smallest and largest particle radius of the block (m).
pub const R_MIN: f64 = 1.0e-3;
pub const R_MAX: f64 = 1.5e-3;

/// The paper's 2D sandstone micro parameters, and a 3D counterpart of similar stiffness.
pub fn material(dim: Dimension) -> Material {
    match dim {
        Dimension::D2 => Material {
            density: 2650.0,
            kn: 1.61129e10,
            kt: 0.3222e10,
            rn: 0.29e5,
            rt: 0.29e5,
            friction: 0.5,
            contact_damping_ratio: 0.0,
            bond_damping_ratio: 0.0,
        },
        Dimension::D3 => Material {
            density: 2650.0,
            kn: 4.0e7,
            kt: 8.0e6,
            rn: 60.0,
            rt: 60.0,
            friction: 0.5,
            contact_damping_ratio: 0.0,
            bond_damping_ratio: 0.0,
        },
    }
}

/// The outer corner of a block (from the origin) that holds about `n` particles.
fn block_size(dim: Dimension, n: usize) -> DVec3 {
    let mean_volume = match dim {
        Dimension::D2 => {
            std::f64::consts::PI * (R_MIN * R_MIN + R_MIN * R_MAX + R_MAX * R_MAX) / 3.0
        }
        Dimension::D3 => {
            std::f64::consts::PI * (R_MIN + R_MAX) * (R_MIN * R_MIN + R_MAX * R_MAX) / 3.0
        }
    };
    let volume = n as f64 * mean_volume / default_solid_fraction(dim);
    match dim {
        Dimension::D2 => {
            let w = (volume / 2.0).sqrt();
            DVec3::new(w, 2.0 * w, 0.0)
        }
        Dimension::D3 => {
            let w = (volume / 2.0).cbrt();
            DVec3::new(w, 2.0 * w, w)
        }
    }
}

/// A random packing of about `n` particles in the block (packing seed `seed`).
pub fn block_particles(dim: Dimension, n: usize, seed: u64) -> Particles {
    let region = Region::Box {
        min: DVec3::ZERO,
        max: block_size(dim, n),
    };
    let kind = PackingKind::Random {
        r_min: R_MIN,
        r_max: R_MAX,
        seed,
        solid_fraction: None,
    };
    let packing = pack(dim, &region, &kind, 0.05);
    let count = packing.positions.len();
    Particles::new(
        dim,
        packing.positions,
        packing.radii,
        vec![0; count],
        &[material(dim)],
    )
}

/// The block of `particles` bonded wherever the surface gap is at most `bond_gap` times the
/// pair's mean radius (0.05: only the touching pairs; the shipped sandstones use 1.0), between
/// platens closing at 5 cm/s, with local damping and half the critical time step.
pub fn bonded_block(dim: Dimension, particles: Particles, bond_gap: f64) -> AssemblySetup {
    let mat = material(dim);
    let materials = Materials::new(vec![mat]);
    let count = particles.len();
    let bonds = Bonds::new(
        count,
        Bonds::material_laws(&materials.list),
        bond_range(dim, &particles, &materials, 0..count, bond_gap),
    );
    let law = ContactLaw {
        kn: mat.kn,
        kt: mat.kt,
        friction: 0.0,
        damping_ratio: 0.0,
    };
    let top = particles
        .position
        .iter()
        .zip(&particles.radius)
        .fold(0.0f64, |h, (x, r)| h.max(x.y + r));
    let speed = 0.05;
    let walls = vec![
        Wall::new("bottom", DVec3::ZERO, DVec3::Y, DVec3::Y * speed, law),
        Wall::new(
            "top",
            DVec3::new(0.0, top, 0.0),
            -DVec3::Y,
            -DVec3::Y * speed,
            law,
        ),
    ];
    let mut setup = AssemblySetup {
        dimension: dim,
        materials,
        particles,
        bonds,
        walls,
        tools: Vec::new(),
        damping: Damping::Local { coefficient: 0.7 },
        gravity: DVec3::ZERO,
        skin: 0.2 * R_MIN,
        dt: 0.0,
    };
    setup.dt = 0.5 * setup.critical_time_step();
    setup
}
