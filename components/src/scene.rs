use std::sync::Arc;

use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

use crate::{ObjectCategory, RoomType};

/// Centre frequencies of the octave bands in which materials give absorption.
pub const OCTAVE_BANDS_HZ: [f32; 6] = [125.0, 250.0, 500.0, 1000.0, 2000.0, 4000.0];

/// Index of a scene in the scene library.
pub type SceneId = u32;
/// Index of a room in [`Scene::rooms`].
pub type RoomId = u16;
/// Index of an object in [`Scene::objects`].
pub type InstanceId = u32;
/// Index of a material in [`Scene::materials`].
pub type MaterialId = u16;
/// Index of a texture in [`Scene::textures`].
pub type TextureId = u16;

/// Which scene split a scene belongs to: `train` scenes also host `val_seen` episodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SceneSplit {
    Train,
    ValUnseen,
}

/// An axis-aligned rectangle on the floor plane. `Vec2::x` is world x, `Vec2::y` is world z.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Rect {
    pub min: Vec2,
    pub max: Vec2,
}

impl Rect {
    pub fn new(min: Vec2, max: Vec2) -> Self {
        Self { min, max }
    }

    pub fn size(&self) -> Vec2 {
        self.max - self.min
    }

    pub fn center(&self) -> Vec2 {
        (self.min + self.max) * 0.5
    }

    pub fn area(&self) -> f32 {
        let size = self.size();
        size.x * size.y
    }

    pub fn contains(&self, point: Vec2) -> bool {
        point.cmpge(self.min).all() && point.cmple(self.max).all()
    }

    /// The distance from `point` to the rectangle (zero inside).
    pub fn distance_to(&self, point: Vec2) -> f32 {
        (self.min - point)
            .max(point - self.max)
            .max(Vec2::ZERO)
            .length()
    }

    /// The rectangle grown by `margin` on every side (shrunk when negative).
    pub fn expanded(&self, margin: f32) -> Self {
        Self::new(
            self.min - Vec2::splat(margin),
            self.max + Vec2::splat(margin),
        )
    }
}

/// A room: a rectangle of floor bounded by walls (the rectangle is the interior, inside the walls).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Room {
    pub id: RoomId,
    pub room_type: RoomType,
    pub bounds: Rect,
}

/// An opening in a wall joining two rooms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Door {
    pub rooms: [RoomId; 2],
    /// Centre of the opening on the floor plane, in the middle of the wall's thickness.
    pub center: Vec2,
    /// Unit vector along the wall (the opening spans `center ± along · width / 2`).
    pub along: Vec2,
    /// Clear width of the opening, metres.
    pub width: f32,
}

/// One piece of furniture.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ObjectInstance {
    pub id: InstanceId,
    pub category: ObjectCategory,
    pub room: RoomId,
    /// Centre of the object's bounding box, world coordinates (y up).
    pub center: Vec3,
    /// Half extents of the bounding box in the object's own frame (before `yaw`).
    pub half_extents: Vec3,
    /// Rotation about +y, radians, counter-clockwise seen from above.
    pub yaw: f32,
}

impl ObjectInstance {
    /// The four corners of the object's footprint on the floor plane, counter-clockwise.
    pub fn footprint(&self) -> [Vec2; 4] {
        let (sin, cos) = self.yaw.sin_cos();
        let axis_x = Vec2::new(cos, -sin) * self.half_extents.x;
        let axis_z = Vec2::new(sin, cos) * self.half_extents.z;
        let c = Vec2::new(self.center.x, self.center.z);
        [
            c - axis_x - axis_z,
            c + axis_x - axis_z,
            c + axis_x + axis_z,
            c - axis_x + axis_z,
        ]
    }

    /// Distance on the floor plane from `point` to the footprint (zero inside).
    pub fn footprint_distance(&self, point: Vec2) -> f32 {
        let (sin, cos) = self.yaw.sin_cos();
        let offset = point - Vec2::new(self.center.x, self.center.z);
        // Rotate into the object's frame (inverse of the yaw rotation).
        let local = Vec2::new(
            cos * offset.x - sin * offset.y,
            sin * offset.x + cos * offset.y,
        );
        let outside =
            (local.abs() - Vec2::new(self.half_extents.x, self.half_extents.z)).max(Vec2::ZERO);
        outside.length()
    }
}

/// How a material's albedo varies over a surface, so that surfaces are told apart by texture too.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Pattern {
    Solid,
    /// Stripes `period` metres apart; the dark stripe is `contrast` (0–1) darker.
    Stripes {
        period: f32,
        contrast: f32,
    },
    /// A checkerboard of `period`-metre squares.
    Checker {
        period: f32,
        contrast: f32,
    },
    /// The albedo times the colour of a texture at the surface's texture coordinates (glTF's
    /// base-colour texture), sampled at the nearest texel and wrapping outside [0, 1].
    Texture {
        texture: TextureId,
    },
}

/// A base-colour image, as glTF materials carry them: 8-bit sRGB texels, row-major from the
/// top-left corner; texture coordinate (0, 0) is the top-left corner of the image and (1, 1) the
/// bottom-right, as in glTF.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Texture {
    pub width: u32,
    pub height: u32,
    /// `width · height` sRGB-encoded colours.
    pub texels: Vec<[u8; 3]>,
}

/// What a surface looks and sounds like.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Material {
    pub name: String,
    /// Linear RGB albedo in [0, 1].
    pub albedo: [f32; 3],
    pub pattern: Pattern,
    /// Energy absorption coefficient per octave band of [`OCTAVE_BANDS_HZ`], each in [0, 1].
    pub absorption: [f32; 6],
    /// Fraction of reflected energy scattered diffusely, in [0, 1].
    pub scattering: f32,
}

/// The semantic class of a triangle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SemanticClass {
    Floor,
    Wall,
    Ceiling,
    Object(ObjectCategory),
}

/// What one triangle is: its class, its material and the object it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TriangleLabel {
    pub class: SemanticClass,
    pub material: MaterialId,
    pub instance: Option<InstanceId>,
}

/// A triangle counts as floor when its unit normal's y component is at least this (within about
/// 25° of straight up).
pub const FLOOR_NORMAL_MIN_UP: f32 = 0.9;

/// Whether `triangle` is floor: facing up, with every corner within `max_height` of y = 0.
pub fn is_floor_triangle(triangle: &[Vec3; 3], max_height: f32) -> bool {
    let normal = (triangle[1] - triangle[0])
        .cross(triangle[2] - triangle[0])
        .normalize_or_zero();
    normal.y >= FLOOR_NORMAL_MIN_UP && triangle.iter().all(|corner| corner.y.abs() <= max_height)
}

/// The index in `rooms` of the room whose interior contains `point` (floor plane), else of the
/// nearest room; the first of equally near rooms.
pub fn nearest_room(rooms: &[Room], point: Vec2) -> Option<usize> {
    rooms
        .iter()
        .enumerate()
        .min_by(|(_, a), (_, b)| {
            a.bounds
                .distance_to(point)
                .total_cmp(&b.bounds.distance_to(point))
        })
        .map(|(index, _)| index)
}

/// An indexed triangle mesh with one label per triangle. Triangles wind counter-clockwise seen from
/// the side their normal points to.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TriangleMesh {
    pub positions: Vec<Vec3>,
    /// Texture coordinates per vertex, for materials with a [`Pattern::Texture`]: empty when no
    /// vertex has any, else one per position.
    pub texture_coordinates: Vec<Vec2>,
    pub triangles: Vec<[u32; 3]>,
    pub labels: Vec<TriangleLabel>,
}

impl TriangleMesh {
    /// The three corners of triangle `index`.
    pub fn triangle(&self, index: usize) -> [Vec3; 3] {
        self.triangles[index].map(|vertex| self.positions[vertex as usize])
    }

    /// Appends another mesh, re-indexing its vertices. When only one of the two has texture
    /// coordinates, the other's vertices get (0, 0).
    pub fn append(&mut self, other: &TriangleMesh) {
        let base = self.positions.len() as u32;
        if !other.texture_coordinates.is_empty() || !self.texture_coordinates.is_empty() {
            self.texture_coordinates
                .resize(self.positions.len(), Vec2::ZERO);
            if other.texture_coordinates.is_empty() {
                self.texture_coordinates
                    .resize(self.positions.len() + other.positions.len(), Vec2::ZERO);
            } else {
                self.texture_coordinates
                    .extend_from_slice(&other.texture_coordinates);
            }
        }
        self.positions.extend_from_slice(&other.positions);
        self.triangles.extend(
            other
                .triangles
                .iter()
                .map(|triangle| triangle.map(|vertex| vertex + base)),
        );
        self.labels.extend_from_slice(&other.labels);
    }
}

/// A complete indoor world: layout, furniture, materials and the triangle mesh everything is made
/// of. The floor is the plane y = 0; y is up, as in Habitat.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Scene {
    /// Unique name, used as Habitat's `scene_id`.
    pub name: String,
    pub split: SceneSplit,
    /// The seed the scene was generated from (0 for loaded scenes).
    pub seed: u64,
    /// Floor-plane bounds of everything in the scene: a bounding box, which an L-shaped or
    /// courtyard house does not fill.
    pub bounds: Rect,
    pub wall_height: f32,
    pub rooms: Vec<Room>,
    pub doors: Vec<Door>,
    pub objects: Vec<ObjectInstance>,
    pub materials: Vec<Material>,
    /// The images of the materials' [`Pattern::Texture`]s; empty for generated houses. Shared,
    /// so that a renderer's shader holds the scene's textures without a copy of their texels.
    pub textures: Arc<[Texture]>,
    pub mesh: TriangleMesh,
}

impl Scene {
    /// The room whose interior contains `point` (floor plane), if any; doorways belong to none.
    pub fn room_at(&self, point: Vec2) -> Option<RoomId> {
        self.rooms
            .iter()
            .find(|room| room.bounds.contains(point))
            .map(|room| room.id)
    }

    /// The objects of one category.
    pub fn objects_of(&self, category: ObjectCategory) -> impl Iterator<Item = &ObjectInstance> {
        self.objects
            .iter()
            .filter(move |object| object.category == category)
    }
}
