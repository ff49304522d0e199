//! Which policy acts: a built-in one, a learned one from checkpoints, or an untrained network of
//! a preset (for throughput benchmarks); written as one string in scenarios and on the command
//! line, and checked against the scenario's sensors before it is built.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use candle_core::Device;
use serde::{Deserialize, Serialize};
use vxn_agents::{
    AgentError, Architecture, ModelConfig, NavigationModel, NeuralPolicy, OraclePolicy, Policy,
    PolicyKind, Preset, RandomPolicy,
};
use vxn_components::Task;
use vxn_systems::acoustics::AudioConfig;
use vxn_systems::render::RenderConfig;
use vxn_systems::tasks::Vocabulary;

/// The policy a run or bench uses: `random`, `oracle`, `checkpoint:PATH` (several paths,
/// comma-separated, are single-task models, one per task), or `vienna:PRESET` /
/// `seq2seq:PRESET` (an untrained network of that preset, its weights drawn from the scenario's
/// seed: for measuring throughput).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "String", into = "String")]
pub enum PolicyChoice {
    Builtin(PolicyKind),
    Checkpoint(Vec<PathBuf>),
    Untrained {
        architecture: Architecture,
        preset: Preset,
    },
}

/// The sensors a scenario turns on, which a learned policy's model must match.
#[derive(Clone, Copy, Debug, Default)]
pub struct Sensors<'a> {
    /// The scenario's `[render]` table, if any.
    pub render: Option<&'a RenderConfig>,
    /// The scenario's `[audio]` table, if any.
    pub audio: Option<&'a AudioConfig>,
}

/// Why a policy cannot be built for a scenario.
#[derive(Debug, thiserror::Error)]
pub enum PolicyError {
    /// A checkpoint cannot be loaded.
    #[error("loading the checkpoint {}", path.display())]
    Checkpoint {
        path: PathBuf,
        #[source]
        source: AgentError,
    },
    /// The scenario's sensors do not make what the policy's model reads; `message` says what to
    /// set.
    #[error("the policy {policy}: {message}")]
    Sensors {
        policy: PolicyChoice,
        message: String,
    },
    /// The run has episodes of a task no model of the policy serves.
    #[error("the policy {policy} serves no {} episodes", task.name())]
    Tasks { policy: PolicyChoice, task: Task },
    /// The network cannot be built or the models do not make one policy.
    #[error(transparent)]
    Model(#[from] AgentError),
}

/// The built-in policy of a kind, for `slots` slots.
pub fn builtin_policy(kind: PolicyKind, slots: usize, seed: u64) -> Box<dyn Policy> {
    match kind {
        PolicyKind::Random => Box::new(RandomPolicy::new(slots, seed)),
        PolicyKind::Oracle => Box::new(OraclePolicy::default()),
    }
}

/// What a policy string may be, for error messages: every built-in policy, checkpoints, and
/// every architecture at a preset.
fn expected() -> String {
    let builtins = PolicyKind::ALL.map(|kind| format!("{:?}", kind.name()));
    let untrained = Architecture::ALL.map(|architecture| format!("\"{architecture}:PRESET\""));
    format!(
        "{}, \"checkpoint:PATH[,PATH...]\", {}",
        builtins.join(", "),
        untrained.join(" or ")
    )
}

impl FromStr for PolicyChoice {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        let unexpected = || format!("expected {}, found {text:?}", expected());
        match text.split_once(':') {
            None => PolicyKind::ALL
                .into_iter()
                .find(|kind| kind.name() == text)
                .map(PolicyChoice::Builtin)
                .ok_or_else(unexpected),
            Some(("checkpoint", paths)) => {
                let paths: Vec<PathBuf> = paths
                    .split(',')
                    .filter(|path| !path.is_empty())
                    .map(PathBuf::from)
                    .collect();
                if paths.is_empty() {
                    return Err(format!(
                        "expected a checkpoint path after \"checkpoint:\", found {text:?}"
                    ));
                }
                Ok(PolicyChoice::Checkpoint(paths))
            }
            Some((architecture, preset)) => {
                let architecture: Architecture = architecture.parse().map_err(|_| unexpected())?;
                let preset: Preset = preset
                    .parse()
                    .map_err(|error: AgentError| error.to_string())?;
                Ok(PolicyChoice::Untrained {
                    architecture,
                    preset,
                })
            }
        }
    }
}

impl TryFrom<String> for PolicyChoice {
    type Error = String;

    fn try_from(text: String) -> Result<Self, String> {
        text.parse()
    }
}

impl From<PolicyChoice> for String {
    fn from(choice: PolicyChoice) -> String {
        choice.to_string()
    }
}

impl fmt::Display for PolicyChoice {
    fn fmt(&self, formatter: &mut fmt::Formatter) -> fmt::Result {
        match self {
            PolicyChoice::Builtin(kind) => formatter.write_str(kind.name()),
            PolicyChoice::Checkpoint(paths) => {
                let paths: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
                write!(formatter, "checkpoint:{}", paths.join(","))
            }
            PolicyChoice::Untrained {
                architecture,
                preset,
            } => write!(formatter, "{architecture}:{preset}"),
        }
    }
}

impl PolicyChoice {
    /// The parameters of the policy's networks, summed over its single-task models (batch-norm
    /// statistics excluded), or `None` for a built-in policy, which has none.
    pub fn parameter_count(&self) -> Result<Option<usize>, PolicyError> {
        match self {
            PolicyChoice::Builtin(_) => Ok(None),
            PolicyChoice::Checkpoint(paths) => paths
                .iter()
                .map(|path| {
                    NavigationModel::load(path, &Device::Cpu)
                        .map(|model| model.parameter_counts().total())
                        .map_err(|source| PolicyError::Checkpoint {
                            path: path.clone(),
                            source,
                        })
                })
                .sum::<Result<usize, _>>()
                .map(Some),
            PolicyChoice::Untrained {
                architecture,
                preset,
            } => Ok(Some(
                ModelConfig::preset(*architecture, *preset)
                    .parameter_counts()?
                    .total(),
            )),
        }
    }

    /// The policy for `slots` slots of a scenario seeded with `seed`: learned ones are checked
    /// to read what the scenario's `sensors` make (sizes, modalities) and to serve `tasks`.
    pub fn build(
        &self,
        sensors: Sensors,
        seed: u64,
        slots: usize,
        tasks: &[Task],
    ) -> Result<Box<dyn Policy>, PolicyError> {
        let models = match self {
            PolicyChoice::Builtin(kind) => return Ok(builtin_policy(*kind, slots, seed)),
            PolicyChoice::Checkpoint(paths) => paths
                .iter()
                .map(|path| {
                    NavigationModel::load(path, &Device::Cpu).map_err(|source| {
                        PolicyError::Checkpoint {
                            path: path.clone(),
                            source,
                        }
                    })
                })
                .collect::<Result<Vec<_>, _>>()?,
            PolicyChoice::Untrained {
                architecture,
                preset,
            } => vec![NavigationModel::new(
                ModelConfig::preset(*architecture, *preset),
                seed,
                &Device::Cpu,
            )?],
        };
        for model in &models {
            check_sensors(model, sensors).map_err(|message| PolicyError::Sensors {
                policy: self.clone(),
                message,
            })?;
        }
        if let Some(&task) = tasks
            .iter()
            .find(|task| !models.iter().any(|model| model.tasks().contains(task)))
        {
            return Err(PolicyError::Tasks {
                policy: self.clone(),
                task,
            });
        }
        let policy = match <[NavigationModel; 1]>::try_from(models) {
            Ok([model]) => NeuralPolicy::multitask(model, slots),
            Err(models) => NeuralPolicy::single_task(models, slots)?,
        };
        Ok(Box::new(policy))
    }
}

/// Fails, saying what to set, unless the scenario's `sensors` make what `model` reads.
pub(crate) fn check_sensors(model: &NavigationModel, sensors: Sensors) -> Result<(), String> {
    let perception = model.config().perception();
    let layout = model.observation_layout();
    let modalities = perception.modalities;
    let needs_goal_images = model.tasks().contains(&Task::ImageGoal);
    if modalities.rgb || modalities.depth || needs_goal_images {
        let Some(render) = sensors.render else {
            return Err(
                "its model reads panoramas (or goal images), but the scenario has no [render] \
                 table"
                    .into(),
            );
        };
        check_view(
            "rgb",
            modalities.rgb || needs_goal_images,
            (render.rgb, render.rgb_resolution),
            layout.rgb.height,
        )?;
        check_view(
            "depth",
            modalities.depth,
            (render.depth, render.depth_resolution),
            layout.depth.height,
        )?;
        if modalities.depth && render.depth_max != layout.max_depth {
            return Err(format!(
                "its model reads depth clamped at {} m: set render.depth_max = {} (the scenario \
                 has {})",
                layout.max_depth, layout.max_depth, render.depth_max
            ));
        }
    }
    if modalities.audio || model.tasks().contains(&Task::AudioGoal) {
        let Some(audio) = sensors.audio else {
            return Err(
                "its model reads binaural spectrograms, but the scenario has no [audio] table"
                    .into(),
            );
        };
        let shape = audio
            .listening
            .spectrogram
            .shape(audio.acoustics.sample_rate);
        let wanted = (layout.audio.frequency_bins, layout.audio.time_frames);
        if shape != wanted {
            return Err(format!(
                "its model reads {}×{} spectrograms per direction and ear, the scenario's \
                 [audio.listening.spectrogram] makes {}×{}",
                wanted.0, wanted.1, shape.0, shape.1
            ));
        }
    }
    if model.tasks().contains(&Task::Vln) {
        let words = Vocabulary::route_instructions().len();
        let known = perception.language.vocabulary_size;
        if words > known {
            return Err(format!(
                "its model knows {known} words, the instructions use {words}"
            ));
        }
    }
    Ok(())
}

/// Fails, saying what to set, when a model that reads `modality` (`rgb` or `depth`) sub-views of
/// `side`² pixels meets a renderer that makes them (`on`) at `resolution`² or not at all.
fn check_view(
    modality: &str,
    reads: bool,
    (on, resolution): (bool, u32),
    side: usize,
) -> Result<(), String> {
    if reads && !(on && resolution as usize == side) {
        return Err(format!(
            "its model reads {side}² {modality} sub-views: set render.{modality} = true and \
             render.{modality}_resolution = {side} (the scenario has {modality} {} at {resolution}²)",
            if on { "on" } else { "off" },
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_strings_round_trip_and_bad_ones_say_what_is_expected() {
        for text in [
            "random",
            "oracle",
            "checkpoint:a.safetensors",
            "checkpoint:a.safetensors,b.safetensors",
            "vienna:cpu-small",
            "seq2seq:paper",
        ] {
            let choice: PolicyChoice = text.parse().unwrap();
            assert_eq!(choice.to_string(), text);
        }
        assert!(
            "greedy"
                .parse::<PolicyChoice>()
                .unwrap_err()
                .contains("checkpoint:PATH")
        );
        assert!(
            "vienna:huge"
                .parse::<PolicyChoice>()
                .unwrap_err()
                .contains("cpu-small")
        );
        assert!("checkpoint:".parse::<PolicyChoice>().is_err());
    }
}
