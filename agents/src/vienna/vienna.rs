use std::time::{Duration, Instant};

use candle_core::{Device, Result, Tensor};
use candle_nn::VarBuilder;
use rayon::prelude::*;
use vxn_components::Task;

use super::episodic_history_encoder::EpisodicHistoryEncoder;
use super::multisensory_integration::MultisensoryIntegration;
use super::multitask_planner::MultitaskPlanner;
use super::navigation_token::NavigationToken;
use super::target_guided_cross_modal_encoder::TargetGuidedCrossModalEncoder;
use super::target_parser::TargetParser;
use super::vienna_config::ViennaConfig;
use crate::heads::{ActionHead, PolicyOutput, ValueHead};
use crate::inputs::{
    JoinedHistory, SegmentInputs, StepInputs, Targets, check_episode_inputs, check_step_inputs,
    every_step,
};
use crate::nn::{KeyValueCache, attend};
use crate::perception::IntraModalEncoders;
use crate::{AgentError, AgentResult};

/// VIENNA (§4): the episodic encoder (intra-modal encoders, target-guided cross-modal encoder,
/// multisensory integration, navigation tokens, episodic history encoder), the target parser
/// and the multitask planner, with the action and value heads. VarBuilder names are the field
/// names.
#[derive(Clone, Debug)]
pub struct Vienna {
    config: ViennaConfig,
    pub intra_modal_encoders: IntraModalEncoders,
    pub target_guided_cross_modal_encoder: TargetGuidedCrossModalEncoder,
    pub multisensory_integration: MultisensoryIntegration,
    pub navigation_token: NavigationToken,
    pub episodic_history_encoder: EpisodicHistoryEncoder,
    pub target_parser: TargetParser,
    pub multitask_planner: MultitaskPlanner,
    pub action_head: ActionHead,
    pub value_head: ValueHead,
}

impl Vienna {
    /// The model of a validated `config`.
    pub fn new(config: &ViennaConfig, vb: VarBuilder) -> Result<Self> {
        let perception = &config.perception;
        let d = perception.hidden_size;
        let modalities = perception.modalities.count();
        Ok(Self {
            config: config.clone(),
            intra_modal_encoders: IntraModalEncoders::new(
                perception,
                vb.pp("intra_modal_encoders"),
            )?,
            target_guided_cross_modal_encoder: TargetGuidedCrossModalEncoder::new(
                d,
                perception.modalities,
                vb.pp("target_guided_cross_modal_encoder"),
            )?,
            multisensory_integration: MultisensoryIntegration::new(
                config,
                vb.pp("multisensory_integration"),
            )?,
            navigation_token: NavigationToken::new(d, modalities, vb.pp("navigation_token"))?,
            episodic_history_encoder: EpisodicHistoryEncoder::new(
                config,
                vb.pp("episodic_history_encoder"),
            )?,
            target_parser: TargetParser::new(config, vb.pp("target_parser"))?,
            multitask_planner: MultitaskPlanner::new(config, vb.pp("multitask_planner"))?,
            action_head: ActionHead::new(d, modalities, vb.pp("action_head"))?,
            value_head: ValueHead::new(d, vb.pp("value_head"))?,
        })
    }

    /// The configuration the model was built from.
    pub fn config(&self) -> &ViennaConfig {
        &self.config
    }

    /// Segments of episodes, as PPO updates need them: each segment's own steps are encoded
    /// with gradients, its earlier navigation tokens (`inputs.earlier`) join them as constants
    /// before the episodic history encoder, and the outputs are the segment's own steps':
    /// logits `[segments, steps, 13]`, values `[segments, steps]`. With the tokens the step
    /// path made, this equals [`Self::step`] at the same steps.
    pub fn forward_segments(&self, inputs: &SegmentInputs) -> AgentResult<PolicyOutput> {
        let own = &inputs.steps;
        let (segments, steps) = check_episode_inputs(own)?;
        let rows = segments * steps;
        let d = self.config.perception.hidden_size;
        let features = self.intra_modal_encoders.forward(own.observations, rows)?;
        let embedding = self
            .target_parser
            .embed_targets(own.targets, &self.intra_modal_encoders)?;
        let normalised_targets = self.target_parser.normalise_targets(&embedding.tokens)?;
        let target_mean = every_step(&embedding.mean, steps)?;
        let attended = self
            .target_guided_cross_modal_encoder
            .forward(&target_mean, &features)?;
        let observation = self.multisensory_integration.forward(&attended)?;
        let earlier_counts: Vec<usize> = inputs
            .earlier
            .iter()
            .map(|entries| entries.as_ref().map_or(Ok(0), |entries| entries.dim(0)))
            .collect::<Result<_>>()?;
        let step_numbers: Vec<usize> = earlier_counts
            .iter()
            .flat_map(|&first| first..first + steps)
            .collect();
        let tokens = self
            .navigation_token
            .forward(
                &observation,
                &own.previous_actions.flatten_all()?,
                &step_numbers,
            )?
            .reshape((segments, steps, d))?;
        let joined = JoinedHistory::new(inputs.earlier, &tokens)?;
        let length = joined.sequences.dim(1)?;
        let history = self.episodic_history_encoder.forward(&joined.sequences)?;
        let history_mean = running_average(length, history.device())?.broadcast_matmul(&history)?;
        let queries = self
            .target_parser
            .forward(&history_mean, &normalised_targets)?;
        let context = self
            .multitask_planner
            .forward(&queries, &history, own.tasks)?;
        let context_mean = joined.own(&context.mean(2)?)?;
        let logits = self.action_head.forward(&context_mean, &features)?;
        let values = self.value_head.forward(&context_mean)?;
        Ok(PolicyOutput {
            logits: logits.reshape((segments, steps, ()))?,
            values: values.reshape((segments, steps))?,
            history_entries: tokens,
        })
    }

    /// Empty memory for `slots` parallel slots.
    pub fn new_state(&self, slots: usize) -> ViennaState {
        ViennaState {
            slots: (0..slots).map(|_| SlotMemory::default()).collect(),
            timings: ModuleTimings::default(),
        }
    }

    /// One step for the rows of `inputs`, each continuing (or, at an episode start, beginning)
    /// its slot's episode in `state`: logits `[rows, 13]` and values `[rows]`, equal to
    /// [`Self::forward_segments`] at the same steps.
    pub fn step(&self, state: &mut ViennaState, inputs: &StepInputs) -> AgentResult<PolicyOutput> {
        let rows = check_step_inputs(inputs, state.slots.len())?;
        let d = self.config.perception.hidden_size;
        let mut timings = ModuleTimings::default();
        let mut clock = Instant::now();
        self.start_episodes(state, inputs)?;
        timings.target_parsing += lap(&mut clock);
        let mut memories = state.rows_mut(inputs.slots);
        for (row, memory) in memories.iter().enumerate() {
            if memory.task != Some(inputs.tasks[row]) {
                return Err(AgentError::Input(format!(
                    "slot {} continues no {} episode; flag its first step as an episode start",
                    inputs.slots[row],
                    inputs.tasks[row].name()
                )));
            }
        }
        let device = self.device();
        let features = self
            .intra_modal_encoders
            .forward(inputs.observations, rows)?;
        timings.intra_modal_encoders += lap(&mut clock);
        let target_mean = gather_rows(&memories, |memory| &memory.target_mean, d, &device)?;
        let attended = self
            .target_guided_cross_modal_encoder
            .forward(&target_mean, &features)?;
        let observation = self.multisensory_integration.forward_inference(&attended)?;
        let step_numbers: Vec<usize> = memories.iter().map(|memory| memory.steps).collect();
        let tokens =
            self.navigation_token
                .forward(&observation, inputs.previous_actions, &step_numbers)?;
        timings.fusion += lap(&mut clock);
        let history = self.encode_history_step(&mut memories, &tokens)?;
        let history_mean: Vec<f32> = memories
            .iter()
            .flat_map(|memory| {
                let count = (memory.steps + 1) as f32;
                memory.history_sum.iter().map(move |sum| sum / count)
            })
            .collect();
        let history_mean = Tensor::from_vec(history_mean, (rows, d), &device)?;
        timings.episodic_history_encoder += lap(&mut clock);
        let queries = self.query_targets(&memories, &history_mean)?;
        timings.target_parsing += lap(&mut clock);
        let mut planner_caches: Vec<&mut [KeyValueCache]> = memories
            .iter_mut()
            .map(|memory| memory.planner_caches.as_mut_slice())
            .collect();
        let context = self.multitask_planner.forward_cached(
            &queries,
            &history,
            inputs.tasks,
            &mut planner_caches,
        )?;
        timings.multitask_planner += lap(&mut clock);
        let context_mean = context.mean(1)?;
        let logits = self.action_head.forward(&context_mean, &features)?;
        let values = self.value_head.forward(&context_mean)?;
        for memory in &mut memories {
            memory.steps += 1;
        }
        timings.heads += lap(&mut clock);
        timings.steps = 1;
        state.timings.add(&timings);
        Ok(PolicyOutput {
            logits,
            values,
            history_entries: tokens,
        })
    }

    /// Recomputes the memory of `slots` (each continuing its episode) from the episode's target
    /// (`targets`, one per slot in order) and the navigation tokens of its steps so far,
    /// `tokens[i]` `[steps, d]`, under the current weights: the memory the step path would hold
    /// had these weights parsed the target and made every step. A training run does this after
    /// each update, so that the next rollout acts with the memory its own update replays
    /// ([`Self::forward_segments`] over the same tokens).
    pub fn rebuild_memory(
        &self,
        state: &mut ViennaState,
        slots: &[usize],
        targets: &Targets,
        tokens: &[Tensor],
    ) -> AgentResult<()> {
        if targets.tasks.len() != slots.len() || tokens.len() != slots.len() {
            return Err(AgentError::Input(format!(
                "{} slots, {} targets and {} token sequences to rebuild",
                slots.len(),
                targets.tasks.len(),
                tokens.len()
            )));
        }
        let lengths: Vec<usize> = tokens
            .iter()
            .map(|tokens| tokens.dim(0))
            .collect::<Result<_>>()?;
        let d = self.config.perception.hidden_size;
        let embedding = self
            .target_parser
            .embed_targets(targets, &self.intra_modal_encoders)?;
        let normalised = self
            .target_parser
            .normalise_targets(&embedding.tokens)?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let means = embedding.mean.flatten_all()?.to_vec1::<f32>()?;
        let per_slot = normalised.len() / slots.len().max(1);
        for (index, &slot) in slots.iter().enumerate() {
            let memory = state
                .slots
                .get_mut(slot)
                .ok_or_else(|| AgentError::Input(format!("slot {slot} is out of range")))?;
            memory.reset(
                targets.tasks[index],
                &means[index * d..(index + 1) * d],
                &normalised[index * per_slot..(index + 1) * per_slot],
                self.episodic_history_encoder.depth(),
                self.multitask_planner.depth(),
            );
        }
        let longest = lengths.iter().copied().max().unwrap_or(0);
        for step in 0..longest {
            let rows: Vec<usize> = (0..slots.len())
                .filter(|&row| lengths[row] > step)
                .collect();
            let step_tokens = Tensor::stack(
                &rows
                    .iter()
                    .map(|&row| tokens[row].get(step))
                    .collect::<Result<Vec<_>>>()?,
                0,
            )?;
            let row_slots: Vec<usize> = rows.iter().map(|&row| slots[row]).collect();
            let mut memories = state.rows_mut(&row_slots);
            let tasks: Vec<Task> = memories
                .iter()
                .map(|memory| memory.task.unwrap_or(Task::ImageGoal))
                .collect();
            let history = self.encode_history_step(&mut memories, &step_tokens)?;
            let mut planner_caches: Vec<&mut [KeyValueCache]> = memories
                .iter_mut()
                .map(|memory| memory.planner_caches.as_mut_slice())
                .collect();
            self.multitask_planner
                .extend_memory(&history, &tasks, &mut planner_caches)?;
            for memory in &mut memories {
                memory.steps += 1;
            }
        }
        Ok(())
    }

    /// One step of the episodic history encoder for each row's newest navigation token
    /// (`tokens` `[rows, d]`): extends the row's key/value caches and adds the output to its
    /// running history sum. Returns the output `[rows, d]`.
    fn encode_history_step(
        &self,
        memories: &mut [&mut SlotMemory],
        tokens: &Tensor,
    ) -> Result<Tensor> {
        let mut history_caches: Vec<&mut [KeyValueCache]> = memories
            .iter_mut()
            .map(|memory| memory.history_caches.as_mut_slice())
            .collect();
        let history = self
            .episodic_history_encoder
            .forward_cached(tokens, &mut history_caches)?;
        let d = history.dim(1)?;
        let newest = history.flatten_all()?.to_vec1::<f32>()?;
        for (memory, token) in memories.iter_mut().zip(newest.chunks_exact(d)) {
            for (sum, value) in memory.history_sum.iter_mut().zip(token) {
                *sum += value;
            }
        }
        Ok(history)
    }

    fn device(&self) -> Device {
        self.target_parser
            .description()
            .task_embeddings()
            .device()
            .clone()
    }

    /// Resets the memory of the rows flagged as episode starts and stores their parsed targets.
    fn start_episodes(&self, state: &mut ViennaState, inputs: &StepInputs) -> AgentResult<()> {
        let starting: Vec<usize> = (0..inputs.slots.len())
            .filter(|&row| inputs.episode_starts[row])
            .collect();
        if starting.is_empty() {
            return Ok(());
        }
        let embedding = self
            .target_parser
            .embed_targets(inputs.targets, &self.intra_modal_encoders)?;
        let normalised = self
            .target_parser
            .normalise_targets(&embedding.tokens)?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let means = embedding.mean.flatten_all()?.to_vec1::<f32>()?;
        let d = self.config.perception.hidden_size;
        let per_slot = normalised.len() / starting.len();
        for (index, &row) in starting.iter().enumerate() {
            let memory = &mut state.slots[inputs.slots[row]];
            memory.reset(
                inputs.tasks[row],
                &means[index * d..(index + 1) * d],
                &normalised[index * per_slot..(index + 1) * per_slot],
                self.episodic_history_encoder.depth(),
                self.multitask_planner.depth(),
            );
        }
        Ok(())
    }

    /// `Q_t` `[rows, N, d]`: each row's heads attend over its slot's normalised `G`.
    fn query_targets(
        &self,
        memories: &[&mut SlotMemory],
        history_mean: &Tensor,
    ) -> AgentResult<Tensor> {
        let (rows, d) = history_mean.dims2()?;
        let count = self.target_parser.query_count();
        let queries = self
            .target_parser
            .key_space_queries(history_mean)?
            .flatten_all()?
            .to_vec1::<f32>()?;
        let mut attended = vec![0.0f32; queries.len()];
        attended
            .par_chunks_mut(count * d)
            .zip(queries.par_chunks(count * d))
            .zip(memories.par_iter())
            .for_each(|((output, queries), memory)| {
                let targets = &memory.normalised_targets;
                attend(queries, targets, targets, d, 1, output);
            });
        let attended = Tensor::from_vec(attended, (rows, count, d), history_mean.device())?;
        Ok(self.target_parser.finish(history_mean, &attended)?)
    }
}

/// `[steps, steps]` with `1/(t+1)` at `(t, j ≤ t)`: multiplies a sequence into its running
/// averages `avg(ẽ_{1:t})`.
fn running_average(steps: usize, device: &Device) -> Result<Tensor> {
    let values: Vec<f32> = (0..steps)
        .flat_map(|t| (0..steps).map(move |j| if j <= t { 1.0 / (t + 1) as f32 } else { 0.0 }))
        .collect();
    Tensor::from_vec(values, (steps, steps), device)
}

/// Stacks one `width`-value vector per row into `[rows, width]`.
fn gather_rows(
    memories: &[&mut SlotMemory],
    field: impl Fn(&SlotMemory) -> &Vec<f32>,
    width: usize,
    device: &Device,
) -> Result<Tensor> {
    let values: Vec<f32> = memories
        .iter()
        .flat_map(|memory| field(memory).iter().copied())
        .collect();
    Tensor::from_vec(values, (memories.len(), width), device)
}

/// The time since `clock`, restarting it.
fn lap(clock: &mut Instant) -> Duration {
    let now = Instant::now();
    let elapsed = now - *clock;
    *clock = now;
    elapsed
}

/// Wall-clock time spent in each part of [`Vienna::step`], summed over steps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ModuleTimings {
    /// Steps measured.
    pub steps: u64,
    /// `f_Img`, `f_Dep`, `f_Aud` on the panoramas.
    pub intra_modal_encoders: Duration,
    /// The target-guided cross-modal encoder, multisensory integration and navigation tokens.
    pub fusion: Duration,
    /// `f_Ehe` with its caches.
    pub episodic_history_encoder: Duration,
    /// Building `G` at episode starts and the target queries `Q_t`.
    pub target_parsing: Duration,
    /// `f_Mtp` with its caches.
    pub multitask_planner: Duration,
    /// The action and value heads.
    pub heads: Duration,
}

impl ModuleTimings {
    /// Adds `other`'s times and steps.
    pub fn add(&mut self, other: &ModuleTimings) {
        self.steps += other.steps;
        self.intra_modal_encoders += other.intra_modal_encoders;
        self.fusion += other.fusion;
        self.episodic_history_encoder += other.episodic_history_encoder;
        self.target_parsing += other.target_parsing;
        self.multitask_planner += other.multitask_planner;
        self.heads += other.heads;
    }

    /// `(part, time)` pairs in pipeline order, for reports.
    pub fn parts(&self) -> [(&'static str, Duration); 6] {
        [
            ("intra_modal_encoders", self.intra_modal_encoders),
            ("fusion", self.fusion),
            ("episodic_history_encoder", self.episodic_history_encoder),
            ("target_parsing", self.target_parsing),
            ("multitask_planner", self.multitask_planner),
            ("heads", self.heads),
        ]
    }
}

/// VIENNA's memory of every slot's episode so far.
#[derive(Clone, Debug)]
pub struct ViennaState {
    slots: Vec<SlotMemory>,
    timings: ModuleTimings,
}

impl ViennaState {
    /// Time spent per module in the steps so far.
    pub fn timings(&self) -> &ModuleTimings {
        &self.timings
    }

    /// Forgets the timings.
    pub fn reset_timings(&mut self) {
        self.timings = ModuleTimings::default();
    }

    /// Slots the state holds.
    pub fn slot_count(&self) -> usize {
        self.slots.len()
    }

    /// Steps taken so far in `slot`'s episode.
    pub fn steps(&self, slot: usize) -> usize {
        self.slots[slot].steps
    }

    /// Bytes of cached keys, values and targets, for memory reports.
    pub fn memory_bytes(&self) -> usize {
        self.slots.iter().map(SlotMemory::bytes).sum()
    }

    /// The memories of `slots` (distinct, checked by the caller), in that order.
    fn rows_mut(&mut self, slots: &[usize]) -> Vec<&mut SlotMemory> {
        let mut by_slot: Vec<Option<&mut SlotMemory>> = self.slots.iter_mut().map(Some).collect();
        // `check_step_inputs` has refused repeated and out-of-range slots, so every slot's
        // memory is still there to take.
        slots
            .iter()
            .map(|&slot| by_slot[slot].take().expect("slots are distinct"))
            .collect()
    }
}

/// One slot's episode memory: its task, step count, parsed target, running history sum and
/// the key/value caches of every history block and planner layer.
#[derive(Clone, Debug, Default)]
struct SlotMemory {
    task: Option<Task>,
    steps: usize,
    /// `g`, `[d]`.
    target_mean: Vec<f32>,
    /// Layer-normalised `G`, `[M, d]`.
    normalised_targets: Vec<f32>,
    /// `Σ ẽ_{1:t}`, `[d]`.
    history_sum: Vec<f32>,
    history_caches: Vec<KeyValueCache>,
    planner_caches: Vec<KeyValueCache>,
}

impl SlotMemory {
    fn reset(
        &mut self,
        task: Task,
        target_mean: &[f32],
        normalised_targets: &[f32],
        history_depth: usize,
        planner_depth: usize,
    ) {
        self.task = Some(task);
        self.steps = 0;
        self.target_mean = target_mean.to_vec();
        self.normalised_targets = normalised_targets.to_vec();
        self.history_sum = vec![0.0; target_mean.len()];
        self.history_caches
            .resize_with(history_depth, KeyValueCache::default);
        self.planner_caches
            .resize_with(planner_depth, KeyValueCache::default);
        for cache in self
            .history_caches
            .iter_mut()
            .chain(&mut self.planner_caches)
        {
            cache.clear();
        }
    }

    fn bytes(&self) -> usize {
        let vectors = self.target_mean.capacity()
            + self.normalised_targets.capacity()
            + self.history_sum.capacity();
        vectors * std::mem::size_of::<f32>()
            + self
                .history_caches
                .iter()
                .chain(&self.planner_caches)
                .map(KeyValueCache::bytes)
                .sum::<usize>()
    }
}
