//! rockcut, the application: scene files, runs, outputs, Rerun logging and benchmarks around
//! the physics of the `rockcut-systems` crate.

pub mod bench;
pub mod output;
pub mod recording;
pub mod rerun_log;
pub mod run;
pub mod scene;
pub mod setup;
