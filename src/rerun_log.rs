//! The Rerun logger: an Output-stage system that streams particles, broken bonds, walls and wall
//! forces on the `step` and `sim_time` timelines.

use bevy_ecs::prelude::*;
use glam::DVec3;

use rockcut_systems::bonds::Bonds;
use rockcut_systems::params::{Dimension, SimClock};
use rockcut_systems::particles::Particles;
use rockcut_systems::walls::{Wall, WallLoad, WallOrder};

use crate::scene::ColorBy;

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
}

impl RerunLogger {
    pub fn new(rec: rerun::RecordingStream, interval: u64, color_by: ColorBy) -> Self {
        Self {
            rec,
            interval,
            color_by,
            failures: 0,
            first_failure: None,
        }
    }

    fn check(&mut self, result: rerun::RecordingStreamResult<()>) {
        if let Err(e) = result {
            self.failures += 1;
            self.first_failure.get_or_insert_with(|| e.to_string());
        }
    }
}

/// Blue (0) through white to red (1).
fn colormap(x: f64) -> rerun::Color {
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

fn f32x3(v: DVec3) -> [f32; 3] {
    v.as_vec3().to_array()
}

fn f32x2(v: DVec3) -> [f32; 2] {
    [v.x as f32, v.y as f32]
}

/// Output stage: logs one frame every `interval` steps.
pub fn log_to_rerun(
    mut logger: ResMut<RerunLogger>,
    clock: Res<SimClock>,
    dim: Res<Dimension>,
    assembly: Query<(&Particles, &Bonds)>,
    order: Res<WallOrder>,
    walls: Query<(&Wall, &WallLoad)>,
) {
    if !clock.step.is_multiple_of(logger.interval) {
        return;
    }
    let rec = logger.rec.clone();
    rec.set_time_sequence("step", clock.step as i64);
    rec.set_duration_secs("sim_time", clock.time);
    let mut lo = DVec3::splat(f64::MAX);
    let mut hi = DVec3::splat(f64::MIN);
    for (p, bonds) in &assembly {
        for &x in &p.position {
            lo = lo.min(x);
            hi = hi.max(x);
        }
        let colors: Vec<rerun::Color> = match logger.color_by {
            ColorBy::Damage => (0..p.len()).map(|i| colormap(bonds.damage(i))).collect(),
            ColorBy::Speed => {
                let vmax = p.velocity.iter().map(|v| v.length()).fold(1e-30, f64::max);
                p.velocity
                    .iter()
                    .map(|v| colormap(v.length() / vmax))
                    .collect()
            }
        };
        let radii = p.radius.iter().map(|&r| r as f32);
        let broken = bonds.list.iter().filter(|b| !b.intact);
        let result = match *dim {
            Dimension::D2 => rec
                .log(
                    "particles",
                    &rerun::Points2D::new(p.position.iter().map(|&x| f32x2(x)))
                        .with_radii(radii)
                        .with_colors(colors),
                )
                .and_then(|_| {
                    rec.log(
                        "broken_bonds",
                        &rerun::LineStrips2D::new(broken.map(|b| {
                            [
                                f32x2(p.position[b.i as usize]),
                                f32x2(p.position[b.j as usize]),
                            ]
                        }))
                        .with_colors([rerun::Color::from_rgb(255, 200, 0)]),
                    )
                }),
            Dimension::D3 => rec
                .log(
                    "particles",
                    &rerun::Points3D::new(p.position.iter().map(|&x| f32x3(x)))
                        .with_radii(radii)
                        .with_colors(colors),
                )
                .and_then(|_| {
                    rec.log(
                        "broken_bonds",
                        &rerun::LineStrips3D::new(broken.map(|b| {
                            [
                                f32x3(p.position[b.i as usize]),
                                f32x3(p.position[b.j as usize]),
                            ]
                        }))
                        .with_colors([rerun::Color::from_rgb(255, 200, 0)]),
                    )
                }),
        };
        logger.check(result);
    }
    let extent = (hi - lo).max_element().max(1e-6);
    let centre = 0.5 * (lo + hi);
    for (wall, load) in order.0.iter().filter_map(|&e| walls.get(e).ok()) {
        // Draw each wall as a square (a segment in 2D) centred where the particles are.
        let n = wall.normal;
        let on_plane = centre - n * (centre - wall.point).dot(n);
        let u = n.any_orthonormal_vector();
        let half = 0.6 * extent;
        let path = format!("walls/{}", wall.name);
        let result = match *dim {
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
        };
        logger.check(result);
        for (axis, value) in ["fx", "fy", "fz"].iter().zip(load.force.to_array()) {
            let r = rec.log(
                format!("forces/{}/{axis}", wall.name),
                &rerun::Scalars::single(value),
            );
            logger.check(r);
        }
    }
}
