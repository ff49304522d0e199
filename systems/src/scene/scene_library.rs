use std::collections::HashSet;
use std::path::PathBuf;

use bevy_ecs::resource::Resource;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError, Scene, SceneId, SceneSplit};

use super::gltf_scene::{GltfScene, UpAxis};
use super::house_config::HouseConfig;
use super::scene_source::{ProceduralHouse, SceneError, SceneSource};

/// The scenes of a world: procedural houses, or with `scene_files` the scenes of glTF files.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct WorldConfig {
    /// Houses of the `train` split (which also hosts `val_seen` episodes); default 58, as in VXN.
    pub train_scenes: usize,
    /// Houses of the `val_unseen` split; default 11, as in VXN.
    pub val_unseen_scenes: usize,
    /// How every house is built.
    pub house: HouseConfig,
    /// Scenes read from glTF files instead of generated houses (then `train_scenes`,
    /// `val_unseen_scenes` and `house` are not used).
    pub scene_files: Option<SceneFilesConfig>,
}

impl Default for WorldConfig {
    fn default() -> Self {
        Self {
            train_scenes: 58,
            val_unseen_scenes: 11,
            house: HouseConfig::default(),
            scene_files: None,
        }
    }
}

/// The `[world.scene_files]` table: glTF scenes (see [`GltfScene`] for what a file must hold)
/// under one directory, as Habitat's `scenes_dir`. A scene's name is its path relative to the
/// directory, so that episode files' `scene_id`s (`mp3d/17DRP5sb8fy/17DRP5sb8fy.glb`) name it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SceneFilesConfig {
    /// The directory the file names are relative to (itself relative to the working directory).
    pub directory: PathBuf,
    /// The files of the `train` split.
    #[serde(default)]
    pub train: Vec<String>,
    /// The files of the `val_unseen` split.
    #[serde(default)]
    pub val_unseen: Vec<String>,
    /// Which axis of the files points up: `y` (glTF's convention, the default) or `z`
    /// (Matterport3D's GLBs).
    #[serde(default)]
    pub up_axis: UpAxis,
}

impl SceneFilesConfig {
    /// Checks the names: each split needed has a file, every name is a relative path to a
    /// `.glb` or `.gltf` file, and no file is listed twice.
    fn validate(&self, needed_splits: &[SceneSplit]) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        let mut seen = HashSet::new();
        for (split, key, files) in [
            (SceneSplit::Train, "train", &self.train),
            (SceneSplit::ValUnseen, "val_unseen", &self.val_unseen),
        ] {
            checks.require(
                key,
                !needed_splits.contains(&split) || !files.is_empty(),
                "at least one scene file for a split the scenario uses",
            );
            for (index, file) in files.iter().enumerate() {
                let path = std::path::Path::new(file);
                let is_gltf = path
                    .extension()
                    .is_some_and(|extension| extension == "glb" || extension == "gltf");
                checks.require(
                    &format!("{key}[{index}]"),
                    is_gltf && path.is_relative() && !file.contains('\\'),
                    &format!(
                        "a path to a .glb or .gltf file relative to the directory, with / \
                         between folders, found `{file}`"
                    ),
                );
                checks.require(
                    &format!("{key}[{index}]"),
                    seen.insert(file.as_str()),
                    &format!("each file listed once, found `{file}` again"),
                );
            }
        }
        checks.finish()
    }

    /// The files as scene sources, train files first.
    fn sources(&self) -> Vec<GltfScene> {
        [
            (SceneSplit::Train, &self.train),
            (SceneSplit::ValUnseen, &self.val_unseen),
        ]
        .into_iter()
        .flat_map(|(split, files)| {
            files.iter().map(move |file| GltfScene {
                path: self.directory.join(file),
                name: file.clone(),
                split,
                up_axis: self.up_axis,
            })
        })
        .collect()
    }
}

impl WorldConfig {
    /// Checks value ranges: each split of `needed_splits` (those the run evaluates or trains on)
    /// must have from 1 to 10 000 houses, and the house settings must lie in their ranges. On
    /// failure gives the key (relative to the table) and what was expected.
    pub fn validate(&self, needed_splits: &[SceneSplit]) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        if let Some(files) = &self.scene_files {
            checks.nested("scene_files", files.validate(needed_splits));
            return checks.finish();
        }
        for (split, key, scenes) in [
            (SceneSplit::Train, "train_scenes", self.train_scenes),
            (
                SceneSplit::ValUnseen,
                "val_unseen_scenes",
                self.val_unseen_scenes,
            ),
        ] {
            if needed_splits.contains(&split) {
                checks.count(key, scenes as u64, 1, 10_000);
            }
        }
        checks.nested("house", self.house.validate());
        checks.finish()
    }
}

/// Every scene of a world, indexed by [`SceneId`].
#[derive(Resource, Clone, Debug, Default, PartialEq)]
pub struct SceneLibrary {
    /// The scenes; a scene's index here is its [`SceneId`].
    pub scenes: Vec<Scene>,
}

/// The seed of house `index` of `split` in the world of `world_seed`. Distinct for every
/// (split, index) pair of one world, so the splits never share a house.
pub fn house_seed(world_seed: u64, split: SceneSplit, index: usize) -> u64 {
    let split_bit = match split {
        SceneSplit::Train => 0,
        SceneSplit::ValUnseen => 1,
    };
    // Both steps are bijections of u64, so distinct streams give distinct seeds.
    mix(world_seed ^ mix(((index as u64) << 1) | split_bit))
}

/// The SplitMix64 finaliser: a bijection of u64 that scatters nearby inputs.
pub(crate) fn mix(value: u64) -> u64 {
    let mut z = value;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

fn split_name(split: SceneSplit) -> &'static str {
    match split {
        SceneSplit::Train => "train",
        SceneSplit::ValUnseen => "val_unseen",
    }
}

impl SceneLibrary {
    /// The procedural houses of a world: `house_train_000`, ... then `house_val_unseen_000`, ...
    pub fn procedural_sources(config: &WorldConfig, world_seed: u64) -> Vec<ProceduralHouse> {
        [
            (SceneSplit::Train, config.train_scenes),
            (SceneSplit::ValUnseen, config.val_unseen_scenes),
        ]
        .into_iter()
        .flat_map(|(split, count)| {
            (0..count).map(move |index| ProceduralHouse {
                config: config.house.clone(),
                name: format!("house_{}_{index:03}", split_name(split)),
                split,
                seed: house_seed(world_seed, split, index),
            })
        })
        .collect()
    }

    /// Generates the procedural houses of a world in parallel, train scenes first, then
    /// val_unseen; the result does not depend on the number of threads.
    pub fn generate(config: &WorldConfig, world_seed: u64) -> SceneLibrary {
        let sources: Vec<Box<dyn SceneSource>> = Self::procedural_sources(config, world_seed)
            .into_iter()
            .map(|house| Box::new(house) as Box<dyn SceneSource>)
            .collect();
        Self::load(&sources).expect("procedural houses always load and have distinct names")
    }

    /// The scenes of a world: its scene files, or else its procedural houses. Fails when a file
    /// cannot be read or used, with an error naming it.
    pub fn build(config: &WorldConfig, world_seed: u64) -> Result<SceneLibrary, SceneError> {
        match &config.scene_files {
            Some(files) => {
                let sources: Vec<Box<dyn SceneSource>> = files
                    .sources()
                    .into_iter()
                    .map(|scene| Box::new(scene) as Box<dyn SceneSource>)
                    .collect();
                Self::load(&sources)
            }
            None => Ok(Self::generate(config, world_seed)),
        }
    }

    /// Loads every source in parallel, keeping their order. Fails with the first failing
    /// source's error (in source order), or when two scenes share a name.
    pub fn load(sources: &[Box<dyn SceneSource>]) -> Result<SceneLibrary, SceneError> {
        let results: Vec<Result<Scene, SceneError>> =
            sources.par_iter().map(|source| source.load()).collect();
        let scenes = results
            .into_iter()
            .collect::<Result<Vec<Scene>, SceneError>>()?;
        let mut names = HashSet::new();
        if let Some(scene) = scenes
            .iter()
            .find(|scene| !names.insert(scene.name.as_str()))
        {
            return Err(SceneError::DuplicateName {
                name: scene.name.clone(),
            });
        }
        Ok(SceneLibrary { scenes })
    }

    /// The scene with id `id`, if any.
    pub fn get(&self, id: SceneId) -> Option<&Scene> {
        self.scenes.get(id as usize)
    }

    /// The ids of the scenes of one split, in order.
    pub fn scene_ids(&self, split: SceneSplit) -> impl Iterator<Item = SceneId> {
        self.scenes
            .iter()
            .enumerate()
            .filter(move |(_, scene)| scene.split == split)
            .map(|(id, _)| id as SceneId)
    }

    /// The id of the scene named `name`, if any.
    pub fn find(&self, name: &str) -> Option<SceneId> {
        self.scenes
            .iter()
            .position(|scene| scene.name == name)
            .map(|id| id as SceneId)
    }
}
