//! The progress line of long runs (`run`, `resume`, `lab`).

use std::io::IsTerminal;
use std::time::{Duration, Instant};

use rockcut_systems::Simulation;

/// A progress line with ETA and throughput, redrawn at most twice a second on a terminal and
/// printed every 10 % otherwise.
pub struct Progress {
    total: u64,
    /// The most steps there may be: `total` grows towards it when the run goes past it.
    limit: u64,
    first: u64,
    enabled: bool,
    terminal: bool,
    started: Instant,
    last: Instant,
    last_decile: u64,
}

impl Progress {
    pub fn new(total: u64, enabled: bool) -> Self {
        Self {
            total,
            limit: total,
            first: 0,
            enabled,
            terminal: std::io::stderr().is_terminal(),
            started: Instant::now(),
            last: Instant::now(),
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
    }

    pub fn update(&mut self, sim: &Simulation) {
        if !self.enabled {
            return;
        }
        let step = sim.clock().step;
        if step > self.total && self.total < self.limit {
            self.total = (2 * self.total).min(self.limit);
            self.last_decile = step * 10 / self.total.max(1);
        }
        let decile = step * 10 / self.total.max(1);
        let due = if self.terminal {
            self.last.elapsed() > Duration::from_millis(500)
        } else {
            decile > self.last_decile
        };
        if !due {
            return;
        }
        self.last = Instant::now();
        self.last_decile = decile;
        let elapsed = self.started.elapsed().as_secs_f64();
        let rate = (step - self.first) as f64 / elapsed.max(1e-9);
        let eta = (self.total.saturating_sub(step)) as f64 / rate.max(1e-9);
        let frac = step as f64 / self.total.max(1) as f64;
        let filled = (frac * 30.0) as usize;
        let line = format!(
            "[{}{}] {:5.1}%  step {}/{}  t = {:.3e} s  {:.2} M particle-steps/s  ETA {:.0} s  broken bonds {}",
            "#".repeat(filled),
            " ".repeat(30 - filled.min(30)),
            100.0 * frac,
            step,
            self.total,
            sim.clock().time,
            rate * sim.particles().len() as f64 / 1e6,
            eta,
            sim.bonds().broken_count(),
        );
        if self.terminal {
            eprint!("\r{line}");
        } else {
            eprintln!("{line}");
        }
    }

    pub fn finish(&self) {
        if self.enabled && self.terminal {
            eprintln!();
        }
    }
}
