//! Scenario files: one TOML document configuring the world, the tasks, the agent, the rewards, and
//! how `run` and `bench` drive them. Every table and key is optional except `name`; unknown keys are
//! errors. Relative paths are taken from the working directory. `scenarios/reference.toml` lists
//! every key with its default and meaning.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use vxn_agents::PolicyKind;
use vxn_components::{AgentBody, RewardWeights, Split, Task, TaskRules};
use vxn_systems::acoustics::AudioConfig;
use vxn_systems::locomotion::LocomotionMode;

use crate::policy_choice::PolicyChoice;
use vxn_systems::navigation::NavigationConfig;
use vxn_systems::render::RenderConfig;
use vxn_systems::scene::{MAX_EXTRA_ROOMS, WorldConfig};
use vxn_systems::tasks::EpisodeSamplingConfig;

/// A parsed, validated scenario.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Names the scenario in reports and default output paths.
    pub name: String,
    /// Seeds every random stream of the run: scenes, episodes, policies.
    #[serde(default)]
    pub seed: u64,
    /// Scene library: how many train and val_unseen houses, and how they are built.
    #[serde(default)]
    pub world: WorldConfig,
    /// Navigable-space grid.
    #[serde(default)]
    pub navigation: NavigationConfig,
    /// The agent's body and step length.
    #[serde(default)]
    pub agent: AgentBody,
    /// Success distance and step limit.
    #[serde(default)]
    pub rules: TaskRules,
    /// Reward term weights.
    #[serde(default)]
    pub reward: RewardWeights,
    /// Start/goal sampling constraints per task.
    #[serde(default)]
    pub episodes: EpisodeSamplingConfig,
    /// Panoramic RGB-D observations: rendered every step when this table is present.
    #[serde(default)]
    pub render: Option<RenderConfig>,
    /// Binaural audio observations: made every step when this table is present.
    #[serde(default)]
    pub audio: Option<AudioConfig>,
    /// What `vxn-engine run` evaluates.
    #[serde(default)]
    pub run: RunConfig,
    /// What `vxn-engine bench` measures.
    #[serde(default)]
    pub bench: BenchConfig,
}

/// The `[run]` table: evaluation of fixed episode sets.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RunConfig {
    /// Episodes stepped at once, one ECS entity each.
    pub parallel_episodes: u32,
    /// Tasks to evaluate.
    pub tasks: Vec<Task>,
    /// Splits to evaluate (`train` streams fresh episodes; the others are fixed sets).
    pub splits: Vec<Split>,
    /// Episodes per task and split.
    pub episodes_per_task: u32,
    /// The policy acting, unless `--policy` overrides it (see [`PolicyChoice`]).
    pub policy: PolicyChoice,
    /// How moves are resolved against the scene.
    pub locomotion: LocomotionMode,
    /// A directory written by `vxn-engine dataset generate`; evaluated from when its files exist.
    pub dataset: Option<PathBuf>,
    /// Where `report.json`, `episodes.mcap` and `maps/` go, unless `--output` overrides it.
    pub output: Option<PathBuf>,
    /// Record every step of every agent in `episodes.mcap` (episode starts and ends always are).
    pub record_steps: bool,
    /// Top-down maps written, per task and split.
    pub maps_per_task: u32,
    /// Slots `0..record_images` whose images go into `episodes.mcap` as Foxglove compressed
    /// images: their panorama picture every step, and the goal image of every image-goal episode
    /// they start. 0 (the default) records none; more needs a `[render]` table.
    pub record_images: u32,
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            parallel_episodes: 64,
            tasks: Task::ALL.to_vec(),
            splits: vec![Split::ValSeen, Split::ValUnseen],
            episodes_per_task: 50,
            policy: PolicyChoice::Builtin(PolicyKind::Oracle),
            locomotion: LocomotionMode::Grid,
            dataset: None,
            output: None,
            record_steps: true,
            maps_per_task: 1,
            record_images: 0,
        }
    }
}

/// The `[bench]` table: throughput on streamed training episodes.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BenchConfig {
    pub parallel_episodes: u32,
    /// Steps measured.
    pub steps: u32,
    /// Steps run before measuring starts.
    pub warmup_steps: u32,
    pub policy: PolicyChoice,
    pub tasks: Vec<Task>,
    pub locomotion: LocomotionMode,
    /// Every slot repeats its first training episode (with the policy's fresh draws), so that
    /// caches filled in the warm-up steps serve the measured ones, as in a long training run over
    /// a fixed episode set; otherwise every episode is new.
    pub repeat_episodes: bool,
}

impl Default for BenchConfig {
    fn default() -> Self {
        Self {
            parallel_episodes: 4096,
            steps: 500,
            warmup_steps: 50,
            policy: PolicyChoice::Builtin(PolicyKind::Random),
            tasks: Task::ALL.to_vec(),
            locomotion: LocomotionMode::Grid,
            repeat_episodes: false,
        }
    }
}

/// Why a scenario could not be used: the file, the place in it and what was expected.
#[derive(Debug)]
pub struct ScenarioError {
    pub file: PathBuf,
    /// 1-based line and column, when known.
    pub location: Option<(usize, usize)>,
    /// Dotted key path, when known.
    pub key: Option<String>,
    pub message: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "scenario {}", self.file.display())?;
        if let Some((line, column)) = self.location {
            write!(f, ", line {line}, column {column}")?;
        }
        if let Some(key) = &self.key {
            write!(f, ", key `{key}`")?;
        }
        write!(f, ": {}", self.message.trim_end())
    }
}

impl std::error::Error for ScenarioError {}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|error| ScenarioError {
            file: path.to_path_buf(),
            location: None,
            key: None,
            message: format!("cannot be read: {error}"),
        })?;
        Self::parse(&text, path)
    }

    /// Parses and validates scenario text; `path` only names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let scenario: Scenario = toml::from_str(text).map_err(|error| {
            let offset = error.span().map(|span| span.start);
            ScenarioError {
                file: path.to_path_buf(),
                location: offset.map(|offset| line_and_column(text, offset)),
                key: offset.and_then(|offset| key_at(text, offset)),
                message: error.message().to_string(),
            }
        })?;
        scenario
            .validate()
            .map_err(|(key, message)| ScenarioError {
                file: path.to_path_buf(),
                location: locate_key(text, &key),
                key: Some(key),
                message,
            })?;
        Ok(scenario)
    }

    /// The directory `run` writes into.
    pub fn output_directory(&self) -> PathBuf {
        self.run
            .output
            .clone()
            .unwrap_or_else(|| Path::new("runs").join(&self.name))
    }

    /// Checks value ranges; on failure gives the dotted key and what was expected.
    fn validate(&self) -> Result<(), (String, String)> {
        let mut checks = Checks::default();
        checks.text("name", !self.name.trim().is_empty(), "a non-empty name");
        checks.count(
            "run.parallel_episodes",
            self.run.parallel_episodes,
            1,
            1 << 20,
        );
        checks.count(
            "run.episodes_per_task",
            self.run.episodes_per_task,
            1,
            1 << 24,
        );
        if self.run.record_images > 0 {
            let images = self.run.record_images;
            match &self.render {
                None => checks.fail(
                    "run.record_images".to_string(),
                    format!(
                        "expected 0 without a [render] table (images are recorded from the \
                         rendered observations), found {images}"
                    ),
                ),
                Some(render) if !render.rgb && !render.depth => checks.fail(
                    "run.record_images".to_string(),
                    format!(
                        "expected 0 while [render] turns both rgb and depth off, found {images}"
                    ),
                ),
                Some(_) => checks.count("run.record_images", images, 0, self.run.parallel_episodes),
            }
        }
        checks.count(
            "bench.parallel_episodes",
            self.bench.parallel_episodes,
            1,
            1 << 20,
        );
        checks.count("bench.steps", self.bench.steps, 1, u32::MAX);
        checks.distinct("run.tasks", &self.run.tasks);
        checks.distinct("run.splits", &self.run.splits);
        checks.distinct("bench.tasks", &self.bench.tasks);
        let needs_train = self
            .run
            .splits
            .iter()
            .any(|split| *split != Split::ValUnseen);
        if needs_train || !self.bench.tasks.is_empty() {
            checks.count(
                "world.train_scenes",
                self.world.train_scenes as u32,
                1,
                10_000,
            );
        }
        if self.run.splits.contains(&Split::ValUnseen) {
            checks.count(
                "world.val_unseen_scenes",
                self.world.val_unseen_scenes as u32,
                1,
                10_000,
            );
        }
        let house = &self.world.house;
        checks.positive(
            "world.house.wall_thickness",
            house.wall_thickness,
            0.05,
            0.3,
        );
        checks.positive("world.house.wall_height", house.wall_height, 2.3, 4.0);
        checks.positive("world.house.door_width", house.door_width, 0.8, 1.2);
        checks.positive(
            "world.house.furniture_density",
            house.furniture_density,
            0.0,
            2.0,
        );
        checks.count(
            "world.house.max_extra_rooms",
            house.max_extra_rooms as u32,
            0,
            MAX_EXTRA_ROOMS as u32,
        );
        checks.count(
            "world.house.min_extra_rooms",
            house.min_extra_rooms as u32,
            0,
            house.max_extra_rooms as u32,
        );
        checks.positive("navigation.cell_size", self.navigation.cell_size, 0.01, 1.0);
        checks.positive(
            "navigation.max_climb",
            self.navigation.max_climb,
            0.0,
            self.agent.height,
        );
        checks.positive("agent.radius", self.agent.radius, 0.01, 2.0);
        checks.positive("agent.height", self.agent.height, 0.1, 5.0);
        checks.positive(
            "agent.camera_height",
            self.agent.camera_height,
            0.01,
            self.agent.height.max(0.01),
        );
        checks.positive("agent.step_length", self.agent.step_length, 0.01, 5.0);
        checks.positive(
            "rules.success_distance",
            self.rules.success_distance,
            0.01,
            100.0,
        );
        checks.count("rules.max_steps", self.rules.max_steps, 1, 1 << 24);
        checks.finite("reward.success", self.reward.success);
        checks.finite("reward.progress", self.reward.progress);
        checks.finite("reward.slack", self.reward.slack);
        checks.finite("reward.explore", self.reward.explore);
        checks.positive("reward.explore_decay", self.reward.explore_decay, 1e-6, 1.0);
        checks.positive("reward.voxel_size", self.reward.voxel_size, 0.1, 100.0);
        if let Some(Err((key, message))) = self.render.as_ref().map(RenderConfig::validate) {
            checks.fail(format!("render.{key}"), message);
        }
        if let Some(Err((key, message))) = self.audio.as_ref().map(AudioConfig::validate) {
            checks.fail(format!("audio.{key}"), message);
        }
        if let Err((key, message)) = self.episodes.validate() {
            checks.fail(format!("episodes.{key}"), message);
        }
        checks.finish()
    }
}

/// Collects the first failed range check.
#[derive(Default)]
struct Checks {
    failure: Option<(String, String)>,
}

impl Checks {
    fn fail(&mut self, key: String, message: String) {
        self.failure.get_or_insert((key, message));
    }

    fn text(&mut self, key: &str, ok: bool, expected: &str) {
        if !ok {
            self.fail(key.to_string(), format!("expected {expected}"));
        }
    }

    fn count(&mut self, key: &str, value: u32, min: u32, max: u32) {
        if !(min..=max).contains(&value) {
            self.fail(
                key.to_string(),
                format!("expected an integer from {min} to {max}, found {value}"),
            );
        }
    }

    fn positive(&mut self, key: &str, value: f32, min: f32, max: f32) {
        if !(value.is_finite() && value >= min && value <= max) {
            self.fail(
                key.to_string(),
                format!("expected a number from {min} to {max}, found {value}"),
            );
        }
    }

    fn finite(&mut self, key: &str, value: f32) {
        if !value.is_finite() {
            self.fail(
                key.to_string(),
                format!("expected a finite number, found {value}"),
            );
        }
    }

    fn distinct<T: PartialEq + fmt::Debug>(&mut self, key: &str, values: &[T]) {
        if values.is_empty() {
            self.fail(
                key.to_string(),
                "expected at least one entry, found an empty list".to_string(),
            );
        }
        for (index, value) in values.iter().enumerate() {
            if values[..index].contains(value) {
                self.fail(
                    key.to_string(),
                    format!("expected each entry once, found {value:?} twice"),
                );
            }
        }
    }

    fn finish(self) -> Result<(), (String, String)> {
        self.failure.map_or(Ok(()), Err)
    }
}

/// 1-based line and column of a byte offset.
fn line_and_column(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before
        .rsplit('\n')
        .next()
        .map_or(0, |tail| tail.chars().count())
        + 1;
    (line, column)
}

/// The dotted key whose name or value covers byte `offset`, if any.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let document = toml::de::DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    search_key(document.get_ref(), offset, &mut path).then(|| path.join("."))
}

/// Pushes onto `path` the keys leading to the entry that covers `offset`; false if none does. A
/// table's own span covers only its header, so every table is searched.
fn search_key(table: &toml::de::DeTable, offset: usize, path: &mut Vec<String>) -> bool {
    for (key, value) in table.iter() {
        path.push(key.get_ref().to_string());
        if key.span().contains(&offset) || value.span().contains(&offset) {
            return true;
        }
        if let toml::de::DeValue::Table(inner) = value.get_ref()
            && search_key(inner, offset, path)
        {
            return true;
        }
        path.pop();
    }
    false
}

/// Where a dotted key is written in the document, if it is written at all (defaults are not).
fn locate_key(text: &str, dotted_key: &str) -> Option<(usize, usize)> {
    let document = toml::de::DeTable::parse(text).ok()?;
    let mut table = document.get_ref();
    let mut parts = dotted_key.split('.').peekable();
    while let Some(part) = parts.next() {
        let (key, value) = table.get_key_value(part)?;
        if parts.peek().is_none() {
            return Some(line_and_column(text, key.span().start));
        }
        match value.get_ref() {
            toml::de::DeValue::Table(inner) => table = inner,
            _ => return Some(line_and_column(text, key.span().start)),
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(text, Path::new("scenarios/test.toml"))
    }

    #[test]
    fn a_minimal_scenario_takes_the_defaults() {
        let scenario = parse("name = \"minimal\"\n").unwrap();
        assert_eq!(scenario.run.parallel_episodes, 64);
        assert_eq!(scenario.rules.max_steps, 500);
        assert_eq!(scenario.output_directory(), Path::new("runs/minimal"));
    }

    #[test]
    fn the_reference_scenario_documents_exactly_the_defaults() {
        let path = Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../scenarios/reference.toml"
        ));
        let reference = Scenario::load(path).unwrap();
        let defaults = parse("name = \"reference\"\n").unwrap();
        assert_eq!(
            toml::to_string(&reference).unwrap(),
            toml::to_string(&defaults).unwrap()
        );
    }

    #[test]
    fn the_reference_audio_table_documents_exactly_the_audio_defaults() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/reference.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let start = text.find("# [audio]").unwrap();
        let block = &text[start..start + text[start..].find("\n\n").unwrap()];
        // The example sound and HRTF files are not defaults.
        let uncommented: Vec<&str> = block
            .lines()
            .map(|line| line.strip_prefix("# ").unwrap_or(line))
            .filter(|line| {
                !["[audio.sounds]", "chair", "hrtf"]
                    .iter()
                    .any(|example| line.starts_with(example))
            })
            .collect();
        let scenario = parse(&format!("name = \"x\"\n{}\n", uncommented.join("\n"))).unwrap();
        assert_eq!(scenario.audio, Some(AudioConfig::default()));
    }

    #[test]
    fn a_misspelt_key_is_named_with_its_line() {
        let error = parse("name = \"x\"\n[run]\nparallel_episode = 4\n").unwrap_err();
        let text = error.to_string();
        assert_eq!(error.location.map(|(line, _)| line), Some(3), "{text}");
        assert!(text.contains("parallel_episode"), "{text}");
        assert!(text.contains("scenarios/test.toml"), "{text}");
    }

    #[test]
    fn a_string_where_a_number_goes_is_named() {
        let error = parse("name = \"x\"\n[run]\nparallel_episodes = \"many\"\n").unwrap_err();
        assert_eq!(error.location.map(|(line, _)| line), Some(3), "{error}");
        assert_eq!(
            error.key.as_deref(),
            Some("run.parallel_episodes"),
            "{error}"
        );
        assert!(error.to_string().contains("expected u32"), "{error}");
    }

    #[test]
    fn a_negative_count_is_rejected_where_it_is_written() {
        let error = parse("name = \"x\"\n\n[run]\nepisodes_per_task = -5\n").unwrap_err();
        assert_eq!(error.location.map(|(line, _)| line), Some(4), "{error}");
    }

    #[test]
    fn an_out_of_range_value_names_its_key_and_place() {
        let error = parse("name = \"x\"\n[rules]\nsuccess_distance = 0.0\n").unwrap_err();
        assert_eq!(error.key.as_deref(), Some("rules.success_distance"));
        assert_eq!(error.location, Some((3, 1)));
        assert!(error.to_string().contains("expected a number"), "{error}");
    }

    #[test]
    fn recording_images_without_a_render_table_is_rejected_where_it_is_written() {
        let error = parse("name = \"x\"\n[run]\nrecord_images = 2\n").unwrap_err();
        assert_eq!(error.key.as_deref(), Some("run.record_images"), "{error}");
        assert_eq!(error.location, Some((3, 1)), "{error}");
        let text = error.to_string();
        assert!(text.contains("scenarios/test.toml"), "{text}");
        assert!(text.contains("without a [render] table"), "{text}");
        assert!(text.contains("found 2"), "{text}");
    }

    #[test]
    fn recorded_image_slots_are_bounded_by_the_parallel_episodes() {
        let scenario = |images: u32, render: &str| {
            parse(&format!(
                "name = \"x\"\n[render]\n{render}\n[run]\nparallel_episodes = 4\n\
                 record_images = {images}\n"
            ))
        };
        assert_eq!(scenario(4, "").unwrap().run.record_images, 4);
        assert_eq!(scenario(0, "").unwrap().run.record_images, 0);
        let too_many = scenario(5, "").unwrap_err();
        assert_eq!(too_many.key.as_deref(), Some("run.record_images"));
        assert_eq!(too_many.location, Some((6, 1)));
        assert!(
            too_many
                .to_string()
                .contains("expected an integer from 0 to 4, found 5"),
            "{too_many}"
        );
        let nothing_rendered = scenario(1, "rgb = false\ndepth = false").unwrap_err();
        assert_eq!(nothing_rendered.key.as_deref(), Some("run.record_images"));
        assert!(
            nothing_rendered.to_string().contains("rgb and depth off"),
            "{nothing_rendered}"
        );
    }

    #[test]
    fn a_missing_file_is_named() {
        let error = Scenario::load(Path::new("/nonexistent/scenario.toml")).unwrap_err();
        assert!(
            error.to_string().contains("/nonexistent/scenario.toml"),
            "{error}"
        );
    }
}
