use bevy_ecs::prelude::*;
use vxn_components::{
    AgentPose, EpisodeProgress, GoalDistance, RewardWeights, StepReward, TaskRules, VisitedVoxels,
};

use super::{RewardInputs, step_reward};
use crate::episodes::{ActiveEpisode, EpisodeSystems};
use crate::geometry::voxel_of;
use crate::{Plugin, SimulationApp, StepClock, StepSet};

/// The systems of the reward domain, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RewardSystems {
    /// Marks exploration voxels entered (Measure).
    Voxels,
    /// Computes the four built-in terms and their total (Reward). Extra terms added by plugins run
    /// after this set and add to [`StepReward::total`].
    Terms,
    /// Starts the visited voxels of new episodes at their start voxel (Reset).
    Reset,
}

/// The paper's reward: success, progress, slack and exploration terms with configurable weights.
pub struct RewardPlugin;

impl Plugin for RewardPlugin {
    fn build(self, app: &mut SimulationApp) {
        // The start voxel is that of the episode the slot just got.
        app.configure_sets(RewardSystems::Reset.after(EpisodeSystems::Reset))
            .add_systems(
                StepSet::Measure,
                mark_visited_voxels.in_set(RewardSystems::Voxels),
            )
            .add_systems(
                StepSet::Reward,
                compute_rewards.in_set(RewardSystems::Terms),
            )
            .add_systems(
                StepSet::Reset,
                reset_visited_voxels.in_set(RewardSystems::Reset),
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

/// Reads the episodes that began in this step's Reset; writes their [`VisitedVoxels`]: only the
/// start voxel visited, and no new voxel entered. Runs in Reset, after [`EpisodeSystems::Reset`]
/// has handed out the new episodes. The ended episode's last reward stays readable until the next
/// step's Reward.
pub fn reset_visited_voxels(
    weights: Res<RewardWeights>,
    clock: Res<StepClock>,
    mut agents: Query<(&ActiveEpisode, &mut VisitedVoxels)>,
) {
    agents.par_iter_mut().for_each(|(active, mut visited)| {
        let Some(prepared) = active.new_episode(&clock, StepSet::Reset) else {
            return;
        };
        visited.voxels.clear();
        visited.voxels.push(voxel_of(
            prepared.episode.start_position,
            weights.voxel_size,
        ));
        visited.entered_new = false;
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
