//! Shared by the integration tests: a small scenario that runs quickly in the dev profile.

use std::path::Path;
use std::process::{Command, Output};

use vxn_components::Task;
use vxn_engine::episode_sets::training_source;
use vxn_engine::scenario::Scenario;
use vxn_engine::simulation::{Engine, EngineSettings, WorldData, builtin_policy};

/// A scenario with a handful of houses and a few dozen episodes per task and split.
// Every test binary includes this module; not all of them use this scenario.
#[allow(dead_code)]
pub fn small_scenario(episodes_per_task: u32) -> Scenario {
    let text = format!(
        r#"
name = "test-small"
seed = 3

[world]
train_scenes = 3
val_unseen_scenes = 2

[run]
parallel_episodes = 32
episodes_per_task = {episodes_per_task}
maps_per_task = 1
"#
    );
    Scenario::parse(&text, Path::new("test-small.toml")).expect("the test scenario is valid")
}

/// An engine of `slots` slots on `scenario`'s training stream of `tasks`, random policy.
// Every test binary includes this module; not all of them build engines.
#[allow(dead_code)]
pub fn random_engine_on_training_episodes(
    scenario: &Scenario,
    tasks: &[Task],
    slots: usize,
) -> Engine {
    let world = WorldData::build(scenario);
    let source = training_source(scenario, &world, tasks).unwrap();
    let policy = builtin_policy(vxn_agents::PolicyKind::Random, slots, scenario.seed);
    let settings = EngineSettings {
        slots: slots as u32,
        seed: scenario.seed,
        locomotion: scenario.bench.locomotion,
        source,
        policy,
    };
    Engine::new(scenario, world, settings).unwrap()
}

/// Runs the `vxn-engine` binary with `arguments` on `threads` rayon threads.
// Every test binary includes this module; not all of them run the binary.
#[allow(dead_code)]
pub fn vxn_engine(arguments: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vxn-engine"))
        .args(arguments)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap()
}
