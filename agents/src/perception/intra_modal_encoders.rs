use candle_core::{D, DType, Device, Result, Tensor};
use candle_nn::{Embedding, Linear, Module, VarBuilder, embedding, linear};
use vxn_components::SUB_VIEW_COUNT;

use super::perception_config::{ImageBackboneConfig, Modalities, PerceptionConfig};
use crate::inputs::{ImageSize, ObservationLayout, Observations, check_image_dtype, expect_dims};
use crate::nn::{CompactCnn, ResNet50};
use crate::{AgentError, AgentResult};

/// The features of one step's panorama: `[rows, 12, d]` per modality that is on, orientation
/// embeddings added (`V_t`, `D_t`, `H_t`).
#[derive(Clone, Debug)]
pub struct SensorFeatures {
    pub visual: Option<Tensor>,
    pub depth: Option<Tensor>,
    pub audio: Option<Tensor>,
}

impl SensorFeatures {
    /// The streams that are on, in the order visual, depth, audio.
    pub fn streams(&self) -> Vec<&Tensor> {
        [&self.visual, &self.depth, &self.audio]
            .into_iter()
            .flatten()
            .collect()
    }
}

/// The intra-modal encoders: visual `f_Img`, depth `f_Dep` and audio `f_Aud`, each mapping the
/// 12 sub-views (or listening directions) to 12 × d features, plus the orientation embeddings
/// added to every modality's sub-view `k`.
#[derive(Clone, Debug)]
pub struct IntraModalEncoders {
    visual: Option<ImageEncoder>,
    depth: Option<ImageEncoder>,
    audio: Option<AudioEncoder>,
    orientation_embedding: Embedding,
    modalities: Modalities,
    layout: ObservationLayout,
    image_tokens: usize,
}

impl IntraModalEncoders {
    /// The encoders `config` needs: `f_Img` for RGB or goal images, `f_Dep` for depth, `f_Aud`
    /// for audio or goal sounds.
    pub fn new(config: &PerceptionConfig, vb: VarBuilder) -> Result<Self> {
        let d = config.hidden_size;
        let grid = config.encoders.token_grid;
        let visual = config
            .has_visual_encoder()
            .then(|| {
                ImageEncoder::new(
                    &config.encoders.visual,
                    3,
                    config.observations.rgb,
                    config.visual_features(),
                    grid,
                    d,
                    vb.pp("visual"),
                )
            })
            .transpose()?;
        let depth = config
            .modalities
            .depth
            .then(|| {
                ImageEncoder::new(
                    &config.encoders.depth,
                    1,
                    config.observations.depth,
                    config.depth_features(),
                    grid,
                    d,
                    vb.pp("depth"),
                )
            })
            .transpose()?;
        let audio = config
            .has_audio_encoder()
            .then(|| AudioEncoder::new(config, vb.pp("audio")))
            .transpose()?;
        Ok(Self {
            visual,
            depth,
            audio,
            orientation_embedding: embedding(SUB_VIEW_COUNT, d, vb.pp("orientation_embedding"))?,
            modalities: config.modalities,
            layout: config.observations,
            image_tokens: config.image_tokens(),
        })
    }

    /// Encodes observations whose leading dimensions hold `rows` entries in all (`[rows]` or
    /// `[episodes, steps]`) into `[rows, 12, d]` features per modality that is on.
    pub fn forward(&self, observations: &Observations, rows: usize) -> AgentResult<SensorFeatures> {
        let views = rows * SUB_VIEW_COUNT;
        let layout = &self.layout;
        let visual = match &self.visual {
            Some(encoder) if self.modalities.rgb => {
                let rgb = required(&observations.rgb, "rgb")?;
                check_rows(rgb, rows, &layout.rgb_dims(), "rgb")?;
                check_image_dtype(rgb, "rgb")?;
                let images = rgb.reshape((views, layout.rgb.height, layout.rgb.width, 3))?;
                Some(self.sub_view_features(&encoder.forward_mean(&images)?, rows)?)
            }
            _ => None,
        };
        let depth = match &self.depth {
            Some(encoder) => {
                let depth = required(&observations.depth, "depth")?;
                check_rows(depth, rows, &layout.depth_dims(), "depth")?;
                let images =
                    (depth.reshape((views, layout.depth.height, layout.depth.width, 1))?
                        / layout.max_depth as f64)?;
                Some(self.sub_view_features(&encoder.forward_mean(&images)?, rows)?)
            }
            None => None,
        };
        let audio = match &self.audio {
            Some(encoder) if self.modalities.audio => {
                let audio = required(&observations.audio, "audio")?;
                check_rows(audio, rows, &layout.audio_dims(), "audio")?;
                Some(self.encode_directions(encoder, audio, rows)?)
            }
            _ => None,
        };
        Ok(SensorFeatures {
            visual,
            depth,
            audio,
        })
    }

    /// `f_Img` of goal images `[n, H, W, 3]`: `[n, N_I, d]` tokens, one per cell of the token
    /// grid.
    pub fn encode_goal_images(&self, images: &Tensor) -> AgentResult<Tensor> {
        let encoder = self.visual.as_ref().ok_or_else(|| {
            AgentError::Input("goal images given to a model without image-goal".into())
        })?;
        let count = images.dim(0)?;
        let size = self.layout.rgb;
        expect_dims(images, &[count, size.height, size.width, 3], "goal images")?;
        check_image_dtype(images, "goal images")?;
        let tokens = encoder.forward(images)?;
        debug_assert_eq!(tokens.dim(1)?, self.image_tokens);
        Ok(tokens)
    }

    /// `f_Aud` of goal sounds `[n, 12, F, T, 2]`: `[n, 12, d]`, orientation embeddings added.
    pub fn encode_goal_sounds(&self, sounds: &Tensor) -> AgentResult<Tensor> {
        let encoder = self.audio.as_ref().ok_or_else(|| {
            AgentError::Input("goal sounds given to a model without audio-goal".into())
        })?;
        let count = sounds.dim(0)?;
        check_rows(sounds, count, &self.layout.audio_dims(), "goal sounds")?;
        self.encode_directions(encoder, sounds, count)
    }

    fn encode_directions(
        &self,
        encoder: &AudioEncoder,
        audio: &Tensor,
        rows: usize,
    ) -> AgentResult<Tensor> {
        let spectrogram = self.layout.audio;
        let spectrograms = audio.reshape((
            rows * SUB_VIEW_COUNT,
            spectrogram.frequency_bins,
            spectrogram.time_frames,
            2,
        ))?;
        self.sub_view_features(&encoder.forward(&spectrograms)?, rows)
    }

    /// `[rows × 12, d]` → `[rows, 12, d]` plus the orientation embedding of each sub-view.
    fn sub_view_features(&self, features: &Tensor, rows: usize) -> AgentResult<Tensor> {
        let d = features.dim(D::Minus1)?;
        Ok(features
            .reshape((rows, SUB_VIEW_COUNT, d))?
            .broadcast_add(self.orientation_embedding.embeddings())?)
    }
}

fn required<'a>(tensor: &'a Option<Tensor>, name: &str) -> AgentResult<&'a Tensor> {
    tensor
        .as_ref()
        .ok_or_else(|| AgentError::Input(format!("the model needs {name} observations")))
}

/// Checks that `tensor` is leading dimensions holding `rows` entries, then `trailing`.
fn check_rows(tensor: &Tensor, rows: usize, trailing: &[usize], name: &str) -> AgentResult<()> {
    let dims = tensor.dims();
    let split = dims.len().saturating_sub(trailing.len());
    let leading: usize = dims[..split].iter().product();
    if split == 0 || &dims[split..] != trailing || leading != rows {
        return Err(AgentError::Input(format!(
            "{name} has shape {dims:?}; {rows} rows of {trailing:?} expected"
        )));
    }
    Ok(())
}

/// A visual or depth encoder: a CNN, its feature map average-pooled to a token grid, and a
/// linear layer compressing each cell to `d` ("CNN features fed into a linear layer for
/// dimension compression and flattened into a feature sequence").
#[derive(Clone, Debug)]
struct ImageEncoder {
    backbone: ImageBackbone,
    /// `[grid², h × w]` adaptive average pooling, `None` when the map already is the grid.
    pooling: Option<Tensor>,
    projection: Linear,
    /// ImageNet mean and deviation `[1, 3, 1, 1]` for the RGB ResNet50.
    normalisation: Option<(Tensor, Tensor)>,
}

#[derive(Clone, Debug)]
enum ImageBackbone {
    Compact(CompactCnn),
    ResNet50(ResNet50),
}

impl ImageEncoder {
    fn new(
        config: &ImageBackboneConfig,
        channels: usize,
        input: ImageSize,
        (feature_channels, height, width): (usize, usize, usize),
        grid: usize,
        d: usize,
        vb: VarBuilder,
    ) -> Result<Self> {
        let device = vb.device().clone();
        let (backbone, normalisation) = match config {
            ImageBackboneConfig::Compact { layers } => (
                ImageBackbone::Compact(CompactCnn::new(
                    channels,
                    (input.height, input.width),
                    layers,
                    vb.pp("backbone"),
                )?),
                None,
            ),
            ImageBackboneConfig::ResNet50 { base_width } => {
                let normalisation = (channels == 3)
                    .then(|| -> Result<(Tensor, Tensor)> {
                        Ok((
                            Tensor::new(&[0.485f32, 0.456, 0.406], &device)?
                                .reshape((1, 3, 1, 1))?,
                            Tensor::new(&[0.229f32, 0.224, 0.225], &device)?
                                .reshape((1, 3, 1, 1))?,
                        ))
                    })
                    .transpose()?;
                (
                    ImageBackbone::ResNet50(ResNet50::new(
                        channels,
                        *base_width,
                        vb.pp("backbone"),
                    )?),
                    normalisation,
                )
            }
        };
        let pooling = (height != grid || width != grid)
            .then(|| adaptive_average_pooling(height, width, grid, &device))
            .transpose()?;
        Ok(Self {
            backbone,
            pooling,
            projection: linear(feature_channels, d, vb.pp("projection"))?,
            normalisation,
        })
    }

    /// Channels-last images `[n, H, W, c]` (RGB u8 0–255 or f32 0–1; depth f32 0–1) →
    /// `[n, grid², d]` tokens.
    fn forward(&self, images: &Tensor) -> Result<Tensor> {
        self.projection.forward(&self.pooled_cells(images)?)
    }

    /// Channels-last images → the mean of their tokens `[n, d]`: each sub-view's feature. The
    /// cells are averaged before the (affine) projection, which gives the same vector for a
    /// sixteenth of the work.
    fn forward_mean(&self, images: &Tensor) -> Result<Tensor> {
        self.projection
            .forward(&self.pooled_cells(images)?.mean(1)?)
    }

    /// Channels-last images → the token grid's feature cells `[n, grid², channels]`.
    fn pooled_cells(&self, images: &Tensor) -> Result<Tensor> {
        let scale = if images.dtype() == DType::U8 {
            1.0 / 255.0
        } else {
            1.0
        };
        let cells = match &self.backbone {
            ImageBackbone::Compact(cnn) => {
                let features = cnn.forward(images, scale)?;
                let (count, height, width, channels) = features.dims4()?;
                features.reshape((count, height * width, channels))?
            }
            ImageBackbone::ResNet50(resnet) => {
                let images = (images.to_dtype(DType::F32)? * scale)?.permute((0, 3, 1, 2))?;
                let images = match &self.normalisation {
                    Some((mean, deviation)) => {
                        images.broadcast_sub(mean)?.broadcast_div(deviation)?
                    }
                    None => images.contiguous()?,
                };
                let features = resnet.forward(&images)?;
                let (count, channels, height, width) = features.dims4()?;
                features
                    .reshape((count, channels, height * width))?
                    .transpose(1, 2)?
            }
        };
        match &self.pooling {
            Some(pooling) => pooling.broadcast_matmul(&cells),
            None => Ok(cells),
        }
    }
}

/// The matrix `[grid², height × width]` averaging each of `grid × grid` cells over the input
/// pixels PyTorch's adaptive average pooling assigns it (`⌊i·h/g⌋ .. ⌈(i+1)·h/g⌉`).
fn adaptive_average_pooling(
    height: usize,
    width: usize,
    grid: usize,
    device: &Device,
) -> Result<Tensor> {
    let window =
        |cell: usize, side: usize| (cell * side / grid)..((cell + 1) * side).div_ceil(grid);
    let mut matrix = vec![0.0f32; height * width * grid * grid];
    for cell_row in 0..grid {
        for cell_column in 0..grid {
            let rows = window(cell_row, height);
            let columns = window(cell_column, width);
            let weight = 1.0 / (rows.len() * columns.len()) as f32;
            for y in rows {
                for x in columns.clone() {
                    matrix[(cell_row * grid + cell_column) * height * width + y * width + x] =
                        weight;
                }
            }
        }
    }
    Tensor::from_vec(matrix, (grid * grid, height * width), device)
}

/// SoundSpaces' audio CNN: conv 8×8 → conv 4×4 → conv 3×3 with ReLUs, flattened, then a
/// linear layer to `d`.
#[derive(Clone, Debug)]
struct AudioEncoder {
    convolutions: CompactCnn,
    projection: Linear,
}

impl AudioEncoder {
    fn new(config: &PerceptionConfig, vb: VarBuilder) -> Result<Self> {
        let (channels, height, width) = config.audio_features();
        Ok(Self {
            convolutions: CompactCnn::new(
                2,
                (
                    config.observations.audio.frequency_bins,
                    config.observations.audio.time_frames,
                ),
                &config.encoders.audio,
                vb.pp("convolutions"),
            )?,
            projection: linear(
                channels * height * width,
                config.hidden_size,
                vb.pp("projection"),
            )?,
        })
    }

    /// Channels-last `[n, F, T, 2]` → `[n, d]`.
    fn forward(&self, spectrograms: &Tensor) -> Result<Tensor> {
        let features = self.convolutions.forward(spectrograms, 1.0)?;
        self.projection.forward(&features.flatten_from(1)?)
    }
}
