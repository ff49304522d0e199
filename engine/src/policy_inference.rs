//! The Act stage: one batched policy call per step for every slot, fed with the observations
//! the Observe stage left (panoramas, binaural spectrograms) and each episode's target.

use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;
use vxn_agents::inputs::Target;
use vxn_agents::{AgentError, AgentResult, Policy, PolicyBatch, SlotObservations};
use vxn_components::{Action, ChosenAction, EpisodeSlot, OracleHint, TargetDescription, Task};
use vxn_systems::acoustics::AudioObservations;
use vxn_systems::episodes::ActiveEpisode;
use vxn_systems::oracle::OracleHintsWanted;
use vxn_systems::render::VisualObservations;
use vxn_systems::{Plugin, SimulationApp, StepClock, StepSet, report_failure};

/// The policy acting for every slot, with its batch buffers (allocated once, indexed by slot).
#[derive(Resource)]
pub struct ActivePolicy {
    policy: Box<dyn Policy>,
    tasks: Vec<Task>,
    episode_starts: Vec<bool>,
    active: Vec<bool>,
    hints: Vec<OracleHint>,
    /// Each slot's target, set where its episode starts, for policies that read observations.
    targets: Vec<Target>,
    actions: Vec<Action>,
    /// Actions taken by active slots since the start (agent-steps).
    pub actions_taken: u64,
    /// Wall time spent in the policy's own call since the start.
    pub policy_time: Duration,
}

impl ActivePolicy {
    pub fn new(policy: Box<dyn Policy>, slots: usize) -> Self {
        Self {
            policy,
            tasks: vec![Task::ImageGoal; slots],
            episode_starts: vec![false; slots],
            active: vec![false; slots],
            hints: vec![OracleHint::default(); slots],
            targets: vec![Target::Language(Vec::new()); slots],
            actions: vec![Action::STOP; slots],
            actions_taken: 0,
            policy_time: Duration::ZERO,
        }
    }

    /// The acting policy.
    pub fn policy(&self) -> &dyn Policy {
        &*self.policy
    }

    pub fn name(&self) -> &'static str {
        self.policy.name()
    }
}

/// Runs the policy it carries in Act, for `slots` slots; asks Observe for oracle hints when the
/// policy needs them.
pub struct PolicyPlugin {
    pub policy: Box<dyn Policy>,
    pub slots: usize,
}

impl Plugin for PolicyPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.insert_resource(OracleHintsWanted(self.policy.needs_oracle_hints()));
        app.insert_resource(ActivePolicy::new(self.policy, self.slots));
        app.add_systems(
            StepSet::Act,
            act_for_every_slot.pipe(report_failure("policy::act_for_every_slot")),
        );
    }
}

/// Reads every slot's task, episode start and oracle hint, and for policies that read them the
/// panoramas ([`VisualObservations`]), spectrograms ([`AudioObservations`]) and targets (goal
/// images and sounds, categories, instruction tokens); writes [`ChosenAction`]. Runs in Act,
/// first in the step, on the observations Observe left at the end of the previous step. A model
/// error is the step's failure.
pub fn act_for_every_slot(
    mut policy: ResMut<ActivePolicy>,
    clock: Res<StepClock>,
    visual: Option<Res<VisualObservations>>,
    audio: Option<Res<AudioObservations>>,
    mut slots: Query<(&EpisodeSlot, &ActiveEpisode, &OracleHint, &mut ChosenAction)>,
) -> AgentResult<()> {
    let policy = &mut *policy;
    let wants_observations = policy.policy.needs_observations();
    for (slot, active, hint, _) in &slots {
        let index = slot.0 as usize;
        policy.active[index] = active.current.is_some();
        if let Some(prepared) = &active.current {
            let starts = active.is_new(&clock, StepSet::Act);
            policy.tasks[index] = prepared.episode.task;
            policy.episode_starts[index] = starts;
            policy.hints[index] = *hint;
            if starts && wants_observations {
                policy.targets[index] = target_of(
                    &prepared.episode.target,
                    index,
                    visual.as_deref(),
                    audio.as_deref(),
                )?;
            }
        }
    }
    let wants_hints = policy.policy.needs_oracle_hints();
    let batch = PolicyBatch {
        tasks: &policy.tasks,
        episode_starts: &policy.episode_starts,
        active: &policy.active,
        oracle_hints: wants_hints.then_some(&policy.hints[..]),
    };
    let started = Instant::now();
    if wants_observations {
        let observations = SlotObservations {
            rgb: visual.as_deref().map(|visual| visual.panoramas.rgb()),
            depth: visual.as_deref().map(|visual| visual.panoramas.depth()),
            audio: audio.as_deref().map(|audio| &audio.spectrograms[..]),
            targets: &policy.targets,
        };
        policy
            .policy
            .act_observing(&batch, &observations, &mut policy.actions)?;
    } else {
        policy.policy.act(&batch, &mut policy.actions)?;
    }
    policy.policy_time += started.elapsed();
    policy.actions_taken += policy.active.iter().filter(|&&active| active).count() as u64;
    for (slot, _, _, mut chosen) in &mut slots {
        chosen.0 = policy.actions[slot.0 as usize];
    }
    Ok(())
}

/// What the policy is told of `slot`'s goal: the goal image rendered and the goal sound heard
/// when its episode started (the Observe stage before this Act), or the category or instruction.
/// Fails when the goal image or sound is not observed (the policy's sensor check at build time
/// makes that a bug).
fn target_of(
    target: &TargetDescription,
    slot: usize,
    visual: Option<&VisualObservations>,
    audio: Option<&AudioObservations>,
) -> AgentResult<Target> {
    let unobserved = |what: &str| {
        AgentError::Input(format!(
            "slot {slot}'s target is a goal {what}, but the engine does not observe {what}s"
        ))
    };
    Ok(match target {
        TargetDescription::Image { .. } => Target::Image(
            visual
                .ok_or_else(|| unobserved("image"))?
                .goal_image(slot)
                .to_vec(),
        ),
        TargetDescription::Audio { .. } => Target::Audio(
            audio
                .ok_or_else(|| unobserved("sound"))?
                .goal_sound(slot)
                .to_vec(),
        ),
        TargetDescription::Object { category } => Target::Object(*category),
        TargetDescription::Language { tokens, .. } => Target::Language(tokens.clone()),
    })
}
