use std::time::Instant;

use bevy_ecs::prelude::*;
use rayon::prelude::*;
use vxn_components::{AgentPose, ConfigError, Episode, EpisodeSlot, Task};

use super::{
    AcousticScene, AcousticsError, AudioConfig, AudioObserver, BackgroundSound, ListenerState,
    ObservationError, SoundBank, emitter_position,
};
use crate::episodes::{ActiveEpisode, EndedEpisodes, FinalObservationsWanted, SlotOrder};
use crate::scene::SceneLibrary;
use crate::{Plugin, SimulationApp, StepClock, StepSet, report_failure};

/// The acoustic view of every scene (indexed like the scene library), the sounds, and the
/// observer with its cache, built once per scenario.
#[derive(Resource)]
pub struct AudioWorld {
    scenes: Vec<AcousticScene>,
    sounds: SoundBank,
    background: BackgroundSound,
    observer: AudioObserver,
}

/// Why the audio of a scenario cannot be set up.
#[derive(Debug, thiserror::Error)]
pub enum AudioSetupError {
    /// A value of the `[audio]` table, its key under `audio`.
    #[error(transparent)]
    Config(ConfigError),
    #[error("audio.sounds: {0}")]
    Sounds(#[from] super::SoundError),
    #[error("audio.hrtf: {0}")]
    Hrtf(#[from] super::HrtfError),
    #[error("scene {scene}: {source}")]
    Scene {
        scene: String,
        source: AcousticsError,
    },
}

impl AudioWorld {
    /// The acoustic scenes of `scenes` (built in parallel), the sound bank with `config`'s WAV
    /// files, and an observer with an empty cache hearing through `config`'s head.
    pub fn new(config: &AudioConfig, scenes: &SceneLibrary) -> Result<Self, AudioSetupError> {
        let to_setup_error = |error: ConfigError| AudioSetupError::Config(error.within("audio"));
        config.validate().map_err(to_setup_error)?;
        let sounds = config.sound_bank()?;
        let background = config.background_in(&sounds).map_err(to_setup_error)?;
        let observer = AudioObserver::new(config.acoustics.clone(), config.listening.clone())
            .map_err(to_setup_error)?
            .with_head(config.head_model()?);
        let scenes = scenes
            .scenes
            .par_iter()
            .map(|scene| {
                AcousticScene::from_scene(scene).map_err(|source| AudioSetupError::Scene {
                    scene: scene.name.clone(),
                    source,
                })
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Self {
            scenes,
            sounds,
            background,
            observer,
        })
    }

    /// The acoustic scenes, indexed like the scene library.
    pub fn scenes(&self) -> &[AcousticScene] {
        &self.scenes
    }

    pub fn sounds(&self) -> &SoundBank {
        &self.sounds
    }

    pub fn observer(&self) -> &AudioObserver {
        &self.observer
    }

    pub fn observer_mut(&mut self) -> &mut AudioObserver {
        &mut self.observer
    }

    /// What each of `listener`'s twelve sub-views hears (one window, left and right), by the
    /// paper's response-domain interpolation; see [`AudioObserver::heard_signals`].
    pub fn heard_signals(
        &mut self,
        listener: &ListenerState,
    ) -> Result<Vec<super::BinauralResponse>, super::ObservationError> {
        self.observer
            .heard_signals(&self.scenes, &self.sounds, listener)
    }

    /// What `task`'s episode hears from its sounding object, whose own sound is `object_sound`:
    /// the sound id, or `None` when it is silent.
    pub fn sound_for(&self, task: Task, object_sound: u16) -> Option<u16> {
        match (task, self.background) {
            (Task::AudioGoal, _) | (_, BackgroundSound::Object) => Some(object_sound),
            (_, BackgroundSound::Silent) => None,
            (_, BackgroundSound::Sound(sound)) => Some(sound),
        }
    }

    /// The listener of a slot that runs `episode` and stands at `pose` after `actions` actions:
    /// it hears the episode's sound from its sounding object ([`emitter_position`]), the window
    /// of the sound advancing with the actions. `None` when the episode is silent. Every
    /// observation and final observation listens so.
    pub fn listener_of(
        &self,
        scenes: &SceneLibrary,
        episode: &Episode,
        pose: &AgentPose,
        actions: u64,
    ) -> Option<ListenerState> {
        let sound = self.sound_for(episode.task, episode.sound.sound)?;
        let object =
            &scenes.scenes[episode.scene as usize].objects[episode.sound.instance as usize];
        Some(ListenerState {
            scene: episode.scene as usize,
            source: emitter_position(object),
            sound,
            position: pose.position,
            yaw: pose.yaw,
            step: actions,
        })
    }

    /// Writes what `listeners[i]` hears into row `rows[i]` of `out` (rows of
    /// [`AudioObserver::observation_len`] floats) and leaves the other rows alone: straight into
    /// `out` when every row listens, through `scratch` otherwise.
    fn hear_into_rows(
        &mut self,
        listeners: &[ListenerState],
        rows: &[usize],
        out: &mut [f32],
        scratch: &mut Vec<f32>,
    ) -> Result<(), ObservationError> {
        let length = self.observer.observation_len();
        if listeners.len() * length == out.len() {
            return self
                .observer
                .observe(&self.scenes, &self.sounds, listeners, out);
        }
        scratch.resize(listeners.len() * length, 0.0);
        self.observer
            .observe(&self.scenes, &self.sounds, listeners, scratch)?;
        for (row, heard) in rows.iter().zip(scratch.chunks_exact(length)) {
            out[row * length..(row + 1) * length].copy_from_slice(heard);
        }
        Ok(())
    }
}

/// The binaural observations of every slot, indexed by slot number: this step's and each
/// audio-goal episode's goal sound.
#[derive(Resource, Default)]
pub struct AudioObservations {
    /// `[slots, 12, F, T, 2]` f32 spectrograms (`log1p` of pooled `|STFT|`); sub-view `k` faces
    /// `k · 30°` left of the heading, the last axis is (left, right) ear. Idle slots keep their
    /// last observation; silent episodes read zeros.
    pub spectrograms: Vec<f32>,
    /// `[slots, 12, F, T, 2]`: each audio-goal episode's target as heard where it starts (its
    /// first observation); slots whose episode has another task hold zeros.
    pub goal_sounds: Vec<f32>,
    /// Floats in one slot's observation, `12 · F · T · 2`.
    pub observation_len: usize,
    /// Listener observations made since the start.
    pub listener_steps: u64,
    /// Wall time spent making observations since the start, seconds.
    pub seconds: f64,
    /// The slots that listened at the last step, and what each heard (in the same order).
    listening_slots: Vec<usize>,
    listeners: Vec<ListenerState>,
    scratch: Vec<f32>,
}

impl AudioObservations {
    /// The observation of `slot`, `[12, F, T, 2]`.
    pub fn observation(&self, slot: usize) -> &[f32] {
        &self.spectrograms[slot * self.observation_len..(slot + 1) * self.observation_len]
    }

    /// What `slot` heard at the last step, unless it was idle or silent.
    pub fn listener(&self, slot: usize) -> Option<&ListenerState> {
        let row = self
            .listening_slots
            .iter()
            .position(|&listening| listening == slot)?;
        Some(&self.listeners[row])
    }

    /// The goal sound of `slot`, `[12, F, T, 2]` (zeros unless it runs an audio-goal episode).
    pub fn goal_sound(&self, slot: usize) -> &[f32] {
        &self.goal_sounds[slot * self.observation_len..(slot + 1) * self.observation_len]
    }
}

/// The binaural observations of the episodes that ended in the last step, heard where they
/// ended, when [`FinalObservationsWanted`] asks for them; empty otherwise.
#[derive(Resource, Default)]
pub struct EndedAudioObservations {
    /// The slots whose episodes ended, in increasing slot order.
    pub slots: Vec<u32>,
    /// `[slots.len(), 12, F, T, 2]`: row `r` is the final observation of slot `slots[r]`, laid
    /// out as [`AudioObservations::spectrograms`]; a silent episode's row holds zeros.
    pub spectrograms: Vec<f32>,
    /// Floats in one slot's observation, `12 · F · T · 2`.
    pub observation_len: usize,
    /// The rows whose episodes listen, and what each hears (in the same order).
    listening_rows: Vec<usize>,
    listeners: Vec<ListenerState>,
    scratch: Vec<f32>,
}

impl EndedAudioObservations {
    /// The final observation of the `row`-th ended slot, `[12, F, T, 2]`.
    pub fn observation(&self, row: usize) -> &[f32] {
        &self.spectrograms[row * self.observation_len..(row + 1) * self.observation_len]
    }
}

/// The systems of the acoustics domain.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum AudioSystems {
    /// Makes every slot's binaural observation and new audio-goal episodes' goal sounds.
    Observations,
    /// Makes the final observations of the episodes that ended in this step.
    EndedObservations,
}

/// Binaural spectrogram observations of every slot, made in one batch per step (Observe), by the
/// acoustics it carries; and, when [`FinalObservationsWanted`] asks, the final observations of
/// ended episodes (ObserveEnded).
pub struct AudioPlugin {
    pub world: AudioWorld,
}

impl Plugin for AudioPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.insert_resource(self.world);
        app.world.init_resource::<AudioObservations>();
        app.world.init_resource::<EndedAudioObservations>();
        app.world.init_resource::<FinalObservationsWanted>();
        app.add_systems(
            StepSet::ObserveEnded,
            hear_ended_observations
                .pipe(report_failure("acoustics::hear_ended_observations"))
                .in_set(AudioSystems::EndedObservations),
        );
        app.add_systems(
            StepSet::Observe,
            hear_observations
                .pipe(report_failure("acoustics::hear_observations"))
                .in_set(AudioSystems::Observations),
        );
    }
}

/// Reads every slot's pose and episode and the scene library; writes [`AudioObservations`] and
/// the observer's cache. Runs in Observe, after Reset, so that each slot hears its current
/// episode where it stands; it shares no data with rendering, so the two may run side by side.
/// Every episode's sound plays from its sounding object, the window of its sound advancing with
/// the episode's step ([`AudioWorld::listener_of`]). An observer failure is the step's failure.
pub fn hear_observations(
    mut audio: ResMut<AudioWorld>,
    scenes: Res<SceneLibrary>,
    clock: Res<StepClock>,
    mut observations: ResMut<AudioObservations>,
    slots: Query<(&ActiveEpisode, &AgentPose)>,
    mut slot_order: Local<SlotOrder>,
    entities: Query<(Entity, &EpisodeSlot)>,
) -> Result<(), ObservationError> {
    let started = Instant::now();
    let audio = &mut *audio;
    let observations = &mut *observations;
    let order = slot_order.of(entities.iter());
    let length = audio.observer.observation_len();
    observations.observation_len = length;
    observations.spectrograms.resize(order.len() * length, 0.0);
    observations.goal_sounds.resize(order.len() * length, 0.0);
    observations.listening_slots.clear();
    observations.listeners.clear();
    let mut new_goals = Vec::new();
    for (slot, &entity) in order.iter().enumerate() {
        let Ok((active, pose)) = slots.get(entity) else {
            continue;
        };
        let Some(prepared) = &active.current else {
            continue;
        };
        let episode = &prepared.episode;
        let starting = active.is_new(&clock, StepSet::Observe);
        if starting && episode.task != Task::AudioGoal {
            observations.goal_sounds[slot * length..(slot + 1) * length].fill(0.0);
        }
        let actions = active.actions_taken(&clock, StepSet::Observe);
        let Some(listener) = audio.listener_of(&scenes, episode, pose, actions) else {
            observations.spectrograms[slot * length..(slot + 1) * length].fill(0.0);
            continue;
        };
        observations.listening_slots.push(slot);
        observations.listeners.push(listener);
        if starting && episode.task == Task::AudioGoal {
            new_goals.push(slot);
        }
    }
    audio.hear_into_rows(
        &observations.listeners,
        &observations.listening_slots,
        &mut observations.spectrograms,
        &mut observations.scratch,
    )?;
    for slot in new_goals {
        let (heard, goals) = (&observations.spectrograms, &mut observations.goal_sounds);
        goals[slot * length..(slot + 1) * length]
            .copy_from_slice(&heard[slot * length..(slot + 1) * length]);
    }
    observations.listener_steps += observations.listeners.len() as u64;
    observations.seconds += started.elapsed().as_secs_f64();
    Ok(())
}

/// Reads [`FinalObservationsWanted`], the ended episodes with their final poses
/// ([`EndedEpisodes`]) and the scene library; writes [`EndedAudioObservations`] and the
/// observer's cache. Runs in ObserveEnded, after Terminate has marked which episodes ended and
/// before Reset replaces them, so that each ended episode is heard where it ended, by the
/// listener [`hear_observations`] would place there ([`AudioWorld::listener_of`], with every
/// action of the episode taken); it shares no data with rendering, so the two may run side by
/// side. Does nothing unless final observations are wanted. An observer failure is the step's
/// failure.
pub fn hear_ended_observations(
    mut ended_episodes: EndedEpisodes,
    mut audio: ResMut<AudioWorld>,
    scenes: Res<SceneLibrary>,
    clock: Res<StepClock>,
    mut ended: ResMut<EndedAudioObservations>,
) -> Result<(), ObservationError> {
    if !ended_episodes.observations_wanted() {
        return Ok(());
    }
    let audio = &mut *audio;
    let ended = &mut *ended;
    ended.observation_len = audio.observer.observation_len();
    ended.slots.clear();
    ended.listening_rows.clear();
    ended.listeners.clear();
    ended_episodes.for_each(|slot, active, prepared, pose| {
        let actions = active.actions_taken(&clock, StepSet::ObserveEnded);
        if let Some(listener) = audio.listener_of(&scenes, &prepared.episode, pose, actions) {
            ended.listening_rows.push(ended.slots.len());
            ended.listeners.push(listener);
        }
        ended.slots.push(slot);
    });
    // Silent rows read zeros; the others are overwritten with what they hear.
    ended.spectrograms.clear();
    ended
        .spectrograms
        .resize(ended.slots.len() * ended.observation_len, 0.0);
    if ended.listeners.is_empty() {
        return Ok(());
    }
    audio.hear_into_rows(
        &ended.listeners,
        &ended.listening_rows,
        &mut ended.spectrograms,
        &mut ended.scratch,
    )
}
