//! Scenario files: one TOML document configuring the world, the tasks, the agent, the rewards, and
//! how `run` and `bench` drive them. Every table and key is optional except `name`; unknown keys are
//! errors. Relative paths are taken from the working directory. `scenarios/reference.toml` lists
//! every key with its default and meaning. A [`ScenarioFile`] may replace keys of its file
//! (`--set KEY=VALUE` on the command line, `overrides` in Python); the result is validated as a
//! whole, like the file.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use vxn_agents::PolicyKind;
use vxn_agents::training::TrainingConfig;
use vxn_components::{
    AgentBody, ConfigChecks, ConfigError, RewardWeights, SceneSplit, Split, Task, TaskRules,
};
use vxn_systems::acoustics::AudioConfig;
use vxn_systems::locomotion::LocomotionMode;
use vxn_systems::navigation::NavigationConfig;
use vxn_systems::render::RenderConfig;
use vxn_systems::scene::WorldConfig;
use vxn_systems::tasks::EpisodeSamplingConfig;

use crate::policy_choice::PolicyChoice;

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
    /// What `vxn-engine train` trains and how; the command needs this table.
    #[serde(default)]
    pub train: Option<TrainingConfig>,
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

/// Why a scenario could not be used: the file, the place in it (line, column, dotted key) and
/// what was expected.
pub type ScenarioError = ConfigError;

/// One key a [`ScenarioFile`] replaces: `KEY=VALUE`, a dotted key and a TOML value. A value that
/// is not TOML (`random`, `runs/out`) is taken as a string.
#[derive(Clone, Debug)]
pub struct ScenarioOverride {
    pub key: String,
    pub value: toml_edit::Value,
}

impl ScenarioOverride {
    /// Whether an error at the dotted `key` concerns this override: the same key, one inside it
    /// (an inline table's field) or the table it sets a key of is not a table.
    fn concerns(&self, key: &str) -> bool {
        let within = |outer: &str, inner: &str| {
            inner == outer
                || inner
                    .strip_prefix(outer)
                    .is_some_and(|rest| rest.starts_with('.'))
        };
        within(&self.key, key) || within(key, &self.key)
    }
}

impl FromStr for ScenarioOverride {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let (key, value) = text
            .split_once('=')
            .ok_or_else(|| format!("expected KEY=VALUE, found `{text}`"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(|part| part.trim().is_empty()) {
            return Err(format!(
                "expected a dotted key such as render.rgb_resolution before `=`, found `{key}`"
            ));
        }
        let value = value.trim();
        let value = value
            .parse::<toml_edit::Value>()
            .unwrap_or_else(|_| toml_edit::Value::from(value));
        Ok(Self {
            key: key.split('.').map(str::trim).collect::<Vec<_>>().join("."),
            value: value.decorated("", ""),
        })
    }
}

impl fmt::Display for ScenarioOverride {
    fn fmt(&self, formatter: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(formatter, "{}={}", self.key, self.value)
    }
}

/// A scenario file and the keys that replace its own: what a command loads.
#[derive(Clone, Debug, Default)]
pub struct ScenarioFile {
    pub path: PathBuf,
    pub overrides: Vec<ScenarioOverride>,
}

impl ScenarioFile {
    /// The file as it is written.
    pub fn new(path: impl Into<PathBuf>) -> Self {
        Self {
            path: path.into(),
            overrides: Vec::new(),
        }
    }

    /// Reads the file, replaces the overridden keys, then parses and validates the result. An
    /// error at an overridden key names the override instead of a line.
    pub fn load(&self) -> Result<Scenario, ScenarioError> {
        let text = read_config_text(&self.path)?;
        Scenario::parse_with_overrides(&text, &self.path, &self.overrides)
    }
}

/// Deserializes TOML `text` into a `T` and checks it with `validate`; an error names `path`,
/// the line and column, and the dotted key, as scenario errors do (`path` is only for errors).
pub fn parse_toml<T: serde::de::DeserializeOwned>(
    text: &str,
    path: &Path,
    validate: impl FnOnce(&T) -> Result<(), ConfigError>,
) -> Result<T, ConfigError> {
    let value: T = toml::from_str(text).map_err(|error| {
        let offset = error.span().map(|span| span.start);
        ConfigError {
            file: None,
            location: None,
            key: offset.and_then(|offset| key_at(text, offset)),
            message: error.message().to_string(),
        }
        .in_file(path, offset.map(|offset| line_and_column(text, offset)))
    })?;
    validate(&value).map_err(|error| {
        let location = error.key.as_deref().and_then(|key| locate_key(text, key));
        error.in_file(path, location)
    })?;
    Ok(value)
}

/// The text of a file to parse, or an error naming it.
pub fn read_config_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path)
        .map_err(|error| ConfigError::whole(format!("cannot be read: {error}")).in_file(path, None))
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        Self::parse(&read_config_text(path)?, path)
    }

    /// [`Scenario::parse`] of `text` with `overrides` replacing its keys, in order. Errors
    /// elsewhere keep their place in `text`.
    pub fn parse_with_overrides(
        text: &str,
        path: &Path,
        overrides: &[ScenarioOverride],
    ) -> Result<Scenario, ScenarioError> {
        if overrides.is_empty() {
            return Self::parse(text, path);
        }
        // A file that is not TOML fails as it does without overrides, with its line and column.
        let mut document: toml_edit::DocumentMut =
            text.parse().map_err(|_| match Self::parse(text, path) {
                Err(error) => error,
                Ok(_) => ConfigError::whole("is not a TOML document").in_file(path, None),
            })?;
        for item in overrides {
            set_dotted_key(&mut document, item).map_err(|error| error.in_file(path, None))?;
        }
        Self::parse(&document.to_string(), path).map_err(|mut error| {
            let overridden = error
                .key
                .as_deref()
                .and_then(|key| overrides.iter().rev().find(|item| item.concerns(key)));
            match overridden {
                Some(item) => {
                    error.location = None;
                    error.message = format!("{} (set by the override {item})", error.message);
                }
                None => {
                    error.location = error.key.as_deref().and_then(|key| locate_key(text, key));
                }
            }
            error
        })
    }

    /// Parses and validates scenario text; `path` only names the file in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        parse_toml(text, path, Scenario::validate)
    }

    /// The directory `run` writes into.
    pub fn output_directory(&self) -> PathBuf {
        self.run
            .output
            .clone()
            .unwrap_or_else(|| Path::new("runs").join(&self.name))
    }

    /// Checks every table (each validates itself) and the few rules that relate two tables; on
    /// failure gives the dotted key and what was expected.
    fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.require("name", !self.name.trim().is_empty(), "a non-empty name");
        checks.nested("world", self.world.validate(&self.splits_with_scenes()));
        // The body first: the navigation grid is checked against it, so a bad body (a NaN
        // height) is named as itself rather than as the navigation key it bounds.
        checks.nested("agent", self.agent.validate());
        checks.nested("navigation", self.navigation.validate(&self.agent));
        checks.nested("rules", self.rules.validate());
        checks.nested("reward", self.reward.validate());
        checks.nested("episodes", self.episodes.validate());
        if let Some(render) = &self.render {
            checks.nested("render", render.validate());
        }
        if let Some(audio) = &self.audio {
            checks.nested("audio", audio.validate());
        }
        checks.nested("run", self.run.validate(self.render.as_ref()));
        checks.nested("bench", self.bench.validate());
        if let Some(train) = &self.train {
            checks.nested("train", train.validate());
        }
        checks.finish()
    }

    /// The splits whose scenes the scenario needs: train for any evaluated split but val_unseen
    /// (val_seen episodes are held-out episodes of train scenes) and for training; val_unseen
    /// for the val_unseen split. (`bench` streams training episodes too, but a world without
    /// train scenes may still be evaluated: `bench` on it fails with its own error.)
    fn splits_with_scenes(&self) -> Vec<SceneSplit> {
        let needs_train = self
            .run
            .splits
            .iter()
            .any(|split| *split != Split::ValUnseen)
            || self.train.is_some();
        let needs_val_unseen = self.run.splits.contains(&Split::ValUnseen)
            || self
                .train
                .as_ref()
                .is_some_and(|train| train.evaluation_every > 0);
        [
            (needs_train, SceneSplit::Train),
            (needs_val_unseen, SceneSplit::ValUnseen),
        ]
        .into_iter()
        .filter_map(|(needed, split)| needed.then_some(split))
        .collect()
    }
}

impl RunConfig {
    /// Checks the `[run]` table; recording images needs `render`, the scenario's `[render]`.
    fn validate(&self, render: Option<&RenderConfig>) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.count(
            "parallel_episodes",
            u64::from(self.parallel_episodes),
            1,
            1 << 20,
        );
        checks.count(
            "episodes_per_task",
            u64::from(self.episodes_per_task),
            1,
            1 << 24,
        );
        checks.distinct("tasks", &self.tasks);
        checks.distinct("splits", &self.splits);
        let images = self.record_images;
        match render {
            _ if images == 0 => {}
            None => checks.fail(
                "record_images",
                format!(
                    "expected 0 without a [render] table (images are recorded from the rendered \
                     observations), found {images}"
                ),
            ),
            Some(render) if !render.rgb && !render.depth => checks.fail(
                "record_images",
                format!("expected 0 while [render] turns both rgb and depth off, found {images}"),
            ),
            Some(_) => checks.count(
                "record_images",
                u64::from(images),
                0,
                u64::from(self.parallel_episodes),
            ),
        }
        checks.finish()
    }
}

impl BenchConfig {
    /// Checks the `[bench]` table.
    fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        checks.count(
            "parallel_episodes",
            u64::from(self.parallel_episodes),
            1,
            1 << 20,
        );
        checks.count("steps", u64::from(self.steps), 1, u64::from(u32::MAX));
        checks.distinct("tasks", &self.tasks);
        checks.finish()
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

/// Sets `item.key` to `item.value` in `document`, making the tables it names where missing.
fn set_dotted_key(
    document: &mut toml_edit::DocumentMut,
    item: &ScenarioOverride,
) -> Result<(), ConfigError> {
    let parts: Vec<&str> = item.key.split('.').collect();
    let (last, tables) = parts.split_last().expect("an override's key has a part");
    let mut table: &mut dyn toml_edit::TableLike = document.as_table_mut();
    for (depth, part) in tables.iter().enumerate() {
        let entry = table.entry(part).or_insert(toml_edit::table());
        table = entry.as_table_like_mut().ok_or_else(|| {
            ConfigError::new(
                parts[..=depth].join("."),
                format!("is not a table, so the override {item} cannot set a key in it"),
            )
        })?;
    }
    table.insert(last, toml_edit::Item::Value(item.value.clone()));
    Ok(())
}

/// The dotted key whose name or value covers byte `offset`, if any.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let document = toml::de::DeTable::parse(text).ok()?;
    let mut path = Vec::new();
    search_key(document.get_ref(), offset, &mut path).then(|| path.join("."))
}

/// Pushes onto `path` the keys leading to the entry that covers `offset`; false if none does. A
/// table's own span covers only its header, so every table is searched, and the tables of an
/// array of tables too (named `key[index]`, as in `agents[1].policy`).
fn search_key(table: &toml::de::DeTable, offset: usize, path: &mut Vec<String>) -> bool {
    for (key, value) in table.iter() {
        path.push(key.get_ref().to_string());
        if key.span().contains(&offset) || value.span().contains(&offset) {
            return true;
        }
        match value.get_ref() {
            toml::de::DeValue::Table(inner) if search_key(inner, offset, path) => return true,
            toml::de::DeValue::Array(items) => {
                for (index, item) in items.iter().enumerate() {
                    if let toml::de::DeValue::Table(inner) = item.get_ref() {
                        *path.last_mut().expect("pushed above") =
                            format!("{}[{index}]", key.get_ref());
                        if search_key(inner, offset, path) {
                            return true;
                        }
                    }
                }
            }
            _ => {}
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
    fn the_reference_train_table_documents_exactly_the_train_defaults() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../scenarios/reference.toml");
        let text = std::fs::read_to_string(path).unwrap();
        let start = text.find("# [train]").unwrap();
        let block = &text[start..];
        // The example checkpoint is not a default.
        let uncommented: Vec<&str> = block
            .lines()
            .map(|line| line.strip_prefix("# ").unwrap_or(line))
            .filter(|line| !line.starts_with("init"))
            .collect();
        let scenario = parse(&format!("name = \"x\"\n{}\n", uncommented.join("\n"))).unwrap();
        assert_eq!(scenario.train, Some(TrainingConfig::default()));
    }

    #[test]
    fn a_bad_train_value_is_named_with_its_key_and_line() {
        let error = parse("name = \"x\"\n[train]\nparallel_episodes = 6\n").unwrap_err();
        assert_eq!(
            error.key.as_deref(),
            Some("train.parallel_episodes"),
            "{error}"
        );
        assert_eq!(error.location.map(|(line, _)| line), Some(3), "{error}");
        assert!(
            error.to_string().contains("multiple of the 4 tasks"),
            "{error}"
        );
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

    /// Every float key of a scenario with every optional table, as dotted keys.
    fn float_keys(table: &toml::Table, prefix: &str, keys: &mut Vec<String>) {
        for (key, value) in table {
            let dotted = format!("{prefix}{key}");
            match value {
                toml::Value::Float(_) => keys.push(dotted),
                toml::Value::Table(inner) => float_keys(inner, &format!("{dotted}."), keys),
                _ => {}
            }
        }
    }

    /// `table` with the value at `dotted_key` replaced by `value`.
    fn with_value(table: &toml::Table, dotted_key: &str, value: f64) -> toml::Table {
        let mut table = table.clone();
        let mut inner = &mut table;
        let mut parts: Vec<&str> = dotted_key.split('.').collect();
        let last = parts.pop().expect("a key");
        for part in parts {
            inner = inner
                .get_mut(part)
                .and_then(toml::Value::as_table_mut)
                .expect("a table");
        }
        inner.insert(last.to_owned(), toml::Value::Float(value));
        table
    }

    #[test]
    fn nan_and_infinity_are_rejected_in_every_float_key_with_the_key_named() {
        let full = parse("name = \"x\"\n[render]\n[audio]\n[train]\n").unwrap();
        let document: toml::Table = toml::from_str(&toml::to_string(&full).unwrap()).unwrap();
        let mut keys = Vec::new();
        float_keys(&document, "", &mut keys);
        assert!(keys.len() > 20, "only {} float keys: {keys:?}", keys.len());
        for key in &keys {
            for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                let text = toml::to_string(&with_value(&document, key, value)).unwrap();
                let error = match parse(&text) {
                    Ok(_) => panic!("{key} = {value} was accepted"),
                    Err(error) => error,
                };
                // The key itself, or the value holding it when the two are checked together
                // (a `{ min, max }` range).
                let named = error.key.clone().unwrap_or_default();
                assert!(
                    named == *key || key.starts_with(&format!("{named}.")),
                    "{key}: {error}"
                );
                let message = error.to_string();
                assert!(message.contains("scenarios/test.toml"), "{message}");
                assert!(error.location.is_some(), "{key}: {message}");
            }
        }
    }

    #[test]
    fn an_empty_or_non_utf8_file_is_named_with_what_is_wrong() {
        let directory = tempfile::tempdir().unwrap();
        let empty = directory.path().join("empty.toml");
        std::fs::write(&empty, "").unwrap();
        let message = Scenario::load(&empty).unwrap_err().to_string();
        assert!(message.contains("empty.toml"), "{message}");
        assert!(message.contains("name"), "{message}");
        let binary = directory.path().join("binary.toml");
        std::fs::write(&binary, b"name = \"caf\xe9\"\n").unwrap();
        let message = Scenario::load(&binary).unwrap_err().to_string();
        assert!(message.contains("binary.toml"), "{message}");
        assert!(message.contains("UTF-8"), "{message}");
        let truncated = directory.path().join("truncated.toml");
        std::fs::write(&truncated, "name = \"x\"\n[run]\nparallel_episodes = ").unwrap();
        let error = Scenario::load(&truncated).unwrap_err();
        assert!(error.to_string().contains("truncated.toml"), "{error}");
        assert_eq!(error.location.map(|(line, _)| line), Some(3), "{error}");
    }

    #[cfg(unix)]
    #[test]
    fn a_non_utf8_path_is_named() {
        use std::os::unix::ffi::OsStrExt;
        let directory = tempfile::tempdir().unwrap();
        let path = directory
            .path()
            .join(std::ffi::OsStr::from_bytes(b"sc\xffenario.toml"));
        let message = Scenario::load(&path).unwrap_err().to_string();
        assert!(message.contains("sc\u{fffd}enario.toml"), "{message}");
        std::fs::write(&path, "name = \"x\"\n[rules]\nmax_steps = 0\n").unwrap();
        let message = Scenario::load(&path).unwrap_err().to_string();
        assert!(
            message.contains("sc\u{fffd}enario.toml") && message.contains("rules.max_steps"),
            "{message}"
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

    fn with_overrides(text: &str, overrides: &[&str]) -> Result<Scenario, ScenarioError> {
        let overrides: Vec<ScenarioOverride> =
            overrides.iter().map(|text| text.parse().unwrap()).collect();
        Scenario::parse_with_overrides(text, Path::new("scenarios/test.toml"), &overrides)
    }

    #[test]
    fn overrides_replace_keys_and_make_missing_tables() {
        let text = "name = \"base\"\n[rules]\nmax_steps = 30\n";
        let scenario = with_overrides(
            text,
            &[
                "rules.max_steps = 12",
                "bench.parallel_episodes=64",
                "name=renamed",
                "rules.max_steps=40",
            ],
        )
        .unwrap();
        // Applied in order: the later of two overrides of one key wins.
        assert_eq!(scenario.rules.max_steps, 40);
        assert_eq!(scenario.bench.parallel_episodes, 64);
        // A value that is not TOML is a string.
        assert_eq!(scenario.name, "renamed");
        let scenario = with_overrides(text, &["render = { rgb_resolution = 48 }"]).unwrap();
        assert_eq!(scenario.render.unwrap().rgb_resolution, 48);
    }

    #[test]
    fn an_override_that_fails_validation_is_named_instead_of_a_line() {
        let text = "name = \"base\"\n[rules]\nmax_steps = 30\n";
        let error = with_overrides(text, &["rules.max_steps=0"]).unwrap_err();
        assert_eq!(error.key.as_deref(), Some("rules.max_steps"));
        assert_eq!(error.location, None);
        let message = error.to_string();
        assert!(
            message.starts_with("scenarios/test.toml, key `rules.max_steps`")
                && message.contains("(set by the override rules.max_steps=0)"),
            "{message}"
        );
        // A value of the wrong type and an unknown key are named the same way.
        let message = with_overrides(text, &["rules.max_steps=\"many\""])
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("set by the override rules.max_steps"),
            "{message}"
        );
        let message = with_overrides(text, &["rules.steps_max=3"])
            .unwrap_err()
            .to_string();
        assert!(
            message.contains("set by the override rules.steps_max=3"),
            "{message}"
        );
    }

    #[test]
    fn errors_elsewhere_keep_their_line_in_the_file() {
        // The override adds a line to `[rules]`, above the bad key; the error still names the
        // file's own line 5.
        let text = "name = \"base\"\n[rules]\nmax_steps = 30\n[bench]\nparallel_episodes = 0\n";
        let error = with_overrides(text, &["rules.success_distance=2.0"]).unwrap_err();
        assert_eq!(error.key.as_deref(), Some("bench.parallel_episodes"));
        assert_eq!(error.location.map(|(line, _)| line), Some(5), "{error}");
        // A file that is not TOML fails with its own line, overrides or not.
        let error = with_overrides("name = \"x\"\n[rules\n", &["seed=3"]).unwrap_err();
        assert_eq!(error.location.map(|(line, _)| line), Some(2), "{error}");
    }

    #[test]
    fn an_override_below_a_value_that_is_not_a_table_fails() {
        let error = with_overrides("name = \"base\"\nseed = 4\n", &["seed.low=1"]).unwrap_err();
        assert_eq!(error.key.as_deref(), Some("seed"));
        assert!(error.to_string().contains("is not a table"), "{error}");
    }

    #[test]
    fn malformed_overrides_are_refused() {
        for (text, expected) in [
            ("rules.max_steps", "expected KEY=VALUE"),
            ("=3", "expected a dotted key"),
            ("rules..max_steps=3", "expected a dotted key"),
        ] {
            let message = text.parse::<ScenarioOverride>().unwrap_err();
            assert!(message.contains(expected), "{text}: {message}");
        }
    }
}
