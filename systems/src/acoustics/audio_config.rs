//! The `[audio]` settings of a simulation: how responses are computed, how observations are
//! made, what plays in each episode and which sounds come from WAV files.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};
use vxn_components::ConfigError;

use super::{
    AcousticsConfig, HeadModel, HrtfError, ListeningConfig, MeasuredHead, SoundBank, SoundError,
    SphericalHead,
};

/// The background setting that plays each episode's sounding object's own category sound.
pub const OBJECT_BACKGROUND: &str = "object";
/// The background setting under which episodes of tasks other than audio-goal are silent.
pub const SILENT_BACKGROUND: &str = "silent";

/// Binaural audio observations for every slot: present in a scenario as its `[audio]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AudioConfig {
    /// How room impulse responses are computed from the scene's geometry.
    pub acoustics: AcousticsConfig,
    /// The listening grid, its interpolation, the cache and the spectrograms.
    pub listening: ListeningConfig,
    /// What plays in episodes of tasks other than audio-goal, from the episode's sounding object:
    /// `"object"` (its category's sound), `"silent"` (nothing; the observation is all zeros), or
    /// the name of a sound in the bank (a background such as `"fan_hum"`, or a category's).
    /// Audio-goal episodes always hear their target's sound.
    pub background: String,
    /// Sounds read from WAV files instead of being synthesised, by name (an object category such
    /// as `"chair"`, or a background): the file must be sampled at `acoustics.sample_rate`.
    pub sounds: BTreeMap<String, PathBuf>,
    /// A SOFA file of head-related impulse responses the listeners hear through (for example
    /// the MIT KEMAR set Debian's `libmysofa1` installs as
    /// `/usr/share/libmysofa/MIT_KEMAR_normal_pinna.sofa`); absent: the spherical head.
    pub hrtf: Option<PathBuf>,
}

impl Default for AudioConfig {
    fn default() -> Self {
        Self {
            acoustics: AcousticsConfig::default(),
            listening: ListeningConfig::default(),
            background: OBJECT_BACKGROUND.to_owned(),
            sounds: BTreeMap::new(),
            hrtf: None,
        }
    }
}

/// What plays in an episode of a task other than audio-goal.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BackgroundSound {
    /// The episode's sounding object plays its category's sound.
    Object,
    /// Nothing plays.
    Silent,
    /// The episode's sounding object plays this sound of the bank.
    Sound(u16),
}

impl AudioConfig {
    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected. Sound files are checked when the bank is built ([`Self::sound_bank`]).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.acoustics
            .validate()
            .map_err(|error| error.within("acoustics"))?;
        self.listening
            .validate(self.acoustics.sample_rate)
            .map_err(|error| error.within("listening"))?;
        let bank = SoundBank::synthesized(self.acoustics.sample_rate)
            .map_err(|error| ConfigError::new("acoustics.sample_rate", error.to_string()))?;
        self.background_in(&bank).map(|_| ())
    }

    /// The head the listeners hear through: [`Self::hrtf`]'s measured responses at the
    /// acoustics' sample rate, or the spherical head.
    pub fn head_model(&self) -> Result<HeadModel, HrtfError> {
        Ok(match &self.hrtf {
            Some(path) => HeadModel::Measured(Box::new(MeasuredHead::open(
                path,
                self.acoustics.sample_rate,
            )?)),
            None => HeadModel::Spherical(SphericalHead::new(self.acoustics.speed_of_sound)),
        })
    }

    /// The sound bank: every sound synthesised at the sample rate, with the configured WAV files
    /// in place of the sounds they name.
    pub fn sound_bank(&self) -> Result<SoundBank, SoundError> {
        SoundBank::synthesized(self.acoustics.sample_rate)?.with_overrides(&self.sounds)
    }

    /// What [`Self::background`] names in `bank`; on failure the key and what was expected.
    pub fn background_in(&self, bank: &SoundBank) -> Result<BackgroundSound, ConfigError> {
        match self.background.as_str() {
            OBJECT_BACKGROUND => Ok(BackgroundSound::Object),
            SILENT_BACKGROUND => Ok(BackgroundSound::Silent),
            name => bank.id_of(name).map(BackgroundSound::Sound).ok_or_else(|| {
                ConfigError::new(
                    "background",
                    format!(
                        "expected \"{OBJECT_BACKGROUND}\", \"{SILENT_BACKGROUND}\" or the name of \
                         a sound (an object category or {}), found {name:?}",
                        super::BACKGROUND_SOUND_NAMES.join(", ")
                    ),
                )
            }),
        }
    }
}
