//! The steady-cut rule on synthetic force histories whose transient and steady level are known:
//! a tool approaching at 2 m/s, an impact spike on entry that decays over 0.5 mm of travel, a
//! steady cut at 5 kN with uniform ±2 kN scatter, and the tool leaving the rock.

use glam::DVec3;
use rockcut::run::output::{ToolForceSummary, ToolSeries, WallSeries};
use rockcut::run::steady_cut::SteadyRule;
use rockcut::scene::tool_frame::ToolFrame;
use rockcut_systems::tools::ToolLoad;

const SPEED: f64 = 2.0;
const DT: f64 = 1e-5;
const ENTRY_M: f64 = 0.010;
const EXIT_M: f64 = 0.070;
const LEVEL_N: f64 = 5000.0;
const SCATTER_N: f64 = 2000.0;
const SPIKE_N: f64 = 50_000.0;

/// A deterministic uniform draw in [−1, 1) (a 64-bit LCG), so the scatter is known.
/// A tool's end-of-run load that has done `work` (J).
fn load(work: f64) -> ToolLoad {
    ToolLoad {
        work,
        ..ToolLoad::default()
    }
}

fn uniform(state: &mut u64) -> f64 {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

/// The synthetic history up to `travel_end` (m): rows of t, cutting, normal, side, travel,
/// contacts, as the run records them.
fn history(travel_end: f64) -> ToolSeries {
    let mut seed = 7;
    let rows = (0..)
        .map(|i| i as f64 * DT)
        .take_while(|t| t * SPEED <= travel_end)
        .map(|t| {
            let x = t * SPEED;
            let (force, contacts) = if !(ENTRY_M..=EXIT_M).contains(&x) {
                (0.0, 0.0)
            } else {
                let into = x - ENTRY_M;
                let spike = SPIKE_N * (-into / 0.5e-3).exp();
                let contacts = (6.0 * into / 2e-3).clamp(1.0, 6.0);
                (LEVEL_N + SCATTER_N * uniform(&mut seed) + spike, contacts)
            };
            [t, force, 0.4 * force, 0.0, x, contacts]
        })
        .collect();
    ToolSeries {
        series: WallSeries::default(),
        frame: ToolFrame {
            labels: ["cutting", "normal", "side"].map(String::from),
            axes: [DVec3::X, DVec3::Y, DVec3::Z],
            turns: false,
            disc: false,
        },
        frame_rows: rows,
        last_position: None,
    }
}

const RULE: SteadyRule = SteadyRule {
    window_m: 4e-3,
    settle_m: 6e-3,
    lowpass_wavelength_m: 2e-3,
};

#[test]
fn the_steady_cut_starts_after_the_entry_transient_and_ends_where_the_tool_leaves() {
    let summary = ToolForceSummary::of(&history(0.080), &load(1.0), &RULE);
    let e = summary.engagement.expect("the tool touched the rock");
    assert!((e.first_contact_s * SPEED - ENTRY_M).abs() < 2.0 * DT * SPEED);
    // Engaged once the window's mean contact count reaches half its plateau (within half a
    // window of the entry), then settled over settle_m.
    let from = e.steady_from_s.unwrap() * SPEED;
    assert!(
        from >= ENTRY_M + RULE.settle_m - 0.5 * RULE.window_m,
        "{from}"
    );
    assert!(
        from <= ENTRY_M + RULE.settle_m + 0.5 * RULE.window_m,
        "{from}"
    );
    let to = e.steady_to_s.unwrap() * SPEED;
    assert!((to - EXIT_M).abs() <= 0.5 * RULE.window_m, "{to}");
    assert!((e.speed_m_per_s.unwrap() - SPEED).abs() < 1e-9);
    assert!((e.lowpass_cutoff_hz.unwrap() - SPEED / RULE.lowpass_wavelength_m).abs() < 1e-6);

    let cutting = &summary.components[0];
    let steady = cutting.steady.as_ref().unwrap();
    // Uniform scatter: mean LEVEL, 95th percentile LEVEL + 0.9 SCATTER, std SCATTER/√3.
    assert!(
        (steady.mean_n - LEVEL_N).abs() < 0.01 * LEVEL_N,
        "{}",
        steady.mean_n
    );
    let p95 = LEVEL_N + 0.9 * SCATTER_N;
    assert!((steady.p95_n - p95).abs() < 0.01 * p95, "{}", steady.p95_n);
    let std = SCATTER_N / 3f64.sqrt();
    assert!((steady.std_n - std).abs() < 0.03 * std, "{}", steady.std_n);
    assert!(steady.peak_n < LEVEL_N + SCATTER_N);
    // Independent samples: the mean's standard error is σ/√n.
    let n = e.steady_travel_m.unwrap() / (SPEED * DT);
    let error = steady.mean_standard_error_n.unwrap();
    assert!((error / (std / n.sqrt()) - 1.0).abs() < 0.05, "{error}");
    assert!(e.contact_fraction.unwrap() == 1.0 && e.longest_gap_m < 1.01 * SPEED * DT);
    // The low-pass removes most of the sample-to-sample scatter but not the level.
    assert!(steady.lowpass_peak_n > LEVEL_N && steady.lowpass_peak_n < p95);
    // The first impact is the transient's, not the steady cut's.
    assert!(cutting.transient_peak_n.unwrap() > 0.9 * SPIKE_N);
    assert_eq!(cutting.run_peak_n, cutting.transient_peak_n.unwrap());
    let normal = summary.components[1].steady.as_ref().unwrap();
    assert!((normal.mean_n / steady.mean_n - 0.4).abs() < 1e-9);
}

#[test]
fn a_run_ending_before_the_cut_settles_has_no_steady_cut() {
    let summary = ToolForceSummary::of(&history(ENTRY_M + 0.5 * RULE.settle_m), &load(1.0), &RULE);
    let e = summary.engagement.expect("the tool touched the rock");
    assert!(e.steady_from_s.is_none() && e.steady_travel_m.is_none());
    assert!(summary.components.iter().all(|c| c.steady.is_none()));
    assert!(summary.components[0].transient_peak_n.unwrap() > 0.9 * SPIKE_N);
}

#[test]
fn a_tool_that_never_touches_the_rock_has_no_engagement() {
    let summary = ToolForceSummary::of(&history(0.5 * ENTRY_M), &load(0.0), &RULE);
    assert!(summary.engagement.is_none());
    assert!(summary.components.iter().all(|c| c.steady.is_none()));
    assert_eq!(summary.components[0].run_peak_n, 0.0);
}

/// A chip that leaves the tool in air for 10 mm: the gap is measured, the contact fraction falls
/// by its share, and the mean's error grows past σ/√n (the force now has a 10 mm feature).
#[test]
fn a_stretch_in_air_is_measured_and_widens_the_mean_s_error() {
    let mut series = history(0.080);
    let (gap_from, gap_to) = (0.030, 0.040);
    series.frame_rows = series
        .frame_rows
        .iter()
        .map(|&r| {
            if (gap_from..gap_to).contains(&r[4]) {
                [r[0], 0.0, 0.0, r[3], r[4], 0.0]
            } else {
                r
            }
        })
        .collect();
    let summary = ToolForceSummary::of(&series, &load(1.0), &RULE);
    let e = summary.engagement.unwrap();
    assert!((e.longest_gap_m - (gap_to - gap_from)).abs() < 2.0 * SPEED * DT);
    let steady = e.steady_travel_m.unwrap();
    let expected = 1.0 - (gap_to - gap_from) / steady;
    assert!((e.contact_fraction.unwrap() - expected).abs() < 0.01);
    let stats = summary.components[0].steady.as_ref().unwrap();
    let independent = stats.std_n / (steady / (SPEED * DT)).sqrt();
    assert!(stats.mean_standard_error_n.unwrap() > 5.0 * independent);
}
