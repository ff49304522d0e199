//! The late reverberant tail by stochastic ray tracing.

use std::f32::consts::{PI, TAU};

use glam::{Quat, Vec3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use rayon::prelude::*;

use super::image_sources::fibonacci_direction;
use super::{AcousticScene, AcousticsConfig, BAND_COUNT, BandValues, EnergyEnvelope};

/// Rays traced one after the other by one task; fixed, so that the sums (and so the results)
/// do not depend on how rayon schedules the tasks.
const RAYS_PER_TASK: u32 = 16;

/// Tasks run in parallel at a time (a wave) hold partial envelopes of at most about this many
/// bytes together; their partial envelopes are then added up in task order. This bounds the
/// memory of the partial envelopes for many listeners, whose peak would otherwise depend on how
/// many listeners share a source in one batch.
const WAVE_BYTES: usize = 16 << 20;

/// The fewest tasks of a wave per thread, so that every thread has work while the wave's
/// slowest task finishes.
const MIN_TASKS_PER_THREAD: usize = 2;

/// Directions along which the visible part of the listener sphere is measured.
const VOLUME_DIRECTIONS: u32 = 256;

/// A ray stops after this many reflections whatever energy it has left (rays trapped between
/// close parallel surfaces would otherwise bounce without end).
const MAX_REFLECTIONS: u32 = 2000;

/// The tails' energy envelopes at each of `listeners` from the same rays from `source`: rays
/// deposit energy while they cross the sphere of radius [`AcousticsConfig::listener_radius`]
/// around a listener after more reflections than the image-source order, for
/// [`AcousticsConfig::ray_trace_seconds`]; later bins follow [`extend_along_the_decay`].
///
/// Each of the `N` rays carries `4π / N` of a source whose direct sound has energy `1 / d²` at
/// distance `d`; a ray crossing the sphere along a chord of length `ℓ` (whose middle the
/// listener sees) deposits its energy times `ℓ / V`, which on average is the energy per unit
/// area at the sphere. `V` is the volume of the part of the sphere the listener sees, so that a
/// sphere cut by a wall or a piece of furniture does not collect less than a whole one.
pub(crate) fn late_tails(
    scene: &AcousticScene,
    config: &AcousticsConfig,
    source: Vec3,
    listeners: &[Vec3],
) -> Vec<EnergyEnvelope> {
    late_tails_in_waves(scene, config, source, listeners, WAVE_BYTES)
}

/// [`late_tails`] with waves of partial envelopes of about `wave_bytes`. The partial envelopes
/// are added up in task order whatever the waves, so the tails do not depend on `wave_bytes`
/// or on the number of threads.
fn late_tails_in_waves(
    scene: &AcousticScene,
    config: &AcousticsConfig,
    source: Vec3,
    listeners: &[Vec3],
    wave_bytes: usize,
) -> Vec<EnergyEnvelope> {
    let bin_count = (config.max_duration_seconds / config.histogram_bin_seconds).ceil() as usize;
    // The listeners' envelopes one after the other, then the energy the rays carry at the start
    // of each bin.
    let mut band_energy = vec![[0.0; BAND_COUNT]; bin_count * (listeners.len() + 1)];
    if config.ray_count > 0 && scene.triangle_count() > 0 && !listeners.is_empty() {
        let tracer = RayTracer::new(scene, config, source, listeners, bin_count);
        let task_count = config.ray_count.div_ceil(RAYS_PER_TASK);
        let tasks_per_wave = (wave_bytes / (band_energy.len() * size_of::<BandValues>()))
            .max(MIN_TASKS_PER_THREAD * rayon::current_num_threads())
            .min(task_count as usize) as u32;
        for wave in (0..task_count).step_by(tasks_per_wave as usize) {
            let partial_envelopes: Vec<Vec<BandValues>> = (wave..(wave + tasks_per_wave)
                .min(task_count))
                .into_par_iter()
                .map(|task| {
                    let mut envelopes = vec![[0.0; BAND_COUNT]; band_energy.len()];
                    let first = task * RAYS_PER_TASK;
                    for ray in first..(first + RAYS_PER_TASK).min(config.ray_count) {
                        tracer.trace(ray, &mut envelopes);
                    }
                    envelopes
                })
                .collect();
            for partial in &partial_envelopes {
                for (sum, bin) in band_energy.iter_mut().zip(partial) {
                    for (total, energy) in sum.iter_mut().zip(bin) {
                        *total += energy;
                    }
                }
            }
        }
    }
    let (envelopes, in_flight) = band_energy.split_at_mut(bin_count * listeners.len());
    let traced_bins = (config.traced_seconds() / config.histogram_bin_seconds) as usize;
    if traced_bins < bin_count {
        for envelope in envelopes.chunks_exact_mut(bin_count) {
            extend_along_the_decay(envelope, in_flight, traced_bins);
        }
    }
    envelopes
        .chunks_exact(bin_count)
        .map(|envelope| EnergyEnvelope {
            bin_seconds: config.histogram_bin_seconds,
            band_energy: envelope.to_vec(),
        })
        .collect()
}

/// Fills an envelope's bins from `traced_bins` on, which the rays did not reach, along the decay
/// of the energy the rays still carried (`in_flight`, per bin): per band, a least-squares line
/// through its logarithm over the second half of the traced bins is extended, scaled by the
/// ratio of the envelope's energy to the energy in flight over the same bins. Once the sound
/// field is mixed, a listener's share of the energy in flight stays the same, so its tail goes
/// on decaying as the whole does.
fn extend_along_the_decay(
    envelope: &mut [BandValues],
    in_flight: &[BandValues],
    traced_bins: usize,
) {
    let fitted = traced_bins / 2..traced_bins;
    for band in 0..BAND_COUNT {
        let points: Vec<(f64, f64)> = fitted
            .clone()
            .filter(|&bin| in_flight[bin][band] > 0.0)
            .map(|bin| (bin as f64, (in_flight[bin][band] as f64).ln()))
            .collect();
        let band_sum = |bins: &[BandValues]| -> f64 {
            bins[fitted.clone()]
                .iter()
                .map(|bin| bin[band] as f64)
                .sum()
        };
        let (heard, carried) = (band_sum(envelope), band_sum(in_flight));
        let (slope, intercept) = if points.len() >= 2 && carried > 0.0 {
            let line = LeastSquaresLine::through(&points);
            // Energy in flight never grows; a flat line is a room that does not absorb.
            let slope = line.slope.min(0.0);
            (
                slope,
                line.mean_y - slope * line.mean_x + (heard / carried).ln(),
            )
        } else {
            (0.0, f64::NEG_INFINITY)
        };
        for (bin, energy) in envelope.iter_mut().enumerate().skip(traced_bins) {
            energy[band] = (intercept + slope * bin as f64).exp() as f32;
        }
    }
}

/// The least-squares line through a set of points: its slope, through their centroid.
pub(crate) struct LeastSquaresLine {
    pub slope: f64,
    pub mean_x: f64,
    pub mean_y: f64,
}

impl LeastSquaresLine {
    /// The line through `points` (at least two, with different `x`).
    pub fn through(points: &[(f64, f64)]) -> Self {
        let count = points.len() as f64;
        let mean_x = points.iter().map(|p| p.0).sum::<f64>() / count;
        let mean_y = points.iter().map(|p| p.1).sum::<f64>() / count;
        let covariance: f64 = points.iter().map(|p| (p.0 - mean_x) * (p.1 - mean_y)).sum();
        let variance: f64 = points.iter().map(|p| (p.0 - mean_x).powi(2)).sum();
        Self {
            slope: covariance / variance,
            mean_x,
            mean_y,
        }
    }
}

/// A straight piece of a ray's path.
struct Segment {
    origin: Vec3,
    /// Unit vector.
    direction: Vec3,
    length: f32,
    /// How far the ray had travelled at `origin`, metres.
    travelled: f32,
}

/// A listener's sphere.
struct Receiver {
    centre: Vec3,
    /// Energy a ray of unit energy deposits per metre of chord through the sphere.
    deposit_per_metre: f32,
}

/// What every ray of one source shares.
struct RayTracer<'a> {
    scene: &'a AcousticScene,
    source: Vec3,
    receivers: Vec<Receiver>,
    /// Rays leave the source along evenly spread (Fibonacci) directions turned by this
    /// rotation, drawn from the seed: stratified, so that the early tail, which depends most on
    /// where the rays first go, is less left to chance.
    emission_rotation: Quat,
    ray_count: u32,
    /// Where the receivers are, to find those near a segment.
    receiver_cells: ReceiverCells,
    radius_squared: f32,
    /// Per band, `m` in the energy `exp(-m · d)` air leaves after `d` metres.
    air: BandValues,
    max_length: f32,
    /// A ray stops when its energy falls below this in every band.
    energy_floor: f32,
    /// Below this energy in every band a ray plays Russian roulette.
    roulette_threshold: f32,
    /// Rays reflected at most this often deposit nothing: the image sources hold them.
    image_source_order: u32,
    bins_per_metre: f32,
    bin_count: usize,
    seed: u64,
}

impl<'a> RayTracer<'a> {
    fn new(
        scene: &'a AcousticScene,
        config: &AcousticsConfig,
        source: Vec3,
        listeners: &[Vec3],
        bin_count: usize,
    ) -> Self {
        let radius = config.listener_radius;
        let receivers = listeners
            .iter()
            .map(|&centre| Receiver {
                centre,
                deposit_per_metre: 4.0 * PI
                    / (config.ray_count as f32 * visible_sphere_volume(scene, centre, radius)),
            })
            .collect();
        Self {
            scene,
            source,
            receivers,
            emission_rotation: random_rotation(config.seed),
            ray_count: config.ray_count,
            receiver_cells: ReceiverCells::new(listeners, radius),
            radius_squared: radius * radius,
            air: config.air_energy_attenuation(),
            max_length: config.traced_seconds() * config.speed_of_sound,
            energy_floor: 10f32.powf(-config.ray_energy_floor_db / 10.0),
            roulette_threshold: 10f32.powf(-config.ray_roulette_db / 10.0),
            image_source_order: config.image_source_order,
            bins_per_metre: 1.0 / (config.speed_of_sound * config.histogram_bin_seconds),
            bin_count,
            seed: config.seed,
        }
    }

    /// Traces ray `index` (its random draws depend on the seed and the index only) and adds what
    /// it deposits to `envelopes`, the listeners' envelopes one after the other, and the energy
    /// it carries to the energy in flight after them.
    fn trace(&self, index: u32, envelopes: &mut [BandValues]) {
        let (envelopes, in_flight) = envelopes.split_at_mut(self.receivers.len() * self.bin_count);
        let stream = self
            .seed
            .wrapping_add((index as u64 + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15));
        let mut rng = Pcg64Mcg::seed_from_u64(stream);
        let mut origin = self.source;
        let mut direction = self.emission_rotation * fibonacci_direction(index, self.ray_count);
        let mut energy = [1.0f32; BAND_COUNT];
        let mut travelled = 0.0;
        let mut reflections = 0;
        // The plane the ray leaves from, which it cannot hit again.
        let mut leaving = None;
        loop {
            let remaining = self.max_length - travelled;
            let hit = self
                .scene
                .cast_ray_leaving(origin, direction, f32::INFINITY, leaving);
            let segment = hit.map_or(remaining, |hit| hit.distance.min(remaining));
            // A ray that hits nothing leaves the scene, and its energy with it.
            if hit.is_some() {
                self.carry(travelled, segment, &energy, in_flight);
            }
            if reflections > self.image_source_order {
                let segment = Segment {
                    origin,
                    direction,
                    length: segment,
                    travelled,
                };
                for listener in self
                    .receiver_cells
                    .near(origin, origin + direction * segment.length)
                {
                    let envelope = &mut envelopes[listener * self.bin_count..][..self.bin_count];
                    self.deposit(&self.receivers[listener], &segment, &energy, envelope);
                }
            }
            let Some(hit) = hit.filter(|hit| hit.distance <= remaining) else {
                return;
            };
            travelled += segment;
            reflections += 1;
            let triangle = self.scene.triangle(hit.triangle);
            leaving = Some(triangle.plane);
            let mut loudest = 0.0f32;
            for ((value, reflectance), air) in
                energy.iter_mut().zip(triangle.reflectance).zip(self.air)
            {
                *value *= reflectance;
                loudest = loudest.max(*value * (-air * travelled).exp());
            }
            if loudest < self.energy_floor || reflections >= MAX_REFLECTIONS {
                return;
            }
            // Russian roulette: below the threshold a ray survives with a probability
            // proportional to its energy and carries the energy of those that did not, which
            // keeps the expected deposits unchanged.
            if loudest < self.roulette_threshold {
                let survival = loudest / self.roulette_threshold;
                if rng.random::<f32>() >= survival {
                    return;
                }
                for value in &mut energy {
                    *value /= survival;
                }
            }
            origin += direction * segment;
            // The normal on the side the ray arrives from.
            let normal = if direction.dot(triangle.normal) < 0.0 {
                triangle.normal
            } else {
                -triangle.normal
            };
            direction = if rng.random::<f32>() < triangle.scattering {
                lambert_direction(&mut rng, normal)
            } else {
                direction - 2.0 * direction.dot(normal) * normal
            };
        }
    }

    /// Adds the ray's `energy` to the energy in flight of every bin that starts while it travels
    /// a segment of `length` from `travelled` metres.
    fn carry(
        &self,
        travelled: f32,
        length: f32,
        energy: &BandValues,
        in_flight: &mut [BandValues],
    ) {
        let first = (travelled * self.bins_per_metre).ceil() as usize;
        let end =
            (((travelled + length) * self.bins_per_metre).ceil() as usize).min(self.bin_count);
        for (bin, carried) in in_flight.iter_mut().enumerate().take(end).skip(first) {
            let distance = bin as f32 / self.bins_per_metre;
            for ((total, energy), air) in carried.iter_mut().zip(energy).zip(self.air) {
                *total += energy * (-air * distance).exp();
            }
        }
    }

    /// Adds the energy of a ray segment that crosses `receiver`'s sphere, if it does.
    fn deposit(
        &self,
        receiver: &Receiver,
        segment: &Segment,
        energy: &BandValues,
        envelope: &mut [BandValues],
    ) {
        let to_listener = receiver.centre - segment.origin;
        let along = to_listener.dot(segment.direction);
        let miss_squared = to_listener.length_squared() - along * along;
        if miss_squared >= self.radius_squared {
            return;
        }
        let half_chord = (self.radius_squared - miss_squared).sqrt();
        let (entry, exit) = (
            (along - half_chord).max(0.0),
            (along + half_chord).min(segment.length),
        );
        let chord = exit - entry;
        if chord <= 0.0 {
            return;
        }
        let distance = segment.travelled + along.clamp(0.0, segment.length);
        let bin = (distance * self.bins_per_metre) as usize;
        // The part of the sphere behind a wall or an object is not the listener's: a chord
        // counts when its middle is in sight of the listener.
        let middle = segment.origin + segment.direction * (0.5 * (entry + exit));
        if bin >= self.bin_count || !self.scene.is_unobstructed(receiver.centre, middle) {
            return;
        }
        let weight = chord * receiver.deposit_per_metre;
        for ((total, energy), air) in envelope[bin].iter_mut().zip(energy).zip(self.air) {
            *total += weight * energy * (-air * distance).exp();
        }
    }
}

/// The receivers' centres in a grid of cubic cells as wide as a receiver sphere: the spheres a
/// segment crosses are those of the receivers in the cells its bounding box, grown by the
/// radius, overlaps.
struct ReceiverCells {
    /// The corner of cell `(0, 0, 0)`.
    origin: Vec3,
    cell: f32,
    dims: [usize; 3],
    /// Per cell (x fastest, then y, then z), where its receivers start in `receivers`; one more
    /// entry closes the last cell.
    starts: Vec<u32>,
    /// Receiver indices, cell after cell, ascending within a cell.
    receivers: Vec<u32>,
    radius: f32,
}

impl ReceiverCells {
    /// The most cells the grid has; a wider spread of receivers gets wider cells.
    const MAX_CELLS: usize = 1 << 20;

    fn new(centres: &[Vec3], radius: f32) -> Self {
        let (min, max) = centres.iter().fold(
            (Vec3::INFINITY, Vec3::NEG_INFINITY),
            |(min, max), &centre| (min.min(centre), max.max(centre)),
        );
        let extent = (max - min).max(Vec3::ZERO);
        let mut cell = 2.0 * radius;
        let dims = loop {
            let dims = (extent / cell)
                .floor()
                .as_uvec3()
                .to_array()
                .map(|d| d as usize + 1);
            if dims.iter().product::<usize>() <= Self::MAX_CELLS {
                break dims;
            }
            cell *= 2.0;
        };
        let cell_of = |centre: Vec3| {
            let index = ((centre - min) / cell).floor().as_uvec3();
            let [x, y, z] = index.to_array().map(|i| i as usize);
            x.min(dims[0] - 1) + dims[0] * (y.min(dims[1] - 1) + dims[1] * z.min(dims[2] - 1))
        };
        let cell_count = dims.iter().product::<usize>();
        let mut starts = vec![0u32; cell_count + 1];
        for &centre in centres {
            starts[cell_of(centre) + 1] += 1;
        }
        for index in 0..cell_count {
            starts[index + 1] += starts[index];
        }
        let mut filled = starts.clone();
        let mut receivers = vec![0u32; centres.len()];
        for (index, &centre) in centres.iter().enumerate() {
            let slot = &mut filled[cell_of(centre)];
            receivers[*slot as usize] = index as u32;
            *slot += 1;
        }
        Self {
            origin: min,
            cell,
            dims,
            starts,
            receivers,
            radius,
        }
    }

    /// The receivers whose spheres the segment from `from` to `to` may cross, in ascending cell
    /// order.
    fn near(&self, from: Vec3, to: Vec3) -> impl Iterator<Item = usize> + '_ {
        let low = ((from.min(to) - self.radius - self.origin) / self.cell).floor();
        let high = ((from.max(to) + self.radius - self.origin) / self.cell).floor();
        let limit = Vec3::from_array(self.dims.map(|d| d as f32 - 1.0));
        let empty = low.cmpgt(limit).any() || high.cmplt(Vec3::ZERO).any();
        let [low, high] = [low, high].map(|corner| {
            let clamped = corner.clamp(Vec3::ZERO, limit).as_uvec3().to_array();
            clamped.map(|i| i as usize)
        });
        // Past the grid, the range is empty.
        let z_range = low[2]..if empty { low[2] } else { high[2] + 1 };
        z_range.flat_map(move |z| {
            (low[1]..=high[1]).flat_map(move |y| {
                let row = self.dims[0] * (y + self.dims[1] * z);
                let cells =
                    self.starts[row + low[0]] as usize..self.starts[row + high[0] + 1] as usize;
                self.receivers[cells]
                    .iter()
                    .map(|&receiver| receiver as usize)
            })
        })
    }
}

/// The volume of the part of the sphere of `radius` around `centre` that is in sight of its
/// centre, from the free distance along evenly spread directions.
fn visible_sphere_volume(scene: &AcousticScene, centre: Vec3, radius: f32) -> f32 {
    let mut cubed_reach = 0.0;
    for index in 0..VOLUME_DIRECTIONS {
        let direction = fibonacci_direction(index, VOLUME_DIRECTIONS);
        let reach = scene
            .cast_ray(centre, direction, radius)
            .map_or(radius, |hit| hit.distance);
        cubed_reach += reach.powi(3);
    }
    4.0 / 3.0 * PI * cubed_reach / VOLUME_DIRECTIONS as f32
}

/// A rotation drawn uniformly from `seed` (Shoemake's uniform unit quaternion).
fn random_rotation(seed: u64) -> Quat {
    let mut rng = Pcg64Mcg::seed_from_u64(seed ^ 0x5EED_0F0E_A115);
    let [u, v, w]: [f32; 3] = std::array::from_fn(|_| rng.random());
    let (low, high) = ((1.0 - u).sqrt(), u.sqrt());
    let (sin_v, cos_v) = (TAU * v).sin_cos();
    let (sin_w, cos_w) = (TAU * w).sin_cos();
    Quat::from_xyzw(low * sin_v, low * cos_v, high * sin_w, high * cos_w).normalize()
}

/// A direction drawn from Lambert's cosine law around the unit `normal`.
fn lambert_direction(rng: &mut Pcg64Mcg, normal: Vec3) -> Vec3 {
    let (tangent, bitangent) = normal.any_orthonormal_pair();
    let sin_squared = rng.random::<f32>();
    let sin = sin_squared.sqrt();
    let cos = (1.0 - sin_squared).sqrt();
    let (sin_azimuth, cos_azimuth) = (TAU * rng.random::<f32>()).sin_cos();
    (tangent * cos_azimuth + bitangent * sin_azimuth) * sin + normal * cos
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::acoustics::test_rooms::RoomBuilder;

    #[test]
    fn tails_do_not_depend_on_how_many_tasks_a_wave_holds() {
        let scene = AcousticScene::from_scene(&RoomBuilder::furnished_room()).unwrap();
        let config = AcousticsConfig {
            ray_count: 200,
            ..AcousticsConfig::default()
        };
        let listeners: Vec<Vec3> = (0..6)
            .map(|index| Vec3::new(1.0 + 0.4 * index as f32, 1.5, 2.0))
            .collect();
        let source = Vec3::new(3.2, 1.0, 1.1);
        // One wave of every task against waves of the fewest tasks.
        let whole = late_tails_in_waves(&scene, &config, source, &listeners, usize::MAX);
        let smallest = late_tails_in_waves(&scene, &config, source, &listeners, 0);
        assert!(whole.iter().any(|tail| {
            tail.band_energy
                .iter()
                .any(|bands| bands.iter().any(|&energy| energy > 0.0))
        }));
        for (whole, smallest) in whole.iter().zip(&smallest) {
            assert_eq!(whole.band_energy, smallest.band_energy);
        }
    }

    #[test]
    fn lambert_directions_leave_the_surface_with_mean_cosine_two_thirds() {
        let mut rng = Pcg64Mcg::seed_from_u64(3);
        let normal = Vec3::new(1.0, 2.0, -2.0).normalize();
        let count = 20_000;
        let mut cosine_sum = 0.0;
        for _ in 0..count {
            let direction = lambert_direction(&mut rng, normal);
            assert!((direction.length() - 1.0).abs() < 1e-4);
            let cosine = direction.dot(normal);
            assert!(cosine >= 0.0);
            cosine_sum += cosine;
        }
        // E[cos θ] under a cosine-weighted hemisphere is 2/3.
        assert!((cosine_sum / count as f32 - 2.0 / 3.0).abs() < 0.01);
    }
}
