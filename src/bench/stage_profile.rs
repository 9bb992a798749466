//! Where a step's time goes: a mark between consecutive stages of the schedule reads the clock,
//! and the time since the mark before goes to the stage that just ran.

use std::time::Instant;

use bevy_ecs::prelude::*;
use serde::Serialize;

use rockcut_systems::{Simulation, Stage};

/// Wall time spent in each stage since the last reset.
#[derive(Resource)]
struct StageClock {
    last: Instant,
    spent_s: [f64; Stage::ALL.len()],
    steps: u64,
}

impl StageClock {
    fn new() -> Self {
        Self {
            last: Instant::now(),
            spent_s: [0.0; Stage::ALL.len()],
            steps: 0,
        }
    }

    /// Books the time since the last mark to stage `k`.
    fn lap(&mut self, k: usize) {
        let now = Instant::now();
        self.spent_s[k] += (now - self.last).as_secs_f64();
        self.last = now;
    }
}

/// One stage's share of a step.
#[derive(Clone, Debug, Serialize)]
pub struct StageTime {
    pub stage: String,
    pub ms_per_step: f64,
}

/// Adds the marks to `sim`'s schedule: one before the first stage, one after each.
pub fn add_stage_clock(sim: &mut Simulation) {
    sim.world.insert_resource(StageClock::new());
    let stages = Stage::ALL;
    sim.schedule.add_systems(
        (|mut clock: ResMut<StageClock>| {
            clock.last = Instant::now();
            clock.steps += 1;
        })
        .before(stages[0]),
    );
    for (k, &stage) in stages.iter().enumerate() {
        let mark = move |mut clock: ResMut<StageClock>| clock.lap(k);
        match stages.get(k + 1) {
            Some(&next) => sim.schedule.add_systems(mark.after(stage).before(next)),
            None => sim.schedule.add_systems(mark.after(stage)),
        };
    }
}

/// Starts the stage times again from zero.
pub fn reset_stage_clock(sim: &mut Simulation) {
    *sim.world.resource_mut::<StageClock>() = StageClock::new();
}

/// The mean time per step in each stage since the last reset; empty without the marks.
pub fn stage_times(sim: &Simulation) -> Vec<StageTime> {
    let Some(clock) = sim.world.get_resource::<StageClock>() else {
        return Vec::new();
    };
    let steps = clock.steps.max(1) as f64;
    Stage::ALL
        .iter()
        .zip(clock.spent_s)
        .map(|(stage, s)| StageTime {
            stage: format!("{stage:?}"),
            ms_per_step: 1e3 * s / steps,
        })
        .collect()
}

/// The stage times as "Forces 41 %, PairForces 30 %, …", largest first, leaving out those
/// under 1 % of the step.
pub fn shares(times: &[StageTime]) -> String {
    let total: f64 = times.iter().map(|t| t.ms_per_step).sum();
    let mut sorted: Vec<&StageTime> = times.iter().collect();
    sorted.sort_by(|a, b| b.ms_per_step.total_cmp(&a.ms_per_step));
    sorted
        .iter()
        .filter(|t| t.ms_per_step >= 0.01 * total)
        .map(|t| format!("{} {:.0} %", t.stage, 100.0 * t.ms_per_step / total))
        .collect::<Vec<_>>()
        .join(", ")
}
