use std::sync::{Arc, Mutex};

use vxn_components::Action;

use super::trainer::Trainer;
use crate::{AgentError, AgentResult, Policy, PolicyBatch, SlotObservations};

/// The policy a training run acts with: it samples every slot's action from the networks being
/// trained and records the step in the [`Trainer`] it shares with the training loop, which
/// reports outcomes and runs the updates between steps.
pub struct TrainingPolicy {
    trainer: Arc<Mutex<Trainer>>,
    needs_oracle_hints: bool,
}

impl TrainingPolicy {
    /// A policy acting for `trainer`.
    pub fn new(trainer: Arc<Mutex<Trainer>>) -> Self {
        let needs_oracle_hints = trainer
            .lock()
            .map(|trainer| trainer.needs_oracle_hints())
            .unwrap_or(false);
        Self {
            trainer,
            needs_oracle_hints,
        }
    }
}

impl Policy for TrainingPolicy {
    fn name(&self) -> &'static str {
        "training"
    }

    fn needs_oracle_hints(&self) -> bool {
        self.needs_oracle_hints
    }

    fn needs_observations(&self) -> bool {
        true
    }

    fn act(&mut self, _batch: &PolicyBatch, _actions: &mut [Action]) -> AgentResult<()> {
        Err(AgentError::Input(
            "the training policy reads observations: call act_observing".into(),
        ))
    }

    fn act_observing(
        &mut self,
        batch: &PolicyBatch,
        observations: &SlotObservations,
        actions: &mut [Action],
    ) -> AgentResult<()> {
        let mut trainer = self
            .trainer
            .lock()
            .map_err(|_| AgentError::Input("the trainer was poisoned by a panic".into()))?;
        trainer.act(batch, observations, actions)
    }
}
