//! MCAP recordings of episodes that Foxglove and the standard MCAP readers open.
//!
//! Three channels, each with JSON messages (`json`) described by a JSON Schema (`jsonschema`):
//! - `/agent/step` ([`StepMessage`], schema `vxn.AgentStep`): one per agent and step;
//! - `/episode/start` ([`EpisodeStartMessage`], `vxn.EpisodeStart`): an episode beginning;
//! - `/episode/end` ([`EpisodeEndMessage`], `vxn.EpisodeEnd`): an episode ending, with metrics.
//!
//! When images are recorded, two more kinds of channel carry Foxglove's `foxglove.CompressedImage`
//! ([`CompressedImageMessage`], a PNG as base64, frame `slot_<slot>`), which Foxglove's Image panel
//! shows:
//! - `/agent/<slot>/panorama`: one slot's panorama picture every step;
//! - `/episode/goal_image` ([`GOAL_IMAGE_TOPIC`]): an image-goal episode's goal image, at its start.
//!
//! `log_time` and `publish_time` are the message's step × [`STEP_DURATION_NANOSECONDS`], and an
//! image's `timestamp` is the same time.

mod episode_recorder;
mod messages;
#[cfg(test)]
mod tests;

pub use episode_recorder::{EpisodeRecorder, RecordingError};
pub use messages::{
    CompressedImageMessage, EpisodeEndMessage, EpisodeStartMessage, GOAL_IMAGE_TOPIC, GoalSummary,
    RewardTerms, STEP_DURATION_NANOSECONDS, StepMessage, Timestamp, panorama_topic, slot_frame,
};
