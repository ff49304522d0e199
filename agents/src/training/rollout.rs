use candle_core::{Device, Tensor};
use vxn_components::Task;

use super::advantages::StepEnd;
use crate::AgentResult;
use crate::inputs::{ObservationLayout, Observations, Target, Targets};

/// What a learner recorded for its rows in one step: the inputs the model read (observations of
/// the modalities it reads, previous actions), what it did (the executed action,
/// its log-probability and the value under the acting parameters, the oracle's action when
/// imitating) and, once the engine has stepped, the reward and how the step ended.
#[derive(Clone, Debug, Default)]
pub(crate) struct RecordedStep {
    pub previous_actions: Vec<u32>,
    pub actions: Vec<u32>,
    pub log_probs: Vec<f32>,
    pub values: Vec<f32>,
    pub oracle_actions: Vec<u32>,
    pub rewards: Vec<f32>,
    pub ends: Vec<StepEnd>,
    /// `[rows, 12, H, W, 3]`, empty when the model reads no RGB.
    pub rgb: Vec<u8>,
    /// `[rows, 12, H, W]`, empty when the model reads no depth.
    pub depth: Vec<f32>,
    /// `[rows, 12, F, T, 2]`, empty when the model reads no audio.
    pub audio: Vec<f32>,
}

/// One stretch of one row's episode inside a rollout.
#[derive(Clone, Debug)]
pub(crate) struct Segment {
    pub row: usize,
    pub first_step: usize,
    pub steps: usize,
    pub task: Task,
    pub target: Target,
}

/// A learner's rollout: its steps in order, each row's history entries from before the first
/// step, and where each row's episodes begin.
#[derive(Clone, Debug, Default)]
pub(crate) struct Rollout {
    pub steps: Vec<RecordedStep>,
    /// Per row: the history entries (flattened `[earlier steps, width]`) of the episode running
    /// at the first step, from its steps before the rollout; `None` where the first step starts
    /// an episode.
    pub earlier: Vec<Option<Vec<f32>>>,
    /// Per row: the first step, task and target of each episode the rollout holds, in order.
    pub episode_starts: Vec<Vec<(usize, Task, Target)>>,
}

impl Rollout {
    /// Empties the rollout for `rows` rows.
    pub fn clear(&mut self, rows: usize) {
        self.steps.clear();
        self.earlier = vec![None; rows];
        self.episode_starts = vec![Vec::new(); rows];
    }

    /// Each row's episode stretches, row by row in step order.
    pub fn segments(&self) -> Vec<Segment> {
        let length = self.steps.len();
        let mut segments = Vec::new();
        for (row, starts) in self.episode_starts.iter().enumerate() {
            for (index, (first_step, task, target)) in starts.iter().enumerate() {
                let end = starts
                    .get(index + 1)
                    .map_or(length, |(next_first, _, _)| *next_first);
                segments.push(Segment {
                    row,
                    first_step: *first_step,
                    steps: end - first_step,
                    task: *task,
                    target: target.clone(),
                });
            }
        }
        segments
    }

    /// The earlier history entries of `segment` as a `[earlier steps, width]` tensor: only a
    /// row's first segment can continue an episode from before the rollout.
    pub fn earlier_entries(
        &self,
        segment: &Segment,
        width: usize,
        device: &Device,
    ) -> AgentResult<Option<Tensor>> {
        if segment.first_step != 0 {
            return Ok(None);
        }
        self.earlier[segment.row]
            .as_ref()
            .map(|entries| -> AgentResult<Tensor> {
                Ok(Tensor::from_slice(
                    entries,
                    (entries.len() / width, width),
                    device,
                )?)
            })
            .transpose()
    }
}

/// The model inputs of some segments, each padded at the end to the longest: observations
/// `[segments, steps, …]`, previous actions `[segments, steps]`, targets, tasks, and the
/// rollout positions `(step, row)` of the valid (unpadded) entries in segment-major order, with
/// their flat indices into `[segments · steps]`.
pub(crate) struct SegmentBatch {
    pub tasks: Vec<Task>,
    pub observations: Observations,
    pub previous_actions: Tensor,
    pub targets: Targets,
    pub earlier: Vec<Option<Tensor>>,
    pub positions: Vec<(usize, usize)>,
    pub valid_rows: Tensor,
}

impl SegmentBatch {
    /// Gathers `segments` of `rollout` (whose steps hold the modalities of `layout` the model
    /// reads) with history entries `width` wide.
    pub fn gather(
        rollout: &Rollout,
        segments: &[&Segment],
        layout: &ObservationLayout,
        width: usize,
        instruction_tokens: usize,
        device: &Device,
    ) -> AgentResult<Self> {
        let length = segments
            .iter()
            .map(|segment| segment.steps)
            .max()
            .unwrap_or(0);
        let first = &rollout.steps[0];
        let rows = first.previous_actions.len();
        let mut positions = Vec::new();
        let mut valid_rows = Vec::new();
        let mut previous_actions = Vec::with_capacity(segments.len() * length);
        let mut rgb = Vec::new();
        let mut depth = Vec::new();
        let mut audio = Vec::new();
        for (index, segment) in segments.iter().enumerate() {
            for offset in 0..length {
                let valid = offset < segment.steps;
                let step = &rollout.steps[segment.first_step + offset.min(segment.steps - 1)];
                if valid {
                    positions.push((segment.first_step + offset, segment.row));
                    valid_rows.push((index * length + offset) as u32);
                }
                previous_actions.push(if valid {
                    step.previous_actions[segment.row]
                } else {
                    crate::inputs::NO_PREVIOUS_ACTION
                });
                copy_row(&step.rgb, rows, segment.row, valid, &mut rgb);
                copy_row(&step.depth, rows, segment.row, valid, &mut depth);
                copy_row(&step.audio, rows, segment.row, valid, &mut audio);
            }
        }
        let shape = |dims: &[usize]| -> Vec<usize> {
            [segments.len(), length]
                .iter()
                .chain(dims)
                .copied()
                .collect()
        };
        let tensor_of = |values: Vec<f32>, dims: &[usize]| -> AgentResult<Option<Tensor>> {
            Ok((!values.is_empty())
                .then(|| Tensor::from_vec(values, shape(dims), device))
                .transpose()?)
        };
        let observations = Observations {
            rgb: (!rgb.is_empty())
                .then(|| Tensor::from_vec(rgb, shape(&layout.rgb_dims()), device))
                .transpose()?,
            depth: tensor_of(depth, &layout.depth_dims())?,
            audio: tensor_of(audio, &layout.audio_dims())?,
        };
        let targets: Vec<&Target> = segments.iter().map(|segment| &segment.target).collect();
        Ok(Self {
            tasks: segments.iter().map(|segment| segment.task).collect(),
            observations,
            previous_actions: Tensor::from_vec(previous_actions, (segments.len(), length), device)?,
            targets: Targets::from_targets(&targets, layout, instruction_tokens, device)?,
            earlier: segments
                .iter()
                .map(|segment| rollout.earlier_entries(segment, width, device))
                .collect::<AgentResult<_>>()?,
            positions,
            valid_rows: Tensor::new(valid_rows.as_slice(), device)?,
        })
    }
}

/// Appends row `row` of a `[rows, …]` buffer to `output`, or zeros of its size for padding;
/// nothing when the buffer is empty (a modality the model does not read).
fn copy_row<T: Copy + Default>(
    buffer: &[T],
    rows: usize,
    row: usize,
    valid: bool,
    output: &mut Vec<T>,
) {
    if buffer.is_empty() {
        return;
    }
    let width = buffer.len() / rows;
    if valid {
        output.extend_from_slice(&buffer[row * width..(row + 1) * width]);
    } else {
        output.resize(output.len() + width, T::default());
    }
}
