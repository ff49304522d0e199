//! Scenes that are files: houses exported as GLB by `vxn-engine scene export` load back with the
//! same navigation grid and the same panoramas; a GLB written by another library (trimesh)
//! loads, navigates and renders; episode files whose `scene_id`s name GLB files load those
//! files, with Habitat's conventions for positions and rotations.

mod support;

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use vxn_components::{ObjectCategory, RoomType, Split, Task};
use vxn_engine::dataset::{episode_file_path, read_episode_file};
use vxn_engine::scenario::Scenario;
use vxn_engine::world_data::WorldData;
use vxn_systems::navigation::NavigationGrid;
use vxn_systems::render::{PanoramaCamera, RenderConfig, SceneRaycaster, render_view};

/// The trimesh fixture: two rooms, a bed, a chair and a sofa, one textured wall.
fn fixture_directory() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/data/trimesh_scene")
}

/// A scenario of the small test world, with `world_tail` appended to its `[world]` table.
fn scenario_with_world(world_tail: &str) -> Scenario {
    let text = support::small_scenario_text(4).replace(
        "val_unseen_scenes = 2\n",
        &format!("val_unseen_scenes = 2\n{world_tail}"),
    );
    Scenario::parse(&text, Path::new("gltf-test.toml")).expect("the test scenario is valid")
}

/// Asserts that two grids mark the same cells navigable, cell by cell.
fn assert_same_grid(original: &NavigationGrid, loaded: &NavigationGrid, scene: &str) {
    assert_eq!(original.dimensions(), loaded.dimensions(), "{scene}");
    assert_eq!(original.bounds(), loaded.bounds(), "{scene}");
    assert_eq!(original.island_count(), loaded.island_count(), "{scene}");
    let (columns, rows) = original.dimensions();
    let cell = original.cell_size();
    let min = original.bounds().min;
    for row in 0..rows {
        for column in 0..columns {
            let centre = min + (Vec2::new(column as f32, row as f32) + 0.5) * cell;
            assert_eq!(
                original.is_navigable(centre),
                loaded.is_navigable(centre),
                "{scene}: cell ({column}, {row})"
            );
        }
    }
}

#[test]
fn exported_houses_load_back_with_the_same_grids_and_panoramas() {
    let directory = tempfile::tempdir().unwrap();
    let scenario_path = directory.path().join("small.toml");
    std::fs::write(&scenario_path, support::small_scenario_text(4)).unwrap();
    let exported = directory.path().join("houses");
    let output = support::vxn_engine(
        &[
            "scene".as_ref(),
            "export".as_ref(),
            scenario_path.as_os_str(),
            "--output".as_ref(),
            exported.as_os_str(),
        ],
        "2",
    );
    support::assert_success(&output);

    let original = WorldData::build(&support::small_scenario(4)).unwrap();
    let file_of = |name: &str| format!("\"{name}.glb\"");
    let list = |prefix: &str| {
        original
            .scenes
            .scenes
            .iter()
            .filter(|scene| scene.name.starts_with(prefix))
            .map(|scene| file_of(&scene.name))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let loaded_scenario = scenario_with_world(&format!(
        "[world.scene_files]\ndirectory = {:?}\ntrain = [{}]\nval_unseen = [{}]\n",
        exported.display().to_string(),
        list("house_train"),
        list("house_val_unseen"),
    ));
    let loaded = WorldData::build(&loaded_scenario).unwrap();
    assert_eq!(loaded.scenes.scenes.len(), original.scenes.scenes.len());

    let config = RenderConfig {
        rgb_resolution: 32,
        depth_resolution: 32,
        ..RenderConfig::default()
    };
    let camera_height = loaded_scenario.agent.camera_height;
    for (id, (before, after)) in original
        .scenes
        .scenes
        .iter()
        .zip(&loaded.scenes.scenes)
        .enumerate()
    {
        assert_eq!(after.name, format!("{}.glb", before.name));
        assert_eq!(after.split, before.split);
        assert_eq!(after.materials, before.materials, "{}", before.name);
        assert_eq!(after.mesh.triangles.len(), before.mesh.triangles.len());
        assert_eq!(after.rooms.len(), before.rooms.len(), "{}", before.name);
        for (room_before, room_after) in before.rooms.iter().zip(&after.rooms) {
            assert_eq!(room_after.room_type, room_before.room_type);
        }
        let categories = |scene: &vxn_components::Scene| {
            let mut categories: Vec<ObjectCategory> =
                scene.objects.iter().map(|object| object.category).collect();
            categories.sort();
            categories
        };
        assert_eq!(categories(after), categories(before), "{}", before.name);
        let grid = original.navigation.grid(id as u32);
        assert_same_grid(grid, loaded.navigation.grid(id as u32), &before.name);

        // Panoramas from a few navigable points, facing a few ways.
        let raycasters = [SceneRaycaster::new(before), SceneRaycaster::new(after)];
        let island = grid.largest_island().unwrap();
        let mut random = <rand_pcg::Pcg64Mcg as rand::SeedableRng>::seed_from_u64(id as u64);
        for view in 0..3 {
            let point = grid.sample_point(island, &mut random);
            let camera = PanoramaCamera {
                scene: id as u32,
                position: Vec3::new(point.x, camera_height, point.y),
                yaw: view as f32 * 2.1,
            };
            for sub_view in [0, 4, 8] {
                let [first, second] = raycasters
                    .each_ref()
                    .map(|raycaster| render_view(raycaster, &camera, sub_view, &config, 0, 0));
                assert_eq!(first.rgb, second.rgb, "{} view {view}", before.name);
                assert_eq!(first.depth, second.depth, "{} view {view}", before.name);
            }
        }
    }
}

/// A scenario whose scenes are copies of the trimesh fixture, `train/two_rooms.glb` and
/// `val_unseen/two_rooms.glb` under `directory`, with `tail` appended.
fn fixture_scenario_text(directory: &Path, tail: &str) -> String {
    for split in ["train", "val_unseen"] {
        let folder = directory.join(split);
        std::fs::create_dir_all(&folder).unwrap();
        for file in ["two_rooms.glb", "two_rooms.labels.json"] {
            std::fs::copy(fixture_directory().join(file), folder.join(file)).unwrap();
        }
    }
    format!(
        r#"
name = "gltf-fixture"
seed = 5

[world.scene_files]
directory = {:?}
train = ["train/two_rooms.glb"]
val_unseen = ["val_unseen/two_rooms.glb"]

[render]
rgb_resolution = 16
depth_resolution = 16
{tail}"#,
        directory.display().to_string()
    )
}

#[test]
fn a_glb_written_by_trimesh_loads_navigates_and_renders() {
    let directory = tempfile::tempdir().unwrap();
    let text = fixture_scenario_text(directory.path(), "");
    let scenario = Scenario::parse(&text, Path::new("fixture.toml")).unwrap();
    let world = WorldData::build(&scenario).unwrap();
    let scene = &world.scenes.scenes[1];
    assert_eq!(scene.name, "val_unseen/two_rooms.glb");
    let mut room_types: Vec<RoomType> = scene.rooms.iter().map(|room| room.room_type).collect();
    room_types.sort();
    assert_eq!(room_types, [RoomType::Bedroom, RoomType::Kitchen]);
    let mut categories: Vec<ObjectCategory> =
        scene.objects.iter().map(|object| object.category).collect();
    categories.sort();
    let mut expected = vec![
        ObjectCategory::Bed,
        ObjectCategory::Chair,
        ObjectCategory::Sofa,
    ];
    expected.sort();
    assert_eq!(categories, expected);
    // The bed's box is turned a quarter about +y by its node: 1.6 m along x, 2 m along z.
    let bed = scene
        .objects
        .iter()
        .find(|object| object.category == ObjectCategory::Bed)
        .unwrap();
    assert!(
        (bed.center - Vec3::new(4.5, 0.25, 2.0)).length() < 1e-5,
        "{bed:?}"
    );
    assert!(
        (bed.half_extents - Vec3::new(0.8, 0.25, 1.0)).length() < 1e-5,
        "{bed:?}"
    );
    assert_eq!(
        scene.textures.len(),
        1,
        "the wallpaper's checkerboard is read"
    );
    assert_eq!((scene.textures[0].width, scene.textures[0].height), (8, 8));

    // The two rooms are one island through the doorway.
    let grid = world.navigation.grid(1);
    assert_eq!(grid.island_count(), 1, "one island through the doorway");
    assert!(grid.is_navigable(Vec2::new(2.2, 2.0)) && grid.is_navigable(Vec2::new(5.0, 3.5)));

    // The panorama facing the west wall shows the checkerboard's two colours.
    let raycaster = SceneRaycaster::new(scene);
    let config = RenderConfig {
        rgb_resolution: 32,
        depth_resolution: 32,
        ..RenderConfig::default()
    };
    let camera = PanoramaCamera {
        scene: 1,
        position: Vec3::new(1.0, scenario.agent.camera_height, 2.0),
        // Facing −x: yaw +90° turns −z forward counter-clockwise, towards −x.
        yaw: std::f32::consts::FRAC_PI_2,
    };
    let view = render_view(&raycaster, &camera, 0, &config, 0, 0);
    let pixels = || {
        view.rgb
            .chunks_exact(3)
            .map(|pixel| [0, 1, 2].map(|channel| u16::from(pixel[channel])))
    };
    let reddish = pixels()
        .filter(|&[red, green, blue]| red > 60 && red > 2 * green && red > 2 * blue)
        .count();
    let creamy = pixels()
        .filter(|pixel| pixel.iter().all(|&value| value > 120))
        .count();
    assert!(
        reddish > 50 && creamy > 50,
        "dark red {reddish}, cream {creamy} of {} pixels",
        view.rgb.len() / 3
    );

    // Episode files generated on the GLB world name the files; run from them, the oracle
    // succeeds in every episode of every task.
    let dataset = directory.path().join("dataset");
    let scenario_path = directory.path().join("fixture.toml");
    std::fs::write(
        &scenario_path,
        fixture_scenario_text(
            directory.path(),
            &format!(
                "\n[run]\nparallel_episodes = 8\nepisodes_per_task = 4\ndataset = {:?}\noutput = {:?}\n",
                dataset.display().to_string(),
                directory.path().join("run").display().to_string()
            ),
        ),
    )
    .unwrap();
    support::assert_success(&support::vxn_engine(
        &[
            "dataset".as_ref(),
            "generate".as_ref(),
            scenario_path.as_os_str(),
            "--output".as_ref(),
            dataset.as_os_str(),
            "--episodes".as_ref(),
            "4".as_ref(),
        ],
        "2",
    ));
    let names = vxn_engine::episode_sets::scene_names(&world);
    let unseen = read_episode_file(
        &episode_file_path(&dataset, Task::ObjectGoal, Split::ValUnseen),
        Task::ObjectGoal,
        Split::ValUnseen,
        &names,
    )
    .unwrap();
    assert!(unseen.episodes.iter().all(|episode| episode.scene == 1));
    let rows = support::run_report_rows(&scenario_path, &directory.path().join("run"));
    assert_eq!(rows.len(), 8, "{rows:?}");
    for row in rows {
        assert_eq!(row["SR"], 1.0, "{row}");
        assert_eq!(row["episodes"], 4, "{row}");
    }
}

#[test]
fn an_episode_file_naming_a_glb_loads_it_with_habitats_conventions() {
    // A PointNav episode in the fixture, written by hand: start in the kitchen at (2.2, 0, 2)
    // facing +x, towards the doorway, that is yaw −90° (yaw 0 faces −z, and positive yaw turns
    // counter-clockwise seen from above, towards −x), whose quaternion about +y is
    // [0, sin(−45°), 0, cos(−45°)]; the goal in the bedroom at (5, 0, 3.5).
    let directory = tempfile::tempdir().unwrap();
    let text = fixture_scenario_text(directory.path(), "");
    let scenario = Scenario::parse(&text, Path::new("fixture.toml")).unwrap();
    let world = WorldData::build(&scenario).unwrap();
    let names = vxn_engine::episode_sets::scene_names(&world);
    let path = episode_file_path(directory.path(), Task::ImageGoal, Split::ValUnseen);
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    let half = std::f64::consts::FRAC_1_SQRT_2;
    let episode = serde_json::json!({
        "vxn": {"format": "vxn-habitat-episodes", "version": 1, "task": "image_goal",
                "split": "val_unseen", "success_distance": 1.0},
        "episodes": [{
            "episode_id": 0, "scene_id": "val_unseen/two_rooms.glb",
            "start_position": [2.2, 0.0, 2.0], "start_rotation": [0.0, -half, 0.0, half],
            "info": {"geodesic_distance": 3.3, "euclidean_distance": 3.18, "sound": "bed.wav",
                     "sound_source": {"object_id": 0, "position": [5.0, 0.0, 3.5], "sound_id": 0},
                     "goal_image_pose": {"position": [5.0, 0.0, 3.5], "rotation": [0.0, 0.0, 0.0, 1.0]}},
            "goals": [{"position": [5.0, 0.0, 3.5], "radius": 1.0}],
            "shortest_paths": [[
                {"position": [2.2, 0.0, 2.0], "rotation": [0.0, -half, 0.0, half], "action": null},
                {"position": [5.0, 0.0, 3.5], "rotation": [0.0, -half, 0.0, half], "action": null}
            ]]
        }]
    });
    let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
    std::io::Write::write_all(&mut encoder, episode.to_string().as_bytes()).unwrap();
    std::fs::write(&path, encoder.finish().unwrap()).unwrap();

    let file = read_episode_file(&path, Task::ImageGoal, Split::ValUnseen, &names).unwrap();
    let read = &file.episodes[0];
    assert_eq!(read.scene, 1);
    assert_eq!(read.start_position, Vec3::new(2.2, 0.0, 2.0));
    assert!(
        (read.start_yaw + std::f32::consts::FRAC_PI_2).abs() < 1e-6,
        "{}",
        read.start_yaw
    );
    let forward = vxn_components::forward_of(read.start_yaw);
    assert!((forward - Vec2::new(1.0, 0.0)).length() < 1e-6, "{forward}");
    // The start and the goal are navigable points of the loaded GLB.
    assert_eq!(
        read.goal,
        vxn_components::EpisodeGoal::Point {
            position: Vec3::new(5.0, 0.0, 3.5)
        }
    );
    // The start and the goal are navigable points of the loaded GLB, and the episode is
    // solvable there: the engine's own check accepts it.
    let grid = world.navigation.grid(1);
    assert!(grid.is_navigable(Vec2::new(2.2, 2.0)));
    assert!(grid.is_navigable(Vec2::new(5.0, 3.5)));
    vxn_engine::episode_sets::load_episode_file(
        &path,
        &scenario,
        &world,
        Task::ImageGoal,
        Split::ValUnseen,
    )
    .unwrap();
}

#[test]
fn a_missing_or_misnamed_scene_file_is_an_error_naming_it() {
    let directory = tempfile::tempdir().unwrap();
    let text = fixture_scenario_text(directory.path(), "");
    // `run` on the fixture scenario with its val_unseen file renamed: fails, and says why.
    let error_with_file = |file: &str| {
        let path = directory.path().join("renamed.toml");
        std::fs::write(&path, text.replace("val_unseen/two_rooms.glb", file)).unwrap();
        let output = support::vxn_engine(&["run".as_ref(), path.as_os_str()], "2");
        let stderr = String::from_utf8_lossy(&output.stderr).into_owned();
        assert_eq!(output.status.code(), Some(1), "{stderr}");
        stderr
    };
    let absent = directory.path().join("val_unseen/absent.glb");
    let stderr = error_with_file("val_unseen/absent.glb");
    assert!(stderr.contains(&absent.display().to_string()), "{stderr}");
    let stderr = error_with_file("val_unseen/two_rooms.obj");
    assert!(
        stderr.contains("world.scene_files.val_unseen[0]") && stderr.contains(".glb or .gltf"),
        "{stderr}"
    );
}
