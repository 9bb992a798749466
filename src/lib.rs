//! rockcut, the application: scene files, runs, outputs, Rerun logging and benchmarks around
//! the physics of the `rockcut-systems` crate.

pub mod bench;
pub mod csv_table;
pub mod error;
pub mod files;
pub mod lab;
pub mod physics;
pub mod progress;
pub mod run;
pub mod scene;
pub mod study;
pub mod validate;
pub mod view;
