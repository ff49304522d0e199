//! The knobs of audio observations: the listening grid, the interpolation between its points,
//! the cache and the spectrograms.

use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError};

use super::SpectrogramConfig;

/// How observations between listening points are interpolated.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InterpolationMode {
    /// The paper's method (the reference): the corners' binaural responses are rendered for the
    /// listener's exact headings, aligned by dynamic time warping and interpolated, and the
    /// source is heard through the result. Every observation convolves and transforms anew.
    Response,
    /// The fast mode: the corners' spectrograms (the source heard through each corner's own
    /// responses, for the twelve directions of the heading's family) are cached and
    /// interpolated bilinearly.
    #[default]
    Spectrogram,
}

/// How binaural observations are made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ListeningConfig {
    /// Spacing of the listening grid responses are computed on, metres (SoundSpaces: 0.5).
    pub grid_spacing: f32,
    /// Height of the ears above the floor, metres.
    pub listener_height: f32,
    /// How positions between grid points are interpolated.
    pub interpolation: InterpolationMode,
    /// Grid responses are computed in square blocks of this many points a side, aligned to the
    /// grid: a missing point brings its whole block, whose listeners share the source's rays
    /// (which cost most of a response). 1 computes only the points needed.
    pub response_block_points: u32,
    /// The leading part of each response that is aligned by dynamic time warping before the
    /// response-domain interpolation, seconds: the direct sound and the early reflections.
    pub alignment_seconds: f32,
    /// Headings are rounded to this many degrees, which must divide 30, so that all headings of
    /// an episode (its start heading plus multiples of 30°) and of episodes whose start headings
    /// round alike share cached spectrograms. At 1° an ear's delay changes by less than 5 µs, a
    /// tenth of a sample at 16 kHz. Only the spectrogram interpolation rounds.
    pub heading_resolution_degrees: f32,
    /// The most memory the cache of responses and spectrograms keeps, mebibytes. Entries used
    /// least recently are evicted beyond it; one batch of observations may need more, for its
    /// own entries are kept until it is done.
    pub cache_mebibytes: u64,
    /// How the heard signals become spectrograms.
    pub spectrogram: SpectrogramConfig,
}

impl Default for ListeningConfig {
    fn default() -> Self {
        Self {
            grid_spacing: 0.5,
            listener_height: 1.5,
            interpolation: InterpolationMode::default(),
            response_block_points: 8,
            alignment_seconds: 0.1,
            heading_resolution_degrees: 1.0,
            cache_mebibytes: 3 * 1024,
            spectrogram: SpectrogramConfig::default(),
        }
    }
}

impl ListeningConfig {
    /// Checks value ranges for signals at `sample_rate`; on failure gives the key (relative to
    /// the table) and what was expected.
    pub fn validate(&self, sample_rate: u32) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        let positive = [
            ("grid_spacing", self.grid_spacing),
            ("listener_height", self.listener_height),
        ];
        for (key, value) in positive {
            checks.positive(key, f64::from(value));
        }
        if self.response_block_points == 0 {
            checks.fail("response_block_points", "expected at least 1, found 0");
        }
        if !(self.alignment_seconds.is_finite() && self.alignment_seconds >= 0.0) {
            checks.fail(
                "alignment_seconds",
                format!(
                    "expected a duration of at least 0 s, found {}",
                    self.alignment_seconds
                ),
            );
        }
        let divisions = 30.0 / self.heading_resolution_degrees;
        if !(divisions.is_finite()
            && divisions >= 1.0
            && (divisions - divisions.round()).abs() < 1e-3)
        {
            checks.fail(
                "heading_resolution_degrees",
                format!(
                    "expected a divisor of 30, found {}",
                    self.heading_resolution_degrees
                ),
            );
        }
        checks.nested("spectrogram", self.spectrogram.validate(sample_rate));
        checks.finish()
    }

    /// The rounded headings per 30°.
    pub(crate) fn headings_per_sub_view(&self) -> u32 {
        (30.0 / self.heading_resolution_degrees).round() as u32
    }
}
