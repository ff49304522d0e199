use std::path::Path;

use base64::prelude::*;
use glam::Vec3;
use image::RgbImage;
use serde_json::Value;
use vxn_components::{
    Action, AgentPose, Episode, EpisodeGoal, EpisodeOutcome, ObjectCategory, SoundSource, Split,
    StepReward, TargetDescription, Task,
};

use super::messages::{COMPRESSED_IMAGE_SCHEMA_NAME, Topic, compressed_image_schema};
use super::*;

fn episode(id: u64, task: Task) -> Episode {
    let (goal, target) = match task {
        Task::ObjectGoal => (
            EpisodeGoal::Category {
                category: ObjectCategory::Sofa,
            },
            TargetDescription::Object {
                category: ObjectCategory::Sofa,
            },
        ),
        _ => (
            EpisodeGoal::Point {
                position: Vec3::new(3.0, 0.0, -2.0),
            },
            TargetDescription::Language {
                instruction: "Go to the kitchen.".into(),
                tokens: vec![1, 2],
                reference_path: Vec::new(),
            },
        ),
    };
    Episode {
        id,
        scene: 0,
        split: Split::ValSeen,
        task,
        start_position: Vec3::new(0.5, 0.0, 0.25),
        start_yaw: 1.5,
        goal,
        geodesic_distance: 4.2,
        euclidean_distance: 3.6,
        target,
        sound: SoundSource {
            instance: 2,
            position: Vec3::new(1.0, 0.5, 1.0),
            sound: 5,
        },
        shortest_path: Vec::new(),
    }
}

/// What a small run records, in order: two episodes start, their agents take three steps each,
/// then both end.
enum Recorded {
    Start(EpisodeStartMessage),
    Step(StepMessage),
    End(EpisodeEndMessage),
}

fn run() -> Vec<Recorded> {
    let episodes = [episode(10, Task::Vln), episode(11, Task::ObjectGoal)];
    let mut recorded = Vec::new();
    for (slot, episode) in episodes.iter().enumerate() {
        recorded.push(Recorded::Start(EpisodeStartMessage::new(
            0,
            slot as u32,
            episode,
            "house_train_000",
        )));
    }
    for step in 0..3u64 {
        for (slot, episode) in episodes.iter().enumerate() {
            let pose = AgentPose {
                position: Vec3::new(0.25 * step as f32, 0.0, slot as f32),
                yaw: 0.1 * step as f32,
                ..AgentPose::default()
            };
            let reward = StepReward {
                total: -0.001,
                slack: -0.001,
                ..StepReward::default()
            };
            let action = Action::toward(step as usize);
            let message =
                StepMessage::new(step, slot as u32, episode, &pose, action, reward, step == 1);
            recorded.push(Recorded::Step(message));
        }
    }
    for (slot, episode) in episodes.iter().enumerate() {
        let outcome = EpisodeOutcome {
            ended: true,
            success: slot == 0,
            oracle_success: true,
            navigation_error: 0.5,
            spl: 0.75,
            ndtw: (episode.task == Task::Vln).then_some(0.9),
            path_length: 0.75,
            steps: 3,
            collisions: 1,
        };
        recorded.push(Recorded::End(EpisodeEndMessage::new(
            3,
            slot as u32,
            episode,
            &outcome,
        )));
    }
    recorded
}

fn record(path: &Path) {
    let mut recorder = EpisodeRecorder::create(path).unwrap();
    for message in run() {
        match message {
            Recorded::Start(message) => recorder.record_start(&message).unwrap(),
            Recorded::Step(message) => recorder.record_step(&message).unwrap(),
            Recorded::End(message) => recorder.record_end(&message).unwrap(),
        }
    }
    recorder.finish().unwrap();
}

#[test]
fn mcap_reader_gets_back_every_message_channel_and_schema() {
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("run.mcap");
    record(&path);
    let bytes = std::fs::read(&path).unwrap();

    let messages: Vec<mcap::Message> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    let expected = run();
    assert_eq!(messages.len(), expected.len());
    for (message, expected) in messages.iter().zip(&expected) {
        let channel = &message.channel;
        let schema = channel.schema.as_ref().unwrap();
        assert_eq!(channel.message_encoding, "json");
        assert_eq!(schema.encoding, "jsonschema");
        let schema_json: Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(schema_json["type"], "object");
        assert_eq!(schema_json["title"], schema.name.as_str());
        let step = match expected {
            Recorded::Start(start) => {
                assert_eq!(channel.topic, "/episode/start");
                assert_eq!(schema.name, "vxn.EpisodeStart");
                let back: EpisodeStartMessage = serde_json::from_slice(&message.data).unwrap();
                assert_eq!(&back, start);
                start.step
            }
            Recorded::Step(step) => {
                assert_eq!(channel.topic, "/agent/step");
                assert_eq!(schema.name, "vxn.AgentStep");
                let back: StepMessage = serde_json::from_slice(&message.data).unwrap();
                assert_eq!(&back, step);
                step.step
            }
            Recorded::End(end) => {
                assert_eq!(channel.topic, "/episode/end");
                assert_eq!(schema.name, "vxn.EpisodeEnd");
                let back: EpisodeEndMessage = serde_json::from_slice(&message.data).unwrap();
                assert_eq!(&back, end);
                end.step
            }
        };
        assert_eq!(message.log_time, step * 100_000_000);
        assert_eq!(message.publish_time, message.log_time);
    }

    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let statistics = summary.stats.unwrap();
    assert_eq!(statistics.message_count, expected.len() as u64);
    assert_eq!((statistics.channel_count, statistics.schema_count), (3, 3));
    assert_eq!(statistics.message_end_time, 300_000_000);
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|chunk| chunk.compression == "lz4")
    );
}

#[test]
fn identical_runs_give_identical_bytes() {
    let directory = tempfile::tempdir().unwrap();
    let first = directory.path().join("first.mcap");
    let second = directory.path().join("second.mcap");
    record(&first);
    record(&second);
    assert_eq!(
        std::fs::read(first).unwrap(),
        std::fs::read(second).unwrap()
    );
}

#[test]
fn unfinished_recording_leaves_no_file() {
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("run.mcap");
    {
        let mut recorder = EpisodeRecorder::create(&path).unwrap();
        let start = EpisodeStartMessage::new(0, 0, &episode(1, Task::Vln), "house");
        recorder.record_start(&start).unwrap();
    }
    assert_eq!(std::fs::read_dir(directory.path()).unwrap().count(), 0);
}

/// Checks that `value` has exactly the properties `schema` lists, all of the listed types,
/// recursively.
fn assert_fits(value: &Value, schema: &Value, at: &str) {
    let types: Vec<&str> = match &schema["type"] {
        Value::String(name) => vec![name.as_str()],
        Value::Array(names) => names.iter().map(|name| name.as_str().unwrap()).collect(),
        other => panic!("{at}: schema type {other}"),
    };
    let actual = match value {
        Value::Null => "null",
        Value::Bool(_) => "boolean",
        Value::Number(number) if number.is_u64() => "integer",
        Value::Number(_) => "number",
        Value::String(_) => "string",
        Value::Array(_) => "array",
        Value::Object(_) => "object",
    };
    assert!(
        types.contains(&actual) || (actual == "integer" && types.contains(&"number")),
        "{at}: {actual} is not {types:?}"
    );
    if let Some(allowed) = schema["enum"].as_array() {
        assert!(
            allowed.contains(value),
            "{at}: {value} is not in {allowed:?}"
        );
    }
    match value {
        Value::Object(object) => {
            let properties = schema["properties"].as_object().unwrap();
            let mut value_keys: Vec<&String> = object.keys().collect();
            let mut schema_keys: Vec<&String> = properties.keys().collect();
            value_keys.sort();
            schema_keys.sort();
            assert_eq!(value_keys, schema_keys, "{at}");
            for (key, property) in object {
                assert_fits(property, &properties[key], &format!("{at}.{key}"));
            }
        }
        Value::Array(items) => {
            for (index, item) in items.iter().enumerate() {
                assert_fits(item, &schema["items"], &format!("{at}[{index}]"));
            }
        }
        _ => {}
    }
}

#[test]
fn messages_fit_their_schemas() {
    for recorded in run() {
        let (topic, value) = match recorded {
            Recorded::Start(message) => (Topic::EpisodeStart, serde_json::to_value(message)),
            Recorded::Step(message) => (Topic::AgentStep, serde_json::to_value(message)),
            Recorded::End(message) => (Topic::EpisodeEnd, serde_json::to_value(message)),
        };
        assert_fits(&value.unwrap(), &topic.schema(), topic.name());
    }
}

/// A picture that differs with its step and slot in every pixel.
fn picture(step: u64, slot: u32) -> RgbImage {
    RgbImage::from_fn(24 + slot, 4 + step as u32, |x, y| {
        image::Rgb([x as u8 * 10, y as u8 * 20, (step as u8) * 50 + slot as u8])
    })
}

/// Records an episode start, then the panoramas of slots 0 and 2 for three steps and a goal image
/// of slot 2 at step 1.
fn record_images(path: &Path) {
    let mut recorder = EpisodeRecorder::create(path).unwrap();
    let start = EpisodeStartMessage::new(0, 0, &episode(1, Task::ImageGoal), "house");
    recorder.record_start(&start).unwrap();
    for step in 0..3 {
        if step == 1 {
            recorder.record_goal_image(1, 2, &picture(5, 2)).unwrap();
        }
        let panoramas = [(0, picture(step, 0)), (2, picture(step, 2))];
        recorder.record_panoramas(step, &panoramas).unwrap();
    }
    recorder.finish().unwrap();
}

#[test]
fn images_come_back_pixel_exact_as_foxglove_compressed_images() {
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("images.mcap");
    record_images(&path);
    let bytes = std::fs::read(&path).unwrap();
    let messages: Vec<mcap::Message> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    let mut expected = vec![(0, "/episode/start", None)];
    for step in 0..3 {
        if step == 1 {
            expected.push((1, "/episode/goal_image", Some(("slot_2", picture(5, 2)))));
        }
        expected.push((
            step,
            "/agent/0/panorama",
            Some(("slot_0", picture(step, 0))),
        ));
        expected.push((
            step,
            "/agent/2/panorama",
            Some(("slot_2", picture(step, 2))),
        ));
    }
    assert_eq!(messages.len(), expected.len());
    let mut panorama_sequences = [0, 0, 0];
    for (message, (step, topic, image)) in messages.iter().zip(expected) {
        let channel = &message.channel;
        assert_eq!(channel.topic, topic);
        assert_eq!(message.log_time, step * STEP_DURATION_NANOSECONDS);
        let Some((frame, picture)) = image else {
            continue;
        };
        let schema = channel.schema.as_ref().unwrap();
        assert_eq!(schema.name, "foxglove.CompressedImage");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(channel.message_encoding, "json");
        let schema_json: Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(schema_json, compressed_image_schema());
        assert_eq!(
            schema_json["properties"]["data"]["contentEncoding"],
            "base64"
        );
        let value: Value = serde_json::from_slice(&message.data).unwrap();
        assert_fits(&value, &schema_json, topic);
        let back: CompressedImageMessage = serde_json::from_value(value).unwrap();
        assert_eq!(back.format, "png");
        assert_eq!(back.frame_id, frame);
        let nanoseconds = back.timestamp.sec * 1_000_000_000 + u64::from(back.timestamp.nsec);
        assert_eq!(nanoseconds, message.log_time);
        let png = BASE64_STANDARD.decode(&back.data).unwrap();
        let decoded = image::load_from_memory_with_format(&png, image::ImageFormat::Png).unwrap();
        assert_eq!(decoded.to_rgb8(), picture, "{topic} at step {step}");
        if let Some(slot) = topic.strip_prefix("/agent/") {
            let slot: usize = slot.trim_end_matches("/panorama").parse().unwrap();
            assert_eq!(message.sequence, panorama_sequences[slot]);
            panorama_sequences[slot] += 1;
        }
    }

    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let statistics = summary.stats.unwrap();
    assert_eq!(
        (statistics.channel_count, statistics.schema_count),
        (6, 4),
        "three vxn channels, two panorama channels and the goal image channel share one schema"
    );
    let schemas: Vec<&str> = summary
        .schemas
        .values()
        .map(|schema| schema.name.as_str())
        .collect();
    assert_eq!(
        schemas
            .iter()
            .filter(|name| **name == COMPRESSED_IMAGE_SCHEMA_NAME)
            .count(),
        1
    );

    let again = directory.path().join("again.mcap");
    record_images(&again);
    assert_eq!(bytes, std::fs::read(again).unwrap());
}

#[test]
fn a_step_time_splits_into_seconds_and_nanoseconds() {
    assert_eq!(Timestamp::of_step(0), Timestamp { sec: 0, nsec: 0 });
    assert_eq!(
        Timestamp::of_step(123),
        Timestamp {
            sec: 12,
            nsec: 300_000_000
        }
    );
}
