//! The Rerun logger: an Output-stage system that streams, on the `step` and `sim_time`
//! timelines, a frame every `interval` steps: particles, broken bonds, walls, tools and their
//! forces. A frame is a schedule of its own ([`RerunFrame`]): each physics adds its systems to
//! it (`AppPhysics::log_to_rerun`), those in [`RerunSet::Style`] handing the core drawing their
//! colours and tool shapes ([`FrameStyle`]) before the core draws in [`RerunSet::Draw`].

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::DVec3;

use rockcut_systems::bonds::Bonds;
use rockcut_systems::fragments::Clusters;
use rockcut_systems::params::{Dimension, SimClock};
use rockcut_systems::particles::Particles;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolLoad, ToolOrder};
use rockcut_systems::walls::{Wall, WallLoad, WallOrder};

use std::path::Path;
use std::time::Duration;

use bevy_ecs::schedule::SingleThreadedExecutor;
use bevy_ecs::system::RunSystemOnce;
use rockcut_systems::{Simulation, Stage};

use crate::error::AppError;
use crate::scene::ColorBy;

/// Where the Rerun stream goes.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum RerunMode {
    Off,
    /// `recording.rrd` in the output folder.
    Save,
    /// A running viewer at this gRPC URL.
    Connect(String),
}

impl RerunMode {
    pub const DEFAULT_URL: &'static str = "rerun+http://127.0.0.1:9876/proxy";
}

/// The recording stream and what to log.
#[derive(Resource)]
pub struct RerunLogger {
    pub rec: rerun::RecordingStream,
    /// Steps between frames.
    pub interval: u64,
    pub color_by: ColorBy,
    /// Log calls that failed (reported at the end of the run).
    pub failures: u64,
    pub first_failure: Option<String>,
    /// Largest tool force seen so far (N), which scales the force arrows to the tool's size.
    pub largest_tool_force: f64,
    /// Whether the tools' meshes have been logged (once, in their body frames).
    pub meshes_logged: bool,
    /// The bonded clusters of the first frame, against which fragments are told apart.
    initial_clusters: Option<Clusters>,
    /// For each tool whose shape changes, the shape version of the mesh last logged.
    logged_shapes: HashMap<Entity, u64>,
    /// What the physics' systems give the frame being logged.
    pub style: FrameStyle,
}

/// What the physics' Rerun systems give the frame being logged, for the core to draw with:
/// written in [`RerunSet::Style`], read in [`RerunSet::Draw`], cleared after each frame.
#[derive(Default)]
pub struct FrameStyle {
    /// The particles' colours, where the scene's `color_by` is a physics' (temperature).
    pub particles: Option<Vec<rerun::Color>>,
    /// A tool's colours: one per 3D mesh vertex or per 2D outline segment.
    pub tools: HashMap<Entity, Vec<rerun::Color>>,
    /// The shape version of each tool whose shape changes (wear's reshapes), so that its mesh is
    /// logged anew when it changes.
    pub shapes: HashMap<Entity, u64>,
}

/// The two parts of a frame: the physics' styles, then the drawing.
#[derive(SystemSet, Clone, Debug, PartialEq, Eq, Hash)]
pub enum RerunSet {
    Style,
    Draw,
}

/// The systems of one Rerun frame, run by the Output stage every `interval` steps.
#[derive(Resource)]
pub struct RerunFrame(Schedule);

impl RerunLogger {
    pub fn new(rec: rerun::RecordingStream, interval: u64, color_by: ColorBy) -> Self {
        Self {
            rec,
            interval,
            color_by,
            failures: 0,
            first_failure: None,
            largest_tool_force: 0.0,
            meshes_logged: false,
            initial_clusters: None,
            logged_shapes: HashMap::new(),
            style: FrameStyle::default(),
        }
    }

    /// Sets the recording's timelines to this step; false when no frame is due.
    fn begin_frame(&self, clock: &SimClock) -> bool {
        if !clock.step.is_multiple_of(self.interval) {
            return false;
        }
        self.rec.set_time_sequence("step", clock.step as i64);
        self.rec.set_duration_secs("sim_time", clock.time);
        true
    }

    /// The three components of a body's force as scalar time series `forces/<name>/f{x,y,z}`.
    pub(crate) fn log_force_components(&mut self, name: &str, force: DVec3) {
        for (axis, value) in ["fx", "fy", "fz"].iter().zip(force.to_array()) {
            let r = self.rec.log(
                format!("forces/{name}/{axis}"),
                &rerun::Scalars::single(value),
            );
            self.check(r);
        }
    }

    pub(crate) fn check(&mut self, result: rerun::RecordingStreamResult<()>) {
        if let Err(e) = result {
            self.failures += 1;
            self.first_failure.get_or_insert_with(|| e.to_string());
        }
    }
}

/// The rock in slate blue; detached fragments (`Some(cluster label)`) in bright colours that
/// differ from one label to the next.
fn fragment_color(fragment: Option<u32>) -> rerun::Color {
    let Some(label) = fragment else {
        return rerun::Color::from_rgb(90, 110, 160);
    };
    let hue = (label as f64 * 0.618_033_988_75).fract();
    let (r, g, b) = hsv(hue);
    rerun::Color::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

/// A fully saturated, bright colour of the given hue in [0, 1).
fn hsv(h: f64) -> (f64, f64, f64) {
    let x = 6.0 * h;
    let f = x.fract();
    match x as u32 {
        0 => (1.0, f, 0.0),
        1 => (1.0 - f, 1.0, 0.0),
        2 => (0.0, 1.0, f),
        3 => (0.0, 1.0 - f, 1.0),
        4 => (f, 0.0, 1.0),
        _ => (1.0, 0.0, 1.0 - f),
    }
}

/// Blue (0) through white to red (1).
pub(crate) fn colormap(x: f64) -> rerun::Color {
    let x = x.clamp(0.0, 1.0);
    let (r, g, b) = if x < 0.5 {
        let t = x / 0.5;
        (0.23 + 0.77 * t, 0.30 + 0.70 * t, 0.75 + 0.25 * t)
    } else {
        let t = (x - 0.5) / 0.5;
        (1.0, 1.0 - 0.8 * t, 1.0 - 0.85 * t)
    };
    rerun::Color::from_rgb((r * 255.0) as u8, (g * 255.0) as u8, (b * 255.0) as u8)
}

/// A broken bond drawn as a crack: a segment across the bond axis at the midpoint of the two
/// particles, as long as their mean radius.
fn crack(p: &Particles, i: u32, j: u32) -> [DVec3; 2] {
    let (i, j) = (i as usize, j as usize);
    let mid = 0.5 * (p.position[i] + p.position[j]);
    let axis = (p.position[j] - p.position[i]).normalize_or(DVec3::X);
    let across = if axis.z == 0.0 {
        DVec3::new(-axis.y, axis.x, 0.0)
    } else {
        axis.any_orthonormal_vector()
    };
    let half = 0.25 * (p.radius[i] + p.radius[j]);
    [mid - across * half, mid + across * half]
}

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

fn f32x2(v: DVec3) -> [f32; 2] {
    [v.x as f32, v.y as f32]
}

/// Output stage: on every `interval`-th step, sets the timelines and runs the frame's systems.
fn log_rerun_frame(world: &mut World) {
    let due = world
        .resource::<RerunLogger>()
        .begin_frame(world.resource::<SimClock>());
    if !due {
        return;
    }
    world.resource_scope(|world, mut frame: Mut<RerunFrame>| frame.0.run(world));
    world.resource_mut::<RerunLogger>().style = FrameStyle::default();
}

/// A frame's drawing: the particles, broken bonds and walls.
fn log_particles_and_walls(
    mut logger: ResMut<RerunLogger>,
    dim: Res<Dimension>,
    assembly: Query<(&Particles, &Bonds)>,
    order: Res<WallOrder>,
    walls: Query<(&Wall, &WallLoad)>,
) {
    let rec = logger.rec.clone();
    let mut lo = DVec3::splat(f64::MAX);
    let mut hi = DVec3::splat(f64::MIN);
    for (p, bonds) in &assembly {
        for &x in &p.position {
            lo = lo.min(x);
            hi = hi.max(x);
        }
        let colors = logger.particle_colors(p, bonds);
        let result = log_particles(&rec, *dim, p, bonds, colors);
        logger.check(result);
    }
    let extent = (hi - lo).max_element().max(1e-6);
    let centre = 0.5 * (lo + hi);
    for (wall, load) in order.0.iter().filter_map(|&e| walls.get(e).ok()) {
        let result = log_wall(&rec, *dim, wall, centre, 0.6 * extent);
        logger.check(result);
        logger.log_force_components(&wall.name, load.force);
    }
}

impl RerunLogger {
    /// Each particle's colour by the logger's `color_by`: a physics' colours where it gave
    /// them ([`FrameStyle::particles`]).
    fn particle_colors(&mut self, p: &Particles, bonds: &Bonds) -> Vec<rerun::Color> {
        if let Some(colors) = self.style.particles.take() {
            return colors;
        }
        let damage = |i| colormap(bonds.damage(i));
        match self.color_by {
            // Scene checking refuses a physics' colouring without its physics; a run built
            // otherwise shows the damage.
            ColorBy::Damage | ColorBy::Temperature => (0..p.len()).map(damage).collect(),
            ColorBy::Fragment => {
                let clusters = Clusters::of(p.len(), bonds);
                let initial = self
                    .initial_clusters
                    .get_or_insert_with(|| clusters.clone());
                let detached = clusters.detached_since(initial);
                (0..p.len())
                    .map(|i| fragment_color(detached[i].then_some(clusters.label[i])))
                    .collect()
            }
            ColorBy::Speed => {
                let vmax = p.velocity.iter().map(|v| v.length()).fold(1e-30, f64::max);
                p.velocity
                    .iter()
                    .map(|v| colormap(v.length() / vmax))
                    .collect()
            }
        }
    }
}

/// The particles as points of their radii and `colors`, and the broken bonds as cracks.
fn log_particles(
    rec: &rerun::RecordingStream,
    dim: Dimension,
    p: &Particles,
    bonds: &Bonds,
    colors: Vec<rerun::Color>,
) -> rerun::RecordingStreamResult<()> {
    let radii = p.radius.iter().map(|&r| r as f32);
    let broken = bonds.list.iter().filter(|b| !b.intact);
    let crack_color = [rerun::Color::from_rgb(255, 200, 0)];
    match dim {
        Dimension::D2 => {
            let points = p.position.iter().map(|&x| f32x2(x));
            rec.log(
                "particles",
                &rerun::Points2D::new(points)
                    .with_radii(radii)
                    .with_colors(colors),
            )?;
            let cracks = broken.map(|b| crack(p, b.i, b.j).map(f32x2));
            rec.log(
                "broken_bonds",
                &rerun::LineStrips2D::new(cracks).with_colors(crack_color),
            )
        }
        Dimension::D3 => {
            let points = p.position.iter().map(|&x| f32x3(x));
            rec.log(
                "particles",
                &rerun::Points3D::new(points)
                    .with_radii(radii)
                    .with_colors(colors),
            )?;
            let cracks = broken.map(|b| crack(p, b.i, b.j).map(f32x3));
            rec.log(
                "broken_bonds",
                &rerun::LineStrips3D::new(cracks).with_colors(crack_color),
            )
        }
    }
}

/// A wall as a square of side 2·`half` (a segment in 2D) centred where the particles are.
fn log_wall(
    rec: &rerun::RecordingStream,
    dim: Dimension,
    wall: &Wall,
    centre: DVec3,
    half: f64,
) -> rerun::RecordingStreamResult<()> {
    let n = wall.normal;
    let on_plane = centre - n * (centre - wall.point).dot(n);
    let path = format!("walls/{}", wall.name);
    match dim {
        Dimension::D2 => {
            let t = DVec3::new(-n.y, n.x, 0.0);
            rec.log(
                path.as_str(),
                &rerun::LineStrips2D::new([[
                    f32x2(on_plane - t * half),
                    f32x2(on_plane + t * half),
                ]]),
            )
        }
        Dimension::D3 => {
            let u = n.any_orthonormal_vector();
            let v = n.cross(u);
            let corners = [
                on_plane + (u + v) * half,
                on_plane + (u - v) * half,
                on_plane - (u + v) * half,
                on_plane - (u - v) * half,
                on_plane + (u + v) * half,
            ];
            rec.log(
                path.as_str(),
                &rerun::LineStrips3D::new([corners.map(f32x3)]),
            )
        }
    }
}

/// A frame's drawing of every tool (its mesh once, or after each change of its shape, then its
/// pose; its outline in 2D), its force arrow and its force components, in the colours a
/// physics gave it ([`FrameStyle::tools`]).
fn log_tools(
    mut logger: ResMut<RerunLogger>,
    dim: Res<Dimension>,
    tool_order: Res<ToolOrder>,
    tools: Query<(&Tool, &ToolFacets, &ToolLoad)>,
) {
    let rec = logger.rec.clone();
    for (entity, (tool, facets, load)) in tool_order
        .0
        .iter()
        .filter_map(|&e| tools.get(e).ok().map(|t| (e, t)))
    {
        logger.largest_tool_force = logger.largest_tool_force.max(load.force.length());
        let drawing = ToolDrawing {
            entity,
            tool,
            surface: &facets.surface,
            colors: logger.style.tools.remove(&entity),
            shape: logger.style.shapes.get(&entity).copied(),
            arrow: load.force * (facets.surface.reach() / logger.largest_tool_force.max(1e-30)),
            path: format!("tools/{}", tool.name),
        };
        let result = match *dim {
            Dimension::D2 => log_tool_2d(&rec, &drawing),
            Dimension::D3 => log_tool_3d(&mut logger, &rec, drawing),
        };
        logger.check(result);
        logger.log_force_components(&tool.name, load.force);
    }
    logger.meshes_logged = true;
}

/// One tool on one frame, as the tool logger draws it.
struct ToolDrawing<'a> {
    entity: Entity,
    tool: &'a Tool,
    surface: &'a ToolSurface,
    /// Its colours from a physics: one per 3D mesh vertex or 2D outline segment.
    colors: Option<Vec<rerun::Color>>,
    /// Its shape's version, for a tool whose shape changes.
    shape: Option<u64>,
    /// The force arrow, scaled to the tool's size by the largest tool force so far.
    arrow: DVec3,
    /// `tools/<name>`.
    path: String,
}

/// A 2D tool: its outline in the world (segment by segment in its colours, where it has them)
/// and its force arrow from its position.
fn log_tool_2d(rec: &rerun::RecordingStream, d: &ToolDrawing) -> rerun::RecordingStreamResult<()> {
    let (tool, surface) = (d.tool, d.surface);
    let outline = match &d.colors {
        None => {
            let mut outline: Vec<[f32; 2]> = surface
                .vertices
                .iter()
                .map(|&v| f32x2(tool.to_world(v)))
                .collect();
            outline.push(outline[0]);
            rec.log(d.path.as_str(), &rerun::LineStrips2D::new([outline]))
        }
        Some(colors) => {
            let segments = surface
                .facets
                .iter()
                .map(|f| [f[0], f[1]].map(|v| f32x2(tool.to_world(surface.vertices[v as usize]))));
            rec.log(
                d.path.as_str(),
                &rerun::LineStrips2D::new(segments)
                    .with_colors(colors.clone())
                    .with_radii([rerun::Radius::new_ui_points(2.0)])
                    // Above the particles and a physics' points on the tool (30).
                    .with_draw_order(31.0),
            )
        }
    };
    outline.and_then(|_| {
        rec.log(
            format!("{}/force", d.path),
            &rerun::Arrows2D::from_vectors([f32x2(d.arrow)]).with_origins([f32x2(tool.position)]),
        )
    })
}

/// A 3D tool: its mesh in its body frame (on the first frame, and again after each change of
/// its shape), its vertices' colours where it has them, its pose and its force arrow from its
/// position.
fn log_tool_3d(
    logger: &mut RerunLogger,
    rec: &rerun::RecordingStream,
    d: ToolDrawing,
) -> rerun::RecordingStreamResult<()> {
    let body = format!("{}/body", d.path);
    let colored = d.colors.is_some();
    let mesh = match d.shape {
        // A tool whose shape changes has its mesh logged on the timeline at each new shape.
        Some(shape) if logger.logged_shapes.get(&d.entity) != Some(&shape) => {
            logger.logged_shapes.insert(d.entity, shape);
            rec.log(body.as_str(), &body_mesh(d.surface, colored))
        }
        Some(_) => Ok(()),
        None if logger.meshes_logged => Ok(()),
        None => rec.log_static(body.as_str(), &body_mesh(d.surface, colored)),
    };
    let q = d.tool.rotation.as_quat().to_array();
    mesh.and_then(|_| match d.colors {
        Some(colors) => rec.log(
            body.as_str(),
            &rerun::Mesh3D::update_fields().with_vertex_colors(colors),
        ),
        None => Ok(()),
    })
    .and_then(|_| {
        rec.log(
            body.as_str(),
            &rerun::Transform3D::from_translation_rotation(
                f32x3(d.tool.position),
                rerun::Quaternion::from_xyzw(q),
            ),
        )
    })
    .and_then(|_| {
        rec.log(
            format!("{}/force", d.path),
            &rerun::Arrows3D::from_vectors([f32x3(d.arrow)]).with_origins([f32x3(d.tool.position)]),
        )
    })
}

/// A tool's mesh in its body frame.
fn body_mesh(surface: &ToolSurface, colored: bool) -> rerun::Mesh3D {
    let mesh = rerun::Mesh3D::new(surface.vertices.iter().map(|&v| f32x3(v)))
        .with_triangle_indices(surface.facets.iter().copied());
    // A coloured tool's vertex colours change from frame to frame, so they are logged on the
    // timeline, without a (static) tint over them.
    if colored {
        mesh
    } else {
        mesh.with_albedo_factor([200u8, 200, 210])
    }
}

/// Starts the stream `mode` asks for: a recording at `recording_path` or a connection to a
/// running viewer (refused at once when nothing listens there).
pub fn open_stream(
    mode: &RerunMode,
    recording_path: &Path,
) -> Result<Option<rerun::RecordingStream>, AppError> {
    Ok(match mode {
        RerunMode::Off => None,
        RerunMode::Save => Some(
            rerun::RecordingStreamBuilder::new("rockcut")
                .save(recording_path)
                .map_err(|e| {
                    AppError(format!(
                        "{}: cannot start the recording: {e}",
                        recording_path.display()
                    ))
                })?,
        ),
        RerunMode::Connect(url) => Some({
            check_viewer_listening(url)?;
            rerun::RecordingStreamBuilder::new("rockcut")
                .connect_grpc_opts(url.clone())
                .map_err(|e| AppError(format!("cannot connect to the Rerun viewer at {url}: {e}; start one with `rerun` or use --rerun save")))?
        }),
    })
}

/// Adds the logger to the Output stage, with the frame's core systems and those `physics`
/// adds to the frame's schedule, and logs the frame of the state the run starts at.
pub fn attach_logger(
    sim: &mut Simulation,
    rec: rerun::RecordingStream,
    (interval, color_by): (u64, ColorBy),
    physics: impl FnOnce(&mut Schedule),
) -> Result<(), AppError> {
    sim.world
        .insert_resource(RerunLogger::new(rec, interval, color_by));
    let mut frame = Schedule::default();
    frame.set_executor(SingleThreadedExecutor::new());
    frame.configure_sets(RerunSet::Style.before(RerunSet::Draw));
    frame.add_systems((log_particles_and_walls, log_tools).in_set(RerunSet::Draw));
    physics(&mut frame);
    sim.world.insert_resource(RerunFrame(frame));
    sim.schedule
        .add_systems(log_rerun_frame.in_set(Stage::Output));
    sim.world
        .run_system_once(log_rerun_frame)
        .map_err(|e| AppError(format!("Rerun logger: {e}")))
}

/// Flushes the stream (bounded when streaming to a viewer) and reports what was lost. Call it
/// after the outputs are on disk, so that an absent viewer loses nothing.
pub fn close_stream(sim: &mut Simulation, rec: rerun::RecordingStream, mode: &RerunMode) {
    let flushed = match mode {
        RerunMode::Connect(_) => rec.flush_with_timeout(Duration::from_secs(10)),
        _ => rec.flush_blocking(),
    };
    if let Err(e) = &flushed {
        let hint = match mode {
            RerunMode::Connect(url) => format!(
                "; is a viewer listening at {url}? Start one with `rerun`, or use --rerun save"
            ),
            _ => String::new(),
        };
        eprintln!("warning: the Rerun stream was not fully delivered: {e}{hint}");
    }
    let logger = sim
        .world
        .remove_resource::<RerunLogger>()
        .expect("logger resource");
    if logger.failures > 0 {
        eprintln!(
            "warning: {} Rerun log calls failed; the first: {}",
            logger.failures,
            logger.first_failure.as_deref().unwrap_or("?")
        );
    }
    if flushed.is_err() {
        // Dropping a stream whose viewer never answered waits for it forever inside the
        // Rerun SDK (0.36.3); the undeliverable stream is left to the end of the process.
        std::mem::forget(logger.rec);
        std::mem::forget(rec);
    }
}

/// Fails fast, before a long run, when nothing listens at the viewer's address.
fn check_viewer_listening(url: &str) -> Result<(), AppError> {
    use std::net::{TcpStream, ToSocketAddrs};
    let authority = url
        .split("://")
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .unwrap_or("");
    let Ok(mut addrs) = authority.to_socket_addrs() else {
        return Ok(()); // not a host:port we can probe; let the SDK judge it
    };
    let reachable = addrs.any(|a| TcpStream::connect_timeout(&a, Duration::from_secs(2)).is_ok());
    if reachable {
        Ok(())
    } else {
        Err(AppError(format!(
            "no Rerun viewer is listening at {url}; start one with `rerun` (see README), or use --rerun save"
        )))
    }
}
