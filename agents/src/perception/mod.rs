//! What a navigation model senses and how it encodes it, shared by VIENNA and the Seq2Seq
//! baseline: the [`PerceptionConfig`], the intra-modal encoders of the panoramas and the
//! target embedding `G` of each episode's target.

mod intra_modal_encoders;
mod perception_config;
mod target_embedding;

pub use intra_modal_encoders::{IntraModalEncoders, SensorFeatures};
pub(crate) use perception_config::check_sizes;
/// The tests' tiny configurations spell out their convolutions too.
#[cfg(test)]
pub(crate) use perception_config::conv;
pub use perception_config::{
    EncoderConfig, ImageBackboneConfig, LanguageConfig, MAX_MODEL_SIZE, Modalities,
    PerceptionConfig, TargetEmbeddingVariant,
};
pub use target_embedding::{TargetEmbedding, TargetEmbeddingEncoder};
