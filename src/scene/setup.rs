//! From a checked scene to a ready simulation: packings, bonds, walls and the time step.

use glam::DVec3;

use rockcut_systems::bond_moments::BondMomentPhysics;
use rockcut_systems::packing::{measure, pack, Packing, PackingStats};
use rockcut_systems::params::{ContactLaw, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::simulation::bond_range;
use rockcut_systems::softening::BondSofteningPhysics;
use rockcut_systems::walls::Wall;
use rockcut_systems::{bonds::Bonds, AssemblySetup, Simulation};

use crate::scene::element_tools::element_physics;
use crate::scene::energy_section::energy_physics;
use crate::scene::fracture_section::softening_physics;
use crate::scene::heat_section::heat_plugin;
use crate::scene::mesh_io;
use crate::scene::packing_file::SpecimenPacking;
use crate::scene::supports_section::support_physics;
use crate::scene::tool_frame::ToolFrame;
use crate::scene::tool_shapes::{Disc, Pick};
use crate::scene::wear_section::wear_plugin;
use crate::scene::{
    DtSpec, EndSpec, MotionSpec, Restitution, SceneError, SceneFile, ToolShapeSpec, ToolSpec,
};
use glam::DQuat;
use rockcut_systems::params::Dimension;
use rockcut_systems::supports::SupportPhysics;
use rockcut_systems::tools::{Tool, ToolFacets, ToolMotion};

/// The largest tool accepted (m across its body origin): more than any cutterhead.
const MAX_TOOL_SIZE: f64 = 100.0;

fn build_tool(
    file: &SceneFile,
    k: usize,
    spec: &ToolSpec,
    cell: f64,
) -> Result<((Tool, ToolFacets), ToolFrame), SceneError> {
    let dim = file.scene.dimension;
    // Occurrence 0 of `name` is the scene's own, then the walls', then the tools'.
    let at = |msg: String| file.error_at("name", 1 + file.scene.walls.len() + k, msg);
    let segments = |s: Option<u32>, default: u32| s.unwrap_or(default).max(8);
    let invalid = |kind: &str, e: String| {
        at(format!(
            "tool \"{}\": the {kind} parameters give no valid shape: {e}",
            spec.name
        ))
    };
    let (surface, disc_radius) = match &spec.shape {
        ToolShapeSpec::Pick {
            tip_radius,
            cone_angle_deg,
            tip_length,
            body_diameter,
            body_length,
            attack_deg,
            tilt_deg,
            segments: n,
        } => {
            let pick = Pick {
                tip_radius: tip_radius.0,
                cone_angle_deg: cone_angle_deg.0,
                tip_length: tip_length.0,
                body_diameter: body_diameter.0,
                body_length: body_length.0,
                attack_deg: *attack_deg,
                tilt_deg: *tilt_deg,
                segments: segments(*n, 24),
            };
            let s = match dim {
                Dimension::D2 => pick.section(),
                Dimension::D3 => pick.mesh(),
            };
            (s.map_err(|e| invalid("pick", e.to_string()))?, None)
        }
        ToolShapeSpec::Disc {
            diameter,
            tip_width,
            edge_angle_deg,
            ring_depth,
            segments: n,
        } => {
            let disc = Disc {
                diameter: diameter.0,
                tip_width: tip_width.0,
                edge_angle_deg: edge_angle_deg.0,
                ring_depth: ring_depth.0,
                segments: segments(*n, 96),
            };
            let s = match dim {
                Dimension::D2 => disc.section(),
                Dimension::D3 => disc.mesh(),
            };
            (
                s.map_err(|e| invalid("disc", e.to_string()))?,
                Some(disc.radius()),
            )
        }
        ToolShapeSpec::Mesh { file: mesh, scale } => {
            let path = std::path::Path::new(mesh);
            let beside = file.path.parent().map(|d| d.join(mesh));
            let path = if path.exists() {
                path.to_owned()
            } else {
                beside
                    .filter(|p| p.exists())
                    .unwrap_or_else(|| path.to_owned())
            };
            let s = mesh_io::load(&path, scale.map_or(1.0, |s| s.0))
                .map_err(|e| at(format!("tool \"{}\": {e}", spec.name)))?;
            (s, None)
        }
        ToolShapeSpec::Polyline { points } => (
            rockcut_systems::tool_geometry::ToolSurface::polyline(points.clone())
                .map_err(|e| at(format!("tool \"{}\": {e}", spec.name)))?,
            None,
        ),
    };
    let base_rotation = match spec.rotation {
        Some(r) if r.axis.length() > 0.0 => {
            DQuat::from_axis_angle(r.axis.normalize(), r.angle_deg.to_radians())
        }
        Some(_) => {
            return Err(at(format!(
                "tool \"{}\": the rotation axis is zero; give a direction such as (0, 0, 1)",
                spec.name
            )))
        }
        None => DQuat::IDENTITY,
    };
    let planar = |v: DVec3| {
        if dim == Dimension::D2 {
            DVec3::new(v.x, v.y, 0.0)
        } else {
            v
        }
    };
    let canonical = [DVec3::X, DVec3::Y, DVec3::Z].map(|a| base_rotation * a);
    let (motion, frame) = match spec.motion {
        MotionSpec::Translate { velocity } => (
            ToolMotion::translation(planar(velocity)),
            ToolFrame {
                labels: ["cutting", "normal", "side"].map(String::from),
                axes: canonical,
                turns: false,
                disc: false,
            },
        ),
        MotionSpec::Rotate {
            center,
            axis,
            omega,
            swing,
        } => {
            if axis.length() == 0.0 || (dim == Dimension::D2 && axis.x.abs() + axis.y.abs() > 0.0) {
                return Err(at(format!(
                    "tool \"{}\": the rotation axis must be non-zero (and (0, 0, ±1) in 2D)",
                    spec.name
                )));
            }
            (
                ToolMotion {
                    velocity: planar(swing),
                    center: planar(center),
                    axis: axis.normalize(),
                    omega,
                    free_spin_inertia: None,
                },
                ToolFrame {
                    labels: ["cutting", "normal", "side"].map(String::from),
                    axes: canonical,
                    turns: true,
                    disc: false,
                },
            )
        }
        MotionSpec::Roll {
            velocity,
            toward_rock,
            radius,
            free_inertia,
        } => {
            let r = radius.map(|r| r.0).or(disc_radius).ok_or_else(|| {
                at(format!(
                    "tool \"{}\": Roll needs the rolling radius; add radius: R (m)",
                    spec.name
                ))
            })?;
            let (v, d) = (planar(velocity), planar(toward_rock));
            if v.length() == 0.0
                || d.length() == 0.0
                || v.normalize().dot(d.normalize()).abs() > 1e-9
            {
                return Err(at(format!("tool \"{}\": Roll needs a non-zero velocity perpendicular to a non-zero toward_rock", spec.name)));
            }
            // No slip at the contact c + R d: v + ω × (R d) = 0, so ω = v × d / R.
            let spin = v.cross(d.normalize()) / r;
            let axle = base_rotation * DVec3::Z;
            if matches!(spec.shape, ToolShapeSpec::Disc { .. })
                && dim == Dimension::D3
                && spin.normalize().dot(axle).abs() < 1.0 - 1e-9
            {
                return Err(at(format!(
                    "tool \"{}\": the disc's axle {axle} is not perpendicular to both velocity and toward_rock, so it would not roll; turn the disc with rotation or change velocity",
                    spec.name
                )));
            }
            let x = v.normalize();
            let y = -d.normalize();
            (
                ToolMotion {
                    velocity: v,
                    center: planar(spec.position),
                    axis: spin.normalize(),
                    omega: spin.length(),
                    free_spin_inertia: free_inertia.map(|i| i.0),
                },
                ToolFrame {
                    labels: ["normal", "rolling", "side"].map(String::from),
                    axes: [x, y, x.cross(y)],
                    turns: false,
                    disc: true,
                },
            )
        }
    };
    let size = 2.0 * surface.reach();
    if !(size.is_finite() && size <= MAX_TOOL_SIZE) {
        return Err(at(format!(
            "tool \"{}\" is {size:e} m across; a cutting tool is at most {MAX_TOOL_SIZE} m: \
             give its dimensions in metres",
            spec.name
        )));
    }
    let law = ContactLaw {
        kn: spec.kn.0,
        kt: spec.kt.0,
        friction: spec.friction.0,
        damping_ratio: Restitution::damping_ratio(spec.restitution),
    };
    let tool = Tool::new(
        spec.name.clone(),
        law,
        motion,
        planar(spec.position),
        base_rotation,
    );
    Ok(((tool, ToolFacets::new(surface, cell)), frame))
}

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
    /// The bond plugins its materials ask for.
    pub bond_plugins: BondPlugins,
    /// The supports plugin, when the scene has supports.
    pub supports: Option<SupportPhysics>,
}

/// The bond plugins a scene's materials ask for.
pub struct BondPlugins {
    /// Bond moments, when a material has `moments`.
    pub moments: Option<BondMomentPhysics>,
    /// Softening bonds, when a material has a `fracture` energy.
    pub softening: Option<BondSofteningPhysics>,
}

/// The simulation of `setup` with the bond physics its materials ask for.
pub fn simulation(setup: AssemblySetup, bond_plugins: BondPlugins) -> Simulation {
    let mut sim = Simulation::new(setup);
    if let Some(moments) = bond_plugins.moments {
        sim.add_physics(moments);
    }
    if let Some(softening) = bond_plugins.softening {
        sim.add_physics(softening);
    }
    sim
}

pub fn prepare(file: &SceneFile) -> Result<Prepared, SceneError> {
    let scene = &file.scene;
    let dim = scene.dimension;
    let material_names: Vec<String> = scene.materials.keys().cloned().collect();
    let materials = Materials::new(scene.materials.values().map(|m| m.to_material()).collect());

    let mut positions = Vec::new();
    let mut radii = Vec::new();
    let mut material_ids = Vec::new();
    let mut ranges = Vec::new();
    let mut specimen_ranges = Vec::new();
    let mut packings = Vec::new();
    for (k, sp) in scene.specimens.iter().enumerate() {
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
        let start = positions.len();
        material_ids.extend(std::iter::repeat_n(id, packing.positions.len()));
        positions.extend(packing.positions);
        radii.extend(packing.radii);
        ranges.push((start..positions.len(), sp.bond_gap()));
        specimen_ranges.push(start..positions.len());
        packings.push(packing.stats);
    }
    let particles = Particles::new(dim, positions, radii, material_ids, &materials.list);
    let mut bond_list = Vec::new();
    for (range, gap) in ranges {
        bond_list.extend(bond_range(dim, &particles, &materials, range, gap));
    }
    let bonds = Bonds::new(
        particles.len(),
        Bonds::material_laws(&materials.list),
        bond_list,
    );

    let supports = support_physics(file, &particles, &specimen_ranges)?;
    let walls = scene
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
        .collect();
    let r_max = particles.radius.iter().cloned().fold(0.0, f64::max);
    let mut tools = Vec::new();
    let mut tool_frames = Vec::new();
    for (k, spec) in scene.tools.iter().enumerate() {
        let (tool, frame) = build_tool(file, k, spec, 2.0 * r_max)?;
        tools.push(tool);
        tool_frames.push(frame);
    }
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
        walls,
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
    setup.dt = match scene.time.dt {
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
    };
    let steps = match scene.time.end {
        EndSpec::Steps(n) => n,
        EndSpec::Seconds(t) => crate::scene::checks::steps_for(file, t.0, setup.dt)?,
        EndSpec::Travel(d) => {
            crate::scene::checks::steps_for(file, d.0 / first_tool_speed(file)?, setup.dt)?
        }
    };
    let tool_placements = crate::scene::checks::check_placement(file, &setup)?;
    Ok(Prepared {
        setup,
        tool_placements,
        tool_frames,
        packings,
        critical_dt,
        steps,
        material_names,
        bond_plugins: BondPlugins {
            moments: bond_moments,
            softening: softening_physics(scene),
        },
        supports,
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

pub fn ready(file: &SceneFile) -> Result<Ready, SceneError> {
    let prepared = prepare(file)?;
    let mut sim = simulation(prepared.setup, prepared.bond_plugins);
    if let Some(supports) = prepared.supports {
        sim.add_physics(supports);
    }
    if let Some(energy) = energy_physics(&file.scene) {
        sim.add_physics(energy);
    }
    if let Some(elements) = element_physics(file, &sim)? {
        sim.add_physics(elements);
    }
    if let Some(heat) = heat_plugin(file, &sim)? {
        sim.add_physics(heat);
    }
    if let Some(wear) = wear_plugin(file, &sim)? {
        sim.add_physics(wear);
    }
    Ok(Ready {
        sim,
        tool_frames: prepared.tool_frames,
        packings: prepared.packings,
        critical_dt: prepared.critical_dt,
        steps: prepared.steps,
    })
}
