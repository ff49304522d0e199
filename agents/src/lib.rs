//! Policies and learning algorithms: batched observations in, actions out, no ECS. The engine
//! gathers every slot's inputs into a [`PolicyBatch`] each step and scatters the actions back.
//!
//! The learned policies are candle networks: [`vienna::Vienna`], the paper's agent, and the
//! [`seq2seq::Seq2Seq`] baseline, built from a [`ModelConfig`] (an [`Architecture`] at a
//! [`Preset`] size, or written out) into a [`NavigationModel`] (weights, per-slot state,
//! checkpoints) and wrapped as a [`NeuralPolicy`]. Both networks read the same [`inputs`], share
//! their [`perception`] and end in the same [`heads`]; [`NavigationModel`] dispatches to them,
//! and they never depend back on it. [`training`] holds what PPO training computes: generalized
//! advantages, the loss terms and an AdamW optimizer whose state is saved and resumed.

mod architecture;
mod checkpoint;
mod error;
pub mod heads;
pub mod inputs;
mod model;
mod neural_policy;
mod nn;
mod oracle;
pub mod perception;
mod policy;
mod pretrained;
mod random;
pub mod seq2seq;
pub mod training;
pub mod vienna;

pub use architecture::{Architecture, Preset};
pub use checkpoint::config_path;
pub use error::{AgentError, AgentResult};
pub use heads::{NonFiniteOutputs, PolicyOutput};
pub use inputs::{EpisodeInputs, SegmentInputs, StepInputs};
pub use model::{ModelConfig, ModelState, NavigationModel, Network, ParameterCounts};
pub use neural_policy::NeuralPolicy;
pub use nn::ConvLayerConfig;
pub use oracle::OraclePolicy;
pub use policy::{Policy, PolicyBatch, PolicyKind, SlotObservations};
pub use pretrained::PretrainedEncoder;
pub use random::RandomPolicy;
#[cfg(test)]
mod test_support;
