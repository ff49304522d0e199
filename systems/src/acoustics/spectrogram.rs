//! Binaural spectrogram observations: `|STFT|`, mean-pooled, `log1p`, as SoundSpaces computes
//! them.

use std::f32::consts::TAU;
use std::sync::Arc;

use realfft::num_complex::Complex;
use realfft::{RealFftPlanner, RealToComplex};
use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError};

/// How a binaural signal becomes a spectrogram observation. The defaults are SoundSpaces'
/// (`n_fft` 512, hop 160, window 400, 4 × 4 mean pooling, 1 s): at 16 kHz, 65 × 26 per ear.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SpectrogramConfig {
    /// Length of each FFT, samples; the spectrogram has `n_fft / 2 + 1` frequency bins before
    /// pooling.
    pub n_fft: usize,
    /// Samples between the centres of consecutive frames.
    pub hop_length: usize,
    /// Length of the periodic Hann window, at most `n_fft`; it is centred in the FFT frame.
    pub window_length: usize,
    /// Frequency bins averaged into one output row.
    pub pool_frequency: usize,
    /// Frames averaged into one output column.
    pub pool_time: usize,
    /// Length of the signal an observation covers, seconds.
    pub duration_seconds: f32,
}

impl Default for SpectrogramConfig {
    fn default() -> Self {
        Self {
            n_fft: 512,
            hop_length: 160,
            window_length: 400,
            pool_frequency: 4,
            pool_time: 4,
            duration_seconds: 1.0,
        }
    }
}

impl SpectrogramConfig {
    /// A preset with the paper's 41 × 44 per ear at 16 kHz. The paper does not give its
    /// parameters; this keeps SoundSpaces' 1 s and 4 × 4 pooling and takes a 20 ms FFT and window
    /// (320 samples: 161 bins, pooled into 41 rows, the last padded with zeros as SoundSpaces
    /// pads) and a hop of 91 samples (1 + ⌊16000 / 91⌋ = 176 frames, pooled into 44 columns).
    pub fn paper() -> Self {
        Self {
            n_fft: 320,
            hop_length: 91,
            window_length: 320,
            ..Self::default()
        }
    }

    /// Checks value ranges for signals at `sample_rate`; on failure gives the key (relative to
    /// the table) and what was expected.
    pub fn validate(&self, sample_rate: u32) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        let at_least_one = [
            ("n_fft", self.n_fft),
            ("hop_length", self.hop_length),
            ("window_length", self.window_length),
            ("pool_frequency", self.pool_frequency),
            ("pool_time", self.pool_time),
        ];
        for (key, value) in at_least_one {
            if value == 0 {
                checks.fail(key, "expected at least 1, found 0");
            }
        }
        if self.n_fft < 2 {
            checks.fail(
                "n_fft",
                format!("expected at least 2, found {}", self.n_fft),
            );
        }
        if self.window_length > self.n_fft {
            checks.fail(
                "window_length",
                format!(
                    "expected at most n_fft ({}), found {}",
                    self.n_fft, self.window_length
                ),
            );
        }
        let samples = self.duration_seconds * sample_rate as f32;
        if !(samples.is_finite() && samples.round() as usize > self.n_fft / 2) {
            checks.fail(
                "duration_seconds",
                format!(
                    "expected a duration longer than half an FFT ({} samples at {sample_rate} \
                     Hz), found {} s",
                    self.n_fft / 2,
                    self.duration_seconds
                ),
            );
        }
        checks.finish()
    }

    /// Samples in the signal of one observation at `sample_rate`.
    pub fn sample_count(&self, sample_rate: u32) -> usize {
        (self.duration_seconds * sample_rate as f32).round() as usize
    }

    /// Frequency bins and frames before pooling, for signals at `sample_rate`.
    fn unpooled_shape(&self, sample_rate: u32) -> (usize, usize) {
        (
            self.n_fft / 2 + 1,
            1 + self.sample_count(sample_rate) / self.hop_length,
        )
    }

    /// Rows (pooled frequency bins) and columns (pooled frames) of each ear's spectrogram for
    /// signals at `sample_rate`.
    pub fn shape(&self, sample_rate: u32) -> (usize, usize) {
        let (bins, frames) = self.unpooled_shape(sample_rate);
        (
            bins.div_ceil(self.pool_frequency),
            frames.div_ceil(self.pool_time),
        )
    }

    /// Floats in one binaural spectrogram, `rows · columns · 2`.
    pub fn binaural_len(&self, sample_rate: u32) -> usize {
        let (rows, columns) = self.shape(sample_rate);
        rows * columns * 2
    }
}

/// The reusable buffers and FFT plan that turn binaural signals into spectrograms; computing one
/// allocates nothing. Each thread needs its own.
pub struct SpectrogramScratch {
    config: SpectrogramConfig,
    sample_count: usize,
    rows: usize,
    columns: usize,
    frames: usize,
    fft: Arc<dyn RealToComplex<f32>>,
    /// The Hann window, zero-padded to `n_fft` and centred.
    window: Vec<f32>,
    frame: Vec<f32>,
    spectrum: Vec<Complex<f32>>,
    fft_scratch: Vec<Complex<f32>>,
    /// One ear's pooled sums, `rows × columns`.
    pooled: Vec<f32>,
}

impl SpectrogramScratch {
    /// Buffers for `config` and signals at `sample_rate`.
    ///
    /// # Panics
    ///
    /// When `config` does not pass [`SpectrogramConfig::validate`] for `sample_rate`.
    pub fn new(config: &SpectrogramConfig, sample_rate: u32) -> Self {
        if let Err(error) = config.validate(sample_rate) {
            panic!("invalid spectrogram config, {error}");
        }
        let fft = RealFftPlanner::<f32>::new().plan_fft_forward(config.n_fft);
        let offset = (config.n_fft - config.window_length) / 2;
        let mut window = vec![0.0; config.n_fft];
        for index in 0..config.window_length {
            let phase = TAU * index as f32 / config.window_length as f32;
            window[offset + index] = 0.5 - 0.5 * phase.cos();
        }
        let (rows, columns) = config.shape(sample_rate);
        let (_, frames) = config.unpooled_shape(sample_rate);
        Self {
            config: config.clone(),
            sample_count: config.sample_count(sample_rate),
            rows,
            columns,
            frames,
            window,
            frame: fft.make_input_vec(),
            spectrum: fft.make_output_vec(),
            fft_scratch: fft.make_scratch_vec(),
            pooled: vec![0.0; rows * columns],
            fft,
        }
    }

    /// Rows and columns of each ear's spectrogram.
    pub fn shape(&self) -> (usize, usize) {
        (self.rows, self.columns)
    }

    /// Samples each ear's signal must have.
    pub fn sample_count(&self) -> usize {
        self.sample_count
    }

    /// Writes the spectrogram of the binaural signal `(left, right)` to `out`, laid out
    /// `[rows, columns, 2]` (the ear varies fastest): per ear, the magnitude of the short-time
    /// Fourier transform, averaged over blocks of `pool_frequency × pool_time` (partial blocks at
    /// the high-frequency and late ends are averaged with zeros, as scikit-image's
    /// `block_reduce` does), then `log1p`. Frames are centred on every `hop_length`-th sample,
    /// the signal reflected at both ends (librosa's `center=True`, SoundSpaces' setting).
    ///
    /// # Panics
    ///
    /// When a signal does not have [`Self::sample_count`] samples or `out` does not have
    /// `rows · columns · 2` floats.
    pub fn binaural(&mut self, left: &[f32], right: &[f32], out: &mut [f32]) {
        assert_eq!(out.len(), self.rows * self.columns * 2, "output length");
        for (ear, signal) in [left, right].into_iter().enumerate() {
            self.pool_magnitudes(signal);
            for (cell, &sum) in self.pooled.iter().enumerate() {
                out[2 * cell + ear] = sum.ln_1p();
            }
        }
    }

    /// Fills `pooled` with the mean-pooled STFT magnitudes of `signal`.
    fn pool_magnitudes(&mut self, signal: &[f32]) {
        assert_eq!(signal.len(), self.sample_count, "signal length");
        let half = (self.config.n_fft / 2) as isize;
        let last = signal.len() as isize - 1;
        let block_size = (self.config.pool_frequency * self.config.pool_time) as f32;
        self.pooled.fill(0.0);
        for frame_index in 0..self.frames {
            let start = (frame_index * self.config.hop_length) as isize - half;
            for (offset, (sample, weight)) in self.frame.iter_mut().zip(&self.window).enumerate() {
                // numpy's "reflect" padding: −1 ↦ 1, len ↦ len − 2. Frames reach at most half an
                // FFT beyond either end, less than the signal's length, so one reflection does.
                let mut index = start + offset as isize;
                if index < 0 {
                    index = -index;
                } else if index > last {
                    index = 2 * last - index;
                }
                *sample = signal[index as usize] * weight;
            }
            self.fft
                .process_with_scratch(&mut self.frame, &mut self.spectrum, &mut self.fft_scratch)
                .expect("the buffers have the FFT's lengths");
            let column = frame_index / self.config.pool_time;
            for (bin, value) in self.spectrum.iter().enumerate() {
                let row = bin / self.config.pool_frequency;
                self.pooled[row * self.columns + column] += value.norm() / block_size;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tone(frequency: f32, amplitude: f32, length: usize, sample_rate: u32) -> Vec<f32> {
        (0..length)
            .map(|index| amplitude * (TAU * frequency * index as f32 / sample_rate as f32).sin())
            .collect()
    }

    #[test]
    fn shapes_are_soundspaces_and_the_papers() {
        assert_eq!(SpectrogramConfig::default().shape(16_000), (65, 26));
        assert_eq!(SpectrogramConfig::paper().shape(16_000), (41, 44));
        let mut scratch = SpectrogramScratch::new(&SpectrogramConfig::paper(), 16_000);
        let signal = vec![0.0; 16_000];
        let mut out = vec![1.0; 41 * 44 * 2];
        scratch.binaural(&signal, &signal, &mut out);
        assert!(out.iter().all(|&x| x == 0.0));
    }

    #[test]
    fn a_pure_tone_lands_in_its_frequency_bin_with_the_windowed_amplitude() {
        let sample_rate = 16_000;
        // Unpooled, to see single bins: bin 64 of a 512-point FFT is 2 kHz.
        let config = SpectrogramConfig {
            pool_frequency: 1,
            pool_time: 1,
            ..SpectrogramConfig::default()
        };
        let mut scratch = SpectrogramScratch::new(&config, sample_rate);
        let (rows, columns) = scratch.shape();
        assert_eq!((rows, columns), (257, 101));
        let amplitude = 0.5;
        let left = tone(2000.0, amplitude, 16_000, sample_rate);
        let right = vec![0.0; 16_000];
        let mut out = vec![0.0; rows * columns * 2];
        scratch.binaural(&left, &right, &mut out);
        // A windowed sinusoid's transform at its own frequency has magnitude A/2 · Σ w, and a
        // periodic Hann window of 400 samples sums to 200.
        let expected = amplitude / 2.0 * 200.0;
        for column in 5..columns - 5 {
            let value = |row: usize| out[2 * (row * columns + column)];
            let peak = (0..rows)
                .max_by(|&a, &b| value(a).total_cmp(&value(b)))
                .unwrap();
            assert_eq!(peak, 64);
            let magnitude = value(64).exp_m1();
            assert!((magnitude / expected - 1.0).abs() < 0.01, "{magnitude}");
            // The right ear heard silence.
            assert_eq!(out[2 * (64 * columns + column) + 1], 0.0);
        }

        // With SoundSpaces' 4 × 4 pooling a 3 kHz tone (bin 96) lands in row 24.
        let mut pooled = SpectrogramScratch::new(&SpectrogramConfig::default(), sample_rate);
        let mut out = vec![0.0; 65 * 26 * 2];
        let left = tone(3000.0, amplitude, 16_000, sample_rate);
        pooled.binaural(&left, &right, &mut out);
        let row_energy = |row: usize| {
            (0..26)
                .map(|column| out[2 * (row * 26 + column)])
                .sum::<f32>()
        };
        let peak = (0..65)
            .max_by(|&a, &b| row_energy(a).total_cmp(&row_energy(b)))
            .unwrap();
        assert_eq!(peak, 24);
    }

    #[test]
    fn invalid_configs_name_their_key() {
        let key_of = |config: SpectrogramConfig| config.validate(16_000).unwrap_err().key.unwrap();
        let wide = SpectrogramConfig {
            window_length: 600,
            ..SpectrogramConfig::default()
        };
        assert_eq!(key_of(wide), "window_length");
        let no_hop = SpectrogramConfig {
            hop_length: 0,
            ..SpectrogramConfig::default()
        };
        assert_eq!(key_of(no_hop), "hop_length");
        let short = SpectrogramConfig {
            duration_seconds: 0.01,
            ..SpectrogramConfig::default()
        };
        assert_eq!(key_of(short), "duration_seconds");
        assert_eq!(SpectrogramConfig::default().validate(16_000), Ok(()));
    }
}
