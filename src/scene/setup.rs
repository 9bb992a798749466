//! From a checked scene to a ready simulation: packings, bonds, walls and the time step.

use glam::DVec3;

use rockcut_systems::bond_moments::BondMomentPhysics;
use rockcut_systems::packing::{measure, pack, Packing, PackingStats};
use rockcut_systems::params::{ContactLaw, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::simulation::bond_range;
use rockcut_systems::walls::Wall;
use rockcut_systems::{bonds::Bonds, AssemblySetup, Simulation};

use crate::scene::packing_file::SpecimenPacking;
use crate::scene::specimen_slots::SpecimenSlots;
use crate::scene::tool_build::build_tool;
use crate::scene::tool_frame::ToolFrame;
use crate::scene::{DtSpec, EndSpec, MotionSpec, Restitution, SceneError, SceneFile};

/// A scene turned into a simulation setup, with what the user should know about it.
pub struct Prepared {
    pub setup: AssemblySetup,
    /// Where each tool stands at the start and its gap to the rock.
    pub tool_placements: Vec<crate::scene::checks::ToolPlacement>,
    /// The frame each tool's force components are reported in, in tool order.
    pub tool_frames: Vec<ToolFrame>,
    pub packings: Vec<PackingStats>,
    pub critical_dt: f64,
    /// Steps the scene asks for.
    pub steps: u64,
    pub material_names: Vec<String>,
    /// Bond moments, when a material has `moments` (they set the critical time step).
    pub bond_moments: Option<BondMomentPhysics>,
    /// Each specimen's particle slots.
    pub specimens: Vec<std::ops::Range<usize>>,
}

/// The scene's rock packed and bonded, its walls and tools built and its time step chosen;
/// refusals name their place in the scene file.
pub fn prepare(file: &SceneFile) -> Result<Prepared, SceneError> {
    let scene = &file.scene;
    let dim = scene.dimension;
    let material_names: Vec<String> = scene.materials.keys().cloned().collect();
    let materials = Materials::new(scene.materials.values().map(|m| m.to_material()).collect());
    let rock = pack_specimens(file, &material_names)?;
    let particles = Particles::new(
        dim,
        rock.positions,
        rock.radii,
        rock.material_ids,
        &materials.list,
    );
    let bonds = bond_specimens(file, &particles, &materials, &rock.ranges);
    let r_max = particles.radius.iter().cloned().fold(0.0, f64::max);
    let (tools, tool_frames): (Vec<_>, Vec<_>) = (scene.tools.iter().enumerate())
        .map(|(k, spec)| build_tool(file, k, spec, 2.0 * r_max))
        .collect::<Result<Vec<_>, _>>()?
        .into_iter()
        .unzip();
    let r_min = particles
        .radius
        .iter()
        .cloned()
        .fold(f64::INFINITY, f64::min);
    let mut setup = AssemblySetup {
        dimension: dim,
        materials,
        particles,
        bonds,
        walls: scene_walls(scene),
        tools,
        damping: scene.damping.to_damping(),
        gravity: if dim == rockcut_systems::params::Dimension::D2 {
            DVec3::new(scene.gravity.x, scene.gravity.y, 0.0)
        } else {
            scene.gravity
        },
        skin: scene.output.skin_ratio * r_min,
        dt: 0.0,
    };
    let bond_moments = bond_moment_physics(scene);
    let critical_dt = match &bond_moments {
        Some(m) => m.critical_time_step(&setup),
        None => setup.critical_time_step(),
    };
    setup.dt = time_step(file, critical_dt)?;
    let steps = step_count(file, setup.dt)?;
    let tool_placements = crate::scene::checks::check_placement(file, &setup)?;
    Ok(Prepared {
        setup,
        tool_placements,
        tool_frames,
        packings: rock.packings,
        critical_dt,
        steps,
        material_names,
        bond_moments,
        specimens: rock.ranges,
    })
}

/// The rock of a scene: its specimens' particles one after the other, each specimen's index
/// range, and each packing's statistics.
struct Rock {
    positions: Vec<DVec3>,
    radii: Vec<f64>,
    material_ids: Vec<u16>,
    ranges: Vec<std::ops::Range<usize>>,
    packings: Vec<PackingStats>,
}

/// Packs (or reads) every specimen of the scene; a specimen left empty is refused at its place.
fn pack_specimens(file: &SceneFile, material_names: &[String]) -> Result<Rock, SceneError> {
    let dim = file.scene.dimension;
    let mut rock = Rock {
        positions: Vec::new(),
        radii: Vec::new(),
        material_ids: Vec::new(),
        ranges: Vec::new(),
        packings: Vec::new(),
    };
    for (k, sp) in file.scene.specimens.iter().enumerate() {
        let packing = match &sp.packing {
            SpecimenPacking::Packed(kind) => pack(dim, &sp.shape.0, kind, sp.bond_gap()),
            SpecimenPacking::File { particles, .. } => {
                let (positions, radii): (Vec<DVec3>, Vec<f64>) = particles.iter().copied().unzip();
                let stats = measure(dim, &sp.shape.0, &positions, &radii, sp.bond_gap(), 0);
                Packing {
                    positions,
                    radii,
                    stats,
                }
            }
        };
        if packing.positions.is_empty() {
            return Err(file.error_at(
                "packing",
                k,
                format!("specimen {k} holds no particle: its particles are larger than its shape; use smaller radii or a larger shape"),
            ));
        }
        let id = material_names
            .iter()
            .position(|n| *n == sp.material)
            .expect("checked") as u16;
        let start = rock.positions.len();
        let count = packing.positions.len();
        rock.material_ids.extend(std::iter::repeat_n(id, count));
        rock.positions.extend(packing.positions);
        rock.radii.extend(packing.radii);
        rock.ranges.push(start..start + count);
        rock.packings.push(packing.stats);
    }
    Ok(rock)
}

/// The bonds of each specimen's particles (`ranges`), at its bond gap.
fn bond_specimens(
    file: &SceneFile,
    particles: &Particles,
    materials: &Materials,
    ranges: &[std::ops::Range<usize>],
) -> Bonds {
    let dim = file.scene.dimension;
    let mut list = Vec::new();
    for (range, sp) in ranges.iter().zip(&file.scene.specimens) {
        list.extend(bond_range(
            dim,
            particles,
            materials,
            range.clone(),
            sp.bond_gap(),
        ));
    }
    Bonds::new(particles.len(), Bonds::material_laws(&materials.list), list)
}

/// The scene's walls.
fn scene_walls(scene: &crate::scene::Scene) -> Vec<Wall> {
    scene
        .walls
        .iter()
        .map(|w| {
            Wall::new(
                w.name.clone(),
                w.point,
                w.normal,
                w.velocity,
                ContactLaw {
                    kn: w.kn.0,
                    kt: w.kt.0,
                    friction: w.friction.0,
                    damping_ratio: Restitution::damping_ratio(w.restitution),
                },
            )
        })
        .collect()
}

/// The time step the scene asks for, `critical_dt` (s) its bound; a fixed step above it is
/// refused.
fn time_step(file: &SceneFile, critical_dt: f64) -> Result<f64, SceneError> {
    Ok(match file.scene.time.dt {
        DtSpec::Auto { safety } => safety.0 * critical_dt,
        DtSpec::Fixed(dt) => {
            if dt.0 > critical_dt {
                return Err(file.error_at(
                    "Fixed",
                    0,
                    format!(
                        "dt = {:.4e} s exceeds the critical time step {:.4e} s of this scene; use dt: Fixed({:.3e}) or smaller, or dt: Auto(safety: 0.5)",
                        dt.0,
                        critical_dt,
                        0.5 * critical_dt
                    ),
                ));
            }
            dt.0
        }
    })
}

/// The steps the scene's end takes at time step `dt` (s).
fn step_count(file: &SceneFile, dt: f64) -> Result<u64, SceneError> {
    Ok(match file.scene.time.end {
        EndSpec::Steps(n) => n,
        EndSpec::Seconds(t) => crate::scene::checks::steps_for(file, t.0, dt)?,
        EndSpec::Travel(d) => {
            crate::scene::checks::steps_for(file, d.0 / first_tool_speed(file)?, dt)?
        }
    })
}

/// The bond-moment plugin when a material's micro parameters ask for it (`moments`), with each
/// material's radius ratio and moment-contribution factor (0 and 1 for the others).
fn bond_moment_physics(scene: &crate::scene::Scene) -> Option<BondMomentPhysics> {
    let specs: Vec<_> = scene.materials.values().map(|m| m.moments).collect();
    specs
        .iter()
        .any(Option::is_some)
        .then(|| BondMomentPhysics {
            radius_ratio: specs
                .iter()
                .map(|m| m.map_or(0.0, |s| s.radius_ratio.0))
                .collect(),
            moment_contribution: specs
                .iter()
                .map(|m| m.map_or(1.0, |s| s.moment_contribution.0))
                .collect(),
        })
}

/// The speed of the first tool's reference point at the start (m/s), for `end: Travel(d)`.
fn first_tool_speed(file: &SceneFile) -> Result<f64, SceneError> {
    let refuse = |why: &str| {
        file.error_at(
            "Travel",
            0,
            format!("end: Travel(d) {why}; give the end as Seconds(t) instead"),
        )
    };
    let tool = file
        .scene
        .tools
        .first()
        .ok_or_else(|| refuse("needs a tool"))?;
    let speed = match tool.motion {
        MotionSpec::Translate { velocity } | MotionSpec::Roll { velocity, .. } => velocity.length(),
        MotionSpec::Rotate {
            center,
            axis,
            omega,
            swing,
        } => (omega * axis.normalize_or_zero().cross(tool.position - center) + swing).length(),
    };
    if speed > 0.0 && speed.is_finite() {
        Ok(speed)
    } else {
        Err(refuse(&format!(
            "needs a moving tool: \"{}\" stands still",
            tool.name
        )))
    }
}

/// A scene's simulation ready to step: [`prepare`]d, with every physics its sections ask for
/// (element tools, heat, wear). `rockcut run` and `rockcut bench` start from it.
pub struct Ready {
    pub sim: Simulation,
    /// The frame each tool's force components are reported in, in tool order.
    pub tool_frames: Vec<ToolFrame>,
    pub packings: Vec<PackingStats>,
    pub critical_dt: f64,
    /// Steps the scene asks for.
    pub steps: u64,
}

/// The scene's simulation with every physics its sections ask for: the one road from a scene
/// to a simulation.
pub fn ready(file: &SceneFile) -> Result<Ready, SceneError> {
    with_physics(file, prepare(file)?)
}

/// The prepared scene's simulation with the physics its sections ask for; refusals (a tool
/// material file unread, a thermal lattice or a wear refinement too large) name their place.
pub fn with_physics(file: &SceneFile, prepared: Prepared) -> Result<Ready, SceneError> {
    let mut sim = Simulation::new(prepared.setup);
    if let Some(moments) = prepared.bond_moments {
        sim.add_physics(moments);
    }
    // A fact of the packing, made again by every `ready` (a resume's included).
    sim.world.insert_resource(SpecimenSlots(prepared.specimens));
    sim.rebuilt::<SpecimenSlots>();
    crate::physics::registry::build_all(file, &mut sim)?;
    Ok(Ready {
        sim,
        tool_frames: prepared.tool_frames,
        packings: prepared.packings,
        critical_dt: prepared.critical_dt,
        steps: prepared.steps,
    })
}
