//! Eq (1)–(2)'s bond law on four bonds at once, in the four lanes of `wide::f64x4`: the hot loop
//! of a bonded step, which is arithmetic-bound (a bond costs about the same with its particles'
//! state in cache as without).
//!
//! Each lane does the operations of [`crate::interaction::PairKinematics`] and
//! [`crate::bonds::bond_law`] for an intact bond without dashpots, in the same order, and IEEE
//! arithmetic (square root and division included) rounds a lane as it rounds a scalar: the
//! results are the scalar law's bit for bit. Where the bonds carry moments
//! ([`crate::bond_moments`]), the lanes also take the moment step of each bond whose law held,
//! in the operations of its scalar step. A lane whose bond breaks in this step (by its force
//! or its moments), is already broken or has coincident centres is marked for the scalar law,
//! which does the rest.

use glam::DVec3;
use wide::{f64x4, CmpGt};

use crate::bond_moments::{BondSection, MomentChunk};
use crate::bonds::{Bond, BondLaw};
use crate::dim::{Dim, Planar, Spatial};
use crate::interaction::PairForce;
use crate::particles::Particles;

/// What the lanes computed for four bonds: for each lane that `holds` (intact, and holding
/// this step), its new shear displacement and its pair force (and its moment state, written
/// into the bonds' [`MomentChunk`]); the others are the scalar law's.
pub struct FourBonds {
    pub holds: [bool; 4],
    pub shear: [DVec3; 4],
    pub force: [PairForce; 4],
}

/// Eq (1)–(2) for four intact bonds without dashpots, in `D`'s arithmetic, and the moment step
/// of those that hold when `moments` holds their moment state.
#[inline]
pub fn bond_law_four<D: Dim>(
    p: &Particles,
    bonds: &[Bond; 4],
    laws: &[BondLaw],
    dt: f64,
    moments: Option<&mut MomentChunk<'_>>,
) -> FourBonds {
    if D::PLANAR {
        planar_four(p, bonds, laws, dt, moments)
    } else {
        spatial_four(p, bonds, laws, dt, moments)
    }
}

/// Four 3-vectors, one per lane.
#[derive(Clone, Copy)]
struct Vec4 {
    x: f64x4,
    y: f64x4,
    z: f64x4,
}

impl Vec4 {
    #[inline(always)]
    fn gather(v: &[DVec3], at: &[usize; 4]) -> Self {
        let (a, b, c, d) = (v[at[0]], v[at[1]], v[at[2]], v[at[3]]);
        Self {
            x: f64x4::from([a.x, b.x, c.x, d.x]),
            y: f64x4::from([a.y, b.y, c.y, d.y]),
            z: f64x4::from([a.z, b.z, c.z, d.z]),
        }
    }

    #[inline(always)]
    fn of(v: &[DVec3]) -> Self {
        Self::gather(v, &[0, 1, 2, 3])
    }

    /// a·b in `D`'s arithmetic ([`Dim::dot`]: x and y only in the plane).
    #[inline(always)]
    fn dot<D: Dim>(self, b: Self) -> f64x4 {
        let xy = self.x * b.x + self.y * b.y;
        if D::PLANAR {
            xy
        } else {
            xy + self.z * b.z
        }
    }

    #[inline(always)]
    fn plus(self, b: Self) -> Self {
        Self {
            x: self.x + b.x,
            y: self.y + b.y,
            z: self.z + b.z,
        }
    }

    #[inline(always)]
    fn minus(self, b: Self) -> Self {
        Self {
            x: self.x - b.x,
            y: self.y - b.y,
            z: self.z - b.z,
        }
    }

    /// |v| over all three components, as `DVec3::length`.
    #[inline(always)]
    fn length(self) -> f64x4 {
        (self.x * self.x + self.y * self.y + self.z * self.z).sqrt()
    }

    #[inline(always)]
    fn scaled(self, s: f64x4) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }

    #[inline(always)]
    fn lanes(self) -> [DVec3; 4] {
        let (x, y, z) = (self.x.to_array(), self.y.to_array(), self.z.to_array());
        [
            DVec3::new(x[0], y[0], z[0]),
            DVec3::new(x[1], y[1], z[1]),
            DVec3::new(x[2], y[2], z[2]),
            DVec3::new(x[3], y[3], z[3]),
        ]
    }
}

#[inline(always)]
fn gather(v: &[f64], at: &[usize; 4]) -> f64x4 {
    f64x4::from([v[at[0]], v[at[1]], v[at[2]], v[at[3]]])
}

/// The four bonds' particles, laws, rest lengths and shear, gathered into lanes.
struct Gathered {
    i: [usize; 4],
    j: [usize; 4],
    rest: f64x4,
    shear: Vec4,
    kn: f64x4,
    kt: f64x4,
    rn: f64x4,
    rt: f64x4,
    intact: [bool; 4],
}

impl Gathered {
    #[inline(always)]
    fn of(bonds: &[Bond; 4], laws: &[BondLaw]) -> Self {
        let [a, b, c, d] = bonds;
        let l = [
            &laws[a.law as usize],
            &laws[b.law as usize],
            &laws[c.law as usize],
            &laws[d.law as usize],
        ];
        Self {
            i: [a.i as usize, b.i as usize, c.i as usize, d.i as usize],
            j: [a.j as usize, b.j as usize, c.j as usize, d.j as usize],
            rest: f64x4::from([a.rest_length, b.rest_length, c.rest_length, d.rest_length]),
            shear: Vec4 {
                x: f64x4::from([a.shear.x, b.shear.x, c.shear.x, d.shear.x]),
                y: f64x4::from([a.shear.y, b.shear.y, c.shear.y, d.shear.y]),
                z: f64x4::from([a.shear.z, b.shear.z, c.shear.z, d.shear.z]),
            },
            kn: f64x4::from([l[0].kn, l[1].kn, l[2].kn, l[3].kn]),
            kt: f64x4::from([l[0].kt, l[1].kt, l[2].kt, l[3].kt]),
            rn: f64x4::from([l[0].rn, l[1].rn, l[2].rn, l[3].rn]),
            rt: f64x4::from([l[0].rt, l[1].rt, l[2].rt, l[3].rt]),
            intact: [a.intact, b.intact, c.intact, d.intact],
        }
    }

    /// The lanes that hold: intact, centres apart, and neither eq (2) criterion met.
    #[inline(always)]
    fn holds(&self, distance: f64x4, normal_force: f64x4, tangential_squared: f64x4) -> [bool; 4] {
        let apart = distance.cmp_gt(f64x4::ZERO).move_mask();
        let breaks = (normal_force.cmp_gt(self.rn) | tangential_squared.cmp_gt(self.rt * self.rt))
            .move_mask();
        let lane = |k: usize| self.intact[k] && apart & (1 << k) != 0 && breaks & (1 << k) == 0;
        [lane(0), lane(1), lane(2), lane(3)]
    }
}

/// The state of the four bonds' particles i and j, gathered into lanes.
struct Pair4 {
    xi: Vec4,
    xj: Vec4,
    vi: Vec4,
    vj: Vec4,
    wi: Vec4,
    wj: Vec4,
    ri: f64x4,
    rj: f64x4,
}

impl Pair4 {
    #[inline(always)]
    fn of(p: &Particles, g: &Gathered) -> Self {
        let (i, j) = (&g.i, &g.j);
        Self {
            xi: Vec4::gather(&p.position, i),
            xj: Vec4::gather(&p.position, j),
            vi: Vec4::gather(&p.velocity, i),
            vj: Vec4::gather(&p.velocity, j),
            wi: Vec4::gather(&p.angular_velocity, i),
            wj: Vec4::gather(&p.angular_velocity, j),
            ri: gather(&p.radius, i),
            rj: gather(&p.radius, j),
        }
    }
}

/// The outcome of four lanes from which of them hold, their new shear, their forces on i and
/// their torques per radius.
#[inline(always)]
fn outcome(holds: [bool; 4], shear: Vec4, on_i: Vec4, moment: Vec4) -> FourBonds {
    let (on_i, moment) = (on_i.lanes(), moment.lanes());
    let force = |k: usize| PairForce {
        on_i: on_i[k],
        moment_per_radius: moment[k],
    };
    FourBonds {
        holds,
        shear: shear.lanes(),
        force: [force(0), force(1), force(2), force(3)],
    }
}

/// Four bonds of spheres: [`crate::interaction::PairKinematics::of`], then eq (1)–(2).
#[inline]
pub fn spatial_four(
    p: &Particles,
    bonds: &[Bond; 4],
    laws: &[BondLaw],
    dt: f64,
    moments: Option<&mut MomentChunk<'_>>,
) -> FourBonds {
    let g = Gathered::of(bonds, laws);
    let q = Pair4::of(p, &g);
    let (d_x, d_y, d_z) = (q.xj.x - q.xi.x, q.xj.y - q.xi.y, q.xj.z - q.xi.z);
    let distance = (d_x * d_x + d_y * d_y + d_z * d_z).sqrt();
    let inv = f64x4::ONE / distance;
    let (n_x, n_y, n_z) = (d_x * inv, d_y * inv, d_z * inv);
    let (s_x, s_y, s_z) = (
        q.wi.x * q.ri + q.wj.x * q.rj,
        q.wi.y * q.ri + q.wj.y * q.rj,
        q.wi.z * q.ri + q.wj.z * q.rj,
    );
    // v_j − v_i − spin × n.
    let rv_x = q.vj.x - q.vi.x - (s_y * n_z - n_y * s_z);
    let rv_y = q.vj.y - q.vi.y - (s_z * n_x - n_z * s_x);
    let rv_z = q.vj.z - q.vi.z - (s_x * n_y - n_x * s_y);
    let normal_force = g.kn * (distance - g.rest);
    // The shear advanced and projected onto the tangent plane (advance_shear), times kt.
    let dt = f64x4::splat(dt);
    let (u_x, u_y, u_z) = (
        g.shear.x + rv_x * dt,
        g.shear.y + rv_y * dt,
        g.shear.z + rv_z * dt,
    );
    let along = u_x * n_x + u_y * n_y + u_z * n_z;
    let shear = Vec4 {
        x: u_x - n_x * along,
        y: u_y - n_y * along,
        z: u_z - n_z * along,
    };
    let (t_x, t_y, t_z) = (g.kt * shear.x, g.kt * shear.y, g.kt * shear.z);
    let holds = g.holds(distance, normal_force, t_x * t_x + t_y * t_y + t_z * t_z);
    let axis = Vec4 {
        x: d_x,
        y: d_y,
        z: d_z,
    };
    let frame = (axis, distance, normal_force, shear);
    let holds = moment_four::<Spatial>((&q, &g), frame, moments, dt, holds);
    // intact_bond without dashpots: the normal one's 0·u̇n and the tangential one's zero added.
    let normal_velocity = rv_x * n_x + rv_y * n_y + rv_z * n_z;
    let f_n = normal_force + f64x4::ZERO * normal_velocity;
    let (t_x, t_y, t_z) = (t_x + f64x4::ZERO, t_y + f64x4::ZERO, t_z + f64x4::ZERO);
    let on_i = Vec4 {
        x: n_x * f_n + t_x,
        y: n_y * f_n + t_y,
        z: n_z * f_n + t_z,
    };
    let moment = Vec4 {
        x: n_y * t_z - t_y * n_z,
        y: n_z * t_x - t_z * n_x,
        z: n_x * t_y - t_x * n_y,
    };
    outcome(holds, shear, on_i, moment)
}

/// Four bonds of discs in the x–y plane: [`crate::interaction::PairKinematics::of_planar`],
/// then eq (1)–(2) with the [`crate::dim::Planar`] arithmetic.
#[inline]
pub fn planar_four(
    p: &Particles,
    bonds: &[Bond; 4],
    laws: &[BondLaw],
    dt: f64,
    moments: Option<&mut MomentChunk<'_>>,
) -> FourBonds {
    let g = Gathered::of(bonds, laws);
    let q = Pair4::of(p, &g);
    let (d_x, d_y) = (q.xj.x - q.xi.x, q.xj.y - q.xi.y);
    let distance = (d_x * d_x + d_y * d_y).sqrt();
    let inv = f64x4::ONE / distance;
    let (n_x, n_y) = (d_x * inv, d_y * inv);
    let spin = q.wi.z * q.ri + q.wj.z * q.rj;
    // v_j − v_i − spin ẑ × n, with ẑ × n = (−n_y, n_x).
    let rv_x = q.vj.x - q.vi.x + spin * n_y;
    let rv_y = q.vj.y - q.vi.y - spin * n_x;
    let normal_force = g.kn * (distance - g.rest);
    let dt = f64x4::splat(dt);
    let (u_x, u_y) = (g.shear.x + rv_x * dt, g.shear.y + rv_y * dt);
    let along = u_x * n_x + u_y * n_y;
    let shear = Vec4 {
        x: u_x - n_x * along,
        y: u_y - n_y * along,
        z: f64x4::ZERO,
    };
    let (t_x, t_y) = (g.kt * shear.x, g.kt * shear.y);
    let holds = g.holds(distance, normal_force, t_x * t_x + t_y * t_y);
    let axis = Vec4 {
        x: d_x,
        y: d_y,
        z: f64x4::ZERO,
    };
    let frame = (axis, distance, normal_force, shear);
    let holds = moment_four::<Planar>((&q, &g), frame, moments, dt, holds);
    let normal_velocity = rv_x * n_x + rv_y * n_y;
    let f_n = normal_force + f64x4::ZERO * normal_velocity;
    let (t_x, t_y) = (t_x + f64x4::ZERO, t_y + f64x4::ZERO);
    let on_i = Vec4 {
        x: n_x * f_n + t_x,
        y: n_y * f_n + t_y,
        z: f64x4::ZERO,
    };
    let moment = Vec4 {
        x: f64x4::ZERO,
        y: f64x4::ZERO,
        z: n_x * t_y - t_x * n_y,
    };
    outcome(holds, shear, on_i, moment)
}

/// What the moment step takes from the force law's lanes: the bond axis x_j − x_i (in the
/// plane for discs) and its length, eq (1)'s normal force, and the new shear displacement.
type BondFrame = (Vec4, f64x4, f64x4, Vec4);

/// The moment step of [`crate::bond_moments`] (its `moment_step`, operation for operation) for
/// the lanes whose force law `holds`: turns each bond by (ω_j − ω_i)·Δt, keeps the bending in
/// the cross-section, and tests the combined stresses. Writes the new rotation and moment of
/// the lanes that still hold into `moments`, and returns which those are (`holds` itself when
/// the bonds carry no moments).
#[inline(always)]
fn moment_four<D: Dim>(
    (q, g): (&Pair4, &Gathered),
    frame: BondFrame,
    moments: Option<&mut MomentChunk<'_>>,
    dt: f64x4,
    holds: [bool; 4],
) -> [bool; 4] {
    let Some(m) = moments else { return holds };
    let section = |f: fn(&BondSection) -> f64| {
        f64x4::from(std::array::from_fn::<f64, 4, _>(|k| f(&m.sections[k])))
    };
    let (axis, distance, normal_force, shear) = frame;
    let normal = Vec4 {
        x: axis.x / distance,
        y: axis.y / distance,
        z: axis.z / distance,
    };
    let turn = |w_i: f64x4, w_j: f64x4| (w_j - w_i) * dt;
    // Dim::about_normal: a disc turns about z only.
    let spin = Vec4 {
        x: if D::PLANAR {
            f64x4::ZERO
        } else {
            turn(q.wi.x, q.wj.x)
        },
        y: if D::PLANAR {
            f64x4::ZERO
        } else {
            turn(q.wi.y, q.wj.y)
        },
        z: turn(q.wi.z, q.wj.z),
    };
    let twist =
        f64x4::from(std::array::from_fn::<f64, 4, _>(|k| m.twist[k])) + spin.dot::<D>(normal);
    let turned = Vec4::of(m.bending).plus(spin);
    let bending = turned.minus(normal.scaled(turned.dot::<D>(normal)));
    let bending_moment = bending.scaled(section(|s| s.bending_stiffness));
    let twisting_moment = twist * section(|s| s.twisting_stiffness);
    let tensile = normal_force + bending_moment.length() * section(|s| s.bending_lever);
    let shear_stress =
        g.kt * shear.dot::<D>(shear).sqrt() + twisting_moment.abs() * section(|s| s.twisting_lever);
    let breaks = (tensile.cmp_gt(g.rn) | shear_stress.cmp_gt(g.rt)).move_mask();
    let on_i = bending_moment.plus(normal.scaled(twisting_moment));
    let (bending, twist, on_i) = (bending.lanes(), twist.to_array(), on_i.lanes());
    let mut still = holds;
    for k in 0..4 {
        still[k] &= breaks & (1 << k) == 0;
        if still[k] {
            (m.bending[k], m.twist[k], m.on_i[k]) = (bending[k], twist[k], on_i[k]);
        }
    }
    still
}
