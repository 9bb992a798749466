//! The critical time step of the explicit scheme.

use crate::params::{ContactLaw, Dimension, Materials};
use crate::particles::Particles;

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
