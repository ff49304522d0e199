//! Shared by the integration tests: a small scenario that runs quickly in the dev profile.

use std::collections::BTreeMap;
use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use candle_core::Device;
use vxn_agents::{NavigationModel, PolicyKind};
use vxn_components::Task;
use vxn_engine::policy_choice::PolicyChoice;
use vxn_engine::scenario::Scenario;
use vxn_engine::simulation::{Engine, EngineBuilder};

/// A scenario with a handful of houses and a few dozen episodes per task and split.
// Every test binary includes this module; not all of them use this scenario.
#[allow(dead_code)]
pub fn small_scenario(episodes_per_task: u32) -> Scenario {
    Scenario::parse(
        &small_scenario_text(episodes_per_task),
        Path::new("test-small.toml"),
    )
    .expect("the test scenario is valid")
}

/// The TOML of [`small_scenario`], for tests that give the engine a file.
// Every test binary includes this module; not all of them use this scenario.
#[allow(dead_code)]
pub fn small_scenario_text(episodes_per_task: u32) -> String {
    format!(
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
    )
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

/// A small scenario whose sensors make what cpu-small reads (cheap audio), with near goals and
/// a short step limit, training VIENNA-MT on four slots.
// Every test binary includes this module; not all of them train.
#[allow(dead_code)]
pub fn training_scenario_text(train: &str) -> String {
    format!(
        r#"
name = "training-test"
seed = 11

[world]
train_scenes = 2
val_unseen_scenes = 1

[rules]
max_steps = 10

[episodes.image_goal_distance]
min = 1.0
max = 4.0

[episodes.audio_goal_distance]
min = 1.0
max = 4.0

[episodes.object_goal_distance]
min = 1.0
max = 4.0

{sensors}
[run]
parallel_episodes = 8
episodes_per_task = 2
splits = ["val_seen"]
record_steps = false
maps_per_task = 0

[train]
parallel_episodes = 4
rollout_steps = 6
{train}
"#,
        sensors = CPU_SMALL_SENSORS
    )
}

/// Every parameter of the model at `path`, bit for bit, in name order.
// Every test binary includes this module; not all of them read models.
#[allow(dead_code)]
pub fn parameter_bits(path: &Path) -> Vec<(String, Vec<u32>)> {
    let model = NavigationModel::load(path, &Device::Cpu).unwrap();
    model
        .variables()
        .into_iter()
        .map(|(name, var)| {
            let values = var
                .as_tensor()
                .flatten_all()
                .unwrap()
                .to_vec1::<f32>()
                .unwrap();
            (name, values.into_iter().map(f32::to_bits).collect())
        })
        .collect()
}

/// Fails with the command's output unless it succeeded.
// Every test binary includes this module; not all of them run commands.
#[allow(dead_code)]
pub fn assert_success(output: &Output) {
    assert!(
        output.status.success(),
        "stdout: {}\nstderr: {}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
}

/// Runs `vxn-engine run SCENARIO` on 2 threads, which must succeed, and returns the result rows
/// of the report it writes under `output` (the scenario's output directory).
// Every test binary includes this module; not all of them run scenarios.
#[allow(dead_code)]
pub fn run_report_rows(scenario: &Path, output: &Path) -> Vec<serde_json::Value> {
    assert_success(&vxn_engine(&["run".as_ref(), scenario.as_os_str()], "2"));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(output.join("report.json")).unwrap()).unwrap();
    report["results"]
        .as_array()
        .unwrap_or_else(|| panic!("the report has no result rows: {report}"))
        .clone()
}

/// Every file under `directory` with its bytes, by path relative to it.
// Every test binary includes this module; not all of them look at outputs.
#[allow(dead_code)]
pub fn files(directory: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut found = BTreeMap::new();
    let mut pending = vec![directory.to_path_buf()];
    while let Some(next) = pending.pop() {
        let Ok(entries) = std::fs::read_dir(&next) else {
            continue;
        };
        for entry in entries {
            let path = entry.unwrap().path();
            if path.is_dir() {
                pending.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap();
                found.insert(path.strip_prefix(directory).unwrap().to_path_buf(), bytes);
            }
        }
    }
    found
}

/// Whether `path` lies in or is a temporary file or directory a killed process left: a hidden
/// name with the writer's process id and kind (`vxn_engine::output::temporary_name`).
#[allow(dead_code)]
pub fn is_leftover_temporary(path: &Path) -> bool {
    path.components().any(|component| {
        component.as_os_str().to_str().is_some_and(|name| {
            name.starts_with('.') && (name.contains(".tmp-") || name.ends_with(".partial"))
        })
    })
}

/// Whether a killed process left a temporary file or directory anywhere under `directory`.
#[allow(dead_code)]
pub fn holds_a_leftover_temporary(directory: &Path) -> bool {
    files(directory)
        .keys()
        .any(|path| is_leftover_temporary(path))
}

/// Checks that every output file under `directory`, a killed process's temporaries aside, is
/// complete: JSON and every JSON line parse, MCAP recordings read to their end, PNGs decode and
/// safetensors files load.
#[allow(dead_code)]
pub fn assert_every_output_is_complete(directory: &Path) {
    for (path, bytes) in files(directory) {
        if is_leftover_temporary(&path) {
            continue;
        }
        let complete = match path.extension().and_then(|extension| extension.to_str()) {
            Some("json") => serde_json::from_slice::<serde_json::Value>(&bytes).is_ok(),
            Some("jsonl") => std::str::from_utf8(&bytes).is_ok_and(|text| {
                text.lines()
                    .all(|line| serde_json::from_str::<serde_json::Value>(line).is_ok())
            }),
            Some("mcap") => mcap::MessageStream::new(&bytes)
                .is_ok_and(|mut messages| messages.all(|message| message.is_ok())),
            Some("png") => image::load_from_memory(&bytes).is_ok(),
            Some("safetensors") => {
                candle_core::safetensors::load_buffer(&bytes, &candle_core::Device::Cpu).is_ok()
            }
            _ => panic!("{}: an output the test does not know", path.display()),
        };
        assert!(complete, "{} is not a complete file", path.display());
    }
}
