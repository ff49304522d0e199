use std::io::{Read, Write};
use std::path::Path;

use flate2::Compression;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use glam::Vec3;
use serde_json::Value;
use vxn_components::{
    Episode, EpisodeGoal, ObjectCategory, ObjectGoalInstance, SoundSource, Split,
    TargetDescription, Task, ViewPoint,
};

use super::*;

/// Awkward floats: values without short decimal forms, a subnormal, a negative zero.
const ODD: [f32; 6] = [0.1, 1.0e-8, -0.0, 12_345.679, 1.0e-40, -3.000_000_2];

fn scenes() -> SceneNames {
    SceneNames::new(vec![
        "house_train_000".to_owned(),
        "vxn/house_val_unseen_001.glb".to_owned(),
    ])
}

fn episode(task: Task, id: u64, scene: u32) -> Episode {
    let goal_position = Vec3::new(ODD[3], ODD[1], -ODD[0]);
    let (goal, target) = match task {
        Task::ImageGoal => (
            EpisodeGoal::Point {
                position: goal_position,
            },
            TargetDescription::Image {
                position: goal_position,
                yaw: -2.5,
            },
        ),
        Task::AudioGoal => (
            EpisodeGoal::Point {
                position: goal_position,
            },
            TargetDescription::Audio {
                instance: 7,
                sound: 9,
            },
        ),
        Task::ObjectGoal => (
            EpisodeGoal::Category {
                category: ObjectCategory::ChestOfDrawers,
            },
            TargetDescription::Object {
                category: ObjectCategory::ChestOfDrawers,
            },
        ),
        Task::Vln => (
            EpisodeGoal::Point {
                position: goal_position,
            },
            TargetDescription::Language {
                instruction: "Walk past the sofa and stop at the bed.".into(),
                tokens: vec![0, 1, 2, 1],
                reference_path: vec![Vec3::new(ODD[0], 0.0, ODD[4]), goal_position],
            },
        ),
    };
    Episode {
        id,
        scene,
        split: Split::ValUnseen,
        task,
        start_position: Vec3::new(ODD[0], ODD[2], ODD[5]),
        start_yaw: 0.3 + id as f32 * 0.1,
        goal,
        geodesic_distance: 7.123_456_7,
        euclidean_distance: ODD[1],
        target,
        sound: SoundSource {
            instance: 3,
            position: Vec3::new(ODD[4], 1.1, ODD[3]),
            sound: 20,
        },
        shortest_path: vec![
            Vec3::new(ODD[0], ODD[2], ODD[5]),
            Vec3::new(ODD[0], ODD[2], ODD[5]),
            Vec3::new(1.5, 0.0, -0.1),
            goal_position,
        ],
    }
}

fn episode_file(task: Task) -> EpisodeFile {
    let mut object_goals = ObjectGoals::new();
    let mut instruction_vocabulary = Vec::new();
    match task {
        Task::ObjectGoal => {
            let instance = ObjectGoalInstance {
                instance: 11,
                category: ObjectCategory::ChestOfDrawers,
                position: Vec3::new(ODD[3], 0.4, ODD[0]),
                view_points: vec![ViewPoint {
                    position: Vec3::new(ODD[0], 0.0, ODD[5]),
                    yaw: -1.0e-3,
                    iou: 0.333_333_34,
                }],
            };
            object_goals.insert((0, ObjectCategory::ChestOfDrawers), vec![instance.clone()]);
            object_goals.insert((1, ObjectCategory::ChestOfDrawers), vec![instance]);
            object_goals.insert((1, ObjectCategory::TvMonitor), Vec::new());
        }
        Task::Vln => {
            instruction_vocabulary = ["<pad>", "walk", "bed"].map(String::from).to_vec();
        }
        Task::ImageGoal | Task::AudioGoal => {}
    }
    EpisodeFile {
        task,
        split: Split::ValUnseen,
        success_distance: Some(1.0),
        episodes: vec![episode(task, 0, 0), episode(task, 41, 1)],
        object_goals,
        instruction_vocabulary,
    }
}

fn read_json(path: &Path) -> Value {
    let mut text = String::new();
    GzDecoder::new(std::fs::File::open(path).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn write_gzip(path: &Path, bytes: &[u8]) {
    let mut encoder = GzEncoder::new(Vec::new(), Compression::default());
    encoder.write_all(bytes).unwrap();
    std::fs::write(path, encoder.finish().unwrap()).unwrap();
}

fn keys(value: &Value) -> Vec<&str> {
    let mut keys: Vec<&str> = value
        .as_object()
        .unwrap()
        .keys()
        .map(String::as_str)
        .collect();
    keys.sort();
    keys
}

/// Writes `task`'s sample file and returns its path inside `directory`.
fn written(directory: &Path, task: Task) -> std::path::PathBuf {
    let path = episode_file_path(directory, task, Split::ValUnseen);
    write_episode_file(&path, &episode_file(task), &scenes()).unwrap();
    path
}

fn read(path: &Path, task: Task) -> Result<EpisodeFile, DatasetError> {
    read_episode_file(path, task, Split::ValUnseen, &scenes())
}

#[test]
fn every_task_round_trips_exactly() {
    let directory = tempfile::tempdir().unwrap();
    for task in Task::ALL {
        let path = written(directory.path(), task);
        assert!(path.ends_with(format!("{}/val_unseen/val_unseen.json.gz", task.name())));
        let back = read(&path, task).unwrap();
        assert_eq!(back, episode_file(task), "{}", task.name());
        // Bit-exactness, including the sign of zero, which `==` on f32 ignores.
        let original = &episode_file(task).episodes[0];
        assert_eq!(
            back.episodes[0].start_position.y.to_bits(),
            original.start_position.y.to_bits()
        );
        assert_eq!(
            back.episodes[0].sound.position.x.to_bits(),
            original.sound.position.x.to_bits()
        );
    }
}

#[test]
fn empty_file_without_success_distance_round_trips() {
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("empty.json.gz");
    let file = EpisodeFile {
        task: Task::AudioGoal,
        split: Split::ValSeen,
        success_distance: None,
        episodes: Vec::new(),
        object_goals: ObjectGoals::new(),
        instruction_vocabulary: Vec::new(),
    };
    write_episode_file(&path, &file, &scenes()).unwrap();
    assert_eq!(
        read_episode_file(&path, Task::AudioGoal, Split::ValSeen, &scenes()).unwrap(),
        file
    );
}

#[test]
fn point_goal_files_have_habitat_pointnav_fields() {
    let directory = tempfile::tempdir().unwrap();
    for task in [Task::ImageGoal, Task::AudioGoal] {
        let json = read_json(&written(directory.path(), task));
        assert_eq!(keys(&json), ["episodes", "vxn"]);
        let episode = &json["episodes"][1];
        assert_eq!(
            keys(episode),
            [
                "episode_id",
                "goals",
                "info",
                "scene_id",
                "shortest_paths",
                "start_position",
                "start_rotation"
            ]
        );
        assert_eq!(episode["episode_id"], "41");
        assert_eq!(episode["scene_id"], "vxn/house_val_unseen_001.glb");
        assert_eq!(episode["start_position"].as_array().unwrap().len(), 3);
        let rotation = episode["start_rotation"].as_array().unwrap();
        assert_eq!(
            (rotation.len(), &rotation[0], &rotation[2]),
            (4, &0.0.into(), &0.0.into())
        );
        assert_eq!(keys(&episode["goals"][0]), ["position", "radius"]);
        assert_eq!(episode["goals"][0]["radius"], 1.0);
        assert_eq!(
            keys(&episode["shortest_paths"][0][0]),
            ["action", "position", "rotation"]
        );
        let info = &episode["info"];
        assert!(info["geodesic_distance"].is_number() && info["euclidean_distance"].is_number());
        assert_eq!(info["sound"], "clothes.wav");
        assert_eq!(
            keys(&info["sound_source"]),
            ["object_id", "position", "sound_id"]
        );
        if task == Task::ImageGoal {
            assert_eq!(keys(&info["goal_image_pose"]), ["position", "rotation"]);
        } else {
            assert_eq!(
                (&info["sound_id"], &info["object_id"]),
                (&9.into(), &7.into())
            );
        }
    }
}

#[test]
fn object_goal_file_has_habitat_objectnav_fields() {
    let directory = tempfile::tempdir().unwrap();
    let json = read_json(&written(directory.path(), Task::ObjectGoal));
    assert_eq!(
        keys(&json),
        [
            "category_to_scene_annotation_category_id",
            "category_to_task_category_id",
            "episodes",
            "goals_by_category",
            "vxn"
        ]
    );
    let episode = &json["episodes"][0];
    assert_eq!(episode["object_category"], "chest_of_drawers");
    assert_eq!(episode["goals"], Value::Array(Vec::new()));
    assert_eq!(json["category_to_task_category_id"]["chest_of_drawers"], 7);
    assert_eq!(json["category_to_task_category_id"]["clothes"], 20);
    let goals = &json["goals_by_category"];
    assert_eq!(
        keys(goals),
        [
            "house_train_000_chest_of_drawers",
            "house_val_unseen_001.glb_chest_of_drawers",
            "house_val_unseen_001.glb_tv_monitor"
        ]
    );
    let goal = &goals["house_train_000_chest_of_drawers"][0];
    assert_eq!(
        keys(goal),
        [
            "object_category",
            "object_id",
            "position",
            "radius",
            "view_points"
        ]
    );
    assert_eq!(goal["object_id"], 11);
    assert_eq!(keys(&goal["view_points"][0]), ["agent_state", "iou"]);
    assert_eq!(
        keys(&goal["view_points"][0]["agent_state"]),
        ["position", "rotation"]
    );
}

#[test]
fn vln_file_has_vln_ce_fields() {
    let directory = tempfile::tempdir().unwrap();
    let json = read_json(&written(directory.path(), Task::Vln));
    assert_eq!(keys(&json), ["episodes", "instruction_vocab", "vxn"]);
    assert_eq!(
        json["instruction_vocab"]["word_list"],
        serde_json::json!(["<pad>", "walk", "bed"])
    );
    let episode = &json["episodes"][1];
    for key in [
        "episode_id",
        "trajectory_id",
        "scene_id",
        "start_position",
        "start_rotation",
        "info",
        "goals",
        "reference_path",
        "instruction",
    ] {
        assert!(episode.get(key).is_some(), "missing {key}");
    }
    assert_eq!(episode["episode_id"], 41);
    assert_eq!(
        keys(&episode["instruction"]),
        ["instruction_text", "instruction_tokens"]
    );
    assert_eq!(
        episode["instruction"]["instruction_tokens"],
        serde_json::json!([0, 1, 2, 1])
    );
    assert_eq!(episode["reference_path"][0].as_array().unwrap().len(), 3);
}

#[test]
fn not_gzip_and_truncated_gzip_are_named_errors() {
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("plain.json.gz");
    std::fs::write(&path, b"{\"episodes\": []}").unwrap();
    let error = read(&path, Task::ImageGoal).unwrap_err();
    assert!(matches!(error, DatasetError::NotGzip { .. }), "{error}");
    assert!(error.to_string().contains("plain.json.gz"), "{error}");

    let good = written(directory.path(), Task::Vln);
    let bytes = std::fs::read(&good).unwrap();
    let truncated = directory.path().join("truncated.json.gz");
    std::fs::write(&truncated, &bytes[..bytes.len() / 2]).unwrap();
    let error = read(&truncated, Task::Vln).unwrap_err();
    assert!(matches!(error, DatasetError::NotGzip { .. }), "{error}");
    assert!(error.to_string().contains("truncated.json.gz"), "{error}");

    let mut corrupt = bytes.clone();
    let middle = corrupt.len() / 2;
    corrupt[middle] ^= 0xff;
    std::fs::write(&truncated, &corrupt).unwrap();
    assert!(matches!(
        read(&truncated, Task::Vln),
        Err(DatasetError::NotGzip { .. })
    ));
}

#[test]
fn broken_json_reports_line_and_column() {
    let directory = tempfile::tempdir().unwrap();
    let path = directory.path().join("broken.json.gz");
    write_gzip(&path, b"{\n  \"episodes\": [,]\n}");
    let error = read(&path, Task::ImageGoal).unwrap_err();
    let DatasetError::NotJson { line, column, .. } = &error else {
        panic!("{error}");
    };
    assert_eq!((*line, *column), (2, 16));
    assert!(error.to_string().contains("broken.json.gz"), "{error}");
}

/// Writes `task`'s sample file after `edit` changed its JSON.
fn edited(directory: &Path, task: Task, edit: impl FnOnce(&mut Value)) -> std::path::PathBuf {
    let mut json = read_json(&written(directory, task));
    edit(&mut json);
    let path = directory.join("edited.json.gz");
    write_gzip(&path, serde_json::to_string(&json).unwrap().as_bytes());
    path
}

#[test]
fn missing_fields_are_named() {
    let directory = tempfile::tempdir().unwrap();
    let path = edited(directory.path(), Task::AudioGoal, |json| {
        json["episodes"][1]["info"]
            .as_object_mut()
            .unwrap()
            .remove("geodesic_distance");
    });
    let error = read(&path, Task::AudioGoal).unwrap_err();
    let DatasetError::Schema { field, message, .. } = &error else {
        panic!("{error}");
    };
    assert_eq!(field, "episodes[1].info");
    assert!(
        message.contains("missing field `geodesic_distance`"),
        "{error}"
    );
    assert!(error.to_string().contains("edited.json.gz"), "{error}");

    // A field only the task needs is reported the same way.
    let path = edited(directory.path(), Task::Vln, |json| {
        json["episodes"][0]
            .as_object_mut()
            .unwrap()
            .remove("instruction");
    });
    let error = read(&path, Task::Vln).unwrap_err();
    assert!(
        error
            .to_string()
            .contains("at `episodes[0]`: missing field `instruction`"),
        "{error}"
    );
}

#[test]
fn unknown_scenes_are_named() {
    let directory = tempfile::tempdir().unwrap();
    let path = written(directory.path(), Task::ImageGoal);
    let only_train = SceneNames::new(vec!["house_train_000".to_owned()]);
    let error =
        read_episode_file(&path, Task::ImageGoal, Split::ValUnseen, &only_train).unwrap_err();
    let DatasetError::UnknownScene { field, scene, .. } = &error else {
        panic!("{error}");
    };
    assert_eq!(
        (field.as_str(), scene.as_str()),
        ("episodes[1].scene_id", "vxn/house_val_unseen_001.glb")
    );
    assert!(error.to_string().contains("val_unseen.json.gz"), "{error}");

    let path = written(directory.path(), Task::ObjectGoal);
    let error =
        read_episode_file(&path, Task::ObjectGoal, Split::ValUnseen, &only_train).unwrap_err();
    assert!(
        matches!(error, DatasetError::UnknownScene { .. }),
        "{error}"
    );
}

#[test]
fn another_tasks_file_is_refused() {
    let directory = tempfile::tempdir().unwrap();
    let path = written(directory.path(), Task::Vln);
    let error = read(&path, Task::ImageGoal).unwrap_err();
    assert!(
        matches!(error, DatasetError::WrongContents { .. }),
        "{error}"
    );
    assert!(error.to_string().contains("vln val_unseen"), "{error}");
    let error = read_episode_file(&path, Task::Vln, Split::ValSeen, &scenes()).unwrap_err();
    assert!(
        matches!(error, DatasetError::WrongContents { .. }),
        "{error}"
    );
}

#[test]
fn numbers_out_of_f32_range_are_refused_on_reading() {
    let directory = tempfile::tempdir().unwrap();
    let path = edited(directory.path(), Task::ImageGoal, |json| {
        json["episodes"][0]["start_position"][2] = serde_json::json!(1e39);
    });
    let error = read(&path, Task::ImageGoal).unwrap_err();
    let DatasetError::Schema { field, .. } = &error else {
        panic!("{error}");
    };
    assert_eq!(field, "episodes[0].start_position[2]");
}

/// The text of `task`'s sample file with the first start position's x coordinate written as
/// `number`, which JSON values cannot express (so the edit is made on the text).
fn with_first_coordinate(directory: &Path, task: Task, number: &str) -> std::path::PathBuf {
    let path = edited(directory, task, |json| {
        json["episodes"][0]["start_position"][0] = serde_json::json!(123.25);
    });
    let mut text = String::new();
    GzDecoder::new(std::fs::File::open(&path).unwrap())
        .read_to_string(&mut text)
        .unwrap();
    assert_eq!(text.matches("123.25").count(), 1);
    write_gzip(&path, text.replace("123.25", number).as_bytes());
    path
}

#[test]
fn non_finite_numbers_are_refused_naming_the_file_and_the_place() {
    let directory = tempfile::tempdir().unwrap();
    for number in ["NaN", "Infinity", "-Infinity", "nan", "inf"] {
        let path = with_first_coordinate(directory.path(), Task::AudioGoal, number);
        let error = read(&path, Task::AudioGoal).unwrap_err();
        assert!(
            matches!(error, DatasetError::NotJson { .. }),
            "{number}: {error}"
        );
        assert!(error.to_string().contains("edited.json.gz"), "{error}");
    }
    // A number too large for a double (which would read as infinity) is refused by the parser.
    let path = with_first_coordinate(directory.path(), Task::AudioGoal, "-1e999");
    let error = read(&path, Task::AudioGoal).unwrap_err();
    assert!(
        error.to_string().contains("edited.json.gz") && error.to_string().contains("out of range"),
        "{error}"
    );
}

#[test]
fn empty_and_non_utf8_files_are_named_errors() {
    let directory = tempfile::tempdir().unwrap();
    let empty = directory.path().join("empty.json.gz");
    std::fs::write(&empty, b"").unwrap();
    let error = read(&empty, Task::Vln).unwrap_err();
    assert!(matches!(error, DatasetError::NotGzip { .. }), "{error}");
    assert!(error.to_string().contains("empty.json.gz"), "{error}");

    let nothing_inside = directory.path().join("nothing-inside.json.gz");
    write_gzip(&nothing_inside, b"");
    let error = read(&nothing_inside, Task::Vln).unwrap_err();
    assert!(matches!(error, DatasetError::NotJson { .. }), "{error}");
    assert!(
        error.to_string().contains("nothing-inside.json.gz"),
        "{error}"
    );

    let good = written(directory.path(), Task::Vln);
    let mut json = Vec::new();
    GzDecoder::new(std::fs::File::open(&good).unwrap())
        .read_to_end(&mut json)
        .unwrap();
    let quote = json
        .windows(3)
        .position(|window| window == b"\"vx")
        .unwrap();
    json.insert(quote + 1, 0xff);
    let binary = directory.path().join("binary.json.gz");
    write_gzip(&binary, &json);
    let error = read(&binary, Task::Vln).unwrap_err();
    assert!(matches!(error, DatasetError::NotJson { .. }), "{error}");
    assert!(error.to_string().contains("binary.json.gz"), "{error}");
}

#[cfg(unix)]
#[test]
fn a_file_under_a_non_utf8_path_is_named() {
    use std::os::unix::ffi::OsStrExt;
    let directory = tempfile::tempdir().unwrap();
    let good = written(directory.path(), Task::ImageGoal);
    let path = directory
        .path()
        .join(std::ffi::OsStr::from_bytes(b"epi\xffsodes.json.gz"));
    let bytes = std::fs::read(&good).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() - 10]).unwrap();
    let error = read(&path, Task::ImageGoal).unwrap_err();
    assert!(
        error.to_string().contains("epi\u{fffd}sodes.json.gz"),
        "{error}"
    );
    std::fs::write(&path, &bytes).unwrap();
    assert_eq!(
        read(&path, Task::ImageGoal).unwrap(),
        episode_file(Task::ImageGoal)
    );
}

#[test]
fn wrong_values_are_refused_on_reading() {
    let directory = tempfile::tempdir().unwrap();
    type Edit = fn(&mut Value);
    let cases: [(Task, Edit, &str); 4] = [
        (
            Task::ImageGoal,
            |json| json["episodes"][0]["start_rotation"] = serde_json::json!([0.5, 0.5, 0.5, 0.5]),
            "episodes[0].start_rotation",
        ),
        (
            Task::Vln,
            |json| {
                json["episodes"][0]["instruction"]["instruction_tokens"] = serde_json::json!([3])
            },
            "episodes[0].instruction.instruction_tokens",
        ),
        (
            Task::ObjectGoal,
            |json| json["episodes"][0]["object_category"] = "lamp".into(),
            "episodes[0].object_category",
        ),
        (
            Task::AudioGoal,
            |json| json["episodes"][0]["goals"][0]["radius"] = 3.0.into(),
            "episodes[0].goals[0].radius",
        ),
    ];
    for (task, edit, expected_field) in cases {
        let path = edited(directory.path(), task, edit);
        let error = read(&path, task).unwrap_err();
        let DatasetError::Invalid { field, .. } = &error else {
            panic!("{error}");
        };
        assert_eq!(field, expected_field, "{error}");
    }
}

#[test]
fn bad_episodes_are_refused_on_writing_and_leave_the_old_file() {
    let directory = tempfile::tempdir().unwrap();
    let path = written(directory.path(), Task::ImageGoal);
    let before = std::fs::read(&path).unwrap();

    let mut not_finite = episode_file(Task::ImageGoal);
    not_finite.episodes[1].geodesic_distance = f32::NAN;
    let error = write_episode_file(&path, &not_finite, &scenes()).unwrap_err();
    let DatasetError::Invalid { field, message, .. } = &error else {
        panic!("{error}");
    };
    assert_eq!(field, "episodes[1].info.geodesic_distance");
    assert!(message.contains("not a finite number"), "{error}");

    let mut wrong_task = episode_file(Task::ImageGoal);
    wrong_task.episodes[0] = episode(Task::Vln, 0, 0);
    assert!(matches!(
        write_episode_file(&path, &wrong_task, &scenes()),
        Err(DatasetError::Invalid { .. })
    ));

    let mut wrong_shape = episode_file(Task::ImageGoal);
    wrong_shape.episodes[0].target = TargetDescription::Object {
        category: ObjectCategory::Bed,
    };
    assert!(matches!(
        write_episode_file(&path, &wrong_shape, &scenes()),
        Err(DatasetError::Invalid { .. })
    ));

    let mut unknown_scene = episode_file(Task::ImageGoal);
    unknown_scene.episodes[0].scene = 5;
    assert!(matches!(
        write_episode_file(&path, &unknown_scene, &scenes()),
        Err(DatasetError::Invalid { .. })
    ));

    let mut missing_goals = episode_file(Task::ObjectGoal);
    missing_goals.object_goals.clear();
    assert!(matches!(
        write_episode_file(&path, &missing_goals, &scenes()),
        Err(DatasetError::Invalid { .. })
    ));

    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn writing_is_deterministic() {
    let directory = tempfile::tempdir().unwrap();
    let first = directory.path().join("a.json.gz");
    let second = directory.path().join("b.json.gz");
    for path in [&first, &second] {
        write_episode_file(path, &episode_file(Task::ObjectGoal), &scenes()).unwrap();
    }
    assert_eq!(
        std::fs::read(first).unwrap(),
        std::fs::read(second).unwrap()
    );
}
