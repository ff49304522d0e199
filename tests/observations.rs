//! The observation plugins' glue: every slot's panorama is its camera at body height and heading,
//! and an image-goal episode's goal image is sub-view 0 taken at the goal pose; every slot hears
//! its episode's sounding object from where it stands, and an audio-goal episode's goal sound is
//! its first observation. The final observations of ended episodes are what the slot saw and
//! heard at the pose its episode ended at.

mod support;

use std::sync::Arc;

use bevy_ecs::prelude::*;
use vxn_agents::{AgentResult, Policy, PolicyBatch, PolicyKind};
use vxn_components::{
    Action, AgentBody, AgentPose, ChosenAction, EpisodeOutcome, EpisodeSlot, SUB_VIEW_COUNT,
    TargetDescription, Task,
};
use vxn_engine::policy_choice::PolicyChoice;
use vxn_engine::scenario::Scenario;
use vxn_engine::simulation::{Engine, FinalObservations};
use vxn_systems::acoustics::{
    AudioConfig, AudioObservations, AudioObserver, AudioWorld, EndedAudioObservations,
    ListenerState, emitter_position,
};
use vxn_systems::episodes::{ActiveEpisode, PreparedEpisode};
use vxn_systems::render::{
    EndedVisualObservations, ObservationRenderer, PanoramaCamera, RenderConfig, RenderWorld,
    SensorNoise, VisualObservations, render_view,
};
use vxn_systems::scene::SceneLibrary;
use vxn_systems::{Plugin, SimulationApp, StepSet};

#[test]
fn panoramas_and_goal_images_are_taken_from_the_slots_poses() {
    let mut scenario = support::small_scenario(4);
    scenario.render = Some(RenderConfig {
        rgb_resolution: 8,
        depth_resolution: 8,
        ..RenderConfig::default()
    });
    let mut engine =
        support::random_engine_on_training_episodes(&scenario, &[Task::ImageGoal, Task::Vln], 4)
            .build()
            .unwrap();
    let camera_height = AgentBody::default().camera_height;
    let mut checked_goal_images = 0;
    for step in 0..6u64 {
        engine.step().unwrap();
        let world = &mut engine.app.world;
        let mut query = world.query::<(&EpisodeSlot, &ActiveEpisode, &AgentPose)>();
        let render = world.resource::<RenderWorld>();
        let observations = world.resource::<VisualObservations>();
        for (slot, active, pose) in query.iter(world) {
            let prepared = active.current.as_ref().unwrap();
            let scene = prepared.episode.scene;
            let ObservationRenderer::Cpu(raycasters) = &render.renderer else {
                panic!("the default backend is the CPU")
            };
            let raycaster = &raycasters[scene as usize];
            let camera = PanoramaCamera {
                scene,
                position: pose.position + glam::Vec3::Y * camera_height,
                yaw: pose.yaw,
            };
            for sub_view in [0, 5, 11] {
                let view = render_view(raycaster, &camera, sub_view, &render.config, step, slot.0);
                assert_eq!(
                    observations.panoramas.rgb_view(slot.0 as usize, sub_view),
                    &view.rgb[..]
                );
                assert_eq!(
                    observations.panoramas.depth_view(slot.0 as usize, sub_view),
                    &view.depth[..]
                );
            }
            if let TargetDescription::Image { position, yaw } = prepared.episode.target {
                let goal_camera = PanoramaCamera {
                    scene,
                    position: position + glam::Vec3::Y * camera_height,
                    yaw,
                };
                let started = active.started_at_step;
                let view = render_view(raycaster, &goal_camera, 0, &render.config, started, slot.0);
                assert_eq!(observations.goal_image(slot.0 as usize), &view.rgb[..]);
                checked_goal_images += 1;
            }
        }
    }
    assert!(checked_goal_images > 0);
}

/// A small audio setting that computes quickly in the dev profile.
fn quick_audio(background: &str) -> AudioConfig {
    let mut config = AudioConfig {
        background: background.to_owned(),
        ..AudioConfig::default()
    };
    config.acoustics.ray_count = 200;
    config.acoustics.image_source_order = 1;
    config.acoustics.image_source_search_rays = 200;
    config.acoustics.max_duration_seconds = 0.3;
    config.listening.response_block_points = 2;
    config
}

#[test]
fn slots_hear_their_episodes_sounding_objects_where_they_stand() {
    let mut scenario = support::small_scenario(4);
    scenario.audio = Some(quick_audio("silent"));
    let slots = 6;
    let mut engine = support::random_engine_on_training_episodes(
        &scenario,
        &[Task::AudioGoal, Task::ObjectGoal],
        slots,
    )
    .build()
    .unwrap();
    let (mut checked_goal_sounds, mut checked_silences) = (0, 0);
    for step in 0..5u64 {
        engine.step().unwrap();
        let world = &mut engine.app.world;
        let mut query = world.query::<(&EpisodeSlot, &ActiveEpisode, &AgentPose)>();
        let scenes = &world.resource::<SceneLibrary>().scenes;
        let audio = world.resource::<AudioWorld>();
        let observations = world.resource::<AudioObservations>();
        assert_eq!(observations.observation_len, 12 * 65 * 26 * 2);
        assert_eq!(
            observations.spectrograms.len(),
            slots * observations.observation_len
        );
        for (slot, active, pose) in query.iter(world) {
            let slot = slot.0 as usize;
            let prepared = active.current.as_ref().unwrap();
            let episode = &prepared.episode;
            let observation = observations.observation(slot);
            if episode.task != Task::AudioGoal {
                // The background is silent: only audio-goal targets sound.
                assert!(observation.iter().all(|&value| value == 0.0));
                assert!(observations.listener(slot).is_none());
                checked_silences += 1;
                continue;
            }
            let object = &scenes[episode.scene as usize].objects[episode.sound.instance as usize];
            let expected = ListenerState {
                scene: episode.scene as usize,
                source: emitter_position(object),
                sound: episode.sound.sound,
                position: pose.position,
                yaw: pose.yaw,
                step: step - active.started_at_step,
            };
            assert_eq!(observations.listener(slot), Some(&expected));
            // The observation is the observer's own for that listener.
            let mut alone = AudioObserver::new(
                quick_audio("silent").acoustics,
                quick_audio("silent").listening,
            )
            .unwrap();
            let mut heard = vec![0.0; observations.observation_len];
            alone
                .observe(audio.scenes(), audio.sounds(), &[expected], &mut heard)
                .unwrap();
            assert_eq!(observation, &heard[..]);
            assert!(observation.iter().any(|&value| value > 0.0));
            if active.started_at_step == step {
                assert_eq!(observations.goal_sound(slot), observation);
                checked_goal_sounds += 1;
            }
        }
    }
    assert!(checked_goal_sounds > 0 && checked_silences > 0);
}

/// A scenario of a few small houses with cheap sensors, 8² RGB-D and quick audio in which only
/// audio-goal targets sound, whose episodes last at most `max_steps` actions.
fn final_observation_scenario(max_steps: u32, noise: Option<SensorNoise>) -> Scenario {
    let mut scenario = support::small_scenario(4);
    scenario.render = Some(RenderConfig {
        rgb_resolution: 8,
        depth_resolution: 8,
        noise,
        ..RenderConfig::default()
    });
    scenario.audio = Some(quick_audio("silent"));
    scenario.rules.max_steps = max_steps;
    scenario
}

/// The observation buffers of every slot, copied: `(rgb, depth, audio)`.
fn copied_observations(engine: &Engine) -> (Vec<u8>, Vec<f32>, Vec<f32>) {
    let buffers = engine.observation_buffers();
    (
        buffers.rgb.unwrap().to_vec(),
        buffers.depth.unwrap().to_vec(),
        buffers.audio.unwrap().to_vec(),
    )
}

/// Row `row` of a buffer of `rows` equal rows.
fn row<T>(buffer: &[T], rows: usize, row: usize) -> &[T] {
    let length = buffer.len() / rows;
    &buffer[row * length..(row + 1) * length]
}

/// The slots whose episodes ended in the step just taken, in slot order.
fn ended_slots(engine: &mut Engine) -> Vec<u32> {
    let outcomes = engine.slot_outcomes();
    (0..outcomes.len() as u32)
        .filter(|&slot| outcomes[slot as usize].1.ended)
        .collect()
}

#[test]
fn an_episode_ended_by_stop_finally_observes_what_it_saw_when_it_stopped() {
    // The oracle walks to the goal and stops there; a stop does not move, and the one-second
    // synthesised sounds are one window long, so the final observation is the last one seen.
    let scenario = final_observation_scenario(200, None);
    let slots = 2;
    let mut engine = Engine::from_scenario(&scenario)
        .slots(slots as u32)
        .tasks(&[Task::AudioGoal, Task::ObjectGoal])
        .policy(PolicyChoice::Builtin(PolicyKind::Oracle))
        .final_observations(true)
        .build()
        .unwrap();
    engine.step().unwrap();
    let (mut stops, mut sounding_stops) = (0, 0);
    for _ in 0..300 {
        let (seen_rgb, seen_depth, seen_audio) = copied_observations(&engine);
        engine.step().unwrap();
        let ended = ended_slots(&mut engine);
        let world = &mut engine.app.world;
        let actions: Vec<(u32, ChosenAction)> = world
            .query::<(&EpisodeSlot, &ChosenAction)>()
            .iter(world)
            .map(|(slot, action)| (slot.0, *action))
            .collect();
        let finals = engine.final_observations();
        assert_eq!(finals.slots, &ended[..]);
        for (final_row, &slot) in finals.slots.iter().enumerate() {
            let stopped = actions
                .iter()
                .any(|(acting, action)| *acting == slot && action.0.is_stop());
            if !stopped {
                continue;
            }
            let (ended_count, slot) = (finals.slots.len(), slot as usize);
            assert_eq!(
                row(finals.rgb.unwrap(), ended_count, final_row),
                row(&seen_rgb, slots, slot)
            );
            assert_eq!(
                row(finals.depth.unwrap(), ended_count, final_row),
                row(&seen_depth, slots, slot)
            );
            let heard = row(finals.audio.unwrap(), ended_count, final_row);
            assert_eq!(heard, row(&seen_audio, slots, slot));
            stops += 1;
            sounding_stops += usize::from(heard.iter().any(|&value| value > 0.0));
        }
        if stops >= 3 && sounding_stops >= 1 {
            return;
        }
    }
    panic!("only {stops} episodes stopped ({sounding_stops} sounding) in 300 steps");
}

/// What a slot's episode was when it ended, recorded in ObserveEnded: the slot, its pose and its
/// episode with the step it started in.
#[derive(Resource, Default)]
struct RecordedEnds(Vec<(u32, AgentPose, Arc<PreparedEpisode>, u64)>);

/// Records every ended episode's final pose in [`RecordedEnds`], the witness the final
/// observations are checked against.
struct RecordEnds;

impl Plugin for RecordEnds {
    fn build(self, app: &mut SimulationApp) {
        app.world.init_resource::<RecordedEnds>();
        app.add_systems(StepSet::ObserveEnded, record_ends);
    }
}

fn record_ends(
    mut recorded: ResMut<RecordedEnds>,
    slots: Query<(&EpisodeSlot, &AgentPose, &ActiveEpisode, &EpisodeOutcome)>,
) {
    recorded.0.clear();
    for (slot, pose, active, outcome) in &slots {
        if let (true, Some(episode)) = (outcome.ended, &active.current) {
            recorded
                .0
                .push((slot.0, *pose, episode.clone(), active.started_at_step));
        }
    }
    recorded.0.sort_by_key(|(slot, ..)| *slot);
}

/// Slot 1 stops at every action, so its episodes end apart from the others' and its final
/// observation is the first row of most steps; the other slots walk through the twelve moves
/// until they run out of steps.
#[derive(Default)]
struct StopsInSlotOne {
    moves: u8,
}

impl Policy for StopsInSlotOne {
    fn name(&self) -> &'static str {
        "stops-in-slot-one"
    }

    fn act(&mut self, _: &PolicyBatch, actions: &mut [Action]) -> AgentResult<()> {
        self.moves = (self.moves + 1) % SUB_VIEW_COUNT as u8;
        for (slot, action) in actions.iter_mut().enumerate() {
            *action = match slot {
                1 => Action::STOP,
                _ => Action::toward(usize::from(self.moves)),
            };
        }
        Ok(())
    }
}

#[test]
fn an_episode_out_of_steps_finally_observes_its_last_pose_not_its_successor() {
    let noise = SensorNoise {
        seed: 5,
        rgb_stddev: 3.0,
        depth_stddev: 0.01,
    };
    check_final_observations_against_fresh_ones(Some(noise));
}

/// Without noise, the slot that stops reuses the panorama it stopped on while the others are
/// rendered: rows of both kinds must match a fresh render.
#[test]
fn reused_and_rendered_final_panoramas_both_match_a_fresh_render() {
    check_final_observations_against_fresh_ones(None);
}

/// Steps [`StopsInSlotOne`] on 3-step audio-goal episodes and checks every final observation
/// against a render and a hearing of its own at the pose the episode ended at.
fn check_final_observations_against_fresh_ones(noise: Option<SensorNoise>) {
    let mut scenario = final_observation_scenario(3, noise);
    // Quarter-second windows: each step of an episode hears the next window of its sound.
    let listening = &mut scenario.audio.as_mut().unwrap().listening;
    listening.spectrogram.duration_seconds = 0.25;
    let listening = listening.clone();
    let slots = 4;
    let mut engine = Engine::from_scenario(&scenario)
        .slots(slots as u32)
        .tasks(&[Task::AudioGoal])
        .built_policy(Box::new(StopsInSlotOne::default()))
        .final_observations(true)
        .plugin(RecordEnds)
        .build()
        .unwrap();
    let camera_height = AgentBody::default().camera_height;
    let (mut checked, mut checked_against_successor, mut checked_in_another_row) = (0, 0, 0);
    for step in 0..8u64 {
        engine.step().unwrap();
        let ended = ended_slots(&mut engine);
        let mut poses = engine.app.world.query::<(&EpisodeSlot, &AgentPose)>();
        let mut starts = vec![AgentPose::default(); slots];
        for (slot, pose) in poses.iter(&engine.app.world) {
            starts[slot.0 as usize] = *pose;
        }
        let world = &engine.app.world;
        let recorded = &world.resource::<RecordedEnds>().0;
        let finals = engine.final_observations();
        assert_eq!(finals.slots, &ended[..]);
        assert_eq!(recorded.len(), ended.len());
        let ObservationRenderer::Cpu(raycasters) = &world.resource::<RenderWorld>().renderer else {
            panic!("the default backend is the CPU")
        };
        let config = &world.resource::<RenderWorld>().config;
        let audio = world.resource::<AudioWorld>();
        let scenes = &world.resource::<SceneLibrary>().scenes;
        let observations = engine.observation_buffers();
        let count = finals.slots.len();
        for (final_row, (slot, pose, prepared, started)) in recorded.iter().enumerate() {
            let episode = &prepared.episode;
            let camera = PanoramaCamera {
                scene: episode.scene,
                position: pose.position + glam::Vec3::Y * camera_height,
                yaw: pose.yaw,
            };
            let rgb = row(finals.rgb.unwrap(), count, final_row);
            let depth = row(finals.depth.unwrap(), count, final_row);
            for sub_view in 0..SUB_VIEW_COUNT {
                let view = render_view(
                    &raycasters[episode.scene as usize],
                    &camera,
                    sub_view,
                    config,
                    step,
                    *slot,
                );
                assert_eq!(row(rgb, SUB_VIEW_COUNT, sub_view), &view.rgb[..]);
                assert_eq!(row(depth, SUB_VIEW_COUNT, sub_view), &view.depth[..]);
            }
            let object = &scenes[episode.scene as usize].objects[episode.sound.instance as usize];
            let listener = ListenerState {
                scene: episode.scene as usize,
                source: emitter_position(object),
                sound: episode.sound.sound,
                position: pose.position,
                yaw: pose.yaw,
                step: step - started,
            };
            let mut alone =
                AudioObserver::new(quick_audio("silent").acoustics, listening.clone()).unwrap();
            let heard = row(finals.audio.unwrap(), count, final_row);
            let mut expected = vec![0.0; heard.len()];
            alone
                .observe(audio.scenes(), audio.sounds(), &[listener], &mut expected)
                .unwrap();
            assert_eq!(heard, &expected[..]);
            checked += 1;
            // Sensor noise follows the slot, not the row.
            checked_in_another_row += usize::from(final_row != *slot as usize);
            // Observe rendered the next episode's first observation for the same slot.
            let slot = *slot as usize;
            let successor_rgb = row(observations.rgb.unwrap(), slots, slot);
            let successor_audio = row(observations.audio.unwrap(), slots, slot);
            if starts[slot].position != pose.position {
                assert_ne!(rgb, successor_rgb);
                assert_ne!(heard, successor_audio);
                checked_against_successor += 1;
            }
        }
    }
    assert!(checked >= slots, "{checked}");
    assert!(
        checked_against_successor > 0 && checked_in_another_row > 0,
        "{checked_against_successor} {checked_in_another_row}"
    );
}

#[test]
fn without_the_flag_no_final_observations_are_made() {
    let scenario = final_observation_scenario(2, None);
    let mut engine = support::random_engine_on_training_episodes(&scenario, &[Task::AudioGoal], 2)
        .build()
        .unwrap();
    let mut ends = 0;
    for _ in 0..5 {
        engine.step().unwrap();
        ends += ended_slots(&mut engine).len();
        let world = &engine.app.world;
        let visual = world.resource::<EndedVisualObservations>();
        assert!(visual.slots.is_empty() && visual.panoramas.rgb().is_empty());
        assert!(visual.panoramas.depth().is_empty());
        let audio = world.resource::<EndedAudioObservations>();
        assert!(audio.slots.is_empty() && audio.spectrograms.is_empty());
        let finals = engine.final_observations();
        assert!(finals.slots.is_empty());
        assert_eq!(finals.rgb, Some(&[][..]));
        assert_eq!(finals.audio, Some(&[][..]));
    }
    assert!(ends > 0);
}

/// The final observations of one step, copied: `(slots, rgb, depth, audio)`.
fn copied_finals(finals: FinalObservations) -> (Vec<u32>, Vec<u8>, Vec<f32>, Vec<f32>) {
    (
        finals.slots.to_vec(),
        finals.rgb.unwrap().to_vec(),
        finals.depth.unwrap().to_vec(),
        finals.audio.unwrap().to_vec(),
    )
}

#[test]
fn final_observations_are_a_function_of_the_scenario() {
    let noise = SensorNoise {
        seed: 9,
        rgb_stddev: 3.0,
        depth_stddev: 0.01,
    };
    let scenario = final_observation_scenario(2, Some(noise));
    let build = || {
        support::random_engine_on_training_episodes(
            &scenario,
            &[Task::AudioGoal, Task::ObjectGoal],
            3,
        )
        .final_observations(true)
        .build()
        .unwrap()
    };
    let (mut first, mut second) = (build(), build());
    let mut ends = 0;
    for _ in 0..5 {
        first.step().unwrap();
        second.step().unwrap();
        let finals = copied_finals(first.final_observations());
        ends += finals.0.len();
        assert_eq!(finals, copied_finals(second.final_observations()));
    }
    assert!(ends > 0);
}
