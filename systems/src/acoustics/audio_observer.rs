//! Binaural spectrogram observations of many listeners at continuous positions, from responses
//! on a grid.

use std::collections::{BTreeMap, BTreeSet};

use glam::Vec3;
use half::f16;
use rayon::prelude::*;
use thiserror::Error;
use vxn_components::{ConfigError, ObjectInstance, SUB_VIEW_COUNT, SUB_VIEW_SPACING_RADIANS};

use super::observation_cache::{ObservationCache, ResponseKey, SpectrogramKey};
use super::{
    AcousticScene, AcousticsConfig, BinauralResponse, CellBlend, GridPoint, HeadModel,
    InterpolationMode, ListeningConfig, ListeningGrid, ListeningScratch, SoundBank, SphericalHead,
    TimeAlignment, interpolate_cell, render_binaural_directions, room_impulse_response,
    room_impulse_responses,
};

/// How far above the top of a sounding object's bounding box its sound is emitted, metres.
const EMITTER_CLEARANCE_METRES: f32 = 0.05;

/// Where a sounding object emits its sound: just above the centre of the top of its bounding
/// box. Its centre is usually inside its closed mesh, from which no sound would get out.
pub fn emitter_position(object: &ObjectInstance) -> Vec3 {
    object.center + Vec3::Y * (object.half_extents.y + EMITTER_CLEARANCE_METRES)
}

/// One listener of a batch of observations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ListenerState {
    /// The index of the listener's scene in the scenes given with the batch (the same scenes in
    /// the same order on every call: cached responses are keyed by it).
    pub scene: usize,
    /// Where the sound comes from.
    pub source: Vec3,
    /// The sound's id in the [`SoundBank`].
    pub sound: u16,
    /// The listener's position; its ears are at the listening height above its floor point.
    pub position: Vec3,
    /// The listener's heading: yaw 0 faces −z, positive yaw turns left.
    pub yaw: f32,
    /// The step of the episode: the source plays the window `step` (modulo the windows of its
    /// sound, see [`super::Sound::segment_count`]).
    pub step: u64,
}

/// Why a batch of observations cannot be made.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ObservationError {
    #[error("listener {listener} is in scene {scene}, but there are {scenes} scenes")]
    UnknownScene {
        listener: usize,
        scene: usize,
        scenes: usize,
    },
    #[error("listener {listener} hears sound {sound}, but the sound bank has {sounds} sounds")]
    UnknownSound {
        listener: usize,
        sound: u16,
        sounds: usize,
    },
    #[error("the sounds are sampled at {sounds} Hz, the acoustics at {acoustics} Hz")]
    SampleRate { sounds: u32, acoustics: u32 },
    #[error("the output holds {found} floats; {listeners} observations need {expected}")]
    OutputLength {
        found: usize,
        expected: usize,
        listeners: usize,
    },
}

/// Makes binaural spectrogram observations, `[listeners, 12, rows, columns, 2]` f32, for
/// listeners anywhere in their scenes, from room responses computed on a [`ListeningGrid`] and
/// interpolated at the listeners' exact positions.
///
/// Sub-view `k` of a listener faces `k · 30°` to the left of its heading. What is cached:
///
/// - the room response ([`RoomResponse`](super::RoomResponse): arrivals and tail envelope, about
///   6 KB at the defaults) of each (scene, source, grid point) a listener's cell needs, computed
///   lazily with the rest of its block of [`ListeningConfig::response_block_points`]² points,
///   all the missing points of one source in one batch (their rays are shared);
/// - with [`InterpolationMode::Spectrogram`], the twelve-direction spectrograms
///   (`12 × rows × columns × 2` values at half precision: 81 KB at the defaults) of each (grid point's response,
///   sound, window of the sound, heading rounded within 30°): an episode's headings are its
///   start heading plus multiples of 30°, so one entry serves all of them.
///
/// Both share one memory bound ([`ListeningConfig::cache_mebibytes`], 3 GiB by default): before
/// a batch caches new entries, entries it does not use are evicted for them, least recently used
/// first, and the new spectrograms reuse the evicted ones' buffers; a batch's own entries stay
/// until it is done. Results do not depend on what is cached.
pub struct AudioObserver {
    acoustics: AcousticsConfig,
    listening: ListeningConfig,
    grid: ListeningGrid,
    alignment: TimeAlignment,
    head: HeadModel,
    cache: ObservationCache,
}

impl AudioObserver {
    /// An observer with an empty cache that hears through a [`SphericalHead`]; on invalid
    /// settings, the key (as in the `[audio]` table, under `acoustics` or `listening`) and what
    /// was expected.
    pub fn new(
        acoustics: AcousticsConfig,
        listening: ListeningConfig,
    ) -> Result<Self, ConfigError> {
        acoustics
            .validate()
            .map_err(|error| error.within("acoustics"))?;
        listening
            .validate(acoustics.sample_rate)
            .map_err(|error| error.within("listening"))?;
        let sample_rate = acoustics.sample_rate as f32;
        let diagonal = listening.grid_spacing * std::f32::consts::SQRT_2;
        let alignment = TimeAlignment {
            aligned_samples: (listening.alignment_seconds * sample_rate).round() as usize,
            // The arrival times of the corners of a cell differ by at most the time sound takes
            // across its diagonal.
            max_shift: (diagonal / acoustics.speed_of_sound * sample_rate).ceil() as usize + 1,
        };
        let bound = listening.cache_mebibytes.saturating_mul(1 << 20);
        Ok(Self {
            grid: ListeningGrid {
                spacing: listening.grid_spacing,
                height: listening.listener_height,
            },
            alignment,
            head: HeadModel::Spherical(SphericalHead::new(acoustics.speed_of_sound)),
            cache: ObservationCache::new(usize::try_from(bound).unwrap_or(usize::MAX)),
            acoustics,
            listening,
        })
    }

    /// The observer hearing through `head` instead.
    pub fn with_head(self, head: HeadModel) -> Self {
        Self { head, ..self }
    }

    /// The head the observer hears through.
    pub fn head(&self) -> &HeadModel {
        &self.head
    }

    /// How observations are interpolated.
    pub fn interpolation(&self) -> InterpolationMode {
        self.listening.interpolation
    }

    /// How responses are computed.
    pub fn acoustics(&self) -> &AcousticsConfig {
        &self.acoustics
    }

    /// The grid responses are computed on.
    pub fn grid(&self) -> &ListeningGrid {
        &self.grid
    }

    /// Rows and columns of each ear's spectrogram.
    pub fn spectrogram_shape(&self) -> (usize, usize) {
        self.listening.spectrogram.shape(self.acoustics.sample_rate)
    }

    /// Floats in one listener's observation, `12 · rows · columns · 2`.
    pub fn observation_len(&self) -> usize {
        SUB_VIEW_COUNT * self.spectrogram_len()
    }

    /// Bytes the cache holds, and its numbers of responses and of spectrogram entries.
    pub fn cache_usage(&self) -> (usize, usize, usize) {
        let (responses, spectrograms) = self.cache.entry_counts();
        (self.cache.used_bytes(), responses, spectrograms)
    }

    /// Empties the cache.
    pub fn clear_cache(&mut self) {
        self.cache.clear();
    }

    /// Writes the observations of `listeners` to `out`, `[listeners, 12, rows, columns, 2]`,
    /// interpolated as [`ListeningConfig::interpolation`] says. Deterministic whatever the number
    /// of threads and the cache's content.
    pub fn observe(
        &mut self,
        scenes: &[AcousticScene],
        sounds: &SoundBank,
        listeners: &[ListenerState],
        out: &mut [f32],
    ) -> Result<(), ObservationError> {
        self.check(scenes, sounds, listeners)?;
        let expected = listeners.len() * self.observation_len();
        if out.len() != expected {
            return Err(ObservationError::OutputLength {
                found: out.len(),
                expected,
                listeners: listeners.len(),
            });
        }
        self.cache.start_batch();
        let blends = self.blends(scenes, listeners);
        self.ensure_responses(scenes, listeners, &blends);
        match self.listening.interpolation {
            InterpolationMode::Response => {
                let observation_len = self.observation_len();
                out.par_chunks_mut(observation_len)
                    .zip(listeners)
                    .zip(&blends)
                    .for_each_init(
                        || self.listening_scratch(),
                        |scratch, ((out, listener), blend)| {
                            self.listen_through_responses(sounds, listener, blend, scratch);
                            let (listening, responses) = scratch;
                            self.write_observation(responses, listening, out);
                        },
                    );
            }
            InterpolationMode::Spectrogram => {
                self.ensure_spectrograms(sounds, listeners, &blends);
                self.interpolate_spectrograms(sounds, listeners, &blends, out);
            }
        }
        Ok(())
    }

    /// What each of `listener`'s twelve sub-views hears, by the response-domain interpolation
    /// (whatever the configured mode): per sub-view, the left and right signal of one window.
    pub fn heard_signals(
        &mut self,
        scenes: &[AcousticScene],
        sounds: &SoundBank,
        listener: &ListenerState,
    ) -> Result<Vec<BinauralResponse>, ObservationError> {
        let listeners = std::slice::from_ref(listener);
        self.check(scenes, sounds, listeners)?;
        self.cache.start_batch();
        let blends = self.blends(scenes, listeners);
        self.ensure_responses(scenes, listeners, &blends);
        let mut scratch = self.listening_scratch();
        self.listen_through_responses(sounds, listener, &blends[0], &mut scratch);
        let heard = scratch
            .1
            .iter()
            .map(|response| {
                scratch.0.hear(response);
                let [left, right] = scratch.0.heard();
                BinauralResponse {
                    left: left.to_vec(),
                    right: right.to_vec(),
                }
            })
            .collect();
        Ok(heard)
    }

    /// Writes `listener`'s observation computed at its exact position, without the grid (the
    /// truth the interpolations approximate), to `out` (`[12, rows, columns, 2]`). Uses no
    /// cache.
    pub fn exact_observation(
        &self,
        scenes: &[AcousticScene],
        sounds: &SoundBank,
        listener: &ListenerState,
        out: &mut [f32],
    ) -> Result<(), ObservationError> {
        self.check(scenes, sounds, std::slice::from_ref(listener))?;
        let response = room_impulse_response(
            &scenes[listener.scene],
            &self.acoustics,
            listener.source,
            self.grid.ear(listener.position),
        );
        let responses = render_binaural_directions(
            &response,
            &sub_view_yaws(listener.yaw),
            &self.acoustics,
            &self.head,
        );
        let mut scratch = self.listening_scratch();
        self.set_source(sounds, listener.sound, listener.step, &mut scratch.0);
        self.write_observation(&responses, &mut scratch.0, out);
        Ok(())
    }

    fn check(
        &self,
        scenes: &[AcousticScene],
        sounds: &SoundBank,
        listeners: &[ListenerState],
    ) -> Result<(), ObservationError> {
        if sounds.sample_rate() != self.acoustics.sample_rate {
            return Err(ObservationError::SampleRate {
                sounds: sounds.sample_rate(),
                acoustics: self.acoustics.sample_rate,
            });
        }
        for (index, listener) in listeners.iter().enumerate() {
            if listener.scene >= scenes.len() {
                return Err(ObservationError::UnknownScene {
                    listener: index,
                    scene: listener.scene,
                    scenes: scenes.len(),
                });
            }
            if sounds.sound(listener.sound).is_none() {
                return Err(ObservationError::UnknownSound {
                    listener: index,
                    sound: listener.sound,
                    sounds: sounds.len(),
                });
            }
        }
        Ok(())
    }

    fn spectrogram_len(&self) -> usize {
        self.listening
            .spectrogram
            .binaural_len(self.acoustics.sample_rate)
    }

    /// A listening scratch and room for twelve binaural responses.
    fn listening_scratch(&self) -> (ListeningScratch, Vec<BinauralResponse>) {
        (
            ListeningScratch::new(&self.listening.spectrogram, self.acoustics.sample_rate),
            Vec::new(),
        )
    }

    /// Each listener's cell blend, from ray casts in its scene.
    fn blends(&self, scenes: &[AcousticScene], listeners: &[ListenerState]) -> Vec<CellBlend> {
        listeners
            .par_iter()
            .map(|listener| self.grid.blend(&scenes[listener.scene], listener.position))
            .collect()
    }

    /// Computes the grid responses the blends need that are not cached, each with the rest of
    /// its block ([`ListeningConfig::response_block_points`]), all the points of one source
    /// together: the source's rays are traced once for all of them.
    fn ensure_responses(
        &mut self,
        scenes: &[AcousticScene],
        listeners: &[ListenerState],
        blends: &[CellBlend],
    ) {
        let block = self.listening.response_block_points as i32;
        let mut missing: BTreeMap<(u32, [u32; 3]), BTreeSet<ResponseKey>> = BTreeMap::new();
        for (listener, blend) in listeners.iter().zip(blends) {
            for (point, _) in blend.weighted_corners() {
                let key = ResponseKey::new(listener.scene, listener.source, point);
                if self.cache.touch_response(&key) {
                    continue;
                }
                // The whole block of the missing point, but for what is cached already.
                let corner = GridPoint {
                    x: point.x.div_euclid(block) * block,
                    z: point.z.div_euclid(block) * block,
                };
                for x in corner.x..corner.x + block {
                    for z in corner.z..corner.z + block {
                        let key = ResponseKey {
                            point: GridPoint { x, z },
                            ..key
                        };
                        if !self.cache.touch_response(&key) {
                            missing
                                .entry((key.scene, key.source))
                                .or_default()
                                .insert(key);
                        }
                    }
                }
            }
        }
        // Each source's responses are cached as soon as they are computed, room made for them
        // first: holding a whole batch's new responses beside a full cache would raise the peak
        // of memory by the batch's misses, most when every slot starts an episode at once.
        for keys in missing.into_values() {
            let first = keys.first().expect("groups are not empty");
            let points: Vec<Vec3> = keys
                .iter()
                .map(|key| self.grid.position(key.point))
                .collect();
            let responses = room_impulse_responses(
                &scenes[first.scene as usize],
                &self.acoustics,
                first.source_position(),
                &points,
            );
            self.cache
                .make_room(responses.iter().map(ObservationCache::response_bytes).sum());
            for (key, response) in keys.into_iter().zip(responses) {
                self.cache.insert_response(key, response);
            }
        }
    }

    /// The rounded heading of `yaw` within one sub-view spacing, and the sub-view (of the
    /// twelve directions that start at the rounded heading) that `yaw` faces.
    fn rounded_heading(&self, yaw: f32) -> (u32, usize) {
        let per_sub_view = i64::from(self.listening.headings_per_sub_view());
        let resolution = f64::from(SUB_VIEW_SPACING_RADIANS) / per_sub_view as f64;
        let steps = (f64::from(yaw) / resolution).round() as i64;
        (
            steps.rem_euclid(per_sub_view) as u32,
            steps
                .div_euclid(per_sub_view)
                .rem_euclid(SUB_VIEW_COUNT as i64) as usize,
        )
    }

    /// The yaw of a rounded heading.
    fn heading_yaw(&self, heading: u32) -> f32 {
        heading as f32 * SUB_VIEW_SPACING_RADIANS / self.listening.headings_per_sub_view() as f32
    }

    fn spectrogram_key(
        &self,
        listener: &ListenerState,
        sounds: &SoundBank,
        point: GridPoint,
    ) -> SpectrogramKey {
        let window = self
            .listening
            .spectrogram
            .sample_count(self.acoustics.sample_rate);
        let segments = sounds
            .sound(listener.sound)
            .expect("checked")
            .segment_count(window) as u64;
        SpectrogramKey {
            response: ResponseKey::new(listener.scene, listener.source, point),
            sound: listener.sound,
            segment: (listener.step % segments) as u32,
            heading: self.rounded_heading(listener.yaw).0,
        }
    }

    /// Computes the grid spectrograms the blends need that are not cached; the responses must
    /// be cached.
    fn ensure_spectrograms(
        &mut self,
        sounds: &SoundBank,
        listeners: &[ListenerState],
        blends: &[CellBlend],
    ) {
        // Missing entries grouped by response and heading: one rendering serves every sound.
        let mut missing: BTreeMap<(ResponseKey, u32), BTreeSet<(u16, u32)>> = BTreeMap::new();
        for (listener, blend) in listeners.iter().zip(blends) {
            for (point, _) in blend.weighted_corners() {
                let key = self.spectrogram_key(listener, sounds, point);
                if !self.cache.touch_spectrogram(&key) {
                    missing
                        .entry((key.response, key.heading))
                        .or_default()
                        .insert((key.sound, key.segment));
                }
            }
        }
        let groups: Vec<_> = missing.into_iter().collect();
        // Room for the new entries first, so that the cache stays within its bound, and their
        // buffers from the entries evicted for them where there are some.
        let values = self.observation_len();
        let count: usize = groups.iter().map(|(_, windows)| windows.len()).sum();
        let mut spare_buffers = self
            .cache
            .make_room(count * ObservationCache::spectrogram_bytes(values));
        let mut buffers: Vec<Vec<Vec<f16>>> = groups
            .iter()
            .map(|(_, windows)| {
                windows
                    .iter()
                    .map(|_| {
                        spare_buffers
                            .pop()
                            .unwrap_or_else(|| vec![f16::ZERO; values])
                    })
                    .collect()
            })
            .collect();
        groups.par_iter().zip(&mut buffers).for_each_init(
            || (self.listening_scratch(), vec![0.0; values]),
            |(scratch, spectrograms), (((response_key, heading), windows), buffers)| {
                let response = self.cache.response(response_key).expect("ensured");
                let yaws = sub_view_yaws(self.heading_yaw(*heading));
                let responses =
                    render_binaural_directions(response, &yaws, &self.acoustics, &self.head);
                for (&(sound, segment), buffer) in windows.iter().zip(buffers) {
                    self.set_source(sounds, sound, u64::from(segment), &mut scratch.0);
                    self.write_observation(&responses, &mut scratch.0, spectrograms);
                    for (half, &value) in buffer.iter_mut().zip(spectrograms.iter()) {
                        *half = f16::from_f32(value);
                    }
                }
            },
        );
        for (((response, heading), windows), buffers) in groups.into_iter().zip(buffers) {
            for ((sound, segment), buffer) in windows.into_iter().zip(buffers) {
                let key = SpectrogramKey {
                    response,
                    sound,
                    segment,
                    heading,
                };
                self.cache.insert_spectrogram(key, buffer);
            }
        }
    }

    /// Writes each listener's observation as the weighted sum of its corners' cached
    /// spectrograms, each sub-view from the cached direction it faces.
    fn interpolate_spectrograms(
        &self,
        sounds: &SoundBank,
        listeners: &[ListenerState],
        blends: &[CellBlend],
        out: &mut [f32],
    ) {
        let spectrogram_len = self.spectrogram_len();
        out.par_chunks_mut(self.observation_len())
            .zip(listeners)
            .zip(blends)
            .for_each(|((out, listener), blend)| {
                out.fill(0.0);
                let facing = self.rounded_heading(listener.yaw).1;
                for (point, weight) in blend.weighted_corners() {
                    let key = self.spectrogram_key(listener, sounds, point);
                    let cached = self.cache.spectrogram(&key).expect("ensured");
                    for (sub_view, out) in out.chunks_exact_mut(spectrogram_len).enumerate() {
                        let direction = (facing + sub_view) % SUB_VIEW_COUNT;
                        let cached = &cached[direction * spectrogram_len..][..spectrogram_len];
                        for (value, cached) in out.iter_mut().zip(cached) {
                            *value += weight * cached.to_f32();
                        }
                    }
                }
            });
    }

    /// Renders the corners' responses for `listener`'s twelve exact sub-view headings, blends
    /// them (aligned) at its position into `scratch.1`, and sets its source window.
    fn listen_through_responses(
        &self,
        sounds: &SoundBank,
        listener: &ListenerState,
        blend: &CellBlend,
        scratch: &mut (ListeningScratch, Vec<BinauralResponse>),
    ) {
        let yaws = sub_view_yaws(listener.yaw);
        let corner_responses: Vec<Option<Vec<BinauralResponse>>> = blend
            .corners
            .iter()
            .zip(blend.weights())
            .map(|(&point, weight)| {
                (weight > 0.0).then(|| {
                    let key = ResponseKey::new(listener.scene, listener.source, point);
                    let response = self.cache.response(&key).expect("ensured");
                    render_binaural_directions(response, &yaws, &self.acoustics, &self.head)
                })
            })
            .collect();
        scratch.1 = (0..SUB_VIEW_COUNT)
            .map(|sub_view| {
                let corners = std::array::from_fn(|corner| {
                    corner_responses[corner]
                        .as_ref()
                        .map(|responses| &responses[sub_view])
                });
                interpolate_cell(corners, blend, &self.alignment)
            })
            .collect();
        self.set_source(sounds, listener.sound, listener.step, &mut scratch.0);
    }

    /// Sets the window of `sound` that plays at `step`.
    fn set_source(
        &self,
        sounds: &SoundBank,
        sound: u16,
        step: u64,
        scratch: &mut ListeningScratch,
    ) {
        let sound = sounds.sound(sound).expect("checked");
        let mut window = vec![0.0; scratch.window()];
        let segment = step % sound.segment_count(window.len()) as u64;
        sound.write_segment(segment as usize, &mut window);
        scratch.set_source(&window);
    }

    /// Writes the spectrograms of the set source heard through each of the twelve `responses`
    /// to `out`, one after the other.
    fn write_observation(
        &self,
        responses: &[BinauralResponse],
        scratch: &mut ListeningScratch,
        out: &mut [f32],
    ) {
        for (response, out) in responses
            .iter()
            .zip(out.chunks_exact_mut(self.spectrogram_len()))
        {
            scratch.hear(response);
            scratch.spectrogram(out);
        }
    }
}

/// The headings of the twelve sub-views of a listener facing `yaw`.
fn sub_view_yaws(yaw: f32) -> [f32; SUB_VIEW_COUNT] {
    std::array::from_fn(|sub_view| yaw + sub_view as f32 * SUB_VIEW_SPACING_RADIANS)
}
