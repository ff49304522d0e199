//! What training a policy with PPO computes: generalized advantages over rollouts, the PPO loss
//! terms, and an AdamW optimizer whose state can be saved and resumed.

mod advantages;

pub use advantages::{StepEnd, generalized_advantages};
