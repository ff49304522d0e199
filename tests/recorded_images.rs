//! `vxn-engine run` with `record_images`: the MCAP recording carries the recorded slots' panoramas
//! every step and the goal images of their image-goal episodes as Foxglove compressed images.

use std::collections::BTreeMap;
use std::path::Path;

use base64::prelude::*;
use vxn_components::SUB_VIEW_COUNT;
use vxn_components::Task;
use vxn_engine::commands::evaluate;
use vxn_engine::recording::{
    CompressedImageMessage, EpisodeEndMessage, EpisodeStartMessage, GOAL_IMAGE_TOPIC,
    STEP_DURATION_NANOSECONDS, panorama_topic, slot_frame,
};
use vxn_engine::scenario::Scenario;

const RGB_RESOLUTION: u32 = 16;
const DEPTH_RESOLUTION: u32 = 8;
const RECORDED_SLOTS: u32 = 2;

/// Six episodes (three image-goal, then three object-goal) in three slots, two of them recorded.
fn scenario() -> Scenario {
    let text = format!(
        r#"
name = "recorded-images"
seed = 5

[world]
train_scenes = 2
val_unseen_scenes = 1

[render]
rgb_resolution = {RGB_RESOLUTION}
depth_resolution = {DEPTH_RESOLUTION}

[run]
parallel_episodes = 3
tasks = ["image_goal", "object_goal"]
splits = ["val_seen"]
episodes_per_task = 3
maps_per_task = 0
record_images = {RECORDED_SLOTS}
"#
    );
    Scenario::parse(&text, Path::new("recorded-images.toml")).expect("the test scenario is valid")
}

/// Decodes an image message into its frame, time (nanoseconds) and picture.
fn decode(message: &mcap::Message) -> (String, u64, image::RgbImage) {
    let schema = message.channel.schema.as_ref().unwrap();
    assert_eq!(schema.name, "foxglove.CompressedImage");
    assert_eq!(schema.encoding, "jsonschema");
    assert_eq!(message.channel.message_encoding, "json");
    let image: CompressedImageMessage = serde_json::from_slice(&message.data).unwrap();
    assert_eq!(image.format, "png");
    let time = image.timestamp.sec * 1_000_000_000 + u64::from(image.timestamp.nsec);
    assert_eq!(time, message.log_time);
    let png = BASE64_STANDARD.decode(&image.data).unwrap();
    let picture = image::load_from_memory_with_format(&png, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8();
    (image.frame_id, time, picture)
}

#[test]
fn recorded_slots_carry_one_panorama_per_step_and_their_goal_images() {
    let output = tempfile::tempdir().unwrap();
    evaluate(&scenario(), output.path()).unwrap();
    let bytes = std::fs::read(output.path().join("episodes.mcap")).unwrap();
    let messages: Vec<mcap::Message> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();

    // The steps each slot had an episode in after Reset: from each start to its end.
    let mut active_steps: BTreeMap<u32, Vec<u64>> = BTreeMap::new();
    let mut expected_goal_images = Vec::new();
    let mut starts = BTreeMap::new();
    for message in &messages {
        match message.channel.topic.as_str() {
            "/episode/start" => {
                let start: EpisodeStartMessage = serde_json::from_slice(&message.data).unwrap();
                if start.task == Task::ImageGoal && start.slot < RECORDED_SLOTS {
                    expected_goal_images.push((slot_frame(start.slot), start.step));
                }
                starts.insert(start.slot, start.step);
            }
            "/episode/end" => {
                let end: EpisodeEndMessage = serde_json::from_slice(&message.data).unwrap();
                let start = starts.remove(&end.slot).unwrap();
                active_steps
                    .entry(end.slot)
                    .or_default()
                    .extend(start..end.step);
            }
            _ => {}
        }
    }
    assert!(starts.is_empty(), "every episode ends");
    assert_eq!(
        expected_goal_images.len(),
        2,
        "slots 0 and 1 start image goals"
    );

    let strip_size = (
        SUB_VIEW_COUNT as u32 * RGB_RESOLUTION,
        RGB_RESOLUTION + DEPTH_RESOLUTION,
    );
    let mut panorama_steps: BTreeMap<u32, Vec<u64>> = BTreeMap::new();
    let mut goal_images = Vec::new();
    for message in &messages {
        let topic = message.channel.topic.as_str();
        if topic == GOAL_IMAGE_TOPIC {
            let (frame, time, picture) = decode(message);
            assert_eq!(picture.dimensions(), (RGB_RESOLUTION, RGB_RESOLUTION));
            goal_images.push((frame, time / STEP_DURATION_NANOSECONDS));
        } else if topic.ends_with("/panorama") {
            let slot = (0..RECORDED_SLOTS)
                .find(|slot| panorama_topic(*slot) == topic)
                .unwrap_or_else(|| panic!("{topic} is not a recorded slot's channel"));
            let (frame, time, picture) = decode(message);
            assert_eq!(frame, slot_frame(slot));
            assert_eq!(picture.dimensions(), strip_size);
            panorama_steps
                .entry(slot)
                .or_default()
                .push(time / STEP_DURATION_NANOSECONDS);
        }
    }
    assert_eq!(goal_images, expected_goal_images);
    active_steps.retain(|slot, _| *slot < RECORDED_SLOTS);
    assert_eq!(panorama_steps.len(), RECORDED_SLOTS as usize);
    assert_eq!(panorama_steps, active_steps);

    let again = tempfile::tempdir().unwrap();
    evaluate(&scenario(), again.path()).unwrap();
    assert_eq!(
        bytes,
        std::fs::read(again.path().join("episodes.mcap")).unwrap(),
        "the same scenario and seed give the same bytes"
    );
}
