//! What checkpoints cost a run: a shipped cut run as `rockcut run` runs it, without checkpoints
//! and with one every 5000 steps, in one bench call.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use crate::error::AppError;
use crate::run::checkpoint_file::CheckpointEvery;
use crate::run::{run_scene, RunOptions};
use crate::scene::SceneFile;

/// The scene timed: a small 2D cut with heat and wear, whose histories grow fastest per second.
const SCENE: &str = "scenes/pick_cut_2d.ron";
const STEPS: u64 = 400_000;
const EVERY: u64 = 5_000;

/// The note: the run's time with checkpoints against without, each the best of two runs
/// alternated; `None` where the scene is not here.
pub fn checkpoint_overhead(threads: usize) -> Result<Option<String>, AppError> {
    let path = Path::new(SCENE);
    if !path.exists() {
        return Ok(None);
    }
    let file = SceneFile::load(path).map_err(|e| AppError(e.to_string()))?;
    let dir =
        std::env::temp_dir().join(format!("rockcut-bench-checkpoints-{}", std::process::id()));
    let (mut plain, mut saved) = (f64::INFINITY, f64::INFINITY);
    for round in 0..2 {
        for every in [None, Some(CheckpointEvery::Steps(EVERY))] {
            let out = dir.join(format!("{round}_{}", every.is_some()));
            let opts = RunOptions {
                out: out.clone(),
                steps: Some(STEPS),
                checkpoint_every: every,
                ..RunOptions::default()
            };
            let seconds = super::pool(threads)?
                .install(|| run_scene(&file, &opts, &AtomicBool::new(false)))?
                .wall_seconds;
            match every {
                None => plain = plain.min(seconds),
                Some(_) => saved = saved.min(seconds),
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    Ok(Some(format!(
        "checkpoints every {EVERY} steps ({} of them) in {STEPS} steps of {}: {:+.1} % run time \
         ({saved:.1} s against {plain:.1} s, best of 2 each, {threads} threads)",
        STEPS / EVERY,
        file.scene.name,
        100.0 * (saved / plain - 1.0),
    )))
}
