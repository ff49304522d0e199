//! Episode files as Habitat's own tools distribute them (PointNav-v1 read as ImageNav, SoundSpaces
//! AudioNav, ObjectNav-v1 as HM3D lays it out, VLN-CE R2R), without any of vxn's fields, read on
//! the trimesh fixture: their fields come out as computed by hand below, the defaults of the
//! missing ones are deterministic, the oracle solves every episode, and broken files are errors
//! naming the file and the JSON path.
//!
//! The fixtures (tests/data/habitat_episodes/) address tests/data/trimesh_scene/two_rooms.glb: a
//! 6 × 4 m floor (x from 0 to 6, z from 0 to 4), the kitchen at x < 3 and the bedroom at x > 3,
//! a partition at x = 3 with a doorway for z from 1.5 to 2.5; the bed's footprint covers x 3.7
//! to 5.3 and z 1 to 3 (a 2 × 1.6 m box turned a quarter about +y, centred at (4.5, 2)), the
//! chair's x and z 0.75 to 1.25, the sofa's x 0.5 to 2.5 and z 2.95 to 3.85.
//!
//! Rotations: yaw 0 faces −z and a positive yaw turns counter-clockwise seen from above, so yaw
//! −90° faces +x, yaw 90° faces −x and yaw 180° faces +z; the quaternion [x, y, z, w] of yaw θ
//! about +y is [0, sin(θ/2), 0, cos(θ/2)]: [0, −√½, 0, √½] for −90°, [0, √½, 0, √½] for 90°,
//! [0, 1, 0, 0] for 180° and [0, 0, 0, 1] for 0°.

mod support;

use std::f32::consts::{FRAC_PI_2, PI, TAU};
use std::path::{Path, PathBuf};

use glam::Vec3;
use vxn_components::{Episode, EpisodeGoal, ObjectCategory, Scene, Split, TargetDescription, Task};
use vxn_engine::dataset::{
    DatasetError, EpisodeFile, SceneNames, episode_file_path, read_episode_file,
    read_episode_file_with_defaults,
};
use vxn_engine::episode_sets::{WorldDefaults, scene_names};
use vxn_engine::scenario::Scenario;
use vxn_engine::world_data::WorldData;

/// The fixture files, by the task each is read as.
const FIXTURES: [(Task, &str); 4] = [
    (Task::ImageGoal, "pointnav_v1.json"),
    (Task::AudioGoal, "soundspaces_audionav.json"),
    (Task::ObjectGoal, "objectnav_v1.json"),
    (Task::Vln, "vln_ce_r2r.json"),
];

fn fixture_text(name: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../tests/data/habitat_episodes")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|error| panic!("{}: {error}", path.display()))
}

/// Writes `text` gzipped to `path`, creating its directories.
fn write_gzip(path: &Path, text: &str) {
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    std::io::Write::write_all(&mut encoder, text.as_bytes()).unwrap();
    std::fs::write(path, encoder.finish().unwrap()).unwrap();
}

/// The text of a scenario whose only scene is the trimesh fixture, named `two_rooms.glb`, and
/// whose run evaluates val_unseen from the dataset under `directory` into `directory/run`.
fn scenario_text(directory: &Path) -> String {
    let scenes = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/trimesh_scene");
    format!(
        r#"
name = "habitat-episodes"
seed = 11

[world.scene_files]
directory = {:?}
val_unseen = ["two_rooms.glb"]

[run]
parallel_episodes = 8
splits = ["val_unseen"]
dataset = {:?}
output = {:?}

[render]
rgb_resolution = 16
depth_resolution = 16
"#,
        scenes.display().to_string(),
        dataset_root(directory).display().to_string(),
        directory.join("run").display().to_string(),
    )
}

fn dataset_root(directory: &Path) -> PathBuf {
    directory.join("dataset")
}

/// The fixture world, and the dataset of every fixture written under `directory`.
struct Fixture {
    scenario: Scenario,
    world: WorldData,
    names: SceneNames,
}

impl Fixture {
    fn new(directory: &Path) -> Self {
        for (task, name) in FIXTURES {
            write_gzip(&path_of(directory, task), &fixture_text(name));
        }
        let scenario =
            Scenario::parse(&scenario_text(directory), Path::new("habitat.toml")).unwrap();
        let world = WorldData::build(&scenario).unwrap();
        let names = scene_names(&world);
        Self {
            scenario,
            world,
            names,
        }
    }

    fn scene(&self) -> &Scene {
        &self.world.scenes.scenes[0]
    }

    /// Reads the file at `path` as `task` episodes with the world's defaults.
    fn read(&self, path: &Path, task: Task) -> Result<EpisodeFile, DatasetError> {
        let defaults = WorldDefaults {
            scenario: &self.scenario,
            world: &self.world,
        };
        read_episode_file_with_defaults(path, task, Split::ValUnseen, &self.names, &defaults)
    }

    /// The instance id of the one object of `category`.
    fn instance_of(&self, category: ObjectCategory) -> u32 {
        let mut objects = self.scene().objects_of(category);
        let object = objects.next().unwrap();
        assert!(objects.next().is_none());
        object.id
    }
}

fn path_of(directory: &Path, task: Task) -> PathBuf {
    episode_file_path(&dataset_root(directory), task, Split::ValUnseen)
}

fn assert_close(actual: f32, expected: f32, what: &str) {
    assert!(
        (actual - expected).abs() < 1e-5,
        "{what}: {actual} where {expected} was computed"
    );
}

/// Asserts that `episode`'s background sound is an object of the scene sounding its category
/// from its centre, as the episode sampler's are.
fn assert_background_sound(scene: &Scene, episode: &Episode) {
    let object = &scene.objects[episode.sound.instance as usize];
    assert_eq!(episode.sound.position, object.center);
    assert_eq!(
        usize::from(episode.sound.sound),
        object.category.task_category_id()
    );
}

#[test]
fn pointnav_episodes_read_as_image_goal_with_the_defaults_filled() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    let file = fixture
        .read(&path_of(directory.path(), Task::ImageGoal), Task::ImageGoal)
        .unwrap();
    // Every goal's radius is null, so there is no success distance.
    assert_eq!(file.success_distance, None);
    let [first, second] = file.episodes.as_slice() else {
        panic!("{:?}", file.episodes);
    };
    // data/scene_datasets/vxn/two_rooms.glb ends in the scene's name, two_rooms.glb.
    assert_eq!((first.id, first.scene), (0, 0));
    assert_eq!(first.start_position, Vec3::new(2.2, 0.0, 2.0));
    assert_close(first.start_yaw, -FRAC_PI_2, "start yaw facing +x");
    assert_eq!(
        first.goal,
        EpisodeGoal::Point {
            position: Vec3::new(5.0, 0.0, 3.5)
        }
    );
    // The file's geodesic distance is kept; the Euclidean one is √(2.8² + 1.5²) = √10.09.
    assert_eq!(first.geodesic_distance, 3.3);
    assert_close(first.euclidean_distance, 10.09f32.sqrt(), "euclidean");
    // The goal image is taken at the goal, on the floor, at a yaw drawn for the episode.
    let TargetDescription::Image { position, yaw } = first.target else {
        panic!("{:?}", first.target);
    };
    assert_eq!(position, Vec3::new(5.0, 0.0, 3.5));
    assert!((0.0..TAU).contains(&yaw), "{yaw}");
    // The null path is measured on the grid: from the start to the goal.
    assert_eq!(first.shortest_path.first(), Some(&first.start_position));
    assert_eq!(first.shortest_path.last(), Some(&Vec3::new(5.0, 0.0, 3.5)));
    assert_background_sound(fixture.scene(), first);

    // The second episode has neither distance: the Euclidean one is 2 (from x = 2 to x = 4 at
    // z = 0.5); the geodesic one goes round the partition through the doorway, its body (radius
    // 0.1 m) passing the doorway's edge at (2.9, 1.6) and (3.1, 1.6) and the bed's corner
    // (3.7, 1) at (3.6, 0.9): √(0.9² + 1.1²) + 0.2 + √(0.5² + 0.7²) + √(0.4² + 0.4²)
    // = 1.4213 + 0.2 + 0.8602 + 0.5657 = 3.0472.
    assert_eq!(second.start_yaw, 0.0);
    assert_close(second.euclidean_distance, 2.0, "euclidean");
    assert!(
        (second.geodesic_distance - 3.0472).abs() < 0.01,
        "{}",
        second.geodesic_distance
    );
    let TargetDescription::Image {
        yaw: second_yaw, ..
    } = second.target
    else {
        panic!("{:?}", second.target);
    };
    assert_ne!(yaw, second_yaw, "each episode draws its own yaw");
    // The path is those corners, measured on the grid (to within its cell rounding).
    let expected_corners = [
        Vec3::new(2.0, 0.0, 0.5),
        Vec3::new(2.9, 0.0, 1.6),
        Vec3::new(3.1, 0.0, 1.6),
        Vec3::new(3.6, 0.0, 0.9),
        Vec3::new(4.0, 0.0, 0.5),
    ];
    assert_eq!(second.shortest_path.len(), expected_corners.len());
    for (corner, expected) in second.shortest_path.iter().zip(expected_corners) {
        assert!(
            corner.distance(expected) < 0.01,
            "{:?}",
            second.shortest_path
        );
    }
}

#[test]
fn soundspaces_episodes_sound_the_object_at_their_goal() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    let file = fixture
        .read(&path_of(directory.path(), Task::AudioGoal), Task::AudioGoal)
        .unwrap();
    // Both goals have radius 1e-5, which becomes the file's success distance.
    assert_eq!(file.success_distance, Some(1e-5));
    let [first, second] = file.episodes.as_slice() else {
        panic!("{:?}", file.episodes);
    };
    // Facing +z: the quaternion [0, 1, 0, 0] is yaw 180°.
    assert_close(first.start_yaw, PI, "start yaw facing +z");
    // The goal (4.5, 3.5) lies 0.5 m from the bed's footprint (z up to 3), within the success
    // distance of 1 m, and 2 m from the sofa's (x up to 2.5): the bed sounds, with its category's
    // sound, bed being task category 6.
    let bed = fixture.instance_of(ObjectCategory::Bed);
    assert_eq!(
        first.target,
        TargetDescription::Audio {
            instance: bed,
            sound: 6
        }
    );
    assert_eq!(first.sound.instance, bed);
    assert_eq!(
        first.sound.position,
        fixture.scene().objects[bed as usize].center
    );
    assert_eq!(first.geodesic_distance, 4.3);
    // √((4.5 − 1)² + (3.5 − 2)²) = √14.5.
    assert_close(first.euclidean_distance, 14.5f32.sqrt(), "euclidean");

    // Facing −x: [0, √½, 0, √½] is yaw 90°. The goal (1, 1.6) lies 0.35 m from the chair's
    // footprint (z up to 1.25) and 1.35 m from the sofa's (z from 2.95): the chair (category 0)
    // sounds.
    assert_close(second.start_yaw, FRAC_PI_2, "start yaw facing −x");
    let chair = fixture.instance_of(ObjectCategory::Chair);
    assert_eq!(
        second.target,
        TargetDescription::Audio {
            instance: chair,
            sound: 0
        }
    );
    assert_eq!(second.sound.instance, chair);
    // The geodesic distance is measured: the body (radius 0.1 m) passes the bed's corner
    // (3.7, 1) at (3.6, 0.9) and the doorway's edge at (3.1, 1.6), then runs straight to the
    // goal: √(1.4² + 0.4²) + √(0.5² + 0.7²) + 2.1 = 1.4560 + 0.8602 + 2.1 = 4.4162.
    assert!(
        (second.geodesic_distance - 4.4162).abs() < 0.01,
        "{}",
        second.geodesic_distance
    );
}

#[test]
fn objectnav_episodes_keep_their_categories_and_view_points() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    let file = fixture
        .read(
            &path_of(directory.path(), Task::ObjectGoal),
            Task::ObjectGoal,
        )
        .unwrap();
    assert_eq!(file.success_distance, None);
    let [first, second] = file.episodes.as_slice() else {
        panic!("{:?}", file.episodes);
    };
    // HM3D's category ids (bed 1, sofa 5) are not vxn's and are not needed: episodes name
    // their categories.
    assert_eq!(
        first.goal,
        EpisodeGoal::Category {
            category: ObjectCategory::Bed
        }
    );
    assert_eq!(
        second.target,
        TargetDescription::Object {
            category: ObjectCategory::Sofa
        }
    );
    // The file's distances are kept; its path of action indices is measured again on the grid.
    assert_eq!(
        (first.geodesic_distance, first.euclidean_distance),
        (3.9, 3.5)
    );
    assert_eq!(first.shortest_path.first(), Some(&first.start_position));
    // The second's Euclidean distance is to its one sofa goal: √((5 − 1.5)² + (3.4 − 0.5)²)
    // = √20.66.
    assert_close(second.euclidean_distance, 20.66f32.sqrt(), "euclidean");
    assert!(second.geodesic_distance > 0.0);
    // The view points are read; the one facing +z has yaw 180°.
    let sofa_goals = &file.object_goals[&(0, ObjectCategory::Sofa)];
    assert_eq!(sofa_goals.len(), 1);
    assert_eq!(sofa_goals[0].position, Vec3::new(1.5, 0.4, 3.4));
    assert_eq!(
        sofa_goals[0].view_points[0].position,
        Vec3::new(1.5, 0.0, 2.5)
    );
    assert_close(sofa_goals[0].view_points[0].yaw, PI, "view point facing +z");
    assert_eq!(sofa_goals[0].view_points[0].iou, 0.7);
    assert_background_sound(fixture.scene(), second);
}

#[test]
fn vln_ce_episodes_keep_their_instruction_and_route() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    let file = fixture
        .read(&path_of(directory.path(), Task::Vln), Task::Vln)
        .unwrap();
    assert_eq!(file.success_distance, Some(3.0));
    assert_eq!(file.instruction_vocabulary.len(), 11);
    let [episode] = file.episodes.as_slice() else {
        panic!("{:?}", file.episodes);
    };
    assert_eq!(episode.id, 1);
    let TargetDescription::Language {
        instruction,
        tokens,
        reference_path,
    } = &episode.target
    else {
        panic!("{:?}", episode.target);
    };
    assert_eq!(
        instruction,
        "Walk through the doorway and stop beside the bed."
    );
    assert_eq!(tokens, &[2, 3, 4, 5, 6, 7, 8, 4, 9, 10, 0, 0]);
    assert_eq!(reference_path[1], Vec3::new(3.0, 0.0, 2.0));
    assert_eq!(episode.geodesic_distance, 3.9);
    // √((4.5 − 1)² + (3.5 − 2)²) = √14.5.
    assert_close(episode.euclidean_distance, 14.5f32.sqrt(), "euclidean");
    assert!(!episode.shortest_path.is_empty());
    assert_background_sound(fixture.scene(), episode);
}

#[test]
fn reading_a_habitat_file_twice_gives_equal_episodes() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    for (task, _) in FIXTURES {
        let path = path_of(directory.path(), task);
        assert_eq!(
            fixture.read(&path, task).unwrap(),
            fixture.read(&path, task).unwrap(),
            "{}",
            task.name()
        );
    }
}

#[test]
fn without_a_world_a_field_only_the_world_can_fill_is_an_error() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    let path = path_of(directory.path(), Task::AudioGoal);
    let error =
        read_episode_file(&path, Task::AudioGoal, Split::ValUnseen, &fixture.names).unwrap_err();
    let DatasetError::Schema { field, message, .. } = &error else {
        panic!("{error}");
    };
    assert_eq!(field, "episodes[0].info");
    assert!(message.starts_with("missing field `object_id`"), "{error}");
    assert!(error.to_string().contains("val_unseen.json.gz"), "{error}");
}

#[test]
fn an_audio_goal_with_no_object_near_it_is_an_error() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    // (2.8, 0.2) is 1.55 m from the chair's footprint (x up to 1.25) and √(0.9² + 0.8²) = 1.2 m
    // from the bed's corner (3.7, 1): no object within the success distance of 1 m.
    let text =
        fixture_text("soundspaces_audionav.json").replace("[4.5, 0.0, 3.5]", "[2.8, 0.0, 0.2]");
    let path = directory.path().join("far.json.gz");
    write_gzip(&path, &text);
    let error = fixture.read(&path, Task::AudioGoal).unwrap_err();
    let message = error.to_string();
    assert!(
        message.contains("far.json.gz")
            && message.contains("at `episodes[0].info`: missing field `object_id`")
            && message.contains("beyond 1 m"),
        "{message}"
    );
}

#[test]
fn malformed_habitat_files_are_errors_naming_the_file_and_the_json_path() {
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    let pointnav = fixture_text("pointnav_v1.json");
    let ambiguous = SceneNames::new(vec![
        "a/two_rooms.glb".to_owned(),
        "vxn/two_rooms.glb".to_owned(),
        "two_rooms.glb".to_owned(),
    ]);
    let cases: [(&str, String, &SceneNames, &str); 4] = [
        (
            "no episodes",
            r#"{"instruction_vocab": {"word_list": []}}"#.to_owned(),
            &fixture.names,
            "at `.`: missing field `episodes`",
        ),
        (
            "a wrong type",
            pointnav.replace("[2.2, 0.0, 2.0]", r#""kitchen""#),
            &fixture.names,
            "at `episodes[0].start_position`: invalid type: string \"kitchen\", expected an array",
        ),
        (
            "an unknown scene",
            pointnav.replace("vxn/two_rooms.glb", "vxn/three_rooms.glb"),
            &fixture.names,
            "at `episodes[0].scene_id`: unknown scene `data/scene_datasets/vxn/three_rooms.glb`",
        ),
        (
            "an ambiguous scene",
            pointnav,
            &ambiguous,
            "at `episodes[0].scene_id`: scene `data/scene_datasets/vxn/two_rooms.glb` is \
             ambiguous: it ends in the names of scenes vxn/two_rooms.glb, two_rooms.glb",
        ),
    ];
    for (case, text, names, expected) in cases {
        let path = directory.path().join("broken.json.gz");
        write_gzip(&path, &text);
        let defaults = WorldDefaults {
            scenario: &fixture.scenario,
            world: &fixture.world,
        };
        let error = read_episode_file_with_defaults(
            &path,
            Task::ImageGoal,
            Split::ValUnseen,
            names,
            &defaults,
        )
        .unwrap_err()
        .to_string();
        assert!(
            error.starts_with(&path.display().to_string()) && error.contains(expected),
            "{case}: {error}"
        );
    }
}

#[test]
fn run_evaluates_habitat_files_with_the_oracle_at_full_success() {
    let directory = tempfile::tempdir().unwrap();
    Fixture::new(directory.path());
    let scenario_path = directory.path().join("habitat.toml");
    std::fs::write(&scenario_path, scenario_text(directory.path())).unwrap();
    let rows = support::run_report_rows(&scenario_path, &directory.path().join("run"));
    // One row per task, each over the episodes of its fixture: 2, 2, 2 and 1.
    assert_eq!(rows.len(), 4, "{rows:?}");
    let mut episodes: Vec<u64> = rows
        .iter()
        .map(|row| row["episodes"].as_u64().unwrap())
        .collect();
    episodes.sort_unstable();
    assert_eq!(episodes, [1, 2, 2, 2], "{rows:?}");
    for row in rows {
        assert_eq!(row["SR"], 1.0, "{row}");
    }
}

#[test]
fn an_empty_split_file_beside_a_content_folder_reads_the_per_scene_files() {
    // HM3D's layout: `val_unseen.json.gz` with no episodes, and one file per scene in
    // `val_unseen/content/`, here the ObjectNav fixture as the file of scene two_rooms.
    let directory = tempfile::tempdir().unwrap();
    let fixture = Fixture::new(directory.path());
    let split_file = directory.path().join("hm3d/val_unseen/val_unseen.json.gz");
    write_gzip(
        &split_file,
        r#"{"episodes": [], "category_to_task_category_id": {"bed": 1, "sofa": 5}}"#,
    );
    let content = directory.path().join("hm3d/val_unseen/content");
    write_gzip(
        &content.join("two_rooms.json.gz"),
        &fixture_text("objectnav_v1.json"),
    );
    let direct = fixture
        .read(
            &path_of(directory.path(), Task::ObjectGoal),
            Task::ObjectGoal,
        )
        .unwrap();
    assert_eq!(fixture.read(&split_file, Task::ObjectGoal).unwrap(), direct);

    // A second scene file is read after the first, by name; an error in it names it.
    write_gzip(
        &content.join("zz_broken.json.gz"),
        &fixture_text("objectnav_v1.json").replace(r#""sofa""#, r#""sofa_bed""#),
    );
    let error = fixture
        .read(&split_file, Task::ObjectGoal)
        .unwrap_err()
        .to_string();
    assert!(
        error.starts_with(&content.join("zz_broken.json.gz").display().to_string())
            && error.contains("at `goals_by_category.two_rooms.glb_sofa[0].object_category`"),
        "{error}"
    );
}
