//! The progress line of long runs (`run`, `resume`, `lab`): an indicatif bar on a terminal, a
//! line every 10 % in a log.

use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use rockcut_systems::Simulation;

/// Steps done of those expected, with the simulated time, the throughput, the ETA and the broken
/// bonds.
pub struct Progress {
    total: u64,
    /// The most steps there may be: `total` grows towards it when the run goes past it.
    limit: u64,
    first: u64,
    /// The bar on a terminal; `None` in a log or when disabled.
    bar: Option<ProgressBar>,
    /// Whether to print a line every 10 % (a log).
    lines: bool,
    started: Instant,
    last_decile: u64,
}

impl Progress {
    pub fn new(total: u64, enabled: bool) -> Self {
        let terminal = std::io::stderr().is_terminal();
        let bar = (enabled && terminal).then(|| {
            let style = ProgressStyle::with_template(
                "[{bar:30}] {percent:>3}%  step {pos}/{len}  {msg}  ETA {eta}",
            )
            .expect("a valid template")
            .progress_chars("#> ");
            ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr_with_hz(2))
                .with_style(style)
        });
        Self {
            total,
            limit: total,
            first: 0,
            bar,
            lines: enabled && !terminal,
            started: Instant::now(),
            last_decile: 0,
        }
    }

    /// A run expected to end after `total` steps that may go on up to `limit` (a laboratory test
    /// ends at failure, not at its step limit).
    pub fn up_to(mut self, limit: u64) -> Self {
        self.limit = limit.max(self.total);
        self
    }

    /// A resumed run: its rate and ETA count from `step`.
    pub fn starting_at(&mut self, step: u64) {
        self.first = step;
        self.last_decile = step * 10 / self.total.max(1);
        if let Some(bar) = &self.bar {
            bar.set_position(step);
            bar.reset_eta();
        }
    }

    pub fn update(&mut self, sim: &Simulation) {
        if self.bar.is_none() && !self.lines {
            return;
        }
        let step = sim.clock().step;
        if step > self.total && self.total < self.limit {
            self.total = (2 * self.total).min(self.limit);
            if let Some(bar) = &self.bar {
                bar.set_length(self.total);
            }
        }
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = (step - self.first) as f64 / elapsed.max(1e-9);
        let facts = || {
            format!(
                "t = {:.3e} s  {:.2} M particle-steps/s  broken bonds {}",
                sim.clock().time,
                rate * sim.particles().len() as f64 / 1e6,
                sim.bonds().broken_count()
            )
        };
        if let Some(bar) = &self.bar {
            bar.set_position(step);
            if step.is_multiple_of(64) {
                bar.set_message(facts());
            }
            return;
        }
        let decile = step * 10 / self.total.max(1);
        // A rate over less than a second (a resume that starts just below a tenth) is noise.
        if decile > self.last_decile && elapsed >= 1.0 {
            self.last_decile = decile;
            let eta = self.total.saturating_sub(step) as f64 / rate.max(1e-9);
            eprintln!(
                "{:5.1}%  step {step}/{}  {}  ETA {eta:.0} s",
                100.0 * step as f64 / self.total.max(1) as f64,
                self.total,
                facts()
            );
        }
    }

    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish();
        }
    }
}
