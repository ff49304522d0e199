//! The observation plugins' glue: every slot's panorama is its camera at body height and heading,
//! and an image-goal episode's goal image is sub-view 0 taken at the goal pose; every slot hears
//! its episode's sounding object from where it stands, and an audio-goal episode's goal sound is
//! its first observation.

mod support;

use vxn_components::{AgentBody, AgentPose, EpisodeSlot, TargetDescription, Task};
use vxn_systems::acoustics::{
    AudioConfig, AudioObservations, AudioObserver, AudioWorld, ListenerState, emitter_position,
};
use vxn_systems::episodes::ActiveEpisode;
use vxn_systems::render::{
    ObservationRenderer, PanoramaCamera, RenderConfig, RenderWorld, VisualObservations, render_view,
};
use vxn_systems::scene::SceneLibrary;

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
