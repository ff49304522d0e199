//! The sounds sources emit: one per object category and a few backgrounds, synthesised or read
//! from WAV files.

use std::collections::BTreeMap;
use std::f32::consts::TAU;
use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use realfft::RealFftPlanner;
use realfft::num_complex::Complex;
use thiserror::Error;
use vxn_components::ObjectCategory;

/// The background sounds after the 21 category sounds, in id order: sound
/// `ObjectCategory::ALL.len() + i` is `BACKGROUND_SOUND_NAMES[i]`.
pub const BACKGROUND_SOUND_NAMES: [&str; 4] = ["fan_hum", "rain", "clock_ticking", "chatter"];

/// The length of every synthesised sound, seconds. All its components repeat a whole number of
/// times in it, so it loops without a seam.
pub const SYNTHESIZED_LOOP_SECONDS: u32 = 1;

/// The root-mean-square level of every synthesised sound.
pub const SYNTHESIZED_RMS: f32 = 0.1;

/// Why a sound bank cannot be built.
#[derive(Debug, Error)]
pub enum SoundError {
    #[error("the sample rate must be at least 1 Hz")]
    ZeroSampleRate,
    #[error("no sound is named {name:?}; the names are the object categories and {backgrounds}")]
    UnknownName { name: String, backgrounds: String },
    #[error("{path}: not a readable WAV file: {reason}")]
    Unreadable { path: PathBuf, reason: String },
    #[error("{path}: sampled at {found} Hz, but the simulation runs at {expected} Hz")]
    SampleRate {
        path: PathBuf,
        found: u32,
        expected: u32,
    },
    #[error("{path}: the file holds no samples")]
    Empty { path: PathBuf },
    #[error("{path}: sample {index} of the first channel is {value}; samples must be finite")]
    NonFinite {
        path: PathBuf,
        index: usize,
        value: f32,
    },
}

/// One looping sound at the bank's sample rate.
#[derive(Clone, Debug, PartialEq)]
pub struct Sound {
    /// The category name (e.g. `chest_of_drawers`) or background name.
    pub name: String,
    /// One loop of the sound; playback wraps from the last sample to the first.
    pub samples: Vec<f32>,
}

impl Sound {
    /// How many windows of `window` samples a source cycles through: the whole windows in one
    /// loop, or one window (wrapping around the loop) for a sound shorter than a window.
    pub fn segment_count(&self, window: usize) -> usize {
        (self.samples.len() / window.max(1)).max(1)
    }

    /// Writes the `segment`-th window (modulo [`Self::segment_count`]) of `out.len()` samples,
    /// wrapping around the loop.
    pub fn write_segment(&self, segment: usize, out: &mut [f32]) {
        let start = (segment % self.segment_count(out.len())) * out.len();
        for (offset, sample) in out.iter_mut().enumerate() {
            *sample = self.samples[(start + offset) % self.samples.len()];
        }
    }
}

/// The sounds of a simulation, indexed by sound id: ids `0..21` are the object categories'
/// (`ObjectCategory::task_category_id`, the id an episode's `SoundSource::sound` holds) and the
/// following ids the [`BACKGROUND_SOUND_NAMES`].
#[derive(Clone, Debug, PartialEq)]
pub struct SoundBank {
    sample_rate: u32,
    sounds: Vec<Sound>,
}

impl SoundBank {
    /// Every sound synthesised at `sample_rate`: loops of [`SYNTHESIZED_LOOP_SECONDS`] mixing a
    /// harmonic tone, a band of noise and a pulsing envelope, each with its own parameters, at
    /// [`SYNTHESIZED_RMS`]. Deterministic: the same rate always gives the same samples.
    pub fn synthesized(sample_rate: u32) -> Result<Self, SoundError> {
        if sample_rate == 0 {
            return Err(SoundError::ZeroSampleRate);
        }
        let names = ObjectCategory::ALL
            .iter()
            .map(|category| category.name())
            .chain(BACKGROUND_SOUND_NAMES);
        let sounds = names
            .enumerate()
            .map(|(id, name)| Sound {
                name: name.to_owned(),
                samples: SoundRecipe::of(id).synthesize(id as u64, sample_rate),
            })
            .collect();
        Ok(Self {
            sample_rate,
            sounds,
        })
    }

    /// This bank with the sounds named in `overrides` (category or background names) read from
    /// WAV files instead. A file must be sampled at the bank's rate (there is no resampling);
    /// of several channels the first is used; integer samples are scaled to [−1, 1].
    pub fn with_overrides(
        mut self,
        overrides: &BTreeMap<String, PathBuf>,
    ) -> Result<Self, SoundError> {
        for (name, path) in overrides {
            let id = self.id_of(name).ok_or_else(|| SoundError::UnknownName {
                name: name.clone(),
                backgrounds: BACKGROUND_SOUND_NAMES.join(", "),
            })?;
            self.sounds[id as usize].samples = read_wav(path, self.sample_rate)?;
        }
        Ok(self)
    }

    /// The sample rate of every sound, hertz.
    pub fn sample_rate(&self) -> u32 {
        self.sample_rate
    }

    /// The number of sounds.
    pub fn len(&self) -> usize {
        self.sounds.len()
    }

    /// Whether the bank holds no sound (never, for a synthesised bank).
    pub fn is_empty(&self) -> bool {
        self.sounds.is_empty()
    }

    /// The sound with this id, if any.
    pub fn sound(&self, id: u16) -> Option<&Sound> {
        self.sounds.get(id as usize)
    }

    /// The id of the sound with this name.
    pub fn id_of(&self, name: &str) -> Option<u16> {
        self.sounds
            .iter()
            .position(|sound| sound.name == name)
            .map(|id| id as u16)
    }

    /// The id of a category's sound.
    pub fn category_sound(category: ObjectCategory) -> u16 {
        category.task_category_id() as u16
    }
}

/// The samples of the first channel of the WAV file at `path`, which must be sampled at
/// `sample_rate`.
fn read_wav(path: &Path, sample_rate: u32) -> Result<Vec<f32>, SoundError> {
    let unreadable = |error: hound::Error| SoundError::Unreadable {
        path: path.to_owned(),
        reason: error.to_string(),
    };
    let mut reader = hound::WavReader::open(path).map_err(unreadable)?;
    let spec = reader.spec();
    if spec.sample_rate != sample_rate {
        return Err(SoundError::SampleRate {
            path: path.to_owned(),
            found: spec.sample_rate,
            expected: sample_rate,
        });
    }
    let channels = spec.channels.max(1) as usize;
    let samples: Vec<f32> = match spec.sample_format {
        hound::SampleFormat::Float => reader
            .samples::<f32>()
            .step_by(channels)
            .collect::<Result<_, _>>()
            .map_err(unreadable)?,
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample.clamp(1, 32) - 1)) as f32;
            reader
                .samples::<i32>()
                .step_by(channels)
                .map(|sample| sample.map(|value| value as f32 * scale))
                .collect::<Result<_, _>>()
                .map_err(unreadable)?
        }
    };
    if samples.is_empty() {
        return Err(SoundError::Empty {
            path: path.to_owned(),
        });
    }
    if let Some(index) = samples.iter().position(|sample| !sample.is_finite()) {
        return Err(SoundError::NonFinite {
            path: path.to_owned(),
            index,
            value: samples[index],
        });
    }
    Ok(samples)
}

/// The parameters of one synthesised sound.
#[derive(Clone, Copy, Debug, PartialEq)]
struct SoundRecipe {
    /// Fundamental of the harmonic tone, a whole number of hertz (zero: no tone).
    fundamental_hz: u32,
    /// Harmonics of the tone, the fundamental included.
    harmonic_count: u32,
    /// Harmonic `k` has amplitude `k^−rolloff`.
    harmonic_rolloff: f32,
    /// The band of noise, hertz.
    noise_band_hz: (f32, f32),
    /// Power of the noise relative to the tone's.
    noise_level: f32,
    /// Pulses of the envelope per second, a whole number.
    pulse_rate_hz: u32,
    /// How deeply the envelope dips between pulses, from 0 (steady) to 1 (silent).
    pulse_depth: f32,
    /// The envelope is a raised cosine to this power: 1 swells smoothly, larger values make short
    /// clicks.
    pulse_sharpness: i32,
}

impl SoundRecipe {
    /// The recipe of sound `id`. Category sounds spread their fundamentals over four octaves
    /// (110 Hz to 1.6 kHz) in steps of a fifth of an octave and take their noise band, harmonic
    /// count, rolloff and pulse rate from interleaved tables, so that no two are alike; the
    /// backgrounds are hand-made.
    fn of(id: usize) -> Self {
        let category_count = ObjectCategory::ALL.len();
        if id < category_count {
            let index = id as f32;
            // Multiplying by a number prime to 21 visits every noise band once.
            let noise_position = ((id * 8) % category_count) as f32 / (category_count - 1) as f32;
            let noise_low = 250.0 * 2f32.powf(4.0 * noise_position);
            return Self {
                fundamental_hz: (110.0 * 2f32.powf(index / 5.0)).round() as u32,
                harmonic_count: 2 + (id * 5 % 7) as u32,
                harmonic_rolloff: 0.6 + 0.3 * (id % 4) as f32,
                noise_band_hz: (noise_low, noise_low * (1.4 + 0.3 * (id % 3) as f32)),
                noise_level: 0.5 + 0.25 * (id % 5) as f32,
                pulse_rate_hz: 1 + (id * 3 % 8) as u32,
                pulse_depth: 0.2 + 0.6 * ((id * 2) % 5) as f32 / 4.0,
                pulse_sharpness: 1 + 2 * (id % 3) as i32,
            };
        }
        let background =
            |fundamental_hz, harmonic_count, noise_band_hz, noise_level, pulse: (u32, f32, i32)| {
                Self {
                    fundamental_hz,
                    harmonic_count,
                    harmonic_rolloff: 1.0,
                    noise_band_hz,
                    noise_level,
                    pulse_rate_hz: pulse.0,
                    pulse_depth: pulse.1,
                    pulse_sharpness: pulse.2,
                }
            };
        match BACKGROUND_SOUND_NAMES[id - category_count] {
            "fan_hum" => background(60, 6, (80.0, 600.0), 1.0, (1, 0.1, 1)),
            "rain" => background(0, 0, (500.0, 5000.0), 1.0, (3, 0.15, 1)),
            "clock_ticking" => background(1000, 3, (4000.0, 8000.0), 0.5, (2, 1.0, 200)),
            "chatter" => background(180, 8, (300.0, 3000.0), 0.6, (4, 0.8, 2)),
            other => unreachable!("no recipe for background sound {other}"),
        }
    }

    /// One loop of [`SYNTHESIZED_LOOP_SECONDS`] at `sample_rate`; the noise's phases come from
    /// `seed`.
    fn synthesize(&self, seed: u64, sample_rate: u32) -> Vec<f32> {
        let length = (SYNTHESIZED_LOOP_SECONDS * sample_rate) as usize;
        let nyquist = sample_rate as f32 / 2.0;
        let mut tone = vec![0.0f32; length];
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        for harmonic in 1..=self.harmonic_count {
            let frequency = (self.fundamental_hz * harmonic) as f32;
            if frequency >= nyquist {
                break;
            }
            let amplitude = (harmonic as f32).powf(-self.harmonic_rolloff);
            let phase = TAU * rng.random::<f32>();
            // Cycles per loop are whole, so the phase is computed exactly modulo a cycle.
            let cycles = u64::from(self.fundamental_hz * harmonic * SYNTHESIZED_LOOP_SECONDS);
            for (index, sample) in tone.iter_mut().enumerate() {
                let turns = (cycles * index as u64 % length as u64) as f32 / length as f32;
                *sample += amplitude * (TAU * turns + phase).sin();
            }
        }
        let noise = band_noise(&mut rng, length, sample_rate, self.noise_band_hz);
        let tone_power = mean_square(&tone);
        let noise_gain = if tone_power > 0.0 {
            (self.noise_level * tone_power / mean_square(&noise).max(f32::MIN_POSITIVE)).sqrt()
        } else {
            1.0
        };
        let pulses = u64::from(self.pulse_rate_hz * SYNTHESIZED_LOOP_SECONDS);
        let mut samples: Vec<f32> = tone
            .iter()
            .zip(&noise)
            .enumerate()
            .map(|(index, (tone, noise))| {
                let turns = (pulses * index as u64 % length as u64) as f32 / length as f32;
                let swell = (0.5 + 0.5 * (TAU * turns).cos()).powi(self.pulse_sharpness);
                let envelope = 1.0 - self.pulse_depth + self.pulse_depth * swell;
                envelope * (tone + noise_gain * noise)
            })
            .collect();
        let gain = SYNTHESIZED_RMS / mean_square(&samples).sqrt().max(f32::MIN_POSITIVE);
        for sample in &mut samples {
            *sample *= gain;
        }
        samples
    }
}

/// Periodic noise of `length` samples whose spectrum is flat with random phases inside `band`
/// (hertz, clipped to the Nyquist frequency) and zero outside.
fn band_noise(rng: &mut Pcg64Mcg, length: usize, sample_rate: u32, band: (f32, f32)) -> Vec<f32> {
    let inverse = RealFftPlanner::<f32>::new().plan_fft_inverse(length);
    let mut spectrum = inverse.make_input_vec();
    let bin_hertz = sample_rate as f32 / length as f32;
    let last = spectrum.len() - 1;
    for (bin, value) in spectrum.iter_mut().enumerate().take(last).skip(1) {
        let frequency = bin as f32 * bin_hertz;
        if (band.0..band.1).contains(&frequency) {
            *value = Complex::from_polar(1.0, TAU * rng.random::<f32>());
        }
    }
    let mut noise = inverse.make_output_vec();
    inverse
        .process(&mut spectrum, &mut noise)
        .expect("the buffers have the FFT's lengths and a real signal's spectrum");
    noise
}

/// The mean of the squared samples.
fn mean_square(signal: &[f32]) -> f32 {
    signal.iter().map(|x| x * x).sum::<f32>() / signal.len().max(1) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh directory for one test's files.
    fn temporary_directory(test: &str) -> PathBuf {
        let directory =
            std::env::temp_dir().join(format!("vxn-sound-bank-{}-{test}", std::process::id()));
        std::fs::create_dir_all(&directory).unwrap();
        directory
    }

    /// The energy of `samples` in third-octave bands from 100 Hz to 8 kHz, normalised to unit
    /// length.
    fn third_octave_profile(samples: &[f32], sample_rate: u32) -> Vec<f32> {
        let forward = RealFftPlanner::<f32>::new().plan_fft_forward(samples.len());
        let mut signal = samples.to_vec();
        let mut spectrum = forward.make_output_vec();
        forward.process(&mut signal, &mut spectrum).unwrap();
        let bin_hertz = sample_rate as f32 / samples.len() as f32;
        let mut bands = [0.0f32; 19];
        for (bin, value) in spectrum.iter().enumerate().skip(1) {
            let band = (3.0 * (bin as f32 * bin_hertz / 100.0).log2()).floor();
            if (0.0..bands.len() as f32).contains(&band) {
                bands[band as usize] += value.norm_sqr();
            }
        }
        let length = bands.iter().map(|x| x * x).sum::<f32>().sqrt();
        bands.iter().map(|x| x / length).collect()
    }

    #[test]
    fn synthesis_is_deterministic_and_loops_at_the_configured_level() {
        let bank = SoundBank::synthesized(16_000).unwrap();
        assert_eq!(bank, SoundBank::synthesized(16_000).unwrap());
        assert_eq!(bank.len(), 21 + BACKGROUND_SOUND_NAMES.len());
        for (id, category) in ObjectCategory::ALL.into_iter().enumerate() {
            assert_eq!(SoundBank::category_sound(category) as usize, id);
            assert_eq!(bank.sound(id as u16).unwrap().name, category.name());
        }
        assert_eq!(bank.id_of("rain"), Some(22));
        for sound in (0..bank.len()).map(|id| bank.sound(id as u16).unwrap()) {
            assert_eq!(sound.samples.len(), 16_000);
            let rms = mean_square(&sound.samples).sqrt();
            assert!(
                (rms - SYNTHESIZED_RMS).abs() < 1e-4,
                "{}: {rms}",
                sound.name
            );
            // The loop is seamless: the step across the seam is no larger than the largest
            // step inside it.
            let largest_step = sound
                .samples
                .windows(2)
                .map(|pair| (pair[1] - pair[0]).abs())
                .fold(0.0, f32::max);
            let seam = (sound.samples[0] - sound.samples[15_999]).abs();
            assert!(seam <= largest_step, "{}", sound.name);
        }
        // Other rates work, with the harmonics above the Nyquist frequency left out.
        let low = SoundBank::synthesized(8_000).unwrap();
        assert!(low.sound(20).unwrap().samples.iter().all(|x| x.is_finite()));
        assert!(matches!(
            SoundBank::synthesized(0),
            Err(SoundError::ZeroSampleRate)
        ));
    }

    #[test]
    fn category_sounds_differ_pairwise() {
        let bank = SoundBank::synthesized(16_000).unwrap();
        let profiles: Vec<Vec<f32>> = (0..bank.len())
            .map(|id| third_octave_profile(&bank.sound(id as u16).unwrap().samples, 16_000))
            .collect();
        let mut most_similar = 0.0f32;
        for first in 0..profiles.len() {
            for second in first + 1..profiles.len() {
                let similarity: f32 = profiles[first]
                    .iter()
                    .zip(&profiles[second])
                    .map(|(a, b)| a * b)
                    .sum();
                most_similar = most_similar.max(similarity);
                assert!(
                    similarity < 0.9,
                    "sounds {first} and {second}: spectral similarity {similarity}"
                );
            }
        }
        println!("largest spectral similarity of two sounds: {most_similar:.3}");
    }

    #[test]
    fn a_window_wraps_around_the_loop() {
        let sound = Sound {
            name: "ramp".into(),
            samples: (0..10).map(|x| x as f32).collect(),
        };
        assert_eq!(sound.segment_count(4), 2);
        let mut window = [0.0; 4];
        sound.write_segment(3, &mut window);
        assert_eq!(window, [4.0, 5.0, 6.0, 7.0]);
        assert_eq!(sound.segment_count(16), 1);
        let mut long = [0.0; 12];
        sound.write_segment(0, &mut long);
        assert_eq!(long[10..], [0.0, 1.0]);
    }

    #[test]
    fn wav_overrides_are_read_back() {
        let directory = temporary_directory("round-trip");
        let stereo = directory.join("stereo.wav");
        let spec = hound::WavSpec {
            channels: 2,
            sample_rate: 16_000,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut writer = hound::WavWriter::create(&stereo, spec).unwrap();
        let left: Vec<i16> = (0..800).map(|x| (x * 40 - 16_000) as i16).collect();
        for &sample in &left {
            writer.write_sample(sample).unwrap();
            writer.write_sample(-sample).unwrap();
        }
        writer.finalize().unwrap();
        let float = directory.join("float.wav");
        let spec = hound::WavSpec {
            channels: 1,
            bits_per_sample: 32,
            sample_format: hound::SampleFormat::Float,
            ..spec
        };
        let mut writer = hound::WavWriter::create(&float, spec).unwrap();
        for sample in [0.25f32, -0.5, 0.75] {
            writer.write_sample(sample).unwrap();
        }
        writer.finalize().unwrap();

        let overrides = BTreeMap::from([
            ("sofa".to_owned(), stereo.clone()),
            ("rain".to_owned(), float.clone()),
        ]);
        let synthesized = SoundBank::synthesized(16_000).unwrap();
        let bank = synthesized.clone().with_overrides(&overrides).unwrap();
        let sofa = &bank
            .sound(SoundBank::category_sound(ObjectCategory::Sofa))
            .unwrap()
            .samples;
        let expected: Vec<f32> = left.iter().map(|&x| x as f32 / 32_768.0).collect();
        assert_eq!(*sofa, expected);
        assert_eq!(bank.sound(22).unwrap().samples, [0.25, -0.5, 0.75]);
        // The others stay synthesised.
        assert_eq!(bank.sound(0), synthesized.sound(0));
        std::fs::remove_dir_all(directory).unwrap();
    }

    #[test]
    fn bad_wav_overrides_are_errors_that_name_the_file() {
        let directory = temporary_directory("errors");
        let not_wav = directory.join("not-a-wav.wav");
        std::fs::write(&not_wav, "this is text").unwrap();
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 44_100,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let wrong_rate = directory.join("44k.wav");
        let mut writer = hound::WavWriter::create(&wrong_rate, spec).unwrap();
        writer.write_sample(100i16).unwrap();
        writer.finalize().unwrap();
        let empty = directory.join("empty.wav");
        let spec = hound::WavSpec {
            sample_rate: 16_000,
            ..spec
        };
        hound::WavWriter::create(&empty, spec)
            .unwrap()
            .finalize()
            .unwrap();
        let missing = directory.join("missing.wav");

        let bank = SoundBank::synthesized(16_000).unwrap();
        let error_for = |name: &str, path: &Path| {
            let overrides = BTreeMap::from([(name.to_owned(), path.to_owned())]);
            let error = bank.clone().with_overrides(&overrides).unwrap_err();
            let message = error.to_string();
            (error, message)
        };
        let (error, message) = error_for("chair", &not_wav);
        assert!(matches!(error, SoundError::Unreadable { .. }));
        assert!(message.contains("not-a-wav.wav"), "{message}");
        let (error, message) = error_for("chair", &wrong_rate);
        assert!(matches!(
            error,
            SoundError::SampleRate {
                found: 44_100,
                expected: 16_000,
                ..
            }
        ));
        assert!(message.contains("44k.wav"), "{message}");
        let (error, message) = error_for("chair", &empty);
        assert!(matches!(error, SoundError::Empty { .. }));
        assert!(message.contains("empty.wav"), "{message}");
        let (error, message) = error_for("chair", &missing);
        assert!(matches!(error, SoundError::Unreadable { .. }));
        assert!(message.contains("missing.wav"), "{message}");
        let (error, _) = error_for("teapot", &empty);
        assert!(matches!(error, SoundError::UnknownName { .. }));
        std::fs::remove_dir_all(directory).unwrap();
    }

    /// A 16 kHz mono WAV file of `samples` in `format` (16-bit integers or 32-bit floats).
    fn wav_bytes(format: hound::SampleFormat, samples: &[f32]) -> Vec<u8> {
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 16_000,
            bits_per_sample: if format == hound::SampleFormat::Float {
                32
            } else {
                16
            },
            sample_format: format,
        };
        let mut bytes = std::io::Cursor::new(Vec::new());
        let mut writer = hound::WavWriter::new(&mut bytes, spec).unwrap();
        for &sample in samples {
            match format {
                hound::SampleFormat::Float => writer.write_sample(sample).unwrap(),
                hound::SampleFormat::Int => writer.write_sample((sample * 1000.0) as i16).unwrap(),
            }
        }
        writer.finalize().unwrap();
        bytes.into_inner()
    }

    /// The error of reading `bytes` as the chair's sound from a file called `name`.
    fn read_error(directory: &Path, name: &std::ffi::OsStr, bytes: &[u8]) -> String {
        let path = directory.join(name);
        std::fs::write(&path, bytes).unwrap();
        let overrides = BTreeMap::from([("chair".to_owned(), path)]);
        let bank = SoundBank::synthesized(16_000).unwrap();
        bank.with_overrides(&overrides).unwrap_err().to_string()
    }

    /// The offset of the data chunk's length in a WAV file written by hound.
    fn data_length_offset(bytes: &[u8]) -> usize {
        bytes
            .windows(4)
            .position(|window| window == b"data")
            .unwrap()
            + 4
    }

    #[test]
    fn malformed_wav_files_are_errors_that_name_the_file_and_the_fault() {
        let directory = temporary_directory("malformed");
        let error = |name: &str, bytes: &[u8]| read_error(&directory, name.as_ref(), bytes);
        let valid = wav_bytes(hound::SampleFormat::Int, &[0.1, 0.2, -0.3, 0.4]);

        let message = error("empty.wav", &[]);
        assert!(
            message.contains("empty.wav: not a readable WAV file"),
            "{message}"
        );
        let message = error("cut.wav", &valid[..valid.len() - 3]);
        assert!(
            message.contains("cut.wav: not a readable WAV file"),
            "{message}"
        );
        let message = error("header-cut.wav", &valid[..20]);
        assert!(
            message.contains("header-cut.wav: not a readable WAV file"),
            "{message}"
        );
        let mut wrong_magic = valid.clone();
        wrong_magic[..4].copy_from_slice(b"RIFX");
        let message = error("magic.wav", &wrong_magic);
        assert!(
            message.contains("magic.wav: not a readable WAV file"),
            "{message}"
        );

        // A data chunk claiming 4 GiB over 8 bytes of samples: the reader must stop at the
        // end of the file rather than allocate what the header claims.
        let mut huge = valid.clone();
        let offset = data_length_offset(&huge);
        huge[offset..offset + 4].copy_from_slice(&0xffff_fff0u32.to_le_bytes());
        let message = error("huge.wav", &huge);
        assert!(
            message.contains("huge.wav: not a readable WAV file"),
            "{message}"
        );

        for value in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
            let bytes = wav_bytes(hound::SampleFormat::Float, &[0.5, -0.25, value, 0.0]);
            let message = error("non-finite.wav", &bytes);
            assert!(
                message.contains("non-finite.wav: sample 2 of the first channel is")
                    && message.contains("must be finite"),
                "{message}"
            );
        }
        std::fs::remove_dir_all(directory).unwrap();
    }

    #[cfg(unix)]
    #[test]
    fn a_wav_file_under_a_non_utf8_path_is_named() {
        use std::os::unix::ffi::OsStrExt;
        let directory = temporary_directory("non-utf8");
        let message = read_error(
            &directory,
            std::ffi::OsStr::from_bytes(b"ch\xffair.wav"),
            b"RIFF",
        );
        assert!(
            message.contains("ch\u{fffd}air.wav: not a readable WAV file"),
            "{message}"
        );
        std::fs::remove_dir_all(directory).unwrap();
    }
}
