//! English route instructions that are true of a path: the rooms it traverses, its turns, the
//! landmarks it passes and where it stops, worded from seeded template choices.

use std::collections::BTreeMap;
use std::ops::Range;

use glam::Vec2;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use vxn_components::{InstanceId, ObjectCategory, ObjectInstance, RoomId, RoomType, Scene};

use super::path_geometry::{clip_segment, closest_approach, turn_angle};

/// Knobs of the route instruction generator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct InstructionConfig {
    /// An object is a landmark of the path when its footprint is within this distance of the
    /// path (passed landmarks) or of its end (the goal landmark), metres.
    pub landmark_distance: f32,
    /// At most this many passed landmarks are named.
    pub max_passed_landmarks: usize,
    /// Turns smaller than this are not mentioned, degrees.
    pub min_turn_degrees: f32,
    /// Turns smaller than this are "slight", degrees.
    pub slight_turn_degrees: f32,
    /// Turns from this size on are "around", degrees.
    pub around_turn_degrees: f32,
    /// Corners of the path closer than this to the next corner add up to one turn, metres.
    pub turn_merge_distance: f32,
    /// A turn at most this far before entering a room reads "turn left into the room", metres.
    pub turn_into_distance: f32,
}

impl Default for InstructionConfig {
    fn default() -> Self {
        Self {
            landmark_distance: 1.0,
            max_passed_landmarks: 2,
            min_turn_degrees: 25.0,
            slight_turn_degrees: 60.0,
            around_turn_degrees: 135.0,
            turn_merge_distance: 1.0,
            turn_into_distance: 2.0,
        }
    }
}

impl InstructionConfig {
    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected.
    pub fn validate(&self) -> Result<(), vxn_components::ConfigError> {
        let mut checks = vxn_components::ConfigChecks::default();
        let positive = [
            ("landmark_distance", self.landmark_distance),
            ("turn_merge_distance", self.turn_merge_distance),
            ("turn_into_distance", self.turn_into_distance),
        ];
        for (key, value) in positive {
            checks.positive(key, f64::from(value));
        }
        // Each angle is checked alone first, so that a NaN is named where it is written.
        let angles = [
            ("min_turn_degrees", self.min_turn_degrees),
            ("slight_turn_degrees", self.slight_turn_degrees),
            ("around_turn_degrees", self.around_turn_degrees),
        ];
        for (key, value) in angles {
            checks.number(key, f64::from(value), 0.0, 180.0);
        }
        let ordered = 0.0 <= self.min_turn_degrees
            && self.min_turn_degrees <= self.slight_turn_degrees
            && self.slight_turn_degrees <= self.around_turn_degrees
            && self.around_turn_degrees <= 180.0;
        checks.require(
            "min_turn_degrees",
            ordered,
            "0 <= min_turn_degrees <= slight_turn_degrees <= around_turn_degrees <= 180",
        );
        checks.finish()
    }
}

/// How a turn is worded, by its size (see [`TurnDirection::of_angle`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum TurnDirection {
    SlightlyLeft,
    Left,
    SlightlyRight,
    Right,
    Around,
}

impl TurnDirection {
    /// The wording of a turn by `angle` radians (positive left, as yaw); `None` when the turn is
    /// too small to mention.
    pub fn of_angle(angle: f32, config: &InstructionConfig) -> Option<Self> {
        let degrees = angle.to_degrees();
        let size = degrees.abs();
        if size < config.min_turn_degrees {
            None
        } else if size >= config.around_turn_degrees {
            Some(Self::Around)
        } else if size < config.slight_turn_degrees {
            Some(if degrees > 0.0 {
                Self::SlightlyLeft
            } else {
                Self::SlightlyRight
            })
        } else {
            Some(if degrees > 0.0 {
                Self::Left
            } else {
                Self::Right
            })
        }
    }
}

/// A turn the instruction states.
#[derive(Clone, Debug, PartialEq)]
pub struct RouteTurn {
    /// How the instruction words it.
    pub direction: TurnDirection,
    /// The total heading change over the turn's corners, radians, positive left.
    pub angle: f32,
    /// Indices into the path of the corners that make up the turn.
    pub corners: Range<usize>,
}

/// One stay of a path in a room: consecutive stays are in different rooms.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RoomVisit {
    /// The room stayed in.
    pub room: RoomId,
    /// Distance along the path at which the stay begins, metres.
    pub arc: f32,
}

/// A route instruction and the facts it states, so that they can be checked against the path.
#[derive(Clone, Debug, PartialEq)]
pub struct RouteInstruction {
    /// The instruction: sentences, capitalised, each ending with a full stop.
    pub text: String,
    /// The rooms named as left or entered, in the order named: the path's room visit sequence
    /// ([`room_visits`]), unless the path never leaves its one room.
    pub rooms: Vec<RoomId>,
    /// The room named with the goal ("the bed in the bedroom"), if any: the room of the path's end.
    pub goal_room: Option<RoomId>,
    /// The objects named as passed, in the order named.
    pub passed_landmarks: Vec<InstanceId>,
    /// The object named as where to stop, if any.
    pub goal_landmark: Option<InstanceId>,
    /// The turns named, in order.
    pub turns: Vec<RouteTurn>,
}

/// A stay in a room shorter than this along the path is not a visit, metres.
const MIN_STAY: f32 = 0.05;

/// The rooms a path traverses, in order: where its segments cross room interiors for at least
/// 5 cm (doorways belong to no room and do not split a stay). A path that is a single point
/// visits the room it is in.
pub fn room_visits(scene: &Scene, path: &[Vec2]) -> Vec<RoomVisit> {
    let mut visits: Vec<RoomVisit> = Vec::new();
    if let [point] = path {
        visits.extend(
            scene
                .room_at(*point)
                .map(|room| RoomVisit { room, arc: 0.0 }),
        );
    }
    let mut stays: Vec<(f32, RoomId)> = Vec::new();
    let mut arc = 0.0;
    for segment in path.windows(2) {
        let length = segment[0].distance(segment[1]);
        stays.clear();
        for room in &scene.rooms {
            let (min, max) = (room.bounds.min, room.bounds.max);
            if let Some((enter, exit)) = clip_segment(segment[0], segment[1], min, max)
                && (exit - enter) * length >= MIN_STAY
            {
                stays.push((arc + enter * length, room.id));
            }
        }
        // Rooms do not overlap, so the stays of one segment are ordered by where they begin.
        stays.sort_by(|a, b| a.0.total_cmp(&b.0));
        for &(start, room) in &stays {
            if visits.last().is_none_or(|last| last.room != room) {
                visits.push(RoomVisit { room, arc: start });
            }
        }
        arc += length;
    }
    visits
}

/// Describes the path (corner points from start to goal) in English. The instruction leaves the
/// start room where the path does and enters every later room of [`room_visits`] in order,
/// states the turns of at least `min_turn_degrees` relative to the direction of travel, names up
/// to `max_passed_landmarks` objects of distinct categories whose footprint is within
/// `landmark_distance` of the path (in the room the path is in there), and stops at the object
/// nearest the goal when one is that close. Wording is drawn from `rng`. Costs about 6 µs for a
/// 10 m path in a furnished ten-room house.
pub fn describe_route(
    scene: &Scene,
    path: &[Vec2],
    config: &InstructionConfig,
    rng: &mut impl Rng,
) -> RouteInstruction {
    let route = Route::new(path);
    let visits = room_visits(scene, &route.points);
    let goal = route.points.last().copied();
    let goal_room = goal.and_then(|goal| scene.room_at(goal));
    let goal_landmark = goal.zip(goal_room).and_then(|(goal, room)| {
        scene
            .objects
            .iter()
            .filter(|object| object.room == room)
            .map(|object| (object.footprint_distance(goal), object))
            .filter(|(distance, _)| *distance <= config.landmark_distance)
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .map(|(_, object)| object)
    });
    let excluded = goal_landmark.map(|object| object.category);
    let events = route.events(scene, &visits, excluded, config, rng);
    let mut writer = Writer {
        rng,
        clauses: Vec::new(),
        instruction: RouteInstruction {
            text: String::new(),
            rooms: Vec::new(),
            goal_room: None,
            passed_landmarks: Vec::new(),
            goal_landmark: goal_landmark.map(|object| object.id),
            turns: Vec::new(),
        },
    };
    writer.narrate(scene, &events, config);
    writer.stop(scene, goal_landmark, goal_room);
    writer.finish()
}

/// Every phrase the generator can write, placeholders removed: the vocabulary is built from it.
pub(crate) fn lexicon() -> impl Iterator<Item = String> {
    let templates = TEMPLATE_TABLES
        .iter()
        .flat_map(|table| table.iter())
        .map(|template| without_placeholders(template));
    let fixed = ["left", "right", "the", "another", ",", "."]
        .into_iter()
        .map(String::from);
    let objects = ObjectCategory::ALL
        .into_iter()
        .map(|category| category.phrase().to_string());
    let rooms = RoomType::ALL
        .into_iter()
        .map(|room| room.phrase().to_string());
    templates.chain(fixed).chain(objects).chain(rooms)
}

/// Something the path does at some distance along it.
enum RouteEvent {
    /// Leaves the start room, `from`, for the next, `to`.
    Exit {
        from: RoomId,
        to: RoomId,
    },
    Enter(RoomId),
    Turn(RouteTurn),
    Pass(InstanceId),
}

// The clause templates. Placeholders: `{room}` and `{next}` are room references ("the kitchen",
// "another bathroom"), `{room_type}` a bare room phrase, `{object}` a category phrase, `{side}`
// left or right, `{turn}` a turn clause, `{near}` one of NEAR and `{goal}` one of GOAL_OBJECT.
const EXIT_INTO: &[&str] = &[
    "leave {room} and enter {next}",
    "exit {room} into {next}",
    "walk out of {room} into {next}",
    "go out of {room} into {next}",
    "head out of {room} into {next}",
];
const ENTER: &[&str] = &[
    "walk into {room}",
    "go into {room}",
    "enter {room}",
    "head into {room}",
    "continue into {room}",
];
const TURN_INTO: &[&str] = &["{turn} into {room}", "{turn} and enter {room}"];
const SLIGHT_TURN: &[&str] = &["turn slightly {side}", "veer {side}", "bear {side}"];
const FULL_TURN: &[&str] = &["turn {side}", "take a {side}", "make a {side}"];
const AROUND_TURN: &[&str] = &["turn around", "turn back"];
const PASS: &[&str] = &[
    "walk past the {object}",
    "go past the {object}",
    "head past the {object}",
    "walk by the {object}",
    "pass the {object}",
    "continue past the {object}",
];
const GOAL_OBJECT: &[&str] = &[
    "the {object}",
    "the {object} in the {room_type}",
    "the {room_type} {object}",
];
const NEAR: &[&str] = &["next to", "by", "in front of", "near", "at"];
const STOP_AT: &[&str] = &[
    "stop {near} {goal}",
    "wait {near} {goal}",
    "come to a stop {near} {goal}",
];
const STOP_IN: &[&str] = &["stop in {room}", "wait in {room}"];
const STOP_HERE: &[&str] = &["stop there", "wait there"];
/// Joins the last clause of a sentence to the one before.
const LAST_JOIN: &[&str] = &[" and ", ", then ", ", and then "];
const TEMPLATE_TABLES: &[&[&str]] = &[
    EXIT_INTO,
    ENTER,
    TURN_INTO,
    SLIGHT_TURN,
    FULL_TURN,
    AROUND_TURN,
    PASS,
    GOAL_OBJECT,
    NEAR,
    STOP_AT,
    STOP_IN,
    STOP_HERE,
    LAST_JOIN,
];

/// The template with every `{name}` placeholder replaced by a space.
fn without_placeholders(template: &str) -> String {
    let mut text = String::with_capacity(template.len());
    let mut in_placeholder = false;
    for character in template.chars() {
        match character {
            '{' => in_placeholder = true,
            '}' => {
                in_placeholder = false;
                text.push(' ');
            }
            _ if !in_placeholder => text.push(character),
            _ => {}
        }
    }
    text
}

/// A path with repeated points dropped, its corners' indices in the original path kept.
struct Route {
    points: Vec<Vec2>,
    original_index: Vec<usize>,
    /// Distance along the path at each point, metres.
    arcs: Vec<f32>,
}

impl Route {
    fn new(path: &[Vec2]) -> Self {
        let mut route = Route {
            points: Vec::with_capacity(path.len()),
            original_index: Vec::with_capacity(path.len()),
            arcs: Vec::with_capacity(path.len()),
        };
        for (index, &point) in path.iter().enumerate() {
            let arc = match (route.points.last(), route.arcs.last()) {
                (Some(last), _) if last.distance(point) < 1e-4 => continue,
                (Some(last), Some(arc)) => arc + last.distance(point),
                _ => 0.0,
            };
            route.points.push(point);
            route.original_index.push(index);
            route.arcs.push(arc);
        }
        route
    }

    fn length(&self) -> f32 {
        self.arcs.last().copied().unwrap_or(0.0)
    }

    /// What the path does, ordered by the distance along it at which it happens: leaving the
    /// start room, entering each later room of `visits`, turning, and passing landmarks (drawn
    /// from `rng`, none of category `excluded`, which the goal is described by).
    fn events(
        &self,
        scene: &Scene,
        visits: &[RoomVisit],
        excluded: Option<ObjectCategory>,
        config: &InstructionConfig,
        rng: &mut impl Rng,
    ) -> Vec<(f32, RouteEvent)> {
        let mut events: Vec<(f32, RouteEvent)> = Vec::new();
        let start_room = self.points.first().and_then(|&start| scene.room_at(start));
        let starts_in_room =
            start_room.is_some() && visits.first().map(|visit| visit.room) == start_room;
        // Leaving the start room and entering the next is one event, at the doorway.
        let entered = match visits {
            [first, second, ..] if starts_in_room => {
                events.push((
                    second.arc,
                    RouteEvent::Exit {
                        from: first.room,
                        to: second.room,
                    },
                ));
                &visits[2..]
            }
            [_] if starts_in_room => &[],
            _ => visits,
        };
        events.extend(
            entered
                .iter()
                .map(|visit| (visit.arc, RouteEvent::Enter(visit.room))),
        );
        events.extend(
            self.turns(config)
                .into_iter()
                .map(|(arc, turn)| (arc, RouteEvent::Turn(turn))),
        );
        let visited: Vec<RoomId> = visits.iter().map(|visit| visit.room).collect();
        let passed = self.passed_landmarks(scene, &visited, excluded, config, rng);
        events.extend(
            passed
                .into_iter()
                .map(|(arc, id)| (arc, RouteEvent::Pass(id))),
        );
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        events
    }

    /// The turns worth stating, each at the distance along the path of its first corner. Corners
    /// closer together than `turn_merge_distance` add up to one turn.
    fn turns(&self, config: &InstructionConfig) -> Vec<(f32, RouteTurn)> {
        let points = &self.points;
        let angle_at = |corner: usize| {
            turn_angle(
                points[corner] - points[corner - 1],
                points[corner + 1] - points[corner],
            )
        };
        let mut turns = Vec::new();
        let mut corner = 1;
        while corner + 1 < points.len() {
            let first = corner;
            let mut angle = angle_at(corner);
            while corner + 2 < points.len()
                && points[corner].distance(points[corner + 1]) < config.turn_merge_distance
            {
                corner += 1;
                angle += angle_at(corner);
            }
            if let Some(direction) = TurnDirection::of_angle(angle, config) {
                let corners = self.original_index[first]..self.original_index[corner] + 1;
                turns.push((
                    self.arcs[first],
                    RouteTurn {
                        direction,
                        angle,
                        corners,
                    },
                ));
            }
            corner += 1;
        }
        turns
    }

    /// Up to `max_passed_landmarks` objects passed along the way, drawn from the closest object of
    /// each category near the path (not `excluded`, in a visited room and in the room the path is
    /// in where it comes closest, neither at the start nor at the end), with their distances along
    /// the path, in path order.
    fn passed_landmarks(
        &self,
        scene: &Scene,
        visited: &[RoomId],
        excluded: Option<ObjectCategory>,
        config: &InstructionConfig,
        rng: &mut impl Rng,
    ) -> Vec<(f32, InstanceId)> {
        let margin = 0.5;
        // Objects whose bounding circle is not within reach of the path's bounding box are skipped
        // before measuring distances segment by segment.
        let reach = Vec2::splat(config.landmark_distance);
        let low = self.points.iter().copied().fold(Vec2::INFINITY, Vec2::min) - reach;
        let high = self
            .points
            .iter()
            .copied()
            .fold(Vec2::NEG_INFINITY, Vec2::max)
            + reach;
        let mut closest_per_category: BTreeMap<ObjectCategory, (f32, f32, InstanceId)> =
            BTreeMap::new();
        for object in &scene.objects {
            let center = Vec2::new(object.center.x, object.center.z);
            let radius = object.half_extents.x.hypot(object.half_extents.z);
            let near_box =
                (center - radius).cmple(high).all() && (center + radius).cmpge(low).all();
            if !near_box || Some(object.category) == excluded || !visited.contains(&object.room) {
                continue;
            }
            let reach = config.landmark_distance + radius;
            let near_path = self.points.windows(2).any(|segment| {
                let direction = segment[1] - segment[0];
                let t = ((center - segment[0]).dot(direction) / direction.length_squared())
                    .clamp(0.0, 1.0);
                center.distance_squared(segment[0] + direction * t) <= reach * reach
            });
            if !near_path {
                continue;
            }
            let Some(closest) = closest_approach(&self.points, object) else {
                continue;
            };
            let (segment, t, distance) = (closest.segment, closest.t, closest.distance);
            let arc = self.arcs[segment] + t * (self.arcs[segment + 1] - self.arcs[segment]);
            let point = self.points[segment].lerp(self.points[segment + 1], t);
            let passed = distance <= config.landmark_distance
                && arc > margin
                && arc < self.length() - margin
                && scene.room_at(point) == Some(object.room);
            let closer = closest_per_category
                .get(&object.category)
                .is_none_or(|existing| distance < existing.0);
            if passed && closer {
                closest_per_category.insert(object.category, (distance, arc, object.id));
            }
        }
        let mut candidates: Vec<(f32, InstanceId)> = closest_per_category
            .into_values()
            .map(|(_, arc, id)| (arc, id))
            .collect();
        // A partial Fisher–Yates shuffle picks the named ones.
        let count = candidates.len().min(config.max_passed_landmarks);
        for index in 0..count {
            let chosen = rng.random_range(index..candidates.len());
            candidates.swap(index, chosen);
        }
        candidates.truncate(count);
        candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
        candidates
    }
}

/// Collects clauses and the facts they state, then joins them into sentences.
struct Writer<'r, R: Rng> {
    rng: &'r mut R,
    clauses: Vec<String>,
    instruction: RouteInstruction,
}

impl<R: Rng> Writer<'_, R> {
    fn pick(&mut self, options: &[&'static str]) -> &'static str {
        options[self.rng.random_range(0..options.len())]
    }

    /// Adds a clause from one of `templates` with its placeholders filled.
    fn say(&mut self, templates: &[&'static str], fills: &[(&str, &str)]) {
        let mut clause = self.pick(templates).to_string();
        for (placeholder, value) in fills {
            clause = clause.replace(placeholder, value);
        }
        self.clauses.push(clause);
    }

    /// "the kitchen", or "another bathroom" when a different room of the same type was named
    /// before.
    fn refer_to(&self, scene: &Scene, room: RoomId) -> String {
        let room_type = scene.rooms[room as usize].room_type;
        let named_other = self
            .instruction
            .rooms
            .iter()
            .any(|&named| named != room && scene.rooms[named as usize].room_type == room_type);
        let article = if named_other { "another" } else { "the" };
        format!("{article} {}", room_type.phrase())
    }

    fn turn_words(&mut self, direction: TurnDirection) -> String {
        let (templates, side) = match direction {
            TurnDirection::SlightlyLeft => (SLIGHT_TURN, "left"),
            TurnDirection::SlightlyRight => (SLIGHT_TURN, "right"),
            TurnDirection::Left => (FULL_TURN, "left"),
            TurnDirection::Right => (FULL_TURN, "right"),
            TurnDirection::Around => (AROUND_TURN, ""),
        };
        self.pick(templates).replace("{side}", side)
    }

    /// Says the events in order; a turn right before entering a room becomes one clause with
    /// the entry ("turn left into the kitchen").
    fn narrate(&mut self, scene: &Scene, events: &[(f32, RouteEvent)], config: &InstructionConfig) {
        let mut index = 0;
        while index < events.len() {
            match &events[index].1 {
                RouteEvent::Turn(turn) => {
                    let turn_words = self.turn_words(turn.direction);
                    self.instruction.turns.push(turn.clone());
                    match events.get(index + 1) {
                        Some((arc, RouteEvent::Enter(room)))
                            if arc - events[index].0 <= config.turn_into_distance =>
                        {
                            let room = *room;
                            let reference = self.refer_to(scene, room);
                            self.say(
                                TURN_INTO,
                                &[("{turn}", &turn_words), ("{room}", &reference)],
                            );
                            self.instruction.rooms.push(room);
                            index += 1;
                        }
                        _ => self.clauses.push(turn_words),
                    }
                }
                RouteEvent::Exit { from, to } => {
                    let left = self.refer_to(scene, *from);
                    self.instruction.rooms.push(*from);
                    let entered = self.refer_to(scene, *to);
                    self.instruction.rooms.push(*to);
                    self.say(EXIT_INTO, &[("{room}", &left), ("{next}", &entered)]);
                }
                RouteEvent::Enter(room) => {
                    let reference = self.refer_to(scene, *room);
                    self.say(ENTER, &[("{room}", &reference)]);
                    self.instruction.rooms.push(*room);
                }
                RouteEvent::Pass(id) => {
                    let category = scene.objects[*id as usize].category;
                    self.say(PASS, &[("{object}", category.phrase())]);
                    self.instruction.passed_landmarks.push(*id);
                }
            }
            index += 1;
        }
    }

    /// Says where to stop: at the goal's landmark, else in the goal's room, else "there".
    fn stop(
        &mut self,
        scene: &Scene,
        goal_landmark: Option<&ObjectInstance>,
        goal_room: Option<RoomId>,
    ) {
        match (goal_landmark, goal_room) {
            (Some(object), _) => {
                let template = self.pick(GOAL_OBJECT);
                if template.contains("{room_type}") {
                    self.instruction.goal_room = Some(object.room);
                }
                let room_type = scene.rooms[object.room as usize].room_type;
                let target = template
                    .replace("{object}", object.category.phrase())
                    .replace("{room_type}", room_type.phrase());
                let near = self.pick(NEAR);
                self.say(STOP_AT, &[("{near}", near), ("{goal}", &target)]);
            }
            (None, Some(room)) => {
                let reference = self.refer_to(scene, room);
                self.say(STOP_IN, &[("{room}", &reference)]);
                self.instruction.goal_room = Some(room);
            }
            (None, None) => self.say(STOP_HERE, &[]),
        }
    }

    /// Joins the clauses into sentences of two or three clauses each.
    fn finish(mut self) -> RouteInstruction {
        let mut text = String::new();
        let mut rest = &self.clauses[..];
        while !rest.is_empty() {
            let count = self.rng.random_range(2..=3).min(rest.len());
            let mut sentence = String::new();
            for (index, clause) in rest[..count].iter().enumerate() {
                if index + 1 == count && index > 0 {
                    sentence.push_str(LAST_JOIN[self.rng.random_range(0..LAST_JOIN.len())]);
                } else if index > 0 {
                    sentence.push_str(", ");
                }
                sentence.push_str(clause);
            }
            if !text.is_empty() {
                text.push(' ');
            }
            let mut characters = sentence.chars();
            if let Some(first) = characters.next() {
                text.extend(first.to_uppercase());
                text.push_str(characters.as_str());
            }
            text.push('.');
            rest = &rest[count..];
        }
        self.instruction.text = text;
        self.instruction
    }
}

#[cfg(test)]
mod tests {
    use rand::SeedableRng;
    use rand_pcg::Pcg64Mcg;

    use super::super::test_scenes::{assert_truthful, small_house, small_house_path};
    use super::*;

    #[test]
    fn hand_made_route_is_described_truthfully() {
        let scene = small_house();
        let path = small_house_path();
        let config = InstructionConfig::default();
        let mut texts = Vec::new();
        for seed in 0..64 {
            let instruction =
                describe_route(&scene, &path, &config, &mut Pcg64Mcg::seed_from_u64(seed));
            assert_truthful(&scene, &path, &instruction, &config);
            // Leaves the bedroom, enters the hallway then the kitchen, passes the plant and
            // stops at the counter.
            assert_eq!(instruction.rooms, [0, 1, 2], "{}", instruction.text);
            assert_eq!(instruction.passed_landmarks, [1], "{}", instruction.text);
            assert_eq!(instruction.goal_landmark, Some(2));
            // Heading south then east out of the bedroom is a right turn.
            assert_eq!(instruction.turns[0].direction, TurnDirection::Right);
            texts.push(instruction.text);
        }
        texts.sort();
        texts.dedup();
        assert!(texts.len() > 32, "only {} distinct wordings", texts.len());
    }

    #[test]
    fn room_visits_begin_where_the_path_crosses_into_each_room() {
        let scene = small_house();
        let path = small_house_path();
        let visits = room_visits(&scene, &path);
        let rooms: Vec<RoomId> = visits.iter().map(|visit| visit.room).collect();
        assert_eq!(rooms, [0, 1, 2]);
        // The hallway begins at x = 4.2 on the third segment, the kitchen at z = 2.2 on the last.
        let to_door = Vec2::new(0.5, -2.0).length() + 0.6;
        let to_kitchen_door = to_door + 4.4 + Vec2::new(0.5, 1.1).length();
        let into_kitchen = 0.1 / 1.9 * Vec2::new(-0.1, 1.9).length();
        assert!(visits[0].arc == 0.0);
        assert!((visits[1].arc - (to_door + 0.1)).abs() < 1e-4);
        assert!((visits[2].arc - (to_kitchen_door + into_kitchen)).abs() < 1e-4);
        // Cutting 3 cm through the bedroom's corner is not a visit; 10 cm into it is.
        let clipped = [Vec2::new(3.96, -0.02), Vec2::new(4.02, 0.04)];
        assert!(room_visits(&scene, &clipped).is_empty());
        let dipped = [Vec2::new(3.8, -0.1), Vec2::new(3.8, 0.1)];
        assert_eq!(
            room_visits(&scene, &dipped),
            [RoomVisit { room: 0, arc: 0.1 }]
        );
    }

    #[test]
    fn same_seed_gives_the_same_instruction() {
        let scene = small_house();
        let path = small_house_path();
        let config = InstructionConfig::default();
        let describe =
            |seed| describe_route(&scene, &path, &config, &mut Pcg64Mcg::seed_from_u64(seed));
        assert_eq!(describe(7), describe(7));
    }

    #[test]
    fn reversed_route_turns_the_other_way() {
        let scene = small_house();
        let mut path = small_house_path();
        path.reverse();
        let config = InstructionConfig::default();
        let instruction = describe_route(&scene, &path, &config, &mut Pcg64Mcg::seed_from_u64(3));
        assert_truthful(&scene, &path, &instruction, &config);
        assert_eq!(instruction.rooms, [2, 1, 0]);
        // The bed is next to the end of the reversed path.
        assert_eq!(instruction.goal_landmark, Some(0));
        let last = instruction.turns.last().unwrap();
        assert_eq!(last.direction, TurnDirection::Left, "{}", instruction.text);
    }

    #[test]
    fn route_from_a_doorway_enters_its_first_room() {
        let scene = small_house();
        let path = small_house_path()[2..].to_vec();
        let config = InstructionConfig::default();
        let instruction = describe_route(&scene, &path, &config, &mut Pcg64Mcg::seed_from_u64(1));
        assert_truthful(&scene, &path, &instruction, &config);
        assert_eq!(instruction.rooms, [1, 2]);
        let text = instruction.text.to_lowercase();
        assert!(
            !["leave", "exit", "out of"]
                .iter()
                .any(|word| text.contains(word)),
            "{text}"
        );
    }

    #[test]
    fn placeholders_are_removed_from_the_lexicon() {
        assert_eq!(without_placeholders("stop {near} {goal}"), "stop    ");
        assert!(lexicon().all(|phrase| !phrase.contains('{') && !phrase.contains('}')));
    }
}
