//! Test fixtures: a hand-made house and an independent check that an instruction is true of its
//! path.

use std::sync::{Arc, OnceLock};

use glam::{Vec2, Vec3};
use vxn_components::{
    AgentBody, Door, ObjectCategory, ObjectInstance, Rect, Room, RoomType, Scene, SceneSplit,
    SemanticClass, TriangleMesh, forward_of,
};

use crate::navigation::test_scenes as builders;
use crate::navigation::{NavigationConfig, NavigationGrid};
use crate::scene::{HouseConfig, generate_house};

use super::{InstructionConfig, RouteInstruction, TurnDirection, Vocabulary};

/// A bedroom (x 0–4, z 0–4) opening east into a hallway (x 4.2–10, z 0–2) that opens north into a
/// kitchen (x 4.2–10, z 2.2–6); walls are 0.2 m thick. A bed and a cabinet in the bedroom, a plant
/// in the hallway, a counter along the kitchen's east wall and a table in the kitchen.
pub fn small_house() -> Scene {
    let room = |id, room_type, min: [f32; 2], max: [f32; 2]| Room {
        id,
        room_type,
        bounds: Rect::new(Vec2::from(min), Vec2::from(max)),
    };
    let object = |id, category, room, center: [f32; 3], half_extents: [f32; 3]| ObjectInstance {
        id,
        category,
        room,
        center: Vec3::from(center),
        half_extents: Vec3::from(half_extents),
        yaw: 0.0,
    };
    let objects = vec![
        object(0, ObjectCategory::Bed, 0, [1.5, 0.3, 2.0], [1.0, 0.3, 0.8]),
        object(
            1,
            ObjectCategory::Plant,
            1,
            [7.0, 0.5, 0.3],
            [0.2, 0.5, 0.2],
        ),
        object(
            2,
            ObjectCategory::Counter,
            2,
            [9.5, 0.45, 4.0],
            [0.3, 0.45, 1.0],
        ),
        object(
            3,
            ObjectCategory::Table,
            2,
            [6.5, 0.375, 4.2],
            [0.6, 0.375, 0.4],
        ),
        object(
            4,
            ObjectCategory::Cabinet,
            0,
            [0.4, 0.5, 0.4],
            [0.3, 0.5, 0.3],
        ),
    ];
    let wall = |min: [f32; 2], max: [f32; 2]| builders::wall(Vec2::from(min), Vec2::from(max));
    let mut parts = vec![
        builders::floor(Vec2::new(-0.2, -0.2), Vec2::new(10.2, 6.2)),
        // The outer walls, and the solid block north of the bedroom.
        wall([-0.2, -0.2], [10.2, 0.0]),
        wall([-0.2, 6.0], [10.2, 6.2]),
        wall([-0.2, -0.2], [0.0, 6.2]),
        wall([10.0, -0.2], [10.2, 6.2]),
        wall([-0.2, 4.0], [4.2, 6.2]),
        // The bedroom's east wall with its door at z 0.55–1.45.
        wall([4.0, 0.0], [4.2, 0.55]),
        wall([4.0, 1.45], [4.2, 4.0]),
        // The wall between hallway and kitchen with its door at x 8.55–9.45.
        wall([4.2, 2.0], [8.55, 2.2]),
        wall([9.45, 2.0], [10.0, 2.2]),
    ];
    parts.extend(objects.iter().map(|object| {
        builders::solid_box(
            object.center - object.half_extents,
            object.center + object.half_extents,
            SemanticClass::Object(object.category),
        )
    }));
    let mut mesh = TriangleMesh::default();
    for part in &parts {
        mesh.append(part);
    }
    Scene {
        name: "small_house".into(),
        split: SceneSplit::Train,
        seed: 0,
        bounds: Rect::new(Vec2::new(-0.2, -0.2), Vec2::new(10.2, 6.2)),
        wall_height: builders::WALL_HEIGHT,
        rooms: vec![
            room(0, RoomType::Bedroom, [0.0, 0.0], [4.0, 4.0]),
            room(1, RoomType::Hallway, [4.2, 0.0], [10.0, 2.0]),
            room(2, RoomType::Kitchen, [4.2, 2.2], [10.0, 6.0]),
        ],
        doors: vec![
            Door {
                rooms: [0, 1],
                center: Vec2::new(4.1, 1.0),
                along: Vec2::new(0.0, 1.0),
                width: 0.9,
            },
            Door {
                rooms: [1, 2],
                center: Vec2::new(9.0, 2.1),
                along: Vec2::new(1.0, 0.0),
                width: 0.9,
            },
        ],
        objects,
        materials: Vec::new(),
        textures: Arc::default(),
        mesh,
    }
}

/// A path through `small_house` from the bedroom, through the hallway past the plant, into the
/// kitchen to the counter.
pub fn small_house_path() -> Vec<Vec2> {
    [
        [3.0, 3.0],
        [3.5, 1.0],
        [4.1, 1.0],
        [8.5, 1.0],
        [9.0, 2.1],
        [8.9, 4.0],
    ]
    .map(Vec2::from)
    .to_vec()
}

/// Points along the path at most 1 cm apart.
fn dense_points(path: &[Vec2]) -> Vec<Vec2> {
    let mut points = Vec::new();
    for segment in path.windows(2) {
        let count = (segment[0].distance(segment[1]) / 0.01).ceil().max(1.0) as usize;
        points.extend((0..count).map(|i| segment[0].lerp(segment[1], i as f32 / count as f32)));
    }
    points.extend(path.last());
    points
}

/// The rooms a path passes through, each once, from room lookups every centimetre.
pub fn distinct_rooms_along(scene: &Scene, path: &[Vec2]) -> Vec<u16> {
    let mut rooms: Vec<u16> = dense_points(path)
        .into_iter()
        .filter_map(|point| scene.room_at(point))
        .collect();
    rooms.sort_unstable();
    rooms.dedup();
    rooms
}

/// Yaw difference `to − from`, wrapped into (−π, π].
fn wrapped_difference(from: f32, to: f32) -> f32 {
    let mut difference = (to - from) % std::f32::consts::TAU;
    if difference > std::f32::consts::PI {
        difference -= std::f32::consts::TAU;
    } else if difference <= -std::f32::consts::PI {
        difference += std::f32::consts::TAU;
    }
    difference
}

/// The yaw of a direction found by searching `forward_of` (to a thousandth of a degree),
/// independent of `yaw_facing`.
fn yaw_by_search(direction: Vec2) -> f32 {
    let direction = direction.normalize();
    let best_of = |yaws: &mut dyn Iterator<Item = f32>| {
        yaws.max_by(|a, b| {
            let score = |yaw: f32| forward_of(yaw).dot(direction);
            score(*a).total_cmp(&score(*b))
        })
        .unwrap()
    };
    let step = std::f32::consts::TAU / 3600.0;
    let coarse = best_of(&mut (0..3600).map(|index| index as f32 * step));
    best_of(&mut (-100..=100).map(|index| coarse + index as f32 * step / 100.0))
}

/// Asserts that everything `instruction` states is true of `path` in `scene`, checking each fact
/// by its own means: rooms by room lookups every centimetre, landmarks by footprint distances,
/// turns by the yaws of the path's segments, and that the text names them in the stated order.
pub fn assert_truthful(
    scene: &Scene,
    path: &[Vec2],
    instruction: &RouteInstruction,
    config: &InstructionConfig,
) {
    let text = instruction.text.to_lowercase();
    let points = dense_points(path);
    let rooms_along: Vec<Option<u16>> = points.iter().map(|&p| scene.room_at(p)).collect();
    let mut position = 0;
    for &room in &instruction.rooms {
        let offset = rooms_along[position..]
            .iter()
            .position(|&along| along == Some(room));
        let offset = offset.unwrap_or_else(|| {
            panic!(
                "room {room} named out of order or not traversed: {}",
                instruction.text
            )
        });
        // The next named room is a later stay: skip past this one.
        position += offset;
        while position < rooms_along.len() && rooms_along[position] == Some(room) {
            position += 1;
        }
        position = position.min(rooms_along.len() - 1);
    }
    assert_phrases_in_order(
        &text,
        instruction
            .rooms
            .iter()
            .map(|&room| scene.rooms[room as usize].room_type.phrase()),
    );

    for &id in &instruction.passed_landmarks {
        let object = &scene.objects[id as usize];
        let distance = points
            .iter()
            .map(|&p| object.footprint_distance(p))
            .fold(f32::INFINITY, f32::min);
        assert!(
            distance <= config.landmark_distance + 0.02,
            "{:?} is {distance} m from the path: {}",
            object.category,
            instruction.text
        );
        assert!(
            rooms_along.contains(&Some(object.room)),
            "{:?} is in a room the path does not traverse",
            object.category
        );
    }
    assert_phrases_in_order(
        &text,
        instruction
            .passed_landmarks
            .iter()
            .map(|&id| scene.objects[id as usize].category.phrase()),
    );

    let goal = *path.last().unwrap();
    if let Some(id) = instruction.goal_landmark {
        let object = &scene.objects[id as usize];
        assert!(object.footprint_distance(goal) <= config.landmark_distance);
        assert_eq!(scene.room_at(goal), Some(object.room));
        assert!(text.contains(object.category.phrase()));
    }
    if let Some(room) = instruction.goal_room {
        assert_eq!(scene.room_at(goal), Some(room));
        assert!(text.contains(scene.rooms[room as usize].room_type.phrase()));
    }

    for turn in &instruction.turns {
        let yaws: Vec<f32> = path[turn.corners.start - 1..=turn.corners.end]
            .windows(2)
            .filter(|segment| segment[0].distance(segment[1]) > 1e-3)
            .map(|segment| yaw_by_search(segment[1] - segment[0]))
            .collect();
        let total: f32 = yaws
            .windows(2)
            .map(|pair| wrapped_difference(pair[0], pair[1]))
            .sum::<f32>()
            .to_degrees();
        let (min, max) = match turn.direction {
            TurnDirection::SlightlyLeft => (config.min_turn_degrees, config.slight_turn_degrees),
            TurnDirection::Left => (config.slight_turn_degrees, config.around_turn_degrees),
            TurnDirection::SlightlyRight => (-config.slight_turn_degrees, -config.min_turn_degrees),
            TurnDirection::Right => (-config.around_turn_degrees, -config.slight_turn_degrees),
            TurnDirection::Around => {
                assert!(total.abs() >= config.around_turn_degrees - 0.1, "{total}");
                continue;
            }
        };
        assert!(
            total >= min - 0.1 && total <= max + 0.1,
            "{:?} but the path turns {total} degrees",
            turn.direction
        );
    }

    static VOCABULARY: OnceLock<Vocabulary> = OnceLock::new();
    let vocabulary = VOCABULARY.get_or_init(Vocabulary::route_instructions);
    let tokens = vocabulary.encode(&instruction.text);
    assert!(
        !tokens.contains(&Vocabulary::UNK_INDEX),
        "unknown word in {}",
        instruction.text
    );
    assert_eq!(vocabulary.decode(&tokens), text);
}

/// Asserts that `phrases` occur in `text` as whole words, one after the other.
fn assert_phrases_in_order<'a>(text: &str, phrases: impl Iterator<Item = &'a str>) {
    let mut rest = text;
    for phrase in phrases {
        let found = find_words(rest, phrase)
            .unwrap_or_else(|| panic!("\"{phrase}\" not named in order in \"{text}\""));
        rest = &rest[found + phrase.len()..];
    }
}

/// The first position of `phrase` in `text` not inside a longer word.
fn find_words(text: &str, phrase: &str) -> Option<usize> {
    let is_word = |character: Option<char>| character.is_some_and(char::is_alphanumeric);
    text.match_indices(phrase).map(|(at, _)| at).find(|&at| {
        !is_word(text[..at].chars().next_back())
            && !is_word(text[at + phrase.len()..].chars().next())
    })
}

/// Scenes with their navigation grids for the sampling tests: the small house and two
/// procedural houses, built once for all tests.
pub fn sampling_worlds() -> &'static [(Scene, NavigationGrid)] {
    static WORLDS: OnceLock<Vec<(Scene, NavigationGrid)>> = OnceLock::new();
    WORLDS.get_or_init(|| {
        let body = AgentBody::default();
        let config = NavigationConfig::default();
        let generated = [3, 8].map(|seed| {
            let name = format!("house_{seed}");
            generate_house(&HouseConfig::default(), name, SceneSplit::Train, seed)
        });
        [small_house()]
            .into_iter()
            .chain(generated)
            .map(|scene| {
                let grid = NavigationGrid::from_scene(&scene, &body, &config).unwrap();
                (scene, grid)
            })
            .collect()
    })
}
