//! Plain data shared by every vxn-engine crate: the vocabulary of scenes, tasks, episodes, actions,
//! ECS components and resources. Nothing here simulates; `vxn-systems` and `vxn-agents` do.

mod action;
mod agent;
mod category;
mod config_error;
mod episode;
mod rules;
mod scene;
mod seeds;
mod task;

pub use action::{ACTION_COUNT, Action, SUB_VIEW_COUNT, SUB_VIEW_SPACING_RADIANS};
pub use agent::{
    AgentPose, ChosenAction, Collisions, EpisodeOutcome, EpisodeProgress, EpisodeSlot,
    GoalDistance, OracleHint, StepReward, VisitedVoxels, forward_of,
};
pub use category::{ObjectCategory, RoomType};
pub use config_error::{ConfigChecks, ConfigError};
pub use episode::{
    Episode, EpisodeGoal, ObjectGoalInstance, SoundSource, TargetDescription, ViewPoint,
};
pub use rules::{AgentBody, RewardWeights, TaskRules};
pub use scene::{
    Door, FLOOR_NORMAL_MIN_UP, InstanceId, Material, MaterialId, OCTAVE_BANDS_HZ, ObjectInstance,
    Pattern, Rect, Room, RoomId, Scene, SceneId, SceneSplit, SemanticClass, Texture, TextureId,
    TriangleLabel, TriangleMesh, is_floor_triangle, nearest_room,
};
pub use seeds::stream_seed;
pub use task::{Split, Task};
