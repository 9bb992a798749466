//! Tool shapes from their design parameters: point-attack picks and disc cutters as closed
//! triangle meshes (3D) or as their sections (2D). All in the tool's body frame: x is the
//! cutting (rolling) direction, y points away from the rock, z to the side.

use glam::{DQuat, DVec3};

use rockcut_systems::tool_geometry::{SurfaceError, ToolSurface};

/// A point-attack pick (m, degrees). The body origin is the tip's apex.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pick {
    pub tip_radius: f64,
    /// Included angle of the conical tip.
    pub cone_angle_deg: f64,
    /// Length of the conical tip from the apex.
    pub tip_length: f64,
    pub body_diameter: f64,
    pub body_length: f64,
    /// Angle between the pick axis and the cutting direction; the tip points forward and down.
    pub attack_deg: f64,
    /// Rotation of the pick axis about the rock normal, out of the cutting plane.
    pub tilt_deg: f64,
    /// Facets around the axis.
    pub segments: u32,
}

/// A disc cutter (m, degrees). The body origin is the disc centre; the axle is z.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    pub diameter: f64,
    /// Width of the flat tip (0 for a sharp V edge).
    pub tip_width: f64,
    /// Included angle of the flanks.
    pub edge_angle_deg: f64,
    /// Radial depth of the ring that is modelled.
    pub ring_depth: f64,
    pub segments: u32,
}

/// Profile of a pick as (distance back from the apex along the axis, radius), apex to base.
fn pick_profile(p: &Pick) -> Vec<(f64, f64)> {
    let half = (0.5 * p.cone_angle_deg).to_radians();
    let rt = p.tip_radius;
    let mut profile = vec![(0.0, 0.0)];
    // Spherical cap from the apex to where it meets the cone tangentially.
    let arc_steps = 6;
    let end = std::f64::consts::FRAC_PI_2 - half;
    for k in 1..=arc_steps {
        let a = end * k as f64 / arc_steps as f64;
        profile.push((rt * (1.0 - a.cos()), rt * a.sin()));
    }
    let (u0, r0) = *profile.last().expect("cap");
    let cone_end = r0 + (p.tip_length - u0).max(0.0) * half.tan();
    let body = 0.5 * p.body_diameter;
    profile.push((p.tip_length.max(u0), cone_end));
    if (cone_end - body).abs() > 1e-12 {
        profile.push((p.tip_length.max(u0), body));
    }
    profile.push((p.tip_length.max(u0) + p.body_length, body));
    profile.push((p.tip_length.max(u0) + p.body_length, 0.0));
    profile
}

/// Turns the body→tip direction +x onto the pick axis: forward (+x) and down (−y) at the attack
/// angle, then out of the cutting plane by the tilt.
fn pick_axis(p: &Pick) -> DQuat {
    DQuat::from_rotation_y(p.tilt_deg.to_radians())
        * DQuat::from_rotation_z(-p.attack_deg.to_radians())
}

/// The closed mesh of a surface of revolution: `profile` is (axial, radius) pairs from pole to
/// pole (radius 0 at both ends), revolved about the local x axis and then rotated by `turn`.
/// `axial_sign` −1 puts the profile behind the origin (along −x).
fn revolve(
    profile: &[(f64, f64)],
    axial_sign: f64,
    segments: u32,
    turn: DQuat,
) -> Result<ToolSurface, SurfaceError> {
    let n = segments.max(3);
    let mut vertices = Vec::new();
    let point = |u: f64, r: f64, k: u32| {
        let phi = std::f64::consts::TAU * k as f64 / n as f64;
        turn * DVec3::new(axial_sign * u, r * phi.cos(), r * phi.sin())
    };
    let (first, last) = (profile[0], profile[profile.len() - 1]);
    vertices.push(point(first.0, 0.0, 0));
    let rings = &profile[1..profile.len() - 1];
    for &(u, r) in rings {
        for k in 0..n {
            vertices.push(point(u, r, k));
        }
    }
    vertices.push(point(last.0, 0.0, 0));
    let ring = |j: usize, k: u32| 1 + j as u32 * n + k % n;
    let top = (vertices.len() - 1) as u32;
    let mut tris = Vec::new();
    for k in 0..n {
        tris.push([0, ring(0, k + 1), ring(0, k)]);
        let j = rings.len() - 1;
        tris.push([top, ring(j, k), ring(j, k + 1)]);
    }
    for j in 0..rings.len() - 1 {
        for k in 0..n {
            tris.push([ring(j, k), ring(j, k + 1), ring(j + 1, k + 1)]);
            tris.push([ring(j, k), ring(j + 1, k + 1), ring(j + 1, k)]);
        }
    }
    // The winding depends on the profile's direction: make it outward.
    let trial = ToolSurface {
        dimension: rockcut_systems::params::Dimension::D3,
        vertices: vertices.clone(),
        facets: tris.clone(),
    };
    if trial.enclosed() < 0.0 {
        for t in &mut tris {
            t.swap(1, 2);
        }
    }
    ToolSurface::mesh(vertices, tris)
}

impl Pick {
    pub fn mesh(&self) -> Result<ToolSurface, SurfaceError> {
        revolve(&pick_profile(self), -1.0, self.segments, pick_axis(self))
    }

    /// The section through the pick axis in the cutting plane (the 2D tool).
    pub fn section(&self) -> Result<ToolSurface, SurfaceError> {
        let profile = pick_profile(self);
        let turn = pick_axis(self);
        let side = |sign: f64, &(u, r): &(f64, f64)| turn * DVec3::new(-u, sign * r, 0.0);
        let mut points: Vec<DVec3> = profile.iter().map(|q| side(1.0, q)).collect();
        points.extend(
            profile[1..profile.len() - 1]
                .iter()
                .rev()
                .map(|q| side(-1.0, q)),
        );
        ToolSurface::polyline(points)
    }
}

impl Disc {
    pub fn radius(&self) -> f64 {
        0.5 * self.diameter
    }

    /// Profile as (axial z, radius) from one face centre over the rim to the other.
    fn profile(&self) -> Vec<(f64, f64)> {
        let r = self.radius();
        let half_tip = 0.5 * self.tip_width;
        let flank = self.ring_depth * (0.5 * self.edge_angle_deg).to_radians().tan();
        let side = half_tip + flank;
        let inner = r - self.ring_depth;
        let mut p = vec![(-side, 0.0), (-side, inner), (-half_tip, r)];
        if half_tip > 0.0 {
            p.push((half_tip, r));
        }
        p.extend([(side, inner), (side, 0.0)]);
        p
    }

    pub fn mesh(&self) -> Result<ToolSurface, SurfaceError> {
        // Revolve about x, then turn x onto the axle z.
        revolve(
            &self.profile(),
            1.0,
            self.segments,
            DQuat::from_rotation_y(-std::f64::consts::FRAC_PI_2),
        )
    }

    /// The section normal to the axle: a circle (the 2D tool).
    pub fn section(&self) -> Result<ToolSurface, SurfaceError> {
        let n = self.segments.max(8);
        let r = self.radius();
        ToolSurface::polyline(
            (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / n as f64;
                    DVec3::new(r * a.cos(), r * a.sin(), 0.0)
                })
                .collect(),
        )
    }
}

impl Pick {
    /// The pick of the shipped assets and example scenes: a 22 mm roadheader pick with a
    /// carbide tip (3 mm tip radius, 80° cone, 12 mm tip, 22 mm body), attack 50°, no tilt.
    pub fn standard() -> Self {
        Self {
            tip_radius: 3.0e-3,
            cone_angle_deg: 80.0,
            tip_length: 0.012,
            body_diameter: 0.022,
            body_length: 0.05,
            attack_deg: 50.0,
            tilt_deg: 0.0,
            segments: 24,
        }
    }
}

impl Disc {
    /// The disc of the shipped assets: a 17-inch (432 mm) constant-section TBM cutter with a
    /// 12 mm tip, 20° flanks and a 30 mm deep ring.
    pub fn standard() -> Self {
        Self {
            diameter: 0.432,
            tip_width: 0.012,
            edge_angle_deg: 20.0,
            ring_depth: 0.03,
            segments: 96,
        }
    }
}

/// The meshes rockcut ships in `assets/`: (file name, contents).
pub fn standard_assets() -> Vec<(&'static str, Vec<u8>)> {
    let pick = Pick::standard().mesh().expect("standard pick is valid");
    let disc = Disc::standard().mesh().expect("standard disc is valid");
    vec![
        (
            "pick.stl",
            crate::scene::mesh_io::stl_bytes(&pick, "rockcut standard point-attack pick (m)"),
        ),
        (
            "pick.obj",
            crate::scene::mesh_io::obj_text(&pick, "rockcut standard point-attack pick (m)")
                .into_bytes(),
        ),
        (
            "disc.stl",
            crate::scene::mesh_io::stl_bytes(&disc, "rockcut standard 17-inch disc cutter (m)"),
        ),
    ]
}
