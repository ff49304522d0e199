//! Hand-made scenes for tests: floor quads, wall boxes and furniture boxes.

use std::sync::Arc;

use glam::{Vec2, Vec3};
use vxn_components::{
    ObjectCategory, ObjectInstance, Rect, Scene, SceneSplit, SemanticClass, TriangleLabel,
    TriangleMesh,
};

/// Height of test walls, metres.
pub(crate) const WALL_HEIGHT: f32 = 2.5;

fn label(class: SemanticClass) -> TriangleLabel {
    TriangleLabel {
        class,
        material: 0,
        instance: None,
    }
}

/// An upward-facing floor quad at y = 0 over the rectangle from `min` to `max` (x, z).
pub(crate) fn floor(min: Vec2, max: Vec2) -> TriangleMesh {
    TriangleMesh {
        positions: vec![
            Vec3::new(min.x, 0.0, min.y),
            Vec3::new(min.x, 0.0, max.y),
            Vec3::new(max.x, 0.0, max.y),
            Vec3::new(max.x, 0.0, min.y),
        ],
        texture_coordinates: Vec::new(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        labels: vec![label(SemanticClass::Floor); 2],
    }
}

/// A closed box from `min` to `max` whose triangles face outwards.
pub(crate) fn solid_box(min: Vec3, max: Vec3, class: SemanticClass) -> TriangleMesh {
    let centre = (min + max) * 0.5;
    let mut mesh = TriangleMesh::default();
    for axis in 0..3 {
        let (first, second) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [min[axis], max[axis]] {
            let base = mesh.positions.len() as u32;
            for (u, v) in [(0, 0), (1, 0), (1, 1), (0, 1)] {
                let mut corner = Vec3::ZERO;
                corner[axis] = side;
                corner[first] = if u == 0 { min[first] } else { max[first] };
                corner[second] = if v == 0 { min[second] } else { max[second] };
                mesh.positions.push(corner);
            }
            let mut face = [[base, base + 1, base + 2], [base, base + 2, base + 3]];
            let corner = |index: u32| mesh.positions[index as usize];
            let normal = (corner(base + 1) - corner(base)).cross(corner(base + 2) - corner(base));
            let mut outward = Vec3::ZERO;
            outward[axis] = side - centre[axis];
            if normal.dot(outward) < 0.0 {
                face = face.map(|[a, b, c]| [a, c, b]);
            }
            mesh.triangles.extend(face);
            mesh.labels.extend([label(class); 2]);
        }
    }
    mesh
}

/// A wall box over the rectangle from `min` to `max` (x, z), from the floor to [`WALL_HEIGHT`].
pub(crate) fn wall(min: Vec2, max: Vec2) -> TriangleMesh {
    solid_box(
        Vec3::new(min.x, 0.0, min.y),
        Vec3::new(max.x, WALL_HEIGHT, max.y),
        SemanticClass::Wall,
    )
}

/// A downward-facing ceiling quad at [`WALL_HEIGHT`] over the rectangle from `min` to `max`.
pub(crate) fn ceiling(min: Vec2, max: Vec2) -> TriangleMesh {
    let mut mesh = floor(min, max);
    for position in &mut mesh.positions {
        position.y = WALL_HEIGHT;
    }
    for triangle in &mut mesh.triangles {
        triangle.swap(1, 2);
    }
    mesh.labels = vec![label(SemanticClass::Ceiling); 2];
    mesh
}

/// A room's floor from `min` to `max` with a ceiling over it and walls of `thickness` just
/// inside its edges.
pub(crate) fn walled_room(min: Vec2, max: Vec2, thickness: f32) -> Vec<TriangleMesh> {
    vec![
        floor(min, max),
        ceiling(min, max),
        wall(min, Vec2::new(max.x, min.y + thickness)),
        wall(Vec2::new(min.x, max.y - thickness), max),
        wall(min, Vec2::new(min.x + thickness, max.y)),
        wall(Vec2::new(max.x - thickness, min.y), max),
    ]
}

/// A scene made of `parts`.
pub(crate) fn scene(parts: &[TriangleMesh]) -> Scene {
    let mut mesh = TriangleMesh::default();
    for part in parts {
        mesh.append(part);
    }
    let mut bounds = Rect::new(Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY));
    for position in &mesh.positions {
        let point = Vec2::new(position.x, position.z);
        bounds = Rect::new(bounds.min.min(point), bounds.max.max(point));
    }
    Scene {
        name: "test".into(),
        split: SceneSplit::Train,
        seed: 0,
        bounds,
        wall_height: WALL_HEIGHT,
        rooms: Vec::new(),
        doors: Vec::new(),
        objects: Vec::new(),
        materials: Vec::new(),
        textures: Arc::default(),
        mesh,
    }
}

/// `mesh` turned by `yaw` about the vertical axis through `centre` (x, z), counter-clockwise
/// seen from above, the rotation of [`ObjectInstance::yaw`].
pub(crate) fn rotated(mut mesh: TriangleMesh, centre: Vec2, yaw: f32) -> TriangleMesh {
    let (sin, cos) = yaw.sin_cos();
    for position in &mut mesh.positions {
        let offset = Vec2::new(position.x, position.z) - centre;
        position.x = centre.x + cos * offset.x + sin * offset.y;
        position.z = centre.y - sin * offset.x + cos * offset.y;
    }
    mesh
}

/// A piece of furniture and its box mesh: centred at `centre` (x, z) on the floor, `height`
/// tall, with footprint half extents `half_extents` (x, z), turned by `yaw`.
pub(crate) fn furniture(
    centre: Vec2,
    half_extents: Vec2,
    height: f32,
    yaw: f32,
) -> (ObjectInstance, TriangleMesh) {
    let object = ObjectInstance {
        id: 0,
        category: ObjectCategory::Table,
        room: 0,
        center: Vec3::new(centre.x, 0.5 * height, centre.y),
        half_extents: Vec3::new(half_extents.x, 0.5 * height, half_extents.y),
        yaw,
    };
    let mesh = solid_box(
        object.center - object.half_extents,
        object.center + object.half_extents,
        SemanticClass::Object(ObjectCategory::Table),
    );
    (object, rotated(mesh, centre, yaw))
}

/// A 16 × 12 m house of twelve 4 × 4 m rooms (walls 0.2 m thick on the outside, 0.15 m inside)
/// joined by 0.9 m doors, with a few pieces of furniture, some turned.
pub(crate) fn house() -> Scene {
    let size = Vec2::new(16.0, 12.0);
    let mut parts = walled_room(Vec2::ZERO, size, 0.2);
    let half_thickness = 0.075;
    let door = 0.9;
    // Walls between columns of rooms at x = 4, 8, 12, each with a door into every room row.
    for x in [4.0, 8.0, 12.0] {
        let mut z = 0.0;
        for door_start in [1.2, 6.3, 9.1] {
            parts.push(wall(
                Vec2::new(x - half_thickness, z),
                Vec2::new(x + half_thickness, door_start),
            ));
            z = door_start + door;
        }
        parts.push(wall(
            Vec2::new(x - half_thickness, z),
            Vec2::new(x + half_thickness, size.y),
        ));
    }
    // Walls between rows of rooms at z = 4 and 8, each with a door into every room column.
    for z in [4.0, 8.0] {
        let mut x = 0.0;
        for door_start in [1.7, 5.4, 10.2, 13.5] {
            parts.push(wall(
                Vec2::new(x, z - half_thickness),
                Vec2::new(door_start, z + half_thickness),
            ));
            x = door_start + door;
        }
        parts.push(wall(
            Vec2::new(x, z - half_thickness),
            Vec2::new(size.x, z + half_thickness),
        ));
    }
    for (centre, half_extents, height, yaw) in [
        (Vec2::new(2.0, 2.5), Vec2::new(0.6, 0.4), 0.75, 0.0),
        (Vec2::new(6.3, 9.7), Vec2::new(1.0, 0.8), 0.5, 0.3),
        (Vec2::new(10.0, 2.0), Vec2::new(0.4, 0.4), 0.45, 0.7),
        (Vec2::new(14.0, 6.0), Vec2::new(0.5, 0.3), 2.0, 0.0),
    ] {
        parts.push(furniture(centre, half_extents, height, yaw).1);
    }
    scene(&parts)
}
