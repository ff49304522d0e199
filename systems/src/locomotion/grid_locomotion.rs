use glam::Vec2;

use crate::navigation::NavigationGrid;

/// How many times a move may hit an obstacle and slide along it before it stops.
const MAX_SLIDES: usize = 4;

/// How far before the first cell that is not navigable a blocked move stops, metres.
const STOP_SHORT: f32 = 1e-4;

/// Where a move ended, and whether something stopped it from going straight all the way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MoveOutcome {
    /// Where the agent ended up (floor plane).
    pub position: Vec2,
    /// Whether the full straight move was not possible (the agent hit an obstacle).
    pub collided: bool,
}

/// Moves the agent from `from` by `distance` along the unit vector `direction` over `grid`, like
/// Habitat's navmesh `try_step` with sliding: when the straight move leaves navigable space, the
/// agent goes as far as it can, then the rest of the displacement is projected onto the
/// obstacle's tangent and tried again (up to a few times), so that it slides along a wall it
/// meets at an angle and stops at a wall it meets head-on.
///
/// Along an obstacle oblique to the grid, whose navigable edge is a staircase of cells, a slide
/// may detour up to a cell away from the obstacle to pass the stairs; it still ends where the
/// straight slide would.
///
/// The result is navigable and never further than `distance` from `from`, provided `from` is
/// navigable; an agent at a point that is not stays where it is, collided. A direction or
/// distance that is zero or not finite moves nothing. Costs a few grid lookups per cell crossed.
pub fn move_on_grid(
    grid: &NavigationGrid,
    from: Vec2,
    direction: Vec2,
    distance: f32,
) -> MoveOutcome {
    if !grid.is_navigable(from) {
        return MoveOutcome {
            position: from,
            collided: true,
        };
    }
    let displacement = direction * distance;
    if !displacement.is_finite() || displacement == Vec2::ZERO {
        return MoveOutcome {
            position: from,
            collided: false,
        };
    }
    let mut position = from;
    let mut remaining = displacement;
    let mut collided = false;
    for _ in 0..MAX_SLIDES {
        let Some(blockage) = grid.first_blockage(position, position + remaining) else {
            position += remaining;
            break;
        };
        collided = true;
        let length = remaining.length();
        let fraction = (blockage.fraction - STOP_SHORT / length).max(0.0);
        let stop = position + remaining * fraction;
        // Rounding may leave the stop in the blocked cell; then the agent stays put.
        if grid.is_navigable(stop) {
            position = stop;
        }
        let left = remaining * (1.0 - fraction);
        remaining = left - blockage.normal * left.dot(blockage.normal).min(0.0);
        if remaining.length() <= STOP_SHORT {
            break;
        }
        if let Some(end) = slide_end(grid, position, blockage.normal, remaining) {
            position = end;
            break;
        }
    }
    MoveOutcome { position, collided }
}

/// The end of a slide by `slide` from `stop` along an obstacle of unit normal `normal`:
/// `stop + slide` if it can be reached straight or by a detour of up to a cell away from the
/// obstacle (step off by whole quarter cells, slide, step back), which passes the stairs of an
/// obstacle oblique to the grid; `None` when neither is navigable.
fn slide_end(grid: &NavigationGrid, stop: Vec2, normal: Vec2, slide: Vec2) -> Option<Vec2> {
    let end = stop + slide;
    let reachable = (0..=4).any(|quarters| {
        let offset = normal * (quarters as f32 * 0.25 * grid.cell_size());
        grid.segment_is_navigable(stop, stop + offset)
            && grid.segment_is_navigable(stop + offset, end + offset)
            && grid.segment_is_navigable(end + offset, end)
    });
    reachable.then_some(end)
}

#[cfg(test)]
mod tests {
    use glam::Vec2;
    use rand::{RngExt, SeedableRng};
    use rand_pcg::Pcg64Mcg;
    use vxn_components::AgentBody;

    use super::*;
    use crate::navigation::NavigationConfig;
    use crate::navigation::test_scenes::{furniture, house, scene, walled_room};

    /// A 6 × 4 m room with 0.2 m walls: free space is [0.3, 5.7] × [0.3, 3.7].
    fn room() -> NavigationGrid {
        NavigationGrid::from_scene(
            &scene(&walled_room(Vec2::ZERO, Vec2::new(6.0, 4.0), 0.2)),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap()
    }

    #[test]
    fn a_free_move_advances_exactly_the_distance() {
        let grid = room();
        let from = Vec2::new(2.0, 2.0);
        for angle in [0.0f32, 0.3, 2.0, -1.2] {
            let direction = Vec2::from_angle(angle);
            let outcome = move_on_grid(&grid, from, direction, 0.25);
            assert!(!outcome.collided);
            assert!(outcome.position.distance(from + direction * 0.25) < 1e-6);
        }
    }

    #[test]
    fn a_head_on_move_stops_at_the_wall() {
        let grid = room();
        let outcome = move_on_grid(&grid, Vec2::new(5.55, 2.0), Vec2::X, 0.25);
        assert!(outcome.collided);
        assert!(
            (outcome.position.x - 5.7).abs() < 1e-3 && outcome.position.x < 5.7,
            "{:?}",
            outcome
        );
        assert_eq!(outcome.position.y, 2.0);
        assert!(grid.is_navigable(outcome.position));
    }

    #[test]
    fn a_move_into_a_wall_at_an_angle_slides_along_it() {
        let grid = room();
        let from = Vec2::new(5.6, 2.0);
        for degrees in [30.0f32, 45.0, 60.0] {
            let direction = Vec2::from_angle(degrees.to_radians());
            let outcome = move_on_grid(&grid, from, direction, 0.25);
            assert!(outcome.collided, "{degrees}°");
            // Stopped at the wall (x = 5.7) with all of the motion along it kept.
            assert!(
                (outcome.position.x - 5.7).abs() < 1e-3,
                "{degrees}°: {:?}",
                outcome
            );
            let along = 0.25 * direction.y;
            assert!(
                (outcome.position.y - (from.y + along)).abs() < 1e-3,
                "{degrees}°: {:?}",
                outcome
            );
        }
    }

    #[test]
    fn a_move_into_a_turned_box_slides_along_its_side() {
        // A long box turned by 30°: moving at it 40° off its normal keeps most of the motion
        // along its side.
        let yaw = 30f32.to_radians();
        let (object, mesh) = furniture(Vec2::new(3.0, 2.0), Vec2::new(1.5, 0.2), 0.8, yaw);
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(6.0, 4.0), 0.2);
        parts.push(mesh);
        let grid = NavigationGrid::from_scene(
            &scene(&parts),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap();
        // The box's long side faces +z in its own frame; in the world its normal is turned by yaw.
        let normal = Vec2::new(yaw.sin(), yaw.cos());
        let along = Vec2::new(yaw.cos(), -yaw.sin());
        let from = Vec2::new(3.0, 2.0) + normal * 0.35;
        assert!(grid.is_navigable(from) && object.footprint_distance(from) > 0.1);
        let direction =
            (-normal * 40f32.to_radians().cos() + along * 40f32.to_radians().sin()).normalize();
        let outcome = move_on_grid(&grid, from, direction, 0.25);
        assert!(outcome.collided);
        let moved = outcome.position - from;
        let expected_along = 0.25 * 40f32.to_radians().sin();
        assert!(
            moved.dot(along) > 0.6 * expected_along,
            "{moved} along {along}"
        );
        assert!(moved.dot(along) <= expected_along + 1e-4);
    }

    #[test]
    fn moves_stay_navigable_and_within_their_distance() {
        let grid = NavigationGrid::from_scene(
            &house(),
            &AgentBody::default(),
            &NavigationConfig::default(),
        )
        .unwrap();
        let island = grid.largest_island().unwrap();
        let mut rng = Pcg64Mcg::seed_from_u64(17);
        for _ in 0..20_000 {
            let from = grid.sample_point(island, &mut rng);
            let direction = Vec2::from_angle(rng.random_range(0.0..std::f32::consts::TAU));
            let distance = if rng.random::<bool>() { 0.25 } else { 1.0 };
            let outcome = move_on_grid(&grid, from, direction, distance);
            assert!(
                grid.is_navigable(outcome.position),
                "{from} {direction} → {outcome:?}"
            );
            assert!(outcome.position.distance(from) <= distance + 1e-5);
            let straight = grid.segment_is_navigable(from, from + direction * distance);
            assert_eq!(outcome.collided, !straight);
            if straight {
                assert_eq!(outcome.position, from + direction * distance);
            }
        }
    }

    #[test]
    fn degenerate_moves_stay_put() {
        let grid = room();
        let inside_wall = Vec2::new(0.1, 2.0);
        assert_eq!(
            move_on_grid(&grid, inside_wall, Vec2::X, 0.25),
            MoveOutcome {
                position: inside_wall,
                collided: true
            }
        );
        let from = Vec2::new(2.0, 2.0);
        for (direction, distance) in [(Vec2::X, 0.0), (Vec2::NAN, 0.25), (Vec2::X, f32::INFINITY)] {
            assert_eq!(
                move_on_grid(&grid, from, direction, distance),
                MoveOutcome {
                    position: from,
                    collided: false
                }
            );
        }
    }
}
