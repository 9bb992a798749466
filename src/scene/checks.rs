//! Checks that refuse a scene that cannot work before anything is allocated or run: numbers
//! that are not finite or out of range, names that are not file names, a specimen too small for
//! its particles or too large for the memory, a run of no steps or of billions, and, once the
//! rock is packed, a tool or wall that starts inside it. Each error names the place and the fix.

use glam::DVec3;

use rockcut_systems::packing::{default_solid_fraction, PackingKind, Region};
use rockcut_systems::params::Dimension;
use rockcut_systems::tools::{signed_distance, Tool, ToolFacets};
use rockcut_systems::walls::Wall;
use rockcut_systems::AssemblySetup;

use crate::scene::packing_file::SpecimenPacking;
use crate::scene::{EndSpec, MotionSpec, SceneError, SceneFile, ToolShapeSpec};

/// The most particles a scene may hold unless `ROCKCUT_MAX_PARTICLES` allows more.
pub const DEFAULT_MAX_PARTICLES: u64 = 5_000_000;
/// The most steps a run may take.
pub const MAX_STEPS: u64 = 10_000_000_000;
/// The largest gravity accepted (m/s²): 1000 g.
const MAX_GRAVITY: f64 = 9.81e3;
/// The most vertices a polyline tool may have.
const MAX_POLYLINE_POINTS: usize = 10_000;
/// The most segments a pick's or disc's circle may be drawn with.
const MAX_SEGMENTS: u32 = 4096;
/// A tool or wall may overlap a particle at t = 0 by at most this fraction of its radius.
const START_OVERLAP: f64 = 0.1;

/// Bytes of memory a particle costs while stepping, with its bonds and contacts (measured in
/// docs/performance.md: 0.6–0.8 kB in 2D, 0.9–1.5 kB in 3D).
pub fn bytes_per_particle(dim: Dimension) -> f64 {
    match dim {
        Dimension::D2 => 800.0,
        Dimension::D3 => 1600.0,
    }
}

/// The particle limit: `ROCKCUT_MAX_PARTICLES` when set, else [`DEFAULT_MAX_PARTICLES`].
pub fn max_particles() -> u64 {
    std::env::var("ROCKCUT_MAX_PARTICLES")
        .ok()
        .and_then(|v| v.trim().parse().ok())
        .unwrap_or(DEFAULT_MAX_PARTICLES)
}

/// What a specimen will hold, estimated from its shape and packing before it is packed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpecimenEstimate {
    pub particles: f64,
    pub bytes: f64,
}

/// The estimated particle count and memory of a specimen: its solid volume over the mean
/// particle volume.
pub fn estimate(dim: Dimension, region: &Region, packing: &PackingKind) -> SpecimenEstimate {
    let (volume, solid_fraction) = match *packing {
        PackingKind::Random {
            r_min,
            r_max,
            solid_fraction,
            ..
        } => (
            mean_particle_volume(dim, r_min, r_max),
            solid_fraction.unwrap_or_else(|| default_solid_fraction(dim)),
        ),
        PackingKind::Regular { radius } => {
            (dim.particle_volume(radius), dim.densest_packing_fraction())
        }
    };
    let particles = solid_fraction * region.volume(dim) / volume;
    SpecimenEstimate {
        particles,
        bytes: particles * bytes_per_particle(dim),
    }
}

/// The estimate of a specimen: a file's particles are counted.
pub fn specimen_estimate(
    dim: Dimension,
    region: &Region,
    packing: &SpecimenPacking,
) -> SpecimenEstimate {
    match packing {
        SpecimenPacking::Packed(kind) => estimate(dim, region, kind),
        SpecimenPacking::File { particles, .. } => SpecimenEstimate {
            particles: particles.len() as f64,
            bytes: particles.len() as f64 * bytes_per_particle(dim),
        },
    }
}

/// The mean volume of particles with radii uniform in [a, b].
fn mean_particle_volume(dim: Dimension, a: f64, b: f64) -> f64 {
    if b - a <= 1e-12 * b {
        return dim.particle_volume(a);
    }
    // ∫ V(r) dr / (b − a) with V ∝ r² (2D) or r³ (3D).
    let n = dim.spatial_dims() as i32;
    let integral = (b.powi(n + 1) - a.powi(n + 1)) / f64::from(n + 1);
    dim.particle_volume(1.0) * integral / (b - a)
}

/// The checks that need only the parsed scene; [`SceneFile::parse`] runs them.
pub fn check_values(file: &SceneFile) -> Result<(), SceneError> {
    check_name(file)?;
    check_gravity(file)?;
    check_walls(file)?;
    check_tools(file)?;
    check_specimens(file)?;
    check_time(file)
}

fn check_name(file: &SceneFile) -> Result<(), SceneError> {
    let name = &file.scene.name;
    let safe = !name.is_empty()
        && !name.starts_with('.')
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if safe {
        return Ok(());
    }
    Err(file.error_at(
        "name",
        0,
        format!(
            "the scene name \"{name}\" names its output folder (runs/<name>); use letters, digits, \
             '_', '-' and '.' only, not starting with '.'"
        ),
    ))
}

/// `v` as an error message when a component is not finite.
fn finite(what: &str, v: DVec3) -> Result<(), String> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(format!(
            "{what} {v} is not a finite vector; give three finite numbers (m, m/s or a direction)"
        ))
    }
}

fn check_gravity(file: &SceneFile) -> Result<(), SceneError> {
    let g = file.scene.gravity;
    let at = |m: String| file.error_at("gravity", 0, m);
    finite("gravity", g).map_err(at)?;
    if g.length() > MAX_GRAVITY {
        return Err(at(format!(
            "gravity {g} m/s² is over 1000 g; give it in m/s², e.g. (0, -9.81, 0)"
        )));
    }
    Ok(())
}

fn check_walls(file: &SceneFile) -> Result<(), SceneError> {
    for (k, w) in file.scene.walls.iter().enumerate() {
        let at = |m: String| file.error_at("name", 1 + k, format!("wall \"{}\": {m}", w.name));
        finite("point", w.point).map_err(at)?;
        finite("normal", w.normal).map_err(at)?;
        finite("velocity", w.velocity).map_err(at)?;
    }
    Ok(())
}

fn check_tools(file: &SceneFile) -> Result<(), SceneError> {
    let walls = file.scene.walls.len();
    for (k, t) in file.scene.tools.iter().enumerate() {
        let at =
            |m: String| file.error_at("name", 1 + walls + k, format!("tool \"{}\": {m}", t.name));
        finite("position", t.position).map_err(at)?;
        if let Some(r) = t.rotation {
            finite("rotation axis", r.axis).map_err(at)?;
            if !r.angle_deg.is_finite() || r.axis.length() == 0.0 {
                return Err(at(format!(
                    "rotation (axis {}, angle_deg {}) needs a non-zero axis and a finite angle",
                    r.axis, r.angle_deg
                )));
            }
        }
        check_motion(&t.motion).map_err(at)?;
        check_shape(&t.shape).map_err(at)?;
    }
    Ok(())
}

fn check_motion(motion: &MotionSpec) -> Result<(), String> {
    match *motion {
        MotionSpec::Translate { velocity } => finite("velocity", velocity),
        MotionSpec::Rotate {
            center,
            axis,
            omega,
            swing,
        } => {
            finite("center", center)?;
            finite("axis", axis)?;
            finite("swing", swing)?;
            if !omega.is_finite() || axis.length() == 0.0 {
                return Err(format!(
                    "Rotate needs a non-zero axis and a finite omega (rad/s); got axis {axis}, omega {omega}"
                ));
            }
            Ok(())
        }
        MotionSpec::Roll {
            velocity,
            toward_rock,
            ..
        } => {
            finite("velocity", velocity)?;
            finite("toward_rock", toward_rock)?;
            if toward_rock.length() == 0.0 {
                return Err("Roll needs a non-zero toward_rock, the direction from the disc's centre to the rock".into());
            }
            Ok(())
        }
    }
}

/// An angle in degrees strictly between `lo` and `hi`.
fn angle(name: &str, value: f64, lo: f64, hi: f64) -> Result<(), String> {
    if value.is_finite() && value > lo && value < hi {
        Ok(())
    } else {
        Err(format!(
            "{name} = {value}° must lie between {lo}° and {hi}°"
        ))
    }
}

fn segments(segments: Option<u32>) -> Result<(), String> {
    match segments {
        Some(n) if n > MAX_SEGMENTS => Err(format!(
            "segments = {n} is more than {MAX_SEGMENTS}; 32–128 draw a pick or disc smoothly"
        )),
        _ => Ok(()),
    }
}

fn check_shape(shape: &ToolShapeSpec) -> Result<(), String> {
    match shape {
        ToolShapeSpec::Pick {
            cone_angle_deg,
            attack_deg,
            tilt_deg,
            segments: n,
            ..
        } => {
            angle("cone_angle_deg", cone_angle_deg.0, 0.0, 180.0)?;
            angle("attack_deg", *attack_deg, -90.0, 90.0)?;
            angle("tilt_deg", *tilt_deg, -90.0, 90.0)?;
            segments(*n)
        }
        ToolShapeSpec::Disc {
            edge_angle_deg,
            segments: n,
            ..
        } => {
            angle("edge_angle_deg", edge_angle_deg.0, 0.0, 180.0)?;
            segments(*n)
        }
        ToolShapeSpec::Mesh { .. } => Ok(()),
        ToolShapeSpec::Polyline { points } => {
            if points.len() > MAX_POLYLINE_POINTS {
                return Err(format!(
                    "the polyline has {} points, more than {MAX_POLYLINE_POINTS}",
                    points.len()
                ));
            }
            points
                .iter()
                .enumerate()
                .try_for_each(|(i, &p)| finite(&format!("point {i}"), p))
        }
    }
}

fn check_specimens(file: &SceneFile) -> Result<(), SceneError> {
    let dim = file.scene.dimension;
    let mut total = 0.0;
    for (k, sp) in file.scene.specimens.iter().enumerate() {
        let at = |m: String| file.error_at("shape", k, format!("specimen {k}: {m}"));
        let region = &sp.shape.0;
        let (lo, hi) = region.bounds();
        finite("shape corner", lo).map_err(at)?;
        finite("shape corner", hi).map_err(at)?;
        let (_, r_max) = sp.packing.radius_range();
        let smallest = smallest_extent(dim, region);
        if smallest < 2.0 * r_max {
            return Err(at(format!(
                "its shape is {smallest:e} m across at its narrowest, smaller than one particle \
                 ({:e} m across); use smaller radii or a larger shape (lengths are in m)",
                2.0 * r_max
            )));
        }
        let estimate = specimen_estimate(dim, region, &sp.packing);
        if estimate.particles < 10.0 {
            return Err(at(format!(
                "its shape holds about {:.0} particles, too few for a rock; use smaller radii or \
                 a larger shape",
                estimate.particles
            )));
        }
        total += estimate.particles;
    }
    let limit = max_particles();
    if total > limit as f64 {
        let bytes = total * bytes_per_particle(dim);
        return Err(file.error_at(
            "specimens",
            0,
            format!(
                "the specimens would hold about {total:.3e} particles ({:.1} GB while stepping), \
                 over the limit of {limit}; use larger radii or smaller shapes, or set \
                 ROCKCUT_MAX_PARTICLES={} to allow it",
                bytes / 1e9,
                (total * 1.1).ceil() as u64
            ),
        ));
    }
    Ok(())
}

/// The narrowest width of a region (m): in 2D over x and y only.
fn smallest_extent(dim: Dimension, region: &Region) -> f64 {
    match *region {
        Region::Box { min, max } => dim.narrowest_side(max - min),
        Region::Cylinder { radius, length, .. } => (2.0 * radius).min(length),
        Region::Disc { radius, .. } => 2.0 * radius,
    }
}

fn check_time(file: &SceneFile) -> Result<(), SceneError> {
    match file.scene.time.end {
        EndSpec::Steps(0) => Err(file.error_at(
            "Steps",
            0,
            "end: Steps(0) runs nothing; give at least one step, or the end time as Seconds(t)"
                .into(),
        )),
        EndSpec::Steps(n) if n > MAX_STEPS => Err(file.error_at(
            "Steps",
            0,
            format!("end: Steps({n}) is more than {MAX_STEPS:e} steps, years of running"),
        )),
        _ => Ok(()),
    }
}

/// The steps a run of `end_s` seconds takes at `dt`, refused when there are too many.
pub fn steps_for(file: &SceneFile, end_s: f64, dt: f64) -> Result<u64, SceneError> {
    let steps = (end_s / dt).ceil();
    if steps > MAX_STEPS as f64 {
        return Err(file.error_at(
            "Seconds",
            0,
            format!(
                "end: Seconds({end_s:e}) is {steps:.2e} steps of {dt:.3e} s, more than \
                 {MAX_STEPS:e}; give the end time in seconds of simulated time (a cut takes \
                 milliseconds)"
            ),
        ));
    }
    Ok(steps as u64)
}

/// Where a tool stands at t = 0 and how far it is from the rock.
#[derive(Clone, Debug)]
pub struct ToolPlacement {
    pub name: String,
    pub position: DVec3,
    /// World bounding box (m).
    pub bounds: (DVec3, DVec3),
    /// Smallest gap between the tool and a particle's surface (m); negative: an overlap.
    pub gap: f64,
    /// The particle of that gap, when one is near the tool.
    pub closest: Option<usize>,
}

/// The tools' placements, refusing a tool or wall that starts inside the rock.
pub fn check_placement(
    file: &SceneFile,
    setup: &AssemblySetup,
) -> Result<Vec<ToolPlacement>, SceneError> {
    for (k, wall) in setup.walls.iter().enumerate() {
        check_wall_side(file, k, wall, setup)?;
    }
    let walls = setup.walls.len();
    setup
        .tools
        .iter()
        .enumerate()
        .map(|(k, (tool, facets))| {
            let placement = tool_placement(tool, facets, setup);
            if let Some(i) = placement.closest {
                let (r, overlap) = (setup.particles.radius[i], -placement.gap);
                if overlap > START_OVERLAP * r {
                    return Err(file.error_at(
                        "name",
                        1 + walls + k,
                        format!(
                            "tool \"{}\" starts inside the rock: it overlaps particle {i} by \
                             {overlap:.3e} m ({:.0} % of its radius); move its position at least \
                             {:.3e} m out of the rock, against its motion, so that it starts \
                             out of contact",
                            tool.name,
                            100.0 * overlap / r,
                            -placement.gap
                        ),
                    ));
                }
            }
            Ok(placement)
        })
        .collect()
}

fn tool_placement(tool: &Tool, facets: &ToolFacets, setup: &AssemblySetup) -> ToolPlacement {
    let bounds = tool.world_bounds(facets);
    let p = &setup.particles;
    let r_max = p.radius.iter().cloned().fold(0.0, f64::max);
    // Particles near the box give the gap exactly; beyond it the boxes' distance bounds it.
    let margin = 4.0 * r_max;
    let (lo, hi) = (bounds.0 - margin, bounds.1 + margin);
    let near = (0..p.len())
        .filter(|&i| p.position[i].cmpge(lo).all() && p.position[i].cmple(hi).all())
        .map(|i| {
            (
                i,
                signed_distance(tool, facets, p.position[i]) - p.radius[i],
            )
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .filter(|(_, gap)| gap.is_finite());
    let gap = if let Some((_, gap)) = near {
        gap
    } else {
        let (rock_lo, rock_hi) = p.position.iter().fold(
            (DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)),
            |(a, b), &x| (a.min(x), b.max(x)),
        );
        let apart = (rock_lo - r_max - bounds.1)
            .max(bounds.0 - rock_hi - r_max)
            .max(DVec3::ZERO);
        apart.length()
    };
    ToolPlacement {
        name: tool.name.clone(),
        position: tool.position,
        bounds,
        gap,
        closest: near.map(|(i, _)| i),
    }
}

/// Refuses a wall whose normal points away from the rock: particles behind it or deep in it.
fn check_wall_side(
    file: &SceneFile,
    k: usize,
    wall: &Wall,
    setup: &AssemblySetup,
) -> Result<(), SceneError> {
    let p = &setup.particles;
    let n = wall.normal.normalize();
    let behind = (0..p.len())
        .filter(|&i| (p.position[i] - wall.point).dot(n) < (1.0 - START_OVERLAP) * p.radius[i])
        .count();
    if behind == 0 {
        return Ok(());
    }
    Err(file.error_at(
        "name",
        1 + k,
        format!(
            "wall \"{}\": {behind} of {} particles lie behind it or overlap it by more than \
             {:.0} % of their radius at the start; its normal {} must point from the wall towards \
             the particles (flip it to {}?) and its point lie outside the rock",
            wall.name,
            p.len(),
            100.0 * START_OVERLAP,
            wall.normal,
            -wall.normal
        ),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_estimate_counts_the_particles_a_lattice_holds() {
        // A 2D hexagonal lattice of r = 1 mm discs fills 0.9069 of a 0.1 m square.
        let region = Region::Box {
            min: DVec3::ZERO,
            max: DVec3::new(0.1, 0.1, 0.0),
        };
        let e = estimate(
            Dimension::D2,
            &region,
            &PackingKind::Regular { radius: 1e-3 },
        );
        let exact = 0.9069 * 0.01 / (std::f64::consts::PI * 1e-6);
        assert!((e.particles / exact - 1.0).abs() < 1e-9);
        // Uniform radii in [1, 2] mm: the mean disc area is π·(2³ − 1³)/3 mm².
        let mean = mean_particle_volume(Dimension::D2, 1e-3, 2e-3);
        assert!((mean / (std::f64::consts::PI * 7.0 / 3.0 * 1e-6) - 1.0).abs() < 1e-12);
    }
}
