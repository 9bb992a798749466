//! The energy ledger closes: the platens' work on a bonded block crushed until it cracks is
//! the change of its kinetic and strain energy plus what friction, dashpots, damping and the
//! broken bonds took, under each kind of dissipation, in 2D and 3D.

use rockcut_systems::benchmark::{block_particles, bonded_block};
use rockcut_systems::energy::{EnergyLedger, EnergyPhysics};
use rockcut_systems::params::{damping_ratio_of_restitution, Damping, Dimension, Materials};
use rockcut_systems::Simulation;

/// The benchmark block between closing platens, with `damping`, contact restitution `e` and
/// bond damping ratio `zeta`, stepped `steps` times with the ledger on.
fn crushed_block(dim: Dimension, damping: Damping, e: f64, zeta: f64, steps: u64) -> Simulation {
    let mut setup = bonded_block(dim, block_particles(dim, 300, 3), 0.05);
    let mut list = setup.materials.list.clone();
    for m in &mut list {
        m.contact_damping_ratio = damping_ratio_of_restitution(e);
        m.bond_damping_ratio = zeta;
    }
    setup.materials = Materials::new(list.clone());
    setup.bonds.laws = rockcut_systems::bonds::Bonds::material_laws(&list);
    setup.damping = damping;
    for w in &mut setup.walls {
        w.law.damping_ratio = damping_ratio_of_restitution(e);
        w.law.friction = 0.3;
        w.velocity *= 4.0;
    }
    let mut sim = Simulation::new(setup);
    sim.add_physics(EnergyPhysics { interval: 50 });
    for _ in 0..steps {
        sim.step();
    }
    sim
}

fn check_closes(sim: &Simulation, what: &str) {
    let ledger = sim.world.resource::<EnergyLedger>();
    let last = ledger.samples.last().expect("samples");
    assert!(last.wall_work > 0.0, "{what}: the platens do work");
    assert!(sim.bonds().broken_count() > 0, "{what}: the block cracks");
    let error = ledger.relative_error();
    assert!(
        error < 1e-3,
        "{what}: the ledger is off by {error:e} of the work: {last:?}"
    );
}

fn last_sample(sim: &Simulation) -> rockcut_systems::energy::EnergyTerms {
    *sim.world
        .resource::<EnergyLedger>()
        .samples
        .last()
        .expect("samples")
}

#[test]
fn ledger_closes_under_local_damping() {
    for dim in [Dimension::D2, Dimension::D3] {
        let sim = crushed_block(dim, Damping::Local { coefficient: 0.7 }, 1.0, 0.0, 6_000);
        check_closes(&sim, &format!("{dim:?}, Local(0.7)"));
        assert!(last_sample(&sim).global_damping > 0.0);
    }
}

#[test]
fn ledger_closes_with_dashpots_and_no_global_damping() {
    for dim in [Dimension::D2, Dimension::D3] {
        let sim = crushed_block(dim, Damping::None, 0.5, 0.05, 6_000);
        check_closes(&sim, &format!("{dim:?}, e = 0.5, ζ_bond = 0.05"));
        let last = last_sample(&sim);
        assert!(last.dashpots > 0.0 && last.global_damping == 0.0);
        assert!(
            last.broken_bonds > 0.0,
            "broken bonds release their strain energy"
        );
    }
}

#[test]
fn undamped_block_conserves_its_energy() {
    let sim = crushed_block(Dimension::D2, Damping::None, 1.0, 0.0, 2_000);
    let ledger = sim.world.resource::<EnergyLedger>();
    let last = ledger.samples.last().unwrap();
    assert_eq!(last.dashpots, 0.0);
    assert_eq!(last.global_damping, 0.0);
    let error = ledger.relative_error();
    assert!(error < 1e-3, "off by {error:e}: {last:?}");
}
