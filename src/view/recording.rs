//! Reading a saved Rerun recording back: which entities were logged, how often, on which
//! timelines, and how many particles the last frame held.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use re_log_encoding::Decoder;
use rerun::external::arrow::array::Array;
use rerun::log::{Chunk, LogMsg};
use serde::Serialize;

use crate::error::AppError;

#[derive(Clone, Debug, Default, Serialize)]
pub struct RecordingSummary {
    /// Rows logged per entity path.
    pub entities: BTreeMap<String, usize>,
    pub timelines: BTreeSet<String>,
    /// Number of positions in the last logged `particles` row.
    pub last_particle_count: Option<usize>,
    /// Largest `step` value seen.
    pub last_step: Option<i64>,
}

pub fn read_summary(path: &Path) -> Result<RecordingSummary, AppError> {
    let file = std::fs::File::open(path).map_err(|e| {
        AppError(format!(
            "{}: cannot open the recording: {e}",
            path.display()
        ))
    })?;
    let bad = |e: String| {
        AppError(format!(
            "{}: not a readable Rerun recording: {e}",
            path.display()
        ))
    };
    let mut summary = RecordingSummary::default();
    for msg in Decoder::<LogMsg>::decode_lazy(std::io::BufReader::new(file)) {
        let LogMsg::ArrowMsg(_, arrow) = msg.map_err(|e| bad(e.to_string()))? else {
            continue;
        };
        let chunk = Chunk::from_arrow_msg(&arrow).map_err(|e| bad(e.to_string()))?;
        let entity = chunk.entity_path().to_string();
        let entity = entity.trim_start_matches('/').to_owned();
        *summary.entities.entry(entity.clone()).or_default() += chunk.num_rows();
        for (name, column) in chunk.timelines() {
            summary.timelines.insert(name.to_string());
            if name.as_str() == "step" {
                let max = column.times_raw().iter().copied().max();
                summary.last_step = summary.last_step.max(max);
            }
        }
        if entity == "particles" {
            for column in chunk.components().0.values() {
                if column.descriptor.component.as_str().ends_with("positions") {
                    let rows = column.list_array.len();
                    if rows > 0 {
                        summary.last_particle_count =
                            Some(column.list_array.value_length(rows - 1) as usize);
                    }
                }
            }
        }
    }
    Ok(summary)
}
