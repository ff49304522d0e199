//! The example plugin adds its reward term exactly where the engine promises: after the built-in
//! terms of every step, on exactly the steps whose move was blocked.

#[allow(dead_code)]
#[path = "../examples/custom_reward_plugin.rs"]
mod example;
mod support;

use vxn_components::{Collisions, StepReward};

#[test]
fn the_penalty_is_paid_on_exactly_the_blocked_moves() {
    let scenario = support::small_scenario(8);
    let penalty = 0.5;
    let mut engine =
        support::random_engine_on_training_episodes(&scenario, &scenario.bench.tasks, 64)
            .plugin(example::CollisionPenaltyPlugin { penalty })
            .build()
            .unwrap();
    let mut rewards = engine.app.world.query::<(&StepReward, &Collisions)>();
    let mut penalised = 0;
    for _ in 0..150 {
        engine.step().unwrap();
        for (reward, collisions) in rewards.iter(&engine.app.world) {
            let built_in = reward.success + reward.progress + reward.slack + reward.explore;
            let expected = if collisions.this_step {
                built_in - penalty
            } else {
                built_in
            };
            assert!(
                (reward.total - expected).abs() < 1e-5,
                "{reward:?} {collisions:?}"
            );
            penalised += usize::from(collisions.this_step);
        }
    }
    assert!(penalised > 0, "a random walk in houses bumps into walls");
}
