use anyhow::Context;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use vxn_components::{OCTAVE_BANDS_HZ, Room, RoomType, Scene};
use vxn_systems::acoustics::{
    AcousticScene, AcousticsConfig, AudioConfig, BAND_COUNT, reverberation_times,
    room_impulse_response,
};
use vxn_systems::scene::SceneLibrary;

use crate::scenario::ScenarioFile;

/// Height of the source and the microphone above the floor, metres (ISO 3382-2 asks for
/// microphones 1.2 m up, the ear height of a seated listener).
const MEASUREMENT_HEIGHT: f32 = 1.2;
/// The least length of the measured responses, seconds: a decay of T60 up to 3.4 s falls the
/// 35 dB the measurement needs within it.
const MEASURED_SECONDS: f32 = 2.0;
/// Where the source and the microphone stand, as fractions of the room's interior along x and
/// z, tried in order until a pair sees each other: across the room, as a measurement spreads
/// them, away from the walls.
const POSITION_PAIRS: [([f32; 2], [f32; 2]); 4] = [
    ([0.3, 0.3], [0.7, 0.7]),
    ([0.7, 0.3], [0.3, 0.7]),
    ([0.3, 0.5], [0.7, 0.5]),
    ([0.5, 0.3], [0.5, 0.7]),
];
/// The reverberation time of furnished rooms in homes, seconds, beside which the command prints
/// its own: about 0.4–0.6 s, from C. Díaz and A. Pedrero, "The reverberation time of furnished
/// rooms in dwellings", Applied Acoustics 66 (2005) 945–956, whose later survey of 11,457
/// furnished bedrooms and living rooms (Building Acoustics 15, 2008) found it alike in both
/// and falling fairly uniformly with frequency.
const FURNISHED_HOMES_SECONDS: (f32, f32) = (0.4, 0.6);

/// One room's measured reverberation times.
struct RoomMeasurement {
    room_type: RoomType,
    /// Per octave band, seconds; `None` where the decay did not fall far enough to be measured.
    seconds: [Option<f32>; BAND_COUNT],
}

/// Measures the reverberation time (T20 by Schroeder's backward integration, ISO 3382-1) of
/// every room of the scenario's houses from the engine's own room impulse responses, and prints
/// per room type and octave band the median and the range over rooms, beside that of furnished
/// homes. Uses the scenario's `[audio.acoustics]` settings (or the defaults), with responses at
/// least [`MEASURED_SECONDS`] long.
pub fn acoustics(source: &ScenarioFile) -> anyhow::Result<()> {
    let scenario = source.load()?;
    let mut config = scenario
        .audio
        .as_ref()
        .map_or_else(AudioConfig::default, Clone::clone)
        .acoustics;
    config.max_duration_seconds = config.max_duration_seconds.max(MEASURED_SECONDS);
    let library = SceneLibrary::build(&scenario.world, scenario.seed)
        .map_err(vxn_components::ConfigError::from)?;
    let per_scene = library
        .scenes
        .par_iter()
        .map(|scene| measure_rooms(scene, &config))
        .collect::<anyhow::Result<Vec<Vec<RoomMeasurement>>>>()?;
    let measurements: Vec<RoomMeasurement> = per_scene.into_iter().flatten().collect();
    print_table(&measurements, library.scenes.len());
    Ok(())
}

/// The reverberation times of every room of `scene` in which a source and a microphone of
/// [`POSITION_PAIRS`] see each other.
fn measure_rooms(scene: &Scene, config: &AcousticsConfig) -> anyhow::Result<Vec<RoomMeasurement>> {
    let acoustic = AcousticScene::from_scene(scene)
        .with_context(|| format!("scene {}: no acoustic model", scene.name))?;
    Ok(scene
        .rooms
        .iter()
        .filter_map(|room| {
            let (source, microphone) = POSITION_PAIRS
                .iter()
                .map(|&(source, microphone)| (point_in(room, source), point_in(room, microphone)))
                .find(|&(source, microphone)| acoustic.is_unobstructed(source, microphone))?;
            let response = room_impulse_response(&acoustic, config, source, microphone);
            Some(RoomMeasurement {
                room_type: room.room_type,
                seconds: reverberation_times(&response),
            })
        })
        .collect())
}

/// The point at `fractions` of `room`'s interior along x and z, [`MEASUREMENT_HEIGHT`] up.
fn point_in(room: &Room, fractions: [f32; 2]) -> Vec3 {
    let floor = room.bounds.min + room.bounds.size() * Vec2::from(fractions);
    Vec3::new(floor.x, MEASUREMENT_HEIGHT, floor.y)
}

/// Prints one row per room type: the number of rooms measured, then per octave band the median
/// and the range of their reverberation times.
fn print_table(measurements: &[RoomMeasurement], house_count: usize) {
    println!(
        "Reverberation time T20 (ISO 3382-1, Schroeder's backward integration) of the rooms of \
         {house_count} houses, from the engine's room impulse responses: median (range) over the \
         rooms, seconds"
    );
    print!("{:<12} {:>5}", "room_type", "rooms");
    for band in OCTAVE_BANDS_HZ {
        print!(" {:>16}", format!("{band} Hz"));
    }
    println!();
    for room_type in RoomType::ALL {
        let rooms: Vec<&RoomMeasurement> = measurements
            .iter()
            .filter(|measurement| measurement.room_type == room_type)
            .collect();
        if rooms.is_empty() {
            continue;
        }
        print!("{:<12} {:>5}", room_type.name(), rooms.len());
        for band in 0..BAND_COUNT {
            let mut seconds: Vec<f32> =
                rooms.iter().filter_map(|room| room.seconds[band]).collect();
            seconds.sort_by(f32::total_cmp);
            let cell = match (seconds.first(), seconds.last()) {
                (Some(low), Some(high)) => {
                    format!("{:.2} ({low:.2}–{high:.2})", median(&seconds))
                }
                _ => "–".to_owned(),
            };
            print!(" {cell:>16}");
        }
        println!();
    }
    let (low, high) = FURNISHED_HOMES_SECONDS;
    println!(
        "Furnished homes: {low}–{high} s, falling with frequency (Díaz & Pedrero, \"The \
         reverberation time of furnished rooms in dwellings\", Applied Acoustics 66, 2005: \
         bedrooms and living rooms)"
    );
}

/// The median of sorted, non-empty `values`.
fn median(values: &[f32]) -> f32 {
    let middle = values.len() / 2;
    if values.len().is_multiple_of(2) {
        0.5 * (values[middle - 1] + values[middle])
    } else {
        values[middle]
    }
}
