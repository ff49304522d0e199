use serde::{Deserialize, Serialize};
use vxn_components::{Action, OracleHint, Task};

use crate::AgentResult;
use crate::inputs::Target;

/// Everything a policy may read in one step, one entry per parallel slot, indexed by slot.
#[derive(Clone, Copy, Debug)]
pub struct PolicyBatch<'a> {
    /// The task of each slot's current episode.
    pub tasks: &'a [Task],
    /// True where the slot's episode began since the policy last acted (its memory must reset).
    pub episode_starts: &'a [bool],
    /// True where the slot runs an episode; the actions of idle slots are ignored.
    pub active: &'a [bool],
    /// Privileged geodesic information, present only when the policy asks for it.
    pub oracle_hints: Option<&'a [OracleHint]>,
}

/// Every slot's sensor observations and target, for policies that read them: host buffers in
/// the layouts of [`crate::inputs`] with one row per slot (idle slots' rows are ignored).
#[derive(Clone, Copy, Debug)]
pub struct SlotObservations<'a> {
    /// `[slots, 12, H, W, 3]` u8.
    pub rgb: Option<&'a [u8]>,
    /// `[slots, 12, H, W]` f32 metres.
    pub depth: Option<&'a [f32]>,
    /// `[slots, 12, F, T, 2]` f32.
    pub audio: Option<&'a [f32]>,
    /// Each slot's current target; read where the slot's episode starts.
    pub targets: &'a [Target],
}

/// A policy acting for every slot at once.
pub trait Policy: Send + Sync {
    /// The name reports use.
    fn name(&self) -> &'static str;

    /// Whether the engine must compute [`OracleHint`]s for this policy.
    fn needs_oracle_hints(&self) -> bool {
        false
    }

    /// Whether the policy reads sensor observations: then the engine gathers them and calls
    /// [`Policy::act_observing`] instead of [`Policy::act`].
    fn needs_observations(&self) -> bool {
        false
    }

    /// Time spent per model module so far, for policies that are VIENNA networks.
    fn module_timings(&self) -> Option<crate::vienna::ModuleTimings> {
        None
    }

    /// NaN or infinite logits and values among the outputs so far, for policies that are
    /// networks.
    fn non_finite_outputs(&self) -> Option<crate::NonFiniteOutputs> {
        None
    }

    /// Bytes of the policy's per-slot memory of the episodes so far, for policies that are
    /// networks.
    fn memory_bytes(&self) -> Option<usize> {
        None
    }

    /// Writes one action per slot into `actions` (same length as the batch); fails when the
    /// batch lacks what the policy reads or its model fails.
    fn act(&mut self, batch: &PolicyBatch, actions: &mut [Action]) -> AgentResult<()>;

    /// [`Policy::act`] with every slot's observations; policies that ignore observations keep
    /// this default.
    fn act_observing(
        &mut self,
        batch: &PolicyBatch,
        _observations: &SlotObservations,
        actions: &mut [Action],
    ) -> AgentResult<()> {
        self.act(batch, actions)
    }
}

/// The built-in policies a scenario or the command line can name (learned ones load from
/// checkpoints, see [`crate::NeuralPolicy`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PolicyKind {
    Random,
    Oracle,
}

impl PolicyKind {
    /// Every built-in policy, in the order error messages list them.
    pub const ALL: [PolicyKind; 2] = [PolicyKind::Random, PolicyKind::Oracle];

    /// The name scenarios and the command line use.
    pub fn name(self) -> &'static str {
        match self {
            PolicyKind::Random => "random",
            PolicyKind::Oracle => "oracle",
        }
    }
}
