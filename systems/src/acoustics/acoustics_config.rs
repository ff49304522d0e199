//! The knobs of room acoustic simulation.

use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError};

use super::{BAND_COUNT, BandValues};

/// The highest image-source order a configuration may ask for.
pub const MAX_IMAGE_SOURCE_ORDER: u32 = 6;

/// Attenuation of sound by air per octave band of [`vxn_components::OCTAVE_BANDS_HZ`], decibels
/// per metre, at 20 °C, 50 % relative humidity and 101.325 kPa, computed from the formulas of
/// ISO 9613-1:1993 at the band centre frequencies.
pub const AIR_ATTENUATION_DB_PER_METRE: BandValues =
    [0.000_44, 0.001_31, 0.002_73, 0.004_66, 0.009_89, 0.029_67];

/// How room impulse responses are computed and rendered.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AcousticsConfig {
    /// Sample rate of rendered impulse responses, hertz.
    pub sample_rate: u32,
    /// Speed of sound, metres per second.
    pub speed_of_sound: f32,
    /// Length of every response, seconds: arrivals and tail energy later than this are dropped.
    pub max_duration_seconds: f32,
    /// Highest reflection order of the image-source part (exact specular early reflections);
    /// the ray-traced tail carries the energy of every path with more reflections. At most
    /// [`MAX_IMAGE_SOURCE_ORDER`].
    pub image_source_order: u32,
    /// Specular rays shot from the source and from the listener to find the reflection
    /// sequences worth checking as image sources. Images whose reflection beam is narrower than
    /// the spacing of these rays can be missed.
    pub image_source_search_rays: u32,
    /// Rays traced from the source for the late reverberant tail (zero: no tail).
    pub ray_count: u32,
    /// Radius of the sphere around the listener that collects the tail's rays, metres; only its
    /// part in sight of the listener counts. A wider sphere catches more rays (a smoother tail
    /// from fewer rays) but blurs the tail over more space and time (`radius / c` either way).
    pub listener_radius: f32,
    /// How long the tail's rays are followed, seconds; the envelope after that continues along
    /// the decay of the energy the rays still carry (see [`super::room_impulse_response`]).
    /// From [`Self::max_duration_seconds`] up, the rays are followed to the response's end.
    pub ray_trace_seconds: f32,
    /// Width of the bins of the tail's energy envelope, seconds.
    pub histogram_bin_seconds: f32,
    /// A tail ray stops once its energy has fallen this many decibels in every band.
    pub ray_energy_floor_db: f32,
    /// Once a tail ray's energy has fallen this many decibels in every band, it plays Russian
    /// roulette at each reflection: it goes on with a probability proportional to its energy,
    /// carrying the energy of the rays that stopped, so the tail's expected energy is unchanged
    /// while fewer rays are traced through the late decay (whose estimate gets noisier).
    /// Above [`Self::ray_energy_floor_db`]: no roulette.
    pub ray_roulette_db: f32,
    /// Whether air absorbs sound ([`AIR_ATTENUATION_DB_PER_METRE`]).
    pub air_absorption: bool,
    /// Seed of the tail's ray directions, of its scattering draws and of the noise its rendering
    /// is shaped from.
    pub seed: u64,
}

impl Default for AcousticsConfig {
    fn default() -> Self {
        Self {
            sample_rate: 16_000,
            speed_of_sound: 343.0,
            max_duration_seconds: 1.0,
            image_source_order: 3,
            image_source_search_rays: 1000,
            ray_count: 300,
            listener_radius: 1.5,
            ray_trace_seconds: 0.25,
            histogram_bin_seconds: 0.004,
            ray_energy_floor_db: 60.0,
            ray_roulette_db: 30.0,
            air_absorption: true,
            seed: 0,
        }
    }
}

impl AcousticsConfig {
    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        if !(1..=384_000).contains(&self.sample_rate) {
            checks.fail(
                "sample_rate",
                format!(
                    "expected a rate from 1 to 384000 Hz, found {}",
                    self.sample_rate
                ),
            );
        }
        let positive = [
            ("speed_of_sound", self.speed_of_sound),
            ("listener_radius", self.listener_radius),
            ("histogram_bin_seconds", self.histogram_bin_seconds),
            ("ray_trace_seconds", self.ray_trace_seconds),
            ("ray_energy_floor_db", self.ray_energy_floor_db),
            ("ray_roulette_db", self.ray_roulette_db),
        ];
        for (key, value) in positive {
            checks.positive(key, f64::from(value));
        }
        if !(self.max_duration_seconds > 0.0 && self.max_duration_seconds <= 60.0) {
            checks.fail(
                "max_duration_seconds",
                format!(
                    "expected a duration above 0 and at most 60 s, found {}",
                    self.max_duration_seconds
                ),
            );
        }
        if self.histogram_bin_seconds > self.max_duration_seconds {
            checks.fail(
                "histogram_bin_seconds",
                format!(
                    "expected at most max_duration_seconds ({}), found {}",
                    self.max_duration_seconds, self.histogram_bin_seconds
                ),
            );
        }
        // The decay after the traced time is fitted over the second half of the traced bins.
        if self.ray_trace_seconds < 4.0 * self.histogram_bin_seconds {
            checks.fail(
                "ray_trace_seconds",
                format!(
                    "expected at least four histogram bins ({} s), found {}",
                    4.0 * self.histogram_bin_seconds,
                    self.ray_trace_seconds
                ),
            );
        }
        if self.image_source_order > MAX_IMAGE_SOURCE_ORDER {
            checks.fail(
                "image_source_order",
                format!(
                    "expected an order from 0 to {MAX_IMAGE_SOURCE_ORDER}, found {}",
                    self.image_source_order
                ),
            );
        }
        checks.finish()
    }

    /// Samples in a rendered response.
    pub fn sample_count(&self) -> usize {
        (self.max_duration_seconds * self.sample_rate as f32).round() as usize
    }

    /// How long tail rays are followed, seconds: at most the response's length.
    pub(crate) fn traced_seconds(&self) -> f32 {
        self.ray_trace_seconds.min(self.max_duration_seconds)
    }

    /// The longest path a response keeps, metres.
    pub(crate) fn max_path_length(&self) -> f32 {
        self.max_duration_seconds * self.speed_of_sound
    }

    /// Per band, the coefficient `m` such that air leaves `exp(-m · d)` of the sound energy
    /// after `d` metres (zero with air absorption off).
    pub(crate) fn air_energy_attenuation(&self) -> BandValues {
        let mut attenuation = [0.0; BAND_COUNT];
        if self.air_absorption {
            for (coefficient, decibels) in attenuation.iter_mut().zip(AIR_ATTENUATION_DB_PER_METRE)
            {
                *coefficient = decibels * std::f32::consts::LN_10 / 10.0;
            }
        }
        attenuation
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        assert_eq!(AcousticsConfig::default().validate(), Ok(()));
    }

    #[test]
    fn invalid_values_name_their_key() {
        let key_of = |config: AcousticsConfig| config.validate().unwrap_err().key.unwrap();
        let zero_rate = AcousticsConfig {
            sample_rate: 0,
            ..AcousticsConfig::default()
        };
        assert_eq!(key_of(zero_rate), "sample_rate");
        let no_sound = AcousticsConfig {
            speed_of_sound: 0.0,
            ..AcousticsConfig::default()
        };
        assert_eq!(key_of(no_sound), "speed_of_sound");
        let endless = AcousticsConfig {
            max_duration_seconds: f32::INFINITY,
            ..AcousticsConfig::default()
        };
        assert_eq!(key_of(endless), "max_duration_seconds");
        let deep = AcousticsConfig {
            image_source_order: MAX_IMAGE_SOURCE_ORDER + 1,
            ..AcousticsConfig::default()
        };
        assert_eq!(key_of(deep), "image_source_order");
        let glimpse = AcousticsConfig {
            ray_trace_seconds: 0.01,
            ..AcousticsConfig::default()
        };
        assert_eq!(key_of(glimpse), "ray_trace_seconds");
    }

    #[test]
    fn air_attenuation_grows_with_frequency_and_vanishes_when_off() {
        let on = AcousticsConfig::default().air_energy_attenuation();
        assert!(on.windows(2).all(|pair| pair[0] < pair[1]));
        // 4.66 dB/km at 1 kHz is ISO 9613-1's tabulated value at 20 °C and 50 % humidity.
        let one_kilometre_db = 10.0 * (-on[3] * 1000.0).exp().log10();
        assert!((one_kilometre_db + 4.66).abs() < 0.01);
        let off = AcousticsConfig {
            air_absorption: false,
            ..AcousticsConfig::default()
        };
        assert_eq!(off.air_energy_attenuation(), [0.0; BAND_COUNT]);
    }
}
