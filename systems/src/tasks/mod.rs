//! Task episodes: route instructions and their vocabulary, goal pools and episode sampling for the
//! four VXN tasks, object-goal view points, and the check of loaded episodes. Pure functions of a
//! scene and its navigation grid; the ECS systems that reset episodes are built on top.

mod episode_goal;
mod goal_pool;
mod object_goal;
mod path_geometry;
mod route_instruction;
mod sampling_config;
mod task_sampler;
mod vocabulary;

#[cfg(test)]
mod test_scenes;

pub use episode_goal::{EpisodeError, goal_field, shortest_route, validate_episode};
pub use goal_pool::GoalPool;
pub use object_goal::object_goal_instances;
pub use path_geometry::{ClosestApproach, closest_approach, path_length, turn_angle, yaw_facing};
pub use route_instruction::{
    InstructionConfig, RoomVisit, RouteInstruction, RouteTurn, TurnDirection, describe_route,
    room_visits,
};
pub use sampling_config::{DistanceRange, EpisodeSamplingConfig};
pub use task_sampler::{
    SampledEpisode, SamplingError, SamplingScene, TaskSampler, background_sound, object_sound,
};
pub use vocabulary::{Vocabulary, join_tokens, tokenize};
