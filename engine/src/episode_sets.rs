//! Where episodes come from: the endless training stream (goal pools per train scene), fixed
//! evaluation sets sampled from the scenario's seed or loaded from Habitat episode files, and their
//! preparation (goal fields) for stepping.

use std::f32::consts::TAU;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;
use vxn_components::{
    Episode, EpisodeGoal, InstanceId, SceneId, SceneSplit, SoundSource, Split, Task, stream_seed,
};
use vxn_systems::episodes::{EpisodeSampler, EpisodeSource, PreparedEpisode};
use vxn_systems::navigation::NavigationLibrary;
use vxn_systems::scene::SceneLibrary;
use vxn_systems::tasks::{
    EpisodeError, GoalPool, SampledEpisode, SamplingError, SamplingScene, TaskSampler,
    background_sound, object_goal_instances, object_sound, shortest_route, validate_episode,
};

use crate::dataset::{
    DatasetError, EpisodeDefaults, EpisodeFile, ObjectGoals, SceneNames, episode_file_path,
    read_episode_file_with_defaults,
};
use crate::scenario::Scenario;
use crate::world_data::WorldData;

/// Why episodes cannot be streamed, sampled or loaded for a scenario.
#[derive(Debug, thiserror::Error)]
pub enum EpisodeSetError {
    #[error(
        "the scenario has no train scenes to stream training episodes from (set \
         world.train_scenes, or list files in world.scene_files.train)"
    )]
    NoTrainScenes,
    #[error("train scene {scene} has no reachable {} goal", task.name())]
    NoGoals { scene: String, task: Task },
    #[error("the scenario has no scenes for the {} split", split.name())]
    NoScenes { split: Split },
    #[error("sampling {} episodes in {scene}", task.name())]
    Sampling {
        task: Task,
        scene: String,
        #[source]
        source: SamplingError,
    },
    #[error(transparent)]
    File(#[from] DatasetError),
    #[error(
        "episode file {} holds an episode that cannot be solved in {scene}",
        path.display()
    )]
    Unsolvable {
        path: PathBuf,
        scene: String,
        #[source]
        source: EpisodeError,
    },
}

/// The scenes that host a split's episodes: train scenes for `train` and `val_seen`.
pub fn split_scenes(world: &WorldData, split: Split) -> Vec<SceneId> {
    let scene_split = match split {
        Split::Train | Split::ValSeen => SceneSplit::Train,
        Split::ValUnseen => SceneSplit::ValUnseen,
    };
    world.scenes.scene_ids(scene_split).collect()
}

/// The names of the world's scenes, as episode files refer to them.
pub fn scene_names(world: &WorldData) -> SceneNames {
    SceneNames::new(
        world
            .scenes
            .scenes
            .iter()
            .map(|scene| scene.name.clone())
            .collect(),
    )
}

/// Training episodes without end: slot `s` always runs task `tasks[s % tasks.len()]` (one copy per
/// task, as the paper's MDPPO workers balance tasks) in a train scene drawn uniformly per episode.
struct TrainingStream {
    sampler: TaskSampler,
    scenes: Vec<SceneId>,
    pools: Vec<GoalPool>,
    tasks: Vec<Task>,
    step_length: f32,
}

impl EpisodeSampler for TrainingStream {
    fn sample(
        &self,
        scenes: &SceneLibrary,
        navigation: &NavigationLibrary,
        slot: u32,
        episode_number: u64,
        random: &mut Pcg64Mcg,
    ) -> PreparedEpisode {
        let task = self.tasks[slot as usize % self.tasks.len()];
        let choice = random.random_range(0..self.scenes.len());
        let scene_id = self.scenes[choice];
        let scene = SamplingScene {
            id: scene_id,
            scene: &scenes.scenes[scene_id as usize],
            grid: navigation.grid(scene_id),
        };
        let id = (u64::from(slot) << 32) | episode_number;
        let sampled = self
            .sampler
            .sample_training_episode(scene, &self.pools[choice], task, id, random)
            .expect("training scenes were checked to have goals for every task");
        PreparedEpisode::new(sampled.episode, sampled.goal_field, self.step_length)
    }
}

/// The training stream over the world's train scenes for `tasks`; builds one goal pool per scene.
pub fn training_source(
    scenario: &Scenario,
    world: &WorldData,
    tasks: &[Task],
) -> Result<EpisodeSource, EpisodeSetError> {
    let sampler = TaskSampler::new(scenario.episodes.clone());
    let scenes = split_scenes(world, Split::Train);
    if scenes.is_empty() {
        return Err(EpisodeSetError::NoTrainScenes);
    }
    let pools: Vec<GoalPool> = scenes
        .par_iter()
        .map(|&id| {
            let scene = &world.scenes.scenes[id as usize];
            sampler.build_pool(
                scene,
                world.navigation.grid(id),
                stream_seed(scenario.seed, "goal-pool", u64::from(id)),
            )
        })
        .collect();
    for (pool, &id) in pools.iter().zip(&scenes) {
        for &task in tasks {
            if pool.goal_count(task) == 0 {
                return Err(EpisodeSetError::NoGoals {
                    scene: world.scenes.scenes[id as usize].name.clone(),
                    task,
                });
            }
        }
    }
    Ok(EpisodeSource::Stream(Box::new(TrainingStream {
        sampler,
        scenes,
        pools,
        tasks: tasks.to_vec(),
        step_length: scenario.agent.step_length,
    })))
}

/// A stream in which every slot runs the same episode over and over (new ids, same content):
/// `inner` sampled with one fixed random stream per slot. Benchmarks use it to measure caches
/// that are warm for the episodes being run, as in a training run over a fixed episode set.
struct RepeatingStream {
    inner: Box<dyn EpisodeSampler>,
    seed: u64,
}

impl EpisodeSampler for RepeatingStream {
    fn sample(
        &self,
        scenes: &SceneLibrary,
        navigation: &NavigationLibrary,
        slot: u32,
        episode_number: u64,
        _random: &mut Pcg64Mcg,
    ) -> PreparedEpisode {
        let mut random = Pcg64Mcg::seed_from_u64(stream_seed(self.seed, "repeat", u64::from(slot)));
        self.inner
            .sample(scenes, navigation, slot, episode_number, &mut random)
    }
}

/// `source` with every slot repeating its first episode, when it is a stream; a fixed queue is
/// returned as it is.
pub fn repeating_each_slot(source: EpisodeSource, seed: u64) -> EpisodeSource {
    match source {
        EpisodeSource::Stream(inner) => {
            EpisodeSource::Stream(Box::new(RepeatingStream { inner, seed }))
        }
        queue => queue,
    }
}

/// `count` fixed episodes of `task` in `split`, spread evenly over the split's scenes and drawn
/// from the scenario's seed; the same for any thread count.
pub fn sample_episode_set(
    scenario: &Scenario,
    world: &WorldData,
    task: Task,
    split: Split,
    count: u32,
) -> Result<Vec<SampledEpisode>, EpisodeSetError> {
    let sampler = TaskSampler::new(scenario.episodes.clone());
    let scenes = split_scenes(world, split);
    if scenes.is_empty() {
        return Err(EpisodeSetError::NoScenes { split });
    }
    let seed = stream_seed(
        scenario.seed,
        &format!("episodes-{}-{}", task.name(), split.name()),
        0,
    );
    let count = u64::from(count);
    let per_scene: Vec<Result<Vec<SampledEpisode>, EpisodeSetError>> = scenes
        .iter()
        .enumerate()
        .map(|(index, &id)| {
            let (first, last) = (
                count * index as u64 / scenes.len() as u64,
                count * (index as u64 + 1) / scenes.len() as u64,
            );
            let scene = SamplingScene {
                id,
                scene: &world.scenes.scenes[id as usize],
                grid: world.navigation.grid(id),
            };
            sampler
                .sample_validation_episodes(scene, split, task, first..last, seed)
                .map_err(|source| EpisodeSetError::Sampling {
                    task,
                    scene: world.scenes.scenes[id as usize].name.clone(),
                    source,
                })
        })
        .collect();
    let mut episodes = Vec::with_capacity(count as usize);
    for scene_episodes in per_scene {
        episodes.extend(scene_episodes?);
    }
    Ok(episodes)
}

/// The evaluation episodes of `task` and `split`: from the scenario's dataset directory when its
/// file exists there, otherwise sampled from the seed. Loaded episodes are checked to be solvable.
pub fn evaluation_episodes(
    scenario: &Scenario,
    world: &WorldData,
    task: Task,
    split: Split,
) -> Result<Vec<SampledEpisode>, EpisodeSetError> {
    if let Some(root) = &scenario.run.dataset {
        let path = episode_file_path(root, task, split);
        if path.exists() {
            return load_episode_file(&path, scenario, world, task, split);
        }
    }
    sample_episode_set(scenario, world, task, split, scenario.run.episodes_per_task)
}

/// Reads one Habitat episode file, written by vxn or by Habitat's tools, filling what the file
/// lacks from `scenario` and its `world` (see [`WorldDefaults`]), and rejects it, naming the file
/// and episode, if any episode is not solvable in this world (unreachable goal, start off the
/// floor, absent category).
pub fn load_episode_file(
    path: &Path,
    scenario: &Scenario,
    world: &WorldData,
    task: Task,
    split: Split,
) -> Result<Vec<SampledEpisode>, EpisodeSetError> {
    let defaults = WorldDefaults { scenario, world };
    let file = read_episode_file_with_defaults(path, task, split, &scene_names(world), &defaults)?;
    file.episodes
        .into_par_iter()
        .map(|episode| {
            let scene = &world.scenes.scenes[episode.scene as usize];
            let (field, _) =
                validate_episode(world.navigation.grid(episode.scene), scene, &episode).map_err(
                    |source| EpisodeSetError::Unsolvable {
                        path: path.to_path_buf(),
                        scene: scene.name.clone(),
                        source,
                    },
                )?;
            Ok(SampledEpisode {
                episode,
                goal_field: Arc::new(field),
            })
        })
        .collect()
}

/// The defaults of the fields Habitat's own episode files lack, from a scenario and its world:
/// distances and paths measured on the navigation grid, sounds of the scene's objects, and
/// random choices drawn from the scenario's seed and the episode id, so that reading a file
/// twice gives the same episodes.
pub struct WorldDefaults<'a> {
    pub scenario: &'a Scenario,
    pub world: &'a WorldData,
}

impl WorldDefaults<'_> {
    /// A random stream for the default `name` of episode `id`.
    fn random(&self, name: &str, id: u64) -> Pcg64Mcg {
        Pcg64Mcg::seed_from_u64(stream_seed(self.scenario.seed, name, id))
    }

    /// Scene `scene`, which the reader found among the world's scenes.
    fn scene(&self, scene: SceneId) -> &vxn_components::Scene {
        &self.world.scenes.scenes[scene as usize]
    }
}

impl EpisodeDefaults for WorldDefaults<'_> {
    fn route(
        &self,
        scene: SceneId,
        start: Vec3,
        goal: &EpisodeGoal,
    ) -> Result<(f32, Vec<Vec3>), String> {
        shortest_route(
            self.world.navigation.grid(scene),
            self.scene(scene),
            goal,
            Vec2::new(start.x, start.z),
        )
        .ok_or_else(|| "the goal cannot be reached from the start on the navigation grid".into())
    }

    /// The object whose footprint is nearest the goal on the floor (the first of equals), if it
    /// lies within the goal's radius or the scenario's success distance, whichever is larger.
    fn object_at_goal(
        &self,
        scene: SceneId,
        goal: Vec3,
        radius: Option<f32>,
    ) -> Result<InstanceId, String> {
        let reach = radius
            .unwrap_or(0.0)
            .max(self.scenario.rules.success_distance);
        let goal = Vec2::new(goal.x, goal.z);
        let nearest = self
            .scene(scene)
            .objects
            .iter()
            .map(|object| (object.id, object.footprint_distance(goal)))
            .min_by(|(_, a), (_, b)| a.total_cmp(b));
        match nearest {
            Some((instance, distance)) if distance <= reach => Ok(instance),
            Some((_, distance)) => Err(format!(
                "the object nearest the goal is {distance} m from it, beyond {reach} m"
            )),
            None => Err("the scene has no objects".into()),
        }
    }

    fn object_sound(&self, scene: SceneId, instance: InstanceId) -> Result<SoundSource, String> {
        let objects = &self.scene(scene).objects;
        if instance as usize >= objects.len() {
            return Err(format!(
                "object {instance} is not among the scene's {} objects",
                objects.len()
            ));
        }
        Ok(object_sound(self.scene(scene), instance))
    }

    fn background_sound(&self, scene: SceneId, id: u64) -> Result<SoundSource, String> {
        let scene = self.scene(scene);
        if scene.objects.is_empty() {
            return Err("the scene has no objects to sound".into());
        }
        Ok(background_sound(
            scene,
            &mut self.random("habitat-background-sound", id),
        ))
    }

    fn goal_image_yaw(&self, id: u64) -> Result<f32, String> {
        Ok(self
            .random("habitat-goal-image-yaw", id)
            .random_range(0.0..TAU))
    }
}

/// Sampled or loaded episodes made ready for stepping, in the same order.
pub fn prepare_episodes(
    episodes: Vec<SampledEpisode>,
    step_length: f32,
) -> Vec<Arc<PreparedEpisode>> {
    episodes
        .into_iter()
        .map(|sampled| {
            Arc::new(PreparedEpisode::new(
                sampled.episode,
                sampled.goal_field,
                step_length,
            ))
        })
        .collect()
}

/// The episode file of a task and split, with the extras its schema needs (object goals with view
/// points for object-goal; the instruction vocabulary for VLN).
pub fn episode_file(
    scenario: &Scenario,
    world: &WorldData,
    task: Task,
    split: Split,
    episodes: Vec<Episode>,
) -> EpisodeFile {
    let sampler = TaskSampler::new(scenario.episodes.clone());
    let mut object_goals = ObjectGoals::new();
    if task == Task::ObjectGoal {
        for episode in &episodes {
            if let EpisodeGoal::Category { category } = episode.goal {
                object_goals
                    .entry((episode.scene, category))
                    .or_insert_with(|| {
                        let scene = &world.scenes.scenes[episode.scene as usize];
                        object_goal_instances(
                            scene,
                            world.navigation.grid(episode.scene),
                            category,
                            sampler.config(),
                        )
                    });
            }
        }
    }
    let instruction_vocabulary = if task == Task::Vln {
        sampler.vocabulary().word_list().to_vec()
    } else {
        Vec::new()
    };
    EpisodeFile {
        task,
        split,
        success_distance: Some(scenario.rules.success_distance),
        episodes,
        object_goals,
        instruction_vocabulary,
    }
}
