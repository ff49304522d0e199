//! How a move action changes the agent's position: a cheap slide over the navigation grid (the
//! default, like Habitat's navmesh `try_step`) or rapier's kinematic character controller.

mod grid_locomotion;
mod plugin;
mod rapier_locomotion;

pub use grid_locomotion::{MoveOutcome, move_on_grid};
pub use plugin::{
    Locomotion, LocomotionMode, LocomotionPlugin, LocomotionSystems, move_agents, reset_agent_poses,
};
pub use rapier_locomotion::RapierLocomotion;
