use bevy_ecs::prelude::*;
use vxn_components::{
    Collisions, EpisodeOutcome, EpisodeProgress, EpisodeSlot, GoalDistance, TaskRules,
};

use super::{MetricsSummary, NDTW_THRESHOLD_METRES, normalized_dtw, spl};
use crate::episodes::{ActiveEpisode, SlotOrder};
use crate::{Plugin, SimulationApp, StepSet};

/// The systems of the metrics domain, in order.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum MetricsSystems {
    /// Decides which episodes end and scores them.
    Score,
    /// Adds the scored episodes to the [`MetricsSummary`].
    Summarize,
}

/// Ends episodes (STOP or the step limit) and scores them: SR, NE, OR, SPL, nDTW, SDTW.
pub struct MetricsPlugin;

impl Plugin for MetricsPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.world.init_resource::<MetricsSummary>();
        app.configure_sets((MetricsSystems::Score, MetricsSystems::Summarize).chain())
            .add_systems(
                StepSet::Terminate,
                score_ended_episodes.in_set(MetricsSystems::Score),
            )
            .add_systems(
                StepSet::Terminate,
                summarize_outcomes.in_set(MetricsSystems::Summarize),
            );
    }
}

/// Reads [`EpisodeProgress`], [`GoalDistance`] and [`Collisions`]; writes [`EpisodeOutcome`] for
/// every slot (`ended` false where the episode goes on). Runs in Terminate, after Reward, so the
/// final reward is already paid, and before Reset replaces ended episodes.
pub fn score_ended_episodes(
    rules: Res<TaskRules>,
    mut agents: Query<(
        &ActiveEpisode,
        &EpisodeProgress,
        &GoalDistance,
        &Collisions,
        &mut EpisodeOutcome,
    )>,
) {
    agents
        .par_iter_mut()
        .for_each(|(active, progress, distance, collisions, mut outcome)| {
            let ended =
                active.current.is_some() && (progress.stopped || progress.steps >= rules.max_steps);
            if !ended {
                outcome.ended = false;
                return;
            }
            let prepared = active.current.as_ref().expect("checked above");
            let success = rules.is_success(progress.stopped, distance.current);
            let ndtw = prepared.has_reference_path().then(|| {
                normalized_dtw(
                    &progress.trajectory,
                    &prepared.reference_points,
                    NDTW_THRESHOLD_METRES,
                )
            });
            *outcome = EpisodeOutcome {
                ended: true,
                success,
                oracle_success: progress.reached_goal,
                navigation_error: distance.current,
                spl: spl(
                    success,
                    prepared.episode.geodesic_distance,
                    progress.path_length,
                ),
                ndtw,
                path_length: progress.path_length,
                steps: progress.steps,
                collisions: collisions.in_episode,
            };
        });
}

/// Reads the outcomes of episodes that ended this step, in slot order; writes [`MetricsSummary`].
/// Runs after [`score_ended_episodes`].
pub fn summarize_outcomes(
    mut summary: ResMut<MetricsSummary>,
    agents: Query<(&ActiveEpisode, &EpisodeOutcome)>,
    mut slot_order: Local<SlotOrder>,
    slots: Query<(Entity, &EpisodeSlot)>,
) {
    for &entity in slot_order.of(slots.iter()) {
        let Ok((active, outcome)) = agents.get(entity) else {
            continue;
        };
        if let (true, Some(prepared)) = (outcome.ended, &active.current) {
            summary.add(prepared.episode.task, prepared.episode.split, outcome);
        }
    }
}
