//! Sampling episodes of the four tasks: streamed training episodes from a scene's [`GoalPool`],
//! fixed validation sets with goals of their own.

use std::f32::consts::TAU;
use std::sync::Arc;

use glam::{Vec2, Vec3};
use rand::{Rng, RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use vxn_components::{Episode, Scene, SceneId, SoundSource, Split, TargetDescription, Task};

use super::goal_pool::{
    GoalSpec, PooledGoal, anchor_goals, category_goals, draw_image_goal, floor_point,
};
use super::{EpisodeSamplingConfig, GoalPool, Vocabulary, describe_route, room_visits};
use crate::navigation::{GeodesicField, IslandId, NavigationGrid};

/// Why no episode could be sampled.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SamplingError {
    #[error("scene {scene}: no navigable floor")]
    NoNavigableFloor { scene: SceneId },
    #[error("scene {scene}: no reachable goal for {task} episodes", task = task.name())]
    NoGoal { scene: SceneId, task: Task },
    #[error("scene {scene}: no start reaches a {task} goal", task = task.name())]
    NoStart { scene: SceneId, task: Task },
}

/// A sampled episode and the geodesic field of its goal (shared with its goal pool, or with the
/// other validation episodes of its category).
#[derive(Clone, Debug)]
pub struct SampledEpisode {
    pub episode: Episode,
    pub goal_field: Arc<GeodesicField>,
}

/// A scene as episodes are sampled in it.
#[derive(Clone, Copy)]
pub struct SamplingScene<'a> {
    /// Its index in the scene library, stored in the episodes.
    pub id: SceneId,
    pub scene: &'a Scene,
    /// The navigation grid built from `scene` for the agent's body.
    pub grid: &'a NavigationGrid,
}

/// Samples episodes under an [`EpisodeSamplingConfig`]. Episodes start and end on the grid's
/// largest island, so every goal is reachable and every distance finite.
#[derive(Debug)]
pub struct TaskSampler {
    config: EpisodeSamplingConfig,
    vocabulary: Vocabulary,
}

/// A start that reaches the goal, with its distances.
#[derive(Clone, Copy)]
struct Start {
    position: Vec2,
    geodesic: f32,
    euclidean: f32,
}

impl TaskSampler {
    /// A sampler under `config` (check user input with [`EpisodeSamplingConfig::validate`]).
    pub fn new(config: EpisodeSamplingConfig) -> Self {
        Self {
            config,
            vocabulary: Vocabulary::route_instructions(),
        }
    }

    /// The configuration it samples under.
    pub fn config(&self) -> &EpisodeSamplingConfig {
        &self.config
    }

    /// The vocabulary VLN instruction tokens index.
    pub fn vocabulary(&self) -> &Vocabulary {
        &self.vocabulary
    }

    /// The scene's training goal pool under this sampler's configuration, drawn from `seed`.
    /// Takes tens of milliseconds for a ten-room house (one geodesic field per goal).
    pub fn build_pool(&self, scene: &Scene, grid: &NavigationGrid, seed: u64) -> GoalPool {
        GoalPool::build(scene, grid, &self.config, seed)
    }

    /// One training episode: a goal drawn from `pool` (built from the same scene and grid) and a
    /// start rejection-sampled by O(1) field lookups. At most `goal_attempts × start_attempts`
    /// starts are drawn; when none meets the constraints the reachable start closest to the
    /// distance range is used, so the stream never stalls. Besides the lookups, each episode
    /// costs one shortest-path extraction, and for VLN one route instruction (microseconds).
    pub fn sample_training_episode(
        &self,
        scene: SamplingScene,
        pool: &GoalPool,
        task: Task,
        id: u64,
        rng: &mut impl Rng,
    ) -> Result<SampledEpisode, SamplingError> {
        let island = pool
            .island()
            .ok_or(SamplingError::NoNavigableFloor { scene: scene.id })?;
        let goals = pool.goals(task);
        if goals.is_empty() {
            return Err(SamplingError::NoGoal {
                scene: scene.id,
                task,
            });
        }
        let header = EpisodeHeader {
            scene,
            island,
            split: Split::Train,
            task,
            id,
        };
        self.sample_episode(&header, rng, |rng| {
            Some(&goals[rng.random_range(0..goals.len())])
        })
    }

    /// `ids.len()` fixed episodes of `task` in `split`, numbered by `ids`, each with a goal drawn
    /// for it and its own geodesic field (object-goal episodes share one field per category).
    /// Episode `i` depends only on `seed` and `i`, so the set is the same for any thread count.
    pub fn sample_validation_episodes(
        &self,
        scene: SamplingScene,
        split: Split,
        task: Task,
        ids: std::ops::Range<u64>,
        seed: u64,
    ) -> Result<Vec<SampledEpisode>, SamplingError> {
        let island = scene
            .grid
            .largest_island()
            .ok_or(SamplingError::NoNavigableFloor { scene: scene.id })?;
        let (scene_data, grid) = (scene.scene, scene.grid);
        let config = &self.config;
        // Object goals share one field per category; anchors get a field per episode.
        let categories = match task {
            Task::ObjectGoal => category_goals(scene_data, grid, island, config),
            _ => Vec::new(),
        };
        let anchors = match task {
            Task::AudioGoal | Task::Vln => anchor_goals(scene_data, grid, island, config),
            _ => Vec::new(),
        };
        let no_goals = match task {
            Task::ImageGoal => scene_data.objects.is_empty(),
            Task::ObjectGoal => categories.is_empty(),
            Task::AudioGoal | Task::Vln => anchors.is_empty(),
        };
        if no_goals {
            return Err(SamplingError::NoGoal {
                scene: scene.id,
                task,
            });
        }
        ids.into_par_iter()
            .map(|id| {
                let mut rng = Pcg64Mcg::seed_from_u64(
                    seed ^ id.wrapping_add(1).wrapping_mul(0x9e37_79b9_7f4a_7c15),
                );
                let header = EpisodeHeader {
                    scene,
                    island,
                    split,
                    task,
                    id,
                };
                match task {
                    Task::ObjectGoal => self.sample_episode(&header, &mut rng, |rng| {
                        Some(&categories[rng.random_range(0..categories.len())])
                    }),
                    Task::ImageGoal => self.sample_episode(&header, &mut rng, |rng| {
                        let spec = draw_image_goal(scene_data, grid, island, config, rng)?;
                        PooledGoal::new(grid, scene_data, spec)
                    }),
                    Task::AudioGoal | Task::Vln => self.sample_episode(&header, &mut rng, |rng| {
                        let spec = anchors[rng.random_range(0..anchors.len())].clone();
                        PooledGoal::new(grid, scene_data, spec)
                    }),
                }
            })
            .collect()
    }

    /// Draws up to `goal_attempts` goals and `start_attempts` starts for each until an episode
    /// meets every constraint; otherwise builds one from the reachable start closest to the
    /// distance range.
    fn sample_episode<G: std::borrow::Borrow<PooledGoal>, R: Rng>(
        &self,
        header: &EpisodeHeader,
        rng: &mut R,
        mut draw_goal: impl FnMut(&mut R) -> Option<G>,
    ) -> Result<SampledEpisode, SamplingError> {
        let mut goals: Vec<G> = Vec::new();
        // The best start that missed the constraints: (distance-range violation, goal, start).
        let mut fallback: Option<(f32, usize, Start)> = None;
        for _ in 0..self.config.goal_attempts {
            let Some(goal) = draw_goal(rng) else { continue };
            goals.push(goal);
            let goal_index = goals.len() - 1;
            let goal = goals[goal_index].borrow();
            for _ in 0..self.config.start_attempts {
                let Some(start) = self.draw_start(header, goal, rng) else {
                    continue;
                };
                let violation = self
                    .config
                    .distance_range(header.task)
                    .violation(start.geodesic);
                if fallback.is_none_or(|(best, ..)| violation < best) {
                    fallback = Some((violation, goal_index, start));
                }
                if violation > 0.0 || !self.keep_ratio(start, rng) {
                    continue;
                }
                if let Some(episode) = self.build_episode(header, goal, start, true, rng) {
                    return Ok(episode);
                }
            }
        }
        let no_start = SamplingError::NoStart {
            scene: header.scene.id,
            task: header.task,
        };
        let (_, goal_index, start) = fallback.ok_or(no_start.clone())?;
        self.build_episode(header, goals[goal_index].borrow(), start, false, rng)
            .ok_or(no_start)
    }

    /// A uniformly drawn start on the island with its distances, if the goal is reachable from it.
    fn draw_start(
        &self,
        header: &EpisodeHeader,
        goal: &PooledGoal,
        rng: &mut impl Rng,
    ) -> Option<Start> {
        let grid = header.scene.grid;
        let position = grid.sample_point(header.island, rng);
        let geodesic = goal
            .field
            .distance(grid, position)
            .filter(|distance| distance.is_finite())?;
        let euclidean = goal.spec.euclidean_distance(header.scene.scene, position);
        euclidean.is_finite().then_some(Start {
            position,
            geodesic,
            euclidean,
        })
    }

    /// Habitat's rule: an easy start (geodesic / Euclidean below the minimum ratio) is kept with
    /// probability `ratio_sample_rate`.
    fn keep_ratio(&self, start: Start, rng: &mut impl Rng) -> bool {
        let easy = start.geodesic < self.config.min_geodesic_to_euclidean_ratio * start.euclidean;
        !easy || rng.random_bool(f64::from(self.config.ratio_sample_rate))
    }

    /// The episode from `start` to `goal` with the goal's field; `None` when no path is found
    /// or, with `strict`, when a VLN path traverses too few rooms.
    fn build_episode(
        &self,
        header: &EpisodeHeader,
        goal: &PooledGoal,
        start: Start,
        strict: bool,
        rng: &mut impl Rng,
    ) -> Option<SampledEpisode> {
        let EpisodeHeader { scene, task, .. } = *header;
        let path = goal.field.shortest_path(scene.grid, start.position)?;
        let corners: Vec<Vec3> = path.iter().map(|&point| floor_point(point)).collect();
        let target = match (&goal.spec, task) {
            (GoalSpec::Image { position, yaw }, _) => TargetDescription::Image {
                position: floor_point(*position),
                yaw: *yaw,
            },
            (GoalSpec::Anchor { instance, .. }, Task::AudioGoal) => TargetDescription::Audio {
                instance: *instance,
                sound: object_sound(scene.scene, *instance).sound,
            },
            (GoalSpec::Anchor { .. }, _) => {
                let mut rooms: Vec<_> = room_visits(scene.scene, &path)
                    .into_iter()
                    .map(|visit| visit.room)
                    .collect();
                rooms.sort_unstable();
                rooms.dedup();
                if strict && rooms.len() < self.config.vln_min_rooms {
                    return None;
                }
                let instruction = describe_route(scene.scene, &path, &self.config.instruction, rng);
                TargetDescription::Language {
                    tokens: self.vocabulary.encode(&instruction.text),
                    instruction: instruction.text,
                    reference_path: corners.clone(),
                }
            }
            (GoalSpec::Category { category, .. }, _) => TargetDescription::Object {
                category: *category,
            },
        };
        // Every kind of goal is placed by an object, so the scene has objects to sound.
        let sound = match &target {
            TargetDescription::Audio { instance, .. } => object_sound(scene.scene, *instance),
            _ => background_sound(scene.scene, rng),
        };
        let episode = Episode {
            id: header.id,
            scene: scene.id,
            split: header.split,
            task,
            start_position: floor_point(start.position),
            start_yaw: rng.random_range(0.0..TAU),
            goal: goal.spec.episode_goal(),
            geodesic_distance: start.geodesic,
            euclidean_distance: start.euclidean,
            target,
            sound,
            shortest_path: corners,
        };
        Some(SampledEpisode {
            episode,
            goal_field: Arc::clone(&goal.field),
        })
    }
}

/// What every episode of one sampling request shares.
struct EpisodeHeader<'a> {
    scene: SamplingScene<'a>,
    island: IslandId,
    split: Split,
    task: Task,
    id: u64,
}

/// The background sound of an episode whose target does not sound: an object of `scene` drawn
/// uniformly with `rng`, sounding from its centre. Panics when the scene has no objects.
pub fn background_sound(scene: &Scene, rng: &mut impl Rng) -> SoundSource {
    object_sound(scene, rng.random_range(0..scene.objects.len()) as u32)
}

/// The sound of `instance` of `scene`: its category's task category id, from its centre.
/// Panics when the scene has no such instance.
pub fn object_sound(scene: &Scene, instance: u32) -> SoundSource {
    let object = &scene.objects[instance as usize];
    SoundSource {
        instance,
        position: object.center,
        sound: object.category.task_category_id() as u16,
    }
}

#[cfg(test)]
mod tests {
    use vxn_components::{EpisodeGoal, forward_of};

    use super::super::test_scenes::{assert_truthful, distinct_rooms_along, sampling_worlds};
    use super::super::{goal_field, path_length, validate_episode};
    use super::*;

    /// Goal fields computed by the tests, one per distinct goal.
    #[derive(Default)]
    struct FieldCache(Vec<(EpisodeGoal, crate::navigation::GeodesicField)>);

    impl FieldCache {
        fn field(
            &mut self,
            scene: SamplingScene,
            goal: &EpisodeGoal,
        ) -> &crate::navigation::GeodesicField {
            let index = match self.0.iter().position(|(known, _)| known == goal) {
                Some(index) => index,
                None => {
                    let field =
                        goal_field(scene.grid, scene.scene, goal).expect("goal is navigable");
                    self.0.push((goal.clone(), field));
                    self.0.len() - 1
                }
            };
            &self.0[index].1
        }
    }

    /// Asserts what every sampled episode must satisfy, each checked independently of the sampler;
    /// the first episodes of each goal also go through `validate_episode`.
    fn assert_valid(
        sampler: &TaskSampler,
        scene: SamplingScene,
        sampled: &SampledEpisode,
        fields: &mut FieldCache,
    ) {
        let episode = &sampled.episode;
        let config = sampler.config();
        let grid = scene.grid;
        let start = Vec2::new(episode.start_position.x, episode.start_position.z);
        let numbers = [
            episode.start_yaw,
            episode.geodesic_distance,
            episode.euclidean_distance,
        ];
        assert!(
            numbers.iter().all(|number| number.is_finite()),
            "{episode:?}"
        );
        assert!(episode.start_position.is_finite() && episode.start_position.y == 0.0);
        assert!((0.0..TAU).contains(&episode.start_yaw));
        assert_eq!(grid.island_of(start), grid.largest_island());
        let range = config.distance_range(episode.task);
        assert!(
            range.contains(episode.geodesic_distance),
            "{:?} geodesic {} outside {range:?}",
            episode.task,
            episode.geodesic_distance
        );

        // The distance is the goal field's at the start, and the loaded-episode check accepts it.
        let sampled_distance = sampled.goal_field.distance(grid, start);
        assert_eq!(sampled_distance, Some(episode.geodesic_distance));
        let known_goals = fields.0.len();
        let field = fields.field(scene, &episode.goal);
        assert_eq!(field.distance(grid, start), Some(episode.geodesic_distance));
        if fields.0.len() > known_goals {
            let (_, validated) =
                validate_episode(grid, scene.scene, episode).expect("valid episode");
            assert_eq!(validated, episode.geodesic_distance);
        }

        // The shortest path runs from the start to the goal and is as long as the distance.
        let path: Vec<Vec2> = episode
            .shortest_path
            .iter()
            .map(|p| Vec2::new(p.x, p.z))
            .collect();
        assert!(
            episode
                .shortest_path
                .iter()
                .all(|p| p.is_finite() && p.y == 0.0)
        );
        assert_eq!(path[0], start);
        let length = path_length(&path);
        assert!(
            (length - episode.geodesic_distance).abs() <= 2.0 * grid.cell_size(),
            "path {length} vs geodesic {}",
            episode.geodesic_distance
        );
        let end = *path.last().unwrap();
        match episode.goal {
            EpisodeGoal::Point { position } => {
                assert!(end.distance(Vec2::new(position.x, position.z)) < 1e-3);
                assert!((start.distance(end) - episode.euclidean_distance).abs() < 1e-3);
            }
            EpisodeGoal::Category { category } => {
                let nearest = scene
                    .scene
                    .objects_of(category)
                    .map(|object| object.footprint_distance(end))
                    .fold(f32::INFINITY, f32::min);
                assert!(nearest < 1e-3, "path ends {nearest} m from a {category:?}");
            }
        }
        let sound_object = &scene.scene.objects[episode.sound.instance as usize];
        assert_eq!(episode.sound.position, sound_object.center);
        assert_eq!(
            usize::from(episode.sound.sound),
            sound_object.category.task_category_id()
        );

        match (&episode.target, &episode.goal) {
            (TargetDescription::Image { position, yaw }, EpisodeGoal::Point { position: goal }) => {
                assert_eq!(position, goal);
                // The goal view faces an object between the viewing distances.
                let from = Vec2::new(position.x, position.z);
                let faces_object = scene.scene.objects.iter().any(|object| {
                    let distance = object.footprint_distance(from);
                    let direction =
                        (Vec2::new(object.center.x, object.center.z) - from).normalize();
                    (config.image_min_view_distance..=config.image_view_distance)
                        .contains(&distance)
                        && forward_of(*yaw).dot(direction) > 0.9999
                });
                assert!(faces_object, "image goal faces no object");
            }
            (TargetDescription::Audio { instance, sound }, EpisodeGoal::Point { position }) => {
                assert_eq!(episode.sound.instance, *instance);
                assert_eq!(episode.sound.sound, *sound);
                let object = &scene.scene.objects[*instance as usize];
                let goal = Vec2::new(position.x, position.z);
                assert!(object.footprint_distance(goal) <= config.anchor_distance);
            }
            (TargetDescription::Object { category }, EpisodeGoal::Category { category: goal }) => {
                assert_eq!(category, goal);
                assert!(scene.scene.objects_of(*category).next().is_some());
            }
            (
                TargetDescription::Language {
                    instruction,
                    tokens,
                    reference_path,
                },
                EpisodeGoal::Point { .. },
            ) => {
                assert_eq!(reference_path, &episode.shortest_path);
                let vocabulary = sampler.vocabulary();
                assert_eq!(tokens, &vocabulary.encode(instruction));
                assert!(!tokens.contains(&Vocabulary::UNK_INDEX), "{instruction}");
                assert_eq!(vocabulary.decode(tokens), instruction.to_lowercase());
                let rooms = distinct_rooms_along(scene.scene, &path);
                assert!(rooms.len() >= config.vln_min_rooms, "{instruction}");
                for seed in 0..4 {
                    let described = describe_route(
                        scene.scene,
                        &path,
                        &config.instruction,
                        &mut Pcg64Mcg::seed_from_u64(seed),
                    );
                    assert_truthful(scene.scene, &path, &described, &config.instruction);
                    assert!(described.goal_landmark.is_some(), "{}", described.text);
                }
            }
            (target, goal) => panic!("{:?} episode with {target:?} and {goal:?}", episode.task),
        }
    }

    fn training_episodes(
        sampler: &TaskSampler,
        scene: SamplingScene,
        pool: &GoalPool,
        task: Task,
        count: u64,
        seed: u64,
    ) -> Vec<SampledEpisode> {
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        (0..count)
            .map(|id| {
                sampler
                    .sample_training_episode(scene, pool, task, id, &mut rng)
                    .expect("an episode")
            })
            .collect()
    }

    #[test]
    fn training_episodes_satisfy_their_task_constraints() {
        let sampler = TaskSampler::new(EpisodeSamplingConfig::default());
        for (index, (scene, grid)) in sampling_worlds().iter().enumerate() {
            let view = SamplingScene {
                id: index as SceneId,
                scene,
                grid,
            };
            let pool = sampler.build_pool(scene, grid, 11);
            let mut fields = FieldCache::default();
            for task in Task::ALL {
                assert!(pool.goal_count(task) > 0, "{task:?} has no goals");
                for sampled in training_episodes(&sampler, view, &pool, task, 100, 5) {
                    let episode = &sampled.episode;
                    assert_eq!((episode.task, episode.split), (task, Split::Train));
                    if let EpisodeGoal::Category { category } = episode.goal {
                        assert!(pool.categories().any(|pooled| pooled == category));
                    }
                    assert_valid(&sampler, view, &sampled, &mut fields);
                }
            }
        }
    }

    #[test]
    fn validation_episodes_satisfy_their_task_constraints() {
        let sampler = TaskSampler::new(EpisodeSamplingConfig::default());
        for (scene, grid) in &sampling_worlds()[..2] {
            let view = SamplingScene { id: 0, scene, grid };
            for task in Task::ALL {
                let episodes = sampler
                    .sample_validation_episodes(view, Split::ValSeen, task, 100..120, 3)
                    .expect("episodes");
                let ids: Vec<u64> = episodes.iter().map(|sampled| sampled.episode.id).collect();
                assert_eq!(ids, (100..120).collect::<Vec<_>>());
                let mut fields = FieldCache::default();
                for sampled in &episodes {
                    assert_eq!(sampled.episode.split, Split::ValSeen);
                    assert_valid(&sampler, view, sampled, &mut fields);
                }
            }
        }
    }

    #[test]
    fn sampling_is_deterministic() {
        let sampler = TaskSampler::new(EpisodeSamplingConfig::default());
        let (scene, grid) = &sampling_worlds()[0];
        let view = SamplingScene { id: 0, scene, grid };
        let first_pool = sampler.build_pool(scene, grid, 2);
        let second_pool = sampler.build_pool(scene, grid, 2);
        let episodes = |sampled: Vec<SampledEpisode>| -> Vec<Episode> {
            sampled.into_iter().map(|sampled| sampled.episode).collect()
        };
        for task in Task::ALL {
            assert_eq!(
                episodes(training_episodes(&sampler, view, &first_pool, task, 30, 9)),
                episodes(training_episodes(&sampler, view, &second_pool, task, 30, 9))
            );
            let validation = |seed| {
                let sampled = sampler
                    .sample_validation_episodes(view, Split::ValUnseen, task, 0..20, seed)
                    .unwrap();
                episodes(sampled)
            };
            let single_thread = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            assert_eq!(validation(4), single_thread.install(|| validation(4)));
            assert_ne!(validation(4), validation(5));
        }
    }

    #[test]
    fn easy_episodes_are_kept_at_the_ratio_sample_rate() {
        let (scene, grid) = &sampling_worlds()[1];
        let view = SamplingScene { id: 0, scene, grid };
        let is_easy = |config: &EpisodeSamplingConfig, geodesic: f32, euclidean: f32| {
            geodesic < config.min_geodesic_to_euclidean_ratio * euclidean
        };
        for rate in [0.0, 0.2, 1.0] {
            let config = EpisodeSamplingConfig {
                ratio_sample_rate: rate,
                ..Default::default()
            };
            let sampler = TaskSampler::new(config.clone());
            let pool = sampler.build_pool(scene, grid, 1);
            let task = Task::ImageGoal;
            let range = config.distance_range(task);
            // The share of easy starts among the in-range ones, per goal, measured by drawing
            // starts directly; goals are drawn uniformly, so the expected share of easy episodes
            // is the mean over goals of p·r / (p·r + 1 − p).
            let island = pool.island().unwrap();
            let mut rng = Pcg64Mcg::seed_from_u64(77);
            let expected = pool
                .goals(task)
                .iter()
                .map(|goal| {
                    let (mut easy, mut total) = (0, 0);
                    while total < 2000 {
                        let start = grid.sample_point(island, &mut rng);
                        let geodesic = goal.field.distance(grid, start).unwrap();
                        if range.contains(geodesic) {
                            let euclidean = goal.spec.euclidean_distance(scene, start);
                            easy += usize::from(is_easy(&config, geodesic, euclidean));
                            total += 1;
                        }
                    }
                    let easy_share = easy as f32 / total as f32;
                    easy_share * rate / (easy_share * rate + 1.0 - easy_share)
                })
                .sum::<f32>()
                / pool.goal_count(task) as f32;
            let episodes = training_episodes(&sampler, view, &pool, task, 3000, 8);
            let measured = episodes
                .iter()
                .map(|sampled| &sampled.episode)
                .filter(|e| is_easy(&config, e.geodesic_distance, e.euclidean_distance))
                .count() as f32
                / episodes.len() as f32;
            assert!(
                (measured - expected).abs() < 0.04,
                "rate {rate}: easy share {measured}, expected {expected}"
            );
            if rate == 0.0 {
                assert_eq!(measured, 0.0);
            }
        }
    }

    #[test]
    fn a_scene_without_objects_has_no_goals() {
        let mut scene = sampling_worlds()[0].0.clone();
        scene.objects.clear();
        let grid = NavigationGrid::from_scene(
            &scene,
            &vxn_components::AgentBody::default(),
            &crate::navigation::NavigationConfig::default(),
        )
        .unwrap();
        let sampler = TaskSampler::new(EpisodeSamplingConfig::default());
        let pool = sampler.build_pool(&scene, &grid, 0);
        let view = SamplingScene {
            id: 3,
            scene: &scene,
            grid: &grid,
        };
        for task in Task::ALL {
            let mut rng = Pcg64Mcg::seed_from_u64(0);
            let error = sampler
                .sample_training_episode(view, &pool, task, 0, &mut rng)
                .unwrap_err();
            assert_eq!(error, SamplingError::NoGoal { scene: 3, task });
            let error = sampler
                .sample_validation_episodes(view, Split::ValSeen, task, 0..2, 0)
                .unwrap_err();
            assert_eq!(error, SamplingError::NoGoal { scene: 3, task });
            assert!(error.to_string().contains(task.name()), "{error}");
        }
    }
}
