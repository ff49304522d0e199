//! The direct sound and the specular early reflections by image sources.

use glam::Vec3;
use rayon::prelude::*;

use super::acoustic_scene::SURFACE_EPSILON;
use super::{
    AcousticScene, AcousticsConfig, Arrival, BAND_COUNT, BandValues, MAX_IMAGE_SOURCE_ORDER,
};

/// Paths shorter than this count as this long, so that a source at the listener stays finite,
/// metres.
const MIN_PATH_LENGTH: f32 = 0.1;

/// How far the hit of a traced-back path may lie from its reflection point on the plane, metres.
const REFLECTION_POINT_TOLERANCE: f32 = 1e-3;

const MAX_ORDER: usize = MAX_IMAGE_SOURCE_ORDER as usize;

/// A sequence of planes a specular path from the source reflects in, in order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub(crate) struct ReflectionSequence {
    length: u8,
    planes: [u32; MAX_ORDER],
}

impl ReflectionSequence {
    fn planes(&self) -> &[u32] {
        &self.planes[..self.length as usize]
    }

    /// The same path walked the other way.
    fn reversed(mut self) -> Self {
        self.planes[..self.length as usize].reverse();
        self
    }
}

/// The distinct plane sequences, up to the image-source order, that specular rays from `origin`
/// follow, sorted; for the listener's end, `reversed` turns them into sequences walked from the
/// source.
pub(crate) fn discovered_sequences(
    scene: &AcousticScene,
    config: &AcousticsConfig,
    origin: Vec3,
    reversed: bool,
) -> Vec<ReflectionSequence> {
    if config.image_source_order == 0 || scene.plane_count() == 0 {
        return Vec::new();
    }
    let ray_count = config.image_source_search_rays;
    let mut sequences = (0..ray_count)
        .into_par_iter()
        .fold(Vec::new, |mut sequences, index| {
            let direction = fibonacci_direction(index, ray_count);
            follow_specular_ray(scene, config, origin, direction, |sequence| {
                sequences.push(if reversed {
                    sequence.reversed()
                } else {
                    sequence
                });
            });
            sequences
        })
        .reduce(Vec::new, |mut all, part| {
            all.extend(part);
            all
        });
    sequences.sort_unstable();
    sequences.dedup();
    sequences
}

/// The direct sound and every valid image source up to the configured order, in no particular
/// (but deterministic) order. The candidate image sources are `source_sequences` (from
/// [`discovered_sequences`] at the source) and the sequences specular rays from the listener
/// follow, walked backwards: found from both ends, the search is the same both ways.
pub(crate) fn early_arrivals(
    scene: &AcousticScene,
    config: &AcousticsConfig,
    source: Vec3,
    source_sequences: &[ReflectionSequence],
    listener: Vec3,
) -> Vec<Arrival> {
    let air = config.air_energy_attenuation();
    let max_length = config.max_path_length();
    let mut arrivals = Vec::new();
    let direct_length = (source - listener).length();
    if direct_length <= max_length && scene.is_unobstructed(listener, source) {
        arrivals.push(arrival(
            source - listener,
            [1.0; BAND_COUNT],
            0,
            config.speed_of_sound,
            &air,
        ));
    }
    let mut candidates = discovered_sequences(scene, config, listener, true);
    candidates.extend_from_slice(source_sequences);
    candidates.sort_unstable();
    candidates.dedup();
    let reflected: Vec<Option<Arrival>> = candidates
        .par_iter()
        .map(|sequence| {
            let path = trace_back(scene, sequence.planes(), source, listener, max_length)?;
            Some(arrival(
                path.image - listener,
                path.reflectance,
                sequence.length as u32,
                config.speed_of_sound,
                &air,
            ))
        })
        .collect();
    arrivals.extend(reflected.into_iter().flatten());
    arrivals
}

/// The arrival over a path from the listener toward `image` after reflections that left
/// `reflectance` of the energy per band.
fn arrival(
    to_image: Vec3,
    reflectance: BandValues,
    order: u32,
    speed_of_sound: f32,
    air: &BandValues,
) -> Arrival {
    let length = to_image.length();
    let spreading = 1.0 / length.max(MIN_PATH_LENGTH);
    let mut amplitude = [0.0; BAND_COUNT];
    for band in 0..BAND_COUNT {
        amplitude[band] = (reflectance[band] * (-air[band] * length).exp()).sqrt() * spreading;
    }
    Arrival {
        time_seconds: length / speed_of_sound,
        amplitude,
        direction: to_image.normalize_or_zero(),
        order,
    }
}

/// Direction `index` of `count` spread evenly over the sphere (a Fibonacci lattice).
pub(crate) fn fibonacci_direction(index: u32, count: u32) -> Vec3 {
    let golden_angle = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    let y = 1.0 - (2 * index + 1) as f32 / count as f32;
    let radius = (1.0 - y * y).max(0.0).sqrt();
    let (sin, cos) = (index as f32 * golden_angle).sin_cos();
    Vec3::new(radius * cos, y, radius * sin)
}

/// Follows a specular ray for up to the image-source order reflections and gives the sequence of
/// planes reflected in so far after each reflection.
fn follow_specular_ray(
    scene: &AcousticScene,
    config: &AcousticsConfig,
    mut origin: Vec3,
    mut direction: Vec3,
    mut visit: impl FnMut(ReflectionSequence),
) {
    let mut sequence = ReflectionSequence {
        length: 0,
        planes: [0; MAX_ORDER],
    };
    let mut remaining = config.max_path_length();
    let mut leaving = None;
    for _ in 0..config.image_source_order {
        let Some(hit) = scene.cast_ray_leaving(origin, direction, remaining, leaving) else {
            return;
        };
        let triangle = scene.triangle(hit.triangle);
        sequence.planes[sequence.length as usize] = triangle.plane;
        sequence.length += 1;
        leaving = Some(triangle.plane);
        visit(sequence);
        remaining -= hit.distance;
        origin += direction * hit.distance;
        direction -= 2.0 * direction.dot(triangle.normal) * triangle.normal;
    }
}

/// A valid specular path: the last image source and the energy the reflections left per band.
struct ReflectedPath {
    image: Vec3,
    reflectance: BandValues,
}

/// Checks the image source of `planes` (in the order the sound meets them) by tracing its path
/// back from the listener: every image must lie in front of its plane, every segment toward an
/// image must first hit a triangle of that image's plane at the plane, and the last segment must
/// reach the source unobstructed.
fn trace_back(
    scene: &AcousticScene,
    planes: &[u32],
    source: Vec3,
    listener: Vec3,
    max_length: f32,
) -> Option<ReflectedPath> {
    let mut images = [source; MAX_ORDER + 1];
    for (order, &plane) in planes.iter().enumerate() {
        let plane = scene.plane(plane);
        if plane.signed_distance(images[order]) <= SURFACE_EPSILON {
            return None;
        }
        images[order + 1] = plane.mirror(images[order]);
    }
    let image = images[planes.len()];
    if (image - listener).length() > max_length {
        return None;
    }
    let mut reflectance = [1.0; BAND_COUNT];
    let mut point = listener;
    for (order, &plane_index) in planes.iter().enumerate().rev() {
        let plane = scene.plane(plane_index);
        let direction = (images[order + 1] - point).normalize();
        let approach = -plane.normal.dot(direction);
        let distance = plane.signed_distance(point) / approach;
        if !(approach > 0.0 && distance > SURFACE_EPSILON) {
            return None;
        }
        let hit = scene.cast_ray(point, direction, distance + REFLECTION_POINT_TOLERANCE)?;
        let triangle = scene.triangle(hit.triangle);
        if triangle.plane != plane_index
            || (hit.distance - distance).abs() > REFLECTION_POINT_TOLERANCE
        {
            return None;
        }
        for (value, reflected) in reflectance.iter_mut().zip(triangle.reflectance) {
            *value *= reflected;
        }
        point += direction * distance;
    }
    scene
        .is_unobstructed(point, source)
        .then_some(ReflectedPath { image, reflectance })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fibonacci_directions_are_unit_and_balanced() {
        let count = 500;
        let mut sum = Vec3::ZERO;
        for index in 0..count {
            let direction = fibonacci_direction(index, count);
            assert!((direction.length() - 1.0).abs() < 1e-5);
            sum += direction;
        }
        assert!(sum.length() / (count as f32) < 0.01);
    }
}
