//! The `supports` section: named regions of the rock whose particles are held fixed or moved at
//! a prescribed velocity (the physics is `rockcut_systems::supports`), what the summary says of
//! each, and how the viewer draws them. Without the section the rock is a free body.

use std::ops::Range;
use std::sync::Arc;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use bevy_ecs::prelude::*;
use rockcut_systems::params::Dimension;
use rockcut_systems::particles::Particles;
use rockcut_systems::supports::{Support, SupportLoad, SupportOrder, SupportPhysics};
use rockcut_systems::Simulation;

use crate::error::AppError;
use crate::physics::{AppPhysics, SummaryEntry};
use crate::run::output::{ForceHistory, WallSeries};
use crate::scene::specimen_slots::SpecimenSlots;
use crate::scene::{Positive, SceneError, SceneFile};
use crate::view::plot::LinePlot;
use crate::view::report_kit::{
    figure, num, or_nan, series, table, Columns, ReportRun, BLUE, GREEN, RED,
};
use crate::view::rerun_log::{RerunLogger, RerunSet};

/// The supports' checks, plugin, summary entry and viewer; their reactions are recorded with
/// the forces.
pub struct Supports;

impl AppPhysics for Supports {
    fn name(&self) -> &'static str {
        "supports"
    }

    fn check(&self, file: &SceneFile) -> Result<(), SceneError> {
        check_supports(file)
    }

    fn build(&self, file: &SceneFile, sim: &mut Simulation) -> Result<(), SceneError> {
        let slots = &sim.world.resource::<SpecimenSlots>().0;
        if let Some(supports) = support_physics(file, sim.particles(), slots)? {
            sim.add_physics(supports);
        }
        Ok(())
    }

    fn summary(&self, sim: &Simulation) -> Option<Arc<dyn SummaryEntry>> {
        support_summaries(sim).map(|s| Arc::new(s) as _)
    }

    fn log_to_rerun(&self, frame: &mut Schedule) {
        frame.add_systems(log_supports_to_rerun.in_set(RerunSet::Draw));
    }

    fn report(&self, run: &ReportRun) -> Result<String, AppError> {
        run.supports()
    }
}

/// What the summary says of each support, from its reaction history; `None` without supports.
fn support_summaries(sim: &Simulation) -> Option<Vec<SupportSummary>> {
    let order = sim.world.get_resource::<SupportOrder>()?;
    let series = &sim.world.get_resource::<ForceHistory>()?.supports;
    order
        .0
        .iter()
        .zip(series)
        .filter_map(|(&e, s)| {
            let entity = sim.world.entity(e);
            let support = entity.get::<Support>()?;
            let work = entity.get::<SupportLoad>().map_or(0.0, |l| l.work);
            Some(SupportSummary::of(s, support, work))
        })
        .collect::<Vec<_>>()
        .into()
}

/// One support of a scene.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SupportSpec {
    /// Letters, digits, '_' and '-': it names `forces_<name>.csv`.
    pub name: String,
    pub region: SupportRegion,
    /// Prescribed velocity of the held particles (m/s); absent: held fixed.
    #[serde(default)]
    pub velocity: DVec3,
}

/// Which particles a support holds.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SupportRegion {
    /// The particles whose centres lie in the box (m), of every specimen.
    Box { min: DVec3, max: DVec3 },
    /// The particles of specimen `specimen` (default 0) reaching within `depth` (m) of one face
    /// of it: their surface comes within `depth` of the specimen's outermost surface on that
    /// side (YMin with depth 0.005: the bottom 5 mm).
    Face {
        face: Face,
        depth: Positive,
        #[serde(default)]
        specimen: usize,
    },
}

/// A face of a specimen's bounding box.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
pub enum Face {
    XMin,
    XMax,
    YMin,
    YMax,
    ZMin,
    ZMax,
}

impl Face {
    /// The axis (0, 1, 2) and whether the face is on the high side.
    fn axis(self) -> (usize, bool) {
        match self {
            Face::XMin => (0, false),
            Face::XMax => (0, true),
            Face::YMin => (1, false),
            Face::YMax => (1, true),
            Face::ZMin => (2, false),
            Face::ZMax => (2, true),
        }
    }
}

/// The particle slots `region` holds; `specimens` are the slot ranges of the specimens.
pub fn select(region: &SupportRegion, p: &Particles, specimens: &[Range<usize>]) -> Vec<u32> {
    match *region {
        SupportRegion::Box { min, max } => (0..p.len())
            .filter(|&i| p.position[i].cmpge(min).all() && p.position[i].cmple(max).all())
            .map(|i| i as u32)
            .collect(),
        SupportRegion::Face {
            face,
            depth,
            specimen,
        } => {
            let (axis, high) = face.axis();
            let range = specimens[specimen].clone();
            // How far each particle's surface is from the face, along the outward direction.
            let reach = |i: usize| {
                let x = p.position[i][axis];
                if high {
                    x + p.radius[i]
                } else {
                    -(x - p.radius[i])
                }
            };
            let outermost = range.clone().map(reach).fold(f64::MIN, f64::max);
            range
                .filter(|&i| outermost - reach(i) <= depth.0)
                .map(|i| i as u32)
                .collect()
        }
    }
}

/// The value checks of the section (names, finite vectors, boxes, specimen numbers);
/// [`SceneFile::parse`] runs them.
fn check_supports(file: &SceneFile) -> Result<(), SceneError> {
    let scene = &file.scene;
    let taken: Vec<&str> = scene
        .walls
        .iter()
        .map(|w| w.name.as_str())
        .chain(scene.tools.iter().map(|t| t.name.as_str()))
        .collect();
    for (k, s) in scene.supports.iter().enumerate() {
        let at = |m: String| file.error_at("region", k, format!("support \"{}\": {m}", s.name));
        let safe = !s.name.is_empty()
            && s.name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-'));
        if !safe {
            return Err(at(
                "the name names forces_<name>.csv; use letters, digits, '_' and '-' only".into(),
            ));
        }
        let repeated = scene.supports[..k].iter().any(|o| o.name == s.name);
        if repeated || taken.contains(&s.name.as_str()) {
            return Err(at(
                "another support, wall or tool has this name; give each its own".into(),
            ));
        }
        if !s.velocity.is_finite() {
            return Err(at(format!("velocity {} is not finite", s.velocity)));
        }
        match s.region {
            SupportRegion::Box { min, max } => {
                if !(min.is_finite() && max.is_finite()) || max.cmplt(min).any() {
                    return Err(at(format!(
                        "Box max {max} must be finite and at least min {min} in every component; swap or correct the corners"
                    )));
                }
            }
            SupportRegion::Face { specimen, .. } => {
                if specimen >= scene.specimens.len() {
                    return Err(at(format!(
                        "specimen {specimen} does not exist: the scene has {} (numbered from 0)",
                        scene.specimens.len()
                    )));
                }
            }
        }
    }
    Ok(())
}

/// The supports of a scene over its packed particles (`specimens`: each specimen's slots);
/// `None` without a `supports` section. Where regions overlap with the same velocity (a clamped
/// base and a clamped end share their corner), a particle belongs to the first support listed;
/// overlapping regions with different velocities, and a support left with no particle, are
/// refused.
pub fn support_physics(
    file: &SceneFile,
    p: &Particles,
    specimens: &[Range<usize>],
) -> Result<Option<SupportPhysics>, SceneError> {
    let specs = &file.scene.supports;
    if specs.is_empty() {
        return Ok(None);
    }
    let mut held_by: Vec<Option<usize>> = vec![None; p.len()];
    let mut supports = Vec::new();
    for (k, s) in specs.iter().enumerate() {
        let at = |m: String| file.error_at("region", k, format!("support \"{}\": {m}", s.name));
        let mut particles = Vec::new();
        for i in select(&s.region, p, specimens) {
            match held_by[i as usize] {
                None => {
                    held_by[i as usize] = Some(k);
                    particles.push(i);
                }
                Some(other) if specs[other].velocity == s.velocity => {}
                Some(other) => {
                    return Err(at(format!(
                        "particle {i} is also held by support \"{}\" at another velocity; a particle can have one prescribed motion only: make the regions disjoint",
                        specs[other].name
                    )))
                }
            }
        }
        if particles.is_empty() {
            return Err(at(
                "its region holds no particle of its own; move or enlarge it (a Face's depth should be at least a particle diameter)".into(),
            ));
        }
        supports.push(Support::new(s.name.clone(), particles, s.velocity, p));
    }
    Ok(Some(SupportPhysics(supports)))
}

/// What the summary says of one support: the reaction it exerts on the rock.
#[derive(Clone, Debug, Serialize)]
pub struct SupportSummary {
    pub name: String,
    pub particles: usize,
    pub samples: usize,
    /// Largest |R| (N; 2D per m of thickness).
    pub peak_force_n: f64,
    /// Mean reaction force over the run (N).
    pub mean_force_n: [f64; 3],
    /// Reaction force and moment (about the held particles' centroid) at the last sample.
    pub final_force_n: [f64; 3],
    pub final_moment_n_m: [f64; 3],
    /// Work the support did on the rock (J; zero for a fixed support).
    pub work_j: f64,
}

impl SupportSummary {
    pub fn of(series: &WallSeries, support: &Support, work: f64) -> Self {
        let last = series.rows.last().copied().unwrap_or_default();
        Self {
            name: support.name.clone(),
            particles: support.particles.len(),
            samples: series.rows.len(),
            peak_force_n: series.peak_force(),
            mean_force_n: series.mean_force().to_array(),
            final_force_n: [last[1], last[2], last[3]],
            final_moment_n_m: [last[4], last[5], last[6]],
            work_j: work,
        }
    }
}

/// A Rerun frame's drawing of each support's held particles as
/// `supports/<name>` (drawn in charcoal, over the rock) and its reaction's components as
/// `forces/<name>/f{x,y,z}`.
pub fn log_supports_to_rerun(
    mut logger: ResMut<RerunLogger>,
    dim: Res<Dimension>,
    order: Option<Res<SupportOrder>>,
    assembly: Query<&Particles>,
    supports: Query<(&Support, &SupportLoad)>,
) {
    let Some(order) = order else { return };
    let rec = logger.rec.clone();
    let charcoal = rerun::Color::from_rgb(45, 45, 50);
    for p in &assembly {
        for (support, load) in order.0.iter().filter_map(|&e| supports.get(e).ok()) {
            let path = format!("supports/{}", support.name);
            let held = support.particles.iter().map(|&i| i as usize);
            let radii = held.clone().map(|i| p.radius[i] as f32);
            let result = match *dim {
                Dimension::D2 => rec.log(
                    path.as_str(),
                    &rerun::Points2D::new(
                        held.map(|i| [p.position[i].x as f32, p.position[i].y as f32]),
                    )
                    .with_radii(radii)
                    .with_colors([charcoal])
                    .with_draw_order(1.0),
                ),
                Dimension::D3 => rec.log(
                    path.as_str(),
                    &rerun::Points3D::new(held.map(|i| p.position[i].as_vec3().to_array()))
                        .with_radii(radii)
                        .with_colors([charcoal]),
                ),
            };
            logger.check(result);
            logger.log_force_components(&support.name, load.force);
        }
    }
}

/// The report's supports section.
impl ReportRun {
    /// Each support's reaction on the rock over the run; empty without supports.
    pub(crate) fn supports(&self) -> Result<String, AppError> {
        let list = &self.figures.supports;
        if list.is_empty() {
            return Ok(String::new());
        }
        let unit = if self.per_metre() { "kN/m" } else { "kN" };
        let mut html = String::from("<h2>Supports</h2>\n");
        for support in list {
            let name = &support.name;
            html.push_str(&table(&[
                (
                    format!("{name}: held particles"),
                    num(support.particles as f64, ""),
                ),
                (
                    format!("{name}: peak reaction"),
                    num(or_nan(support.peak_force_n) * 1e-3, unit),
                ),
                (
                    format!("{name}: work on the rock"),
                    num(or_nan(support.work_j), "J"),
                ),
            ]));
            let Some(c) = Columns::read(&self.dir.join(format!("forces_{name}.csv"))) else {
                continue;
            };
            let mut lines = vec![
                series("Rx", c.points("t", "fx", (1e3, 1e-3)), BLUE),
                series("Ry", c.points("t", "fy", (1e3, 1e-3)), RED),
            ];
            if !self.per_metre() {
                lines.push(series("Rz", c.points("t", "fz", (1e3, 1e-3)), GREEN));
            }
            let plot = LinePlot {
                title: format!("support {name}: reaction on the rock"),
                x_label: "time (ms)".into(),
                y_label: format!("force ({unit})"),
                series: lines,
            };
            html.push_str(&figure(plot.svg(), "The force the support exerts on the rock to hold its particles on their prescribed path, global axes."));
        }
        Ok(html)
    }
}
