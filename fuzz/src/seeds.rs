//! `vxn-fuzz seed-corpus`: writes the generated seed files of `fuzz/corpus/` (episode files,
//! WAVs, checkpoints, optimizer states); the scenario seeds are copies of `scenarios/`, and the
//! SOFA seed is a subset of MIT's KEMAR set written by
//! `systems/src/acoustics/test_data/make_sofa_fixtures.py` (no HDF5 writer is in the tree).

use std::path::Path;

use anyhow::Context;
use candle_core::Device;
use vxn_agents::inputs::{ImageSize, ObservationLayout, SpectrogramSize};
use vxn_agents::perception::{
    EncoderConfig, ImageBackboneConfig, LanguageConfig, Modalities, PerceptionConfig,
    TargetEmbeddingVariant,
};
use vxn_agents::seq2seq::Seq2SeqConfig;
use vxn_agents::training::{AdamW, AdamWConfig};
use vxn_agents::vienna::ViennaConfig;
use vxn_agents::{ConvLayerConfig, ModelConfig, NavigationModel};
use vxn_components::Task;
use vxn_engine::dataset::episode_file_path;

use crate::targets::{
    EPISODE_FILE_KINDS, EPISODE_WORLD_SCENARIO, OPTIMIZER_MODEL_SEED, WAV_SAMPLE_RATE,
    episode_seed_name,
};

/// The smallest perception the configs' validation accepts with every task and modality: 8×8
/// images and spectrograms through one 4×4 convolution, one token a goal image, a vocabulary
/// of four words.
fn tiny_perception() -> PerceptionConfig {
    let convolution = vec![ConvLayerConfig {
        channels: 2,
        kernel: 4,
        stride: 4,
        padding: 0,
    }];
    PerceptionConfig {
        hidden_size: 4,
        tasks: Task::ALL.to_vec(),
        modalities: Modalities::ALL,
        target_description: TargetEmbeddingVariant::Augmented,
        encoders: EncoderConfig {
            visual: ImageBackboneConfig::Compact {
                layers: convolution.clone(),
            },
            depth: ImageBackboneConfig::Compact {
                layers: convolution.clone(),
            },
            audio: convolution,
            token_grid: 1,
        },
        language: LanguageConfig {
            vocabulary_size: 4,
            word_embedding_size: 2,
            instruction_tokens: 2,
        },
        observations: ObservationLayout {
            rgb: ImageSize::square(8),
            depth: ImageSize::square(8),
            audio: SpectrogramSize {
                frequency_bins: 8,
                time_frames: 8,
            },
            max_depth: 10.0,
        },
    }
}

/// The tiny VIENNA of the `checkpoint` and `optimizer-state` seeds.
pub fn tiny_model_config() -> ModelConfig {
    ModelConfig::Vienna(ViennaConfig {
        perception: tiny_perception(),
        attention_heads: 2,
        mlp_hidden_size: 4,
        integration_blocks: 1,
        history_blocks: 1,
        planner_layers: 1,
        shared_planner_layers: 0,
        target_queries: 1,
    })
}

/// Writes every generated seed under `corpus` (the `fuzz/corpus` directory).
pub fn write_seed_corpus(corpus: &Path) -> anyhow::Result<()> {
    write_episode_seeds(&corpus.join("episodes"))?;
    write_wav_seeds(&corpus.join("wav"))?;
    write_model_seeds(&corpus.join("checkpoint"), &corpus.join("optimizer-state"))
}

/// Two episodes of every task and evaluation split in [`EPISODE_WORLD_SCENARIO`]'s world,
/// written by the engine's own `dataset generate`.
fn write_episode_seeds(directory: &Path) -> anyhow::Result<()> {
    let scratch = tempfile_directory("episodes")?;
    let scenario = scratch.join("world.toml");
    std::fs::write(&scenario, EPISODE_WORLD_SCENARIO)?;
    let dataset = scratch.join("dataset");
    vxn_engine::commands::generate_dataset(
        &vxn_engine::scenario::ScenarioFile::new(&scenario),
        &dataset,
        2,
    )?;
    std::fs::create_dir_all(directory)?;
    for (task, split) in EPISODE_FILE_KINDS {
        let from = episode_file_path(&dataset, task, split);
        let to = directory.join(episode_seed_name(task, split));
        std::fs::copy(&from, &to)
            .with_context(|| format!("copying {} to {}", from.display(), to.display()))?;
    }
    std::fs::remove_dir_all(&scratch)?;
    Ok(())
}

/// A scratch directory of this process under the system's temporary directory.
fn tempfile_directory(purpose: &str) -> anyhow::Result<std::path::PathBuf> {
    let directory = std::env::temp_dir().join(format!("vxn-fuzz-{purpose}-{}", std::process::id()));
    std::fs::create_dir_all(&directory)
        .with_context(|| format!("creating {}", directory.display()))?;
    Ok(directory)
}

/// Short WAVs in each sample format the reader takes: 8-, 16-, 24- and 32-bit integers and
/// 32-bit floats, mono and stereo, at the bank's sample rate.
fn write_wav_seeds(directory: &Path) -> anyhow::Result<()> {
    std::fs::create_dir_all(directory)?;
    let formats = [
        ("int8-mono.wav", 1, 8, hound::SampleFormat::Int),
        ("int16-mono.wav", 1, 16, hound::SampleFormat::Int),
        ("int16-stereo.wav", 2, 16, hound::SampleFormat::Int),
        ("int24-mono.wav", 1, 24, hound::SampleFormat::Int),
        ("int32-stereo.wav", 2, 32, hound::SampleFormat::Int),
        ("float32-mono.wav", 1, 32, hound::SampleFormat::Float),
    ];
    for (name, channels, bits_per_sample, sample_format) in formats {
        let spec = hound::WavSpec {
            channels,
            sample_rate: WAV_SAMPLE_RATE,
            bits_per_sample,
            sample_format,
        };
        let path = directory.join(name);
        let mut writer = hound::WavWriter::create(&path, spec)
            .with_context(|| format!("creating {}", path.display()))?;
        for index in 0..64 * u32::from(channels) {
            let phase = (index as f32 * 0.3).sin();
            match sample_format {
                hound::SampleFormat::Float => writer.write_sample(phase * 0.5)?,
                hound::SampleFormat::Int => {
                    let full_scale = (1i64 << (bits_per_sample - 1)) as f32 - 1.0;
                    writer.write_sample((phase * full_scale * 0.5) as i32)?
                }
            }
        }
        writer.finalize()?;
    }
    Ok(())
}

/// One checkpoint per architecture (the tiny VIENNA and a Seq2Seq with the same perception),
/// and the state of a fresh AdamW over the tiny VIENNA (zero moments, no step taken).
fn write_model_seeds(checkpoints: &Path, optimizer_states: &Path) -> anyhow::Result<()> {
    let configs = [
        ("vienna", tiny_model_config()),
        (
            "seq2seq",
            ModelConfig::Seq2Seq(Seq2SeqConfig {
                perception: tiny_perception(),
            }),
        ),
    ];
    for (name, config) in configs {
        let directory = checkpoints.join(name);
        std::fs::create_dir_all(&directory)?;
        NavigationModel::new(config, OPTIMIZER_MODEL_SEED, &Device::Cpu)?
            .save(directory.join("model.safetensors"))?;
    }
    let model = NavigationModel::new(tiny_model_config(), OPTIMIZER_MODEL_SEED, &Device::Cpu)?;
    let optimizer = AdamW::new(model.trainable_variables(), AdamWConfig::default())?;
    std::fs::create_dir_all(optimizer_states)?;
    optimizer.save(optimizer_states.join("fresh.safetensors"))?;
    Ok(())
}
