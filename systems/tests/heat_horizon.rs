//! The thermal horizon (`heat::horizon`) against closed forms: a half-space under a constant
//! flux, a lumped body under a periodic flux in its periodic steady state, the duty cycle's
//! mean input, and a ring load spread around an axle that keeps its total.

mod common;

use common::assert_close;
use glam::DVec3;
use rockcut_systems::heat::horizon::{
    run_horizon, Duty, EngagedLoad, Holder, HolderAt, HorizonSetup,
};
use rockcut_systems::heat::{ThermalSolid, ToolThermal};
use rockcut_systems::tool_geometry::ToolSurface;
use rockcut_systems::tools::ToolFacets;
use statrs::function::erf::erfc;

const STEEL: ThermalSolid = ThermalSolid {
    density: 7850.0,
    conductivity: 42.6,
    specific_heat: 473.0,
};

/// A 2D rectangle [x0, x1] × [y0, y1] filled with nodes `spacing` apart, at 20 °C.
fn rectangle(lo: (f64, f64), hi: (f64, f64), spacing: f64, solid: ThermalSolid) -> ToolThermal {
    let outline = ToolSurface::polyline(vec![
        DVec3::new(lo.0, lo.1, 0.0),
        DVec3::new(hi.0, lo.1, 0.0),
        DVec3::new(hi.0, hi.1, 0.0),
        DVec3::new(lo.0, hi.1, 0.0),
    ])
    .unwrap();
    let facets = ToolFacets::new(outline, 2.0 * spacing);
    ToolThermal::build(&facets, spacing, solid, None, 20.0).unwrap()
}

/// The heat `body` holds above 20 °C at the temperatures `temperature` (J per m).
fn stored_above_20(body: &ToolThermal, temperature: &[f64]) -> f64 {
    let mut at = body.clone();
    at.temperature = temperature.to_vec();
    at.stored_above(20.0)
}

/// A holder that holds nothing.
fn no_holder() -> Holder {
    Holder {
        at: HolderAt::FarFrom {
            point: DVec3::ZERO,
            fraction: 0.1,
        },
        coefficient_w_per_m2_k: 0.0,
        temperature_c: 20.0,
    }
}

fn setup(duration_s: f64, duty: Duty, convection: f64, steps_per_phase: usize) -> HorizonSetup {
    HorizonSetup {
        duration_s,
        duty,
        convection_w_per_m2_k: convection,
        ambient_c: 20.0,
        rock_c: 20.0,
        holder: no_holder(),
        steps_per_phase,
        tolerance_k: 1e-6,
    }
}

/// A load of `power` (W per m) on the nodes whose centres lie above `y` (shared equally).
fn load_above(body: &ToolThermal, y: f64, power: f64) -> EngagedLoad {
    let top: Vec<bool> = body.nodes.iter().map(|x| x.y > y).collect();
    let count = top.iter().filter(|&&t| t).count() as f64;
    EngagedLoad {
        power_w: top
            .iter()
            .map(|&t| if t { power / count } else { 0.0 })
            .collect(),
        rock_conductance_w_per_k: vec![0.0; body.nodes.len()],
    }
}

/// A flux q into the face of a half-space warms the solid at depth z by
/// (2q/k)·√(αt)·ierfc(z/(2√(αt))) (Carslaw and Jaeger §2.9), at the face 2q√(t/(π k ρ c)). A
/// bar 100 mm deep, insulated but for its heated top, holds the half-space for 2 s (the heat
/// reaches √(αt) ≈ 5 mm). The top row of nodes stands for the top cell, centred h/2 deep.
#[test]
fn a_half_space_under_a_constant_flux_warms_as_the_closed_form() {
    let (width, h, q, t) = (4e-3, 0.25e-3, 1e6, 2.0);
    let body = rectangle((0.0, -0.1), (width, 0.0), h, STEEL);
    let load = load_above(&body, -h, q * width);
    let horizon = run_horizon(&body, &load, &setup(t, Duty::Continuous, 0.0, 200)).unwrap();
    let end = horizon.samples.last().unwrap();
    assert_close(end[0], t, 1e-9, "the horizon's end");
    let alpha = STEEL.conductivity / STEEL.volumetric_heat();
    let root = (alpha * t).sqrt();
    let ierfc = |x: f64| (-x * x).exp() / std::f64::consts::PI.sqrt() - x * erfc(x);
    let at_node = 20.0 + 2.0 * q / STEEL.conductivity * root * ierfc(0.5 * h / (2.0 * root));
    let at_face = 20.0 + 2.0 * q * (t / (std::f64::consts::PI * STEEL.effusivity().powi(2))).sqrt();
    assert_close(
        end[3] - 20.0,
        at_node - 20.0,
        1e-3,
        "the heated row's rise against the closed form at h/2",
    );
    assert!(end[3] < at_face && at_face - end[3] < 0.05 * (at_face - 20.0));
    // Nothing leaves an insulated bar: what entered is stored.
    let stored = stored_above_20(&body, &horizon.temperature);
    assert_close(stored, q * width * t, 1e-9, "stored = q·w·t");
    assert_close(horizon.heat_in_j, q * width * t, 1e-12, "heat in");
    assert!(horizon.heat_out_j.abs() < 1e-12);
}

/// A body that conducts far better than it convects (Biot 10⁻⁵) is one lump of capacity C
/// losing h·A·(T − T_air). Heated by P for t_on in every cycle of t_on + t_off, it settles to a
/// periodic state that peaks at the end of the heating at
/// T∞·(1 − e^{−t_on/τ})/(1 − e^{−(t_on + t_off)/τ}) above the air, T∞ = P/(hA), τ = C/(hA).
#[test]
fn a_lumped_body_under_a_periodic_flux_reaches_its_periodic_steady_state() {
    let copperish = ThermalSolid {
        conductivity: 1e4,
        ..STEEL
    };
    let body = rectangle((0.0, 0.0), (0.01, 0.01), 2e-3, copperish);
    let (h_air, power) = (100.0, 20.0);
    let (on_s, off_s) = (1.0, 2.0);
    let c: f64 = body.capacity.iter().sum();
    let area: f64 = body.surface_area.iter().sum();
    let (tau, t_inf) = (c / (h_air * area), power / (h_air * area));
    let load = load_above(&body, 0.008, power);
    let duty = Duty::Cycle { on_s, off_s };
    let mut s = setup(20.0 * tau, duty, h_air, 400);
    s.tolerance_k = 1e-4;
    let horizon = run_horizon(&body, &load, &s).unwrap();
    let steady = horizon.steady_at_s.expect("the periodic steady state");
    assert!(steady < 20.0 * tau);
    let decay = |t: f64| (-t / tau).exp();
    let peak = 20.0 + t_inf * (1.0 - decay(on_s)) / (1.0 - decay(on_s + off_s));
    assert_close(
        horizon.peak_c - 20.0,
        peak - 20.0,
        1e-3,
        "the periodic peak's rise",
    );
    let trough = 20.0 + (peak - 20.0) * decay(off_s);
    let end = horizon.samples.last().unwrap();
    assert_close(
        end[2] - 20.0,
        trough - 20.0,
        1e-3,
        "the mean's rise at the end of a cycle",
    );
    // 90 % of the way from 20 °C to the periodic peak: the cycle peaks follow
    // T_k = T_peak·(1 − e^{−k(on+off)/τ}) at the ends of the heating.
    let t90 = horizon.time_to_90_s.unwrap();
    let cycles = ((0.1f64).ln() / -((on_s + off_s) / tau)).ceil();
    assert!((t90 - ((cycles - 1.0) * (on_s + off_s) + on_s)).abs() <= on_s + off_s);
}

/// Engaged for a fraction f of each cycle, the tool takes f times the load's power on the
/// average: over whole cycles the heat in is f·P·t.
#[test]
fn the_duty_cycles_mean_input_is_the_engaged_fraction_of_the_power() {
    let body = rectangle((0.0, 0.0), (0.01, 0.01), 1e-3, STEEL);
    let power = 50.0;
    let load = load_above(&body, 0.009, power);
    let duty = Duty::Cycle {
        on_s: 0.3,
        off_s: 0.7,
    };
    assert_close(duty.engaged_fraction(), 0.3, 1e-15, "the fraction");
    let horizon = run_horizon(&body, &load, &setup(10.0, duty, 10.0, 20)).unwrap();
    let end = horizon.samples.last().unwrap()[0];
    assert_close(end, 10.0, 1e-9, "ten whole cycles");
    assert_close(horizon.heat_in_j, 0.3 * power * end, 1e-12, "f·P·t");
    // What did not leave is stored.
    let stored = stored_above_20(&body, &horizon.temperature);
    assert_close(
        stored,
        horizon.heat_in_j - horizon.heat_out_j,
        1e-9,
        "the balance",
    );
}

/// A load on one node spread around the axle keeps its total and lands on the surface nodes
/// at that radius: the four corners alike, the middle of a side (nearer the axle) not at all.
#[test]
fn a_load_spread_around_an_axle_keeps_its_total() {
    // The square's centre is the axle (along z); the load sits at one corner.
    let body = rectangle((-0.01, -0.01), (0.01, 0.01), 1e-3, STEEL);
    let corner = body.nearest_surface_node(DVec3::new(0.01, 0.01, 0.0));
    let mut load = EngagedLoad {
        power_w: vec![0.0; body.nodes.len()],
        rock_conductance_w_per_k: vec![0.0; body.nodes.len()],
    };
    load.power_w[corner] = 8.0;
    load.rock_conductance_w_per_k[corner] = 0.5;
    let spread = load.around_axle(&body, DVec3::ZERO, DVec3::Z);
    assert_close(spread.total_power_w(), 8.0, 1e-12, "the total power");
    let g: f64 = spread.rock_conductance_w_per_k.iter().sum();
    assert_close(g, 0.5, 1e-12, "the total conductance");
    let corners: Vec<usize> = [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)]
        .iter()
        .map(|&(x, y)| body.nearest_surface_node(DVec3::new(0.01 * x, 0.01 * y, 0.0)))
        .collect();
    for &k in &corners {
        assert_close(
            spread.power_w[k],
            spread.power_w[corner],
            1e-12,
            "the corners alike",
        );
    }
    // Nodes nearer the axle than the ring take nothing.
    let inner = body.nearest_surface_node(DVec3::new(0.01, 0.0, 0.0));
    assert!(spread.power_w[corner] > 0.0 && spread.power_w[inner] == 0.0);
}

/// A large body filling slowly with heat (τ = C/(hA) over an hour) while its heated corner
/// settles in seconds is not taken as steady until the whole body is: at the end the
/// convection over the surface carries the whole input, Σ h·A_i·(T_i − T_air) = P.
#[test]
fn the_steady_state_waits_for_the_slowest_mode() {
    let body = rectangle((0.0, 0.0), (0.05, 0.05), 2.5e-3, STEEL);
    let (h_air, power) = (10.0, 20.0);
    let c: f64 = body.capacity.iter().sum();
    let area: f64 = body.surface_area.iter().sum();
    let tau = c / (h_air * area);
    assert!(tau > 3600.0, "τ = {tau} s");
    let load = load_above(&body, 0.0475, power);
    let mut s = setup(20.0 * tau, Duty::Continuous, h_air, 40);
    s.tolerance_k = 0.01;
    let horizon = run_horizon(&body, &load, &s).unwrap();
    let steady = horizon.steady_at_s.expect("steady within 20 τ");
    assert!(steady > 3.0 * tau, "steady at {steady} s of τ = {tau} s");
    let convected: f64 = horizon
        .temperature
        .iter()
        .zip(&body.surface_area)
        .map(|(t, a)| h_air * a * (t - 20.0))
        .sum();
    assert_close(convected, power, 1e-2, "the convection carries the input");
}
