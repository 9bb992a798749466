//! The benchmark block as a scene: the physics crate's block (`rockcut_systems::benchmark`:
//! its packing, material, platens, damping, half the critical step), bonded at a gap and built
//! by [`ready`], the road of every scene, so that the block rows time what users run.

use glam::DVec3;

use rockcut_systems::benchmark;
use rockcut_systems::packing::Region;
use rockcut_systems::params::Dimension;
use rockcut_systems::particles::Particles;
use rockcut_systems::Simulation;

use crate::error::AppError;
use crate::scene::material_file::micro;
use crate::scene::packing_file::SpecimenPacking;
use crate::scene::setup::ready;
use crate::scene::{
    BondRadiusRatio, DampingSpec, DtSpec, EndSpec, Fraction, MomentSpec, NonNegative, OutputSpec,
    Positive, SafetyFactor, Scene, SceneFile, ShapeSpec, SpecimenSpec, TimeSpec, UnitFraction,
    WallSpec,
};

/// Platen speed (m/s), as the physics crate's block.
const PLATEN_SPEED: f64 = 0.05;

/// The block of `particles` bonded at `bond_gap`, with bonds carrying moments of radius ratio
/// `moments` when given, between closing platens.
pub fn block_simulation(
    dim: Dimension,
    particles: &Particles,
    bond_gap: f64,
    moments: Option<f64>,
) -> Result<Simulation, AppError> {
    let file = SceneFile {
        path: "bench_block.ron".into(),
        text: String::new(),
        scene: block_scene(dim, particles, bond_gap, moments),
        warnings: Vec::new(),
    };
    Ok(ready(&file)?.sim)
}

fn block_scene(dim: Dimension, p: &Particles, bond_gap: f64, moments: Option<f64>) -> Scene {
    let m = benchmark::material(dim);
    let mut rock = micro(m.density, m.kn, m.kt, m.rn, m.rt, m.friction);
    rock.moments = moments.map(|ratio| MomentSpec {
        radius_ratio: BondRadiusRatio(ratio),
        moment_contribution: UnitFraction(1.0),
    });
    // The block's far corner: the packing fills the box from the origin.
    let hi = (0..p.len()).fold(DVec3::ZERO, |hi, i| {
        hi.max(p.position[i] + DVec3::splat(p.radius[i]))
    });
    let platen = |name: &str, y: f64, sign: f64| WallSpec {
        name: name.to_owned(),
        point: DVec3::new(0.0, y, 0.0),
        normal: DVec3::new(0.0, sign, 0.0),
        velocity: DVec3::new(0.0, sign * PLATEN_SPEED, 0.0),
        kn: Positive(m.kn),
        kt: NonNegative(m.kt),
        friction: NonNegative(0.0),
        restitution: None,
    };
    let box_max = if dim == Dimension::D2 {
        hi.with_z(0.0)
    } else {
        hi
    };
    Scene {
        name: "bench_block".into(),
        dimension: dim,
        materials: [("rock".to_owned(), rock)].into(),
        material_files: Default::default(),
        damping: DampingSpec::Local {
            coefficient: Fraction(0.7),
        },
        gravity: DVec3::ZERO,
        specimens: vec![SpecimenSpec {
            material: "rock".into(),
            shape: ShapeSpec(Region::Box {
                min: DVec3::ZERO,
                max: box_max,
            }),
            packing: SpecimenPacking::File {
                path: "bench block packing".into(),
                particles: (0..p.len()).map(|i| (p.position[i], p.radius[i])).collect(),
            },
            bond_gap: Some(NonNegative(bond_gap)),
        }],
        walls: vec![platen("bottom", 0.0, 1.0), platen("top", hi.y, -1.0)],
        tools: Vec::new(),
        supports: Vec::new(),
        time: TimeSpec {
            dt: DtSpec::Auto {
                safety: SafetyFactor(0.5),
            },
            end: EndSpec::Steps(0),
        },
        output: OutputSpec::default(),
        heat: None,
        wear: None,
        energy: None,
        reference: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::run::output::state_digest;
    use rockcut_systems::benchmark::{block_particles, bonded_block};
    use rockcut_systems::bond_moments::BondMomentPhysics;

    /// The physics crate's block built directly, with moments of radius ratio `moments`.
    fn direct(dim: Dimension, particles: &Particles, moments: Option<f64>) -> Simulation {
        let mut setup = bonded_block(dim, particles.clone(), 1.0);
        let plugin = moments.map(|ratio| BondMomentPhysics {
            radius_ratio: vec![ratio],
            moment_contribution: vec![1.0],
        });
        if let Some(plugin) = &plugin {
            setup.dt = 0.5 * plugin.critical_time_step(&setup);
        }
        let mut sim = Simulation::new(setup);
        if let Some(plugin) = plugin {
            sim.add_physics(plugin);
        }
        sim
    }

    /// The scene road builds the block the physics crate builds: the same step and, after 300
    /// steps of compression, the same state to the last bit, with and without bond moments.
    #[test]
    fn the_block_scene_steps_as_the_physics_crates_block() {
        for dim in [Dimension::D2, Dimension::D3] {
            let particles = block_particles(dim, 400, 3);
            for moments in [None, Some(0.8)] {
                let mut scene = block_simulation(dim, &particles, 1.0, moments).unwrap();
                let mut crate_block = direct(dim, &particles, moments);
                assert_eq!(
                    scene.clock().dt,
                    crate_block.clock().dt,
                    "{dim:?} {moments:?}"
                );
                let start = state_digest(scene.particles());
                for _ in 0..300 {
                    scene.step();
                    crate_block.step();
                }
                assert_eq!(
                    state_digest(scene.particles()),
                    state_digest(crate_block.particles()),
                    "{dim:?} {moments:?}"
                );
                assert_ne!(
                    state_digest(scene.particles()),
                    start,
                    "the platens moved it"
                );
            }
        }
    }
}
