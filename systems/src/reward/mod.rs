//! The VXN reward, the same for every task: success, progress, slack and exploration terms.

mod plugin;
mod step_reward;

pub use plugin::{
    RewardPlugin, RewardSystems, compute_rewards, mark_visited_voxels, reset_visited_voxels,
};
pub use step_reward::{RewardInputs, step_reward};
