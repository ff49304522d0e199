use bevy_ecs::prelude::*;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};
use vxn_components::{
    AgentBody, AgentPose, ChosenAction, Collisions, EpisodeProgress, SceneId, forward_of,
};

use super::{MoveOutcome, RapierLocomotion, move_on_grid};
use crate::episodes::{ActiveEpisode, EpisodeSystems};
use crate::navigation::{NavigationGrid, NavigationLibrary, NavigationSystems};
use crate::{Plugin, SimulationApp, StepClock, StepSet};

/// How moves are resolved against the scene.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LocomotionMode {
    /// Move on the navigation grid and slide along its boundary (fast; the default).
    #[default]
    Grid,
    /// rapier3d's kinematic character controller against the scene's triangle colliders.
    Rapier,
}

/// The locomotion in use, with what it needs per scene.
#[derive(Resource)]
pub enum Locomotion {
    Grid,
    /// One rapier world per scene, indexed by [`SceneId`].
    Rapier(Vec<RapierLocomotion>),
}

impl Locomotion {
    /// Moves from `from` by `distance` along the unit vector `direction` in scene `scene`.
    pub fn move_agent(
        &self,
        scene: SceneId,
        grid: &NavigationGrid,
        from: Vec2,
        direction: Vec2,
        distance: f32,
    ) -> MoveOutcome {
        match self {
            Locomotion::Grid => move_on_grid(grid, from, direction, distance),
            Locomotion::Rapier(worlds) => {
                worlds[scene as usize].move_agent(from, direction, distance)
            }
        }
    }
}

/// The systems of the locomotion domain.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum LocomotionSystems {
    /// Applies every slot's chosen action.
    Move,
    /// Puts the agents of new episodes at their start (Reset).
    Reset,
}

/// Turns and moves agents (Move) and places them at the start of new episodes (Reset).
pub struct LocomotionPlugin;

impl Plugin for LocomotionPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.configure_sets(
            LocomotionSystems::Reset
                // The start pose is that of the episode the slot just got.
                .after(EpisodeSystems::Reset)
                // Both reset parts of EpisodeProgress (this one the move counts, navigation the
                // goal flag and trajectory), so they are ordered, as Move comes before Measure.
                .before(NavigationSystems::Reset),
        )
        .add_systems(StepSet::Move, move_agents.in_set(LocomotionSystems::Move))
        .add_systems(
            StepSet::Reset,
            reset_agent_poses.in_set(LocomotionSystems::Reset),
        );
    }
}

/// Reads [`ChosenAction`]; writes [`AgentPose`], [`Collisions`] and the step count, path length and
/// STOP flag of [`EpisodeProgress`]. Runs in Move, after Act chose the actions and before Measure
/// looks at the new poses. A move turns to its sub-view and advances one step length, sliding along
/// obstacles; STOP only ends the episode (in Terminate).
pub fn move_agents(
    navigation: Res<NavigationLibrary>,
    locomotion: Res<Locomotion>,
    body: Res<AgentBody>,
    mut agents: Query<(
        &ActiveEpisode,
        &ChosenAction,
        &mut AgentPose,
        &mut Collisions,
        &mut EpisodeProgress,
    )>,
) {
    agents
        .par_iter_mut()
        .for_each(|(active, action, mut pose, mut collisions, mut progress)| {
            let Some(prepared) = &active.current else {
                return;
            };
            progress.steps += 1;
            collisions.this_step = false;
            let Some(sub_view) = action.0.sub_view() else {
                progress.stopped = true;
                return;
            };
            pose.turn(sub_view);
            let scene = prepared.episode.scene;
            let from = Vec2::new(pose.position.x, pose.position.z);
            let outcome = locomotion.move_agent(
                scene,
                navigation.grid(scene),
                from,
                forward_of(pose.yaw),
                body.step_length,
            );
            progress.path_length += from.distance(outcome.position);
            pose.position = Vec3::new(outcome.position.x, pose.position.y, outcome.position.y);
            if outcome.collided {
                collisions.this_step = true;
                collisions.in_episode += 1;
            }
        });
}

/// Reads the episodes that began in this step's Reset; writes their [`AgentPose`] (the start
/// pose), the episode's collision count in [`Collisions`] and the parts of [`EpisodeProgress`] that
/// [`move_agents`] keeps: step count, path length and STOP flag. Runs in Reset, after
/// [`EpisodeSystems::Reset`] has handed out the new episodes and before Observe looks at them. The
/// ended episode's last collision flag stays readable until the next step's Move.
pub fn reset_agent_poses(
    clock: Res<StepClock>,
    mut agents: Query<(
        &ActiveEpisode,
        &mut AgentPose,
        &mut Collisions,
        &mut EpisodeProgress,
    )>,
) {
    agents
        .par_iter_mut()
        .for_each(|(active, mut pose, mut collisions, mut progress)| {
            let Some(prepared) = active.new_episode(&clock, StepSet::Reset) else {
                return;
            };
            *pose =
                AgentPose::at_start(prepared.episode.start_position, prepared.episode.start_yaw);
            collisions.in_episode = 0;
            progress.steps = 0;
            progress.path_length = 0.0;
            progress.stopped = false;
        });
}
