//! Particle–tool contact: faces, edges and vertices; continuity across facets; friction from a
//! moving and a rotating tool; the rolling disc's zero slip; tool meshes on disk.

#[path = "../systems/tests/common/mod.rs"]
mod common;

use std::path::Path;

use common::*;
use glam::{DQuat, DVec3};
use rockcut::scene::mesh_io;
use rockcut::scene::setup::prepare;
use rockcut::scene::tool_shapes::{Disc, Pick};
use rockcut::scene::SceneFile;
use rockcut_systems::params::{ContactLaw, Damping, Dimension, Materials, SimClock};
use rockcut_systems::particles::Particles;
use rockcut_systems::tool_geometry::{SurfaceError, ToolSurface};
use rockcut_systems::tools::{
    move_tools, refresh_tool_candidates, tool_forces, Tool, ToolFacets, ToolMotion,
};
use rockcut_systems::{bonds::Bonds, AssemblySetup, Simulation};

const KN: f64 = 1e8;
const KT: f64 = 5e7;
const R: f64 = 1e-3;
const H: f64 = 0.01; // half edge of the cube tool

fn cube() -> ToolSurface {
    box_mesh(DVec3::splat(-H), DVec3::splat(H))
}

/// One particle of radius R at `x` (of `mat`, moving at `v`) and the cube tool with `motion`.
fn particle_and_cube(
    mat: rockcut_systems::params::Material,
    x: DVec3,
    v: DVec3,
    motion: ToolMotion,
) -> Simulation {
    let materials = Materials::new(vec![mat]);
    let mut particles = Particles::new(Dimension::D3, vec![x], vec![R], vec![0], &materials.list);
    particles.velocity[0] = v;
    let law = ContactLaw {
        kn: KN,
        kt: KT,
        friction: mat.friction,
        damping_ratio: 0.0,
    };
    let tool = (
        Tool::new("cube", law, motion, DVec3::ZERO, DQuat::IDENTITY),
        ToolFacets::new(cube(), 2.5 * R),
    );
    Simulation::new(AssemblySetup {
        dimension: Dimension::D3,
        materials,
        particles,
        bonds: Bonds::default(),
        walls: vec![],
        tools: vec![tool],
        damping: Damping::None,
        gravity: DVec3::ZERO,
        skin: 0.2 * R,
        dt: 1e-7,
    })
}

fn with_tool(x: DVec3, motion: ToolMotion, friction: f64) -> Simulation {
    particle_and_cube(material(KN, KT, friction), x, DVec3::ZERO, motion)
}

fn force_at(x: DVec3) -> DVec3 {
    let mut sim = with_tool(x, ToolMotion::translation(DVec3::ZERO), 0.5);
    run_once(&mut sim, refresh_tool_candidates);
    run_once(&mut sim, tool_forces);
    let f = sim.particles().force[0];
    let load = sim.tools()[0].2;
    assert_vec_close(load.force, -f, 1e-12, "the tool feels the opposite force");
    f
}

#[test]
fn face_edge_and_vertex_contacts_push_along_their_normal_with_kn_times_overlap() {
    let overlap = 2e-5;
    let cases = [
        ("face", DVec3::new(0.3 * H, H, -0.2 * H), DVec3::Y),
        (
            "edge",
            DVec3::new(H, H, 0.1 * H),
            DVec3::new(1.0, 1.0, 0.0).normalize(),
        ),
        ("vertex", DVec3::splat(H), DVec3::ONE.normalize()),
    ];
    for (what, surface_point, normal) in cases {
        let f = force_at(surface_point + normal * (R - overlap));
        assert_vec_close(f, normal * (KN * overlap), 1e-9, what);
    }
    // Clear of the surface: no force.
    assert_eq!(force_at(DVec3::new(0.0, H + R + 1e-6, 0.0)), DVec3::ZERO);
}

/// The tool keeps the deepest overlap it has met, in radii: a particle pressed in by δ and then
/// let out leaves δ/R.
#[test]
fn the_tool_remembers_its_deepest_penetration_in_radii() {
    let deep = 0.1 * R;
    let mut sim = with_tool(
        DVec3::new(0.0, H + R - deep, 0.0),
        ToolMotion::translation(DVec3::ZERO),
        0.5,
    );
    run_once(&mut sim, refresh_tool_candidates);
    run_once(&mut sim, tool_forces);
    sim.particles_mut().position[0].y = H + R - 0.5 * deep;
    run_once(&mut sim, tool_forces);
    let load = sim.tools()[0].2;
    assert!(load.contacts == 1, "still touching");
    assert!(
        (load.max_penetration_r - deep / R).abs() <= 1e-12,
        "{} against {}",
        load.max_penetration_r,
        deep / R
    );
}

#[test]
fn force_is_continuous_while_sliding_over_facet_boundaries() {
    // Over the top face's diagonal, then over the edge and down the side face.
    let overlap = 2e-5;
    let mut previous: Option<DVec3> = None;
    let steps = 400;
    let mut biggest_jump = 0.0f64;
    for k in 0..=steps {
        let s = k as f64 / steps as f64;
        let angle = (s * 2.0 - 1.0).max(0.0) * std::f64::consts::FRAC_PI_2;
        // First half: across the top face; second half: around the edge x = H, y = H.
        let x = if s < 0.5 {
            DVec3::new(-0.5 * H + 3.0 * H * s, H + R - overlap, -0.5 * H + H * s)
        } else {
            DVec3::new(H, H, 0.0) + DVec3::new(angle.sin(), angle.cos(), 0.0) * (R - overlap)
        };
        let f = force_at(x);
        assert!(
            (f.length() - KN * overlap).abs() < 1e-6 * KN * overlap,
            "magnitude at s = {s}"
        );
        if let Some(p) = previous {
            biggest_jump = biggest_jump.max((f - p).length());
        }
        previous = Some(f);
    }
    // The direction turns by 90° over 200 samples around the edge: ≈ 0.8 % per sample.
    assert!(biggest_jump < 0.02 * KN * overlap, "jump {biggest_jump:e}");
}

fn slide(mut sim: Simulation, steps: usize) -> Vec<DVec3> {
    let mut out = Vec::new();
    for _ in 0..steps {
        run_once(&mut sim, move_tools);
        run_once(&mut sim, refresh_tool_candidates);
        run_once(&mut sim, tool_forces);
        let f = sim.particles().force[0];
        out.push(f);
        {
            let mut p = sim.particles_mut();
            p.force[0] = DVec3::ZERO;
            p.torque[0] = DVec3::ZERO;
        }
        let dt = sim.clock().dt;
        sim.world.resource_mut::<SimClock>().time += dt;
    }
    out
}

#[test]
fn a_moving_tool_drags_a_particle_until_coulomb_sliding() {
    let (overlap, mu, v) = (2e-5, 0.3, 0.5);
    let sim = with_tool(
        DVec3::new(0.0, H + R - overlap, 0.0),
        ToolMotion::translation(DVec3::new(v, 0.0, 0.0)),
        mu,
    );
    let dt = sim.clock().dt;
    let forces = slide(sim, 400);
    for (k, f) in forces.iter().enumerate() {
        // Each step adds v·Δt of tangential displacement.
        let expected = (KT * v * dt * (k + 1) as f64).min(mu * KN * overlap);
        assert_close(f.x, expected, 1e-6, &format!("friction at step {k}"));
    }
    assert_close(
        forces.last().unwrap().x,
        mu * KN * overlap,
        1e-9,
        "sliding at μ·Fn",
    );
}

#[test]
fn a_rotating_tool_rubs_along_its_surface_velocity() {
    // The cube spins about y (the top face's normal): at x = a on the top face the surface
    // moves at ω ŷ × a x̂ = −ω a ẑ.
    let (overlap, mu, omega, a) = (2e-5, 0.3, 50.0, 0.5 * H);
    let motion = ToolMotion {
        velocity: DVec3::ZERO,
        center: DVec3::ZERO,
        axis: DVec3::Y,
        omega,
        free_spin_inertia: None,
    };
    let sim = with_tool(DVec3::new(a, H + R - overlap, 0.0), motion, mu);
    let last = *slide(sim, 600).last().unwrap();
    assert_vec_close(
        last,
        DVec3::new(0.0, KN * overlap, -mu * KN * overlap),
        1e-3,
        "friction along −z",
    );
}

const DISC_SCENE: &str = r#"Scene(
    name: "roll", dimension: D3,
    materials: { "rock": (density: 2650.0, kn: 1.0e7, kt: 2.0e6, rn: 10.0, rt: 10.0, friction: 0.5) },
    specimens: [ (material: "rock", shape: Box(min: (0.0, 0.0, 0.0), max: (0.01, 0.01, 0.01)),
                  packing: Regular(radius: 1.0e-3)) ],
    tools: [ (name: "disc", shape: Disc(diameter: 0.1, tip_width: 0.004, edge_angle_deg: 20.0, ring_depth: 0.01),
              position: (0.0, 0.06, 0.005), motion: Roll(velocity: (10.0, 0.0, 0.0), toward_rock: (0.0, -1.0, 0.0)),
              kn: 1.0e7, kt: 1.0e7, friction: 0.5) ],
    time: (dt: Auto(safety: 0.5), end: Steps(10)),
)"#;

#[test]
fn the_rolling_disc_does_not_slip_at_its_contact_point() {
    let file = SceneFile::parse(Path::new("roll.ron"), DISC_SCENE.to_owned()).unwrap();
    let (mut tool, _) = prepare(&file).unwrap().setup.tools.remove(0);
    for t in [0.0, 1e-3, 3.7e-3] {
        tool.set_time(t);
        let bottom = tool.position - DVec3::Y * 0.05;
        assert!(
            tool.velocity_at(bottom, t).length() < 1e-12,
            "slip at t = {t}"
        );
        assert_vec_close(
            tool.velocity_at(tool.position, t),
            DVec3::new(10.0, 0.0, 0.0),
            1e-12,
            "axle",
        );
        // The top of the disc moves at twice the axle speed.
        assert_vec_close(
            tool.velocity_at(tool.position + DVec3::Y * 0.05, t),
            DVec3::new(20.0, 0.0, 0.0),
            1e-12,
            "top",
        );
    }
}

/// An ASCII STL of `surface`, as CAD programs write one.
fn ascii_stl(surface: &ToolSurface) -> String {
    let mut text = String::from("solid tool\n");
    for k in 0..surface.facets.len() {
        let n = surface.facet_normal(k);
        text += &format!(
            "  facet normal {:e} {:e} {:e}\n    outer loop\n",
            n.x, n.y, n.z
        );
        for v in surface.corners(k) {
            text += &format!(
                "      vertex {:e} {:e} {:e}\n",
                v.x as f32, v.y as f32, v.z as f32
            );
        }
        text += "    endloop\n  endfacet\n";
    }
    text + "endsolid tool\n"
}

#[test]
fn generated_tools_are_closed_and_outward_and_survive_stl_and_obj() {
    let dir = tempfile::tempdir().unwrap();
    for (name, surface) in [
        ("pick", Pick::standard().mesh().unwrap()),
        ("disc", Disc::standard().mesh().unwrap()),
    ] {
        let stl = dir.path().join(format!("{name}.stl"));
        std::fs::write(&stl, mesh_io::stl_bytes(&surface, name)).unwrap();
        let obj = dir.path().join(format!("{name}.obj"));
        std::fs::write(&obj, mesh_io::obj_text(&surface, name)).unwrap();
        // A binary STL whose header starts as an ASCII one does, as many exporters write it.
        let solid = dir.path().join(format!("{name}_solid_header.stl"));
        std::fs::write(&solid, mesh_io::stl_bytes(&surface, "solid exported")).unwrap();
        let ascii = dir.path().join(format!("{name}_ascii.stl"));
        std::fs::write(&ascii, ascii_stl(&surface)).unwrap();
        for path in [stl, obj, solid, ascii] {
            let back = mesh_io::load(&path, 1.0).unwrap();
            assert_eq!(back.facets.len(), surface.facets.len());
            assert_close(back.enclosed(), surface.enclosed(), 1e-5, "volume");
        }
    }
    // The standard disc's volume against its profile: a ring of the CCS section on a solid core.
    let d = Disc::standard();
    let side = d.tip_width / 2.0 + d.ring_depth * (d.edge_angle_deg / 2.0).to_radians().tan();
    let core = std::f64::consts::PI * (d.radius() - d.ring_depth).powi(2) * 2.0 * side;
    let mesh = d.mesh().unwrap().enclosed();
    assert!(mesh > core && mesh < std::f64::consts::PI * d.radius().powi(2) * 2.0 * side);
    // The 2D pick section has the pick's outline: its apex at the origin.
    let section = Pick::standard().section().unwrap();
    assert!(section.vertices.iter().any(|v| v.length() < 1e-12));
    assert!(section.enclosed() > 0.0);
}

#[test]
fn the_shipped_assets_are_what_the_generator_makes() {
    for (name, bytes) in rockcut::scene::tool_shapes::standard_assets() {
        let shipped = std::fs::read(Path::new("assets").join(name)).expect("asset shipped");
        assert!(
            shipped == bytes,
            "assets/{name} is stale: run `cargo run -- assets`"
        );
    }
}

#[test]
fn bad_meshes_are_refused_with_a_reason() {
    let dir = tempfile::tempdir().unwrap();
    let err = mesh_io::load(&dir.path().join("missing.stl"), 1.0).unwrap_err();
    assert!(
        err.contains("missing.stl") && err.contains("cannot read"),
        "{err}"
    );
    let garbage = dir.path().join("garbage.stl");
    std::fs::write(&garbage, [7u8; 100]).unwrap();
    let err = mesh_io::load(&garbage, 1.0).unwrap_err();
    assert!(err.contains("garbage.stl") && err.contains("STL"), "{err}");
    let c = cube();
    let open = ToolSurface::mesh(c.vertices.clone(), c.facets[1..].to_vec()).unwrap_err();
    assert!(matches!(open, SurfaceError::Open { .. }) && open.to_string().contains("watertight"));
    let inverted: Vec<[u32; 3]> = c.facets.iter().map(|f| [f[0], f[2], f[1]]).collect();
    let err = ToolSurface::mesh(c.vertices.clone(), inverted).unwrap_err();
    assert_eq!(err, SurfaceError::Inverted);
    assert!(err.to_string().contains("reverse the vertex order"));
    let bad_obj = dir.path().join("bad.obj");
    std::fs::write(&bad_obj, "v 0 0 0\nv 1 0 0\nf 1 2 9\n").unwrap();
    let err = mesh_io::load(&bad_obj, 1.0).unwrap_err();
    assert!(
        err.contains("line 3") && err.contains("refers to no vertex"),
        "{err}"
    );
    let nan_obj = dir.path().join("nan.obj");
    std::fs::write(&nan_obj, "v 0 0 0\nv NaN 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    let err = mesh_io::load(&nan_obj, 1.0).unwrap_err();
    assert!(
        err.contains("vertex 2") && err.contains("not a finite point"),
        "{err}"
    );
}

#[test]
fn the_cutterhead_pick_turns_and_swings_at_the_papers_speeds() {
    // Section 8: ω = 1.6204 1/s at 0.7 m (1.134 m/s) plus a 0.2 m/s swing.
    let file = SceneFile::load(Path::new("scenes/cutterhead_2d.ron")).unwrap();
    let (mut tool, _) = prepare(&file).unwrap().setup.tools.remove(0);
    tool.set_time(0.0);
    let apex = tool.position;
    assert_vec_close(
        tool.velocity_at(apex, 0.0),
        DVec3::new(1.6204 * 0.7 + 0.2, 0.0, 0.0),
        1e-12,
        "apex velocity",
    );
    // A quarter second later the head has turned 0.405 rad and moved 5 cm.
    let t = 0.25;
    tool.set_time(t);
    let centre = DVec3::new(-0.004 + 0.2 * t, 0.732, 0.0);
    assert_close(tool.position.distance(centre), 0.7, 1e-12, "pick radius");
    let angle = (tool.position - centre).angle_between(DVec3::new(0.0, -1.0, 0.0));
    assert_close(angle, 1.6204 * t, 1e-9, "head angle");
}

/// A freely spinning tool turns under the friction torque: a heavy particle slides over the
/// cube's top face at x = 0, so the friction μ·kn·δ acts at the lever arm H about the axis z
/// and I dω/dt = −H μ kn δ.
#[test]
fn a_free_spinning_tool_is_turned_by_the_contact_torque() {
    let (overlap, mu, v, inertia) = (2e-5, 0.3, 1.0, 1e-3);
    let heavy = rockcut_systems::params::Material {
        density: 1e12,
        ..material(KN, KT, mu)
    };
    let dt = 1e-7;
    // Start half a window before x = 0, so that the particle is centred over the axis while
    // the spin-up is measured (steps 300 to 700).
    let x = DVec3::new(-v * dt * 500.0, H + R - overlap, 0.0);
    let motion = ToolMotion {
        velocity: DVec3::ZERO,
        center: DVec3::ZERO,
        axis: DVec3::Z,
        omega: 0.0,
        free_spin_inertia: Some(inertia),
    };
    let mut sim = particle_and_cube(heavy, x, DVec3::new(v, 0.0, 0.0), motion);
    let mut spin = Vec::new();
    for _ in 0..1000 {
        sim.step();
        spin.push(sim.tools()[0].0.spin);
    }
    let slope = (spin[700] - spin[300]) / (400.0 * dt);
    assert_close(
        slope,
        -H * mu * KN * overlap / inertia,
        1e-3,
        "spin-up rate",
    );
}

#[test]
fn a_disc_whose_axle_cannot_roll_is_refused_at_its_name() {
    let turned = DISC_SCENE.replace(
        "position: (0.0, 0.06, 0.005),",
        "position: (0.0, 0.06, 0.005), rotation: (axis: (1.0, 0.0, 0.0), angle_deg: 90.0),",
    );
    let file = SceneFile::parse(Path::new("roll.ron"), turned.clone()).unwrap();
    let err = prepare(&file).err().expect("refused");
    let line = turned
        .lines()
        .position(|l| l.contains("name: \"disc\""))
        .unwrap()
        + 1;
    assert_eq!(err.line, line, "{err}");
    assert!(err.to_string().contains("axle"), "{err}");
}
