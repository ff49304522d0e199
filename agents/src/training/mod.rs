//! What training a policy with PPO computes: generalized advantages over rollouts, the PPO loss
//! terms, and an AdamW optimizer whose state can be saved and resumed.

mod adamw;
mod advantages;
mod ppo_loss;

pub use adamw::{AdamW, AdamWConfig, OptimizedVariable};
pub use advantages::{StepEnd, generalized_advantages};
pub use ppo_loss::{PpoLoss, PpoLossConfig, PpoRows, entropy, log_probabilities, ppo_loss};
