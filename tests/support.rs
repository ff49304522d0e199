//! Shared by the integration tests: a small scenario that runs quickly in the dev profile.

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

use vxn_agents::PolicyKind;
use vxn_components::Task;
use vxn_engine::policy_choice::PolicyChoice;
use vxn_engine::scenario::Scenario;
use vxn_engine::simulation::{Engine, EngineBuilder};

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

/// An engine of `slots` slots on `scenario`'s training stream of `tasks`, random policy, ready
/// to take more plugins before it is built.
// Every test binary includes this module; not all of them build engines.
#[allow(dead_code)]
pub fn random_engine_on_training_episodes<'a>(
    scenario: &'a Scenario,
    tasks: &[Task],
    slots: usize,
) -> EngineBuilder<'a> {
    Engine::from_scenario(scenario)
        .slots(slots as u32)
        .tasks(tasks)
        .policy(PolicyChoice::Builtin(PolicyKind::Random))
        .locomotion(scenario.bench.locomotion)
}

/// Runs the `vxn-engine` binary with `arguments` (strings, or paths that need not be UTF-8) on
/// `threads` rayon threads.
// Every test binary includes this module; not all of them run the binary.
#[allow(dead_code)]
pub fn vxn_engine<Argument: AsRef<OsStr>>(arguments: &[Argument], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vxn-engine"))
        .args(arguments)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap()
}

/// The `[render]` and `[audio]` tables of a scenario whose sensors make what the cpu-small
/// preset reads: 32² RGB-D and 16 × 16 spectrograms, with cheap acoustics.
// Every test binary includes this module; not all of them use these tables.
#[allow(dead_code)]
pub const CPU_SMALL_SENSORS: &str = r#"
[render]
rgb_resolution = 32
depth_resolution = 32

[audio.acoustics]
ray_count = 100
image_source_order = 1
max_duration_seconds = 0.3

[audio.listening]
response_block_points = 2

[audio.listening.spectrogram]
n_fft = 124
window_length = 120
hop_length = 256
"#;
