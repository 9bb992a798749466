//! Cuts of a held specimen: the supports keep their particles in place and record their
//! reactions, the contacts' dashpots dissipate, and the energy ledger closes within 1e-3 of
//! the work (issue 26's target) in 2D and 3D cuts and a compression test (measured 2.5e-6 to
//! 2.5e-5, docs/dissipation.md).

use std::path::Path;

use rockcut::scene::edit::Setting;
use rockcut::scene::setup::ready;
use rockcut::scene::SceneFile;
use rockcut_systems::energy::EnergyLedger;
use rockcut_systems::supports::{Support, SupportLoad, SupportOrder};
use rockcut_systems::Simulation;

/// The small cut `scene` with its block held at the base and the far end instead of walls, no
/// global damping, restitution 0.5 at every contact and bond damping 0.05, and the ledger on.
fn held_cut(scene: &str, rock: &str, far_end: f64, extra: &[String]) -> Simulation {
    let mut settings = vec![
        "walls=[]".to_owned(),
        "damping=None".to_owned(),
        format!("materials.{rock}.restitution=0.5"),
        format!("materials.{rock}.bond_damping_ratio=0.05"),
        "tools.pick.restitution=0.5".to_owned(),
        format!(
            "supports=[(name: \"base\", region: Face(face: YMin, depth: 1.0e-3)), \
             (name: \"far_end\", region: Box(min: ({}, -1.0, -1.0), max: (1.0, 1.0, 1.0)))]",
            far_end
        ),
        "energy=(interval: 20)".to_owned(),
    ];
    settings.extend_from_slice(extra);
    run(scene, &settings)
}

fn run(scene: &str, settings: &[String]) -> Simulation {
    let settings: Vec<Setting> = settings.iter().map(|s| s.parse().unwrap()).collect();
    let file = SceneFile::load_with(Path::new(scene), &settings).unwrap();
    let r = ready(&file).unwrap();
    let mut sim = r.sim;
    for _ in 0..r.steps {
        sim.step();
    }
    sim
}

fn ledger_error(sim: &Simulation) -> f64 {
    let ledger = sim.world.resource::<EnergyLedger>();
    let last = ledger.samples.last().expect("samples");
    assert!(last.input() > 0.0, "work was done: {last:?}");
    ledger.relative_error()
}

fn supports(sim: &Simulation) -> Vec<(&Support, SupportLoad)> {
    sim.world
        .resource::<SupportOrder>()
        .0
        .iter()
        .map(|&e| {
            let w = sim.world.entity(e);
            (
                w.get::<Support>().unwrap(),
                *w.get::<SupportLoad>().unwrap(),
            )
        })
        .collect()
}

fn check_held(sim: &Simulation, what: &str) {
    let p = sim.particles();
    for (s, load) in supports(sim) {
        for (&i, x0) in s.particles.iter().zip(&s.start) {
            assert_eq!(
                p.position[i as usize], *x0,
                "{what}: {} moved a held particle",
                s.name
            );
        }
        assert!(load.force.length() > 0.0, "{what}: {} carries load", s.name);
    }
    assert!(sim.bonds().broken_count() > 20, "{what}: the pick cuts");
}

/// A held small cut: its supports hold and carry load, the pick cuts, the ledger closes.
fn check_cut(scene: &str, rock: &str, far_end: f64, what: &str) {
    let sim = held_cut(scene, rock, far_end, &[]);
    check_held(&sim, what);
    let error = ledger_error(&sim);
    assert!(
        error < 1e-3,
        "{what} cut: the ledger is off by {error:e} of the work"
    );
}

#[test]
fn held_2d_cut_keeps_its_books() {
    check_cut("tests/scenes/small_pick_2d.ron", "sandstone", 0.019, "2D");
}

#[test]
fn held_3d_cut_keeps_its_books() {
    check_cut("tests/scenes/small_pick_3d.ron", "rock", 0.015, "3D");
}

/// Softening bonds (G_f = 53.5 J/m², sandstone's K_IC²/E) spend fracture energy in the cut,
/// the summary counts them and the ledger books it.
#[test]
fn held_2d_cut_with_softening_bonds_keeps_its_books() {
    let fracture = ["materials.sandstone.fracture=(energy: 53.5)".to_owned()];
    let sim = held_cut(
        "tests/scenes/small_pick_2d.ron",
        "sandstone",
        0.019,
        &fracture,
    );
    check_held(&sim, "2D softening");
    let summary = rockcut::scene::fracture_section::FractureSummary::of(&sim).expect("softening");
    assert!(
        summary.softened_bonds > sim.bonds().broken_count() / 2,
        "{summary:?}"
    );
    let ledger = sim.world.resource::<EnergyLedger>();
    let last = ledger.samples.last().expect("samples");
    assert!(
        last.fracture > 0.0 && last.fracture <= summary.spent_j,
        "{last:?}"
    );
    let error = ledger.relative_error();
    assert!(
        error < 1e-3,
        "2D softening cut: the ledger is off by {error:e}"
    );
}

/// Under the global viscous dashpot, which holds a separating contact's force at zero while
/// it still overlaps, and with no contact dashpots, so that contacts part with their
/// tangential springs loaded (the books once kept the last dashpot force of such a contact,
/// 2.7e-2 off, and dropped the springs of the tool's parting contacts).
#[test]
fn held_2d_cut_under_viscous_damping_keeps_its_books() {
    let viscous = [
        "damping=Viscous(ratio: 0.1)".to_owned(),
        "materials.sandstone.restitution=1.0".to_owned(),
        "materials.sandstone.bond_damping_ratio=0.0".to_owned(),
        "tools.pick.restitution=1.0".to_owned(),
    ];
    let sim = held_cut(
        "tests/scenes/small_pick_2d.ron",
        "sandstone",
        0.019,
        &viscous,
    );
    check_held(&sim, "2D viscous");
    let error = ledger_error(&sim);
    assert!(
        error < 1e-3,
        "2D viscous cut: the ledger is off by {error:e} of the work"
    );
}

#[test]
fn compression_test_keeps_its_books() {
    let sim = run("tests/scenes/small_ucs_2d.ron", &[]);
    assert!(sim.bonds().broken_count() > 20, "the block cracks");
    let error = ledger_error(&sim);
    assert!(
        error < 1e-3,
        "UCS: the ledger is off by {error:e} of the work"
    );
}
