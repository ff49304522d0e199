//! A learned policy evaluated by `vxn-engine run --policy checkpoint:PATH`: it acts on the
//! engine's own panoramas, spectrograms and targets, gives the same report whatever the thread
//! count, and a scenario whose sensors do not make what its model reads is refused with what to
//! set.

use std::path::Path;
use std::process::Output;

use candle_core::Device;
use vxn_agents::vienna::ViennaConfig;
use vxn_agents::{ModelConfig, NavigationModel};

mod support;

/// `vxn-engine run SCENARIO --policy POLICY --output OUTPUT` on two threads.
fn run(scenario: &Path, policy: &str, output: &Path) -> Output {
    run_on_threads(scenario, policy, output, "2")
}

fn run_on_threads(scenario: &Path, policy: &str, output: &Path, threads: &str) -> Output {
    let (scenario, output) = (scenario.to_str().unwrap(), output.to_str().unwrap());
    support::vxn_engine(
        &["run", scenario, "--policy", policy, "--output", output],
        threads,
    )
}

/// A small scenario whose sensors make what the cpu-small preset reads, with cheap audio.
fn sensors_for_cpu_small() -> String {
    format!(
        r#"
name = "checkpoint-policy"
seed = 5

[world]
train_scenes = 2
val_unseen_scenes = 1

[rules]
max_steps = 12
{}
[run]
parallel_episodes = 8
episodes_per_task = 2
splits = ["val_seen"]
record_steps = false
maps_per_task = 0
"#,
        support::CPU_SMALL_SENSORS
    )
}

fn save_untrained_cpu_small(directory: &Path) -> String {
    let model = NavigationModel::new(
        ModelConfig::Vienna(ViennaConfig::cpu_small()),
        9,
        &Device::Cpu,
    )
    .unwrap();
    let path = directory.join("vienna.safetensors");
    model.save(&path).unwrap();
    path.display().to_string()
}

#[test]
fn a_checkpoint_acts_on_the_engines_observations_and_reports_the_same_on_one_and_two_threads() {
    let directory = tempfile::tempdir().unwrap();
    let checkpoint = save_untrained_cpu_small(directory.path());
    let scenario = directory.path().join("scenario.toml");
    std::fs::write(&scenario, sensors_for_cpu_small()).unwrap();
    let policy = format!("checkpoint:{checkpoint}");
    let mut reports = Vec::new();
    for threads in ["1", "2"] {
        let output = directory.path().join(threads);
        let result = run_on_threads(&scenario, &policy, &output, threads);
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        reports.push(std::fs::read(output.join("report.json")).unwrap());
    }
    assert!(reports[0] == reports[1], "one and two threads differ");
    let report: serde_json::Value = serde_json::from_slice(&reports[0]).unwrap();
    assert_eq!(report["policy"], policy);
    let results = report["results"].as_array().unwrap();
    assert_eq!(results.len(), 4);
    for result in results {
        assert_eq!(result["episodes"], 2, "{result}");
    }
}

#[test]
fn sensors_that_do_not_match_the_model_are_refused_with_what_to_set() {
    let directory = tempfile::tempdir().unwrap();
    let checkpoint = save_untrained_cpu_small(directory.path());
    let policy = format!("checkpoint:{checkpoint}");
    let cases = [
        (
            sensors_for_cpu_small().replace("rgb_resolution = 32", "rgb_resolution = 48"),
            "render.rgb_resolution = 32",
        ),
        (
            sensors_for_cpu_small().replace("hop_length = 256", "hop_length = 160"),
            "16×16",
        ),
        (
            sensors_for_cpu_small()
                .replace("[render]", "[unused]")
                .replace("rgb_resolution = 32\ndepth_resolution = 32\n", ""),
            "[render]",
        ),
    ];
    for (index, (text, expected)) in cases.into_iter().enumerate() {
        let text = text.replace("[unused]\n", "");
        let scenario = directory.path().join(format!("case{index}.toml"));
        std::fs::write(&scenario, text).unwrap();
        let result = run(&scenario, &policy, &directory.path().join("out"));
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(1), "{stderr}");
        assert!(stderr.contains(expected), "case {index}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let missing = directory.path().join("missing.safetensors");
    let scenario = directory.path().join("good.toml");
    std::fs::write(&scenario, sensors_for_cpu_small()).unwrap();
    let result = run(
        &scenario,
        &format!("checkpoint:{}", missing.display()),
        &directory.path().join("out"),
    );
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert_eq!(result.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("missing.safetensors"), "{stderr}");
}
