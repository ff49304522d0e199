//! Audio observations at continuous positions against the truth computed at those positions:
//! interpolation beats the nearest grid points, the fast mode stays close to the paper's, the
//! cache is transparent and bounded.

use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::test_rooms::RoomBuilder;
use super::*;

/// The source of every test, in a corner of [`small_room`].
const SOURCE: Vec3 = Vec3::new(0.8, 1.2, 0.9);

/// A 5 × 3 × 4 m room.
fn small_room() -> Vec<AcousticScene> {
    let scene = RoomBuilder::shoebox(Vec3::new(5.0, 3.0, 4.0), 0.3, 0.3);
    vec![AcousticScene::from_scene(&scene).unwrap()]
}

/// Short responses and observations and few rays, so that the tests run in seconds.
fn quick_acoustics() -> AcousticsConfig {
    AcousticsConfig {
        max_duration_seconds: 0.25,
        image_source_order: 2,
        image_source_search_rays: 300,
        ray_count: 2000,
        ..AcousticsConfig::default()
    }
}

fn quick_listening(interpolation: InterpolationMode) -> ListeningConfig {
    ListeningConfig {
        interpolation,
        spectrogram: SpectrogramConfig {
            duration_seconds: 0.25,
            ..SpectrogramConfig::default()
        },
        ..ListeningConfig::default()
    }
}

fn observer(interpolation: InterpolationMode) -> AudioObserver {
    AudioObserver::new(quick_acoustics(), quick_listening(interpolation)).unwrap()
}

fn sounds() -> SoundBank {
    SoundBank::synthesized(16_000).unwrap()
}

fn listener(position: Vec3, yaw: f32) -> ListenerState {
    ListenerState {
        scene: 0,
        source: SOURCE,
        sound: 5,
        position,
        yaw,
        step: 3,
    }
}

/// A listener between two neighbouring grid points, and those points.
struct BetweenGridPoints {
    listener: ListenerState,
    neighbours: [Vec3; 2],
}

/// Listeners between two neighbouring grid points (along x or z, a quarter to three quarters of
/// the way), clear of the source and the walls, at random headings; headings are whole degrees,
/// which the spectrogram mode does not round.
fn listeners_between_grid_points(count: usize, seed: u64) -> Vec<BetweenGridPoints> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let low = Vec3::new(
                0.5 * rng.random_range(3..9) as f32,
                0.0,
                0.5 * rng.random_range(1..7) as f32,
            );
            let step = if rng.random::<bool>() {
                Vec3::X
            } else {
                Vec3::Z
            } * 0.5;
            let position = low + step * rng.random_range(0.25..0.75);
            let yaw = (rng.random_range(0..360) as f32).to_radians();
            BetweenGridPoints {
                listener: listener(position, yaw),
                neighbours: [low, low + step],
            }
        })
        .collect()
}

fn observe(
    observer: &mut AudioObserver,
    scenes: &[AcousticScene],
    listeners: &[ListenerState],
) -> Vec<f32> {
    let mut out = vec![0.0; listeners.len() * observer.observation_len()];
    observer
        .observe(scenes, &sounds(), listeners, &mut out)
        .unwrap();
    out
}

fn exact(observer: &AudioObserver, scenes: &[AcousticScene], listener: &ListenerState) -> Vec<f32> {
    let mut out = vec![0.0; observer.observation_len()];
    observer
        .exact_observation(scenes, &sounds(), listener, &mut out)
        .unwrap();
    out
}

fn distance(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).powi(2))
        .sum::<f32>()
        .sqrt()
}

#[test]
fn interpolated_observations_are_closer_to_the_truth_than_their_grid_points() {
    let scenes = small_room();
    let cases = listeners_between_grid_points(32, 1);
    let listeners: Vec<ListenerState> = cases.iter().map(|case| case.listener).collect();
    let mut observers = [InterpolationMode::Response, InterpolationMode::Spectrogram].map(observer);
    let length = observers[0].observation_len();
    let interpolated = observers
        .each_mut()
        .map(|observer| observe(observer, &scenes, &listeners));
    let mut wins = [0; 2];
    let mut ratios = [Vec::new(), Vec::new()];
    for (index, case) in cases.iter().enumerate() {
        let truth = exact(&observers[0], &scenes, &case.listener);
        let nearest_error = case
            .neighbours
            .iter()
            .map(|&position| {
                let at_neighbour = ListenerState {
                    position,
                    ..case.listener
                };
                distance(&exact(&observers[0], &scenes, &at_neighbour), &truth)
            })
            .fold(f32::INFINITY, f32::min);
        for mode in 0..2 {
            let error = distance(&interpolated[mode][index * length..][..length], &truth);
            wins[mode] += usize::from(error < nearest_error);
            ratios[mode].push(error / nearest_error);
        }
    }
    // Above a few kilohertz the spectrogram changes within centimetres (reflections interfere),
    // which nothing 0.5 m away predicts: the interpolations win by the rest of the spectrum.
    for (mode, most_mean_ratio) in [(0, 0.85), (1, 0.95)] {
        let ratios = &ratios[mode];
        let mean_ratio = ratios.iter().sum::<f32>() / ratios.len() as f32;
        println!(
            "{:?}: closer than both neighbours at {} of {} points; error / the nearer one's \
             {mean_ratio:.2} on average, {:.2} at worst",
            observers[mode].interpolation(),
            wins[mode],
            cases.len(),
            ratios.iter().fold(0.0f32, |a, &b| a.max(b))
        );
        assert!(wins[mode] * 10 >= cases.len() * 9, "{ratios:?}");
        assert!(mean_ratio < most_mean_ratio, "{ratios:?}");
    }
}

/// Listeners anywhere inside grid cells, clear of the source and the walls.
fn listeners_in_cells(count: usize, seed: u64) -> Vec<ListenerState> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let position = Vec3::new(rng.random_range(1.6..4.4), 0.0, rng.random_range(0.6..3.4));
            let yaw = (rng.random_range(0..360) as f32).to_radians();
            listener(position, yaw)
        })
        .collect()
}

/// The summed absolute difference of `a` and `b` relative to the summed magnitude of `b`.
fn relative_difference(a: &[f32], b: &[f32]) -> f32 {
    let difference: f32 = a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum();
    difference / b.iter().map(|y| y.abs()).sum::<f32>()
}

#[test]
fn the_fast_mode_stays_close_to_the_response_domain_interpolation() {
    let scenes = small_room();
    let listeners = listeners_in_cells(8, 2);
    let mut reference = observer(InterpolationMode::Response);
    let mut fast_observer = observer(InterpolationMode::Spectrogram);
    let length = reference.observation_len();
    let by_responses = observe(&mut reference, &scenes, &listeners);
    let by_spectrograms = observe(&mut fast_observer, &scenes, &listeners);
    let mut differences = Vec::new();
    let mut nearest_differences = Vec::new();
    for (index, listener) in listeners.iter().enumerate() {
        let reference = &by_responses[index * length..][..length];
        let fast = &by_spectrograms[index * length..][..length];
        differences.push(relative_difference(fast, reference));
        // For scale: how far the exact observation at the nearest grid point is.
        let nearest = exact(&fast_observer, &scenes, &at_nearest_grid_point(listener));
        nearest_differences.push(relative_difference(&nearest, reference));
    }
    let mean = |values: &[f32]| values.iter().sum::<f32>() / values.len() as f32;
    let largest = differences.iter().fold(0.0f32, |a, &b| a.max(b));
    println!(
        "fast vs response interpolation: relative difference {:.3} on average, {largest:.3} at \
         most; the nearest grid point's {:.3} on average",
        mean(&differences),
        mean(&nearest_differences)
    );
    assert!(largest < 0.15, "{differences:?}");
    assert!(mean(&differences) < mean(&nearest_differences));
}

/// `listener` moved to its nearest grid point.
fn at_nearest_grid_point(listener: &ListenerState) -> ListenerState {
    let spacing = ListeningConfig::default().grid_spacing;
    ListenerState {
        position: (listener.position / spacing).round() * spacing,
        ..*listener
    }
}

#[test]
fn observations_at_grid_points_are_the_exact_ones() {
    let scenes = small_room();
    let at_grid_points = [
        listener(Vec3::new(2.5, 0.0, 1.5), 20f32.to_radians()),
        listener(Vec3::new(4.0, 0.0, 3.0), 275f32.to_radians()),
    ];
    for mode in [InterpolationMode::Response, InterpolationMode::Spectrogram] {
        let mut observer = observer(mode);
        let length = observer.observation_len();
        let observed = observe(&mut observer, &scenes, &at_grid_points);
        for (observed, listener) in observed.chunks_exact(length).zip(&at_grid_points) {
            let truth = exact(&observer, &scenes, listener);
            // The spectrogram mode renders headings rounded to the degree, so whole degrees come
            // back with rounding errors only: those of its cache's half precision (at most
            // 2⁻¹¹ relative) or, in the response mode, of single precision.
            let difference = relative_difference(observed, &truth);
            let tolerance = match mode {
                InterpolationMode::Response => 1e-4,
                InterpolationMode::Spectrogram => 5e-4,
            };
            assert!(difference < tolerance, "{mode:?}: {difference}");
        }
    }
}

#[test]
fn sub_views_turn_with_the_heading_and_the_nearer_ear_hears_more() {
    let scenes = small_room();
    let mut observer = observer(InterpolationMode::Spectrogram);
    let spectrogram_len = observer.observation_len() / 12;
    // The source lies toward −x and −z of the listener: yaw 0 faces −z, so it is ahead and to
    // the left, about 50° left of the heading.
    let position = Vec3::new(2.3, 0.0, 2.1);
    let facing_north = listener(position, 0.0);
    let turned = listener(position, 30f32.to_radians());
    let observed = observe(&mut observer, &scenes, &[facing_north, turned]);
    let (first, second) = observed.split_at(observer.observation_len());
    // The turned listener's sub-view 0 is the first one's sub-view 1.
    assert_eq!(
        first[spectrogram_len..2 * spectrogram_len],
        second[..spectrogram_len]
    );
    let ear_level = |sub_view: usize, ear: usize| -> f32 {
        first[sub_view * spectrogram_len..][..spectrogram_len]
            .iter()
            .skip(ear)
            .step_by(2)
            .sum()
    };
    // Facing the heading, the source is on the left; facing back (sub-view 6), on the right.
    assert!(ear_level(0, 0) > 1.05 * ear_level(0, 1));
    assert!(ear_level(6, 1) > 1.05 * ear_level(6, 0));
}

#[test]
fn heard_signals_give_the_response_interpolations_spectrograms() {
    let scenes = small_room();
    let mut observer = observer(InterpolationMode::Response);
    let someone = listener(Vec3::new(3.1, 0.0, 2.2), 1.0);
    let observed = observe(&mut observer, &scenes, &[someone]);
    let heard = observer
        .heard_signals(&scenes, &sounds(), &someone)
        .unwrap();
    assert_eq!(heard.len(), 12);
    let config = quick_listening(InterpolationMode::Response).spectrogram;
    let mut scratch = SpectrogramScratch::new(&config, 16_000);
    let spectrogram_len = observer.observation_len() / 12;
    let mut spectrogram = vec![0.0; spectrogram_len];
    for (sub_view, signal) in heard.iter().enumerate() {
        assert_eq!(signal.left.len(), 4000);
        scratch.binaural(&signal.left, &signal.right, &mut spectrogram);
        assert_eq!(
            spectrogram,
            observed[sub_view * spectrogram_len..][..spectrogram_len]
        );
    }
}

#[test]
fn the_cache_keeps_its_bound_and_does_not_change_results() {
    let scenes = small_room();
    let bounded_config = ListeningConfig {
        cache_mebibytes: 1,
        ..quick_listening(InterpolationMode::Spectrogram)
    };
    let mut bounded = AudioObserver::new(quick_acoustics(), bounded_config).unwrap();
    let mut unbounded = observer(InterpolationMode::Spectrogram);
    // Three listeners walking across the room, a quarter of a metre per step.
    for step in 0..12 {
        let along = 1.6 + 0.25 * step as f32;
        let walkers = [
            listener(Vec3::new(along, 0.0, 1.1), 0.5),
            listener(Vec3::new(along, 0.0, 2.2), 1.0),
            listener(Vec3::new(along, 0.0, 3.2), 2.0),
        ];
        let observed = observe(&mut bounded, &scenes, &walkers);
        assert_eq!(observed, observe(&mut unbounded, &scenes, &walkers));
        let (bytes, _, _) = bounded.cache_usage();
        assert!(bytes <= 1 << 20, "step {step}: {bytes} bytes cached");
    }
    let (bounded_bytes, _, _) = bounded.cache_usage();
    let (unbounded_bytes, _, _) = unbounded.cache_usage();
    println!("cached: {bounded_bytes} bytes within the bound, {unbounded_bytes} without");
    assert!(
        unbounded_bytes > 1 << 20,
        "the walk must overflow the bound"
    );
}

#[test]
fn observations_do_not_depend_on_the_number_of_threads() {
    let scenes = small_room();
    let listeners = listeners_in_cells(3, 3);
    for mode in [InterpolationMode::Response, InterpolationMode::Spectrogram] {
        let run = |threads| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| observe(&mut observer(mode), &scenes, &listeners))
        };
        assert_eq!(run(1), run(3), "{mode:?}");
    }
}

#[test]
fn bad_batches_are_errors() {
    let scenes = small_room();
    let mut observer = observer(InterpolationMode::Spectrogram);
    let someone = listener(Vec3::new(3.0, 0.0, 2.0), 0.0);
    let mut out = vec![0.0; observer.observation_len()];
    let unknown_sound = ListenerState {
        sound: 99,
        ..someone
    };
    assert!(matches!(
        observer.observe(&scenes, &sounds(), &[unknown_sound], &mut out),
        Err(ObservationError::UnknownSound { sound: 99, .. })
    ));
    let elsewhere = ListenerState {
        scene: 1,
        ..someone
    };
    assert!(matches!(
        observer.observe(&scenes, &sounds(), &[elsewhere], &mut out),
        Err(ObservationError::UnknownScene { scene: 1, .. })
    ));
    let other_rate = SoundBank::synthesized(8_000).unwrap();
    assert!(matches!(
        observer.observe(&scenes, &other_rate, &[someone], &mut out),
        Err(ObservationError::SampleRate { .. })
    ));
    assert!(matches!(
        observer.observe(&scenes, &sounds(), &[someone, someone], &mut out),
        Err(ObservationError::OutputLength { .. })
    ));
    let zero_rate = AcousticsConfig {
        sample_rate: 0,
        ..quick_acoustics()
    };
    let error = AudioObserver::new(zero_rate, ListeningConfig::default())
        .err()
        .unwrap();
    assert_eq!(error.key.as_deref(), Some("acoustics.sample_rate"));
    let odd_heading = ListeningConfig {
        heading_resolution_degrees: 7.0,
        ..ListeningConfig::default()
    };
    let error = AudioObserver::new(quick_acoustics(), odd_heading)
        .err()
        .unwrap();
    assert_eq!(
        error.key.as_deref(),
        Some("listening.heading_resolution_degrees")
    );
}

/// Times observations of agents walking through a furnished procedural house at the default
/// settings: a first pass computes the responses and spectrograms the walks need (cold), a
/// second pass over the same walks only interpolates (warm); then the response-domain
/// interpolation, for comparison. Run with `cargo test --release -p vxn-systems --lib
/// acoustics::listening_tests::observation_timing -- --ignored --nocapture`.
#[test]
#[ignore]
fn observation_timing() {
    use std::time::Instant;
    use vxn_components::{SUB_VIEW_SPACING_RADIANS, forward_of};

    let house = test_rooms::TimingHouse::new();
    let starts = house.room_points(8);
    let sources: Vec<Vec3> = starts.iter().step_by(17).take(4).copied().collect();
    let scenes = vec![house.acoustic];
    let agent_count = starts.len();
    let steps = 12;
    // Walks: each step turns to a random sub-view and moves 0.25 m unless that is blocked.
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    let mut walkers: Vec<ListenerState> = starts
        .iter()
        .enumerate()
        .map(|(index, &start)| ListenerState {
            scene: 0,
            source: sources[index % sources.len()],
            sound: (index % 25) as u16,
            position: Vec3::new(start.x, 0.0, start.z),
            yaw: rng.random_range(0.0..std::f32::consts::TAU),
            step: 0,
        })
        .collect();
    let mut walks = Vec::new();
    for step in 0..steps {
        walks.push(walkers.clone());
        for walker in &mut walkers {
            walker.yaw += rng.random_range(0..12) as f32 * SUB_VIEW_SPACING_RADIANS;
            let ahead = walker.position + {
                let forward = forward_of(walker.yaw) * 0.25;
                Vec3::new(forward.x, 0.0, forward.y)
            };
            let ear = |position: Vec3| Vec3::new(position.x, 1.5, position.z);
            if scenes[0]
                .is_unobstructed(ear(walker.position), ear(ahead + (ahead - walker.position)))
            {
                walker.position = ahead;
            }
            walker.step = step as u64 + 1;
        }
    }
    let mut observer =
        AudioObserver::new(AcousticsConfig::default(), ListeningConfig::default()).unwrap();
    let sounds = sounds();
    let mut out = vec![0.0; agent_count * observer.observation_len()];
    println!(
        "{agent_count} agents, {steps} steps, {} sources; {} threads; load {}",
        sources.len(),
        rayon::current_num_threads(),
        test_rooms::load_average()
    );
    for pass in ["cold", "warm"] {
        let start = Instant::now();
        for walk in &walks {
            observer.observe(&scenes, &sounds, walk, &mut out).unwrap();
        }
        let seconds = start.elapsed().as_secs_f64();
        let (bytes, responses, spectrograms) = observer.cache_usage();
        println!(
            "{pass}: {:.0} agent-steps per second ({:.2} ms each); cache {:.0} MiB, {responses} \
             responses, {spectrograms} spectrogram entries",
            (agent_count * steps) as f64 / seconds,
            seconds * 1e3 / (agent_count * steps) as f64,
            bytes as f64 / (1 << 20) as f64
        );
    }
    // The cold cost of one spectrogram entry: a grid response rendered for twelve headings,
    // heard and transformed.
    let response = room_impulse_response(
        &scenes[0],
        &AcousticsConfig::default(),
        sources[0],
        starts[1],
    );
    let start = Instant::now();
    let yaws: Vec<f32> = (0..12)
        .map(|k| k as f32 * SUB_VIEW_SPACING_RADIANS)
        .collect();
    let responses = render_binaural_directions(
        &response,
        &yaws,
        &AcousticsConfig::default(),
        &HeadModel::Spherical(SphericalHead::new(343.0)),
    );
    let mut scratch = ListeningScratch::new(&SpectrogramConfig::default(), 16_000);
    let mut window = vec![0.0; scratch.window()];
    sounds.sound(0).unwrap().write_segment(0, &mut window);
    scratch.set_source(&window);
    let mut spectrogram = vec![0.0; SpectrogramConfig::default().binaural_len(16_000)];
    for response in &responses {
        scratch.hear(response);
        scratch.spectrogram(&mut spectrogram);
    }
    println!(
        "one spectrogram entry (12 directions rendered, heard, transformed): {:.1} ms",
        start.elapsed().as_secs_f64() * 1e3
    );
    let mut reference = AudioObserver::new(
        AcousticsConfig::default(),
        ListeningConfig {
            interpolation: InterpolationMode::Response,
            ..ListeningConfig::default()
        },
    )
    .unwrap();
    // Responses first, so that only the interpolation is timed.
    let few = &walks[0][..4];
    let mut out = vec![0.0; few.len() * reference.observation_len()];
    reference.observe(&scenes, &sounds, few, &mut out).unwrap();
    let start = Instant::now();
    reference.observe(&scenes, &sounds, few, &mut out).unwrap();
    println!(
        "response-domain interpolation, responses cached: {:.0} ms per agent-step",
        start.elapsed().as_secs_f64() * 1e3 / few.len() as f64
    );
}

#[test]
fn sounding_objects_emit_above_their_box() {
    let object = vxn_components::ObjectInstance {
        id: 0,
        category: vxn_components::ObjectCategory::Sofa,
        room: 0,
        center: Vec3::new(1.0, 0.4, 2.0),
        half_extents: Vec3::new(1.0, 0.4, 0.5),
        yaw: 0.3,
    };
    assert!((emitter_position(&object) - Vec3::new(1.0, 0.85, 2.0)).length() < 1e-6);
}
