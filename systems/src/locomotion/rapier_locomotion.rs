use glam::{Vec2, Vec3};
use rapier3d::control::{CharacterLength, KinematicCharacterController};
use rapier3d::parry::query::DefaultQueryDispatcher;
use rapier3d::prelude::{
    BroadPhaseBvh, ColliderBuilder, ColliderSet, Cylinder, IntegrationParameters, Pose,
    QueryFilter, RigidBodySet,
};
use vxn_components::{AgentBody, Scene, is_floor_triangle};

use super::MoveOutcome;
use crate::navigation::NavigationConfig;

/// The gap rapier's controller keeps between the body and obstacles, metres. The cylinder is
/// made this much thinner than the body so that it stops at the body's radius from them.
const CONTROLLER_GAP: f32 = 0.002;

/// A move that ends further than this from its straight target counts as collided, metres.
const COLLISION_TOLERANCE: f32 = 1e-3;

/// Locomotion through rapier's kinematic character controller: the agent is a vertical cylinder
/// of the body's radius spanning from `max_climb` above the floor to the body's height, moved
/// with sliding against a triangle-mesh collider of the scene geometry in that height band (the
/// floor and what lies wholly above or below the band are left out, as in the navigation grid).
///
/// Built once per scene; [`RapierLocomotion::move_agent`] takes `&self`, so many threads can
/// move agents at once.
pub struct RapierLocomotion {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    broad_phase: BroadPhaseBvh,
    controller: KinematicCharacterController,
    cylinder: Cylinder,
    /// Height of the cylinder's centre above the floor, metres.
    cylinder_centre_height: f32,
}

impl RapierLocomotion {
    /// Builds the colliders of `scene` for `body`, with the default [`NavigationConfig`]'s
    /// `max_climb`.
    pub fn from_scene(scene: &Scene, body: &AgentBody) -> RapierLocomotion {
        Self::from_scene_with_max_climb(scene, body, NavigationConfig::default().max_climb)
    }

    /// Builds the colliders of `scene` for `body`, ignoring geometry lower than `max_climb`
    /// (use the navigation grid's [`NavigationConfig::max_climb`] so both modes agree).
    pub fn from_scene_with_max_climb(
        scene: &Scene,
        body: &AgentBody,
        max_climb: f32,
    ) -> RapierLocomotion {
        let mesh = &scene.mesh;
        let triangles: Vec<[u32; 3]> = (0..mesh.triangles.len())
            .filter(|&index| {
                let triangle = mesh.triangle(index);
                let lowest = triangle
                    .iter()
                    .map(|corner| corner.y)
                    .fold(f32::INFINITY, f32::min);
                let highest = triangle
                    .iter()
                    .map(|corner| corner.y)
                    .fold(f32::NEG_INFINITY, f32::max);
                let area = (triangle[1] - triangle[0])
                    .cross(triangle[2] - triangle[0])
                    .length();
                !is_floor_triangle(&triangle, max_climb)
                    && highest > max_climb
                    && lowest < body.height
                    && area > 0.0
            })
            .map(|index| mesh.triangles[index])
            .collect();

        let bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut broad_phase = BroadPhaseBvh::new();
        if !triangles.is_empty() {
            let collider = ColliderBuilder::trimesh(mesh.positions.clone(), triangles)
                .expect("a triangle mesh with triangles builds")
                .build();
            let aabb = collider.compute_aabb();
            let handle = colliders.insert(collider);
            broad_phase.set_aabb(&IntegrationParameters::default(), handle, aabb);
        }

        let half_height = 0.5 * (body.height - max_climb).max(0.0);
        RapierLocomotion {
            bodies,
            colliders,
            broad_phase,
            controller: KinematicCharacterController {
                offset: CharacterLength::Absolute(CONTROLLER_GAP),
                slide: true,
                autostep: None,
                snap_to_ground: None,
                ..KinematicCharacterController::default()
            },
            cylinder: Cylinder::new(
                half_height,
                (body.radius - CONTROLLER_GAP).max(CONTROLLER_GAP),
            ),
            cylinder_centre_height: max_climb + half_height,
        }
    }

    /// Moves the agent from `from` by `distance` along the unit vector `direction`, sliding along
    /// what it hits; `collided` when it ends more than a millimetre from the straight target.
    pub fn move_agent(&self, from: Vec2, direction: Vec2, distance: f32) -> MoveOutcome {
        let desired = direction * distance;
        if !desired.is_finite() || !from.is_finite() {
            return MoveOutcome {
                position: from,
                collided: false,
            };
        }
        let queries = self.broad_phase.as_query_pipeline(
            &DefaultQueryDispatcher,
            &self.bodies,
            &self.colliders,
            QueryFilter::default(),
        );
        let pose = Pose::from_translation(Vec3::new(from.x, self.cylinder_centre_height, from.y));
        let movement = self.controller.move_shape(
            1.0,
            &queries,
            &self.cylinder,
            &pose,
            Vec3::new(desired.x, 0.0, desired.y),
            |_| {},
        );
        let moved = Vec2::new(movement.translation.x, movement.translation.z);
        MoveOutcome {
            position: from + moved,
            collided: moved.distance(desired) > COLLISION_TOLERANCE,
        }
    }
}

#[cfg(test)]
mod tests {
    use glam::Vec2;
    use vxn_components::{AgentBody, Rect, TriangleMesh};

    use super::*;
    use crate::locomotion::move_on_grid;
    use crate::navigation::NavigationGrid;
    use crate::navigation::test_scenes::{scene, wall, walled_room};

    /// Distance from `point` to the rectangle `rect` (zero inside).
    fn distance_to_rect(point: Vec2, rect: Rect) -> f32 {
        point.distance(point.clamp(rect.min, rect.max))
    }

    #[test]
    fn rapier_and_the_grid_agree_on_which_moves_are_blocked() {
        let body = AgentBody::default();
        // A corridor [0, 8] × [0, 3] with 0.2 m walls and a pillar, all on the 0.1 m grid so
        // that the grid's free space is exactly the body's.
        let pillar = Rect::new(Vec2::new(3.0, 1.0), Vec2::new(3.6, 1.6));
        let mut parts: Vec<TriangleMesh> = walled_room(Vec2::ZERO, Vec2::new(8.0, 3.0), 0.2);
        parts.push(wall(pillar.min, pillar.max));
        let scene = scene(&parts);
        let obstacles = [
            Rect::new(Vec2::ZERO, Vec2::new(8.0, 0.2)),
            Rect::new(Vec2::new(0.0, 2.8), Vec2::new(8.0, 3.0)),
            Rect::new(Vec2::ZERO, Vec2::new(0.2, 3.0)),
            Rect::new(Vec2::new(7.8, 0.0), Vec2::new(8.0, 3.0)),
            pillar,
        ];
        let clearance = |point: Vec2| {
            obstacles
                .iter()
                .map(|&rect| distance_to_rect(point, rect))
                .fold(f32::INFINITY, f32::min)
                - body.radius
        };
        let grid = NavigationGrid::from_scene(&scene, &body, &NavigationConfig::default()).unwrap();
        let rapier = RapierLocomotion::from_scene(&scene, &body);

        let step = body.step_length;
        let (mut blocked, mut free, mut compared) = (0, 0, 0);
        for row in 0..14 {
            for column in 0..33 {
                let from = Vec2::new(0.33 + 0.23 * column as f32, 0.32 + 0.17 * row as f32);
                if clearance(from) < 0.02 {
                    continue;
                }
                for direction_index in 0..12 {
                    let direction = Vec2::from_angle(direction_index as f32 * 30f32.to_radians());
                    // The truth: the least clearance along the straight move.
                    let least = (0..=200)
                        .map(|sample| clearance(from + direction * (step * sample as f32 / 200.0)))
                        .fold(f32::INFINITY, f32::min);
                    // Away from the threshold by more than the grid's discretisation, which is
                    // exact along these walls but squares off the rounded clearance around
                    // convex corners by up to (√2 − 1) · radius ≈ 4 cm.
                    if least.abs() < 0.05 {
                        continue;
                    }
                    let expected_collision = least < 0.0;
                    let on_grid = move_on_grid(&grid, from, direction, step);
                    let with_rapier = rapier.move_agent(from, direction, step);
                    let case = format!(
                        "{from} towards {direction}: grid {on_grid:?}, rapier {with_rapier:?}"
                    );
                    assert_eq!(on_grid.collided, expected_collision, "{case}");
                    assert_eq!(with_rapier.collided, expected_collision, "{case}");
                    compared += 1;
                    if expected_collision {
                        blocked += 1;
                    } else {
                        free += 1;
                        let target = from + direction * step;
                        assert!(on_grid.position.distance(target) < 1e-5, "{case}");
                        assert!(with_rapier.position.distance(target) < 1e-3, "{case}");
                    }
                }
            }
        }
        assert!(
            blocked > 150 && free > 2000,
            "{blocked} blocked, {free} free of {compared}"
        );
    }

    #[test]
    fn rapier_slides_along_a_wall_like_the_grid() {
        let body = AgentBody::default();
        let scene = scene(&walled_room(Vec2::ZERO, Vec2::new(6.0, 4.0), 0.2));
        let grid = NavigationGrid::from_scene(&scene, &body, &NavigationConfig::default()).unwrap();
        let rapier = RapierLocomotion::from_scene(&scene, &body);
        let from = Vec2::new(5.6, 2.0);
        for degrees in [0.0f32, 30.0, 45.0, 60.0, -45.0] {
            let direction = Vec2::from_angle(degrees.to_radians());
            let on_grid = move_on_grid(&grid, from, direction, 0.25);
            let with_rapier = rapier.move_agent(from, direction, 0.25);
            assert!(on_grid.collided && with_rapier.collided, "{degrees}°");
            assert!(
                on_grid.position.distance(with_rapier.position) < 0.01,
                "{degrees}°: grid {on_grid:?}, rapier {with_rapier:?}"
            );
        }
    }

    #[test]
    fn rapier_locomotion_can_be_shared_between_threads() {
        fn assert_shareable<T: Send + Sync>() {}
        assert_shareable::<RapierLocomotion>();
    }
}
