use serde::{Deserialize, Serialize};
use vxn_components::{SUB_VIEW_COUNT, Task};

use crate::architecture::Preset;
use crate::inputs::{ImageSize, ObservationLayout, SpectrogramSize};
use crate::nn::{CompactCnn, ConvLayerConfig, ResNet50};
use crate::{AgentError, AgentResult};

/// Which sensor streams feed the episodic encoder (the paper's Table 4a ablation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Modalities {
    pub rgb: bool,
    pub depth: bool,
    pub audio: bool,
}

impl Modalities {
    /// RGB, depth and audio.
    pub const ALL: Modalities = Modalities {
        rgb: true,
        depth: true,
        audio: true,
    };

    /// How many streams are on.
    pub fn count(&self) -> usize {
        [self.rgb, self.depth, self.audio]
            .into_iter()
            .filter(|&on| on)
            .count()
    }
}

/// How the target embedding `G` (the paper's "target description") is built (the paper's
/// Table 4b ablation).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetEmbeddingVariant {
    /// `G = g'_k`: the episode's own target only (`N_G` tokens).
    EpisodicTarget,
    /// `G = g'_k + τ_k`: the episode's target plus its task embedding (`N_G` tokens).
    EpisodicTargetWithTaskEmbedding,
    /// `G = [g'_I + τ_I, g'_A + τ_A, g'_T + τ_T, g'_L + τ_L]`, absent targets zero
    /// (`4 N_G` tokens): the paper's augmented target description.
    Augmented,
}

/// The CNN behind a visual or depth encoder.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ImageBackboneConfig {
    /// Convolutions with ReLUs (conv 8×8 → 4×4 → 3×3 in the presets).
    Compact { layers: Vec<ConvLayerConfig> },
    /// torchvision's ResNet50 layout; `base_width` 64 is the standard network.
    ResNet50 { base_width: usize },
}

impl ImageBackboneConfig {
    /// `(channels, height, width)` of the feature map for an input image.
    fn feature_shape(
        &self,
        channels: usize,
        size: ImageSize,
    ) -> Result<(usize, usize, usize), String> {
        match self {
            Self::Compact { layers } => {
                CompactCnn::output_shape(layers, channels, size.height, size.width)
            }
            Self::ResNet50 { base_width } => {
                if *base_width == 0 || size.height < 32 || size.width < 32 {
                    return Err(format!(
                        "a ResNet50 needs a positive width and images of at least 32×32, not \
                         {}×{}",
                        size.height, size.width
                    ));
                }
                Ok((
                    ResNet50::output_channels(*base_width),
                    ResNet50::output_side(size.height),
                    ResNet50::output_side(size.width),
                ))
            }
        }
    }
}

/// The intra-modal encoders `f_Img`, `f_Dep`, `f_Aud`.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderConfig {
    pub visual: ImageBackboneConfig,
    pub depth: ImageBackboneConfig,
    /// `f_Aud`'s convolutions (conv 8×8 → 4×4 → 3×3), then a linear layer.
    pub audio: Vec<ConvLayerConfig>,
    /// Image feature maps are average-pooled to this many cells a side; each cell becomes a
    /// token, so a goal image is `N_I = token_grid²` tokens (the paper's 16 at 4).
    pub token_grid: usize,
}

/// The instruction encoder: word embeddings and a bidirectional LSTM.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LanguageConfig {
    /// Words in the instruction vocabulary, `<PAD>` and `<UNK>` included.
    pub vocabulary_size: usize,
    pub word_embedding_size: usize,
    /// `N_L`, the longest instruction in tokens.
    pub instruction_tokens: usize,
}

/// What a navigation model senses, which tasks it serves and how it encodes inputs and
/// targets: shared by VIENNA and the Seq2Seq baseline.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PerceptionConfig {
    /// `d`, the width of every token.
    pub hidden_size: usize,
    /// The tasks the model serves (VIENNA gives each its own private planner layers). One task
    /// makes a single-task (ST) model, all four the multitask (MT) model.
    pub tasks: Vec<Task>,
    pub modalities: Modalities,
    /// How `G` is built; named after the paper's "target description".
    pub target_description: TargetEmbeddingVariant,
    pub encoders: EncoderConfig,
    pub language: LanguageConfig,
    pub observations: ObservationLayout,
}

impl PerceptionConfig {
    /// The perception of `preset`.
    pub fn preset(preset: Preset) -> Self {
        match preset {
            Preset::CpuSmall => Self::cpu_small(),
            Preset::Paper => Self::paper(),
        }
    }

    /// The paper's: d = 512, ImageNet-layout ResNet50 for RGB 224², a one-channel ResNet50
    /// (DD-PPO's half-width depth network) for depth 256², SoundSpaces' audio CNN for 41×44×2
    /// spectrograms, N_I = 16, N_L = 120, all four tasks.
    pub fn paper() -> Self {
        Self {
            hidden_size: 512,
            tasks: Task::ALL.to_vec(),
            modalities: Modalities::ALL,
            target_description: TargetEmbeddingVariant::Augmented,
            encoders: EncoderConfig {
                visual: ImageBackboneConfig::ResNet50 { base_width: 64 },
                depth: ImageBackboneConfig::ResNet50 { base_width: 32 },
                audio: vec![conv(32, 8, 4, 0), conv(64, 4, 2, 0), conv(64, 3, 1, 0)],
                token_grid: 4,
            },
            language: LanguageConfig {
                vocabulary_size: 2504,
                word_embedding_size: 256,
                instruction_tokens: 120,
            },
            observations: ObservationLayout {
                rgb: ImageSize::square(224),
                depth: ImageSize::square(256),
                audio: SpectrogramSize {
                    frequency_bins: 41,
                    time_frames: 44,
                },
                max_depth: 10.0,
            },
        }
    }

    /// A CPU-sized one: d = 128; 32² RGB and depth through compact CNNs of 16 channels
    /// (conv 4×4 stride 4 → 3×3 stride 2 → 3×3, ending in the 4×4 token grid, so N_I = 16);
    /// 16×16×2 spectrograms through SoundSpaces' conv 8×8 → 4×4 → 3×3 at 16 channels; N_L = 48.
    pub fn cpu_small() -> Self {
        let image_layers = vec![conv(16, 4, 4, 0), conv(16, 3, 2, 1), conv(16, 3, 1, 1)];
        Self {
            hidden_size: 128,
            encoders: EncoderConfig {
                visual: ImageBackboneConfig::Compact {
                    layers: image_layers.clone(),
                },
                depth: ImageBackboneConfig::Compact {
                    layers: image_layers,
                },
                audio: vec![conv(16, 8, 4, 2), conv(16, 4, 2, 1), conv(16, 3, 1, 1)],
                token_grid: 4,
            },
            language: LanguageConfig {
                vocabulary_size: 1024,
                word_embedding_size: 64,
                instruction_tokens: 48,
            },
            observations: ObservationLayout {
                rgb: ImageSize::square(32),
                depth: ImageSize::square(32),
                audio: SpectrogramSize {
                    frequency_bins: 16,
                    time_frames: 16,
                },
                max_depth: 10.0,
            },
            ..Self::paper()
        }
    }

    /// `N_I`, tokens of a goal image.
    pub fn image_tokens(&self) -> usize {
        self.encoders.token_grid * self.encoders.token_grid
    }

    /// `N_G = max(N_I, N_A, 1, N_L)`, tokens of each task's part of `G`.
    pub fn target_tokens(&self) -> usize {
        self.image_tokens()
            .max(SUB_VIEW_COUNT)
            .max(self.language.instruction_tokens)
    }

    /// Tokens of `G`: `4 N_G` for the augmented description, `N_G` otherwise.
    pub fn description_tokens(&self) -> usize {
        match self.target_description {
            TargetEmbeddingVariant::Augmented => Task::ALL.len() * self.target_tokens(),
            _ => self.target_tokens(),
        }
    }

    /// Whether the visual encoder `f_Img` exists: for RGB observations or goal images.
    pub fn has_visual_encoder(&self) -> bool {
        self.modalities.rgb || self.tasks.contains(&Task::ImageGoal)
    }

    /// Whether the audio encoder `f_Aud` exists: for audio observations or goal sounds.
    pub fn has_audio_encoder(&self) -> bool {
        self.modalities.audio || self.tasks.contains(&Task::AudioGoal)
    }

    /// Every size of the perception with its name, for [`check_sizes`].
    fn sizes(&self) -> Vec<(String, usize)> {
        let layout = &self.observations;
        let language = &self.language;
        let mut sizes: Vec<(String, usize)> = [
            ("hidden_size", self.hidden_size),
            ("token_grid", self.encoders.token_grid),
            ("vocabulary_size", language.vocabulary_size),
            ("word_embedding_size", language.word_embedding_size),
            ("instruction_tokens", language.instruction_tokens),
            ("rgb height", layout.rgb.height),
            ("rgb width", layout.rgb.width),
            ("depth height", layout.depth.height),
            ("depth width", layout.depth.width),
            ("audio frequency_bins", layout.audio.frequency_bins),
            ("audio time_frames", layout.audio.time_frames),
        ]
        .into_iter()
        .map(|(name, value)| (name.to_owned(), value))
        .collect();
        let encoders = [
            ("visual", &self.encoders.visual),
            ("depth", &self.encoders.depth),
        ];
        for (encoder, backbone) in encoders {
            match backbone {
                ImageBackboneConfig::Compact { layers } => {
                    sizes.extend(convolution_sizes(encoder, layers));
                }
                ImageBackboneConfig::ResNet50 { base_width } => {
                    sizes.push((format!("{encoder} base_width"), *base_width));
                }
            }
        }
        sizes.extend(convolution_sizes("audio", &self.encoders.audio));
        sizes
    }

    /// Checks that the numbers fit together and the encoders fit the inputs.
    pub fn validate(&self) -> AgentResult<()> {
        check_sizes(self.sizes())?;
        let fail = |message: String| Err(AgentError::Config(message));
        let d = self.hidden_size;
        if d == 0 || !d.is_multiple_of(2) {
            return fail(format!("hidden_size {d} must be positive and even"));
        }
        let mut tasks = self.tasks.clone();
        tasks.sort();
        tasks.dedup();
        if tasks.is_empty() || tasks.len() != self.tasks.len() {
            return fail(format!(
                "tasks {:?} must be distinct and not empty",
                self.tasks
            ));
        }
        if self.modalities.count() == 0 {
            return fail("at least one modality must be on".into());
        }
        if self.encoders.token_grid == 0 {
            return fail("token_grid must be positive".into());
        }
        let language = &self.language;
        if language.vocabulary_size < 2
            || language.word_embedding_size == 0
            || language.instruction_tokens == 0
        {
            return fail(format!("language settings {language:?} are degenerate"));
        }
        let layout = &self.observations;
        if !layout.max_depth.is_finite() || layout.max_depth <= 0.0 {
            return fail(format!(
                "max_depth {} must be positive and finite",
                layout.max_depth
            ));
        }
        let grid = self.encoders.token_grid;
        let image_encoders = [
            (
                self.has_visual_encoder(),
                "visual",
                &self.encoders.visual,
                3,
                layout.rgb,
            ),
            (
                self.modalities.depth,
                "depth",
                &self.encoders.depth,
                1,
                layout.depth,
            ),
        ];
        for (present, encoder, backbone, channels, size) in image_encoders {
            if !present {
                continue;
            }
            let (_, height, width) = backbone
                .feature_shape(channels, size)
                .map_err(|message| AgentError::Config(format!("{encoder} encoder: {message}")))?;
            // The pooling onto the token grid is a dense [grid², height × width] matrix.
            let pooling = (height * width).checked_mul(grid * grid);
            if pooling.is_none_or(|elements| elements > MAX_POOLING_ELEMENTS) {
                return fail(format!(
                    "{encoder} encoder: pooling its {height}×{width} feature map onto a \
                     {grid}×{grid} token grid takes more than {MAX_POOLING_ELEMENTS} weights"
                ));
            }
        }
        if self.has_audio_encoder() {
            CompactCnn::output_shape(
                &self.encoders.audio,
                2,
                layout.audio.frequency_bins,
                layout.audio.time_frames,
            )
            .map_err(|message| AgentError::Config(format!("audio encoder: {message}")))?;
        }
        Ok(())
    }

    /// `(channels, height, width)` of the visual feature map.
    pub(crate) fn visual_features(&self) -> (usize, usize, usize) {
        self.encoders
            .visual
            .feature_shape(3, self.observations.rgb)
            .expect("validated")
    }

    /// `(channels, height, width)` of the depth feature map.
    pub(crate) fn depth_features(&self) -> (usize, usize, usize) {
        self.encoders
            .depth
            .feature_shape(1, self.observations.depth)
            .expect("validated")
    }

    /// `(channels, height, width)` of the audio feature map.
    pub(crate) fn audio_features(&self) -> (usize, usize, usize) {
        let audio = self.observations.audio;
        CompactCnn::output_shape(
            &self.encoders.audio,
            2,
            audio.frequency_bins,
            audio.time_frames,
        )
        .expect("validated")
    }
}

/// The largest value any size of a model config may take (widths, depths, channels, kernels,
/// strides, paddings, image sides, vocabulary and token counts, and the number of convolutions
/// of an encoder): far above any network of this crate (the paper's largest size is its
/// 2504-word vocabulary), and small enough that no product of a few sizes overflows and that a
/// config read from a file cannot make validation or shape recording compute absurd shapes.
pub const MAX_MODEL_SIZE: usize = 1 << 14;

/// The most elements of the matrix pooling an image feature map onto the token grid (the
/// paper's is 7 × 7 × 4², 784): it is built with the network, outside the checkpoint's weights.
pub const MAX_POOLING_ELEMENTS: usize = 1 << 24;

/// Fails on the first of the named `sizes` above [`MAX_MODEL_SIZE`].
pub(crate) fn check_sizes(sizes: impl IntoIterator<Item = (String, usize)>) -> AgentResult<()> {
    match sizes.into_iter().find(|(_, value)| *value > MAX_MODEL_SIZE) {
        Some((name, value)) => Err(AgentError::Config(format!(
            "{name} {value} is larger than the largest model size, {MAX_MODEL_SIZE}"
        ))),
        None => Ok(()),
    }
}

/// The sizes of a compact CNN's convolutions (and their number), named after `encoder`.
fn convolution_sizes(encoder: &str, layers: &[ConvLayerConfig]) -> Vec<(String, usize)> {
    let mut sizes = vec![(format!("{encoder} convolution count"), layers.len())];
    for (index, layer) in layers.iter().enumerate() {
        for (name, value) in [
            ("channels", layer.channels),
            ("kernel", layer.kernel),
            ("stride", layer.stride),
            ("padding", layer.padding),
        ] {
            sizes.push((format!("{encoder} convolution {index} {name}"), value));
        }
    }
    sizes
}

/// One convolution of a compact CNN.
pub(crate) const fn conv(
    channels: usize,
    kernel: usize,
    stride: usize,
    padding: usize,
) -> ConvLayerConfig {
    ConvLayerConfig {
        channels,
        kernel,
        stride,
        padding,
    }
}
