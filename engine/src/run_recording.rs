//! What `vxn-engine run` records while stepping: every step and episode in an MCAP file (with the
//! images of a few slots when asked), and the trajectories of a few episodes per task and split
//! for top-down maps.

use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex, PoisonError};

use bevy_ecs::prelude::*;
use glam::Vec3;
use image::RgbImage;
use rayon::prelude::*;
use vxn_components::{
    AgentPose, ChosenAction, Collisions, EpisodeOutcome, EpisodeSlot, Split, StepReward,
    TargetDescription, Task,
};
use vxn_systems::episodes::{ActiveEpisode, PreparedEpisode, SlotOrder};
use vxn_systems::metrics::MetricsSystems;
use vxn_systems::render::{RenderSystems, RenderWorld, VisualObservations, panorama_strip};
use vxn_systems::{Plugin, SimulationApp, StepClock, StepSet, report_failure};

use crate::recording::{
    EpisodeEndMessage, EpisodeRecorder, EpisodeStartMessage, RecordingError, StepMessage,
};

/// An episode whose path is drawn on a map once it ends.
pub struct MappedEpisode {
    pub prepared: Arc<PreparedEpisode>,
    pub agent_path: Vec<Vec3>,
}

/// The recorder of a run and the map trajectories being collected.
#[derive(Resource)]
pub struct RunRecording {
    /// Behind a lock only because the MCAP writer is not `Sync`, which resources must be; the
    /// recording systems hold the resource mutably and reach the writer with `get_mut`.
    recorder: Mutex<EpisodeRecorder>,
    record_steps: bool,
    /// Slots `0..image_slots` have their panoramas and goal images recorded.
    image_slots: u32,
    scene_names: Vec<String>,
    wanted_maps: HashSet<(Task, Split, u64)>,
    tracks: HashMap<u32, MappedEpisode>,
    /// Episodes tracked to their end, in the order they ended.
    pub finished_maps: Vec<MappedEpisode>,
}

impl RunRecording {
    /// Records into `recorder` (every step if `record_steps`, and the images of slots
    /// `0..image_slots`) and tracks the episodes in `wanted_maps`.
    pub fn new(
        recorder: EpisodeRecorder,
        record_steps: bool,
        image_slots: u32,
        scene_names: Vec<String>,
        wanted_maps: HashSet<(Task, Split, u64)>,
    ) -> Self {
        Self {
            recorder: Mutex::new(recorder),
            record_steps,
            image_slots,
            scene_names,
            wanted_maps,
            tracks: HashMap::new(),
            finished_maps: Vec::new(),
        }
    }

    /// The writer, which only the recording systems use, one at a time. The lock is never
    /// taken, so it cannot be poisoned.
    fn recorder(&mut self) -> &mut EpisodeRecorder {
        self.recorder
            .get_mut()
            .unwrap_or_else(PoisonError::into_inner)
    }

    /// Closes the recording file; returns the maps' trajectories.
    pub fn finish(self) -> Result<Vec<MappedEpisode>, RecordingError> {
        self.recorder
            .into_inner()
            .unwrap_or_else(PoisonError::into_inner)
            .finish()?;
        Ok(self.finished_maps)
    }
}

/// The systems of the run's recording.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RunRecordingSystems {
    /// Records the episodes that began in this step's Reset.
    Starts,
}

/// Adds the recording systems for the recording it carries; when it records images, the render
/// plugin must be added too. A recording error (a full disk, say) is the step's failure.
pub struct RunRecordingPlugin {
    pub recording: RunRecording,
}

impl Plugin for RunRecordingPlugin {
    fn build(self, app: &mut SimulationApp) {
        let records_images = self.recording.image_slots > 0;
        app.insert_resource(self.recording);
        app.add_systems(
            StepSet::Terminate,
            record_steps_and_ends
                .pipe(report_failure("run_recording::record_steps_and_ends"))
                .after(MetricsSystems::Score),
        )
        .add_systems(
            StepSet::Observe,
            record_starts
                .pipe(report_failure("run_recording::record_starts"))
                .in_set(RunRecordingSystems::Starts),
        );
        if records_images {
            app.add_systems(
                StepSet::Observe,
                record_images
                    .pipe(report_failure("run_recording::record_images"))
                    .after(RenderSystems::Panoramas)
                    .after(RunRecordingSystems::Starts),
            );
        }
    }
}

type StepView<'a> = (
    &'a EpisodeSlot,
    &'a ActiveEpisode,
    &'a AgentPose,
    &'a ChosenAction,
    &'a StepReward,
    &'a Collisions,
    &'a EpisodeOutcome,
);

/// Reads every active slot's pose, action, reward and outcome; writes step and episode-end records
/// and extends map trajectories. Runs in Terminate after the outcomes are scored and before Reset
/// replaces ended episodes, so the records still describe the step's episode.
pub fn record_steps_and_ends(
    mut recording: ResMut<RunRecording>,
    clock: Res<StepClock>,
    slots: Query<StepView>,
    mut order: Local<SlotOrder>,
    entities: Query<(Entity, &EpisodeSlot)>,
) -> Result<(), RecordingError> {
    let recording = &mut *recording;
    for &entity in order.of(entities.iter()) {
        let Ok((slot, active, pose, action, reward, collisions, outcome)) = slots.get(entity)
        else {
            continue;
        };
        let Some(prepared) = &active.current else {
            continue;
        };
        let episode = &prepared.episode;
        if recording.record_steps {
            let message = StepMessage::new(
                clock.step,
                slot.0,
                episode,
                pose,
                action.0,
                *reward,
                collisions.this_step,
            );
            recording.recorder().record_step(&message)?;
        }
        if let Some(track) = recording.tracks.get_mut(&slot.0) {
            track.agent_path.push(pose.position);
        }
        if outcome.ended {
            let message = EpisodeEndMessage::new(clock.step, slot.0, episode, outcome);
            recording.recorder().record_end(&message)?;
            if let Some(track) = recording.tracks.remove(&slot.0) {
                recording.finished_maps.push(track);
            }
        }
    }
    Ok(())
}

/// Reads the slots whose episode began in this step's Reset; writes episode-start records and
/// starts map trajectories. Runs in Observe, after Reset.
pub fn record_starts(
    mut recording: ResMut<RunRecording>,
    clock: Res<StepClock>,
    slots: Query<(&EpisodeSlot, &ActiveEpisode)>,
    mut order: Local<SlotOrder>,
    entities: Query<(Entity, &EpisodeSlot)>,
) -> Result<(), RecordingError> {
    let recording = &mut *recording;
    for &entity in order.of(entities.iter()) {
        let Ok((slot, active)) = slots.get(entity) else {
            continue;
        };
        let Some(prepared) = &active.current else {
            continue;
        };
        if !active.is_new(&clock, StepSet::Observe) {
            continue;
        }
        let episode = &prepared.episode;
        let message = EpisodeStartMessage::new(
            clock.step,
            slot.0,
            episode,
            recording.scene_names[episode.scene as usize].clone(),
        );
        recording.recorder().record_start(&message)?;
        if recording
            .wanted_maps
            .contains(&(episode.task, episode.split, episode.id))
        {
            let track = MappedEpisode {
                prepared: prepared.clone(),
                agent_path: vec![episode.start_position],
            };
            recording.tracks.insert(slot.0, track);
        }
    }
    Ok(())
}

/// Reads the panoramas of the slots whose images are recorded, and the goal images of the
/// image-goal episodes they began in this step; writes them as images. Runs in Observe after
/// rendering, and after [`record_starts`] so that a goal image follows its episode's start.
pub fn record_images(
    mut recording: ResMut<RunRecording>,
    render: Res<RenderWorld>,
    observations: Res<VisualObservations>,
    clock: Res<StepClock>,
    slots: Query<(&EpisodeSlot, &ActiveEpisode)>,
    mut order: Local<SlotOrder>,
    entities: Query<(Entity, &EpisodeSlot)>,
) -> Result<(), RecordingError> {
    let mut recorded_slots = Vec::new();
    for &entity in order.of(entities.iter()) {
        let Ok((slot, active)) = slots.get(entity) else {
            continue;
        };
        let Some(prepared) = &active.current else {
            continue;
        };
        if slot.0 >= recording.image_slots {
            continue;
        }
        recorded_slots.push(slot.0);
        let began_with_goal_image = active.is_new(&clock, StepSet::Observe)
            && matches!(prepared.episode.target, TargetDescription::Image { .. });
        if began_with_goal_image && let Some(goal) = observations.goal_picture(slot.0 as usize) {
            recording
                .recorder()
                .record_goal_image(clock.step, slot.0, &goal)?;
        }
    }
    let depth_max = render.config.depth_max;
    let panoramas: Vec<(u32, RgbImage)> = recorded_slots
        .par_iter()
        .map(|&slot| {
            let strip = panorama_strip(&observations.panoramas, slot as usize, depth_max);
            (slot, strip)
        })
        .collect();
    recording
        .recorder()
        .record_panoramas(clock.step, &panoramas)
}
