//! The steady cut: which part of a tool's force history is the fully engaged cut, found from the
//! tool's engagement (how many particles it touches along its path), and what a designer reads
//! from that part — mean, scatter, percentiles and the peak of a low-passed force.
//!
//! The rule (docs/validation.md): the contact count is averaged over a travel window centred on
//! each sample; its *plateau* is the median of that average from the first contact to the last;
//! the tool is *engaged* where the average is at least half the plateau. The steady cut runs from
//! a settling travel after the first engaged sample to the last engaged one; the samples from the
//! first contact to the steady cut are the start-up transient (the entry, the first impact).

use biquad::{Biquad, Coefficients, DirectForm2Transposed, ToHertz, Type, Q_BUTTERWORTH_F64};
use serde::Serialize;

use crate::run::blocking::standard_error_of_mean;

/// One sample of a tool's history.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    pub t: f64,
    /// Distance the tool's reference point has travelled since the start (m).
    pub travel_m: f64,
    /// Particles touching the tool.
    pub contacts: f64,
}

/// The lengths the rule works with (m of tool travel); a run keeps its rule as a resource.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, bevy_ecs::prelude::Resource)]
pub struct SteadyRule {
    /// The travel the contact count is averaged over.
    pub window_m: f64,
    /// The travel after the first engaged sample that still counts as start-up.
    pub settle_m: f64,
    /// The low-pass filter's cut-off wavelength: cut-off frequency = speed / wavelength.
    pub lowpass_wavelength_m: f64,
}

impl SteadyRule {
    /// The defaults for rock of mean particle diameter `d` (m): a window and a settling travel of
    /// four diameters, a cut-off wavelength of two (force fluctuations shorter than that are the
    /// particles', not the rock's).
    pub fn for_particle_diameter(d: f64) -> Self {
        Self {
            window_m: 4.0 * d,
            settle_m: 4.0 * d,
            lowpass_wavelength_m: 2.0 * d,
        }
    }
}

/// The phases of a cut as sample ranges (indices into the history, end exclusive).
#[derive(Clone, Debug, PartialEq)]
pub struct Phases {
    /// From the first contact to the start of the steady cut.
    pub transient: std::ops::Range<usize>,
    /// The fully engaged cut; `None` when the run ends before it starts.
    pub steady: Option<std::ops::Range<usize>>,
}

/// The phases of `samples` under `rule`; `None` when the tool never touched the rock.
pub fn phases(samples: &[Sample], rule: &SteadyRule) -> Option<Phases> {
    let first_contact = samples.iter().position(|s| s.contacts > 0.0)?;
    let last_contact = samples.iter().rposition(|s| s.contacts > 0.0)?;
    let engagement = smoothed_contacts(samples, rule.window_m);
    let mut touching: Vec<f64> = engagement[first_contact..=last_contact].to_vec();
    let plateau = percentile(&mut touching, 50.0);
    let engaged = |i: &usize| engagement[*i] >= 0.5 * plateau && engagement[*i] > 0.0;
    let engaged_from = (first_contact..samples.len()).find(engaged)?;
    let engaged_to = (first_contact..samples.len()).rev().find(engaged)? + 1;
    let settled = samples[engaged_from].travel_m + rule.settle_m;
    let steady_from = (engaged_from..engaged_to).find(|&i| samples[i].travel_m >= settled);
    let steady = steady_from
        .filter(|&from| engaged_to - from >= MIN_STEADY_SAMPLES)
        .map(|from| from..engaged_to);
    let transient_end = steady.as_ref().map_or(engaged_to, |s| s.start);
    Some(Phases {
        transient: first_contact..transient_end,
        steady,
    })
}

/// Fewer samples than this are no steady cut.
const MIN_STEADY_SAMPLES: usize = 10;

/// The contact count averaged over the samples within ±window/2 of travel of each sample.
fn smoothed_contacts(samples: &[Sample], window_m: f64) -> Vec<f64> {
    let (mut lo, mut hi, mut sum) = (0usize, 0usize, 0.0);
    samples
        .iter()
        .map(|s| {
            while hi < samples.len() && samples[hi].travel_m <= s.travel_m + 0.5 * window_m {
                sum += samples[hi].contacts;
                hi += 1;
            }
            while samples[lo].travel_m < s.travel_m - 0.5 * window_m {
                sum -= samples[lo].contacts;
                lo += 1;
            }
            sum / (hi - lo) as f64
        })
        .collect()
}

/// What a designer reads from one force component over the steady cut (N; 2D per m).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ForceStats {
    pub mean_n: f64,
    /// How well the mean is known: its standard error, the force's correlation over chip cycles
    /// allowed for ([`crate::run::blocking`]); null when the cut holds too few independent
    /// blocks to say.
    pub mean_standard_error_n: Option<f64>,
    pub std_n: f64,
    pub p5_n: f64,
    pub p50_n: f64,
    pub p95_n: f64,
    pub peak_n: f64,
    /// The largest value of the force low-passed at the cut-off (second-order Butterworth run
    /// forwards and backwards, so without phase shift).
    pub lowpass_peak_n: f64,
    /// The force's chip cycles: how many times the low-passed force climbs above its 75th
    /// percentile over the steady cut and then falls below its 25th (see [`chip_cycles`]).
    pub chip_cycles: usize,
}

impl ForceStats {
    /// The statistics of `values[range]`; `lowpassed` is the whole history low-passed.
    pub fn of(values: &[f64], lowpassed: &[f64], range: std::ops::Range<usize>) -> Self {
        let part = &values[range.clone()];
        let mean = part.iter().sum::<f64>() / part.len() as f64;
        let var = part.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / part.len() as f64;
        let mut sorted = part.to_vec();
        Self {
            mean_n: mean,
            mean_standard_error_n: standard_error_of_mean(part),
            std_n: var.sqrt(),
            p5_n: percentile(&mut sorted, 5.0),
            p50_n: percentile(&mut sorted, 50.0),
            p95_n: percentile(&mut sorted, 95.0),
            peak_n: part.iter().copied().fold(f64::MIN, f64::max),
            lowpass_peak_n: lowpassed[range.clone()]
                .iter()
                .copied()
                .fold(f64::MIN, f64::max),
            chip_cycles: chip_cycles(&lowpassed[range]),
        }
    }
}

/// The cycles of a cutting force: a chip loads the tool until it breaks away and the force drops.
/// About the force's trend (its least-squares line: a pick on an arc cuts deeper as it goes),
/// one cycle is a climb above the upper quartile followed by a fall below the lower quartile;
/// the gap between the quartiles keeps the particles' chatter from counting.
pub fn chip_cycles(force: &[f64]) -> usize {
    let swing = detrended(force);
    let mut sorted = swing.clone();
    let (low, high) = (percentile(&mut sorted, 25.0), percentile(&mut sorted, 75.0));
    let (mut cycles, mut loaded) = (0, false);
    for &f in &swing {
        if f > high {
            loaded = true;
        } else if f < low && loaded {
            loaded = false;
            cycles += 1;
        }
    }
    cycles
}

/// `values` less their least-squares line over the sample index.
fn detrended(values: &[f64]) -> Vec<f64> {
    let n = values.len() as f64;
    let mean_i = (n - 1.0) / 2.0;
    let mean_v = values.iter().sum::<f64>() / n;
    let (mut covariance, mut variance) = (0.0, 0.0);
    for (i, v) in values.iter().enumerate() {
        let di = i as f64 - mean_i;
        covariance += di * (v - mean_v);
        variance += di * di;
    }
    let slope = if variance > 0.0 {
        covariance / variance
    } else {
        0.0
    };
    values
        .iter()
        .enumerate()
        .map(|(i, v)| v - mean_v - slope * (i as f64 - mean_i))
        .collect()
}

/// The `p`-th percentile of `values` (linear between order statistics); sorts them.
pub fn percentile(values: &mut [f64], p: f64) -> f64 {
    if values.is_empty() {
        return 0.0;
    }
    values.sort_by(f64::total_cmp);
    let rank = p / 100.0 * (values.len() - 1) as f64;
    let (below, frac) = (rank.floor() as usize, rank.fract());
    let above = (below + 1).min(values.len() - 1);
    values[below] + frac * (values[above] - values[below])
}

/// `values` sampled every `dt` seconds, low-passed at `cutoff_hz` by a second-order Butterworth
/// section run forwards and then backwards (zero phase, fourth-order roll-off). Each end is
/// extended by its own value for three cut-off periods so that the filter starts settled. A
/// cut-off at or above 0.45 of the sampling frequency leaves the values as they are.
pub fn lowpass(values: &[f64], dt: f64, cutoff_hz: f64) -> Vec<f64> {
    let fs = 1.0 / dt;
    let coefficients = match Coefficients::<f64>::from_params(
        Type::LowPass,
        fs.hz(),
        cutoff_hz.hz(),
        Q_BUTTERWORTH_F64,
    ) {
        Ok(c) if cutoff_hz < 0.45 * fs => c,
        _ => return values.to_vec(),
    };
    let (Some(&first), Some(&last)) = (values.first(), values.last()) else {
        return Vec::new();
    };
    let pad = ((3.0 * fs / cutoff_hz).ceil() as usize).min(100_000);
    let padded: Vec<f64> = std::iter::repeat_n(first, pad)
        .chain(values.iter().copied())
        .chain(std::iter::repeat_n(last, pad))
        .collect();
    let mut forward = DirectForm2Transposed::<f64>::new(coefficients);
    let mut there: Vec<f64> = padded.iter().map(|&v| forward.run(v)).collect();
    let mut backward = DirectForm2Transposed::<f64>::new(coefficients);
    for v in there.iter_mut().rev() {
        *v = backward.run(*v);
    }
    there[pad..pad + values.len()].to_vec()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_interpolate_between_order_statistics() {
        let mut v = vec![4.0, 1.0, 3.0, 2.0, 5.0];
        assert_eq!(percentile(&mut v, 0.0), 1.0);
        assert_eq!(percentile(&mut v, 50.0), 3.0);
        assert_eq!(percentile(&mut v, 100.0), 5.0);
        assert!((percentile(&mut v, 95.0) - 4.8).abs() < 1e-12);
    }

    /// A sawtooth of n teeth (a chip loads the tool, then breaks away), each tooth's fall seen,
    /// with chatter of a tenth of its height counts n cycles: the chatter near either quartile
    /// does not count twice.
    #[test]
    fn chip_cycles_count_the_teeth_of_a_sawtooth() {
        let (teeth, per_tooth) = (7, 400);
        let sawtooth: Vec<f64> = (0..teeth * per_tooth + per_tooth / 10)
            .map(|i| (i % per_tooth) as f64 / per_tooth as f64 + 0.1 * (i as f64 * 2.3).sin())
            .collect();
        assert_eq!(chip_cycles(&sawtooth), teeth);
        // On a rising trend (a pick cutting deeper along its arc) as steep as the teeth
        // themselves, the count stays.
        let ramp = sawtooth.len() as f64;
        let deepening: Vec<f64> = (sawtooth.iter().enumerate())
            .map(|(i, f)| f + teeth as f64 * i as f64 / ramp)
            .collect();
        assert_eq!(chip_cycles(&deepening), teeth);
    }

    /// A sine well below the cut-off passes unchanged; one well above it is removed (the
    /// forward-backward Butterworth's gain is 1/(1 + (f/fc)^4)).
    #[test]
    fn lowpass_keeps_slow_and_removes_fast_oscillations() {
        let dt = 1e-5;
        let signal = |f: f64| -> Vec<f64> {
            (0..20_000)
                .map(|i| (2.0 * std::f64::consts::PI * f * i as f64 * dt).sin())
                .collect()
        };
        let amplitude = |v: &[f64]| v[5000..15_000].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        let cutoff = 1000.0;
        let slow = lowpass(&signal(100.0), dt, cutoff);
        let gain = |f: f64| 1.0 / (1.0 + (f / cutoff).powi(4));
        assert!((amplitude(&slow) - gain(100.0)).abs() < 2e-3);
        let at_cutoff = lowpass(&signal(cutoff), dt, cutoff);
        assert!((amplitude(&at_cutoff) - 0.5).abs() < 1e-2);
        let fast = lowpass(&signal(10_000.0), dt, cutoff);
        assert!(amplitude(&fast) < 2.0 * gain(10_000.0));
    }
}
