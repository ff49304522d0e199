use bevy_ecs::prelude::*;
use vxn_components::{
    AgentPose, EpisodeProgress, GoalDistance, RewardWeights, StepReward, TaskRules, VisitedVoxels,
};

use super::{RewardInputs, step_reward, voxel_of};
use crate::episodes::ActiveEpisode;
use crate::{Plugin, SimulationApp, StepSet};

/// The systems of the reward domain, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RewardSystems {
    /// Marks exploration voxels entered (Measure).
    Voxels,
    /// Computes the four built-in terms and their total (Reward). Extra terms added by plugins run
    /// after this set and add to [`StepReward::total`].
    Terms,
}

/// The paper's reward: success, progress, slack and exploration terms with configurable weights.
pub struct RewardPlugin;

impl Plugin for RewardPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.add_systems(
            StepSet::Measure,
            mark_visited_voxels.in_set(RewardSystems::Voxels),
        )
        .add_systems(
            StepSet::Reward,
            compute_rewards.in_set(RewardSystems::Terms),
        );
    }
}

/// Reads poses after the move; writes [`VisitedVoxels`]. Runs in Measure (after Move).
pub fn mark_visited_voxels(
    weights: Res<RewardWeights>,
    mut agents: Query<(&ActiveEpisode, &AgentPose, &mut VisitedVoxels)>,
) {
    agents
        .par_iter_mut()
        .for_each(|(active, pose, mut visited)| {
            if active.current.is_none() {
                return;
            }
            let voxel = voxel_of(pose.position, weights.voxel_size);
            visited.entered_new = !visited.voxels.contains(&voxel);
            if visited.entered_new {
                visited.voxels.push(voxel);
            }
        });
}

/// Reads [`GoalDistance`], [`EpisodeProgress`] and [`VisitedVoxels`]; writes [`StepReward`]. Runs in
/// Reward, after Measure and before Terminate (which may end the episode this reward belongs to).
pub fn compute_rewards(
    weights: Res<RewardWeights>,
    rules: Res<TaskRules>,
    mut agents: Query<(
        &ActiveEpisode,
        &GoalDistance,
        &EpisodeProgress,
        &VisitedVoxels,
        &mut StepReward,
    )>,
) {
    agents
        .par_iter_mut()
        .for_each(|(active, distance, progress, visited, mut reward)| {
            if active.current.is_none() {
                *reward = StepReward::default();
                return;
            }
            let inputs = RewardInputs {
                previous_distance: distance.previous,
                current_distance: distance.current,
                succeeded: rules.is_success(progress.stopped, distance.current),
                step: progress.steps,
                entered_new_voxel: visited.entered_new,
                visited_voxels: visited.voxels.len(),
            };
            *reward = step_reward(&weights, &inputs);
        });
}
