//! Episode metrics as the paper and VLN-CE report them: SR, NE, OR, SPL, nDTW and SDTW, scored per
//! episode at its end and summed per task and split.

mod path_fidelity;
mod plugin;
mod summary;

pub use path_fidelity::{NDTW_THRESHOLD_METRES, dtw_distance, normalized_dtw};
pub use plugin::{MetricsPlugin, MetricsSystems, score_ended_episodes, summarize_outcomes};
pub use summary::{MetricsSummary, TaskSplitResult, spl};
