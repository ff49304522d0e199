//! Each slot's task and target as arrays Python can view. A row is rewritten only where a slot's
//! episode changed, so that a step costs nothing for the slots that continue.

use vxn_components::{ObjectCategory, TargetDescription, Task};
use vxn_systems::acoustics::AudioObservations;
use vxn_systems::episodes::ActiveEpisode;
use vxn_systems::render::VisualObservations;

/// Tokens of an instruction that the observation holds (the paper's `N_L`); longer instructions
/// are cut, shorter ones padded with the padding token 0.
pub const INSTRUCTION_TOKENS: usize = 120;

/// The object category value of a slot without an object goal.
pub const NO_CATEGORY: i64 = ObjectCategory::ALL.len() as i64;

/// `task`, `object_category`, `instruction`, `instruction_length`, `goal_image` and
/// `goal_sound` of every slot, in slot order. A slot without an object goal has the category
/// [`NO_CATEGORY`]; one without an instruction has length 0 and only padding; goal images and
/// sounds are zeros except in image-goal and audio-goal episodes.
pub struct TargetBuffers {
    pub tasks: Vec<i64>,
    pub object_categories: Vec<i64>,
    /// `[slots, INSTRUCTION_TOKENS]`.
    pub instructions: Vec<i64>,
    pub instruction_lengths: Vec<i64>,
    /// `[slots, H, W, 3]`, empty without RGB.
    pub goal_images: Vec<u8>,
    /// `[slots, 12, F, T, 2]`, empty without audio.
    pub goal_sounds: Vec<f32>,
    image_len: usize,
    sound_len: usize,
    /// The episode count each slot's row was written for.
    written_for: Vec<Option<u64>>,
}

impl TargetBuffers {
    /// Rows for `slots` slots, with goal images of `image_len` bytes and goal sounds of
    /// `sound_len` values (0 where the scenario lacks the sensor).
    pub fn new(slots: usize, image_len: usize, sound_len: usize) -> Self {
        Self {
            tasks: vec![0; slots],
            object_categories: vec![NO_CATEGORY; slots],
            instructions: vec![0; slots * INSTRUCTION_TOKENS],
            instruction_lengths: vec![0; slots],
            goal_images: vec![0; slots * image_len],
            goal_sounds: vec![0.0; slots * sound_len],
            image_len,
            sound_len,
            written_for: vec![None; slots],
        }
    }

    /// Rewrites `slot`'s row if it does not show the slot's current episode, reading a new
    /// episode's goal image and sound from the observations of the step that started it.
    pub fn update(
        &mut self,
        slot: usize,
        active: &ActiveEpisode,
        visual: Option<&VisualObservations>,
        audio: Option<&AudioObservations>,
    ) {
        let Some(prepared) = &active.current else {
            return;
        };
        if self.written_for[slot] == Some(active.started_count) {
            return;
        }
        self.written_for[slot] = Some(active.started_count);
        let episode = &prepared.episode;
        self.tasks[slot] = task_index(episode.task);
        self.object_categories[slot] = match &episode.target {
            TargetDescription::Object { category } => category.task_category_id() as i64,
            _ => NO_CATEGORY,
        };
        let row = &mut self.instructions[slot * INSTRUCTION_TOKENS..][..INSTRUCTION_TOKENS];
        row.fill(0);
        self.instruction_lengths[slot] = match &episode.target {
            TargetDescription::Language { tokens, .. } => {
                let kept = tokens.len().min(INSTRUCTION_TOKENS);
                for (cell, token) in row.iter_mut().zip(&tokens[..kept]) {
                    *cell = i64::from(*token);
                }
                kept as i64
            }
            _ => 0,
        };
        let image = &mut self.goal_images[slot * self.image_len..][..self.image_len];
        match (episode.task, visual) {
            (Task::ImageGoal, Some(visual)) => image.copy_from_slice(visual.goal_image(slot)),
            _ => image.fill(0),
        }
        let sound = &mut self.goal_sounds[slot * self.sound_len..][..self.sound_len];
        match (episode.task, audio) {
            (Task::AudioGoal, Some(audio)) => sound.copy_from_slice(audio.goal_sound(slot)),
            _ => sound.fill(0.0),
        }
    }

    /// Forgets which episodes the rows show, so that the next update rewrites every row.
    pub fn invalidate(&mut self) {
        self.written_for.fill(None);
    }

    /// Copies the rows of `slots`, in that order, into `rows` (resized to hold them).
    pub fn copy_rows(&self, slots: impl ExactSizeIterator<Item = usize>, rows: &mut TargetBuffers) {
        let count = slots.len();
        rows.tasks.resize(count, 0);
        rows.object_categories.resize(count, NO_CATEGORY);
        rows.instructions.resize(count * INSTRUCTION_TOKENS, 0);
        rows.instruction_lengths.resize(count, 0);
        rows.goal_images.resize(count * self.image_len, 0);
        rows.goal_sounds.resize(count * self.sound_len, 0.0);
        rows.written_for.resize(count, None);
        for (row, slot) in slots.enumerate() {
            rows.tasks[row] = self.tasks[slot];
            rows.object_categories[row] = self.object_categories[slot];
            rows.instruction_lengths[row] = self.instruction_lengths[slot];
            rows.instructions[row * INSTRUCTION_TOKENS..][..INSTRUCTION_TOKENS].copy_from_slice(
                &self.instructions[slot * INSTRUCTION_TOKENS..][..INSTRUCTION_TOKENS],
            );
            rows.goal_images[row * self.image_len..][..self.image_len]
                .copy_from_slice(&self.goal_images[slot * self.image_len..][..self.image_len]);
            rows.goal_sounds[row * self.sound_len..][..self.sound_len]
                .copy_from_slice(&self.goal_sounds[slot * self.sound_len..][..self.sound_len]);
        }
    }
}

/// The index of `task` in [`Task::ALL`], the observation's `task` value.
pub fn task_index(task: Task) -> i64 {
    Task::ALL
        .iter()
        .position(|&candidate| candidate == task)
        .unwrap_or(0) as i64
}
