//! `checkpoint.rcp`: a run's complete state and how it was started, for `rockcut resume`.
//!
//! The file is a magic line, then the postcard encoding of [`CheckpointFile`]; its first field is
//! the format version, checked before anything else is read. The state itself is the physics
//! crate's [`Simulation::checkpoint`](rockcut_systems::Simulation::checkpoint) bytes, with the
//! application's output histories among its sections.

use std::path::{Path, PathBuf};
use std::str::FromStr;
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::{io_error, AppError};
use crate::files::write_atomic;
use crate::run::RerunMode;
use crate::run::RunOptions;

/// The checkpoint's file name in a run folder.
pub const CHECKPOINT_NAME: &str = "checkpoint.rcp";
/// Raised whenever the layout of [`CheckpointFile`] or of any saved component changes.
pub const CHECKPOINT_FORMAT: u32 = 3;
const MAGIC: &[u8] = b"rockcut checkpoint\n";

/// How often a run saves its state: every so many steps or every so much wall-clock time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum CheckpointEvery {
    Steps(u64),
    WallSeconds(f64),
}

impl CheckpointEvery {
    pub fn is_due(&self, since: Duration, steps_since: u64) -> bool {
        match *self {
            CheckpointEvery::Steps(n) => steps_since >= n,
            CheckpointEvery::WallSeconds(s) => since.as_secs_f64() >= s,
        }
    }
}

impl FromStr for CheckpointEvery {
    type Err = String;

    /// `5000steps`, `90s`, `10min` or `2h`.
    fn from_str(text: &str) -> Result<Self, String> {
        let text = text.trim();
        let split = text
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(text.len());
        let (number, unit) = text.split_at(split);
        let usage = || {
            format!(
                "\"{text}\": give a number and a unit: 5000steps, 90s, 10min or 2h \
                 (wall-clock time between checkpoints)"
            )
        };
        let value: f64 = number.parse().map_err(|_| usage())?;
        if !(value.is_finite() && value > 0.0) {
            return Err(usage());
        }
        Ok(match unit.trim() {
            "steps" | "step" => {
                if value.fract() != 0.0 {
                    return Err(usage());
                }
                CheckpointEvery::Steps(value as u64)
            }
            "s" => CheckpointEvery::WallSeconds(value),
            "min" => CheckpointEvery::WallSeconds(60.0 * value),
            "h" => CheckpointEvery::WallSeconds(3600.0 * value),
            _ => return Err(usage()),
        })
    }
}

/// Everything `rockcut resume` needs: the scene as run, the options, the clock and the state.
#[derive(Serialize, Deserialize)]
pub struct CheckpointFile {
    /// Where the scene was read from, made absolute: its material and mesh files are found
    /// relative to it.
    pub scene_path: PathBuf,
    /// The scene's text as run (with any `--set` applied).
    pub scene_text: String,
    pub step: u64,
    /// The steps the run was asked for.
    pub steps: u64,
    pub rerun: RerunMode,
    pub checkpoint_every: Option<CheckpointEvery>,
    pub vtk_every: Option<u64>,
    /// The VTK frames written up to the checkpoint.
    pub vtk_frames: Vec<crate::run::vtk_output::VtkFrame>,
    /// Wall-clock seconds spent stepping up to the checkpoint.
    pub wall_seconds: f64,
    pub state: Vec<u8>,
}

impl CheckpointFile {
    /// The options the run was started with, for its output folder `out`.
    pub fn options(&self) -> RunOptions {
        RunOptions {
            steps: Some(self.steps),
            rerun: self.rerun.clone(),
            checkpoint_every: self.checkpoint_every,
            vtk_every: self.vtk_every,
            ..RunOptions::default()
        }
    }

    /// Writes `out/checkpoint.rcp` atomically: a crash while writing leaves the previous one.
    pub fn write(&self, out: &Path) -> Result<(), AppError> {
        let path = out.join(CHECKPOINT_NAME);
        let body = postcard::to_stdvec(&(CHECKPOINT_FORMAT, env!("CARGO_PKG_VERSION"), self))
            .map_err(|e| AppError(format!("{}: cannot encode: {e}", path.display())))?;
        let bytes = [MAGIC, &body].concat();
        write_atomic(&path, &bytes).map_err(|e| io_error(&path, "write", e))
    }

    /// Reads `dir/checkpoint.rcp`, refusing another format with what to do.
    pub fn read(dir: &Path) -> Result<Self, AppError> {
        let path = dir.join(CHECKPOINT_NAME);
        if !path.exists() {
            let finished = std::fs::read_to_string(dir.join("summary.json"))
                .is_ok_and(|s| s.contains("\"completed\": true"));
            return Err(AppError(if finished {
                format!("{}: the run is complete; nothing to resume", dir.display())
            } else {
                format!(
                    "{}: no {CHECKPOINT_NAME} here; a run is resumable once it has written one: \
                     run it with --checkpoint-every T (e.g. 10min or 5000steps), or stop it \
                     with Ctrl-C",
                    dir.display()
                )
            }));
        }
        let bytes = std::fs::read(&path).map_err(|e| io_error(&path, "read", e))?;
        let body = bytes
            .strip_prefix(MAGIC)
            .ok_or_else(|| AppError(format!("{}: not a rockcut checkpoint", path.display())))?;
        let ((format, writer), _): ((u32, String), &[u8]) = postcard::take_from_bytes(body)
            .map_err(|_| AppError(format!("{}: not a rockcut checkpoint", path.display())))?;
        if format != CHECKPOINT_FORMAT {
            return Err(AppError(format!(
                "{}: checkpoint format {format} (written by rockcut {writer}); this rockcut ({}) \
                 reads format {CHECKPOINT_FORMAT}: resume it with the rockcut that wrote it, or \
                 run the scene again",
                path.display(),
                env!("CARGO_PKG_VERSION")
            )));
        }
        let (_, _, file): (u32, String, CheckpointFile) =
            postcard::from_bytes(body).map_err(|e| {
                AppError(format!(
                    "{}: the checkpoint is damaged ({e}); run the scene again",
                    path.display()
                ))
            })?;
        Ok(file)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_parse_with_their_units() {
        assert_eq!("5000steps".parse(), Ok(CheckpointEvery::Steps(5000)));
        assert_eq!("90s".parse(), Ok(CheckpointEvery::WallSeconds(90.0)));
        assert_eq!("10min".parse(), Ok(CheckpointEvery::WallSeconds(600.0)));
        assert_eq!("1.5h".parse(), Ok(CheckpointEvery::WallSeconds(5400.0)));
        for bad in [
            "10", "0s", "-5min", "2.5steps", "ten min", "inf s", "5 weeks",
        ] {
            let err = bad.parse::<CheckpointEvery>().unwrap_err();
            assert!(err.contains("5000steps, 90s, 10min or 2h"), "{bad}: {err}");
        }
    }
}
