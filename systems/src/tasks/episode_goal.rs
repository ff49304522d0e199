//! The geodesic field of an episode's goal, and the check that a loaded episode can be solved.

use glam::{Vec2, Vec3};
use vxn_components::{Episode, EpisodeGoal, ObjectCategory, Scene};

use super::goal_pool::floor_point;
use crate::navigation::{GeodesicField, NavigationGrid};

/// Why a loaded episode cannot be used in a scene.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EpisodeError {
    #[error("episode {id}: the start {start:?} is not on navigable floor")]
    StartNotNavigable { id: u64, start: Vec2 },
    #[error("episode {id}: the scene has no {category:?} to find", category = category.name())]
    CategoryAbsent { id: u64, category: ObjectCategory },
    #[error("episode {id}: the goal {goal:?} is not on navigable floor")]
    GoalNotNavigable { id: u64, goal: EpisodeGoal },
    #[error("episode {id}: the goal cannot be reached from the start {start:?}")]
    GoalUnreachable { id: u64, start: Vec2 },
    #[error("episode {id}: a position, heading or distance is not a finite number")]
    NotFinite { id: u64 },
}

/// The geodesic field of distances to `goal`: to its point, or to the nearest footprint of any
/// instance of its category. `None` when the point is not navigable or the category is absent.
pub fn goal_field(
    grid: &NavigationGrid,
    scene: &Scene,
    goal: &EpisodeGoal,
) -> Option<GeodesicField> {
    match goal {
        EpisodeGoal::Point { position } => {
            GeodesicField::to_point(grid, Vec2::new(position.x, position.z))
        }
        EpisodeGoal::Category { category } => {
            let instances: Vec<_> = scene.objects_of(*category).collect();
            GeodesicField::to_footprints(grid, &instances)
        }
    }
}

/// The geodesic distance from `start` to `goal` and the corners of a shortest path there, on the
/// floor (y = 0) as sampled episodes store them, both as `grid` measures them; `None` when the
/// goal has no field or cannot be reached from `start`.
pub fn shortest_route(
    grid: &NavigationGrid,
    scene: &Scene,
    goal: &EpisodeGoal,
    start: Vec2,
) -> Option<(f32, Vec<Vec3>)> {
    let field = goal_field(grid, scene, goal)?;
    let distance = field
        .distance(grid, start)
        .filter(|distance| distance.is_finite())?;
    let corners = field.shortest_path(grid, start)?;
    Some((distance, corners.into_iter().map(floor_point).collect()))
}

/// Checks that a loaded episode can be solved in `scene`: finite numbers, a navigable start, and a
/// goal reachable from it. Returns the goal field and the geodesic distance from the start as
/// this grid measures it.
pub fn validate_episode(
    grid: &NavigationGrid,
    scene: &Scene,
    episode: &Episode,
) -> Result<(GeodesicField, f32), EpisodeError> {
    let id = episode.id;
    let goal_finite = match &episode.goal {
        EpisodeGoal::Point { position } => position.is_finite(),
        EpisodeGoal::Category { .. } => true,
    };
    let finite = goal_finite
        && episode.start_position.is_finite()
        && episode.start_yaw.is_finite()
        && episode.geodesic_distance.is_finite()
        && episode.euclidean_distance.is_finite();
    if !finite {
        return Err(EpisodeError::NotFinite { id });
    }
    let start = Vec2::new(episode.start_position.x, episode.start_position.z);
    if !grid.is_navigable(start) {
        return Err(EpisodeError::StartNotNavigable { id, start });
    }
    if let EpisodeGoal::Category { category } = episode.goal
        && scene.objects_of(category).next().is_none()
    {
        return Err(EpisodeError::CategoryAbsent { id, category });
    }
    let field =
        goal_field(grid, scene, &episode.goal).ok_or_else(|| EpisodeError::GoalNotNavigable {
            id,
            goal: episode.goal.clone(),
        })?;
    let distance = field
        .distance(grid, start)
        .filter(|distance| distance.is_finite())
        .ok_or(EpisodeError::GoalUnreachable { id, start })?;
    Ok((field, distance))
}

#[cfg(test)]
mod tests {
    use glam::Vec3;
    use vxn_components::{AgentBody, SoundSource, Split, TargetDescription, Task};

    use super::*;
    use crate::navigation::NavigationConfig;
    use crate::navigation::test_scenes::{scene, walled_room};

    /// Two closed 4 × 4 m rooms side by side, with no way between them.
    fn two_closed_rooms() -> (Scene, NavigationGrid) {
        let mut parts = walled_room(Vec2::ZERO, Vec2::new(4.0, 4.0), 0.2);
        parts.extend(walled_room(Vec2::new(5.0, 0.0), Vec2::new(9.0, 4.0), 0.2));
        let scene = scene(&parts);
        let grid =
            NavigationGrid::from_scene(&scene, &AgentBody::default(), &NavigationConfig::default())
                .unwrap();
        (scene, grid)
    }

    fn episode(start: Vec3, goal: EpisodeGoal) -> Episode {
        Episode {
            id: 7,
            scene: 0,
            split: Split::ValUnseen,
            task: Task::ImageGoal,
            start_position: start,
            start_yaw: 0.0,
            goal,
            geodesic_distance: 1.0,
            euclidean_distance: 1.0,
            target: TargetDescription::Image {
                position: Vec3::ZERO,
                yaw: 0.0,
            },
            sound: SoundSource {
                instance: 0,
                position: Vec3::ZERO,
                sound: 0,
            },
            shortest_path: Vec::new(),
        }
    }

    #[test]
    fn a_reachable_goal_validates_with_its_distance() {
        let (scene, grid) = two_closed_rooms();
        let goal = EpisodeGoal::Point {
            position: Vec3::new(3.0, 0.0, 2.0),
        };
        let (field, distance) =
            validate_episode(&grid, &scene, &episode(Vec3::new(1.0, 0.0, 2.0), goal)).unwrap();
        assert!((distance - 2.0).abs() < 1e-4, "{distance}");
        assert_eq!(field.distance(&grid, Vec2::new(1.0, 2.0)), Some(distance));
    }

    #[test]
    fn unusable_episodes_are_rejected_with_the_reason() {
        let (scene, grid) = two_closed_rooms();
        let in_first = Vec3::new(1.0, 0.0, 2.0);
        let in_second = EpisodeGoal::Point {
            position: Vec3::new(7.0, 0.0, 2.0),
        };
        let error = validate_episode(&grid, &scene, &episode(in_first, in_second.clone()));
        assert_eq!(
            error.unwrap_err(),
            EpisodeError::GoalUnreachable {
                id: 7,
                start: Vec2::new(1.0, 2.0)
            }
        );
        let in_wall = EpisodeGoal::Point {
            position: Vec3::new(4.5, 0.0, 2.0),
        };
        let error = validate_episode(&grid, &scene, &episode(in_first, in_wall.clone()));
        assert_eq!(
            error.unwrap_err(),
            EpisodeError::GoalNotNavigable {
                id: 7,
                goal: in_wall
            }
        );
        let error = validate_episode(
            &grid,
            &scene,
            &episode(Vec3::new(4.5, 0.0, 2.0), in_second.clone()),
        );
        assert!(matches!(error, Err(EpisodeError::StartNotNavigable { .. })));
        let sofa = EpisodeGoal::Category {
            category: ObjectCategory::Sofa,
        };
        let error = validate_episode(&grid, &scene, &episode(in_first, sofa));
        assert_eq!(
            error.unwrap_err(),
            EpisodeError::CategoryAbsent {
                id: 7,
                category: ObjectCategory::Sofa
            }
        );
        let mut not_finite = episode(in_first, in_second);
        not_finite.geodesic_distance = f32::INFINITY;
        let error = validate_episode(&grid, &scene, &not_finite).unwrap_err();
        assert_eq!(error, EpisodeError::NotFinite { id: 7 });
        assert!(error.to_string().contains("episode 7"));
    }
}
