use bevy_ecs::prelude::*;
use glam::Vec2;
use vxn_components::{AgentPose, EpisodeProgress, GoalDistance, SceneId, TaskRules};

use super::NavigationGrid;
use crate::episodes::{ActiveEpisode, EpisodeSystems};
use crate::{Plugin, SimulationApp, StepClock, StepSet};

/// One navigation grid per scene of the scene library, indexed by [`SceneId`].
#[derive(Resource, Debug, Default)]
pub struct NavigationLibrary {
    pub grids: Vec<NavigationGrid>,
}

impl NavigationLibrary {
    pub fn grid(&self, scene: SceneId) -> &NavigationGrid {
        &self.grids[scene as usize]
    }

    pub fn memory_bytes(&self) -> usize {
        self.grids.iter().map(NavigationGrid::memory_bytes).sum()
    }
}

/// The systems of the navigation domain.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NavigationSystems {
    /// Geodesic distance to the goal at the new pose.
    MeasureGoalDistance,
    /// Puts the goal distance, the oracle-success flag and the trajectory of new episodes at their
    /// start (Reset).
    Reset,
}

/// Measures geodesic distances to goals (Measure) and sets them for new episodes (Reset).
pub struct NavigationPlugin;

impl Plugin for NavigationPlugin {
    fn build(self, app: &mut SimulationApp) {
        // A new episode's start distance needs the goal field of the episode the slot just got.
        app.configure_sets(NavigationSystems::Reset.after(EpisodeSystems::Reset))
            .add_systems(
                StepSet::Measure,
                measure_goal_distance.in_set(NavigationSystems::MeasureGoalDistance),
            )
            .add_systems(
                StepSet::Reset,
                reset_goal_distance.in_set(NavigationSystems::Reset),
            );
    }
}

/// Reads the pose after this step's move and the episode's goal field; writes [`GoalDistance`]
/// (keeping the previous value), the oracle-success flag and, for episodes scored by path fidelity,
/// the trajectory. Runs in Measure, after Move has changed poses and before Reward uses the distances.
pub fn measure_goal_distance(
    navigation: Res<NavigationLibrary>,
    rules: Res<TaskRules>,
    mut agents: Query<(
        &ActiveEpisode,
        &AgentPose,
        &mut GoalDistance,
        &mut EpisodeProgress,
    )>,
) {
    agents
        .par_iter_mut()
        .for_each(|(active, pose, mut distance, mut progress)| {
            let Some(prepared) = &active.current else {
                return;
            };
            let grid = navigation.grid(prepared.episode.scene);
            let point = Vec2::new(pose.position.x, pose.position.z);
            // Moves never leave the navigable island, so the lookup succeeds; should it not, the last
            // finite distance is kept so that no inf or NaN reaches a reward or metric.
            let current = prepared
                .goal_field
                .distance(grid, point)
                .unwrap_or(distance.current);
            *distance = GoalDistance {
                current,
                previous: distance.current,
            };
            progress.reached_goal |= current <= rules.success_distance;
            if prepared.has_reference_path() {
                progress.trajectory.push(pose.position);
            }
        });
}

/// Reads the episodes that began in this step's Reset and their goal fields; writes their
/// [`GoalDistance`] (current and previous both the start distance) and the parts of
/// [`EpisodeProgress`] that [`measure_goal_distance`] keeps: the oracle-success flag and, for
/// episodes scored by path fidelity, the trajectory, which starts at the start position. Runs in
/// Reset, after [`EpisodeSystems::Reset`] has handed out the new episodes and before Observe.
pub fn reset_goal_distance(
    navigation: Res<NavigationLibrary>,
    rules: Res<TaskRules>,
    clock: Res<StepClock>,
    mut agents: Query<(&ActiveEpisode, &mut GoalDistance, &mut EpisodeProgress)>,
) {
    agents
        .par_iter_mut()
        .for_each(|(active, mut distance, mut progress)| {
            let Some(prepared) = active.new_episode(&clock, StepSet::Reset) else {
                return;
            };
            let episode = &prepared.episode;
            let start = episode.start_position;
            // The sampled or checked start lies on the goal field's island; should the lookup
            // fail, the episode's own geodesic distance stands in.
            let start_distance = prepared
                .goal_field
                .distance(navigation.grid(episode.scene), Vec2::new(start.x, start.z))
                .unwrap_or(episode.geodesic_distance);
            *distance = GoalDistance {
                current: start_distance,
                previous: start_distance,
            };
            progress.reached_goal = start_distance <= rules.success_distance;
            progress.trajectory.clear();
            if prepared.has_reference_path() {
                progress.trajectory.push(start);
            }
        });
}
