//! What people look at: the Rerun stream and recordings, the HTML report, plots.

pub mod heat_view;
pub mod plot;
pub mod recording;
pub mod report;
pub mod report_kit;
pub mod rerun_log;
pub mod wear_view;
