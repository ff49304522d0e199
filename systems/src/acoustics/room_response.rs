//! The hybrid room impulse response: discrete early arrivals plus a late energy envelope.

use glam::Vec3;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{AcousticScene, AcousticsConfig, BAND_COUNT, BandValues, image_sources, ray_tracer};

/// One discrete arrival of sound at the listener: the direct sound or a specular reflection.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Arrival {
    /// When the sound arrives after the source emits an impulse, seconds.
    pub time_seconds: f32,
    /// Pressure amplitude per octave band, relative to the source's amplitude at 1 m: the product
    /// of the reflections' amplitude reflectances `√(1 − α)`, air attenuation, and `1 / d` for a
    /// path of length `d`.
    pub amplitude: BandValues,
    /// Unit vector from the listener toward where the sound comes from (zero for a source at the
    /// listener).
    pub direction: Vec3,
    /// The number of reflections on the path (0 for the direct sound).
    pub order: u32,
}

/// The late reverberant tail as sound energy arriving at the listener per time bin and octave
/// band, in the units of squared [`Arrival::amplitude`]s. It holds every path with more
/// reflections than the image-source order and is taken to be diffuse (no direction).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyEnvelope {
    /// Width of a bin, seconds; bin `i` covers `[i, i + 1) · bin_seconds`.
    pub bin_seconds: f32,
    /// Energy per bin and band.
    pub band_energy: Vec<BandValues>,
}

impl EnergyEnvelope {
    /// The energy of each band summed over time.
    pub fn total_energy(&self) -> BandValues {
        let mut total = [0.0; BAND_COUNT];
        for bin in &self.band_energy {
            for (sum, energy) in total.iter_mut().zip(bin) {
                *sum += energy;
            }
        }
        total
    }
}

/// A room impulse response from a point source to a point listener, before rendering: the exact
/// early arrivals and the statistical late tail.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RoomResponse {
    /// The direct sound (when unoccluded) and the valid image sources, by arrival time.
    pub arrivals: Vec<Arrival>,
    /// The late reverberant tail.
    pub tail: EnergyEnvelope,
    /// Length of the response, seconds (the configured maximum duration).
    pub duration_seconds: f32,
}

/// The room impulse response from `source` to `listener` in `scene`, by the hybrid method:
///
/// 1. the direct path, when no triangle blocks the segment between them (there is no
///    diffraction: sound around an obstacle only comes by reflection);
/// 2. image sources (Allen & Berkley 1979, generalised to polyhedra by Borish 1984) up to
///    [`AcousticsConfig::image_source_order`]: each mirrors the previous one in a plane of the
///    mesh, and counts only when the path traced back from the listener hits the actual triangles
///    of its planes, in order, with unobstructed segments. The sequences of planes tried are those
///    that specular rays from the source or the listener follow (ray-traced image sources, as in
///    Vorländer's "Auralization", 2008), which keeps the search linear in the number of rays
///    instead of exponential in the order, and makes it the same both ways (reciprocal). Images
///    keep the whole specular energy `1 − α` of their reflections (scattering only redirects the
///    tail's rays), so that the image sources and the tail each count the energy of their
///    reflection orders once;
/// 3. stochastic ray tracing (Kuttruff, Vorländer) for the late tail: rays leave the source in
///    evenly spread directions (turned at random), reflect specularly or (with the material's
///    scattering probability) diffusely, lose `α` of their energy per band at every reflection
///    and air absorption along the way, and deposit energy in the tail's histogram while they
///    cross the part of a sphere around the listener that the listener sees, once they have
///    reflected more often than the image-source order. Rays whose energy has fallen by
///    [`AcousticsConfig::ray_roulette_db`] play Russian roulette (which keeps the expected
///    energy), and stop below [`AcousticsConfig::ray_energy_floor_db`] or after
///    [`AcousticsConfig::ray_trace_seconds`]. Past that time, each band of the envelope
///    continues along the exponential decay fitted to the energy all rays still carried over the
///    second half of the traced time, at the listener's share of it over the same bins: once
///    the field is mixed, the tail everywhere decays as the room's energy does.
///
/// The result is deterministic for a given `config.seed` whatever the number of threads.
///
/// # Panics
///
/// When `config` does not pass [`AcousticsConfig::validate`].
pub fn room_impulse_response(
    scene: &AcousticScene,
    config: &AcousticsConfig,
    source: Vec3,
    listener: Vec3,
) -> RoomResponse {
    let mut responses = room_impulse_responses(scene, config, source, &[listener]);
    responses.pop().expect("one response per listener")
}

/// The responses from `source` to each of `listeners`, bit for bit those of
/// [`room_impulse_response`], but with the source's rays (the tail's and the image-source
/// search's) traced once for all listeners, which makes a batch much cheaper per response.
///
/// # Panics
///
/// When `config` does not pass [`AcousticsConfig::validate`].
pub fn room_impulse_responses(
    scene: &AcousticScene,
    config: &AcousticsConfig,
    source: Vec3,
    listeners: &[Vec3],
) -> Vec<RoomResponse> {
    if let Err(error) = config.validate() {
        panic!("invalid acoustics config, {error}");
    }
    let source_sequences = image_sources::discovered_sequences(scene, config, source, false);
    let tails = ray_tracer::late_tails(scene, config, source, listeners);
    listeners
        .par_iter()
        .zip(tails)
        .map(|(&listener, tail)| {
            let mut arrivals =
                image_sources::early_arrivals(scene, config, source, &source_sequences, listener);
            arrivals.sort_by(|a, b| a.time_seconds.total_cmp(&b.time_seconds));
            RoomResponse {
                arrivals,
                tail,
                duration_seconds: config.max_duration_seconds,
            }
        })
        .collect()
}
