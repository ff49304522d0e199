use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

use flate2::Compression;
use flate2::read::GzDecoder;
use flate2::write::GzEncoder;
use glam::Vec3;
use vxn_components::{
    Episode, EpisodeGoal, ObjectCategory, ObjectGoalInstance, SceneId, SoundSource, Split,
    TargetDescription, Task, ViewPoint,
};

use super::defaults::{EpisodeDefaults, WithoutWorld};
use super::habitat_json::{
    DatasetJson, EpisodeIdJson, EpisodeJson, FORMAT_NAME, FORMAT_VERSION, FileHeaderJson, Finite,
    GoalJson, InfoJson, InstructionJson, ObjectGoalJson, Point, PoseJson, Rotation,
    ShortestPathPointJson, ShortestPathsJson, SoundSourceJson, ViewPointJson, VocabularyJson,
};
use super::scene_names::SceneNotFound;
use super::{DatasetError, SceneNames, scene_basename};
use crate::output::write_atomically;

/// The object-goal instances of every (scene, category) pair: Habitat's `goals_by_category`.
pub type ObjectGoals = BTreeMap<(SceneId, ObjectCategory), Vec<ObjectGoalInstance>>;

/// The contents of one episode file: the episodes of one task in one split, and what Habitat's
/// schema keeps beside them. Writing and reading it back gives an equal value (for yaws in
/// (−2π, 2π); see the module documentation).
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeFile {
    pub task: Task,
    pub split: Split,
    /// The success distance, written as every goal's `radius` (`null` when `None`).
    pub success_distance: Option<f32>,
    /// Episodes of `task` in `split`, in file order.
    pub episodes: Vec<Episode>,
    /// object_goal only (empty otherwise): the goal instances of every (scene, category) pair,
    /// which must cover every episode's pair.
    pub object_goals: ObjectGoals,
    /// vln only (empty otherwise): the instruction vocabulary; token `i` is word `i`.
    pub instruction_vocabulary: Vec<String>,
}

/// Writes `file` to `path` (gzip JSON in Habitat's schema for the file's task), creating the
/// directories on the way, atomically: on error the previous file at `path` stays as it was.
pub fn write_episode_file(
    path: &Path,
    file: &EpisodeFile,
    scenes: &SceneNames,
) -> Result<(), DatasetError> {
    let json = FileWriter { path, file, scenes }.dataset_json()?;
    let mut encoder = GzEncoder::new(Vec::new(), Compression::default());
    serde_path_to_error::serialize(&json, &mut serde_json::Serializer::new(&mut encoder))
        .map_err(|error| invalid(path, error.path().to_string(), error.inner().to_string()))?;
    let bytes = encoder.finish().map_err(|source| io_error(path, source))?;
    write_atomically(path, &bytes).map_err(|source| io_error(path, source))
}

/// Reads the episode file at `path`, which must hold `task` episodes of `split`; `scenes` turns
/// the file's `scene_id` names into scene ids. A field that only a world could fill in (see
/// [`read_episode_file_with_defaults`]) is an error when missing.
pub fn read_episode_file(
    path: &Path,
    task: Task,
    split: Split,
    scenes: &SceneNames,
) -> Result<EpisodeFile, DatasetError> {
    read_episode_file_with_defaults(path, task, split, scenes, &WithoutWorld)
}

/// Reads the episode file at `path`, written by vxn or by Habitat's own tools, which must hold
/// `task` episodes of `split`; `scenes` turns the file's `scene_id`s into scene ids, and
/// `defaults` fills the fields vxn writes that the file lacks (see the module documentation).
/// A Habitat file without episodes beside a `content` folder stands for the per-scene files
/// there, `content/{scene}.json.gz`, as in HM3D's and MP3D's ObjectNav and PointNav: their
/// episodes are read in the order of the files' names.
pub fn read_episode_file_with_defaults(
    path: &Path,
    task: Task,
    split: Split,
    scenes: &SceneNames,
    defaults: &dyn EpisodeDefaults,
) -> Result<EpisodeFile, DatasetError> {
    let convert = |path: &Path, dataset: DatasetJson| {
        FileReader {
            path,
            task,
            split,
            scenes,
            defaults,
            header: None,
        }
        .episode_file(dataset)
    };
    let dataset = read_dataset_json(path)?;
    let content = path.with_file_name(CONTENT_FOLDER);
    if dataset.vxn.is_none() && dataset.episodes.is_empty() && content.is_dir() {
        let scene_files = content_files(&content)?
            .into_iter()
            .map(|scene_path| convert(&scene_path, read_dataset_json(&scene_path)?))
            .collect::<Result<Vec<_>, _>>()?;
        return Ok(merged(task, split, scene_files));
    }
    convert(path, dataset)
}

/// One file of `task` and `split` holding the episodes of `scene_files` in order and all their
/// object goals; its success distance is the one they all have, if they agree, and its
/// vocabulary the last one's (the per-scene files of one dataset share theirs).
fn merged(task: Task, split: Split, scene_files: Vec<EpisodeFile>) -> EpisodeFile {
    let success_distance = scene_files
        .split_first()
        .and_then(|(first, rest)| {
            rest.iter()
                .all(|other| other.success_distance == first.success_distance)
                .then_some(first.success_distance)
        })
        .flatten();
    let mut file = EpisodeFile {
        task,
        split,
        success_distance,
        episodes: Vec::new(),
        object_goals: ObjectGoals::new(),
        instruction_vocabulary: Vec::new(),
    };
    for scene_file in scene_files {
        file.episodes.extend(scene_file.episodes);
        file.object_goals.extend(scene_file.object_goals);
        file.instruction_vocabulary = scene_file.instruction_vocabulary;
    }
    file
}

/// The folder beside a Habitat episode file that holds its per-scene files.
const CONTENT_FOLDER: &str = "content";

/// The `*.json.gz` files of the folder `content`, sorted by name.
fn content_files(content: &Path) -> Result<Vec<std::path::PathBuf>, DatasetError> {
    let mut files = Vec::new();
    for entry in std::fs::read_dir(content).map_err(|source| io_error(content, source))? {
        let path = entry.map_err(|source| io_error(content, source))?.path();
        if path.to_string_lossy().ends_with(".json.gz") {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// The JSON of the episode file at `path`.
fn read_dataset_json(path: &Path) -> Result<DatasetJson, DatasetError> {
    let compressed = std::fs::read(path).map_err(|source| io_error(path, source))?;
    let json = decompress(path, &compressed, MAX_DECOMPRESSED_BYTES)?;
    let mut deserializer = serde_json::Deserializer::from_slice(&json);
    let dataset: DatasetJson =
        serde_path_to_error::deserialize(&mut deserializer).map_err(|error| {
            let field = error.path().to_string();
            let source = error.into_inner();
            if source.is_data() {
                schema_error(path, field, source.to_string())
            } else {
                DatasetError::NotJson {
                    path: path.to_path_buf(),
                    line: source.line(),
                    column: source.column(),
                    source,
                }
            }
        })?;
    deserializer.end().map_err(|source| DatasetError::NotJson {
        path: path.to_path_buf(),
        line: source.line(),
        column: source.column(),
        source,
    })?;
    Ok(dataset)
}

/// The gzip signature every gzip file starts with.
const GZIP_MAGIC: [u8; 2] = [0x1f, 0x8b];

/// The most an episode file may expand to, 1 GiB: well above Habitat's largest episode files,
/// and a bound on what a small malicious or corrupt gzip file (a "zip bomb") can make us allocate.
const MAX_DECOMPRESSED_BYTES: u64 = 1 << 30;

/// The contents of the gzip file `compressed`, refused if they exceed `limit` bytes.
fn decompress(path: &Path, compressed: &[u8], limit: u64) -> Result<Vec<u8>, DatasetError> {
    if !compressed.starts_with(&GZIP_MAGIC) {
        return Err(DatasetError::NotGzip {
            path: path.to_path_buf(),
            message: "the file does not start with the gzip signature".into(),
        });
    }
    let mut json = Vec::new();
    GzDecoder::new(compressed)
        .take(limit.saturating_add(1))
        .read_to_end(&mut json)
        .map_err(|error| DatasetError::NotGzip {
            path: path.to_path_buf(),
            message: format!("corrupt or truncated gzip stream: {error}"),
        })?;
    if json.len() as u64 > limit {
        return Err(DatasetError::NotGzip {
            path: path.to_path_buf(),
            message: format!("its contents expand past {limit} bytes, more than any episode file"),
        });
    }
    Ok(json)
}

fn io_error(path: &Path, source: std::io::Error) -> DatasetError {
    DatasetError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn invalid(path: &Path, field: impl Into<String>, message: impl Into<String>) -> DatasetError {
    DatasetError::Invalid {
        path: path.to_path_buf(),
        field: field.into(),
        message: message.into(),
    }
}

fn schema_error(path: &Path, field: impl Into<String>, message: impl Into<String>) -> DatasetError {
    DatasetError::Schema {
        path: path.to_path_buf(),
        field: field.into(),
        message: message.into(),
    }
}

/// What an episode of each task is made of, for error messages.
fn task_shape(task: Task) -> &'static str {
    match task {
        Task::ImageGoal => "a point goal and an image target",
        Task::AudioGoal => "a point goal and an audio target",
        Task::ObjectGoal => "a category goal and an object target of the same category",
        Task::Vln => "a point goal and a language target",
    }
}

fn point(value: Vec3) -> Point {
    value.to_array().map(Finite)
}

fn vec3(point: Point) -> Vec3 {
    Vec3::from_array(point.map(|coordinate| coordinate.0))
}

/// The quaternion `[x, y, z, w]` of a rotation by `yaw` about +y, Habitat's rotation format.
fn rotation_of_yaw(yaw: f32) -> Rotation {
    let (sin, cos) = (f64::from(yaw) * 0.5).sin_cos();
    [Finite(0.0), Finite(sin), Finite(0.0), Finite(cos)]
}

/// How far a rotation read from a file may be from a unit rotation about +y.
const ROTATION_TOLERANCE: f64 = 1e-4;

/// The yaw of a unit quaternion about +y, `None` for any other quaternion. Yaws in (−2π, 2π)
/// come back bit-exactly from [`rotation_of_yaw`].
fn yaw_of_rotation(rotation: Rotation) -> Option<f32> {
    let [x, y, z, w] = rotation.map(|component| component.0);
    let norm = (x * x + y * y + z * z + w * w).sqrt();
    let is_yaw = x.abs() <= ROTATION_TOLERANCE
        && z.abs() <= ROTATION_TOLERANCE
        && (norm - 1.0).abs() <= ROTATION_TOLERANCE;
    is_yaw.then(|| (2.0 * y.atan2(w)) as f32)
}

/// The yaw that faces from `from` toward `to` on the floor plane, `None` when they coincide
/// there.
fn heading(from: Vec3, to: Vec3) -> Option<f32> {
    let offset = to - from;
    (offset.x != 0.0 || offset.z != 0.0).then(|| (-offset.x).atan2(-offset.z))
}

/// SoundSpaces' name for sound `sound`: the sound of the category with that task category id.
fn sound_file_name(sound: u16) -> Option<String> {
    ObjectCategory::ALL
        .get(usize::from(sound))
        .map(|category| format!("{}.wav", category.name()))
}

/// The key of `goals_by_category`: `"{scene basename}_{category}"`.
fn goals_key(scene_name: &str, category: ObjectCategory) -> String {
    format!("{}_{}", scene_basename(scene_name), category.name())
}

/// Splits a `goals_by_category` key into the scene basename and the category. Category names
/// contain underscores too, so the longest category name that ends the key wins.
fn split_goals_key(key: &str) -> Option<(&str, ObjectCategory)> {
    ObjectCategory::ALL
        .into_iter()
        .filter_map(|category| {
            let basename = key.strip_suffix(category.name())?.strip_suffix('_')?;
            Some((basename, category))
        })
        .max_by_key(|(_, category)| category.name().len())
}

/// Turns an [`EpisodeFile`] into its JSON, checking that it fits its task.
struct FileWriter<'a> {
    path: &'a Path,
    file: &'a EpisodeFile,
    scenes: &'a SceneNames,
}

impl FileWriter<'_> {
    fn dataset_json(&self) -> Result<DatasetJson, DatasetError> {
        let file = self.file;
        if file.task != Task::ObjectGoal && !file.object_goals.is_empty() {
            return Err(self.invalid(
                "goals_by_category",
                format!("object goals given for a {} file", file.task.name()),
            ));
        }
        if file.task != Task::Vln && !file.instruction_vocabulary.is_empty() {
            return Err(self.invalid(
                "instruction_vocab",
                format!("a vocabulary given for a {} file", file.task.name()),
            ));
        }
        let episodes = file
            .episodes
            .iter()
            .enumerate()
            .map(|(index, episode)| self.episode_json(index, episode))
            .collect::<Result<_, _>>()?;
        let mut dataset = DatasetJson {
            vxn: Some(FileHeaderJson {
                format: FORMAT_NAME.into(),
                version: FORMAT_VERSION,
                task: file.task.name().into(),
                split: file.split.name().into(),
                success_distance: file.success_distance.map(Finite),
            }),
            episodes,
            goals_by_category: None,
            category_to_task_category_id: None,
            category_to_scene_annotation_category_id: None,
            instruction_vocab: None,
        };
        match file.task {
            Task::ObjectGoal => {
                dataset.goals_by_category = Some(self.goals_by_category()?);
                let category_ids: BTreeMap<String, usize> = ObjectCategory::ALL
                    .into_iter()
                    .map(|category| (category.name().to_owned(), category.task_category_id()))
                    .collect();
                dataset.category_to_task_category_id = Some(category_ids.clone());
                dataset.category_to_scene_annotation_category_id = Some(category_ids);
            }
            Task::Vln => {
                dataset.instruction_vocab = Some(VocabularyJson {
                    word_list: file.instruction_vocabulary.clone(),
                });
            }
            Task::ImageGoal | Task::AudioGoal => {}
        }
        Ok(dataset)
    }

    fn invalid(&self, field: impl Into<String>, message: impl Into<String>) -> DatasetError {
        invalid(self.path, field, message)
    }

    fn scene_name(&self, scene: SceneId, field: &str) -> Result<&str, DatasetError> {
        self.scenes
            .name(scene)
            .ok_or_else(|| self.invalid(field, format!("no scene has id {scene}")))
    }

    fn goal(&self, position: Vec3) -> GoalJson {
        GoalJson {
            position: point(position),
            radius: self.file.success_distance.map(Finite),
        }
    }

    fn episode_json(&self, index: usize, episode: &Episode) -> Result<EpisodeJson, DatasetError> {
        let file = self.file;
        let field = format!("episodes[{index}]");
        if episode.task != file.task || episode.split != file.split {
            return Err(self.invalid(
                &field,
                format!(
                    "a {} {} episode in a {} {} file",
                    episode.task.name(),
                    episode.split.name(),
                    file.task.name(),
                    file.split.name()
                ),
            ));
        }
        let sound = sound_file_name(episode.sound.sound).ok_or_else(|| {
            self.invalid(
                format!("{field}.info.sound_source.sound_id"),
                format!(
                    "sound {} belongs to no object category",
                    episode.sound.sound
                ),
            )
        })?;
        let mut json = EpisodeJson {
            episode_id: match file.task {
                Task::Vln => EpisodeIdJson::Number(episode.id),
                _ => EpisodeIdJson::Text(episode.id.to_string()),
            },
            scene_id: self
                .scene_name(episode.scene, &format!("{field}.scene_id"))?
                .to_owned(),
            start_position: point(episode.start_position),
            start_rotation: rotation_of_yaw(episode.start_yaw),
            info: InfoJson {
                geodesic_distance: Some(Finite(episode.geodesic_distance)),
                euclidean_distance: Some(Finite(episode.euclidean_distance)),
                sound: Some(sound),
                sound_source: Some(SoundSourceJson {
                    object_id: episode.sound.instance,
                    position: point(episode.sound.position),
                    sound_id: episode.sound.sound,
                }),
                goal_image_pose: None,
                sound_id: None,
                object_id: None,
            },
            goals: Vec::new(),
            shortest_paths: Some(ShortestPathsJson::Points(vec![shortest_path_json(
                &episode.shortest_path,
                episode.start_yaw,
            )])),
            object_category: None,
            trajectory_id: None,
            reference_path: None,
            instruction: None,
        };
        self.write_task_fields(&field, episode, &mut json)?;
        Ok(json)
    }

    /// Fills the fields of `json` that only `episode`'s task has: its goals, the goal image's
    /// pose, the goal sound, the object category, or the route and its instruction.
    fn write_task_fields(
        &self,
        field: &str,
        episode: &Episode,
        json: &mut EpisodeJson,
    ) -> Result<(), DatasetError> {
        let file = self.file;
        match (file.task, &episode.goal, &episode.target) {
            (
                Task::ImageGoal,
                EpisodeGoal::Point { position },
                TargetDescription::Image {
                    position: camera,
                    yaw,
                },
            ) => {
                json.goals = vec![self.goal(*position)];
                json.info.goal_image_pose = Some(PoseJson {
                    position: point(*camera),
                    rotation: rotation_of_yaw(*yaw),
                });
            }
            (
                Task::AudioGoal,
                EpisodeGoal::Point { position },
                TargetDescription::Audio { instance, sound },
            ) => {
                json.goals = vec![self.goal(*position)];
                json.info.sound_id = Some(*sound);
                json.info.object_id = Some(*instance);
            }
            (
                Task::ObjectGoal,
                EpisodeGoal::Category { category },
                TargetDescription::Object {
                    category: target_category,
                },
            ) if category == target_category => {
                if !file.object_goals.contains_key(&(episode.scene, *category)) {
                    return Err(self.invalid(
                        format!("{field}.object_category"),
                        format!(
                            "no object goals are given for {} in scene {}",
                            category.name(),
                            episode.scene
                        ),
                    ));
                }
                json.object_category = Some(category.name().to_owned());
            }
            (
                Task::Vln,
                EpisodeGoal::Point { position },
                TargetDescription::Language {
                    instruction,
                    tokens,
                    reference_path,
                },
            ) => {
                let vocabulary_size = file.instruction_vocabulary.len();
                if let Some(token) = tokens
                    .iter()
                    .find(|&&token| token as usize >= vocabulary_size)
                {
                    return Err(self.invalid(
                        format!("{field}.instruction.instruction_tokens"),
                        format!("token {token} is outside the {vocabulary_size}-word vocabulary"),
                    ));
                }
                json.goals = vec![self.goal(*position)];
                json.trajectory_id = Some(episode.id);
                json.reference_path = Some(reference_path.iter().copied().map(point).collect());
                json.instruction = Some(InstructionJson {
                    instruction_text: instruction.clone(),
                    instruction_tokens: tokens.clone(),
                });
            }
            (task, _, _) => {
                return Err(self.invalid(
                    field,
                    format!("a {} episode needs {}", task.name(), task_shape(task)),
                ));
            }
        }
        Ok(())
    }

    fn goals_by_category(&self) -> Result<BTreeMap<String, Vec<ObjectGoalJson>>, DatasetError> {
        let mut goals_by_category = BTreeMap::new();
        for (&(scene, category), instances) in &self.file.object_goals {
            let scene_name = self.scene_name(scene, "goals_by_category")?;
            let key = goals_key(scene_name, category);
            let field = format!("goals_by_category.{key}");
            let goals = instances
                .iter()
                .enumerate()
                .map(|(index, instance)| {
                    if instance.category != category {
                        return Err(self.invalid(
                            format!("{field}[{index}]"),
                            format!(
                                "a {} instance among the {} goals",
                                instance.category.name(),
                                category.name()
                            ),
                        ));
                    }
                    Ok(self.object_goal_json(instance))
                })
                .collect::<Result<_, _>>()?;
            if goals_by_category.insert(key, goals).is_some() {
                return Err(self.invalid(
                    field,
                    "two scenes with the same basename have goals of this category",
                ));
            }
        }
        Ok(goals_by_category)
    }

    fn object_goal_json(&self, instance: &ObjectGoalInstance) -> ObjectGoalJson {
        ObjectGoalJson {
            position: point(instance.position),
            radius: self.file.success_distance.map(Finite),
            object_id: instance.instance,
            object_category: instance.category.name().to_owned(),
            view_points: instance
                .view_points
                .iter()
                .map(|view_point| ViewPointJson {
                    agent_state: PoseJson {
                        position: point(view_point.position),
                        rotation: rotation_of_yaw(view_point.yaw),
                    },
                    iou: Finite(view_point.iou),
                })
                .collect(),
        }
    }
}

/// A shortest path as Habitat's `ShortestPathPoint`s: each corner facing the next one, the last
/// facing as it arrived (a lone corner keeps the start heading).
fn shortest_path_json(corners: &[Vec3], start_yaw: f32) -> Vec<ShortestPathPointJson> {
    let mut yaw = start_yaw;
    corners
        .iter()
        .enumerate()
        .map(|(index, &corner)| {
            if let Some(next_yaw) = corners
                .get(index + 1)
                .and_then(|&next| heading(corner, next))
            {
                yaw = next_yaw;
            }
            ShortestPathPointJson {
                position: point(corner),
                rotation: rotation_of_yaw(yaw),
                action: None,
            }
        })
        .collect()
}

/// Turns a file's JSON back into an [`EpisodeFile`], checking it against the expected task and
/// filling what a Habitat file lacks.
struct FileReader<'a> {
    path: &'a Path,
    task: Task,
    split: Split,
    scenes: &'a SceneNames,
    defaults: &'a dyn EpisodeDefaults,
    /// vxn's header, when the file has one: then every goal's radius must equal its success
    /// distance and the category ids must be vxn's.
    header: Option<FileHeaderJson>,
}

impl FileReader<'_> {
    fn episode_file(mut self, mut dataset: DatasetJson) -> Result<EpisodeFile, DatasetError> {
        if let Some(header) = &dataset.vxn {
            self.check_header(header)?;
        }
        self.header = dataset.vxn.take();
        let mut file = EpisodeFile {
            task: self.task,
            split: self.split,
            success_distance: match &self.header {
                Some(header) => header.success_distance.map(|distance| distance.0),
                None => common_radius(&dataset),
            },
            episodes: Vec::new(),
            object_goals: ObjectGoals::new(),
            instruction_vocabulary: Vec::new(),
        };
        match self.task {
            Task::ObjectGoal => {
                let category_ids = self.required(
                    dataset.category_to_task_category_id.take(),
                    ".",
                    "category_to_task_category_id",
                )?;
                // Habitat's own files number their categories their own way (HM3D's six
                // categories from 0); episodes name categories, so only vxn's ids are checked.
                if self.header.is_some() {
                    self.check_category_ids(&category_ids)?;
                }
                // Keys name scenes by basename, which scenes in different folders may share
                // (`train/a.glb`, `val/a.glb`): such a key is the scene this file's episodes are in.
                let episode_scenes: BTreeMap<&str, SceneId> = dataset
                    .episodes
                    .iter()
                    .filter_map(|episode| {
                        let id = self.scenes.find(&episode.scene_id).ok()?;
                        Some((scene_basename(&episode.scene_id), id))
                    })
                    .collect();
                let goals_by_category =
                    self.required(dataset.goals_by_category.take(), ".", "goals_by_category")?;
                file.object_goals = self.object_goals(goals_by_category, &episode_scenes)?;
            }
            Task::Vln => {
                file.instruction_vocabulary = self
                    .required(dataset.instruction_vocab.take(), ".", "instruction_vocab")?
                    .word_list;
            }
            Task::ImageGoal | Task::AudioGoal => {}
        }
        file.episodes = dataset
            .episodes
            .into_iter()
            .enumerate()
            .map(|(index, episode)| self.episode(index, episode, &file))
            .collect::<Result<_, _>>()?;
        Ok(file)
    }

    fn invalid(&self, field: impl Into<String>, message: impl Into<String>) -> DatasetError {
        invalid(self.path, field, message)
    }

    /// The value of an optional JSON field the expected task requires.
    fn required<T>(&self, value: Option<T>, parent: &str, name: &str) -> Result<T, DatasetError> {
        value.ok_or_else(|| schema_error(self.path, parent, format!("missing field `{name}`")))
    }

    /// The value of an optional JSON field `name` of `parent`: the one given, or else the
    /// default `make` makes; an error saying why when it makes none.
    fn given_or_default<T>(
        &self,
        value: Option<T>,
        parent: &str,
        name: &str,
        make: impl FnOnce() -> Result<T, String>,
    ) -> Result<T, DatasetError> {
        match value {
            Some(value) => Ok(value),
            None => self.made_default(make(), parent, &format!("missing field `{name}`")),
        }
    }

    /// `made`, the default of a value the field `parent` lacks (`lack` says which), or an error
    /// at `parent` saying what is lacking and why no default could be made.
    fn made_default<T>(
        &self,
        made: Result<T, String>,
        parent: &str,
        lack: &str,
    ) -> Result<T, DatasetError> {
        made.map_err(|why| {
            schema_error(
                self.path,
                parent,
                format!("{lack}, and it cannot be made: {why}"),
            )
        })
    }

    fn check_header(&self, header: &FileHeaderJson) -> Result<(), DatasetError> {
        if header.format != FORMAT_NAME {
            return Err(self.invalid(
                "vxn.format",
                format!("`{}` is not `{FORMAT_NAME}`", header.format),
            ));
        }
        if header.version > FORMAT_VERSION {
            return Err(self.invalid(
                "vxn.version",
                format!(
                    "version {} is newer than this reader's {FORMAT_VERSION}",
                    header.version
                ),
            ));
        }
        if header.task != self.task.name() || header.split != self.split.name() {
            return Err(DatasetError::WrongContents {
                path: self.path.to_path_buf(),
                expected: format!("{} {}", self.task.name(), self.split.name()),
                found: format!("{} {}", header.task, header.split),
            });
        }
        Ok(())
    }

    fn check_category_ids(
        &self,
        category_ids: &BTreeMap<String, usize>,
    ) -> Result<(), DatasetError> {
        for (name, &id) in category_ids {
            let field = format!("category_to_task_category_id.{name}");
            let category = self.category(name, &field)?;
            if category.task_category_id() != id {
                return Err(self.invalid(
                    field,
                    format!(
                        "id {id}, but vxn's task category id of {name} is {}",
                        category.task_category_id()
                    ),
                ));
            }
        }
        Ok(())
    }

    fn category(&self, name: &str, field: &str) -> Result<ObjectCategory, DatasetError> {
        ObjectCategory::from_name(name)
            .ok_or_else(|| self.invalid(field, format!("unknown object category `{name}`")))
    }

    fn yaw(&self, rotation: Rotation, field: &str) -> Result<f32, DatasetError> {
        yaw_of_rotation(rotation)
            .ok_or_else(|| self.invalid(field, "not a unit quaternion [x, y, z, w] about +y"))
    }

    /// The scene an episode's `scene_id` names (see [`SceneNames::find`]).
    fn scene(&self, scene_id: &str, field: String) -> Result<SceneId, DatasetError> {
        self.scenes
            .find(scene_id)
            .map_err(|not_found| match not_found {
                SceneNotFound::Unknown => DatasetError::UnknownScene {
                    path: self.path.to_path_buf(),
                    field,
                    scene: scene_id.to_owned(),
                },
                SceneNotFound::Ambiguous(candidates) => DatasetError::AmbiguousScene {
                    path: self.path.to_path_buf(),
                    field,
                    scene: scene_id.to_owned(),
                    candidates,
                },
            })
    }

    /// Checks, in a file with vxn's header, that a goal's radius is the header's success
    /// distance; Habitat's own files may give each goal its own.
    fn check_radius(&self, radius: Option<Finite<f32>>, field: &str) -> Result<(), DatasetError> {
        let Some(header) = &self.header else {
            return Ok(());
        };
        let radius = radius.map(|radius| radius.0);
        let success_distance = header.success_distance.map(|distance| distance.0);
        if radius.map(f32::to_bits) != success_distance.map(f32::to_bits) {
            return Err(self.invalid(
                format!("{field}.radius"),
                format!(
                    "radius {radius:?} differs from the header's success distance \
                     {success_distance:?}"
                ),
            ));
        }
        Ok(())
    }

    /// The object goals of `goals_by_category`, whose keys' basenames are looked up first among
    /// `episode_scenes` (the scenes the file's episodes name, by basename), then among all
    /// scenes.
    fn object_goals(
        &self,
        goals_by_category: BTreeMap<String, Vec<ObjectGoalJson>>,
        episode_scenes: &BTreeMap<&str, SceneId>,
    ) -> Result<ObjectGoals, DatasetError> {
        let mut object_goals = ObjectGoals::new();
        for (key, goals) in goals_by_category {
            let field = format!("goals_by_category.{key}");
            let (basename, category) = split_goals_key(&key).ok_or_else(|| {
                self.invalid(&field, "the key does not end in `_{object category}`")
            })?;
            let scene = episode_scenes
                .get(basename)
                .copied()
                .or_else(|| self.scenes.id_by_basename(basename))
                .ok_or_else(|| DatasetError::UnknownScene {
                    path: self.path.to_path_buf(),
                    field: field.clone(),
                    scene: basename.to_owned(),
                })?;
            let instances = goals
                .into_iter()
                .enumerate()
                .map(|(index, goal)| self.object_goal(goal, category, &format!("{field}[{index}]")))
                .collect::<Result<_, _>>()?;
            object_goals.insert((scene, category), instances);
        }
        Ok(object_goals)
    }

    fn object_goal(
        &self,
        goal: ObjectGoalJson,
        category: ObjectCategory,
        field: &str,
    ) -> Result<ObjectGoalInstance, DatasetError> {
        self.check_radius(goal.radius, field)?;
        if goal.object_category != category.name() {
            return Err(self.invalid(
                format!("{field}.object_category"),
                format!(
                    "a {} goal among the {} goals",
                    goal.object_category,
                    category.name()
                ),
            ));
        }
        let view_points = goal
            .view_points
            .into_iter()
            .enumerate()
            .map(|(index, view_point)| {
                let yaw = self.yaw(
                    view_point.agent_state.rotation,
                    &format!("{field}.view_points[{index}].agent_state.rotation"),
                )?;
                Ok(ViewPoint {
                    position: vec3(view_point.agent_state.position),
                    yaw,
                    iou: view_point.iou.0,
                })
            })
            .collect::<Result<_, _>>()?;
        Ok(ObjectGoalInstance {
            instance: goal.object_id,
            category,
            position: vec3(goal.position),
            view_points,
        })
    }

    /// The one goal of a point-goal episode: its position and radius.
    fn point_goal(
        &self,
        goals: &[GoalJson],
        field: &str,
    ) -> Result<(Vec3, Option<f32>), DatasetError> {
        let [goal] = goals else {
            return Err(self.invalid(
                format!("{field}.goals"),
                format!("{} goals where one is needed", goals.len()),
            ));
        };
        self.check_radius(goal.radius, &format!("{field}.goals[0]"))?;
        Ok((vec3(goal.position), goal.radius.map(|radius| radius.0)))
    }

    fn episode(
        &self,
        index: usize,
        json: EpisodeJson,
        file: &EpisodeFile,
    ) -> Result<Episode, DatasetError> {
        let field = format!("episodes[{index}]");
        let id = match json.episode_id {
            EpisodeIdJson::Number(id) => id,
            EpisodeIdJson::Text(text) => text.parse().map_err(|_| {
                self.invalid(
                    format!("{field}.episode_id"),
                    format!("`{text}` is not a non-negative integer"),
                )
            })?,
        };
        let scene = self.scene(&json.scene_id, format!("{field}.scene_id"))?;
        let start_position = vec3(json.start_position);
        let start_yaw = self.yaw(json.start_rotation, &format!("{field}.start_rotation"))?;
        let info = json.info;
        let info_field = format!("{field}.info");
        let (goal, target) = match self.task {
            Task::ImageGoal => {
                let (position, _) = self.point_goal(&json.goals, &field)?;
                // Habitat's ImageNav takes the goal image at the goal, at a random heading; the
                // sampler's goal images are taken from the floor (y = 0) too.
                let pose = info
                    .goal_image_pose
                    .map(|pose| {
                        let yaw = self.yaw(
                            pose.rotation,
                            &format!("{info_field}.goal_image_pose.rotation"),
                        )?;
                        Ok((vec3(pose.position), yaw))
                    })
                    .transpose()?;
                let (camera, yaw) =
                    self.given_or_default(pose, &info_field, "goal_image_pose", || {
                        let yaw = self.defaults.goal_image_yaw(id)?;
                        Ok((Vec3::new(position.x, 0.0, position.z), yaw))
                    })?;
                let target = TargetDescription::Image {
                    position: camera,
                    yaw,
                };
                (EpisodeGoal::Point { position }, target)
            }
            Task::AudioGoal => {
                let (position, radius) = self.point_goal(&json.goals, &field)?;
                let instance =
                    self.given_or_default(info.object_id, &info_field, "object_id", || {
                        self.defaults.object_at_goal(scene, position, radius)
                    })?;
                let sound =
                    self.given_or_default(info.sound_id, &info_field, "sound_id", || {
                        Ok(self.defaults.object_sound(scene, instance)?.sound)
                    })?;
                let target = TargetDescription::Audio { instance, sound };
                (EpisodeGoal::Point { position }, target)
            }
            Task::ObjectGoal => {
                let name = self.required(json.object_category, &field, "object_category")?;
                let category_field = format!("{field}.object_category");
                let category = self.category(&name, &category_field)?;
                if !file.object_goals.contains_key(&(scene, category)) {
                    return Err(self.invalid(
                        category_field,
                        format!(
                            "goals_by_category has no entry `{}`",
                            goals_key(&json.scene_id, category)
                        ),
                    ));
                }
                (
                    EpisodeGoal::Category { category },
                    TargetDescription::Object { category },
                )
            }
            Task::Vln => {
                let (position, _) = self.point_goal(&json.goals, &field)?;
                let instruction = self.required(json.instruction, &field, "instruction")?;
                let reference_path =
                    self.required(json.reference_path, &field, "reference_path")?;
                let vocabulary_size = file.instruction_vocabulary.len();
                if let Some(token) = instruction
                    .instruction_tokens
                    .iter()
                    .find(|&&token| token as usize >= vocabulary_size)
                {
                    return Err(self.invalid(
                        format!("{field}.instruction.instruction_tokens"),
                        format!("token {token} is outside the {vocabulary_size}-word vocabulary"),
                    ));
                }
                let target = TargetDescription::Language {
                    instruction: instruction.instruction_text,
                    tokens: instruction.instruction_tokens,
                    reference_path: reference_path.into_iter().map(vec3).collect(),
                };
                (EpisodeGoal::Point { position }, target)
            }
        };
        let euclidean_distance = match info.euclidean_distance {
            Some(distance) => distance.0,
            None => straight_line_distance(start_position, &goal, &file.object_goals, scene),
        };
        // A path is read only where the file gives its points; null, absent, empty and
        // action-index paths are measured on the grid, as is a missing geodesic distance.
        let given_path: Option<Vec<Vec3>> = match json.shortest_paths {
            Some(ShortestPathsJson::Points(paths)) => paths
                .into_iter()
                .next()
                .filter(|path| !path.is_empty())
                .map(|path| path.iter().map(|corner| vec3(corner.position)).collect()),
            Some(ShortestPathsJson::Actions(_)) | None => None,
        };
        let given_geodesic = info.geodesic_distance.map(|distance| distance.0);
        let (geodesic_distance, shortest_path) = match (given_geodesic, given_path) {
            (Some(distance), Some(path)) => (distance, path),
            (given_geodesic, given_path) => {
                let (parent, lack) = match given_geodesic {
                    None => (info_field.as_str(), "missing field `geodesic_distance`"),
                    Some(_) => (field.as_str(), "`shortest_paths` holds no path of points"),
                };
                let route = self.defaults.route(scene, start_position, &goal);
                let (distance, corners) = self.made_default(route, parent, lack)?;
                (
                    given_geodesic.unwrap_or(distance),
                    given_path.unwrap_or(corners),
                )
            }
        };
        let given_sound = info.sound_source.map(|source| SoundSource {
            instance: source.object_id,
            position: vec3(source.position),
            sound: source.sound_id,
        });
        let sound =
            self.given_or_default(given_sound, &info_field, "sound_source", || match &target {
                TargetDescription::Audio { instance, .. } => {
                    self.defaults.object_sound(scene, *instance)
                }
                _ => self.defaults.background_sound(scene, id),
            })?;
        Ok(Episode {
            id,
            scene,
            split: self.split,
            task: self.task,
            start_position,
            start_yaw,
            goal,
            geodesic_distance,
            euclidean_distance,
            target,
            sound,
            shortest_path,
        })
    }
}

/// The radius every goal of a file without vxn's header gives, as its success distance: `None`
/// when the radii differ, some goal has none, or there are no goals.
fn common_radius(dataset: &DatasetJson) -> Option<f32> {
    let point_goals = dataset.episodes.iter().flat_map(|episode| &episode.goals);
    let point_radii = point_goals.map(|goal| goal.radius);
    let object_radii = dataset
        .goals_by_category
        .iter()
        .flat_map(|goals| goals.values().flatten())
        .map(|goal| goal.radius);
    let mut radii = point_radii.chain(object_radii);
    let first = radii.next()??.0;
    radii
        .all(|radius| radius.is_some_and(|radius| radius.0.to_bits() == first.to_bits()))
        .then_some(first)
}

/// The straight-line floor distance from `start` to `goal`: to the goal point, or to the nearest
/// of the category's goal instances of `scene` in `object_goals`, as Habitat measures
/// `euclidean_distance`.
fn straight_line_distance(
    start: Vec3,
    goal: &EpisodeGoal,
    object_goals: &ObjectGoals,
    scene: SceneId,
) -> f32 {
    let floor_distance = |point: Vec3| (point - start).with_y(0.0).length();
    match goal {
        EpisodeGoal::Point { position } => floor_distance(*position),
        EpisodeGoal::Category { category } => object_goals
            .get(&(scene, *category))
            .into_iter()
            .flatten()
            .map(|instance| floor_distance(instance.position))
            .fold(f32::INFINITY, f32::min),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gzip_file_expanding_past_the_limit_is_refused_without_reading_it_whole() {
        use std::io::Write;
        let mut encoder = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::best());
        encoder.write_all(&vec![b' '; 1 << 20]).unwrap();
        let bomb = encoder.finish().unwrap();
        assert!(bomb.len() < 4096, "{} bytes", bomb.len());
        let path = Path::new("bomb.json.gz");
        let error = decompress(path, &bomb, 1 << 16).unwrap_err().to_string();
        assert!(error.starts_with("bomb.json.gz: "), "{error}");
        assert!(error.contains("expand past 65536 bytes"), "{error}");
        assert_eq!(decompress(path, &bomb, 1 << 20).unwrap().len(), 1 << 20);
    }

    #[test]
    fn yaw_survives_the_quaternion_bit_exactly() {
        use std::f32::consts::{FRAC_PI_2, PI, TAU};
        let mut yaws = vec![
            0.0,
            -0.0,
            1e-30,
            -1e-7,
            0.5,
            FRAC_PI_2,
            PI,
            -PI,
            TAU.next_down(),
            -TAU.next_down(),
        ];
        // A deterministic sweep over (−2π, 2π).
        let spacing = TAU * 0.9999 / 10_000.0;
        yaws.extend((0..20_000).map(|step| -TAU * 0.9999 + step as f32 * spacing + 1.234_567e-5));
        for yaw in yaws {
            let back = yaw_of_rotation(rotation_of_yaw(yaw)).unwrap();
            assert!(
                back == yaw && back.is_sign_negative() == yaw.is_sign_negative(),
                "{yaw:e} came back as {back:e}"
            );
        }
    }

    #[test]
    fn quaternion_matches_habitat_for_a_quarter_turn() {
        let [x, y, z, w] = rotation_of_yaw(std::f32::consts::FRAC_PI_2).map(|c| c.0);
        let half = std::f64::consts::FRAC_1_SQRT_2;
        assert_eq!((x, z), (0.0, 0.0));
        assert!((y - half).abs() < 1e-7 && (w - half).abs() < 1e-7);
    }

    #[test]
    fn tilted_rotation_is_rejected() {
        let tilted = [Finite(0.3), Finite(0.0), Finite(0.0), Finite(0.954)];
        assert_eq!(yaw_of_rotation(tilted), None);
    }

    #[test]
    fn heading_faces_the_next_corner() {
        // Yaw 0 faces −z; a quarter turn left faces −x.
        assert_eq!(heading(Vec3::ZERO, Vec3::new(0.0, 0.0, -2.0)), Some(0.0));
        let left = heading(Vec3::ZERO, Vec3::new(-1.0, 0.0, 0.0)).unwrap();
        assert!((left - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
        assert_eq!(heading(Vec3::ZERO, Vec3::new(0.0, 1.0, 0.0)), None);
    }

    #[test]
    fn goals_keys_split_at_the_longest_category() {
        assert_eq!(
            split_goals_key("house_train_003_chest_of_drawers"),
            Some(("house_train_003", ObjectCategory::ChestOfDrawers))
        );
        assert_eq!(
            split_goals_key("a_b.glb_tv_monitor"),
            Some(("a_b.glb", ObjectCategory::TvMonitor))
        );
        assert_eq!(split_goals_key("house_lamp"), None);
        assert_eq!(goals_key("mp3d/x/x.glb", ObjectCategory::Bed), "x.glb_bed");
    }
}
