//! Which policy acts: a built-in one, a learned one from checkpoints, or an untrained network of
//! a preset (for throughput benchmarks); written as one string in scenarios and on the command
//! line, and checked against the scenario's sensors before it is built.

use std::fmt;
use std::path::PathBuf;
use std::str::FromStr;

use anyhow::{Context, bail};
use candle_core::Device;
use serde::{Deserialize, Serialize};
use vxn_agents::seq2seq::Seq2SeqConfig;
use vxn_agents::vienna::ViennaConfig;
use vxn_agents::{ModelConfig, NavigationModel, NeuralPolicy, Policy, PolicyKind};
use vxn_components::Task;
use vxn_systems::tasks::Vocabulary;

use crate::scenario::Scenario;
use crate::simulation::builtin_policy;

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
        preset: String,
    },
}

/// The learned networks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Architecture {
    Vienna,
    Seq2Seq,
}

impl Architecture {
    fn name(self) -> &'static str {
        match self {
            Architecture::Vienna => "vienna",
            Architecture::Seq2Seq => "seq2seq",
        }
    }
}

/// What a policy string may be, for error messages.
const EXPECTED: &str = "\"random\", \"oracle\", \"checkpoint:PATH[,PATH...]\", \
                        \"vienna:PRESET\" or \"seq2seq:PRESET\"";

impl FromStr for PolicyChoice {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, String> {
        match text.split_once(':') {
            None => match text {
                "random" => Ok(PolicyChoice::Builtin(PolicyKind::Random)),
                "oracle" => Ok(PolicyChoice::Builtin(PolicyKind::Oracle)),
                _ => Err(format!("expected {EXPECTED}, found {text:?}")),
            },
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
                let architecture = match architecture {
                    "vienna" => Architecture::Vienna,
                    "seq2seq" => Architecture::Seq2Seq,
                    _ => return Err(format!("expected {EXPECTED}, found {text:?}")),
                };
                let choice = PolicyChoice::Untrained {
                    architecture,
                    preset: preset.to_owned(),
                };
                choice.model_config().map_err(|error| error.to_string())?;
                Ok(choice)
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
            } => write!(formatter, "{}:{preset}", architecture.name()),
        }
    }
}

impl PolicyChoice {
    /// The network of an untrained choice's preset.
    fn model_config(&self) -> vxn_agents::AgentResult<ModelConfig> {
        match self {
            PolicyChoice::Untrained {
                architecture: Architecture::Vienna,
                preset,
            } => Ok(ModelConfig::Vienna(ViennaConfig::preset(preset)?)),
            PolicyChoice::Untrained {
                architecture: Architecture::Seq2Seq,
                preset,
            } => Ok(ModelConfig::Seq2Seq(Seq2SeqConfig::preset(preset)?)),
            _ => Err(vxn_agents::AgentError::Config(format!(
                "the policy {self} is not an untrained network"
            ))),
        }
    }

    /// The policy for `slots` slots of `scenario`: learned ones are checked to read what the
    /// scenario's sensors make (sizes, modalities) and to serve `tasks`.
    pub fn build(
        &self,
        scenario: &Scenario,
        slots: usize,
        tasks: &[Task],
    ) -> anyhow::Result<Box<dyn Policy>> {
        let models = match self {
            PolicyChoice::Builtin(kind) => return Ok(builtin_policy(*kind, slots, scenario.seed)),
            PolicyChoice::Checkpoint(paths) => paths
                .iter()
                .map(|path| {
                    NavigationModel::load(path, &Device::Cpu)
                        .with_context(|| format!("loading the checkpoint {}", path.display()))
                })
                .collect::<anyhow::Result<Vec<_>>>()?,
            PolicyChoice::Untrained { .. } => {
                vec![NavigationModel::new(
                    self.model_config()?,
                    scenario.seed,
                    &Device::Cpu,
                )?]
            }
        };
        for model in &models {
            check_sensors(model, scenario).with_context(|| format!("the policy {self}"))?;
        }
        if let Some(task) = tasks
            .iter()
            .find(|task| !models.iter().any(|model| model.tasks().contains(task)))
        {
            bail!("the policy {self} serves no {} episodes", task.name());
        }
        let policy = match <[NavigationModel; 1]>::try_from(models) {
            Ok([model]) => NeuralPolicy::multitask(model, slots),
            Err(models) => NeuralPolicy::single_task(models, slots)?,
        };
        Ok(Box::new(policy))
    }
}

/// Fails, saying what to set, unless the scenario's sensors make what `model` reads.
fn check_sensors(model: &NavigationModel, scenario: &Scenario) -> anyhow::Result<()> {
    let perception = model.config().perception();
    let layout = model.observation_layout();
    let modalities = perception.modalities;
    let needs_goal_images = model.tasks().contains(&Task::ImageGoal);
    if modalities.rgb || modalities.depth || needs_goal_images {
        let Some(render) = &scenario.render else {
            bail!(
                "its model reads panoramas (or goal images), but the scenario has no [render] table"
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
            bail!(
                "its model reads depth clamped at {} m: set render.depth_max = {} (the scenario \
                 has {})",
                layout.max_depth,
                layout.max_depth,
                render.depth_max
            );
        }
    }
    if modalities.audio || model.tasks().contains(&Task::AudioGoal) {
        let Some(audio) = &scenario.audio else {
            bail!("its model reads binaural spectrograms, but the scenario has no [audio] table");
        };
        let shape = audio
            .listening
            .spectrogram
            .shape(audio.acoustics.sample_rate);
        let wanted = (layout.audio.frequency_bins, layout.audio.time_frames);
        if shape != wanted {
            bail!(
                "its model reads {}×{} spectrograms per direction and ear, the scenario's \
                 [audio.listening.spectrogram] makes {}×{}",
                wanted.0,
                wanted.1,
                shape.0,
                shape.1
            );
        }
    }
    if model.tasks().contains(&Task::Vln) {
        let words = Vocabulary::route_instructions().len();
        let known = perception.language.vocabulary_size;
        if words > known {
            bail!("its model knows {known} words, the instructions use {words}");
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
) -> anyhow::Result<()> {
    if reads && !(on && resolution as usize == side) {
        bail!(
            "its model reads {side}² {modality} sub-views: set render.{modality} = true and \
             render.{modality}_resolution = {side} (the scenario has {modality} {} at {resolution}²)",
            if on { "on" } else { "off" },
        );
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
