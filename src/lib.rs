//! rockcut, the application: scene files, runs, outputs, Rerun logging and benchmarks around
//! the physics of the `rockcut-systems` crate.

pub mod bench;
pub mod calibrate;
pub mod checkpoint_file;
pub mod element_output;
pub mod element_tools;
pub mod heat_output;
pub mod heat_section;
pub mod lab;
pub mod lab_conductivity;
pub mod lab_series;
pub mod material_file;
pub mod mesh_io;
pub mod output;
pub mod plot;
pub mod recording;
pub mod report;
pub mod rerun_log;
pub mod run;
pub mod scene;
pub mod scene_checks;
pub mod scene_edit;
pub mod setup;
pub mod study;
pub mod tool_shapes;
pub mod vtk_output;
pub mod wear_output;
pub mod wear_section;
