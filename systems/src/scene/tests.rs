use std::time::Instant;

use glam::{Vec2, Vec3, Vec3Swizzles};
use vxn_components::{
    ConfigError, ObjectCategory, ObjectInstance, RoomType, Scene, SceneSplit, SemanticClass,
    TriangleLabel,
};

use rand::SeedableRng;

use super::furniture_placer::OBSTRUCTION_HEIGHT;
use super::materials::Surface;
use super::mesh_builder::{Axis, BoundingBox, MeshBuilder, Placement};
use super::room_program::{Group, room_program};
use super::zoned_layout::generate_zoned_layout;
use super::*;

/// The agent's radius (Habitat's default), metres.
const AGENT_RADIUS: f32 = 0.1;
/// Seeds every structural check runs on.
const SEEDS: std::ops::Range<u64> = 0..24;

fn house(config: &HouseConfig, seed: u64) -> Scene {
    generate_house(config, format!("house_{seed}"), SceneSplit::Train, seed)
}

fn normal_of(triangle: [Vec3; 3]) -> Vec3 {
    (triangle[1] - triangle[0]).cross(triangle[2] - triangle[0])
}

/// The world box of an object whose yaw is a multiple of 90°.
fn object_box(object: &ObjectInstance) -> BoundingBox {
    let footprint = object.footprint();
    let min = footprint.iter().fold(Vec2::INFINITY, |a, &b| a.min(b));
    let max = footprint.iter().fold(Vec2::NEG_INFINITY, |a, &b| a.max(b));
    BoundingBox::new(
        Vec3::new(min.x, object.center.y - object.half_extents.y, min.y),
        Vec3::new(max.x, object.center.y + object.half_extents.y, max.y),
    )
}

/// Whether `small` is a cushion resting on the seat or bed `large`: the one overlap allowed.
fn rests_on(small: &ObjectInstance, large: &ObjectInstance) -> bool {
    let supports = [
        ObjectCategory::Sofa,
        ObjectCategory::Seating,
        ObjectCategory::Bed,
    ];
    let (small_box, large_box) = (object_box(small), object_box(large));
    small.category == ObjectCategory::Cushion
        && supports.contains(&large.category)
        && small_box.min.cmpge(large_box.min - 1e-3).all()
        && small_box.max.xz().cmple(large_box.max.xz() + 1e-3).all()
}

/// The distance along a ray to a triangle, if the ray hits it (Möller–Trumbore).
fn ray_hit(origin: Vec3, direction: Vec3, triangle: [Vec3; 3]) -> Option<f32> {
    let edge1 = triangle[1] - triangle[0];
    let edge2 = triangle[2] - triangle[0];
    let p = direction.cross(edge2);
    let determinant = edge1.dot(p);
    if determinant.abs() < 1e-12 {
        return None;
    }
    let to_origin = origin - triangle[0];
    let u = to_origin.dot(p) / determinant;
    let q = to_origin.cross(edge1);
    let v = direction.dot(q) / determinant;
    let distance = edge2.dot(q) / determinant;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && distance > 0.0).then_some(distance)
}

/// The nearest triangle a ray hits: distance and label.
fn first_hit(scene: &Scene, origin: Vec3, direction: Vec3) -> Option<(f32, TriangleLabel)> {
    (0..scene.mesh.triangles.len())
        .filter_map(|index| {
            ray_hit(origin, direction, scene.mesh.triangle(index))
                .map(|distance| (distance, scene.mesh.labels[index]))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

/// Whether an upward floor triangle at y = 0 lies under the floor-plane point.
fn floor_under(scene: &Scene, point: Vec2) -> bool {
    let origin = Vec3::new(point.x, 1.0, point.y);
    (0..scene.mesh.triangles.len()).any(|index| {
        let triangle = scene.mesh.triangle(index);
        scene.mesh.labels[index].class == SemanticClass::Floor
            && normal_of(triangle).y > 0.0
            && triangle.iter().all(|vertex| vertex.y.abs() < 1e-5)
            && ray_hit(origin, Vec3::NEG_Y, triangle).is_some_and(|d| (d - 1.0).abs() < 1e-4)
    })
}

/// The object categories that a primary room of `room_type` always holds: those in every
/// alternative of each request its program requires.
fn guaranteed_categories(room_type: RoomType) -> Vec<ObjectCategory> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(0);
    let mut categories = Vec::new();
    for request in room_program(room_type, true, 20.0, &mut rng) {
        if !request.required {
            continue;
        }
        let in_group = |group: &Group, category| {
            group
                .pieces
                .iter()
                .any(|piece| piece.model.category() == category)
        };
        categories.extend(ObjectCategory::ALL.into_iter().filter(|&category| {
            request
                .alternatives
                .iter()
                .all(|group| in_group(group, category))
        }));
    }
    categories
}

/// The house's gross floor area: its rooms with the walls around them to their centre lines.
fn gross_area(scene: &Scene, config: &HouseConfig) -> f32 {
    scene
        .rooms
        .iter()
        .map(|room| room.bounds.expanded(0.5 * config.wall_thickness).area())
        .sum()
}

fn check_rooms(scene: &Scene, config: &HouseConfig) {
    let family = LayoutFamily::of_seed(scene.seed);
    if family == LayoutFamily::Spine {
        for room_type in RoomType::ALL {
            assert!(
                scene.rooms.iter().any(|room| room.room_type == room_type),
                "{}: no {room_type:?}",
                scene.name
            );
        }
    }
    for room_type in [RoomType::LivingRoom, RoomType::Kitchen, RoomType::Bathroom] {
        assert!(
            scene.rooms.iter().any(|room| room.room_type == room_type),
            "{}: no {room_type:?}",
            scene.name
        );
    }
    let area = gross_area(scene, config);
    assert!(
        (40.0 - 1e-2..=250.0 + 1e-2).contains(&area),
        "{}: {area} m²",
        scene.name
    );
    assert!((3..=14).contains(&scene.rooms.len()), "{}", scene.name);
    for (index, room) in scene.rooms.iter().enumerate() {
        assert_eq!(room.id as usize, index);
        let short_side = room.bounds.size().min_element();
        let least = if room.room_type == RoomType::Hallway {
            1.2
        } else {
            2.2
        };
        assert!(short_side >= least - 1e-4, "{room:?}");
        let half_wall = 0.5 * config.wall_thickness;
        for other in &scene.rooms[index + 1..] {
            // Rooms, walls included, meet at most along their walls' centre lines.
            let (a, b) = (
                room.bounds.expanded(half_wall - 1e-3),
                other.bounds.expanded(half_wall - 1e-3),
            );
            let overlap = a.min.cmplt(b.max).all() && b.min.cmplt(a.max).all();
            assert!(!overlap, "{room:?} overlaps {other:?}");
        }
        assert!(
            floor_under(scene, room.bounds.center()),
            "no floor in {room:?}"
        );
    }
}

fn check_doors(scene: &Scene, config: &HouseConfig) {
    let half_wall = 0.5 * config.wall_thickness;
    for door in &scene.doors {
        assert!(door.width >= 0.8);
        let [first, second] = door.rooms.map(|id| &scene.rooms[id as usize].bounds);
        // The door lies on the wall between its rooms: each room's face is half a wall away,
        // on opposite sides, and the opening fits along both rooms.
        let across = Vec2::new(door.along.y, door.along.x);
        let line = across.dot(door.center);
        let position = door.along.dot(door.center);
        let faces = |rect: &vxn_components::Rect| {
            let (a, b) = (across.dot(rect.min), across.dot(rect.max));
            (a.min(b), a.max(b))
        };
        let (first_faces, second_faces) = (faces(first), faces(second));
        let on_wall = ((first_faces.1 - (line - half_wall)).abs() < 1e-3
            && (second_faces.0 - (line + half_wall)).abs() < 1e-3)
            || ((second_faces.1 - (line - half_wall)).abs() < 1e-3
                && (first_faces.0 - (line + half_wall)).abs() < 1e-3);
        assert!(on_wall, "{door:?} is not on a wall between its rooms");
        for rect in [first, second] {
            let (a, b) = (door.along.dot(rect.min), door.along.dot(rect.max));
            assert!(a.min(b) <= position - 0.5 * door.width);
            assert!(a.max(b) >= position + 0.5 * door.width);
        }
        assert!(floor_under(scene, door.center), "no floor under {door:?}");
    }
    // Every room is reachable from the first through doors.
    let mut reached = vec![false; scene.rooms.len()];
    reached[0] = true;
    for _ in 0..scene.rooms.len() {
        for door in &scene.doors {
            let [a, b] = door.rooms.map(usize::from);
            if reached[a] || reached[b] {
                reached[a] = true;
                reached[b] = true;
            }
        }
    }
    assert!(
        reached.iter().all(|&room| room),
        "{}: door graph not connected",
        scene.name
    );
    let has_door = |first: RoomType, second: RoomType| {
        scene.doors.iter().any(|door| {
            let types = door.rooms.map(|id| scene.rooms[id as usize].room_type);
            types == [first, second] || types == [second, first]
        })
    };
    let has_room = |wanted| scene.rooms.iter().any(|room| room.room_type == wanted);
    if has_room(RoomType::DiningRoom) {
        assert!(has_door(RoomType::Kitchen, RoomType::DiningRoom));
    }
    if LayoutFamily::of_seed(scene.seed) == LayoutFamily::Spine {
        assert!(has_door(RoomType::LivingRoom, RoomType::DiningRoom));
    }
}

fn check_objects(scene: &Scene, config: &HouseConfig) {
    for room in &scene.rooms {
        for category in guaranteed_categories(room.room_type) {
            assert!(
                scene.objects_of(category).next().is_some(),
                "{}: no {category:?} though it has a {:?}",
                scene.name,
                room.room_type
            );
        }
    }
    for (index, object) in scene.objects.iter().enumerate() {
        assert_eq!(object.id as usize, index);
        let quarter_turns = object.yaw / std::f32::consts::FRAC_PI_2;
        assert!((quarter_turns - quarter_turns.round()).abs() < 1e-5);
        let bounds = object_box(object);
        let room = &scene.rooms[object.room as usize].bounds;
        assert!(
            bounds.min.xz().cmpge(room.min - 1e-3).all()
                && bounds.max.xz().cmple(room.max + 1e-3).all(),
            "{object:?} leaves {room:?}"
        );
        assert!(bounds.min.y >= -1e-4 && bounds.max.y <= scene.wall_height);
        for other in &scene.objects[index + 1..] {
            if bounds.overlaps(&object_box(other), 1e-3) {
                assert!(
                    rests_on(object, other) || rests_on(other, object),
                    "{object:?} overlaps {other:?}"
                );
            }
        }
        // Nothing stands within 0.7 m of a door opening, on either side.
        for door in &scene.doors {
            let across = Vec2::new(door.along.y, door.along.x);
            let reach =
                door.along * (0.5 * door.width) + across * (0.5 * config.wall_thickness + 0.7);
            let (a, b) = (door.center - reach, door.center + reach);
            let (zone_min, zone_max) = (a.min(b), a.max(b));
            let blocks =
                bounds.min.xz().cmplt(zone_max).all() && zone_min.cmplt(bounds.max.xz()).all();
            assert!(!blocks, "{object:?} blocks {door:?}");
        }
    }
    // Cushions sit on sofas, seating or beds; hung items are thin and at a plausible height.
    for object in &scene.objects {
        let bounds = object_box(object);
        match object.category {
            ObjectCategory::Cushion => assert!(
                scene.objects.iter().any(|other| rests_on(object, other)),
                "{object:?} rests on nothing"
            ),
            ObjectCategory::Picture => {
                assert!(object.half_extents.z < 0.05 && bounds.min.y > 1.0 && bounds.max.y < 2.3)
            }
            ObjectCategory::Towel => assert!(object.half_extents.z < 0.1 && bounds.min.y > 0.5),
            _ => {}
        }
    }
}

fn check_mesh(scene: &Scene) {
    let mesh = &scene.mesh;
    assert_eq!(mesh.labels.len(), mesh.triangles.len());
    for (index, label) in mesh.labels.iter().enumerate() {
        assert!((label.material as usize) < scene.materials.len());
        let triangle = mesh.triangle(index);
        let normal = normal_of(triangle);
        assert!(
            normal.length() * 0.5 > 1e-6,
            "degenerate triangle {triangle:?}"
        );
        match label.class {
            SemanticClass::Object(category) => {
                let object =
                    &scene.objects[label.instance.expect("furniture has an instance") as usize];
                assert_eq!(object.category, category);
                let bounds = object_box(object);
                for vertex in triangle {
                    assert!(
                        vertex.cmpge(bounds.min - 1e-3).all()
                            && vertex.cmple(bounds.max + 1e-3).all(),
                        "{vertex} outside {object:?}"
                    );
                }
            }
            SemanticClass::Floor => {
                assert!(label.instance.is_none());
                assert!(normal.normalize().y > 0.999 && triangle[0].y == 0.0);
            }
            SemanticClass::Ceiling => {
                assert!(label.instance.is_none());
                assert!(normal.normalize().y < -0.999 && triangle[0].y == scene.wall_height);
            }
            SemanticClass::Wall => assert!(label.instance.is_none()),
        }
    }
    for material in &scene.materials {
        let in_unit = |value: f32| (0.0..=1.0).contains(&value);
        assert!(material.albedo.into_iter().all(in_unit));
        assert!(material.absorption.into_iter().all(in_unit));
        assert!(in_unit(material.scattering));
    }
}

/// Rays from every room's middle: below door height they hit something before leaving the house;
/// above door height they hit the room's own wall, so every room is closed up there.
fn check_enclosure(scene: &Scene) {
    let above_doors = 0.5 * (DOOR_HEIGHT + scene.wall_height);
    for room in &scene.rooms {
        let center = room.bounds.center();
        for direction in [Vec3::X, Vec3::NEG_X, Vec3::Z, Vec3::NEG_Z] {
            let low = Vec3::new(center.x, 1.0, center.y);
            let (distance, _) = first_hit(scene, low, direction).expect("the house is closed");
            let hit = low + direction * distance;
            assert!(
                scene
                    .bounds
                    .expanded(1e-3)
                    .contains(Vec2::new(hit.x, hit.z))
            );

            let high = Vec3::new(center.x, above_doors, center.y);
            let (distance, label) = first_hit(scene, high, direction).expect("the room is closed");
            let to_wall = 0.5
                * Vec2::new(direction.x, direction.z)
                    .abs()
                    .dot(room.bounds.size());
            assert_eq!(label.class, SemanticClass::Wall);
            assert!(
                (distance - to_wall).abs() < 1e-3,
                "{room:?}: wall at {distance}"
            );
        }
    }
}

/// On a fine grid, an agent of radius 0.1 m can walk from the first door to every other door and
/// get within 1 m of every object.
fn check_navigable(scene: &Scene) {
    let cell = 0.05;
    let min = scene.bounds.min;
    let size = scene.bounds.size();
    let (columns, rows) = (
        (size.x / cell).ceil() as usize,
        (size.y / cell).ceil() as usize,
    );
    let center_of =
        |column: usize, row: usize| min + (Vec2::new(column as f32, row as f32) + 0.5) * cell;
    let index_range = |low: Vec2, high: Vec2| {
        let first = ((low - min) / cell).floor().max(Vec2::ZERO);
        let last = ((high - min) / cell).ceil();
        (
            first.x as usize..(last.x.max(0.0) as usize).min(columns),
            first.y as usize..(last.y.max(0.0) as usize).min(rows),
        )
    };
    let mut free = vec![false; columns * rows];
    let mark = |rect: vxn_components::Rect, value: bool, free: &mut Vec<bool>| {
        let (column_range, row_range) = index_range(rect.min, rect.max);
        for row in row_range {
            for column in column_range.clone() {
                if rect.contains(center_of(column, row)) {
                    free[row * columns + column] = value;
                }
            }
        }
    };
    for room in &scene.rooms {
        mark(room.bounds.expanded(-AGENT_RADIUS), true, &mut free);
    }
    for door in &scene.doors {
        let across = Vec2::new(door.along.y, door.along.x);
        let half = door.along * (0.5 * door.width - AGENT_RADIUS) + across * 0.5;
        let (a, b) = (door.center - half, door.center + half);
        mark(
            vxn_components::Rect::new(a.min(b), a.max(b)),
            true,
            &mut free,
        );
    }
    for object in &scene.objects {
        let bounds = object_box(object);
        if bounds.min.y >= OBSTRUCTION_HEIGHT {
            continue;
        }
        let (column_range, row_range) = index_range(
            bounds.min.xz() - AGENT_RADIUS,
            bounds.max.xz() + AGENT_RADIUS,
        );
        for row in row_range {
            for column in column_range.clone() {
                if object.footprint_distance(center_of(column, row)) <= AGENT_RADIUS {
                    free[row * columns + column] = false;
                }
            }
        }
    }
    let cell_of = |point: Vec2| {
        let index = ((point - min) / cell).floor();
        index.y as usize * columns + index.x as usize
    };
    let start = cell_of(scene.doors[0].center);
    assert!(free[start]);
    let mut reached = vec![false; free.len()];
    reached[start] = true;
    let mut frontier = vec![start];
    while let Some(index) = frontier.pop() {
        let (column, row) = (index % columns, index / columns);
        let neighbours = [
            (column > 0).then(|| index - 1),
            (column + 1 < columns).then(|| index + 1),
            (row > 0).then(|| index - columns),
            (row + 1 < rows).then(|| index + columns),
        ];
        for neighbour in neighbours.into_iter().flatten() {
            if free[neighbour] && !reached[neighbour] {
                reached[neighbour] = true;
                frontier.push(neighbour);
            }
        }
    }
    for door in &scene.doors {
        assert!(
            reached[cell_of(door.center)],
            "{}: {door:?} unreachable",
            scene.name
        );
    }
    // Free floor cut off from the doors is at most a speck: a sliver behind a narrow that this
    // grid resolves differently from the generator's checks.
    let cut_off = free
        .iter()
        .zip(&reached)
        .filter(|(free, reached)| **free && !**reached)
        .count();
    assert!(
        cut_off as f32 * cell * cell <= 0.25,
        "{}: {cut_off} cells cut off",
        scene.name
    );
    for object in &scene.objects {
        let bounds = object_box(object);
        let (column_range, row_range) = index_range(bounds.min.xz() - 1.0, bounds.max.xz() + 1.0);
        let near = row_range.into_iter().any(|row| {
            column_range.clone().any(|column| {
                reached[row * columns + column]
                    && object.footprint_distance(center_of(column, row)) <= 1.0
            })
        });
        assert!(near, "{}: {object:?} cannot be approached", scene.name);
    }
}

fn check_house(scene: &Scene, config: &HouseConfig) {
    check_rooms(scene, config);
    check_doors(scene, config);
    check_objects(scene, config);
    check_mesh(scene);
    check_enclosure(scene);
    check_navigable(scene);
}

#[test]
fn primitives_are_closed_outward_and_inside_their_box() {
    let label = TriangleLabel {
        class: SemanticClass::Wall,
        material: 0,
        instance: None,
    };
    let local = BoundingBox::new(Vec3::new(-0.3, 0.0, -0.2), Vec3::new(0.3, 0.5, 0.2));
    let placement = Placement {
        quarter_turns: 1,
        translation: Vec3::new(2.0, 1.0, -3.0),
    };
    let world = placement.apply_to_box(local);
    let builds: [&dyn Fn(&mut MeshBuilder); 7] = [
        &|mesh| mesh.cuboid(&placement, local, [label; 6]),
        &|mesh| mesh.cylinder(&placement, local, Axis::X, label),
        &|mesh| mesh.cylinder(&placement, local, Axis::Y, label),
        &|mesh| mesh.cylinder(&placement, local, Axis::Z, label),
        &|mesh| mesh.frustum(&placement, local, Axis::Y, [0.5, 1.0], label),
        &|mesh| mesh.frustum(&placement, local, Axis::Y, [1.0, 0.0], label),
        &|mesh| mesh.ellipsoid(&placement, local, label),
    ];
    for build in builds {
        let mut builder = MeshBuilder::default();
        build(&mut builder);
        let mesh = builder.finish();
        let mut volume = 0.0;
        for index in 0..mesh.triangles.len() {
            let triangle = mesh.triangle(index);
            let normal = normal_of(triangle);
            assert!(normal.length() > 1e-6);
            let centroid = (triangle[0] + triangle[1] + triangle[2]) / 3.0;
            assert!(
                normal.dot(centroid - world.center()) > 0.0,
                "inward triangle"
            );
            // The divergence theorem: a closed outward surface encloses a positive volume.
            volume += (triangle[0] - world.center()).dot(normal) / 6.0;
            for vertex in triangle {
                assert!(
                    vertex.cmpge(world.min - 1e-5).all() && vertex.cmple(world.max + 1e-5).all()
                );
            }
        }
        let box_volume = (world.max - world.min).element_product();
        assert!(
            volume > 0.2 * box_volume && volume <= box_volume * 1.0001,
            "{volume}"
        );
    }
}

#[test]
fn same_seed_same_house_and_different_seeds_differ() {
    let config = HouseConfig::default();
    let first = house(&config, 7);
    assert_eq!(first, house(&config, 7));
    let layouts: Vec<_> = (0..6).map(|seed| house(&config, seed).rooms).collect();
    for (index, layout) in layouts.iter().enumerate() {
        for other in &layouts[index + 1..] {
            assert_ne!(layout, other);
        }
    }
}

#[test]
fn houses_are_complete_consistent_and_navigable() {
    let config = HouseConfig::default();
    for seed in SEEDS {
        check_house(&house(&config, seed), &config);
    }
}

#[test]
fn extreme_configurations_still_give_valid_houses() {
    let configs = [
        HouseConfig {
            wall_thickness: 0.3,
            wall_height: 2.3,
            door_width: 1.2,
            min_extra_rooms: 2,
            max_extra_rooms: 2,
            furniture_density: 2.0,
        },
        HouseConfig {
            wall_thickness: 0.05,
            wall_height: 4.0,
            door_width: 0.8,
            min_extra_rooms: 0,
            max_extra_rooms: 0,
            furniture_density: 0.0,
        },
        HouseConfig {
            wall_thickness: f32::NAN,
            wall_height: 100.0,
            door_width: -1.0,
            min_extra_rooms: 9,
            max_extra_rooms: 5,
            furniture_density: f32::INFINITY,
        },
    ];
    for config in configs {
        let clamped = config.clamped();
        for seed in 0..6 {
            check_house(&house(&config, seed), &clamped);
        }
    }
}

#[test]
fn library_orders_names_and_seeds_scenes_whatever_the_thread_count() {
    let config = WorldConfig {
        train_scenes: 3,
        val_unseen_scenes: 2,
        ..WorldConfig::default()
    };
    let library = SceneLibrary::generate(&config, 42);
    let names: Vec<&str> = library
        .scenes
        .iter()
        .map(|scene| scene.name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "house_train_000",
            "house_train_001",
            "house_train_002",
            "house_val_unseen_000",
            "house_val_unseen_001"
        ]
    );
    assert_eq!(
        library.scene_ids(SceneSplit::Train).collect::<Vec<_>>(),
        [0, 1, 2]
    );
    assert_eq!(
        library.scene_ids(SceneSplit::ValUnseen).collect::<Vec<_>>(),
        [3, 4]
    );
    assert_eq!(library.find("house_val_unseen_001"), Some(4));
    assert_eq!(library.find("house_val_unseen_002"), None);
    assert_eq!(
        library.get(4).map(|scene| scene.split),
        Some(SceneSplit::ValUnseen)
    );
    let mut seeds: Vec<u64> = library.scenes.iter().map(|scene| scene.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), 5);
    assert_ne!(library, SceneLibrary::generate(&config, 43));

    let single_thread = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    assert_eq!(
        single_thread.install(|| SceneLibrary::generate(&config, 42)),
        library
    );
}

#[test]
fn library_rejects_duplicate_names_and_reports_failing_sources() {
    struct Broken;
    impl SceneSource for Broken {
        fn load(&self) -> Result<Scene, SceneError> {
            Err(SceneError::File(
                ConfigError::whole("truncated file").in_file("broken.glb", None),
            ))
        }
    }
    let house = |name: &str| {
        Box::new(ProceduralHouse {
            config: HouseConfig::default(),
            name: name.to_owned(),
            split: SceneSplit::Train,
            seed: 1,
        }) as Box<dyn SceneSource>
    };
    let duplicate = SceneLibrary::load(&[house("a"), house("a")]);
    assert!(matches!(duplicate, Err(SceneError::DuplicateName { name }) if name == "a"));
    let broken = SceneLibrary::load(&[house("a"), Box::new(Broken)]);
    let message = broken.expect_err("the broken source fails").to_string();
    assert!(message.contains("broken.glb"), "{message}");
}

/// The material of the upward floor triangle at y = 0 under the floor-plane point, if any.
fn floor_material_under(scene: &Scene, point: Vec2) -> Option<vxn_components::MaterialId> {
    let origin = Vec3::new(point.x, 1.0, point.y);
    (0..scene.mesh.triangles.len()).find_map(|index| {
        let triangle = scene.mesh.triangle(index);
        let label = scene.mesh.labels[index];
        let under = label.class == SemanticClass::Floor
            && normal_of(triangle).y > 0.0
            && ray_hit(origin, Vec3::NEG_Y, triangle).is_some_and(|d| (d - 1.0).abs() < 1e-4);
        under.then_some(label.material)
    })
}

#[test]
fn curtains_hang_on_outside_walls_facing_their_rooms_and_rugs_lie_on_hard_floors() {
    let config = HouseConfig::default();
    for seed in SEEDS {
        let scene = house(&config, seed);
        let mut curtained_rooms = Vec::new();
        for index in 0..scene.mesh.triangles.len() {
            if scene.mesh.labels[index].material != Surface::Curtain.id() {
                continue;
            }
            let triangle = scene.mesh.triangle(index);
            assert_eq!(scene.mesh.labels[index].class, SemanticClass::Wall);
            assert!(triangle.iter().all(|v| v.y > 0.0 && v.y <= DOOR_HEIGHT));
            let normal = normal_of(triangle).normalize();
            assert!(normal.y.abs() < 1e-5, "seed {seed}: {normal}");
            let centroid = (triangle[0] + triangle[1] + triangle[2]) / 3.0;
            // In front is the room; a wall's thickness behind is outside the house.
            let front = (centroid + 0.05 * normal).xz();
            let behind = (centroid - config.wall_thickness * normal).xz();
            let room = scene.room_at(front);
            assert!(room.is_some(), "seed {seed}: a curtain faces no room");
            assert!(!in_a_cell(&scene, &config, behind), "seed {seed}");
            curtained_rooms.extend(room);
        }
        assert!(!curtained_rooms.is_empty(), "seed {seed}: no curtain");
        for room in &scene.rooms {
            let expected = match Surface::rug_of(room.room_type) {
                Some(rug) if room.bounds.size().min_element() >= 1.1 => rug,
                _ => Surface::floor_of(room.room_type),
            };
            let middle = floor_material_under(&scene, room.bounds.center());
            assert_eq!(middle, Some(expected.id()), "seed {seed}: {room:?}");
            let corner = room.bounds.min + 0.1;
            let floor = Surface::floor_of(room.room_type).id();
            assert_eq!(floor_material_under(&scene, corner), Some(floor));
        }
    }
}

#[test]
fn typical_house_summary() {
    let config = HouseConfig::default();
    let started = Instant::now();
    let scenes: Vec<Scene> = (0..20).map(|seed| house(&config, seed)).collect();
    let per_house = started.elapsed().as_secs_f64() / scenes.len() as f64;
    for scene in &scenes {
        let size = scene.bounds.size();
        eprintln!(
            "{} ({}): {:.1} m × {:.1} m, {:.0} m², {} rooms, {} doors, {} objects, {} triangles",
            scene.name,
            LayoutFamily::of_seed(scene.seed).name(),
            size.x,
            size.y,
            gross_area(scene, &config),
            scene.rooms.len(),
            scene.doors.len(),
            scene.objects.len(),
            scene.mesh.triangles.len()
        );
        assert!(scene.mesh.triangles.len() < 100_000);
    }
    eprintln!("{:.1} ms per house", per_house * 1e3);
}

/// Seeds of houses of `family`, from the start of the seed range.
fn seeds_of(family: LayoutFamily, count: usize) -> Vec<u64> {
    (0..)
        .filter(|&seed| LayoutFamily::of_seed(seed) == family)
        .take(count)
        .collect()
}

/// Whether a floor-plane point lies in some room's cell (the room with its walls to their centre
/// lines).
fn in_a_cell(scene: &Scene, config: &HouseConfig, point: Vec2) -> bool {
    scene.rooms.iter().any(|room| {
        room.bounds
            .expanded(0.5 * config.wall_thickness)
            .contains(point)
    })
}

/// The bounds of the outer walls' centre lines.
fn outline_bounds(scene: &Scene, config: &HouseConfig) -> vxn_components::Rect {
    scene.bounds.expanded(-0.5 * config.wall_thickness)
}

#[test]
fn every_family_gives_valid_houses_of_its_own_kind() {
    let config = HouseConfig::default();
    for family in LayoutFamily::ALL {
        for seed in seeds_of(family, 8) {
            let scene = house(&config, seed);
            check_house(&scene, &config);
            let has_hallway = scene
                .rooms
                .iter()
                .any(|room| room.room_type == RoomType::Hallway);
            // Only the spine has a hallway: a zoned family never fell back to it here.
            assert_eq!(
                has_hallway,
                family == LayoutFamily::Spine,
                "{family:?} {seed}"
            );
        }
    }
}

#[test]
fn open_plans_join_living_dining_and_kitchen_into_one_space() {
    let config = HouseConfig::default();
    let living_space = [
        RoomType::LivingRoom,
        RoomType::DiningRoom,
        RoomType::Kitchen,
    ];
    for seed in seeds_of(LayoutFamily::OpenPlan, 12) {
        let scene = house(&config, seed);
        let in_space = |id: u16| living_space.contains(&scene.rooms[id as usize].room_type);
        let rooms: Vec<u16> = (0..scene.rooms.len() as u16)
            .filter(|&id| in_space(id))
            .collect();
        assert_eq!(rooms.len(), 3, "{}", scene.name);
        // Openings between them take up all of their shared wall but the jambs at its ends.
        let openings: Vec<_> = scene
            .doors
            .iter()
            .filter(|door| door.rooms.iter().all(|&id| in_space(id)))
            .collect();
        for opening in &openings {
            let [a, b] = opening.rooms.map(|id| scene.rooms[id as usize].bounds);
            let half_wall = 0.5 * config.wall_thickness;
            let shared = if opening.along.x == 1.0 {
                a.max.x.min(b.max.x) - a.min.x.max(b.min.x)
            } else {
                a.max.y.min(b.max.y) - a.min.y.max(b.min.y)
            } + 2.0 * half_wall;
            assert!(
                opening.width >= shared - 2.0 * (half_wall + 0.15) - 1e-3,
                "{}: {opening:?} leaves wall",
                scene.name
            );
        }
        // The openings alone join the three.
        let mut joined = vec![rooms[0]];
        for _ in 0..3 {
            for opening in &openings {
                if opening.rooms.iter().any(|id| joined.contains(id)) {
                    joined.extend(opening.rooms);
                }
            }
        }
        assert!(rooms.iter().all(|id| joined.contains(id)), "{}", scene.name);
    }
}

#[test]
fn subdivided_houses_follow_their_adjacency_program() {
    let config = HouseConfig::default();
    for seed in seeds_of(LayoutFamily::Subdivided, 16) {
        let scene = house(&config, seed);
        let type_of = |id: u16| scene.rooms[id as usize].room_type;
        let count = |wanted| {
            scene
                .rooms
                .iter()
                .filter(|room| room.room_type == wanted)
                .count()
        };
        let joined = |id: u16, other: RoomType| {
            scene
                .doors
                .iter()
                .filter(|door| door.rooms.contains(&id))
                .any(|door| {
                    door.rooms
                        .iter()
                        .any(|&room| room != id && type_of(room) == other)
                })
        };
        // Every bathroom opens onto a bedroom while there are bedrooms to pair them with.
        let suites = (0..scene.rooms.len() as u16)
            .filter(|&id| type_of(id) == RoomType::Bathroom && joined(id, RoomType::Bedroom))
            .count();
        let bedrooms = count(RoomType::Bedroom);
        assert!(
            suites >= bedrooms.min(count(RoomType::Bathroom)),
            "{}: {suites} bathrooms off bedrooms",
            scene.name
        );
        // The kitchen opens onto the dining room, or onto the living room without one.
        let kitchen = (0..scene.rooms.len() as u16)
            .find(|&id| type_of(id) == RoomType::Kitchen)
            .expect("a kitchen");
        let neighbour = if count(RoomType::DiningRoom) > 0 {
            RoomType::DiningRoom
        } else {
            RoomType::LivingRoom
        };
        assert!(joined(kitchen, neighbour), "{}", scene.name);
    }
}

#[test]
fn l_shaped_outlines_miss_one_corner_and_courtyards_enclose_a_hole() {
    let config = HouseConfig::default();
    for (family, seeds) in [
        (LayoutFamily::LShaped, seeds_of(LayoutFamily::LShaped, 12)),
        (
            LayoutFamily::Courtyard,
            seeds_of(LayoutFamily::Courtyard, 12),
        ),
    ] {
        for seed in seeds {
            let scene = house(&config, seed);
            let outline = outline_bounds(&scene, &config);
            let inside_corners = [
                outline.min,
                Vec2::new(outline.max.x, outline.min.y),
                outline.max,
                Vec2::new(outline.min.x, outline.max.y),
            ]
            .map(|corner| corner + (outline.center() - corner).signum() * 0.01);
            let covered = inside_corners
                .iter()
                .filter(|&&corner| in_a_cell(&scene, &config, corner))
                .count();
            let open_area = outline.area() - gross_area(&scene, &config);
            match family {
                LayoutFamily::LShaped => {
                    assert_eq!(covered, 3, "{}", scene.name);
                    assert!(open_area > 4.0, "{}: {open_area}", scene.name);
                }
                _ => {
                    assert_eq!(covered, 4, "{}", scene.name);
                    assert!(open_area >= 9.0 - 1e-2, "{}: {open_area}", scene.name);
                    // The outline's centre is outside every room, yet rooms lie all around it.
                    let center = outline.center();
                    assert!(!in_a_cell(&scene, &config, center), "{}", scene.name);
                    for direction in [Vec2::X, Vec2::NEG_X, Vec2::Y, Vec2::NEG_Y] {
                        let hits = (1..400).any(|step| {
                            in_a_cell(&scene, &config, center + direction * (0.05 * step as f32))
                        });
                        assert!(hits, "{}: open towards {direction}", scene.name);
                    }
                }
            }
        }
    }
}

#[test]
fn house_sizes_and_room_counts_vary_over_their_ranges() {
    let config = HouseConfig::default();
    let scenes: Vec<Scene> = (0..60).map(|seed| house(&config, seed)).collect();
    let areas: Vec<f32> = scenes
        .iter()
        .map(|scene| gross_area(scene, &config))
        .collect();
    let rooms: Vec<usize> = scenes.iter().map(|scene| scene.rooms.len()).collect();
    let least_area = areas.iter().copied().fold(f32::INFINITY, f32::min);
    let most_area = areas.iter().copied().fold(0.0, f32::max);
    assert!((40.0 - 1e-2..70.0).contains(&least_area), "{least_area}");
    assert!((170.0..=250.0 + 1e-2).contains(&most_area), "{most_area}");
    let (fewest, most) = (rooms.iter().min().unwrap(), rooms.iter().max().unwrap());
    assert!(
        (3..=5).contains(fewest) && (12..=14).contains(most),
        "{fewest} to {most}"
    );
    // Some houses lack some room types, and across the houses every object category appears.
    assert!(scenes.iter().any(|scene| {
        !RoomType::ALL
            .iter()
            .all(|&room_type| scene.rooms.iter().any(|room| room.room_type == room_type))
    }));
    for category in ObjectCategory::ALL {
        assert!(
            scenes
                .iter()
                .any(|scene| scene.objects_of(category).next().is_some()),
            "no {category:?} in any house"
        );
    }
    // Doors join rooms to rooms, not only to a hallway.
    assert!(scenes.iter().any(|scene| {
        scene.doors.iter().any(|door| {
            door.rooms.iter().all(|&id| {
                scene.rooms[id as usize].room_type == RoomType::Bedroom
                    || scene.rooms[id as usize].room_type == RoomType::Bathroom
            })
        })
    }));
}

#[test]
fn zoned_families_rarely_fall_back_to_the_spine() {
    let wide_doors = HouseConfig {
        wall_thickness: 0.3,
        door_width: 1.2,
        ..HouseConfig::default()
    };
    // With the defaults every draw here succeeds; the thickest walls with the widest doors need
    // longer shared walls, and one L-shaped house in these 100 falls back.
    for (config, most_failures) in [(HouseConfig::default(), 0), (wide_doors, 2)] {
        for family in LayoutFamily::ALL {
            if family == LayoutFamily::Spine {
                continue;
            }
            let failures = (0..100)
                .filter(|&seed| {
                    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
                    generate_zoned_layout(family, &config, &mut rng).is_none()
                })
                .count();
            assert!(
                failures <= most_failures,
                "{family:?} with {config:?}: {failures} of 100 fell back"
            );
        }
    }
}
