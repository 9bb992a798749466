//! Heat's fixed-temperature boundaries and frozen mechanics from a scene (`heat.held`,
//! `heat.mechanics: Frozen`, the conductivity test's road): a lattice block held cold at its
//! base and hot at its top settles to the linear profile between them while its particles stand
//! still, and regions that hold nothing or hold a particle at two temperatures are refused.

use std::path::Path;

use rockcut::scene::setup::ready;
use rockcut::scene::SceneFile;
use rockcut_systems::heat::Thermal;
use rockcut_systems::params::SimClock;

/// A 2D block of a hexagonal lattice (r = 0.5 mm), its bottom row held at 20 °C and its top row
/// at 120 °C; `extra` goes into the heat section.
fn scene(extra: &str) -> String {
    format!(
        r#"Scene(
    name: "held_block",
    dimension: D2,
    materials: {{
        "rock": (density: 2650.0, kn: 1.0e10, kt: 2.0e9, rn: 1.0e5, rt: 1.0e5, friction: 0.5,
            thermal: (conductivity_w_per_m_k: 3.0, specific_heat_j_per_kg_k: 800.0)),
    }},
    gravity: (0.0, -9.81, 0.0),
    specimens: [
        (material: "rock", shape: Box(min: (0.0, 0.0, 0.0), max: (0.006, 0.01, 0.0)),
         packing: Regular(radius: 0.5e-3)),
    ],
    time: (dt: Auto(safety: 0.5), end: Steps(10)),
    heat: (
        initial_c: 20.0, ambient_c: 20.0, chi: 0.0,
        rock_convection_w_per_m2_k: 0.0, thermal_step: Every(1), substep_fraction: 0.5,
        mechanics: Frozen,
        held: [
            (region: Face(face: YMin, depth: 0.5e-3), temperature_c: 20.0),
            (region: Face(face: YMax, depth: 0.5e-3), temperature_c: 120.0),
        ],
        tools: {{}},
        {extra}
    ),
)"#
    )
}

fn parse(text: String) -> SceneFile {
    SceneFile::parse(Path::new("held.ron"), text).expect("scene parses")
}

#[test]
fn a_block_held_cold_and_hot_settles_to_the_linear_profile_standing_still() {
    let mut sim = ready(&parse(scene(""))).expect("scene builds").sim;
    let start = sim.particles().position.clone();
    // Frozen mechanics leave Δt free: a tenth of a second per step, 80 s in all, eight times
    // the block's slowest relaxation time L²ρc/(π²k) ≈ 8 s.
    sim.world.resource_mut::<SimClock>().dt = 0.1;
    for _ in 0..800 {
        sim.step();
    }
    assert_eq!(sim.particles().position, start, "frozen particles moved");
    let thermal = sim.world.get::<Thermal>(sim.assembly()).unwrap();
    let ys: Vec<f64> = start.iter().map(|x| x.y).collect();
    let held = |t: f64| -> Vec<usize> {
        (0..ys.len())
            .filter(|&i| thermal.fixed[i] && thermal.temperature[i] == t)
            .collect()
    };
    let (cold, hot) = (held(20.0), held(120.0));
    assert!(!cold.is_empty() && !hot.is_empty());
    assert_eq!(
        cold.len() + hot.len(),
        thermal.fixed.iter().filter(|&&f| f).count()
    );
    let mean_y = |set: &[usize]| set.iter().map(|&i| ys[i]).sum::<f64>() / set.len() as f64;
    let (y_cold, y_hot) = (mean_y(&cold), mean_y(&hot));
    let linear = |y: f64| 20.0 + 100.0 * (y - y_cold) / (y_hot - y_cold);
    let worst = (0..ys.len())
        .map(|i| (thermal.temperature[i] - linear(ys[i])).abs())
        .fold(0.0, f64::max);
    assert!(worst < 0.05, "{worst} °C off the linear profile");
}

#[test]
fn a_region_that_holds_nothing_or_a_particle_twice_is_refused() {
    let overlapping = scene("").replace(
        "depth: 0.5e-3), temperature_c: 120.0",
        "depth: 0.02), temperature_c: 120.0",
    );
    let err = ready(&parse(overlapping))
        .err()
        .expect("refused")
        .to_string();
    assert!(
        err.contains("heat.held[1]") && err.contains("also held at 20 °C"),
        "{err}"
    );
    let empty = scene("").replace(
        "Face(face: YMin, depth: 0.5e-3)",
        "Box(min: (1.0, 1.0, 0.0), max: (2.0, 2.0, 0.0))",
    );
    let err = ready(&parse(empty)).err().expect("refused").to_string();
    assert!(
        err.contains("heat.held[0]") && err.contains("holds no particle"),
        "{err}"
    );
    let too_coarse = scene("").replace("substep_fraction: 0.5", "substep_fraction: 0.7");
    let err = SceneFile::parse(Path::new("held.ron"), too_coarse).expect_err("refused");
    assert!(err.to_string().contains("at most 0.5"), "{err}");
    let frozen_below_zero = scene("").replace("temperature_c: 120.0", "temperature_c: -300.0");
    let err = SceneFile::parse(Path::new("held.ron"), frozen_below_zero).expect_err("refused");
    assert!(err.to_string().contains("held[1].temperature_c"), "{err}");
}
