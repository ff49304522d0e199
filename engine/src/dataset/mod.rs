//! Episode datasets as gzip JSON files in Habitat's own schemas, so that Habitat's tools read
//! them: PointNav-v1 for image_goal and audio_goal, ObjectNav-v1 for object_goal and VLN-CE R2R
//! for vln.
//!
//! Layout: one file per task and split, `{root}/{task}/{split}/{split}.json.gz` (see
//! [`episode_file_path`]), as Habitat lays out `data/datasets/{task}/{dataset}/v1/{split}/`. A
//! Habitat file there without episodes, beside a `content/` folder, stands for the per-scene
//! files `content/{scene}.json.gz` (HM3D's and MP3D's ObjectNav and PointNav layout).
//!
//! What each file holds, beyond Habitat's fields:
//! - a top-level `vxn` header `{format, version, task, split, success_distance}`, which Habitat's
//!   readers ignore;
//! - episode fields Habitat's episode classes do not have live inside the free-form `info`
//!   dictionary, because Habitat builds episodes with `NavigationEpisode(**episode)` and rejects
//!   unknown keys: `info.sound_source` `{object_id, position, sound_id}` (every task),
//!   SoundSpaces' `info.sound` (`"{category}.wav"`), `info.goal_image_pose` `{position,
//!   rotation}` (image_goal), `info.sound_id` and `info.object_id` (audio_goal);
//! - `shortest_paths` holds one path of Habitat `ShortestPathPoint`s `{position, rotation,
//!   action: null}`, one per corner of the episode's shortest path, each facing the next corner.
//!
//! Habitat's own files (PointNav-v1 and ImageNav, SoundSpaces AudioNav, ObjectNav-v1, VLN-CE
//! R2R) lack what vxn adds, and are read as they are, each missing field filled with a
//! deterministic default ([`read_episode_file_with_defaults`]; [`read_episode_file`] refuses
//! those that need the world):
//! - no `vxn` header: the task and split are the ones asked for; the success distance is the
//!   goals' `radius` when all are equal and given, otherwise `None`; radii and category ids are
//!   not checked against vxn's;
//! - `scene_id`: a scene's name, or a path ending in one (`data/scene_datasets/mp3d/x/x.glb`
//!   names scene `x/x.glb`), see [`SceneNames::find`];
//! - `info.euclidean_distance`: the floor distance from the start to the goal (to the nearest
//!   instance in `goals_by_category` for ObjectNav);
//! - `info.geodesic_distance`, and `shortest_paths` when `null`, absent, empty or action
//!   indices (HM3D): measured on the world's navigation grid ([`EpisodeDefaults::route`]);
//! - audio_goal `info.object_id` and `info.sound_id`: the object nearest the goal, within its
//!   radius or the success distance, and its category's sound; SoundSpaces' `sound_id` file
//!   name is not read (vxn objects sound as their category);
//! - `info.sound_source`: the target object in audio_goal, otherwise a background object drawn
//!   as the episode sampler draws it, from the scenario's seed and the episode id;
//! - image_goal `info.goal_image_pose`: at the goal on the floor, with a yaw drawn from the
//!   scenario's seed and the episode id, as Habitat's ImageNav draws a random one;
//! - keys vxn does not know (`info.difficulty`, `start_room`, goals' `object_name`, the
//!   vocabulary's `stoi`, `category_to_mp3d_category_id`, ...) are ignored.
//!
//! Rotations are quaternions `[x, y, z, w]` about +y (`[0, sin(yaw/2), 0, cos(yaw/2)]`) written in
//! double precision. Every `f32` of a [`vxn_components::Episode`] reads back bit-exactly, yaws
//! included as long as they lie in (−2π, 2π) (others come back as the same rotation). Writes are
//! atomic.

mod defaults;
mod episode_file;
mod error;
mod habitat_json;
mod scene_names;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use vxn_components::{Split, Task};

pub use defaults::{EpisodeDefaults, WithoutWorld};
pub use episode_file::{
    EpisodeFile, ObjectGoals, read_episode_file, read_episode_file_with_defaults,
    write_episode_file,
};
pub use error::DatasetError;
pub use scene_names::{SceneNames, SceneNotFound, scene_basename};

/// Where the episode file of `task` and `split` lives under `root`:
/// `{root}/{task}/{split}/{split}.json.gz`.
pub fn episode_file_path(root: &Path, task: Task, split: Split) -> PathBuf {
    root.join(task.name())
        .join(split.name())
        .join(format!("{}.json.gz", split.name()))
}
