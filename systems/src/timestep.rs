//! The critical time step of the explicit scheme.

use crate::params::{ContactLaw, Dimension, Materials};
use crate::particles::Particles;
use crate::tools::{Tool, ToolFacets};

/// A bound on the stable time step of the central-difference scheme.
///
/// Each particle i is taken to touch Z neighbours (Z = 6 in 2D, 12 in 3D, the most a dense
/// packing of equal particles has), each through a spring of the stiffest kind it can meet,
/// k_i = max(kn, kt·(1 + m r²/I)) over its material and every wall law (the tangential term
/// includes the rotation the spring drives). Gershgorin's theorem bounds the highest
/// eigenfrequency by ω² ≤ 2·Z·k_i/m_i, so Δt_crit = 2/ω = min_i √(2·m_i / (Z·k_i)).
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
            let mat = &materials.list[particles.material[i] as usize];
            let k = wall_laws
                .iter()
                .map(|w| (w.kn, w.kt))
                .chain(std::iter::once((mat.kn, mat.kt)))
                .map(|(kn, kt)| kn.max(kt * rotation))
                .fold(0.0, f64::max);
            (2.0 * m / (z * k)).sqrt()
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
