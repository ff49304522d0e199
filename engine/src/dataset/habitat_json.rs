//! The JSON shapes of Habitat's episode datasets, with the fields vxn adds. Fields only some
//! tasks have, and the fields vxn adds (which Habitat's own files lack), are optional here; the
//! conversion in `episode_file.rs` says which task needs which and how a missing one is filled.
//! Keys these shapes do not name (Habitat's `info.difficulty`, `start_room`, goals'
//! `object_name`, the vocabulary's `stoi`, ...) are ignored on reading.
//!
//! Habitat builds episodes with `NavigationEpisode(**episode)` and rejects unknown keys, so every
//! field vxn adds to an episode lives inside its free-form `info` dictionary; vxn's file header
//! is an extra top-level key, which Habitat's readers ignore.

use std::collections::BTreeMap;

use serde::de::Error as _;
use serde::ser::Error as _;
use serde::{Deserialize, Deserializer, Serialize, Serializer};
use vxn_components::InstanceId;

/// The value of the header's `format` field.
pub const FORMAT_NAME: &str = "vxn-habitat-episodes";
/// The value of the header's `version` field.
pub const FORMAT_VERSION: u32 = 1;

/// A float that is written and read only when finite: JSON has no NaN or infinity, and
/// serde_json would silently write `null` for them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Finite<T>(pub T);

/// The float types [`Finite`] wraps.
pub trait FloatValue: Copy + std::fmt::Display {
    fn is_finite_value(self) -> bool;
}

impl FloatValue for f32 {
    fn is_finite_value(self) -> bool {
        self.is_finite()
    }
}

impl FloatValue for f64 {
    fn is_finite_value(self) -> bool {
        self.is_finite()
    }
}

impl<T: FloatValue + Serialize> Serialize for Finite<T> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        if self.0.is_finite_value() {
            self.0.serialize(serializer)
        } else {
            Err(S::Error::custom(format!(
                "{} is not a finite number; JSON cannot hold it",
                self.0
            )))
        }
    }
}

impl<'de, T: FloatValue + Deserialize<'de>> Deserialize<'de> for Finite<T> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        let value = T::deserialize(deserializer)?;
        if value.is_finite_value() {
            Ok(Self(value))
        } else {
            Err(D::Error::custom(format!(
                "{value} is not a finite number of this precision"
            )))
        }
    }
}

/// A point `[x, y, z]`, y up.
pub type Point = [Finite<f32>; 3];
/// A quaternion `[x, y, z, w]`, written in double precision so that the yaw it encodes reads
/// back bit-exactly.
pub type Rotation = [Finite<f64>; 4];

/// vxn's header: which task and split the file holds, and the goal radius.
#[derive(Debug, Serialize, Deserialize)]
pub struct FileHeaderJson {
    pub format: String,
    pub version: u32,
    pub task: String,
    pub split: String,
    /// The success distance, written as every goal's `radius`; `null` when not given.
    pub success_distance: Option<Finite<f32>>,
}

/// A whole file.
#[derive(Debug, Serialize, Deserialize)]
pub struct DatasetJson {
    /// vxn's header; absent from Habitat's own files. Always written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub vxn: Option<FileHeaderJson>,
    pub episodes: Vec<EpisodeJson>,
    /// ObjectNav: the goal instances, keyed `"{scene basename}_{category}"`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goals_by_category: Option<BTreeMap<String, Vec<ObjectGoalJson>>>,
    /// ObjectNav: category name → task category id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub category_to_task_category_id: Option<BTreeMap<String, usize>>,
    /// ObjectNav: category name → the scene's annotation id; Habitat requires it next to the
    /// task map. vxn scenes annotate with the task ids.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub category_to_scene_annotation_category_id: Option<BTreeMap<String, usize>>,
    /// VLN-CE: the instruction vocabulary.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instruction_vocab: Option<VocabularyJson>,
}

/// Habitat's `episode_id`: a string in PointNav and ObjectNav files, an integer in VLN-CE's.
#[derive(Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum EpisodeIdJson {
    Number(u64),
    Text(String),
}

/// One episode.
#[derive(Debug, Serialize, Deserialize)]
pub struct EpisodeJson {
    pub episode_id: EpisodeIdJson,
    pub scene_id: String,
    pub start_position: Point,
    pub start_rotation: Rotation,
    #[serde(default)]
    pub info: InfoJson,
    /// PointNav and VLN: the one goal point; ObjectNav: empty (see `goals_by_category`).
    #[serde(default)]
    pub goals: Vec<GoalJson>,
    /// vxn's: one shortest path, a point per corner, facing the next corner. Habitat's files
    /// often hold `null` or no key, HM3D ObjectNav's lists of action indices. Always written.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shortest_paths: Option<ShortestPathsJson>,
    /// ObjectNav: the goal category.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_category: Option<String>,
    /// VLN-CE: the id of the reference path; vxn gives every episode its own, equal to the
    /// episode id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub trajectory_id: Option<u64>,
    /// VLN-CE: the path the instruction describes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_path: Option<Vec<Point>>,
    /// VLN-CE: the instruction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub instruction: Option<InstructionJson>,
}

/// The episode's `info` dictionary: Habitat's distances, SoundSpaces' sound name and vxn's
/// additions. vxn writes every field its task has; Habitat's own files may lack any of them.
#[derive(Debug, Default, Serialize, Deserialize)]
pub struct InfoJson {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub geodesic_distance: Option<Finite<f32>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub euclidean_distance: Option<Finite<f32>>,
    /// SoundSpaces: the file name of the sound that plays, `"{category}.wav"`. Not read back:
    /// `sound_source` says the same.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound: Option<String>,
    /// The sounding object of the episode: the target in audio_goal, background otherwise.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_source: Option<SoundSourceJson>,
    /// image_goal: the camera pose the goal image is taken from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_image_pose: Option<PoseJson>,
    /// audio_goal: the sound of the target.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sound_id: Option<u16>,
    /// audio_goal: the sounding target object.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object_id: Option<InstanceId>,
}

/// A sounding object.
#[derive(Debug, Serialize, Deserialize)]
pub struct SoundSourceJson {
    pub object_id: InstanceId,
    pub position: Point,
    pub sound_id: u16,
}

/// A position and rotation, as Habitat's `AgentState`.
#[derive(Debug, Serialize, Deserialize)]
pub struct PoseJson {
    pub position: Point,
    pub rotation: Rotation,
}

/// Habitat's `NavigationGoal`.
#[derive(Debug, Serialize, Deserialize)]
pub struct GoalJson {
    pub position: Point,
    pub radius: Option<Finite<f32>>,
}

/// An episode's `shortest_paths`.
#[derive(Debug, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ShortestPathsJson {
    /// Paths of points, as vxn and older Habitat files write them.
    Points(Vec<Vec<ShortestPathPointJson>>),
    /// Paths of action indices, as HM3D ObjectNav's files write them: no positions to read.
    Actions(Vec<Vec<u32>>),
}

/// Habitat's `ShortestPathPoint`.
#[derive(Debug, Serialize, Deserialize)]
pub struct ShortestPathPointJson {
    pub position: Point,
    pub rotation: Rotation,
    /// Habitat's action index; vxn paths are corner lists, so always `null`.
    pub action: Option<u32>,
}

/// Habitat's `ObjectGoal`.
#[derive(Debug, Serialize, Deserialize)]
pub struct ObjectGoalJson {
    pub position: Point,
    pub radius: Option<Finite<f32>>,
    pub object_id: InstanceId,
    pub object_category: String,
    pub view_points: Vec<ViewPointJson>,
}

/// Habitat's `ObjectViewLocation`.
#[derive(Debug, Serialize, Deserialize)]
pub struct ViewPointJson {
    pub agent_state: PoseJson,
    pub iou: Finite<f32>,
}

/// VLN-CE's `InstructionData`.
#[derive(Debug, Serialize, Deserialize)]
pub struct InstructionJson {
    pub instruction_text: String,
    /// Indices into the vocabulary's word list.
    pub instruction_tokens: Vec<u32>,
}

/// VLN-CE's `VocabDict`, of which readers need only the word list.
#[derive(Debug, Serialize, Deserialize)]
pub struct VocabularyJson {
    pub word_list: Vec<String>,
}
