//! The critical time step of the explicit scheme.

use crate::params::{ContactLaw, Dimension, Materials};
use crate::particles::Particles;
use crate::tools::{Tool, ToolFacets};

/// A bound on the stable time step of the central-difference scheme.
///
/// Each particle i is taken to touch Z neighbours (Z = 6 in 2D, 12 in 3D, the most a dense
/// packing of equal particles has). A spring of stiffness k between two free particles enters
/// the row of i in the stiffness matrix twice (on the diagonal and off it), one to a wall or a
/// tool only once: the wall's motion is prescribed. Each spring is of the stiffest kind it can
/// be, k = max(kn, kt·(1 + m r²/I)) (the tangential term includes the rotation the spring
/// drives). Gershgorin's theorem then bounds the highest eigenfrequency by
///
///   ω_i² ≤ (2·(Z − n)·k_rock + Σ_walls touched k_wall) / m_i,
///
/// worst over which walls the particle touches (each at most once: one contact per wall or tool,
/// and at most Z in all), and Δt_crit = 2/ω = min_i 2/ω_i. A wall stiffer than two rock springs
/// raises the bound by k_wall − 2·k_rock; a softer one cannot raise it.
pub fn critical_time_step(
    dim: Dimension,
    particles: &Particles,
    materials: &Materials,
    wall_laws: &[ContactLaw],
) -> f64 {
    let z = dim.max_coordination();
    (0..particles.len())
        .map(|i| {
            let (m, r, inertia) = (particles.mass[i], particles.radius[i], particles.inertia[i]);
            let rotation = 1.0 + m * r * r / inertia;
            let stiffest = |kn: f64, kt: f64| kn.max(kt * rotation);
            let mat = &materials.list[particles.material[i] as usize];
            let rock = stiffest(mat.kn, mat.kt);
            let mut excess: Vec<f64> = wall_laws
                .iter()
                .map(|w| stiffest(w.kn, w.kt) - 2.0 * rock)
                .filter(|&e| e > 0.0)
                .collect();
            excess.sort_by(|a, b| b.total_cmp(a));
            let walls: f64 = excess.iter().take(z as usize).sum();
            (4.0 * m / (2.0 * z * rock + walls)).sqrt()
        })
        .fold(f64::INFINITY, f64::min)
}

/// The stable step of a tool whose spin the contact torque drives (a freely rolling disc), or
/// `None` for a prescribed motion. Each of the Z contacts it may carry at once (as for a
/// particle, Z = 6 in 2D, 12 in 3D) is a tangential spring kt at the rim radius R, so the spin
/// oscillates at ω² = Z·kt·R²/I about the axle and Δt_crit = 2/ω.
pub fn free_spin_time_step(dim: Dimension, tool: &Tool, facets: &ToolFacets) -> Option<f64> {
    let inertia = tool.motion.free_spin_inertia?;
    let rim = facets.surface.reach();
    let kt = tool.law.kt.max(tool.law.kn);
    Some(2.0 * (inertia / (dim.max_coordination() * kt * rim * rim)).sqrt())
}
