//! Top-down maps of episodes, in the manner of Habitat's `TopDownMap`: room floors tinted by room
//! type, walls, door openings, furniture footprints coloured by category, the start with its
//! heading, the goal (a point, or the target instances outlined), the shortest path, the
//! reference path and the agent's path.
//!
//! Maps are drawn from the scene's layout (rooms, doors, objects), not from its mesh. World x
//! runs to the right and world z downwards, so the image is the scene seen from above (+y).

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use image::codecs::png::PngEncoder;
use image::{Rgb, RgbImage};
use vxn_components::{
    Episode, EpisodeGoal, ObjectCategory, Rect, RoomType, Scene, TargetDescription, forward_of,
};

use crate::output::write_atomically;

/// Map scale, pixels per metre (reduced for scenes that would exceed [`MAX_MAP_SIDE_PIXELS`]).
pub const PIXELS_PER_METRE: f32 = 32.0;
/// Empty border around the scene's bounds, metres.
pub const MARGIN_METRES: f32 = 0.5;
/// The longest side a map may have, pixels.
pub const MAX_MAP_SIDE_PIXELS: u32 = 4096;

/// Outside the house.
pub const BACKGROUND_COLOR: Rgb<u8> = Rgb([255, 255, 255]);
/// Walls.
pub const WALL_COLOR: Rgb<u8> = Rgb([60, 60, 60]);
/// Door openings.
pub const DOOR_COLOR: Rgb<u8> = Rgb([196, 164, 120]);
/// Floor the `navigable` predicate rejects.
pub const NON_NAVIGABLE_COLOR: Rgb<u8> = Rgb([150, 150, 150]);
/// The start marker and its heading arrow.
pub const START_COLOR: Rgb<u8> = Rgb([20, 60, 230]);
/// The goal point, and the outline of object-goal target instances.
pub const GOAL_COLOR: Rgb<u8> = Rgb([230, 20, 20]);
/// The shortest path.
pub const SHORTEST_PATH_COLOR: Rgb<u8> = Rgb([0, 200, 0]);
/// A VLN episode's reference path.
pub const REFERENCE_PATH_COLOR: Rgb<u8> = Rgb([0, 120, 90]);
/// The path the agent walked.
pub const AGENT_PATH_COLOR: Rgb<u8> = Rgb([250, 150, 0]);

/// Radius of the start and goal markers, metres.
const MARKER_RADIUS_METRES: f32 = 0.15;
/// Length of the start's heading arrow from the start, metres.
const HEADING_ARROW_METRES: f32 = 0.5;
/// Wall thickness drawn when a scene has no doors to measure it from, metres.
const DEFAULT_WALL_THICKNESS_METRES: f32 = 0.15;

/// The floor tint of a room type.
pub fn room_color(room_type: RoomType) -> Rgb<u8> {
    Rgb(match room_type {
        RoomType::Bedroom => [236, 222, 246],
        RoomType::Bathroom => [214, 236, 248],
        RoomType::Kitchen => [250, 240, 206],
        RoomType::LivingRoom => [226, 244, 218],
        RoomType::DiningRoom => [250, 226, 214],
        RoomType::Hallway => [234, 234, 226],
        RoomType::Office => [218, 230, 240],
        RoomType::LaundryRoom => [226, 244, 240],
    })
}

/// The footprint colour of an object category: hues spread by the golden angle so that
/// neighbouring category ids look different.
pub fn object_color(category: ObjectCategory) -> Rgb<u8> {
    let hue = (category.task_category_id() as f32 * 0.618_034).fract() * 6.0;
    let (saturation, value) = (0.55, 0.75);
    let chroma = value * saturation;
    let second = chroma * (1.0 - (hue % 2.0 - 1.0).abs());
    let (red, green, blue) = match hue as u32 {
        0 => (chroma, second, 0.0),
        1 => (second, chroma, 0.0),
        2 => (0.0, chroma, second),
        3 => (0.0, second, chroma),
        4 => (second, 0.0, chroma),
        _ => (chroma, 0.0, second),
    };
    let floor = value - chroma;
    Rgb([red, green, blue].map(|channel| ((channel + floor) * 255.0).round() as u8))
}

/// What of an episode a map shows.
#[derive(Clone, Copy, Debug)]
pub struct MapEpisode<'a> {
    pub start_position: Vec3,
    /// Start heading, radians; 0 faces −z.
    pub start_yaw: f32,
    pub goal: &'a EpisodeGoal,
    /// Corners of a shortest path to the goal.
    pub shortest_path: &'a [Vec3],
    /// The path a VLN instruction describes; empty for other tasks.
    pub reference_path: &'a [Vec3],
    /// The positions the agent walked through, in order.
    pub agent_path: &'a [Vec3],
}

impl<'a> MapEpisode<'a> {
    /// The map view of `episode` with the agent's path `agent_path`.
    pub fn new(episode: &'a Episode, agent_path: &'a [Vec3]) -> Self {
        let reference_path = match &episode.target {
            TargetDescription::Language { reference_path, .. } => reference_path.as_slice(),
            _ => &[],
        };
        Self {
            start_position: episode.start_position,
            start_yaw: episode.start_yaw,
            goal: &episode.goal,
            shortest_path: &episode.shortest_path,
            reference_path,
            agent_path,
        }
    }
}

/// Why a map could not be saved. Every error names the file.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    #[error("{}: cannot encode PNG: {source}", path.display())]
    Encode {
        path: PathBuf,
        source: image::ImageError,
    },
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
}

/// Saves `image` as a PNG at `path`, atomically, creating missing directories.
pub fn save_png_atomically(image: &RgbImage, path: &Path) -> Result<(), MapError> {
    let mut bytes = Vec::new();
    image
        .write_with_encoder(PngEncoder::new(&mut bytes))
        .map_err(|source| MapError::Encode {
            path: path.to_path_buf(),
            source,
        })?;
    write_atomically(path, &bytes).map_err(|source| MapError::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Draws the top-down map of one episode in `scene`. Where `navigable` is given, floor points it
/// rejects are shown in [`NON_NAVIGABLE_COLOR`].
pub fn draw_top_down_map(
    scene: &Scene,
    navigable: Option<&dyn Fn(Vec2) -> bool>,
    episode: &MapEpisode,
) -> RgbImage {
    let mut canvas = Canvas::new(scene.bounds);
    canvas.draw_layout(scene, navigable);
    for object in &scene.objects {
        let color = object_color(object.category);
        let footprint = object.footprint();
        canvas.fill(bounding_rect(&footprint), color, |point| {
            object.footprint_distance(point) == 0.0
        });
    }
    if let EpisodeGoal::Category { category } = episode.goal {
        let width = 2.0 / canvas.pixels_per_metre;
        for object in scene.objects_of(*category) {
            let footprint = bounding_rect(&object.footprint()).expanded(width);
            canvas.fill(footprint, GOAL_COLOR, |point| {
                let distance = object.footprint_distance(point);
                distance > 0.0 && distance <= width
            });
        }
    }
    canvas.polyline(episode.reference_path, 2.0, REFERENCE_PATH_COLOR);
    canvas.polyline(episode.shortest_path, 2.0, SHORTEST_PATH_COLOR);
    canvas.polyline(episode.agent_path, 1.5, AGENT_PATH_COLOR);
    canvas.start_marker(floor_point(episode.start_position), episode.start_yaw);
    if let EpisodeGoal::Point { position } = episode.goal {
        canvas.disc(floor_point(*position), MARKER_RADIUS_METRES, GOAL_COLOR);
    }
    canvas.image
}

/// The floor-plane point `(x, z)` of a world position.
fn floor_point(position: Vec3) -> Vec2 {
    Vec2::new(position.x, position.z)
}

/// The smallest rectangle holding `points`.
fn bounding_rect(points: &[Vec2]) -> Rect {
    let min = points.iter().copied().fold(Vec2::INFINITY, Vec2::min);
    let max = points.iter().copied().fold(Vec2::NEG_INFINITY, Vec2::max);
    Rect::new(min, max)
}

/// Distance from `point` to the rectangle in the max norm (zero inside), so that bands of
/// constant distance have square corners, as walls do.
fn max_norm_distance(rect: &Rect, point: Vec2) -> f32 {
    (rect.min - point)
        .max(point - rect.max)
        .max(Vec2::ZERO)
        .max_element()
}

/// Distance from `point` to the segment from `from` to `to`.
fn segment_distance(point: Vec2, from: Vec2, to: Vec2) -> f32 {
    let along = to - from;
    let length_squared = along.length_squared();
    let t = if length_squared > 0.0 {
        ((point - from).dot(along) / length_squared).clamp(0.0, 1.0)
    } else {
        0.0
    };
    point.distance(from + along * t)
}

/// Whether `point` lies in the triangle `corners` (either winding).
fn triangle_contains(corners: [Vec2; 3], point: Vec2) -> bool {
    let side = |a: Vec2, b: Vec2| (b - a).perp_dot(point - a);
    let sides = [
        side(corners[0], corners[1]),
        side(corners[1], corners[2]),
        side(corners[2], corners[0]),
    ];
    sides.iter().all(|&value| value >= 0.0) || sides.iter().all(|&value| value <= 0.0)
}

/// The wall thickness of a scene: twice the distance from a door's centre, which lies in the
/// middle of the wall, to the rooms it joins.
fn wall_thickness(scene: &Scene) -> f32 {
    scene
        .doors
        .iter()
        .flat_map(|door| door.rooms.map(|room| (door.center, room)))
        .filter_map(|(center, room)| {
            let room = scene.rooms.iter().find(|candidate| candidate.id == room)?;
            Some(2.0 * max_norm_distance(&room.bounds, center))
        })
        .filter(|thickness| thickness.is_finite() && *thickness > 0.0)
        .reduce(f32::max)
        .unwrap_or(DEFAULT_WALL_THICKNESS_METRES)
}

/// An image together with the mapping from the floor plane to its pixels.
struct Canvas {
    image: RgbImage,
    /// World (x, z) of the image's top-left corner.
    origin: Vec2,
    pixels_per_metre: f32,
}

impl Canvas {
    /// A blank canvas showing `bounds` and a margin around them.
    fn new(bounds: Rect) -> Self {
        let shown = bounds.expanded(MARGIN_METRES);
        let size = shown.size();
        let extent = size.max_element();
        let (origin, size) = if size.is_finite() && size.min_element() > 0.0 {
            (shown.min, size)
        } else {
            (Vec2::ZERO, Vec2::ONE)
        };
        let pixels_per_metre = if extent.is_finite() && extent > 0.0 {
            PIXELS_PER_METRE.min(MAX_MAP_SIDE_PIXELS as f32 / extent)
        } else {
            PIXELS_PER_METRE
        };
        let pixels = (size * pixels_per_metre).ceil().max(Vec2::ONE);
        Self {
            image: RgbImage::from_pixel(pixels.x as u32, pixels.y as u32, BACKGROUND_COLOR),
            origin,
            pixels_per_metre,
        }
    }

    /// The floor-plane point at the centre of pixel (`column`, `row`).
    fn pixel_center(&self, column: u32, row: u32) -> Vec2 {
        self.origin + (Vec2::new(column as f32, row as f32) + 0.5) / self.pixels_per_metre
    }

    /// Sets every pixel whose centre lies in `region` and satisfies `inside` to `color`.
    fn fill(&mut self, region: Rect, color: Rgb<u8>, inside: impl Fn(Vec2) -> bool) {
        let to_pixels = |point: Vec2| (point - self.origin) * self.pixels_per_metre;
        let (width, height) = self.image.dimensions();
        let first = to_pixels(region.min).floor().max(Vec2::ZERO);
        let last = to_pixels(region.max)
            .ceil()
            .min(Vec2::new(width as f32, height as f32));
        // Float-to-integer casts saturate, so regions far outside the image give empty ranges.
        for row in first.y as u32..last.y as u32 {
            for column in first.x as u32..last.x as u32 {
                if inside(self.pixel_center(column, row)) {
                    self.image.put_pixel(column, row, color);
                }
            }
        }
    }

    /// Room floors, door openings and walls.
    fn draw_layout(&mut self, scene: &Scene, navigable: Option<&dyn Fn(Vec2) -> bool>) {
        let wall_thickness = wall_thickness(scene);
        let half_pixel = 0.5 / self.pixels_per_metre;
        let (width, height) = self.image.dimensions();
        for row in 0..height {
            for column in 0..width {
                let point = self.pixel_center(column, row);
                let color = if let Some(room) =
                    scene.rooms.iter().find(|room| room.bounds.contains(point))
                {
                    match navigable {
                        Some(navigable) if !navigable(point) => NON_NAVIGABLE_COLOR,
                        _ => room_color(room.room_type),
                    }
                } else if scene.doors.iter().any(|door| {
                    let offset = point - door.center;
                    offset.dot(door.along).abs() <= door.width * 0.5
                        && offset.perp_dot(door.along).abs() <= wall_thickness * 0.5 + half_pixel
                }) {
                    DOOR_COLOR
                } else if scene.rooms.iter().any(|room| {
                    max_norm_distance(&room.bounds, point) <= wall_thickness + half_pixel
                }) {
                    WALL_COLOR
                } else {
                    continue;
                };
                self.image.put_pixel(column, row, color);
            }
        }
    }

    /// A filled disc of `radius` metres around `center`, at least two pixels wide.
    fn disc(&mut self, center: Vec2, radius: f32, color: Rgb<u8>) {
        let radius = radius.max(2.0 / self.pixels_per_metre);
        let region = Rect::new(center, center).expanded(radius);
        self.fill(region, color, |point| point.distance(center) <= radius);
    }

    /// Straight segments through `corners`, `half_width_pixels` either side of the line.
    fn polyline(&mut self, corners: &[Vec3], half_width_pixels: f32, color: Rgb<u8>) {
        let half_width = half_width_pixels / self.pixels_per_metre;
        for pair in corners.windows(2) {
            let (from, to) = (floor_point(pair[0]), floor_point(pair[1]));
            let region = bounding_rect(&[from, to]).expanded(half_width);
            self.fill(region, color, |point| {
                segment_distance(point, from, to) <= half_width
            });
        }
    }

    /// The start: a disc with an arrow along the start heading.
    fn start_marker(&mut self, start: Vec2, yaw: f32) {
        let forward = forward_of(yaw);
        let tip = start + forward * HEADING_ARROW_METRES;
        let base = start + forward * (HEADING_ARROW_METRES * 0.6);
        let wing = forward.perp() * (HEADING_ARROW_METRES * 0.25);
        let head = [tip, base + wing, base - wing];
        self.fill(bounding_rect(&head), START_COLOR, |point| {
            triangle_contains(head, point)
        });
        let shaft_half_width = 1.5 / self.pixels_per_metre;
        let shaft = bounding_rect(&[start, base]).expanded(shaft_half_width);
        self.fill(shaft, START_COLOR, |point| {
            segment_distance(point, start, base) <= shaft_half_width
        });
        self.disc(start, MARKER_RADIUS_METRES, START_COLOR);
    }
}

#[cfg(test)]
mod tests {
    use std::sync::Arc;

    use super::*;
    use vxn_components::{Door, ObjectInstance, Room, SceneSplit, TriangleMesh};

    /// Two rooms side by side, x ∈ [0, 4] and [4.2, 8], z ∈ [0, 3], a 0.2 m wall between them
    /// with a 1 m door centred at z = 1.5, and a bed in the second room.
    fn two_rooms() -> Scene {
        Scene {
            name: "two_rooms".into(),
            split: SceneSplit::Train,
            seed: 0,
            bounds: Rect::new(Vec2::new(-0.2, -0.2), Vec2::new(8.2, 3.2)),
            wall_height: 2.5,
            rooms: vec![
                Room {
                    id: 0,
                    room_type: RoomType::LivingRoom,
                    bounds: Rect::new(Vec2::new(0.0, 0.0), Vec2::new(4.0, 3.0)),
                },
                Room {
                    id: 1,
                    room_type: RoomType::Bedroom,
                    bounds: Rect::new(Vec2::new(4.2, 0.0), Vec2::new(8.0, 3.0)),
                },
            ],
            doors: vec![Door {
                rooms: [0, 1],
                center: Vec2::new(4.1, 1.5),
                along: Vec2::new(0.0, 1.0),
                width: 1.0,
            }],
            objects: vec![ObjectInstance {
                id: 0,
                category: ObjectCategory::Bed,
                room: 1,
                center: Vec3::new(7.0, 0.3, 2.2),
                half_extents: Vec3::new(0.6, 0.3, 0.5),
                yaw: 0.0,
            }],
            materials: Vec::new(),
            textures: Arc::default(),
            mesh: TriangleMesh::default(),
        }
    }

    /// The pixel of the map that shows the floor point (x, z).
    fn pixel_at(map: &RgbImage, x: f32, z: f32) -> Rgb<u8> {
        let origin = Vec2::new(-0.2, -0.2) - Vec2::splat(MARGIN_METRES);
        let pixel = (Vec2::new(x, z) - origin) * PIXELS_PER_METRE;
        *map.get_pixel(pixel.x as u32, pixel.y as u32)
    }

    #[test]
    fn map_shows_layout_markers_and_paths_where_they_are() {
        let scene = two_rooms();
        let goal = EpisodeGoal::Point {
            position: Vec3::new(6.0, 0.0, 1.5),
        };
        let shortest_path = [Vec3::new(1.0, 0.0, 1.5), Vec3::new(6.0, 0.0, 1.5)];
        let agent_path = [
            Vec3::new(1.0, 0.0, 1.5),
            Vec3::new(1.0, 0.0, 0.5),
            Vec3::new(3.0, 0.0, 0.5),
        ];
        let episode = MapEpisode {
            start_position: Vec3::new(1.0, 0.0, 1.5),
            // Facing +x: a quarter turn right of −z.
            start_yaw: -std::f32::consts::FRAC_PI_2,
            goal: &goal,
            shortest_path: &shortest_path,
            reference_path: &[],
            agent_path: &agent_path,
        };
        let map = draw_top_down_map(&scene, None, &episode);
        assert_eq!(map.dimensions(), (301, 141));
        assert_eq!(pixel_at(&map, 1.0, 1.5), START_COLOR);
        // The heading arrow points along +x, drawn over the path.
        assert_eq!(pixel_at(&map, 1.4, 1.5), START_COLOR);
        assert_eq!(pixel_at(&map, 6.0, 1.5), GOAL_COLOR);
        assert_eq!(pixel_at(&map, 4.1, 0.3), WALL_COLOR);
        assert_eq!(pixel_at(&map, 8.1, 1.0), WALL_COLOR);
        assert_eq!(pixel_at(&map, 4.1, 1.2), DOOR_COLOR);
        assert_eq!(pixel_at(&map, 4.1, 1.8), DOOR_COLOR);
        for x in [2.0, 3.0, 4.1, 5.0] {
            assert_eq!(pixel_at(&map, x, 1.5), SHORTEST_PATH_COLOR, "at x = {x}");
        }
        assert_eq!(pixel_at(&map, 2.0, 0.5), AGENT_PATH_COLOR);
        assert_eq!(pixel_at(&map, 2.0, 2.5), room_color(RoomType::LivingRoom));
        assert_eq!(pixel_at(&map, 5.0, 0.5), room_color(RoomType::Bedroom));
        assert_eq!(pixel_at(&map, 7.0, 2.2), object_color(ObjectCategory::Bed));
        assert_eq!(pixel_at(&map, -0.6, 1.0), BACKGROUND_COLOR);
    }

    #[test]
    fn object_goal_outlines_targets_and_navigability_shades_floor() {
        let scene = two_rooms();
        let goal = EpisodeGoal::Category {
            category: ObjectCategory::Bed,
        };
        let episode = MapEpisode {
            start_position: Vec3::new(1.0, 0.0, 1.5),
            start_yaw: 0.0,
            goal: &goal,
            shortest_path: &[],
            reference_path: &[],
            agent_path: &[],
        };
        // Only the living room's left half is navigable.
        let navigable = |point: Vec2| point.x < 2.0;
        let map = draw_top_down_map(&scene, Some(&navigable), &episode);
        // The bed's footprint spans x ∈ [6.4, 7.6]; its outline lies just outside.
        assert_eq!(pixel_at(&map, 6.35, 2.2), GOAL_COLOR);
        assert_eq!(pixel_at(&map, 7.0, 2.2), object_color(ObjectCategory::Bed));
        assert_eq!(pixel_at(&map, 1.5, 2.5), room_color(RoomType::LivingRoom));
        assert_eq!(pixel_at(&map, 3.0, 2.5), NON_NAVIGABLE_COLOR);
        // Facing −z, the heading arrow runs up the image.
        assert_eq!(pixel_at(&map, 1.0, 1.1), START_COLOR);
    }

    #[test]
    fn object_colors_are_distinct() {
        let colors: std::collections::HashSet<Rgb<u8>> =
            ObjectCategory::ALL.into_iter().map(object_color).collect();
        assert_eq!(colors.len(), ObjectCategory::ALL.len());
    }

    #[test]
    fn saved_png_decodes_to_the_same_image() {
        let scene = two_rooms();
        let goal = EpisodeGoal::Point {
            position: Vec3::new(6.0, 0.0, 1.5),
        };
        let episode = MapEpisode {
            start_position: Vec3::new(1.0, 0.0, 1.5),
            start_yaw: 0.0,
            goal: &goal,
            shortest_path: &[],
            reference_path: &[],
            agent_path: &[],
        };
        let map = draw_top_down_map(&scene, None, &episode);
        let directory = tempfile::tempdir().unwrap();
        let path = directory.path().join("map.png");
        save_png_atomically(&map, &path).unwrap();
        let decoded = image::open(&path).unwrap().into_rgb8();
        assert_eq!(decoded, map);
    }
}
