//! The benchmark block as a scene: the physics crate's block (`rockcut_systems::benchmark`:
//! its packing, material, platens, damping, half the critical step), bonded at a gap and built
//! by [`ready`], the road of every scene, so that the block rows time what users run.

use std::f64::consts::PI;

use glam::{DQuat, DVec3};

use rockcut_systems::benchmark;
use rockcut_systems::packing::Region;
use rockcut_systems::params::Dimension;
use rockcut_systems::particles::Particles;
use rockcut_systems::Simulation;

use crate::error::AppError;
use crate::scene::heat_section::{HeatSection, RockThermalSpec};
use crate::scene::material_file::micro;
use crate::scene::packing_file::SpecimenPacking;
use crate::scene::setup::ready;
use crate::scene::tool_shapes::Pick;
use crate::scene::{
    BondRadiusRatio, DampingSpec, DtSpec, EndSpec, Fraction, MomentSpec, MotionSpec, NonNegative,
    OutputSpec, Positive, RotationSpec, SafetyFactor, Scene, SceneFile, ShapeSpec, SpecimenSpec,
    TimeSpec, ToolShapeSpec, ToolSpec, UnitFraction, WallSpec,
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
    simulation_of(block_scene(dim, particles, bond_gap, moments))
}

/// `scene` (a block scene with what a caller added) built by [`ready`].
pub fn simulation_of(scene: Scene) -> Result<Simulation, AppError> {
    let file = SceneFile {
        path: "bench_block.ron".into(),
        text: String::new(),
        scene,
        warnings: Vec::new(),
    };
    Ok(ready(&file)?.sim)
}

/// The scene of [`block_simulation`], for a caller to add a tool or heat to.
pub fn block_scene(dim: Dimension, p: &Particles, bond_gap: f64, moments: Option<f64>) -> Scene {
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
        sections: Default::default(),
        reference: None,
    }
}

/// The standard pick, turned half round about z (its tip to −x), its leftmost point 1 µm inside
/// the outermost particle of the block's +x face near mid-height: a steady, light contact, so
/// that the particles move (and the neighbour list is rebuilt) as they would without the tool.
pub fn pressed_pick(dim: Dimension, p: &Particles) -> ToolSpec {
    let pick = Pick::standard();
    let surface = match dim {
        Dimension::D2 => pick.section(),
        Dimension::D3 => pick.mesh(),
    }
    .expect("the standard pick is valid");
    let (lo, hi) = (0..p.len()).fold(
        (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
        |(a, b), i| (a.min(p.position[i]), b.max(p.position[i])),
    );
    let mid = 0.5 * (lo + hi);
    let target = (0..p.len())
        .filter(|&i| {
            (p.position[i].y - mid.y).abs() < 3e-3 && (p.position[i].z - mid.z).abs() < 3e-3
        })
        .max_by(|&a, &b| {
            (p.position[a].x + p.radius[a]).total_cmp(&(p.position[b].x + p.radius[b]))
        })
        .expect("the block has particles at mid-height");
    let touch = p.position[target] + DVec3::X * (p.radius[target] - 1e-6);
    let turn = DQuat::from_axis_angle(DVec3::Z, PI);
    let leftmost = (surface.vertices.iter().map(|&v| turn * v))
        .min_by(|a, b| a.x.total_cmp(&b.x))
        .expect("the pick has vertices");
    let kn = benchmark::material(dim).kn;
    ToolSpec {
        name: "pick".into(),
        shape: ToolShapeSpec::Pick {
            tip_radius: Positive(pick.tip_radius),
            cone_angle_deg: Positive(pick.cone_angle_deg),
            tip_length: Positive(pick.tip_length),
            body_diameter: Positive(pick.body_diameter),
            body_length: Positive(pick.body_length),
            attack_deg: pick.attack_deg,
            tilt_deg: pick.tilt_deg,
            segments: Some(pick.segments),
        },
        position: touch - leftmost,
        rotation: Some(RotationSpec {
            axis: DVec3::Z,
            angle_deg: 180.0,
        }),
        motion: MotionSpec::Translate {
            velocity: DVec3::ZERO,
        },
        kn: Positive(kn),
        kt: NonNegative(kn),
        friction: NonNegative(0.4),
        restitution: None,
        elements: None,
    }
}

/// `scene` with heat on: a sandstone's thermal properties (3 W/(m·K), 800 J/(kg·K)), still air
/// (10 W/(m²·K)) on the free surface, and a thermal step every `every` steps (automatic when
/// `None`).
pub fn heated(mut scene: Scene, every: Option<u64>) -> Scene {
    for rock in scene.materials.values_mut() {
        rock.thermal = Some(RockThermalSpec {
            conductivity_w_per_m_k: Positive(3.0),
            specific_heat_j_per_kg_k: Positive(800.0),
            conductivity_factor: Positive(1.0),
        });
    }
    let step = every.map_or("Auto(safety: 0.5, accuracy: 0.1)".to_owned(), |n| {
        format!("Every({n})")
    });
    // Read from RON, so that the section's other fields take the defaults a scene file gets.
    let section = format!(
        "(rock_convection_w_per_m2_k: 10.0, tool_convection_w_per_m2_k: 10.0, thermal_step: {step}, tools: {{}})"
    );
    scene.sections.insert::<HeatSection>(
        crate::scene::ron_options()
            .from_str(&section)
            .expect("the bench's heat section is valid"),
    );
    scene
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
    /// The overheads' pick and heat go through the scene road: the pick pressed into the block
    /// is accepted (its start overlap is one a scene may start with) and touches the block, and
    /// the heated block takes a thermal step every 100 steps when asked.
    #[test]
    fn the_overheads_build_their_blocks_on_the_scene_road() {
        // In a 3D block of 400 spheres (14 mm across) the pressed pick touches nothing; in one of
        // 3000 (28 mm) it does.
        for (dim, n) in [(Dimension::D2, 400), (Dimension::D3, 3000)] {
            let particles = block_particles(dim, n, 3);
            let (overhead, touching) = crate::bench::tool_overhead(dim, &particles, 1.0).unwrap();
            assert!(
                touching > 0 && overhead.is_finite(),
                "{dim:?}: {touching}, {overhead}"
            );
            let (share, n) = crate::bench::heat_overhead(dim, &particles, 1.0, Some(100)).unwrap();
            assert!(n == 100 && share > 0.0, "{dim:?}: every {n} steps, {share}");
        }
    }
}
