//! The tensors a navigation model reads, and their layouts: one step's [`StepInputs`] for some
//! slots, or whole episodes' [`EpisodeInputs`].
//!
//! Observations, one row per slot (or per episode and step for whole episodes), as the sensor
//! systems write them:
//! - RGB `[rows, 12, H, W, 3]`, u8 (0–255) or f32 (0–1), sub-view `k` looking `30°·k` left of
//!   the heading;
//! - depth `[rows, 12, H, W]` f32 metres, clamped by the sensor to
//!   [`ObservationLayout::max_depth`];
//! - audio `[rows, 12, F, T, 2]` f32 log-magnitude spectrograms (F frequency bins, T frames,
//!   left/right ear) for the 12 listening directions;
//! - the previous action per row, u32: `0..12` a move, 12 STOP, [`NO_PREVIOUS_ACTION`] at an
//!   episode's first step.
//!
//! Targets, one entry per row that needs one (see [`Targets`]): goal image `[H, W, 3]` (the RGB
//! size), goal sound `[12, F, T, 2]` (the audio-goal target as heard at the start, all 12
//! directions, as the paper's `g_A = H_t`), object category id (u32, the task category id), and
//! instruction tokens `[N_L]` u32 padded with 0 after `length` valid tokens.

use candle_core::{DType, Device, Tensor};
use serde::{Deserialize, Serialize};
use vxn_components::{ObjectCategory, SUB_VIEW_COUNT, Task};

use crate::{AgentError, AgentResult};

/// The previous-action id of an episode's first step (there is none).
pub const NO_PREVIOUS_ACTION: u32 = vxn_components::ACTION_COUNT as u32;

/// Height and width of an image, pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImageSize {
    pub height: usize,
    pub width: usize,
}

impl ImageSize {
    /// A square image.
    pub const fn square(side: usize) -> Self {
        Self {
            height: side,
            width: side,
        }
    }
}

/// Frequency bins and time frames of one direction's spectrogram (per ear).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpectrogramSize {
    pub frequency_bins: usize,
    pub time_frames: usize,
}

/// The sensor shapes a model is built for.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservationLayout {
    /// Each RGB sub-view (and the goal image).
    pub rgb: ImageSize,
    /// Each depth sub-view.
    pub depth: ImageSize,
    /// Each direction's binaural spectrogram.
    pub audio: SpectrogramSize,
    /// The depth sensor's clamp, metres; depth is divided by it on input.
    pub max_depth: f32,
}

impl ObservationLayout {
    /// Values per row of RGB: `12 × H × W × 3`.
    pub fn rgb_values(&self) -> usize {
        SUB_VIEW_COUNT * self.rgb.height * self.rgb.width * 3
    }

    /// Values per row of depth: `12 × H × W`.
    pub fn depth_values(&self) -> usize {
        SUB_VIEW_COUNT * self.depth.height * self.depth.width
    }

    /// Values per row of audio: `12 × F × T × 2`.
    pub fn audio_values(&self) -> usize {
        SUB_VIEW_COUNT * self.audio.frequency_bins * self.audio.time_frames * 2
    }

    /// The trailing dimensions of RGB observations, `[12, H, W, 3]`.
    pub fn rgb_dims(&self) -> [usize; 4] {
        [SUB_VIEW_COUNT, self.rgb.height, self.rgb.width, 3]
    }

    /// The trailing dimensions of depth observations, `[12, H, W]`.
    pub fn depth_dims(&self) -> [usize; 3] {
        [SUB_VIEW_COUNT, self.depth.height, self.depth.width]
    }

    /// The trailing dimensions of audio observations (and goal sounds), `[12, F, T, 2]`.
    pub fn audio_dims(&self) -> [usize; 4] {
        [
            SUB_VIEW_COUNT,
            self.audio.frequency_bins,
            self.audio.time_frames,
            2,
        ]
    }
}

/// Sensor observations: leading dimensions `[rows]` for one step or `[episodes, steps]` for
/// whole episodes, then the layouts of the module documentation. A modality the model does not
/// use may be `None`.
#[derive(Clone, Debug, Default)]
pub struct Observations {
    pub rgb: Option<Tensor>,
    pub depth: Option<Tensor>,
    pub audio: Option<Tensor>,
}

impl Observations {
    /// Wraps host buffers of `rows` rows (each the layout's values per row, row-major).
    pub fn from_slices(
        layout: &ObservationLayout,
        rows: usize,
        rgb: Option<&[u8]>,
        depth: Option<&[f32]>,
        audio: Option<&[f32]>,
        device: &Device,
    ) -> AgentResult<Self> {
        fn wrap<T: candle_core::WithDType>(
            values: Option<&[T]>,
            rows: usize,
            dims: &[usize],
            name: &str,
            device: &Device,
        ) -> AgentResult<Option<Tensor>> {
            let Some(values) = values else {
                return Ok(None);
            };
            let shape: Vec<usize> = std::iter::once(rows).chain(dims.iter().copied()).collect();
            let expected: usize = shape.iter().product();
            if values.len() != expected {
                return Err(AgentError::Input(format!(
                    "{name} holds {} values, {rows} rows of {dims:?} need {expected}",
                    values.len()
                )));
            }
            Ok(Some(Tensor::from_slice(values, shape, device)?))
        }
        Ok(Self {
            rgb: wrap(rgb, rows, &layout.rgb_dims(), "rgb", device)?,
            depth: wrap(depth, rows, &layout.depth_dims(), "depth", device)?,
            audio: wrap(audio, rows, &layout.audio_dims(), "audio", device)?,
        })
    }
}

/// One episode's target description on the host.
#[derive(Clone, Debug, PartialEq)]
pub enum Target {
    /// The goal image `[H, W, 3]` u8, rendered as an RGB sub-view at the goal.
    Image(Vec<u8>),
    /// The goal sound as heard at the start, `[12, F, T, 2]` f32.
    Audio(Vec<f32>),
    /// The category to find.
    Object(ObjectCategory),
    /// Instruction tokens in the instruction vocabulary.
    Language(Vec<u32>),
}

impl Target {
    /// The task this kind of target belongs to.
    pub fn task(&self) -> Task {
        match self {
            Target::Image(_) => Task::ImageGoal,
            Target::Audio(_) => Task::AudioGoal,
            Target::Object(_) => Task::ObjectGoal,
            Target::Language(_) => Task::Vln,
        }
    }
}

/// Instruction tokens `[rows, N_L]` u32 (0-padded) and each row's valid length.
#[derive(Clone, Debug)]
pub struct Instructions {
    pub tokens: Tensor,
    pub lengths: Vec<usize>,
}

/// The targets of some rows, each task's kind stacked over the rows of that task in row order:
/// `goal_images` `[image-goal rows, H, W, 3]`, `goal_sounds` `[audio-goal rows, 12, F, T, 2]`,
/// `object_categories` `[object-goal rows]` u32, `instructions` over the VLN rows. A kind is
/// `None` when no row has its task.
#[derive(Clone, Debug, Default)]
pub struct Targets {
    /// The task of each row.
    pub tasks: Vec<Task>,
    pub goal_images: Option<Tensor>,
    pub goal_sounds: Option<Tensor>,
    pub object_categories: Option<Tensor>,
    pub instructions: Option<Instructions>,
}

impl Targets {
    /// Stacks host targets (one per row) into tensors; instructions are padded to
    /// `instruction_tokens`, and longer ones cut to their first `instruction_tokens` words (as
    /// VLN-CE cuts them).
    pub fn from_targets(
        targets: &[&Target],
        layout: &ObservationLayout,
        instruction_tokens: usize,
        device: &Device,
    ) -> AgentResult<Self> {
        let mut images = Vec::new();
        let mut sounds = Vec::new();
        let mut categories = Vec::new();
        let mut tokens = Vec::new();
        let mut lengths = Vec::new();
        let image_values = layout.rgb.height * layout.rgb.width * 3;
        let sound_values = layout.audio_values();
        for target in targets {
            match target {
                Target::Image(pixels) => {
                    if pixels.len() != image_values {
                        return Err(AgentError::Input(format!(
                            "a goal image holds {} values, {}×{}×3 expected",
                            pixels.len(),
                            layout.rgb.height,
                            layout.rgb.width
                        )));
                    }
                    images.extend_from_slice(pixels);
                }
                Target::Audio(values) => {
                    if values.len() != sound_values {
                        return Err(AgentError::Input(format!(
                            "a goal sound holds {} values, {:?} expected",
                            values.len(),
                            layout.audio_dims()
                        )));
                    }
                    sounds.extend_from_slice(values);
                }
                Target::Object(category) => categories.push(category.task_category_id() as u32),
                Target::Language(words) => {
                    if words.is_empty() {
                        return Err(AgentError::Input("an instruction of no tokens".into()));
                    }
                    let words = &words[..words.len().min(instruction_tokens)];
                    tokens.extend_from_slice(words);
                    tokens.resize(tokens.len() + instruction_tokens - words.len(), 0);
                    lengths.push(words.len());
                }
            }
        }
        let image_count = images.len() / image_values.max(1);
        let sound_count = sounds.len() / sound_values.max(1);
        let [views, bins, frames, ears] = layout.audio_dims();
        Ok(Self {
            tasks: targets.iter().map(|target| target.task()).collect(),
            goal_images: (image_count > 0)
                .then(|| {
                    Tensor::from_vec(
                        images,
                        (image_count, layout.rgb.height, layout.rgb.width, 3),
                        device,
                    )
                })
                .transpose()?,
            goal_sounds: (sound_count > 0)
                .then(|| Tensor::from_vec(sounds, (sound_count, views, bins, frames, ears), device))
                .transpose()?,
            object_categories: (!categories.is_empty())
                .then(|| Tensor::new(categories.as_slice(), device))
                .transpose()?,
            instructions: (!lengths.is_empty())
                .then(|| -> AgentResult<Instructions> {
                    Ok(Instructions {
                        tokens: Tensor::from_vec(
                            tokens,
                            (lengths.len(), instruction_tokens),
                            device,
                        )?,
                        lengths,
                    })
                })
                .transpose()?,
        })
    }

    /// Rows of each task, in row order.
    pub fn rows_of(&self, task: Task) -> Vec<usize> {
        (0..self.tasks.len())
            .filter(|&row| self.tasks[row] == task)
            .collect()
    }
}

/// One step's inputs for some rows, each row continuing one state slot.
#[derive(Clone, Copy, Debug)]
pub struct StepInputs<'a> {
    /// The state slot of each row (distinct).
    pub slots: &'a [usize],
    /// The task of each row's episode.
    pub tasks: &'a [Task],
    /// True where the row's episode begins at this step (its slot's memory resets).
    pub episode_starts: &'a [bool],
    /// Observations `[rows, …]`.
    pub observations: &'a Observations,
    /// `[rows]` u32, [`NO_PREVIOUS_ACTION`] at an episode's first step.
    pub previous_actions: &'a Tensor,
    /// The targets of the starting rows only, in row order.
    pub targets: &'a Targets,
}

/// Whole episodes from their first step, padded at the end to a common length.
#[derive(Clone, Copy, Debug)]
pub struct EpisodeInputs<'a> {
    /// The task of each episode.
    pub tasks: &'a [Task],
    /// Observations `[episodes, steps, …]`.
    pub observations: &'a Observations,
    /// `[episodes, steps]` u32, [`NO_PREVIOUS_ACTION`] at step 0.
    pub previous_actions: &'a Tensor,
    /// One target per episode.
    pub targets: &'a Targets,
}

/// Segments of episodes, each continuing its episode's earlier steps: what a PPO update over one
/// rollout needs when episodes began in an earlier rollout.
#[derive(Clone, Copy, Debug)]
pub struct SegmentInputs<'a> {
    /// The segments' own steps, padded at the end to a common length, as for whole episodes;
    /// the previous action at a segment's first step is the action taken before it
    /// ([`NO_PREVIOUS_ACTION`] where the segment begins its episode).
    pub steps: EpisodeInputs<'a>,
    /// Per segment, the history entries ([`crate::PolicyOutput::history_entries`]) of its
    /// episode's steps before the segment, `[earlier steps, width]`; `None` where the segment
    /// begins its episode. They enter the forward pass as constants (no gradient).
    pub earlier: &'a [Option<Tensor>],
}

/// Every segment's history entries after its earlier ones, padded at the end:
/// `sequences` `[segments, length, width]`, with the flat row (`segment · length + position`)
/// of each of the segments' own steps in `own_rows` `[segments · steps]` u32.
pub(crate) struct JoinedHistory {
    pub sequences: Tensor,
    pub own_rows: Tensor,
}

impl JoinedHistory {
    /// Joins `earlier` (one entry per segment) before `own` `[segments, steps, width]`.
    pub fn new(earlier: &[Option<Tensor>], own: &Tensor) -> AgentResult<Self> {
        let (segments, steps, width) = own.dims3()?;
        if earlier.len() != segments {
            return Err(AgentError::Input(format!(
                "earlier history entries for {} segments, the inputs have {segments}",
                earlier.len()
            )));
        }
        let mut earlier_counts = Vec::with_capacity(segments);
        for entries in earlier {
            let count = match entries {
                None => 0,
                Some(entries) => {
                    let (count, entry_width) = entries.dims2()?;
                    if entry_width != width {
                        return Err(AgentError::Input(format!(
                            "earlier history entries of width {entry_width}, the model's are {width}"
                        )));
                    }
                    count
                }
            };
            earlier_counts.push(count);
        }
        let longest = earlier_counts.iter().copied().max().unwrap_or(0);
        let length = longest + steps;
        let own_rows: Vec<u32> = earlier_counts
            .iter()
            .enumerate()
            .flat_map(|(segment, &count)| {
                (0..steps).map(move |step| (segment * length + count + step) as u32)
            })
            .collect();
        let sequences = if longest == 0 {
            own.clone()
        } else {
            let mut rows = Vec::with_capacity(segments);
            for (segment, entries) in earlier.iter().enumerate() {
                let mut parts = Vec::with_capacity(3);
                if let Some(entries) = entries {
                    parts.push(entries.detach().to_dtype(own.dtype())?);
                }
                parts.push(own.get(segment)?);
                let padding = longest - earlier_counts[segment];
                if padding > 0 {
                    parts.push(Tensor::zeros((padding, width), own.dtype(), own.device())?);
                }
                rows.push(Tensor::cat(&parts, 0)?);
            }
            Tensor::stack(&rows, 0)?
        };
        Ok(Self {
            sequences,
            own_rows: Tensor::new(own_rows.as_slice(), own.device())?,
        })
    }

    /// The segments' own rows of `joined` `[segments, length, …]`, as `[segments · steps, …]`.
    pub fn own(&self, joined: &Tensor) -> AgentResult<Tensor> {
        let flat = joined.flatten_to(1)?;
        Ok(flat.index_select(&self.own_rows, 0)?)
    }
}

/// One `[episodes, width]` vector per episode repeated for each of its `steps` steps, as
/// `[episodes · steps, width]` rows in episode-major order.
pub(crate) fn every_step(per_episode: &Tensor, steps: usize) -> AgentResult<Tensor> {
    let (episodes, width) = per_episode.dims2()?;
    Ok(per_episode
        .unsqueeze(1)?
        .broadcast_as((episodes, steps, width))?
        .contiguous()?
        .reshape((episodes * steps, width))?)
}

/// Checks a step's inputs against `slot_count` slots; returns the number of rows.
pub(crate) fn check_step_inputs(inputs: &StepInputs, slot_count: usize) -> AgentResult<usize> {
    let rows = inputs.slots.len();
    if rows == 0 || inputs.tasks.len() != rows || inputs.episode_starts.len() != rows {
        return Err(AgentError::Input(format!(
            "{rows} slots, {} tasks and {} episode-start flags: need equal, positive counts",
            inputs.tasks.len(),
            inputs.episode_starts.len()
        )));
    }
    let mut seen = vec![false; slot_count];
    for &slot in inputs.slots {
        if slot >= slot_count || std::mem::replace(&mut seen[slot], true) {
            return Err(AgentError::Input(format!(
                "slot {slot} is out of range (of {slot_count}) or repeated"
            )));
        }
    }
    check_actions(inputs.previous_actions, &[rows])?;
    let starting: Vec<Task> = (0..rows)
        .filter(|&row| inputs.episode_starts[row])
        .map(|row| inputs.tasks[row])
        .collect();
    if inputs.targets.tasks != starting {
        return Err(AgentError::Input(format!(
            "targets for tasks {:?} given, the starting rows have {starting:?}",
            inputs.targets.tasks
        )));
    }
    Ok(rows)
}

/// Checks whole-episode inputs; returns `(episodes, steps)`.
pub(crate) fn check_episode_inputs(inputs: &EpisodeInputs) -> AgentResult<(usize, usize)> {
    let (episodes, steps) = inputs.previous_actions.dims2().map_err(|_| {
        AgentError::Input(format!(
            "previous actions have shape {:?}, [episodes, steps] expected",
            inputs.previous_actions.dims()
        ))
    })?;
    if episodes == 0 || steps == 0 || inputs.tasks.len() != episodes {
        return Err(AgentError::Input(format!(
            "{} tasks for {episodes} episodes of {steps} steps",
            inputs.tasks.len()
        )));
    }
    check_actions(inputs.previous_actions, &[episodes, steps])?;
    if inputs.targets.tasks != inputs.tasks {
        return Err(AgentError::Input(format!(
            "targets for tasks {:?} given, the episodes have {:?}",
            inputs.targets.tasks, inputs.tasks
        )));
    }
    Ok((episodes, steps))
}

fn check_actions(actions: &Tensor, dims: &[usize]) -> AgentResult<()> {
    if actions.dtype() != DType::U32 || actions.dims() != dims {
        return Err(AgentError::Input(format!(
            "previous actions are {:?} {:?}, u32 {dims:?} expected",
            actions.dtype(),
            actions.dims()
        )));
    }
    let largest = actions.flatten_all()?.max(0)?.to_scalar::<u32>()?;
    if largest > NO_PREVIOUS_ACTION {
        return Err(AgentError::Input(format!(
            "previous action {largest} is not an action (0..=12) nor {NO_PREVIOUS_ACTION}"
        )));
    }
    Ok(())
}

/// Checks that `tensor` has exactly `dims`, naming it in the error.
pub(crate) fn expect_dims(tensor: &Tensor, dims: &[usize], name: &str) -> AgentResult<()> {
    if tensor.dims() != dims {
        return Err(AgentError::Input(format!(
            "{name} has shape {:?}, {dims:?} expected",
            tensor.dims()
        )));
    }
    Ok(())
}

/// Checks that images are u8 (0–255) or f32 (0–1).
pub(crate) fn check_image_dtype(images: &Tensor, name: &str) -> AgentResult<()> {
    match images.dtype() {
        DType::U8 | DType::F32 => Ok(()),
        other => Err(AgentError::Input(format!(
            "{name} must be u8 or f32, not {other:?}"
        ))),
    }
}
