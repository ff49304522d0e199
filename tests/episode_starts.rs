//! When is an episode new? Observe renders goal images and hears goal sounds for new episodes, and
//! Act tells the policy to forget a slot's last episode when its episode is new. Both ask
//! `ActiveEpisode::is_new` from their own stage of the step; this test pins down that each gets
//! the same, independently checked answer: the episode has completed no action yet (its
//! `EpisodeProgress::steps`, which locomotion counts in Move, is still 0).

mod support;

use bevy_ecs::prelude::*;
use vxn_components::{EpisodeProgress, Task};
use vxn_systems::episodes::ActiveEpisode;
use vxn_systems::{Plugin, SimulationApp, StepClock, StepSet};

/// How many slots each stage saw as new, and whether any disagreed with the progress count.
#[derive(Resource, Default)]
struct NewEpisodeCounts {
    seen_new_in_act: u64,
    seen_new_in_observe: u64,
    disagreements: Vec<String>,
}

struct CheckNewEpisodes;

impl Plugin for CheckNewEpisodes {
    fn build(self, app: &mut SimulationApp) {
        app.world.init_resource::<NewEpisodeCounts>();
        app.add_systems(StepSet::Act, check_in_act)
            .add_systems(StepSet::Observe, check_in_observe);
    }
}

fn check(
    stage: StepSet,
    clock: &StepClock,
    counts: &mut NewEpisodeCounts,
    slots: &Query<(&ActiveEpisode, &EpisodeProgress)>,
) -> u64 {
    let mut new = 0;
    for (active, progress) in slots {
        let truth = active.current.is_some() && progress.steps == 0;
        if active.is_new(clock, stage) != truth {
            counts.disagreements.push(format!(
                "step {} in {}: is_new says {}, the episode has taken {} actions",
                clock.step,
                stage.name(),
                !truth,
                progress.steps
            ));
        }
        if active.current.is_some() {
            assert_eq!(
                active.actions_taken(clock, stage),
                u64::from(progress.steps),
                "step {} in {}",
                clock.step,
                stage.name()
            );
        }
        new += u64::from(truth);
    }
    new
}

fn check_in_act(
    clock: Res<StepClock>,
    mut counts: ResMut<NewEpisodeCounts>,
    slots: Query<(&ActiveEpisode, &EpisodeProgress)>,
) {
    counts.seen_new_in_act += check(StepSet::Act, &clock, &mut counts, &slots);
}

fn check_in_observe(
    clock: Res<StepClock>,
    mut counts: ResMut<NewEpisodeCounts>,
    slots: Query<(&ActiveEpisode, &EpisodeProgress)>,
) {
    counts.seen_new_in_observe += check(StepSet::Observe, &clock, &mut counts, &slots);
}

#[test]
fn act_and_observe_agree_on_which_episodes_are_new() {
    let mut scenario = support::small_scenario(4);
    // Short episodes, so that slots start many episodes in the steps tested.
    scenario.rules.max_steps = 3;
    let mut engine = support::random_engine_on_training_episodes(&scenario, &Task::ALL, 16)
        .plugin(CheckNewEpisodes)
        .build()
        .unwrap();
    for _ in 0..20 {
        engine.step().unwrap();
    }
    let counts = engine.app.world.resource::<NewEpisodeCounts>();
    assert!(
        counts.disagreements.is_empty(),
        "{:#?}",
        counts.disagreements
    );
    // Every episode is new once in Observe (the step it starts) and once in Act (its first
    // action); the last step's new episodes have not acted yet.
    assert!(counts.seen_new_in_act > 16, "{}", counts.seen_new_in_act);
    assert!(counts.seen_new_in_observe >= counts.seen_new_in_act);
}
