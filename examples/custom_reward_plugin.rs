//! A researcher's extra reward term, added as a plugin without touching engine code: every move
//! blocked by an obstacle costs `penalty`.
//!
//! Run it with `cargo run --release --example custom_reward_plugin`.

use bevy_ecs::prelude::*;
use vxn_agents::PolicyKind;
use vxn_components::{Collisions, StepReward};
use vxn_engine::policy_choice::PolicyChoice;
use vxn_engine::scenario::Scenario;
use vxn_engine::simulation::Engine;
use vxn_systems::reward::RewardSystems;
use vxn_systems::{Plugin, SimulationApp, StepSet};

/// The extra term's weight, a resource so that systems can read it.
#[derive(Resource, Clone, Copy)]
pub struct CollisionPenalty(pub f32);

/// Adds the collision penalty to every step's reward.
pub struct CollisionPenaltyPlugin {
    pub penalty: f32,
}

impl Plugin for CollisionPenaltyPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.insert_resource(CollisionPenalty(self.penalty));
        // After the built-in terms (which overwrite the reward) and, being in the Reward set,
        // before Terminate ends episodes and before anything reads the reward.
        app.add_systems(
            StepSet::Reward,
            penalize_collisions.after(RewardSystems::Terms),
        );
    }
}

/// Reads [`Collisions`]; subtracts the penalty from [`StepReward::total`] when this step's move
/// was blocked.
pub fn penalize_collisions(
    penalty: Res<CollisionPenalty>,
    mut agents: Query<(&Collisions, &mut StepReward)>,
) {
    agents.par_iter_mut().for_each(|(collisions, mut reward)| {
        if collisions.this_step {
            reward.total -= penalty.0;
        }
    });
}

fn main() -> anyhow::Result<()> {
    let scenario = Scenario::load(std::path::Path::new("scenarios/quickstart.toml"))?;
    let mut engine = Engine::from_scenario(&scenario)
        .slots(256)
        .tasks(&scenario.bench.tasks)
        .policy(PolicyChoice::Builtin(PolicyKind::Random))
        .locomotion(scenario.bench.locomotion)
        .plugin(CollisionPenaltyPlugin { penalty: 0.05 })
        .build()?;
    let (mut total_reward, mut blocked_moves) = (0.0f64, 0u64);
    let mut rewards = engine.app.world.query::<(&StepReward, &Collisions)>();
    for _ in 0..200 {
        engine.step()?;
        for (reward, collisions) in rewards.iter(&engine.app.world) {
            total_reward += f64::from(reward.total);
            blocked_moves += u64::from(collisions.this_step);
        }
    }
    println!(
        "{} agent-steps, {blocked_moves} blocked moves penalised, mean reward {:.4}",
        engine.agent_steps(),
        total_reward / engine.agent_steps() as f64
    );
    Ok(())
}
