//! Explicit time integration: the central-difference (leapfrog) scheme for translation and
//! rotation of discs and spheres, with optional local damping and gravity.

use bevy_ecs::prelude::*;
use glam::DVec3;
use rayon::prelude::*;

use crate::dim::Dim;
use crate::parallel::PARTICLES_PER_TASK;
use crate::params::{Damping, Gravity, SimClock};
use crate::particles::Particles;

/// Forces stage: the body force m·g.
pub fn gravity_forces(gravity: Res<Gravity>, mut assembly: Query<&mut Particles>) {
    if gravity.0 == DVec3::ZERO {
        return;
    }
    for mut particles in &mut assembly {
        let Particles { force, mass, .. } = &mut *particles;
        force
            .par_iter_mut()
            .zip(mass.par_iter())
            .with_min_len(PARTICLES_PER_TASK)
            .for_each(|(f, &m)| *f += m * gravity.0);
    }
}

#[inline]
fn sign(v: DVec3) -> DVec3 {
    DVec3::new(sign0(v.x), sign0(v.y), sign0(v.z))
}

#[inline]
fn sign0(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Cundall's local damping force on a particle under the unbalanced force (or torque) `f`
/// moving at `v`: −α|F|·sign(v), component by component (zero for α = 0).
#[inline]
pub fn local_damping_force(f: DVec3, v: DVec3, alpha: f64) -> DVec3 {
    if alpha > 0.0 {
        -(alpha * f.abs() * sign(v))
    } else {
        DVec3::ZERO
    }
}

/// Integration stage: v(t+Δt/2) = v(t−Δt/2) + Δt·F/m, x(t+Δt) = x(t) + Δt·v(t+Δt/2), and the same
/// for ω with the torque and I. Local damping reduces each component of F and T by α|F|·sign(v).
/// The accumulators keep the step's forces for later stages;
/// [`crate::interaction::apply_pair_forces`] sets them anew in the next step.
pub fn integrate<D: Dim>(
    damping: Res<Damping>,
    mut clock: ResMut<SimClock>,
    mut assembly: Query<&mut Particles>,
) {
    let dt = clock.dt;
    let alpha = damping.local_coefficient();
    for mut particles in &mut assembly {
        let Particles {
            position,
            velocity,
            angular_velocity,
            force,
            torque,
            mass,
            inertia,
            ..
        } = &mut *particles;
        position
            .par_iter_mut()
            .zip(velocity.par_iter_mut())
            .zip(angular_velocity.par_iter_mut())
            .zip(force.par_iter())
            .zip(torque.par_iter())
            .zip(mass.par_iter().zip(inertia.par_iter()))
            .with_min_len(PARTICLES_PER_TASK)
            .for_each(|(((((x, v), w), f), t), (&m, &inertia))| {
                let mut fi = D::in_plane(*f);
                let mut ti = D::about_normal(*t);
                if alpha > 0.0 {
                    fi += local_damping_force(fi, *v, alpha);
                    ti += local_damping_force(ti, *w, alpha);
                }
                *v = D::in_plane(*v + fi * (dt / m));
                *w = D::about_normal(*w + ti * (dt / inertia));
                *x = D::in_plane(*x + *v * dt);
            });
    }
    clock.time += dt;
    clock.step += 1;
}
