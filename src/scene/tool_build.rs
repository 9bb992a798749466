//! A scene's tool section turned into a tool: its surface, its pose, its motion and the frame its
//! forces are reported in.

use std::path::{Path, PathBuf};

use glam::{DQuat, DVec3};

use rockcut_systems::params::{ContactLaw, Dimension};
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::{Tool, ToolFacets, ToolMotion};

use crate::scene::mesh_io;
use crate::scene::tool_frame::ToolFrame;
use crate::scene::tool_shapes::{Disc, Pick};
use crate::scene::{MotionSpec, Restitution, SceneError, SceneFile, ToolShapeSpec, ToolSpec};

/// The largest tool accepted (m across its body origin): more than any cutterhead.
const MAX_TOOL_SIZE: f64 = 100.0;

/// An error at a tool's place in the scene file.
type At<'a> = &'a dyn Fn(String) -> SceneError;

/// Tool `k` of the scene, with facets binned in cells of `cell` (m), and its force frame.
pub fn build_tool(
    file: &SceneFile,
    k: usize,
    spec: &ToolSpec,
    cell: f64,
) -> Result<((Tool, ToolFacets), ToolFrame), SceneError> {
    let dim = file.scene.dimension;
    // Occurrence 0 of `name` is the scene's own, then the walls', then the tools'.
    let at = |msg: String| file.error_at("name", 1 + file.scene.walls.len() + k, msg);
    let (surface, disc_radius) = tool_surface(file, spec, &at)?;
    let base_rotation = tool_rotation(spec, &at)?;
    let (motion, frame) = tool_motion(spec, dim, base_rotation, disc_radius, &at)?;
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
    let position = dim.in_plane(spec.position);
    let tool = Tool::new(spec.name.clone(), law, motion, position, base_rotation);
    Ok(((tool, ToolFacets::new(surface, cell)), frame))
}

/// The tool's surface in its body frame (a section in 2D, a mesh in 3D), and a disc's radius.
fn tool_surface(
    file: &SceneFile,
    spec: &ToolSpec,
    at: At,
) -> Result<(ToolSurface, Option<f64>), SceneError> {
    let dim = file.scene.dimension;
    let segments = |s: Option<u32>, default: u32| s.unwrap_or(default).max(8);
    let invalid = |kind: &str, e: String| {
        at(format!(
            "tool \"{}\": the {kind} parameters give no valid shape: {e}",
            spec.name
        ))
    };
    Ok(match &spec.shape {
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
            let s = s.map_err(|e| invalid("disc", e.to_string()))?;
            (s, Some(disc.radius()))
        }
        ToolShapeSpec::Mesh { file: mesh, scale } => {
            let s = mesh_io::load(&mesh_path(file, mesh), scale.map_or(1.0, |s| s.0))
                .map_err(|e| at(format!("tool \"{}\": {e}", spec.name)))?;
            (s, None)
        }
        ToolShapeSpec::Polyline { points } => (
            ToolSurface::polyline(points.clone())
                .map_err(|e| at(format!("tool \"{}\": {e}", spec.name)))?,
            None,
        ),
    })
}

/// A mesh file named in the scene: as given, or else beside the scene file.
fn mesh_path(file: &SceneFile, mesh: &str) -> PathBuf {
    let path = Path::new(mesh);
    let beside = file.path.parent().map(|d| d.join(mesh));
    if path.exists() {
        path.to_owned()
    } else {
        beside
            .filter(|p| p.exists())
            .unwrap_or_else(|| path.to_owned())
    }
}

/// The tool's rotation from its body frame at the start.
fn tool_rotation(spec: &ToolSpec, at: At) -> Result<DQuat, SceneError> {
    match spec.rotation {
        Some(r) if r.axis.length() > 0.0 => Ok(DQuat::from_axis_angle(
            r.axis.normalize(),
            r.angle_deg.to_radians(),
        )),
        Some(_) => Err(at(format!(
            "tool \"{}\": the rotation axis is zero; give a direction such as (0, 0, 1)",
            spec.name
        ))),
        None => Ok(DQuat::IDENTITY),
    }
}

/// The tool's motion and its force frame: cutting, normal and side along its body axes for a
/// tool translated or turned on a cutterhead (turning with it there), or normal, rolling and
/// side for a rolling disc.
fn tool_motion(
    spec: &ToolSpec,
    dim: Dimension,
    base_rotation: DQuat,
    disc_radius: Option<f64>,
    at: At,
) -> Result<(ToolMotion, ToolFrame), SceneError> {
    let frame = |turns: bool| ToolFrame {
        labels: ["cutting", "normal", "side"].map(String::from),
        axes: [DVec3::X, DVec3::Y, DVec3::Z].map(|a| base_rotation * a),
        turns,
        disc: false,
    };
    match spec.motion {
        MotionSpec::Translate { velocity } => Ok((
            ToolMotion::translation(dim.in_plane(velocity)),
            frame(false),
        )),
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
            let motion = ToolMotion {
                velocity: dim.in_plane(swing),
                center: dim.in_plane(center),
                axis: axis.normalize(),
                omega,
                free_spin_inertia: None,
            };
            Ok((motion, frame(true)))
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
            let (v, d) = (dim.in_plane(velocity), dim.in_plane(toward_rock));
            let (mut motion, frame) = rolling(spec, dim, base_rotation, r, v, d, at)?;
            motion.free_spin_inertia = free_inertia.map(|i| i.0);
            Ok((motion, frame))
        }
    }
}

/// A tool of rolling radius `r` rolling without slip at velocity `v` along the rock, which
/// lies along `d` from its centre: its motion (its spin free or not) and its force frame.
fn rolling(
    spec: &ToolSpec,
    dim: Dimension,
    base_rotation: DQuat,
    r: f64,
    v: DVec3,
    d: DVec3,
    at: At,
) -> Result<(ToolMotion, ToolFrame), SceneError> {
    if v.length() == 0.0 || d.length() == 0.0 || v.normalize().dot(d.normalize()).abs() > 1e-9 {
        return Err(at(format!(
            "tool \"{}\": Roll needs a non-zero velocity perpendicular to a non-zero toward_rock",
            spec.name
        )));
    }
    // No slip at the contact c + R d: v + ω × (R d) = 0, so ω = v × d / R.
    let spin = v.cross(d.normalize()) / r;
    let axle = base_rotation * DVec3::Z;
    if matches!(spec.shape, ToolShapeSpec::Disc { .. })
        && dim == Dimension::D3
        && spin.normalize().dot(axle).abs() < 1.0 - 1e-9
    {
        return Err(at(format!(
            "tool \"{}\": the disc's axle {axle} is not perpendicular to both velocity and \
             toward_rock, so it would not roll; turn the disc with rotation or change velocity",
            spec.name
        )));
    }
    let (x, y) = (v.normalize(), -d.normalize());
    let motion = ToolMotion {
        velocity: v,
        center: dim.in_plane(spec.position),
        axis: spin.normalize(),
        omega: spin.length(),
        free_spin_inertia: None,
    };
    let frame = ToolFrame {
        labels: ["normal", "rolling", "side"].map(String::from),
        axes: [x, y, x.cross(y)],
        turns: false,
        disc: true,
    };
    Ok((motion, frame))
}
