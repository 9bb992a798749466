//! What `rockcut check` says about a scene: everything `run` builds before its first step, built
//! the same way (so that `check` refuses what `run` refuses, with the same message), described
//! line by line: specimens, bonds, supports, bond laws, memory, walls, tools and the time step.

use rockcut_systems::supports::{Support, SupportOrder};
use rockcut_systems::Simulation;

use crate::scene::checks::{bytes_per_particle, max_particles};
use crate::scene::setup::{prepare, with_physics, Prepared};
use crate::scene::{SceneError, SceneFile};

/// The check's lines for `file`, or the refusal `run` would give.
pub fn check_report(file: &SceneFile) -> Result<Vec<String>, SceneError> {
    let prepared = prepare(file)?;
    let s = &file.scene;
    let head = vec![
        format!("{}: scene \"{}\" is valid", file.path.display(), s.name),
        format!("  dimension      {:?}", s.dimension),
        format!("  materials      {}", prepared.material_names.join(", ")),
    ];
    let specimens = specimen_lines(file, &prepared);
    let mut lines = law_lines(file, &prepared);
    lines.extend(boundary_lines(file, &prepared));
    let setup = &prepared.setup;
    lines.push(format!(
        "  time step      {:.4e} s (critical {:.4e} s), {} steps, {:.4e} s simulated",
        setup.dt,
        prepared.critical_dt,
        prepared.steps,
        setup.dt * prepared.steps as f64
    ));
    lines.push(format!("  damping        {:?}", setup.damping));
    // The physics sections refuse here what they would refuse at the start of a run: tool
    // material files, thermal lattices, wear refinements and accelerations.
    let ready = with_physics(file, prepared)?;
    Ok([head, specimens, support_lines(&ready.sim), lines].concat())
}

/// The supports the scene's `supports` built, in their order.
fn support_lines(sim: &Simulation) -> Vec<String> {
    let Some(order) = sim.world.get_resource::<SupportOrder>() else {
        return Vec::new();
    };
    let supports = order.0.iter().filter_map(|&e| sim.world.get::<Support>(e));
    supports
        .map(|support| {
            format!(
                "  support        \"{}\": {} particles, velocity {} m/s",
                support.name,
                support.particles.len(),
                support.velocity
            )
        })
        .collect()
}

/// The specimens and the bonds.
fn specimen_lines(file: &SceneFile, prepared: &Prepared) -> Vec<String> {
    let mut lines = Vec::new();
    for (k, (sp, stats)) in file
        .scene
        .specimens
        .iter()
        .zip(&prepared.packings)
        .enumerate()
    {
        lines.push(format!(
            "  specimen {k}     {} particles of \"{}\", porosity {:.3} (bulk {:.3}), mean coordination {:.2}, largest overlap {:.2e}·r_min",
            stats.particles, sp.material, stats.porosity, stats.bulk_porosity, stats.mean_coordination, stats.max_overlap_ratio
        ));
    }
    lines.push(format!(
        "  bonds          {}",
        prepared.setup.bonds.list.len()
    ));
    lines
}

/// The bond laws and the memory.
fn law_lines(file: &SceneFile, prepared: &Prepared) -> Vec<String> {
    let s = &file.scene;
    let mut lines = Vec::new();
    for (name, m) in &s.materials {
        if let Some(fracture) = m.fracture {
            lines.push(format!(
                "  fracture       \"{name}\": bonds soften and spend G_f = {} J/m² (docs/fracture.md)",
                fracture.energy.0
            ));
        }
        if let Some(moments) = m.moments {
            lines.push(format!(
                "  bond moments   \"{name}\": radius ratio {}, moment contribution {} (docs/bond_moments.md)",
                moments.radius_ratio.0, moments.moment_contribution.0
            ));
        }
    }
    let bytes = bytes_per_particle(s.dimension) * prepared.setup.particles.len() as f64;
    lines.push(format!(
        "  memory         about {:.0} MB while stepping (limit {} particles: ROCKCUT_MAX_PARTICLES)",
        bytes / 1e6,
        max_particles()
    ));
    lines
}

/// The walls and the tools, where they stand and how far from the rock.
fn boundary_lines(file: &SceneFile, prepared: &Prepared) -> Vec<String> {
    let mut lines = Vec::new();
    for w in &file.scene.walls {
        lines.push(format!(
            "  wall           {} at {} normal {} moving {} m/s",
            w.name, w.point, w.normal, w.velocity
        ));
    }
    for t in &prepared.tool_placements {
        let (lo, hi) = t.bounds;
        lines.push(format!(
            "  tool           {} at {:.4?} m, box {:.4?}–{:.4?} m, {:.3e} m from the rock",
            t.name,
            t.position.to_array(),
            lo.to_array(),
            hi.to_array(),
            t.gap
        ));
    }
    lines
}
