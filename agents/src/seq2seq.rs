//! The Seq2Seq baseline of VLN-CE: an LSTM planner over concatenated observation features, the
//! target embedding and the previous action.

use candle_core::{D, Device, Result, Tensor};
use candle_nn::rnn::{LSTMConfig, LSTMState};
use candle_nn::{Embedding, LSTM, Linear, Module, RNN, VarBuilder, embedding, linear};
use serde::{Deserialize, Serialize};
use vxn_components::{ACTION_COUNT, SUB_VIEW_COUNT, Task};

use crate::architecture::Preset;
use crate::heads::{ActionHead, PolicyOutput, ValueHead};
use crate::inputs::{
    JoinedHistory, SegmentInputs, StepInputs, Targets, check_episode_inputs, check_step_inputs,
    every_step,
};
use crate::perception::{
    IntraModalEncoders, PerceptionConfig, SensorFeatures, TargetEmbeddingEncoder,
};
use crate::{AgentError, AgentResult};

/// The Seq2Seq baseline's settings: its perception (the same encoders as VIENNA); the LSTM has
/// `hidden_size` units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Seq2SeqConfig {
    pub perception: PerceptionConfig,
}

impl Seq2SeqConfig {
    /// The baseline of `preset`: its perception ([`PerceptionConfig::preset`]).
    pub fn preset(preset: Preset) -> Self {
        Self {
            perception: PerceptionConfig::preset(preset),
        }
    }

    /// The same model serving `task` only.
    pub fn single_task(mut self, task: Task) -> Self {
        self.perception.tasks = vec![task];
        self
    }

    /// Checks that the numbers fit together and the encoders fit the inputs.
    pub fn validate(&self) -> AgentResult<()> {
        self.perception.validate()
    }
}

/// Seq2Seq (VLN-CE): per step, the sub-view features of every modality flattened and projected
/// to `d`, the target embedding `g = avg(G)` and the previous action's embedding feed an LSTM
/// whose state scores the actions as VIENNA's action head does.
#[derive(Clone, Debug)]
pub struct Seq2Seq {
    config: Seq2SeqConfig,
    pub intra_modal_encoders: IntraModalEncoders,
    /// Builds `G` and `g`; named after the paper's "target description".
    pub target_description: TargetEmbeddingEncoder,
    pub observation_projection: Linear,
    pub action_embedding: Embedding,
    pub planner: LSTM,
    pub action_head: ActionHead,
    pub value_head: ValueHead,
}

impl Seq2Seq {
    /// The model of a validated `config`.
    pub fn new(config: &Seq2SeqConfig, vb: VarBuilder) -> Result<Self> {
        let perception = &config.perception;
        let d = perception.hidden_size;
        let modalities = perception.modalities.count();
        Ok(Self {
            config: config.clone(),
            intra_modal_encoders: IntraModalEncoders::new(
                perception,
                vb.pp("intra_modal_encoders"),
            )?,
            target_description: TargetEmbeddingEncoder::new(
                perception,
                vb.pp("target_description"),
            )?,
            observation_projection: linear(
                modalities * SUB_VIEW_COUNT * d,
                d,
                vb.pp("observation_projection"),
            )?,
            action_embedding: embedding(ACTION_COUNT + 1, d, vb.pp("action_embedding"))?,
            planner: LSTM::new(3 * d, d, LSTMConfig::default(), vb.pp("planner"))?,
            action_head: ActionHead::new(d, modalities, vb.pp("action_head"))?,
            value_head: ValueHead::new(d, vb.pp("value_head"))?,
        })
    }

    /// The configuration the model was built from.
    pub fn config(&self) -> &Seq2SeqConfig {
        &self.config
    }

    /// The LSTM input `[rows, 3d]` of one step per row.
    fn planner_input(
        &self,
        features: &SensorFeatures,
        target_mean: &Tensor,
        previous_actions: &Tensor,
    ) -> Result<Tensor> {
        let observation = Tensor::cat(&features.streams(), 2)?.flatten_from(1)?;
        let observation = self.observation_projection.forward(&observation)?.relu()?;
        let action = self.action_embedding.forward(previous_actions)?;
        Tensor::cat(&[observation, target_mean.clone(), action], D::Minus1)
    }

    /// Segments of episodes: each segment's own steps are encoded with gradients, its earlier
    /// LSTM inputs (`inputs.earlier`) run through the LSTM first as constants, and the outputs
    /// are the segment's own steps': logits `[segments, steps, 13]`, values
    /// `[segments, steps]`. With the entries the step path made, this equals [`Self::step`].
    pub fn forward_segments(&self, inputs: &SegmentInputs) -> AgentResult<PolicyOutput> {
        let own = &inputs.steps;
        let (segments, steps) = check_episode_inputs(own)?;
        let rows = segments * steps;
        let d = self.config.perception.hidden_size;
        let features = self.intra_modal_encoders.forward(own.observations, rows)?;
        let embedding = self
            .target_description
            .forward(own.targets, &self.intra_modal_encoders)?;
        let target_mean = every_step(&embedding.mean, steps)?;
        let input = self
            .planner_input(
                &features,
                &target_mean,
                &own.previous_actions.flatten_all()?,
            )?
            .reshape((segments, steps, 3 * d))?;
        let joined = JoinedHistory::new(inputs.earlier, &input)?;
        let states = self.planner.seq(&joined.sequences)?;
        let hidden: Vec<Tensor> = states.iter().map(|state| state.h().clone()).collect();
        let hidden = joined.own(&Tensor::stack(&hidden, 1)?)?;
        let logits = self.action_head.forward(&hidden, &features)?;
        let values = self.value_head.forward(&hidden)?;
        Ok(PolicyOutput {
            logits: logits.reshape((segments, steps, ()))?,
            values: values.reshape((segments, steps))?,
            history_entries: input,
        })
    }

    /// Empty memory for `slots` parallel slots.
    pub fn new_state(&self, slots: usize) -> Seq2SeqState {
        let d = self.config.perception.hidden_size;
        Seq2SeqState {
            slots: vec![Seq2SeqMemory::default(); slots],
            width: d,
        }
    }

    /// One step for the rows of `inputs`: logits `[rows, 13]`, values `[rows]`, equal to
    /// [`Self::forward_segments`] at the same steps.
    pub fn step(&self, state: &mut Seq2SeqState, inputs: &StepInputs) -> AgentResult<PolicyOutput> {
        let rows = check_step_inputs(inputs, state.slots.len())?;
        let d = state.width;
        let starting: Vec<usize> = (0..rows)
            .filter(|&row| inputs.episode_starts[row])
            .collect();
        if !starting.is_empty() {
            let embedding = self
                .target_description
                .forward(inputs.targets, &self.intra_modal_encoders)?;
            let means = embedding.mean.flatten_all()?.to_vec1::<f32>()?;
            for (index, &row) in starting.iter().enumerate() {
                state.slots[inputs.slots[row]] = Seq2SeqMemory {
                    task: Some(inputs.tasks[row]),
                    target_mean: means[index * d..(index + 1) * d].to_vec(),
                    hidden: vec![0.0; d],
                    cell: vec![0.0; d],
                };
            }
        }
        let mut target_mean = Vec::with_capacity(rows * d);
        let mut hidden = Vec::with_capacity(rows * d);
        let mut cell = Vec::with_capacity(rows * d);
        for (row, &slot) in inputs.slots.iter().enumerate() {
            let memory = &state.slots[slot];
            if memory.task != Some(inputs.tasks[row]) {
                return Err(AgentError::Input(format!(
                    "slot {slot} continues no {} episode; flag its first step as an episode start",
                    inputs.tasks[row].name()
                )));
            }
            target_mean.extend_from_slice(&memory.target_mean);
            hidden.extend_from_slice(&memory.hidden);
            cell.extend_from_slice(&memory.cell);
        }
        let device = self.device();
        let features = self
            .intra_modal_encoders
            .forward(inputs.observations, rows)?;
        let target_mean = Tensor::from_vec(target_mean, (rows, d), &device)?;
        let input = self.planner_input(&features, &target_mean, inputs.previous_actions)?;
        let previous = LSTMState::new(
            Tensor::from_vec(hidden, (rows, d), &device)?,
            Tensor::from_vec(cell, (rows, d), &device)?,
        );
        let next = self.planner.step(&input, &previous)?;
        let hidden = next.h().flatten_all()?.to_vec1::<f32>()?;
        let cell = next.c().flatten_all()?.to_vec1::<f32>()?;
        for (row, &slot) in inputs.slots.iter().enumerate() {
            let memory = &mut state.slots[slot];
            memory
                .hidden
                .copy_from_slice(&hidden[row * d..(row + 1) * d]);
            memory.cell.copy_from_slice(&cell[row * d..(row + 1) * d]);
        }
        let logits = self.action_head.forward(next.h(), &features)?;
        let values = self.value_head.forward(next.h())?;
        Ok(PolicyOutput {
            logits,
            values,
            history_entries: input,
        })
    }

    /// Recomputes the memory of `slots` (each continuing its episode) from the episode's target
    /// (`targets`, one per slot in order) and the LSTM inputs of its steps so far, `entries[i]`
    /// `[steps, 3d]`, under the current weights (see
    /// [`crate::vienna::Vienna::rebuild_memory`]).
    pub fn rebuild_memory(
        &self,
        state: &mut Seq2SeqState,
        slots: &[usize],
        targets: &Targets,
        entries: &[Tensor],
    ) -> AgentResult<()> {
        if targets.tasks.len() != slots.len() || entries.len() != slots.len() {
            return Err(AgentError::Input(format!(
                "{} slots, {} targets and {} entry sequences to rebuild",
                slots.len(),
                targets.tasks.len(),
                entries.len()
            )));
        }
        let d = state.width;
        let embedding = self
            .target_description
            .forward(targets, &self.intra_modal_encoders)?;
        let means = embedding.mean.flatten_all()?.to_vec1::<f32>()?;
        for (index, (&slot, entries)) in slots.iter().zip(entries).enumerate() {
            let states = self.planner.seq(&entries.unsqueeze(0)?)?;
            let (hidden, cell) = match states.last() {
                Some(last) => (
                    last.h().flatten_all()?.to_vec1::<f32>()?,
                    last.c().flatten_all()?.to_vec1::<f32>()?,
                ),
                None => (vec![0.0; d], vec![0.0; d]),
            };
            let memory = state
                .slots
                .get_mut(slot)
                .ok_or_else(|| AgentError::Input(format!("slot {slot} is out of range")))?;
            *memory = Seq2SeqMemory {
                task: Some(targets.tasks[index]),
                target_mean: means[index * d..(index + 1) * d].to_vec(),
                hidden,
                cell,
            };
        }
        Ok(())
    }

    fn device(&self) -> Device {
        self.target_description.task_embeddings().device().clone()
    }
}

/// Seq2Seq's memory of every slot: the LSTM state and the episode's target embedding.
#[derive(Clone, Debug)]
pub struct Seq2SeqState {
    slots: Vec<Seq2SeqMemory>,
    width: usize,
}

impl Seq2SeqState {
    /// Slots the state holds.
    pub fn slot_count(&self) -> usize {
        self.slots.len()
    }

    /// Bytes of every slot's target and LSTM state, for memory reports.
    pub fn memory_bytes(&self) -> usize {
        let values: usize = self
            .slots
            .iter()
            .map(|memory| {
                memory.target_mean.capacity() + memory.hidden.capacity() + memory.cell.capacity()
            })
            .sum();
        values * std::mem::size_of::<f32>()
    }
}

#[derive(Clone, Debug, Default)]
struct Seq2SeqMemory {
    task: Option<Task>,
    target_mean: Vec<f32>,
    hidden: Vec<f32>,
    cell: Vec<f32>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::{
        EpisodeData, check_segments_continue_steps, max_difference, step_by_step, tiny_perception,
    };
    use crate::{ModelConfig, NavigationModel};

    fn model(perception: PerceptionConfig) -> NavigationModel {
        NavigationModel::new(
            ModelConfig::Seq2Seq(Seq2SeqConfig { perception }),
            41,
            &candle_core::Device::Cpu,
        )
        .unwrap()
    }

    #[test]
    fn steps_equal_the_full_sequence_for_mixed_tasks() {
        let perception = tiny_perception();
        let model = model(perception.clone());
        let tasks = [
            Task::Vln,
            Task::ObjectGoal,
            Task::ImageGoal,
            Task::AudioGoal,
            Task::Vln,
        ];
        let data = EpisodeData::random(&perception, &tasks, 12, 42);
        let full = model.forward_episodes(&data.inputs()).unwrap();
        assert_eq!(full.logits.dims(), [5, 12, 13]);
        assert_eq!(full.values.dims(), [5, 12]);
        let (logits, values) = step_by_step(&model, &data);
        assert!(max_difference(&full.logits, &logits) <= 1e-4);
        assert!(max_difference(&full.values, &values) <= 1e-4);
        let stop = full.logits.narrow(2, 12, 1).unwrap();
        assert_eq!(max_difference(&stop, &stop.zeros_like().unwrap()), 0.0);
        check_segments_continue_steps(&model, &data, &[4, 0, 7, 2, 9]);
    }

    #[test]
    fn a_single_task_baseline_serves_its_task_only() {
        let mut perception = tiny_perception();
        perception.tasks = vec![Task::AudioGoal];
        perception.modalities.rgb = false;
        let model = model(perception.clone());
        let data = EpisodeData::random(&perception, &[Task::AudioGoal], 3, 43);
        assert!(model.forward_episodes(&data.inputs()).is_ok());
        let other = EpisodeData::random(&perception, &[Task::ObjectGoal], 3, 44);
        assert!(model.forward_episodes(&other.inputs()).is_err());
    }
}
