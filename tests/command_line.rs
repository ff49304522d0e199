//! The `vxn-engine` binary as a user meets it: clear errors for bad scenarios (no panics, outputs
//! left intact) and the same bytes whatever the thread count.

use std::path::Path;
use std::process::{Command, Output};

fn vxn_engine(arguments: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_vxn-engine"))
        .args(arguments)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap()
}

fn write_scenario(directory: &Path, name: &str, text: &str) -> String {
    let path = directory.join(name);
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

const SMALL: &str = r#"
name = "cli-small"
seed = 11

[world]
train_scenes = 2
val_unseen_scenes = 1

[run]
parallel_episodes = 8
episodes_per_task = 3
"#;

#[test]
fn bad_scenarios_fail_with_the_place_named_and_leave_outputs_intact() {
    let directory = tempfile::tempdir().unwrap();
    let output = directory.path().join("out");
    std::fs::create_dir_all(&output).unwrap();
    std::fs::write(output.join("report.json"), "earlier report").unwrap();
    let cases = [
        (
            "typo.toml",
            "name = \"x\"\n[run]\nparallel_episode = 4\n",
            "line 3",
            "parallel_episode",
        ),
        (
            "string.toml",
            "name = \"x\"\n[run]\nparallel_episodes = \"many\"\n",
            "line 3",
            "run.parallel_episodes",
        ),
        (
            "negative.toml",
            "name = \"x\"\n[run]\nepisodes_per_task = -2\n",
            "line 3",
            "episodes_per_task",
        ),
        (
            "range.toml",
            "name = \"x\"\n[rules]\nmax_steps = 0\n",
            "line 3",
            "rules.max_steps",
        ),
        (
            "images.toml",
            "name = \"x\"\n[run]\nrecord_images = 2\n",
            "line 3",
            "run.record_images",
        ),
    ];
    for (file, text, place, key) in cases {
        let path = write_scenario(directory.path(), file, text);
        let result = vxn_engine(&["run", &path, "--output", output.to_str().unwrap()], "2");
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(1), "{file}: {stderr}");
        assert!(
            stderr.contains(&path) && stderr.contains(place) && stderr.contains(key),
            "{file}: {stderr}"
        );
        assert!(!stderr.contains("panicked"), "{stderr}");
    }
    let missing = directory.path().join("missing.toml").display().to_string();
    let result = vxn_engine(&["run", &missing], "2");
    assert_eq!(result.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&result.stderr).contains(&missing));
    assert_eq!(
        std::fs::read_to_string(output.join("report.json")).unwrap(),
        "earlier report"
    );
}

#[test]
fn one_and_two_threads_write_the_same_bytes() {
    let directory = tempfile::tempdir().unwrap();
    let scenario = write_scenario(directory.path(), "small.toml", SMALL);
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        for policy in ["oracle", "random"] {
            let output = directory.path().join(format!("{policy}-{threads}"));
            let result = vxn_engine(
                &[
                    "run",
                    &scenario,
                    "--policy",
                    policy,
                    "--output",
                    output.to_str().unwrap(),
                ],
                threads,
            );
            assert!(
                result.status.success(),
                "{}",
                String::from_utf8_lossy(&result.stderr)
            );
            outputs.push(output);
        }
    }
    for file in ["report.json", "episodes.mcap"] {
        for policy in 0..2 {
            let one = std::fs::read(outputs[policy].join(file)).unwrap();
            let two = std::fs::read(outputs[policy + 2].join(file)).unwrap();
            assert!(one == two, "{file} differs between 1 and 2 threads");
        }
    }
}
