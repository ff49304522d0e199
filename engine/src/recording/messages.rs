use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use vxn_components::{
    Action, AgentPose, Episode, EpisodeGoal, EpisodeOutcome, ObjectCategory, Split, StepReward,
    TargetDescription, Task,
};

/// How much simulated time one step stands for in recordings: message times are
/// `step × STEP_DURATION_NANOSECONDS`, never the wall clock.
pub const STEP_DURATION_NANOSECONDS: u64 = 100_000_000;

/// The reward of one step and its four terms. Like every float in a message, a non-finite value
/// would be written as JSON `null`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RewardTerms {
    pub total: f32,
    pub success: f32,
    pub progress: f32,
    pub slack: f32,
    pub explore: f32,
}

impl From<StepReward> for RewardTerms {
    fn from(reward: StepReward) -> Self {
        Self {
            total: reward.total,
            success: reward.success,
            progress: reward.progress,
            slack: reward.slack,
            explore: reward.explore,
        }
    }
}

/// One agent's step, on `/agent/step`: where the agent is after the step and what it earned.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepMessage {
    /// The simulation step, counted from 0 for the whole run.
    pub step: u64,
    /// The parallel episode slot.
    pub slot: u32,
    pub episode_id: u64,
    pub task: Task,
    /// Foot position after the step, `[x, y, z]`, y up.
    pub position: [f32; 3],
    /// Heading after the step, radians; 0 faces −z.
    pub yaw: f32,
    /// The action taken: `0..12` moves toward sub-view k, 12 is STOP.
    pub action: u8,
    pub reward: RewardTerms,
    /// True when the move was blocked.
    pub collided: bool,
}

impl StepMessage {
    /// The message of `episode`'s agent in `slot` after step `step`.
    pub fn new(
        step: u64,
        slot: u32,
        episode: &Episode,
        pose: &AgentPose,
        action: Action,
        reward: StepReward,
        collided: bool,
    ) -> Self {
        Self {
            step,
            slot,
            episode_id: episode.id,
            task: episode.task,
            position: pose.position.to_array(),
            yaw: pose.yaw,
            action: action.0,
            reward: reward.into(),
            collided,
        }
    }
}

/// Where an episode must end: a point, or any instance of a category.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalSummary {
    /// The goal point, for point goals.
    pub position: Option<[f32; 3]>,
    /// The goal category, for object goals.
    pub category: Option<ObjectCategory>,
}

impl From<&EpisodeGoal> for GoalSummary {
    fn from(goal: &EpisodeGoal) -> Self {
        match goal {
            EpisodeGoal::Point { position } => Self {
                position: Some(position.to_array()),
                category: None,
            },
            EpisodeGoal::Category { category } => Self {
                position: None,
                category: Some(*category),
            },
        }
    }
}

/// An episode beginning in a slot, on `/episode/start`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeStartMessage {
    /// The simulation step in which the episode begins.
    pub step: u64,
    pub slot: u32,
    pub episode_id: u64,
    pub task: Task,
    pub split: Split,
    /// The scene's name.
    pub scene: String,
    pub start_position: [f32; 3],
    pub start_yaw: f32,
    pub goal: GoalSummary,
    /// The target description in words: the category, the instruction, the sounding object or
    /// the pose of the goal image.
    pub target: String,
    /// Geodesic distance from the start to the goal, metres.
    pub geodesic_distance: f32,
}

impl EpisodeStartMessage {
    /// The message of `episode` beginning in `slot` at step `step`, in the scene called
    /// `scene_name`.
    pub fn new(step: u64, slot: u32, episode: &Episode, scene_name: impl Into<String>) -> Self {
        Self {
            step,
            slot,
            episode_id: episode.id,
            task: episode.task,
            split: episode.split,
            scene: scene_name.into(),
            start_position: episode.start_position.to_array(),
            start_yaw: episode.start_yaw,
            goal: (&episode.goal).into(),
            target: describe_target(&episode.target),
            geodesic_distance: episode.geodesic_distance,
        }
    }
}

/// A target description in a few words.
fn describe_target(target: &TargetDescription) -> String {
    match target {
        TargetDescription::Image { position, yaw } => format!(
            "goal image taken at ({:.2}, {:.2}, {:.2}) facing yaw {yaw:.2} rad",
            position.x, position.y, position.z
        ),
        TargetDescription::Audio { instance, sound } => {
            match ObjectCategory::ALL.get(usize::from(*sound)) {
                Some(category) => {
                    format!("{} sound {sound} from object {instance}", category.name())
                }
                None => format!("sound {sound} from object {instance}"),
            }
        }
        TargetDescription::Object { category } => category.name().to_owned(),
        TargetDescription::Language { instruction, .. } => instruction.clone(),
    }
}

/// An episode ending in a slot, with its metrics, on `/episode/end`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeEndMessage {
    /// The simulation step in which the episode ends.
    pub step: u64,
    pub slot: u32,
    pub episode_id: u64,
    pub task: Task,
    pub split: Split,
    pub success: bool,
    pub oracle_success: bool,
    /// Geodesic distance to the goal at the end, metres.
    pub navigation_error: f32,
    pub spl: f32,
    /// Normalised dynamic time warping against the reference path; `null` outside VLN.
    pub ndtw: Option<f32>,
    pub path_length: f32,
    pub steps: u32,
    pub collisions: u32,
}

impl EpisodeEndMessage {
    /// The message of `episode` ending in `slot` at step `step` with `outcome`.
    pub fn new(step: u64, slot: u32, episode: &Episode, outcome: &EpisodeOutcome) -> Self {
        Self {
            step,
            slot,
            episode_id: episode.id,
            task: episode.task,
            split: episode.split,
            success: outcome.success,
            oracle_success: outcome.oracle_success,
            navigation_error: outcome.navigation_error,
            spl: outcome.spl,
            ndtw: outcome.ndtw,
            path_length: outcome.path_length,
            steps: outcome.steps,
            collisions: outcome.collisions,
        }
    }
}

/// A time as Foxglove writes it: whole seconds and the nanoseconds past them.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Timestamp {
    pub sec: u64,
    /// Below 1 000 000 000.
    pub nsec: u32,
}

impl Timestamp {
    /// The time of step `step`: `step × STEP_DURATION_NANOSECONDS`.
    pub fn of_step(step: u64) -> Self {
        let nanoseconds = step_time(step);
        Self {
            sec: nanoseconds / 1_000_000_000,
            nsec: (nanoseconds % 1_000_000_000) as u32,
        }
    }
}

/// The recording time of step `step`, nanoseconds.
pub(super) fn step_time(step: u64) -> u64 {
    step.saturating_mul(STEP_DURATION_NANOSECONDS)
}

/// An image in Foxglove's `foxglove.CompressedImage` message, JSON-encoded: the compressed bytes
/// are a base64 string.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompressedImageMessage {
    pub timestamp: Timestamp,
    /// Names the camera: `slot_<slot>` for a slot's panorama and goal images.
    pub frame_id: String,
    /// The compressed image, base64 (standard alphabet, padded).
    pub data: String,
    /// The compression: `png`.
    pub format: String,
}

/// The channel of each image-goal episode's goal image.
pub const GOAL_IMAGE_TOPIC: &str = "/episode/goal_image";

/// The channel of slot `slot`'s panoramas.
pub fn panorama_topic(slot: u32) -> String {
    format!("/agent/{slot}/panorama")
}

/// The `frame_id` of slot `slot`'s images.
pub fn slot_frame(slot: u32) -> String {
    format!("slot_{slot}")
}

/// The name Foxglove recognises the image schema by.
pub(super) const COMPRESSED_IMAGE_SCHEMA_NAME: &str = "foxglove.CompressedImage";

/// Foxglove's JSON Schema of `foxglove.CompressedImage` (the same properties, types and
/// constraints as the published `CompressedImage.json`).
pub(super) fn compressed_image_schema() -> Value {
    json!({
        "title": COMPRESSED_IMAGE_SCHEMA_NAME,
        "description": "A compressed image",
        "type": "object",
        "properties": {
            "timestamp": {
                "type": "object",
                "title": "time",
                "properties": {
                    "sec": {"type": "integer", "minimum": 0},
                    "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
                },
                "description": "Timestamp of image",
            },
            "frame_id": {
                "type": "string",
                "description": "Frame of reference for the image",
            },
            "data": {
                "type": "string",
                "contentEncoding": "base64",
                "description": "Compressed image data",
            },
            "format": {
                "type": "string",
                "description": "Image format, such as `png`",
            },
        },
    })
}

/// The channels of a recording.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Topic {
    AgentStep,
    EpisodeStart,
    EpisodeEnd,
}

impl Topic {
    pub(super) const ALL: [Topic; 3] = [Self::AgentStep, Self::EpisodeStart, Self::EpisodeEnd];

    pub(super) fn name(self) -> &'static str {
        match self {
            Self::AgentStep => "/agent/step",
            Self::EpisodeStart => "/episode/start",
            Self::EpisodeEnd => "/episode/end",
        }
    }

    pub(super) fn schema_name(self) -> &'static str {
        match self {
            Self::AgentStep => "vxn.AgentStep",
            Self::EpisodeStart => "vxn.EpisodeStart",
            Self::EpisodeEnd => "vxn.EpisodeEnd",
        }
    }

    /// The JSON Schema (draft 2020-12) of the topic's messages.
    pub(super) fn schema(self) -> Value {
        let (title, properties) = match self {
            Self::AgentStep => (
                "One agent's step",
                json!({
                    "step": integer("simulation step"),
                    "slot": integer("parallel episode slot"),
                    "episode_id": integer("episode id"),
                    "task": task_schema(),
                    "position": point_schema("foot position after the step, y up"),
                    "yaw": number("heading after the step, radians; 0 faces -z"),
                    "action": integer("0-11: move toward sub-view k; 12: STOP"),
                    "reward": object_schema("reward and its terms", json!({
                        "total": number("sum of the terms"),
                        "success": number("success term"),
                        "progress": number("decrease of the geodesic distance"),
                        "slack": number("per-step penalty"),
                        "explore": number("exploration term"),
                    })),
                    "collided": boolean("the move was blocked"),
                }),
            ),
            Self::EpisodeStart => (
                "An episode beginning",
                json!({
                    "step": integer("simulation step"),
                    "slot": integer("parallel episode slot"),
                    "episode_id": integer("episode id"),
                    "task": task_schema(),
                    "split": {"type": "string", "enum": Split::ALL.map(Split::name)},
                    "scene": {"type": "string", "description": "scene name"},
                    "start_position": point_schema("start position, y up"),
                    "start_yaw": number("start heading, radians; 0 faces -z"),
                    "goal": object_schema("where the episode must end", json!({
                        "position": {
                            "type": ["array", "null"],
                            "items": {"type": "number"},
                            "minItems": 3,
                            "maxItems": 3,
                            "description": "goal point, for point goals",
                        },
                        "category": {
                            "type": ["string", "null"],
                            "description": "goal category, for object goals",
                        },
                    })),
                    "target": {"type": "string", "description": "target description in words"},
                    "geodesic_distance": number("start-to-goal geodesic distance, metres"),
                }),
            ),
            Self::EpisodeEnd => (
                "An episode ending, with its metrics",
                json!({
                    "step": integer("simulation step"),
                    "slot": integer("parallel episode slot"),
                    "episode_id": integer("episode id"),
                    "task": task_schema(),
                    "split": {"type": "string", "enum": Split::ALL.map(Split::name)},
                    "success": boolean("stopped within the success distance"),
                    "oracle_success": boolean("was ever within the success distance"),
                    "navigation_error": number("geodesic distance to the goal at the end, metres"),
                    "spl": number("success weighted by path length"),
                    "ndtw": {
                        "type": ["number", "null"],
                        "description": "normalised dynamic time warping (VLN only)",
                    },
                    "path_length": number("distance walked, metres"),
                    "steps": integer("actions taken"),
                    "collisions": integer("blocked moves"),
                }),
            ),
        };
        let mut schema = object_schema(title, properties);
        schema["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        schema["title"] = json!(self.schema_name());
        schema
    }
}

fn integer(description: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": description})
}

fn number(description: &str) -> Value {
    json!({"type": "number", "description": description})
}

fn boolean(description: &str) -> Value {
    json!({"type": "boolean", "description": description})
}

fn task_schema() -> Value {
    json!({"type": "string", "enum": Task::ALL.map(Task::name)})
}

fn point_schema(description: &str) -> Value {
    json!({
        "type": "array",
        "items": {"type": "number"},
        "minItems": 3,
        "maxItems": 3,
        "description": description,
    })
}

/// An object schema in which every property is required.
fn object_schema(description: &str, properties: Value) -> Value {
    let required: Vec<&String> = properties
        .as_object()
        .expect("properties are an object")
        .keys()
        .collect();
    json!({
        "type": "object",
        "description": description,
        "properties": properties,
        "required": required,
        "additionalProperties": false,
    })
}
