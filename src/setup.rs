//! From a checked scene to a ready simulation: packings, bonds, walls and the time step.

use glam::DVec3;

use rockcut_systems::packing::{pack, PackingStats};
use rockcut_systems::params::{ContactLaw, Materials};
use rockcut_systems::particles::Particles;
use rockcut_systems::simulation::bond_range;
use rockcut_systems::walls::Wall;
use rockcut_systems::{bonds::Bonds, AssemblySetup};

use crate::scene::{DtSpec, EndSpec, SceneError, SceneFile};

/// A scene turned into a simulation setup, with what the user should know about it.
pub struct Prepared {
    pub setup: AssemblySetup,
    pub packings: Vec<PackingStats>,
    pub critical_dt: f64,
    /// Steps the scene asks for.
    pub steps: u64,
    pub material_names: Vec<String>,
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
    let mut packings = Vec::new();
    for (k, sp) in scene.specimens.iter().enumerate() {
        let packing = pack(dim, &sp.shape.0, &sp.packing.0, sp.bond_gap.0);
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
        ranges.push((start..positions.len(), sp.bond_gap.0));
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
                },
            )
        })
        .collect();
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
        damping: scene.damping.to_damping(),
        gravity: if dim == rockcut_systems::params::Dimension::D2 {
            DVec3::new(scene.gravity.x, scene.gravity.y, 0.0)
        } else {
            scene.gravity
        },
        skin: scene.output.skin_ratio * r_min,
        dt: 0.0,
    };
    let critical_dt = setup.critical_time_step();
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
        EndSpec::Seconds(t) => (t.0 / setup.dt).ceil() as u64,
    };
    Ok(Prepared {
        setup,
        packings,
        critical_dt,
        steps,
        material_names,
    })
}
