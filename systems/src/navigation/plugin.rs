use bevy_ecs::prelude::*;
use glam::Vec2;
use vxn_components::{
    AgentPose, EpisodeProgress, GoalDistance, OracleHint, SUB_VIEW_COUNT, SUB_VIEW_SPACING_RADIANS,
    SceneId, TaskRules, forward_of,
};

use super::NavigationGrid;
use crate::episodes::ActiveEpisode;
use crate::locomotion::Locomotion;
use crate::{Plugin, SimulationApp, StepSet};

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

/// Whether the policy needs [`OracleHint`]s computed each step.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OracleHintsWanted(pub bool);

/// The systems of the navigation domain.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NavigationSystems {
    /// Geodesic distance to the goal at the new pose.
    MeasureGoalDistance,
    /// Distances after each possible move, for the oracle.
    OracleHints,
}

/// Measures geodesic distances to goals (Measure) and, when asked, the oracle's hints (Observe).
pub struct NavigationPlugin;

impl Plugin for NavigationPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.world.init_resource::<OracleHintsWanted>();
        app.add_systems(
            StepSet::Measure,
            measure_goal_distance.in_set(NavigationSystems::MeasureGoalDistance),
        )
        .add_systems(
            StepSet::Observe,
            compute_oracle_hints.in_set(NavigationSystems::OracleHints),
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

/// Reads poses, goal fields and the locomotion; writes [`OracleHint`] for every active slot. Runs in
/// Observe, after Reset, so that hints describe the episode the policy acts in next.
pub fn compute_oracle_hints(
    wanted: Res<OracleHintsWanted>,
    navigation: Res<NavigationLibrary>,
    locomotion: Res<Locomotion>,
    body: Res<vxn_components::AgentBody>,
    mut agents: Query<(&ActiveEpisode, &AgentPose, &GoalDistance, &mut OracleHint)>,
) {
    if !wanted.0 {
        return;
    }
    agents
        .par_iter_mut()
        .for_each(|(active, pose, distance, mut hint)| {
            let Some(prepared) = &active.current else {
                return;
            };
            let scene = prepared.episode.scene;
            let grid = navigation.grid(scene);
            let from = Vec2::new(pose.position.x, pose.position.z);
            hint.distance_now = distance.current;
            let distance_at = |point: Vec2| {
                prepared
                    .goal_field
                    .distance(grid, point)
                    .unwrap_or(f32::MAX)
            };
            let step = |from: Vec2, yaw: f32| {
                locomotion
                    .move_agent(scene, grid, from, forward_of(yaw), body.step_length)
                    .position
            };
            for first in 0..SUB_VIEW_COUNT {
                let yaw = pose.yaw_after(first);
                let after_first = step(from, yaw);
                hint.distance_after_move[first] = distance_at(after_first);
                // A second move turns relative to the heading the first one left.
                hint.distance_after_two_moves[first] = (0..SUB_VIEW_COUNT)
                    .map(|second| {
                        distance_at(step(
                            after_first,
                            yaw + second as f32 * SUB_VIEW_SPACING_RADIANS,
                        ))
                    })
                    .fold(f32::MAX, f32::min);
            }
        });
}
