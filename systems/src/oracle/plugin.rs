use bevy_ecs::prelude::*;
use glam::Vec2;
use vxn_components::{
    AgentBody, AgentPose, GoalDistance, OracleHint, SUB_VIEW_COUNT, SUB_VIEW_SPACING_RADIANS,
    forward_of,
};

use crate::episodes::ActiveEpisode;
use crate::locomotion::Locomotion;
use crate::navigation::NavigationLibrary;
use crate::{Plugin, SimulationApp, StepSet};

/// Whether the policy needs [`OracleHint`]s computed each step.
#[derive(Resource, Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct OracleHintsWanted(pub bool);

/// The systems of the oracle domain.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum OracleSystems {
    /// Distances after each possible move, for the oracle.
    Hints,
}

/// Computes the oracle's hints (Observe) when [`OracleHintsWanted`] asks for them.
pub struct OraclePlugin;

impl Plugin for OraclePlugin {
    fn build(self, app: &mut SimulationApp) {
        app.world.init_resource::<OracleHintsWanted>();
        app.add_systems(
            StepSet::Observe,
            compute_oracle_hints.in_set(OracleSystems::Hints),
        );
    }
}

/// Reads poses, goal fields and the locomotion; writes [`OracleHint`] for every active slot. Runs in
/// Observe, after Reset, so that hints describe the episode the policy acts in next.
pub fn compute_oracle_hints(
    wanted: Res<OracleHintsWanted>,
    navigation: Res<NavigationLibrary>,
    locomotion: Res<Locomotion>,
    body: Res<AgentBody>,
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
