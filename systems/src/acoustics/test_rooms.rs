//! Test scenes: rooms made of quads whose triangles face where the test says.

use std::sync::Arc;

use glam::{Vec2, Vec3};
use vxn_components::{
    Material, MaterialId, ObjectCategory, Pattern, Rect, Scene, SceneSplit, SemanticClass,
    TriangleLabel, TriangleMesh,
};

/// A material with the same absorption in every band.
pub(crate) fn uniform_material(absorption: f32, scattering: f32) -> Material {
    Material {
        name: format!("absorption {absorption}, scattering {scattering}"),
        albedo: [0.5; 3],
        pattern: Pattern::Solid,
        absorption: [absorption; 6],
        scattering,
    }
}

/// Builds a scene from quads and boxes.
#[derive(Default)]
pub(crate) struct RoomBuilder {
    mesh: TriangleMesh,
    materials: Vec<Material>,
}

impl RoomBuilder {
    /// Adds a material to the palette.
    pub fn material(&mut self, material: Material) -> MaterialId {
        self.materials.push(material);
        (self.materials.len() - 1) as MaterialId
    }

    /// A planar quad (corners in order around it) whose two triangles face along `facing`.
    pub fn quad(&mut self, corners: [Vec3; 4], facing: Vec3, material: MaterialId) {
        let normal = (corners[1] - corners[0]).cross(corners[2] - corners[0]);
        let corners = if normal.dot(facing) < 0.0 {
            [corners[0], corners[3], corners[2], corners[1]]
        } else {
            corners
        };
        let base = self.mesh.positions.len() as u32;
        self.mesh.positions.extend(corners);
        let label = TriangleLabel {
            class: SemanticClass::Wall,
            material,
            instance: None,
        };
        for triangle in [[0, 1, 2], [0, 2, 3]] {
            self.mesh
                .triangles
                .push(triangle.map(|corner| base + corner));
            self.mesh.labels.push(label);
        }
    }

    /// The six faces of the box from `min` to `max`, facing inwards (a room) or outwards (a
    /// solid block).
    pub fn cuboid(&mut self, min: Vec3, max: Vec3, inwards: bool, material: MaterialId) {
        let sign = if inwards { -1.0 } else { 1.0 };
        for axis in 0..3 {
            let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
            for (value, outward) in [(min[axis], -1.0), (max[axis], 1.0)] {
                let corner = |a: f32, b: f32| {
                    let mut point = Vec3::ZERO;
                    point[axis] = value;
                    point[u] = a;
                    point[v] = b;
                    point
                };
                let corners = [
                    corner(min[u], min[v]),
                    corner(max[u], min[v]),
                    corner(max[u], max[v]),
                    corner(min[u], max[v]),
                ];
                let mut facing = Vec3::ZERO;
                facing[axis] = outward * sign;
                self.quad(corners, facing, material);
            }
        }
    }

    /// The scene of everything added so far.
    pub fn finish(self) -> Scene {
        Scene {
            name: "acoustics_test_room".into(),
            split: SceneSplit::Train,
            seed: 0,
            bounds: Rect::new(Vec2::ZERO, Vec2::ONE),
            wall_height: 3.0,
            rooms: Vec::new(),
            doors: Vec::new(),
            objects: Vec::new(),
            materials: self.materials,
            textures: Arc::default(),
            mesh: self.mesh,
        }
    }

    /// An empty box room from the origin to `size`, every surface alike.
    pub fn shoebox(size: Vec3, absorption: f32, scattering: f32) -> Scene {
        let mut builder = Self::default();
        let material = builder.material(uniform_material(absorption, scattering));
        builder.cuboid(Vec3::ZERO, size, true, material);
        builder.finish()
    }

    /// An L-shaped room `height` high: the floor is the 6 × 4 m rectangle `x ∈ [0, 6]`,
    /// `z ∈ [0, 4]` joined to the 3 × 4 m rectangle `x ∈ [0, 3]`, `z ∈ [4, 8]`; every surface
    /// alike. Its volume is `36 · height` and its surface `72 + 28 · height`.
    pub fn l_shaped_room(height: f32, absorption: f32, scattering: f32) -> Scene {
        let mut builder = Self::default();
        let material = builder.material(uniform_material(absorption, scattering));
        let floor = |min: Vec2, max: Vec2, y: f32| {
            [
                Vec3::new(min.x, y, min.y),
                Vec3::new(max.x, y, min.y),
                Vec3::new(max.x, y, max.y),
                Vec3::new(min.x, y, max.y),
            ]
        };
        for (min, max) in [
            (Vec2::new(0.0, 0.0), Vec2::new(6.0, 4.0)),
            (Vec2::new(0.0, 4.0), Vec2::new(3.0, 8.0)),
        ] {
            builder.quad(floor(min, max, 0.0), Vec3::Y, material);
            builder.quad(floor(min, max, height), Vec3::NEG_Y, material);
        }
        // The outline's edges, each with the direction into the room.
        let walls = [
            (Vec2::new(0.0, 0.0), Vec2::new(6.0, 0.0), Vec3::Z),
            (Vec2::new(6.0, 0.0), Vec2::new(6.0, 4.0), Vec3::NEG_X),
            (Vec2::new(6.0, 4.0), Vec2::new(3.0, 4.0), Vec3::NEG_Z),
            (Vec2::new(3.0, 4.0), Vec2::new(3.0, 8.0), Vec3::NEG_X),
            (Vec2::new(3.0, 8.0), Vec2::new(0.0, 8.0), Vec3::NEG_Z),
            (Vec2::new(0.0, 8.0), Vec2::new(0.0, 0.0), Vec3::X),
        ];
        for (from, to, facing) in walls {
            let corners = [
                Vec3::new(from.x, 0.0, from.y),
                Vec3::new(to.x, 0.0, to.y),
                Vec3::new(to.x, height, to.y),
                Vec3::new(from.x, height, from.y),
            ];
            builder.quad(corners, facing, material);
        }
        builder.finish()
    }

    /// A 7 × 2.7 × 5 m living room with 24 pieces of box furniture of three materials, for
    /// timing.
    pub fn furnished_room() -> Scene {
        let mut builder = Self::default();
        let plaster = builder.material(uniform_material(0.03, 0.1));
        let wood = builder.material(uniform_material(0.1, 0.3));
        let fabric = builder.material(uniform_material(0.5, 0.6));
        builder.cuboid(Vec3::ZERO, Vec3::new(7.0, 2.7, 5.0), true, plaster);
        for index in 0..24 {
            let column = (index % 6) as f32;
            let row = (index / 6) as f32;
            let min = Vec3::new(0.3 + column * 1.1, 0.0, 0.3 + row * 1.15);
            let size = Vec3::new(0.6, 0.4 + 0.15 * ((index * 7) % 5) as f32, 0.5);
            let material = [wood, fabric][index % 2];
            builder.cuboid(min, min + size, false, material);
        }
        let mut scene = builder.finish();
        // Label the furniture as objects, as a scene would.
        for label in scene.mesh.labels.iter_mut().skip(12) {
            label.class = SemanticClass::Object(ObjectCategory::Table);
        }
        scene
    }
}

/// A furnished procedural house for timing, with points to listen at.
pub(crate) struct TimingHouse {
    pub scene: Scene,
    pub acoustic: super::AcousticScene,
}

impl TimingHouse {
    pub fn new() -> Self {
        use crate::scene::{HouseConfig, generate_house};
        let scene = generate_house(
            &HouseConfig::default(),
            "timing".into(),
            SceneSplit::Train,
            7,
        );
        let acoustic = super::AcousticScene::from_scene(&scene).unwrap();
        Self { scene, acoustic }
    }

    pub fn floor_area(&self) -> f32 {
        self.scene.rooms.iter().map(|room| room.bounds.area()).sum()
    }

    /// Whether a floor point is inside a room, half a metre from its walls and 0.4 m from every
    /// object's footprint.
    fn is_clear(&self, room: &vxn_components::Room, floor: Vec2) -> bool {
        room.bounds.expanded(-0.5).contains(floor)
            && self
                .scene
                .objects
                .iter()
                .all(|object| object.footprint_distance(floor) > 0.4)
    }

    /// Up to `per_room` clear points per room at ear height.
    pub fn room_points(&self, per_room: usize) -> Vec<Vec3> {
        self.scene
            .rooms
            .iter()
            .flat_map(|room| {
                let bounds = room.bounds.expanded(-0.5);
                (0..64)
                    .map(move |step| {
                        let cell = Vec2::new((step % 8) as f32 + 0.5, (step / 8) as f32 + 0.5);
                        bounds.min + bounds.size() * cell / 8.0
                    })
                    .filter(move |&floor| self.is_clear(room, floor))
                    .step_by(7)
                    .take(per_room)
                    .map(|floor| Vec3::new(floor.x, 1.5, floor.y))
            })
            .collect()
    }

    /// The points of `grid` that are clear in some room.
    pub fn grid_points(&self, grid: &super::ListeningGrid) -> Vec<Vec3> {
        let mut points = Vec::new();
        for room in &self.scene.rooms {
            let low = (room.bounds.min / grid.spacing).ceil().as_ivec2();
            let high = (room.bounds.max / grid.spacing).floor().as_ivec2();
            for x in low.x..=high.x {
                for z in low.y..=high.y {
                    let point = grid.position(super::GridPoint { x, z });
                    if self.is_clear(room, Vec2::new(point.x, point.z)) {
                        points.push(point);
                    }
                }
            }
        }
        points
    }
}

/// The system's load averages, for timing reports.
pub(crate) fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|text| {
            text.split_whitespace()
                .take(3)
                .collect::<Vec<_>>()
                .join(" ")
        })
        .unwrap_or_else(|_| "unknown".into())
}
