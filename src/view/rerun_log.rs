//! The Rerun logger: an Output-stage system that streams particles, broken bonds, walls and wall
//! forces on the `step` and `sim_time` timelines. With the thermal model on, it also colours the
//! tools by their thermal nodes' temperature and logs each tool's peak temperature.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::DVec3;

use rockcut_systems::bonds::Bonds;
use rockcut_systems::fragments::Clusters;
use rockcut_systems::heat::{HeatParameters, Thermal, ToolThermal};
use rockcut_systems::params::{Dimension, SimClock};
use rockcut_systems::particles::Particles;
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolLoad, ToolOrder};
use rockcut_systems::walls::{Wall, WallLoad, WallOrder};
use rockcut_systems::wear::ToolWear;

use std::path::Path;
use std::time::Duration;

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
    /// The highest temperature (°C) of rock and tools on the frames logged so far: the top of
    /// the temperature colour scale, which starts at the heat section's `initial_c`, so that a
    /// colour means the same temperature on every frame.
    hottest_c: Option<f64>,
    /// For each tool entity, the surface node whose temperature colours each mesh vertex (3D)
    /// or outline segment (2D), in the surface's order.
    tool_color_nodes: HashMap<Entity, (u64, Vec<usize>)>,
    /// For each worn 3D tool, the reshape count of the mesh last logged.
    logged_shapes: HashMap<Entity, u64>,
    /// The deepest wear of any tool on the frames logged so far (m): the top of the wear
    /// colour scale.
    deepest_m: f64,
}

/// The temperature colour scale: `lo` (blue) to `hi` (red), °C.
#[derive(Clone, Copy, Debug)]
struct TemperatureScale {
    lo: f64,
    hi: f64,
}

impl TemperatureScale {
    fn color(&self, t: f64) -> rerun::Color {
        colormap((t - self.lo) / (self.hi - self.lo).max(1e-9))
    }
}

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
            hottest_c: None,
            tool_color_nodes: HashMap::new(),
            logged_shapes: HashMap::new(),
            deepest_m: 0.0,
        }
    }

    /// The temperature colour scale of this frame, after raising the running maximum to the
    /// hottest particle or tool node now; `None` without the thermal model. Both logger
    /// systems call it on a frame, in either order, and get the same scale.
    fn temperature_scale<'a>(
        &mut self,
        heat: Option<&HeatParameters>,
        rock: Option<&Thermal>,
        tools: impl Iterator<Item = &'a ToolThermal>,
    ) -> Option<TemperatureScale> {
        let lo = heat?.initial_c;
        let now = rock
            .into_iter()
            .flat_map(|t| t.temperature.iter())
            .chain(tools.flat_map(|t| t.temperature.iter()))
            .copied()
            .filter(|t| t.is_finite())
            .fold(lo, f64::max);
        let hi = self.hottest_c.map_or(now, |h| h.max(now));
        self.hottest_c = Some(hi);
        Some(TemperatureScale { lo, hi })
    }

    /// The surface node that colours each of `points` (body frame) of a tool, computed once
    /// per tool shape (`shape`: the reshapes so far).
    fn color_nodes(
        &mut self,
        tool: Entity,
        shape: u64,
        thermal: &ToolThermal,
        points: impl ExactSizeIterator<Item = DVec3>,
    ) -> &[usize] {
        let n = points.len();
        let (version, nodes) = self.tool_color_nodes.entry(tool).or_default();
        if nodes.len() != n || *version != shape {
            *nodes = points.map(|p| thermal.nearest_surface_node(p)).collect();
            *version = shape;
        }
        nodes
    }

    /// The temperature colour of each of `points` (body frame) of a tool: its nearest surface
    /// node's ([`Self::color_nodes`]).
    fn node_colors(
        &mut self,
        tool: Entity,
        shape: u64,
        thermal: &ToolThermal,
        scale: TemperatureScale,
        points: impl ExactSizeIterator<Item = DVec3>,
    ) -> Vec<rerun::Color> {
        self.color_nodes(tool, shape, thermal, points)
            .iter()
            .map(|&n| scale.color(thermal.temperature[n]))
            .collect()
    }

    /// Sets the recording's timelines to this step; false when no frame is due.
    pub(crate) fn begin_frame(&self, clock: &SimClock) -> bool {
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

    /// A tool's peak temperature as the scalar time series `<path>/peak_temperature_c`.
    fn log_peak_temperature(&mut self, path: &str, thermal: &ToolThermal) {
        let (peak, _) = thermal.peak_and_mean();
        let r = self.rec.log(
            format!("{path}/peak_temperature_c"),
            &rerun::Scalars::single(peak),
        );
        self.check(r);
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

/// Output stage: logs one frame every `interval` steps.
#[allow(clippy::too_many_arguments)]
pub fn log_to_rerun(
    mut logger: ResMut<RerunLogger>,
    clock: Res<SimClock>,
    dim: Res<Dimension>,
    assembly: Query<(&Particles, &Bonds, Option<&Thermal>)>,
    order: Res<WallOrder>,
    walls: Query<(&Wall, &WallLoad)>,
    heat: Option<Res<HeatParameters>>,
    tool_bodies: Query<&ToolThermal>,
) {
    if !logger.begin_frame(&clock) {
        return;
    }
    let rec = logger.rec.clone();
    let mut lo = DVec3::splat(f64::MAX);
    let mut hi = DVec3::splat(f64::MIN);
    for (p, bonds, thermal) in &assembly {
        for &x in &p.position {
            lo = lo.min(x);
            hi = hi.max(x);
        }
        let colors = logger.particle_colors(p, bonds, thermal, heat.as_deref(), tool_bodies.iter());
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
    /// Each particle's colour by the logger's `color_by`.
    fn particle_colors<'a>(
        &mut self,
        p: &Particles,
        bonds: &Bonds,
        thermal: Option<&Thermal>,
        heat: Option<&HeatParameters>,
        tool_bodies: impl Iterator<Item = &'a ToolThermal>,
    ) -> Vec<rerun::Color> {
        let damage = |i| colormap(bonds.damage(i));
        match self.color_by {
            ColorBy::Damage => (0..p.len()).map(damage).collect(),
            ColorBy::Temperature => {
                let scale = self.temperature_scale(heat, thermal, tool_bodies);
                match (thermal, scale) {
                    (Some(t), Some(scale)) => {
                        t.temperature.iter().map(|&c| scale.color(c)).collect()
                    }
                    // Scene checking refuses Temperature without a heat section; a run built
                    // otherwise shows the damage.
                    _ => (0..p.len()).map(damage).collect(),
                }
            }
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

/// What the tool logger reads of a tool.
type ToolView = (
    &'static Tool,
    &'static ToolFacets,
    &'static ToolLoad,
    Option<&'static ToolThermal>,
    Option<&'static ToolWear>,
);

/// Output stage: logs every tool (its mesh once, then its pose; its outline in 2D), its force
/// arrow and its force components, on the logger's frames. With the thermal model on, the
/// tool is coloured by temperature on the particles' scale (each 3D mesh vertex and each 2D
/// outline segment takes its nearest surface node's temperature; in 2D the thermal nodes are
/// also drawn, as points under `tools/<name>/temperature`) and its peak temperature is logged
/// as `tools/<name>/peak_temperature_c`.
#[allow(clippy::too_many_arguments)]
pub fn log_tools_to_rerun(
    mut logger: ResMut<RerunLogger>,
    clock: Res<SimClock>,
    dim: Res<Dimension>,
    tool_order: Res<ToolOrder>,
    tools: Query<ToolView>,
    heat: Option<Res<HeatParameters>>,
    rock: Query<&Thermal>,
) {
    if !logger.begin_frame(&clock) {
        return;
    }
    let rec = logger.rec.clone();
    let scale = logger.temperature_scale(
        heat.as_deref(),
        rock.iter().next(),
        tool_order
            .0
            .iter()
            .filter_map(|&e| tools.get(e).ok().and_then(|t| t.3)),
    );
    logger.deepest_m = tool_order
        .0
        .iter()
        .filter_map(|&e| tools.get(e).ok().and_then(|t| t.4))
        .map(ToolWear::max_depth)
        .fold(logger.deepest_m, f64::max);
    for (entity, (tool, facets, load, thermal, wear)) in tool_order
        .0
        .iter()
        .filter_map(|&e| tools.get(e).ok().map(|t| (e, t)))
    {
        logger.largest_tool_force = logger.largest_tool_force.max(load.force.length());
        let drawing = ToolDrawing {
            entity,
            tool,
            surface: &facets.surface,
            heated: thermal.zip(scale),
            wear,
            arrow: load.force * (facets.surface.reach() / logger.largest_tool_force.max(1e-30)),
            path: format!("tools/{}", tool.name),
        };
        let result = match *dim {
            Dimension::D2 => log_tool_2d(&mut logger, &rec, &drawing),
            Dimension::D3 => log_tool_3d(&mut logger, &rec, &drawing),
        };
        logger.check(result);
        logger.log_force_components(&tool.name, load.force);
        if let Some(thermal) = thermal {
            logger.log_peak_temperature(&drawing.path, thermal);
        }
        if let Some(wear) = wear {
            let result = log_wear(&mut logger, &rec, &drawing, wear, *dim);
            logger.check(result);
        }
    }
    logger.meshes_logged = true;
}

/// One tool on one frame, as the tool logger draws it.
struct ToolDrawing<'a> {
    entity: Entity,
    tool: &'a Tool,
    surface: &'a ToolSurface,
    /// The tool's thermal body and the frame's temperature scale, with the thermal model on.
    heated: Option<(&'a ToolThermal, TemperatureScale)>,
    /// The tool's wear, with the wear model on.
    wear: Option<&'a ToolWear>,
    /// The force arrow, scaled to the tool's size by the largest tool force so far.
    arrow: DVec3,
    /// `tools/<name>`.
    path: String,
}

/// A 2D tool: its outline in the world (heated, segment by segment in its temperature
/// colours, with the thermal nodes) and its force arrow from its position.
fn log_tool_2d(
    logger: &mut RerunLogger,
    rec: &rerun::RecordingStream,
    d: &ToolDrawing,
) -> rerun::RecordingStreamResult<()> {
    let outline = match d.heated {
        None => {
            let mut outline: Vec<[f32; 2]> = d
                .surface
                .vertices
                .iter()
                .map(|&v| f32x2(d.tool.to_world(v)))
                .collect();
            outline.push(outline[0]);
            rec.log(d.path.as_str(), &rerun::LineStrips2D::new([outline]))
        }
        Some((thermal, scale)) => log_heated_outline_2d(logger, rec, d, thermal, scale),
    };
    outline.and_then(|_| {
        rec.log(
            format!("{}/force", d.path),
            &rerun::Arrows2D::from_vectors([f32x2(d.arrow)]).with_origins([f32x2(d.tool.position)]),
        )
    })
}

/// A heated 2D tool's outline, each segment in the colour of the surface node nearest its
/// midpoint, and its thermal nodes as points under `tools/<name>/temperature`.
fn log_heated_outline_2d(
    logger: &mut RerunLogger,
    rec: &rerun::RecordingStream,
    d: &ToolDrawing,
    thermal: &ToolThermal,
    scale: TemperatureScale,
) -> rerun::RecordingStreamResult<()> {
    let (tool, surface) = (d.tool, d.surface);
    let segment = |f: &[u32; 3]| {
        [
            surface.vertices[f[0] as usize],
            surface.vertices[f[1] as usize],
        ]
    };
    let midpoints = surface.facets.iter().map(|f| {
        let [a, b] = segment(f);
        0.5 * (a + b)
    });
    let colors = logger.node_colors(d.entity, d.shape(), thermal, scale, midpoints);
    let segments = surface
        .facets
        .iter()
        .map(|f| segment(f).map(|v| f32x2(tool.to_world(v))));
    let nodes = thermal.nodes.iter().map(|&v| f32x2(tool.to_world(v)));
    rec.log(
        d.path.as_str(),
        &rerun::LineStrips2D::new(segments)
            .with_colors(colors)
            .with_radii([rerun::Radius::new_ui_points(2.0)])
            // Above the particles and the thermal nodes (points, 30).
            .with_draw_order(31.0),
    )
    .and_then(|_| {
        rec.log(
            format!("{}/temperature", d.path),
            &rerun::Points2D::new(nodes)
                .with_radii([0.5 * thermal.spacing as f32])
                .with_colors(thermal.temperature.iter().map(|&t| scale.color(t))),
        )
    })
}

/// A 3D tool: its mesh in its body frame (on the first frame only), its vertices' temperature
/// colours when heated, its pose and its force arrow from its position.
fn log_tool_3d(
    logger: &mut RerunLogger,
    rec: &rerun::RecordingStream,
    d: &ToolDrawing,
) -> rerun::RecordingStreamResult<()> {
    let body = format!("{}/body", d.path);
    let mesh = match d.wear {
        // A worn tool's mesh changes: it is logged on the timeline after every reshape.
        Some(_) if logger.logged_shapes.get(&d.entity) != Some(&d.shape()) => {
            logger.logged_shapes.insert(d.entity, d.shape());
            rec.log(body.as_str(), &body_mesh(d.surface, d.heated.is_some()))
        }
        Some(_) => Ok(()),
        None if logger.meshes_logged => Ok(()),
        None => rec.log_static(body.as_str(), &body_mesh(d.surface, d.heated.is_some())),
    };
    let colors = d.heated.map(|(thermal, scale)| {
        let vertices = d.surface.vertices.iter().copied();
        logger.node_colors(d.entity, d.shape(), thermal, scale, vertices)
    });
    let q = d.tool.rotation.as_quat().to_array();
    mesh.and_then(|_| match colors {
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
fn body_mesh(surface: &ToolSurface, heated: bool) -> rerun::Mesh3D {
    let mesh = rerun::Mesh3D::new(surface.vertices.iter().map(|&v| f32x3(v)))
        .with_triangle_indices(surface.facets.iter().copied());
    // A heated tool's vertex colours change from frame to frame, so they are logged on the
    // timeline, without a (static) tint over them.
    if heated {
        mesh
    } else {
        mesh.with_albedo_factor([200u8, 200, 210])
    }
}

impl ToolDrawing<'_> {
    /// The shape's version: the reshapes so far (0 for a tool that does not wear).
    fn shape(&self) -> u64 {
        self.wear.map_or(0, |w| w.counts.reshapes)
    }
}

/// A worn tool's wear map under `tools/<name>/wear`, each vertex coloured by its depth below
/// the initial surface (blue 0 to red the deepest so far): in 3D a copy of the mesh in the
/// world (hide the body to see it), in 2D points at the outline's vertices.
fn log_wear(
    logger: &mut RerunLogger,
    rec: &rerun::RecordingStream,
    d: &ToolDrawing,
    wear: &ToolWear,
    dim: Dimension,
) -> rerun::RecordingStreamResult<()> {
    let path = format!("{}/wear", d.path);
    let top = logger.deepest_m.max(1e-30);
    let colors = wear.depth.iter().map(|&z| colormap(z / top));
    let world = d.surface.vertices.iter().map(|&v| d.tool.to_world(v));
    match dim {
        Dimension::D2 => {
            let spacing = d
                .surface
                .shortest_edges()
                .into_iter()
                .fold(f64::INFINITY, f64::min);
            rec.log(
                path.as_str(),
                &rerun::Points2D::new(world.map(f32x2))
                    .with_colors(colors)
                    .with_radii([0.5 * spacing as f32])
                    .with_draw_order(32.0),
            )
        }
        Dimension::D3 => rec.log(
            path.as_str(),
            &rerun::Mesh3D::new(world.map(f32x3))
                .with_triangle_indices(d.surface.facets.iter().copied())
                .with_vertex_colors(colors),
        ),
    }
    .and_then(|_| {
        rec.log(
            format!("{}/max_depth_mm", d.path),
            &rerun::Scalars::single(1e3 * wear.max_depth()),
        )
    })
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

/// Adds the logger systems to the Output stage and logs the initial state.
pub fn attach_logger(
    sim: &mut Simulation,
    rec: rerun::RecordingStream,
    interval: u64,
    color_by: ColorBy,
) -> Result<(), AppError> {
    sim.world
        .insert_resource(RerunLogger::new(rec, interval, color_by));
    sim.schedule
        .add_systems((log_to_rerun, log_tools_to_rerun).in_set(Stage::Output));
    for result in [
        sim.world.run_system_once(log_to_rerun),
        sim.world.run_system_once(log_tools_to_rerun),
    ] {
        result.map_err(|e| AppError(format!("Rerun logger: {e}")))?;
    }
    Ok(())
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
