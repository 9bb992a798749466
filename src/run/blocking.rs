//! How well a steady cut's mean force is known: the standard error of the mean of a correlated
//! series, by blocking.
//!
//! A cutting force is strongly correlated: one chip loads the tool over thousands of samples,
//! and between chips the force may be zero. The naive σ/√n then understates the error by the
//! square root of the samples per independent cycle. Flyvbjerg & Petersen's blocking (J. Chem.
//! Phys. 91, 461, 1989) averages neighbouring pairs level after level; once the blocks are longer
//! than the correlation, their means are independent and σ²_k/(n_k − 1) is the mean's variance.
//! The level is chosen by Jonsson's test (Phys. Rev. E 98, 043304, 2018): the first level k at
//! which what is left of the lag-one autocorrelation,
//!
//!   M_k = Σ_{j ≥ k} n_j (γ_j / σ_j²)²,
//!
//! (σ_j² the variance and γ_j the lag-one autocovariance of the n_j block means of level j) lies
//! below the 99 % quantile of χ² with as many degrees of freedom as levels remain.

use statrs::distribution::{ChiSquared, ContinuousCDF};

/// Levels with fewer block means than this are not used: their variance says too little.
const MIN_BLOCKS: usize = 4;

/// The standard error of the mean of `values` (same unit as the values), correlated samples
/// allowed; `None` when the series is too short for any level to pass the test (it holds too
/// few independent blocks to say how well its mean is known).
pub fn standard_error_of_mean(values: &[f64]) -> Option<f64> {
    let mean = values.iter().sum::<f64>() / values.len() as f64;
    let levels = block_levels(values, mean);
    let quantile = |dof: usize| ChiSquared::new(dof as f64).map(|c| c.inverse_cdf(0.99));
    let mut remaining: Vec<f64> = levels
        .iter()
        .rev()
        .scan(0.0, |sum, level| {
            *sum += level.correlation_statistic();
            Some(*sum)
        })
        .collect();
    remaining.reverse();
    let chosen =
        (0..levels.len()).find(|&k| quantile(levels.len() - k).is_ok_and(|q| remaining[k] < q))?;
    Some(levels[chosen].standard_error())
}

/// One blocking level: how many block means it has, their variance and lag-one autocovariance
/// (both about the whole series' mean, over n).
struct Level {
    blocks: usize,
    variance: f64,
    autocovariance: f64,
}

impl Level {
    fn of(means: &[f64], mean: f64) -> Self {
        let n = means.len() as f64;
        let variance = means.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let autocovariance = means
            .windows(2)
            .map(|w| (w[0] - mean) * (w[1] - mean))
            .sum::<f64>()
            / n;
        Self {
            blocks: means.len(),
            variance,
            autocovariance,
        }
    }

    /// n (γ/σ²)²: χ² with one degree of freedom where the block means are independent.
    fn correlation_statistic(&self) -> f64 {
        if self.variance > 0.0 {
            self.blocks as f64 * (self.autocovariance / self.variance).powi(2)
        } else {
            0.0
        }
    }

    fn standard_error(&self) -> f64 {
        (self.variance / (self.blocks - 1) as f64).sqrt()
    }
}

/// The levels of `values`: the series itself, then its neighbouring pairs averaged, again and
/// again while at least `MIN_BLOCKS` means are left (an odd one out at the end is dropped).
fn block_levels(values: &[f64], mean: f64) -> Vec<Level> {
    let mut means = values.to_vec();
    let mut levels = Vec::new();
    while means.len() >= MIN_BLOCKS {
        levels.push(Level::of(&means, mean));
        means = means.chunks_exact(2).map(|p| 0.5 * (p[0] + p[1])).collect();
    }
    levels
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic uniform draws in [−1, 1) (a 64-bit LCG).
    fn uniforms(seed: u64) -> impl Iterator<Item = f64> {
        let mut state = seed;
        std::iter::repeat_with(move || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        })
    }

    fn naive(values: &[f64]) -> f64 {
        let n = values.len() as f64;
        let mean = values.iter().sum::<f64>() / n;
        (values.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) / n).sqrt()
    }

    /// Independent samples: the error is σ/√n (σ = 1/√3 for the uniform draw).
    #[test]
    fn independent_samples_give_sigma_over_root_n() {
        let values: Vec<f64> = uniforms(3).take(100_000).collect();
        let exact = 1.0 / 3f64.sqrt() / (values.len() as f64).sqrt();
        let se = standard_error_of_mean(&values).unwrap();
        assert!((se / exact - 1.0).abs() < 0.03, "{se} against {exact}");
    }

    /// An AR(1) series x_i = ρ x_{i−1} + ε_i: the mean's error is σ_ε / ((1 − ρ) √n), √((1 + ρ) /
    /// (1 − ρ)) = 4.4 times the naive σ_x/√n at ρ = 0.9.
    #[test]
    fn an_autoregressive_series_gives_its_closed_form() {
        let rho = 0.9;
        let mut x = 0.0;
        let values: Vec<f64> = uniforms(5)
            .take(1 << 18)
            .map(|e| {
                x = rho * x + e;
                x
            })
            .collect();
        let n = values.len() as f64;
        let exact = 1.0 / 3f64.sqrt() / (1.0 - rho) / n.sqrt();
        let se = standard_error_of_mean(&values).unwrap();
        assert!((se / exact - 1.0).abs() < 0.1, "{se} against {exact}");
        assert!(naive(&values) < 0.3 * exact);
    }

    /// Rare rectangular pulses (height h, w samples long), as a tool meeting chips: each starts
    /// with probability p per sample once the one before has ended, so the intervals are
    /// w + Exp(1/p), a renewal process whose count N has the variance N·CV², CV = (1/p)/(w + 1/p)
    /// (Cox, Renewal Theory, 1962). The mean's error is then h·w·CV·√N / n, about √w times the
    /// naive error.
    #[test]
    fn rare_pulses_give_the_error_of_their_count() {
        let (n, width, height) = (1usize << 20, 500usize, 3.0);
        let p = 300.0 / n as f64;
        let mut values = vec![0.0; n];
        let mut pulses = 0usize;
        let mut next_free = 0;
        for (i, u) in uniforms(9).take(n - width).enumerate() {
            if i >= next_free && u < -1.0 + 2.0 * p {
                values[i..i + width].fill(height);
                pulses += 1;
                next_free = i + width;
            }
        }
        assert!(pulses > 200, "{pulses} pulses");
        let cv = (1.0 / p) / (width as f64 + 1.0 / p);
        let exact = height * width as f64 * cv * (pulses as f64).sqrt() / n as f64;
        let se = standard_error_of_mean(&values).unwrap();
        assert!((se / exact - 1.0).abs() < 0.15, "{se} against {exact}");
        assert!(naive(&values) < 0.1 * exact);
    }

    /// A constant series has no error; one too short to block has no estimate.
    #[test]
    fn a_constant_has_no_error_and_a_short_series_no_estimate() {
        assert_eq!(standard_error_of_mean(&[2.5; 64]), Some(0.0));
        assert_eq!(standard_error_of_mean(&[1.0, 2.0, 3.0]), None);
    }
}
