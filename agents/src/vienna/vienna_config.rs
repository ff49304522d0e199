use serde::{Deserialize, Serialize};
use vxn_components::Task;

use crate::architecture::Preset;
use crate::perception::{PerceptionConfig, check_sizes};
use crate::{AgentError, AgentResult};

/// VIENNA's hyper-parameters (§4.4 of the paper), everything the ablations vary.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ViennaConfig {
    pub perception: PerceptionConfig,
    /// Heads of the Transformer blocks (self-attention, planner).
    pub attention_heads: usize,
    /// Hidden units of each Transformer MLP.
    pub mlp_hidden_size: usize,
    /// Blocks of the multisensory integration `f_Msi` (2).
    pub integration_blocks: usize,
    /// Blocks of the episodic history encoder `f_Ehe` (4).
    pub history_blocks: usize,
    /// Decoder layers of the multitask planner `f_Mtp` (4).
    pub planner_layers: usize,
    /// The first this many planner layers are shared by all tasks, the rest private to each
    /// task (2 in the paper; 0 = separate policies, `planner_layers` = one universal policy).
    pub shared_planner_layers: usize,
    /// `N`, target queries per step (5).
    pub target_queries: usize,
}

impl ViennaConfig {
    /// The model of `preset`.
    pub fn preset(preset: Preset) -> Self {
        match preset {
            Preset::CpuSmall => Self::cpu_small(),
            Preset::Paper => Self::paper(),
        }
    }

    /// The paper's model ([`PerceptionConfig::paper`]): 8 heads, 2 integration blocks, 4
    /// history blocks, 4 planner layers of which 2 shared, N = 5.
    pub fn paper() -> Self {
        Self {
            perception: PerceptionConfig::paper(),
            attention_heads: 8,
            mlp_hidden_size: 1024,
            integration_blocks: 2,
            history_blocks: 4,
            planner_layers: 4,
            shared_planner_layers: 2,
            target_queries: 5,
        }
    }

    /// The paper's architecture at CPU size ([`PerceptionConfig::cpu_small`]), 4 heads.
    pub fn cpu_small() -> Self {
        Self {
            perception: PerceptionConfig::cpu_small(),
            attention_heads: 4,
            mlp_hidden_size: 256,
            ..Self::paper()
        }
    }

    /// The same model serving `task` only (a single-task, ST, model).
    pub fn single_task(mut self, task: Task) -> Self {
        self.perception.tasks = vec![task];
        self
    }

    /// Layers private to each task.
    pub fn private_planner_layers(&self) -> usize {
        self.planner_layers - self.shared_planner_layers
    }

    /// Checks that the numbers fit together and the encoders fit the inputs.
    pub fn validate(&self) -> AgentResult<()> {
        self.perception.validate()?;
        check_sizes(
            [
                ("attention_heads", self.attention_heads),
                ("mlp_hidden_size", self.mlp_hidden_size),
                ("integration_blocks", self.integration_blocks),
                ("history_blocks", self.history_blocks),
                ("planner_layers", self.planner_layers),
                ("target_queries", self.target_queries),
            ]
            .map(|(name, value)| (name.to_owned(), value)),
        )?;
        let fail = |message: String| Err(AgentError::Config(message));
        let d = self.perception.hidden_size;
        if self.attention_heads == 0 || !d.is_multiple_of(self.attention_heads) {
            return fail(format!(
                "hidden_size {d} does not split into {} heads",
                self.attention_heads
            ));
        }
        if self.mlp_hidden_size == 0 || self.target_queries == 0 {
            return fail("mlp_hidden_size and target_queries must be positive".into());
        }
        if self.integration_blocks == 0 || self.history_blocks == 0 || self.planner_layers == 0 {
            return fail("integration, history and planner depths must be positive".into());
        }
        if self.shared_planner_layers > self.planner_layers {
            return fail(format!(
                "{} shared planner layers of {}",
                self.shared_planner_layers, self.planner_layers
            ));
        }
        Ok(())
    }
}
