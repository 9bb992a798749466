//! The dimension as a type (rapier's dim2/dim3 idea in one binary): the pair and particle
//! arithmetic of the hot loops, written once for discs in the x–y plane ([`Planar`]) and once
//! for spheres ([`Spatial`]). The mechanics' systems are generic over [`Dim`] and monomorphised,
//! so a 2D step does no z arithmetic and tests no `planar` flag per pair; the one dispatch is
//! where [`crate::stages::Mechanics`] reads the scene's
//! [`Dimension`](crate::params::Dimension).
//!
//! State is still stored as 3-vectors (z = 0 in 2D). [`Planar`] computes the components a
//! [`Spatial`] computation would give on such vectors with the same operations in the same
//! order, so 2D results are bit-identical to the general ones (up to the sign of a zero).

use glam::DVec3;

use crate::interaction::PairKinematics;
use crate::particles::Particles;

/// Vector arithmetic of one dimension on the assembly's 3-vectors.
pub trait Dim: Copy + Send + Sync + 'static {
    /// Discs in the x–y plane (the choice of a loop written per dimension outside this trait,
    /// such as [`crate::bond_lanes`]).
    const PLANAR: bool;

    /// Geometry and relative surface velocity of particle j with respect to particle i.
    fn kinematics(p: &Particles, i: usize, j: usize) -> PairKinematics;

    /// a · b.
    fn dot(a: DVec3, b: DVec3) -> f64;

    /// a × b.
    fn cross(a: DVec3, b: DVec3) -> DVec3;

    /// v with the components a body cannot move along removed: a disc moves in x–y only.
    fn in_plane(v: DVec3) -> DVec3;

    /// A rotation vector with the components a body cannot turn about removed: a disc spins
    /// about z only.
    fn about_normal(w: DVec3) -> DVec3;

    /// v − n (v·n): the part of v in the tangent plane of unit normal n.
    #[inline]
    fn tangential(v: DVec3, n: DVec3) -> DVec3 {
        v - n * Self::dot(v, n)
    }

    /// |v|².
    #[inline]
    fn length_squared(v: DVec3) -> f64 {
        Self::dot(v, v)
    }
}

/// Discs of unit thickness in the x–y plane, spinning about z.
#[derive(Clone, Copy, Debug, Default)]
pub struct Planar;

/// Spheres; also exact for planar vectors, at the cost of the z arithmetic.
#[derive(Clone, Copy, Debug, Default)]
pub struct Spatial;

impl Dim for Planar {
    const PLANAR: bool = true;

    #[inline]
    fn kinematics(p: &Particles, i: usize, j: usize) -> PairKinematics {
        PairKinematics::of_planar(p, i, j)
    }

    #[inline]
    fn dot(a: DVec3, b: DVec3) -> f64 {
        (a.x * b.x) + (a.y * b.y)
    }

    #[inline]
    fn cross(a: DVec3, b: DVec3) -> DVec3 {
        DVec3::new(0.0, 0.0, a.x * b.y - b.x * a.y)
    }

    #[inline]
    fn in_plane(v: DVec3) -> DVec3 {
        DVec3::new(v.x, v.y, 0.0)
    }

    #[inline]
    fn about_normal(w: DVec3) -> DVec3 {
        DVec3::new(0.0, 0.0, w.z)
    }

    #[inline]
    fn tangential(v: DVec3, n: DVec3) -> DVec3 {
        let along = Self::dot(v, n);
        DVec3::new(v.x - n.x * along, v.y - n.y * along, 0.0)
    }
}

impl Dim for Spatial {
    const PLANAR: bool = false;

    #[inline]
    fn kinematics(p: &Particles, i: usize, j: usize) -> PairKinematics {
        PairKinematics::of(p, i, j)
    }

    #[inline]
    fn dot(a: DVec3, b: DVec3) -> f64 {
        a.dot(b)
    }

    #[inline]
    fn cross(a: DVec3, b: DVec3) -> DVec3 {
        a.cross(b)
    }

    #[inline]
    fn in_plane(v: DVec3) -> DVec3 {
        v
    }

    #[inline]
    fn about_normal(w: DVec3) -> DVec3 {
        w
    }
}
