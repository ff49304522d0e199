//! The policy of an engine driven from Python: it acts with the actions Python set last.

use std::sync::{Arc, Mutex, PoisonError};

use vxn_agents::{AgentResult, Policy, PolicyBatch};
use vxn_components::Action;

/// Every slot's next action, shared between the simulator (which writes it before a step) and
/// the engine's policy (which reads it in the step's Act stage).
pub type SharedActions = Arc<Mutex<Vec<Action>>>;

/// Acts with the actions in [`SharedActions`]; asks the engine for oracle hints when the
/// simulator offers oracle actions.
pub struct ExternalActions {
    pub actions: SharedActions,
    pub needs_oracle_hints: bool,
}

impl Policy for ExternalActions {
    fn name(&self) -> &'static str {
        "python"
    }

    fn needs_oracle_hints(&self) -> bool {
        self.needs_oracle_hints
    }

    fn act(&mut self, _batch: &PolicyBatch, actions: &mut [Action]) -> AgentResult<()> {
        let chosen = self.actions.lock().unwrap_or_else(PoisonError::into_inner);
        actions.copy_from_slice(&chosen);
        Ok(())
    }
}
