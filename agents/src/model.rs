//! One handle over the navigation networks (VIENNA, Seq2Seq): construction from a config with a
//! seed, per-slot state, batched steps, whole-episode forwards and parameter bookkeeping.

use std::sync::Mutex;

use candle_core::{DType, Device, Shape, Tensor, Var};
use candle_nn::var_builder::SimpleBackend;
use candle_nn::{Init, VarBuilder, VarMap};
use serde::{Deserialize, Serialize};
use vxn_components::Task;

use crate::architecture::{Architecture, Preset};
use crate::heads::PolicyOutput;
use crate::inputs::{EpisodeInputs, ObservationLayout, SegmentInputs, StepInputs, Targets};
use crate::nn::seeded_var_builder;
use crate::perception::PerceptionConfig;
use crate::seq2seq::{Seq2Seq, Seq2SeqConfig, Seq2SeqState};
use crate::vienna::{ModuleTimings, Vienna, ViennaConfig, ViennaState};
use crate::{AgentError, AgentResult};

/// Which network a model is, with its settings (the JSON beside a checkpoint).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "architecture", content = "config", rename_all = "snake_case")]
pub enum ModelConfig {
    Vienna(ViennaConfig),
    Seq2Seq(Seq2SeqConfig),
}

impl ModelConfig {
    /// The network `architecture` at the size of `preset`.
    pub fn preset(architecture: Architecture, preset: Preset) -> Self {
        match architecture {
            Architecture::Vienna => ModelConfig::Vienna(ViennaConfig::preset(preset)),
            Architecture::Seq2Seq => ModelConfig::Seq2Seq(Seq2SeqConfig::preset(preset)),
        }
    }

    /// What the network senses and serves.
    pub fn perception(&self) -> &PerceptionConfig {
        match self {
            ModelConfig::Vienna(config) => &config.perception,
            ModelConfig::Seq2Seq(config) => &config.perception,
        }
    }

    /// Checks the settings.
    pub fn validate(&self) -> AgentResult<()> {
        match self {
            ModelConfig::Vienna(config) => config.validate(),
            ModelConfig::Seq2Seq(config) => config.validate(),
        }
    }

    /// The same network serving `task` only (single-task).
    pub fn single_task(&self, task: Task) -> Self {
        match self {
            ModelConfig::Vienna(config) => ModelConfig::Vienna(config.clone().single_task(task)),
            ModelConfig::Seq2Seq(config) => ModelConfig::Seq2Seq(config.clone().single_task(task)),
        }
    }

    /// Which network this is.
    pub fn architecture(&self) -> Architecture {
        match self {
            ModelConfig::Vienna(_) => Architecture::Vienna,
            ModelConfig::Seq2Seq(_) => Architecture::Seq2Seq,
        }
    }

    /// Parameter counts of the network, without allocating its weights.
    pub fn parameter_counts(&self) -> AgentResult<ParameterCounts> {
        Ok(ParameterCounts::new(
            self.recorded_shapes()?
                .iter()
                .map(|(name, shape)| (name.clone(), shape.elem_count())),
        ))
    }

    /// The name and shape of every variable the network asks for (parameters and batch-norm
    /// running statistics), sorted by name, without allocating its weights: what a checkpoint
    /// of it must hold.
    pub fn variable_shapes(&self) -> AgentResult<Vec<(String, Vec<usize>)>> {
        let mut shapes: Vec<(String, Vec<usize>)> = self
            .recorded_shapes()?
            .into_iter()
            .map(|(name, shape)| (name, shape.dims().to_vec()))
            .collect();
        shapes.sort();
        shapes.dedup();
        Ok(shapes)
    }

    /// Builds the network on a backend that records every variable's name and shape and
    /// allocates nothing.
    fn recorded_shapes(&self) -> AgentResult<Vec<(String, Shape)>> {
        self.validate()?;
        let recorder = ShapeRecorder::default();
        let shapes = recorder.shapes.clone();
        let vb = VarBuilder::from_backend(Box::new(recorder), DType::F32, Device::Cpu);
        build(self, vb)?;
        let shapes = shapes.lock().expect("not poisoned").clone();
        Ok(shapes)
    }
}

/// The built network.
#[derive(Clone, Debug)]
pub enum Network {
    Vienna(Box<Vienna>),
    Seq2Seq(Box<Seq2Seq>),
}

fn build(config: &ModelConfig, vb: VarBuilder) -> AgentResult<Network> {
    Ok(match config {
        ModelConfig::Vienna(config) => Network::Vienna(Box::new(Vienna::new(config, vb)?)),
        ModelConfig::Seq2Seq(config) => Network::Seq2Seq(Box::new(Seq2Seq::new(config, vb)?)),
    })
}

/// The per-slot memory of a network.
#[derive(Clone, Debug)]
pub enum ModelState {
    Vienna(ViennaState),
    Seq2Seq(Seq2SeqState),
}

impl ModelState {
    /// VIENNA's time per module over the steps so far (`None` for Seq2Seq).
    pub fn timings(&self) -> Option<&ModuleTimings> {
        match self {
            ModelState::Vienna(state) => Some(state.timings()),
            ModelState::Seq2Seq(_) => None,
        }
    }

    /// Bytes of every slot's memory (key/value caches, LSTM state, parsed targets).
    pub fn memory_bytes(&self) -> usize {
        match self {
            ModelState::Vienna(state) => state.memory_bytes(),
            ModelState::Seq2Seq(state) => state.memory_bytes(),
        }
    }
}

/// A navigation network with its weights: what a checkpoint holds.
pub struct NavigationModel {
    config: ModelConfig,
    varmap: VarMap,
    network: Network,
    device: Device,
}

impl NavigationModel {
    /// A freshly initialised network; the weights depend only on `config` and `seed`.
    pub fn new(config: ModelConfig, seed: u64, device: &Device) -> AgentResult<Self> {
        config.validate()?;
        let varmap = VarMap::new();
        let network = build(&config, seeded_var_builder(&varmap, seed, device))?;
        Ok(Self {
            config,
            varmap,
            network,
            device: device.clone(),
        })
    }

    /// The settings the network was built from.
    pub fn config(&self) -> &ModelConfig {
        &self.config
    }

    /// The network itself, for module-level access.
    pub fn network(&self) -> &Network {
        &self.network
    }

    /// The device the weights live on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// The sensor layout the network reads.
    pub fn observation_layout(&self) -> &ObservationLayout {
        &self.config.perception().observations
    }

    /// The tasks the network serves.
    pub fn tasks(&self) -> &[Task] {
        &self.config.perception().tasks
    }

    /// Every variable by name (parameters and batch-norm running statistics), sorted.
    pub fn variables(&self) -> Vec<(String, Var)> {
        let mut variables: Vec<(String, Var)> = self
            .varmap
            .data()
            .lock()
            .expect("not poisoned")
            .iter()
            .map(|(name, var)| (name.clone(), var.clone()))
            .collect();
        variables.sort_by(|a, b| a.0.cmp(&b.0));
        variables
    }

    /// The variables an optimiser trains: all but batch-norm running statistics.
    pub fn trainable_variables(&self) -> Vec<(String, Var)> {
        self.variables()
            .into_iter()
            .filter(|(name, _)| !is_buffer(name))
            .collect()
    }

    /// Parameter counts of this network.
    pub fn parameter_counts(&self) -> ParameterCounts {
        ParameterCounts::new(
            self.variables()
                .into_iter()
                .map(|(name, var)| (name, var.elem_count())),
        )
    }

    /// Empty memory for `slots` parallel slots.
    pub fn new_state(&self, slots: usize) -> ModelState {
        match &self.network {
            Network::Vienna(network) => ModelState::Vienna(network.new_state(slots)),
            Network::Seq2Seq(network) => ModelState::Seq2Seq(network.new_state(slots)),
        }
    }

    /// One batched step (see [`Vienna::step`]).
    pub fn step(&self, state: &mut ModelState, inputs: &StepInputs) -> AgentResult<PolicyOutput> {
        match (&self.network, state) {
            (Network::Vienna(network), ModelState::Vienna(state)) => network.step(state, inputs),
            (Network::Seq2Seq(network), ModelState::Seq2Seq(state)) => network.step(state, inputs),
            _ => Err(AgentError::Input(
                "the state belongs to another architecture".into(),
            )),
        }
    }

    /// Whole episodes from their first step: logits `[episodes, steps, 13]` and values
    /// `[episodes, steps]`. Causal: step `t`'s outputs depend on steps `0..=t` only, so shorter
    /// episodes may be padded at the end.
    pub fn forward_episodes(&self, inputs: &EpisodeInputs) -> AgentResult<PolicyOutput> {
        let earlier = vec![None; inputs.tasks.len()];
        self.forward_segments(&SegmentInputs {
            steps: *inputs,
            earlier: &earlier,
        })
    }

    /// Recomputes the memory of `slots` from their episodes' targets and history entries under
    /// the current weights (see [`Vienna::rebuild_memory`]).
    pub fn rebuild_memory(
        &self,
        state: &mut ModelState,
        slots: &[usize],
        targets: &Targets,
        entries: &[Tensor],
    ) -> AgentResult<()> {
        match (&self.network, state) {
            (Network::Vienna(network), ModelState::Vienna(state)) => {
                network.rebuild_memory(state, slots, targets, entries)
            }
            (Network::Seq2Seq(network), ModelState::Seq2Seq(state)) => {
                network.rebuild_memory(state, slots, targets, entries)
            }
            _ => Err(AgentError::Input(
                "the state belongs to another architecture".into(),
            )),
        }
    }

    /// Segments of episodes continuing earlier history entries (see
    /// [`Vienna::forward_segments`]).
    pub fn forward_segments(&self, inputs: &SegmentInputs) -> AgentResult<PolicyOutput> {
        match &self.network {
            Network::Vienna(network) => network.forward_segments(inputs),
            Network::Seq2Seq(network) => network.forward_segments(inputs),
        }
    }
}

/// Batch-norm running statistics are state, not parameters.
pub(crate) fn is_buffer(name: &str) -> bool {
    name.ends_with(".running_mean") || name.ends_with(".running_var")
}

/// Parameter counts by variable name, groupable by name prefix.
#[derive(Clone, Debug, PartialEq)]
pub struct ParameterCounts {
    /// `(variable name, values)`, sorted by name.
    pub variables: Vec<(String, usize)>,
}

impl ParameterCounts {
    fn new(variables: impl IntoIterator<Item = (String, usize)>) -> Self {
        let mut variables: Vec<(String, usize)> = variables.into_iter().collect();
        variables.sort();
        Self { variables }
    }

    /// Parameters, batch-norm running statistics excluded (as PyTorch counts parameters).
    pub fn total(&self) -> usize {
        self.with_prefix("")
    }

    /// Parameters whose names start with `prefix`.
    pub fn with_prefix(&self, prefix: &str) -> usize {
        self.variables
            .iter()
            .filter(|(name, _)| name.starts_with(prefix) && !is_buffer(name))
            .map(|(_, count)| count)
            .sum()
    }

    /// Parameters grouped by the first `depth` dot-separated components of their names, in
    /// name order (depth 1: the paper's modules).
    pub fn grouped(&self, depth: usize) -> Vec<(String, usize)> {
        let mut groups: Vec<(String, usize)> = Vec::new();
        for (name, count) in &self.variables {
            if is_buffer(name) {
                continue;
            }
            let group = name.split('.').take(depth).collect::<Vec<_>>().join(".");
            match groups.last_mut() {
                Some((last, total)) if *last == group => *total += count,
                _ => groups.push((group, *count)),
            }
        }
        groups
    }
}

/// A variable builder backend that records the shapes asked for and hands out zero-cost
/// broadcast zeros, to count parameters without allocating them.
#[derive(Default)]
struct ShapeRecorder {
    shapes: std::sync::Arc<Mutex<Vec<(String, Shape)>>>,
}

impl SimpleBackend for ShapeRecorder {
    fn get(
        &self,
        shape: Shape,
        name: &str,
        _: Init,
        dtype: DType,
        device: &Device,
    ) -> candle_core::Result<Tensor> {
        self.shapes
            .lock()
            .expect("not poisoned")
            .push((name.to_string(), shape.clone()));
        Tensor::zeros((), dtype, device)?.broadcast_as(shape)
    }

    fn get_unchecked(&self, name: &str, _: DType, _: &Device) -> candle_core::Result<Tensor> {
        candle_core::bail!("variable {name} requested without a shape")
    }

    fn contains_tensor(&self, _name: &str) -> bool {
        false
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::inputs::Targets;
    use crate::test_support::tiny_vienna;

    #[test]
    fn counting_without_weights_matches_the_built_model() {
        for config in [
            ModelConfig::Vienna(tiny_vienna()),
            ModelConfig::Seq2Seq(Seq2SeqConfig {
                perception: tiny_vienna().perception,
            }),
        ] {
            let model = NavigationModel::new(config.clone(), 1, &Device::Cpu).unwrap();
            assert_eq!(config.parameter_counts().unwrap(), model.parameter_counts());
        }
    }

    /// The paper's sizes (trainable parameters; the paper's 31 M vs 101 M exclude nothing it
    /// says, see the crate report). Prints the per-module table.
    #[test]
    fn paper_preset_multitask_is_smaller_than_four_single_task_models() {
        let multitask = ModelConfig::Vienna(ViennaConfig::paper());
        let counts = multitask.parameter_counts().unwrap();
        let single_task: Vec<usize> = Task::ALL
            .iter()
            .map(|&task| {
                multitask
                    .single_task(task)
                    .parameter_counts()
                    .unwrap()
                    .total()
            })
            .collect();
        for (name, count) in counts.grouped(1) {
            eprintln!("{name:45} {count:>11}");
        }
        eprintln!(
            "VIENNA paper MT {} vs 4 x ST {}",
            counts.total(),
            single_task.iter().sum::<usize>()
        );
        // The only difference between MT and one ST model is three more tasks' private layers.
        let private_per_task = counts.with_prefix("multitask_planner.private.vln.");
        assert!(private_per_task > 0);
        for single in &single_task {
            assert_eq!(counts.total() - single, 3 * private_per_task);
        }
        assert_eq!(
            counts.with_prefix("intra_modal_encoders.visual.backbone."),
            23_508_032,
            "torchvision's ResNet50 without fc has 23,508,032 parameters"
        );
    }

    /// The paper-sized model builds and runs (slowly: ~15 s in the dev profile).
    #[test]
    fn paper_preset_builds_and_runs_one_step() {
        let started = std::time::Instant::now();
        let model =
            NavigationModel::new(ModelConfig::Vienna(ViennaConfig::paper()), 1, &Device::Cpu)
                .unwrap();
        eprintln!(
            "built {} parameters in {:?}",
            model.parameter_counts().total(),
            started.elapsed()
        );
        let perception = model.config().perception().clone();
        let data = crate::test_support::EpisodeData::random(&perception, &[Task::ImageGoal], 1, 2);
        let started = std::time::Instant::now();
        let output = model.forward_episodes(&data.inputs()).unwrap();
        eprintln!("one step in {:?}: {}", started.elapsed(), output.logits);
        assert_eq!(output.logits.dims(), [1, 1, 13]);
    }

    /// Inference throughput of cpu-small over many slots (`VXN_SLOTS`, default 1024) for
    /// `VXN_STEPS` steps (default 8); run in release:
    /// `cargo test --release -p vxn-agents --lib step_throughput -- --ignored --nocapture`.
    /// Reports the steps after the first (which parses every target).
    #[test]
    #[ignore = "a benchmark"]
    fn cpu_small_step_throughput() {
        let slots: usize = std::env::var("VXN_SLOTS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(1024);
        let steps: usize = std::env::var("VXN_STEPS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(8);
        let config = ViennaConfig::cpu_small();
        let model =
            NavigationModel::new(ModelConfig::Vienna(config.clone()), 1, &Device::Cpu).unwrap();
        let tasks: Vec<Task> = (0..slots).map(|slot| Task::ALL[slot % 4]).collect();
        let data = crate::test_support::EpisodeData::random(&config.perception, &tasks, 1, 3);
        let observations = data.step_observations(0);
        let slot_ids: Vec<usize> = (0..slots).collect();
        let mut state = model.new_state(slots);
        let no_targets = Targets::default();
        let actions = Tensor::new(vec![3u32; slots].as_slice(), &Device::Cpu).unwrap();
        let mut step_time = std::time::Duration::ZERO;
        for step in 0..steps {
            let starts = vec![step == 0; slots];
            let started = std::time::Instant::now();
            model
                .step(
                    &mut state,
                    &StepInputs {
                        slots: &slot_ids,
                        tasks: &tasks,
                        episode_starts: &starts,
                        observations: &observations,
                        previous_actions: &actions,
                        targets: if step == 0 {
                            &data.targets
                        } else {
                            &no_targets
                        },
                    },
                )
                .unwrap();
            if step > 0 {
                step_time += started.elapsed();
            }
            if step == 0
                && let ModelState::Vienna(state) = &mut state
            {
                eprintln!("first step (with target parsing) {:?}", started.elapsed());
                state.reset_timings();
            }
        }
        let per_step = step_time / (steps as u32 - 1);
        eprintln!(
            "{slots} slots: {per_step:?} per step, {:.0} agent-steps/s",
            slots as f64 / per_step.as_secs_f64()
        );
        if let ModelState::Vienna(state) = &state {
            let timings = state.timings();
            for (part, time) in timings.parts() {
                eprintln!("  {part:28} {:?}", time / timings.steps as u32);
            }
            eprintln!("  cache memory {} MiB", state.memory_bytes() >> 20);
        }
    }
}
