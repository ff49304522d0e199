//! `vxn-engine bench --soak`: a soak of a few seconds of an untrained cpu-small VIENNA on a small
//! scenario prints a line per sample as it goes, checks every step for NaN and infinity, and its
//! exit status is its verdict.

mod support;

/// A small scenario whose bench steps a few slots of an untrained cpu-small VIENNA on short
/// streamed episodes, with every sensor it reads.
fn soak_scenario() -> String {
    format!(
        r#"
name = "soak-small"
seed = 11

[world]
train_scenes = 2
val_unseen_scenes = 1

[rules]
max_steps = 4
{}
[bench]
parallel_episodes = 4
policy = "vienna:cpu-small"
"#,
        support::CPU_SMALL_SENSORS
    )
}

#[test]
fn a_short_soak_prints_its_samples_and_finds_every_value_finite() {
    let directory = tempfile::tempdir().unwrap();
    let scenario = directory.path().join("soak.toml");
    std::fs::write(&scenario, soak_scenario()).unwrap();
    let output = support::vxn_engine(
        &[
            "bench",
            scenario.to_str().unwrap(),
            "--soak",
            "0.2",
            "--json",
        ],
        "2",
    );
    let progress = String::from_utf8(output.stderr).unwrap();
    let report: serde_json::Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|error| panic!("{error}: the soak printed\n{progress}"));
    let samples = report["samples"].as_array().unwrap();
    // A sample at the start, then about one every tenth of the 12 s.
    assert!(samples.len() >= 3, "{progress}");
    let interval = report["sample_interval_seconds"].as_f64().unwrap();
    assert!((interval - 1.2).abs() < 1e-9, "{interval}");
    // Every sample has its line, printed as it was taken, after the header.
    let rows = progress
        .lines()
        .skip_while(|line| !line.starts_with("elapsed"))
        .skip(1)
        .take_while(|line| !line.starts_with("verdict"))
        .count();
    assert_eq!(rows, samples.len(), "{progress}");
    let last = samples.last().unwrap();
    assert!(last["steps"].as_u64().unwrap() > 0, "{progress}");
    // Episodes of at most 4 steps stream: slots start more than their first.
    assert!(last["episodes_started"].as_u64().unwrap() > 4, "{progress}");
    assert_eq!(last["slots_turned_over"], 4, "{progress}");
    // The untrained VIENNA remembers its slots' episodes in key/value caches.
    assert!(
        last["policy_memory_bytes"].as_u64().unwrap() > 0,
        "{progress}"
    );
    assert!(last["audio_cache"]["bytes"].as_u64().unwrap() > 0);
    if cfg!(target_os = "linux") {
        assert!(last["rss_bytes"].as_u64().unwrap() > 0);
        assert!(last["open_file_handles"].as_u64().unwrap() > 0);
    }
    let counts = last["non_finite"].as_object().unwrap();
    assert_eq!(counts.len(), 6);
    for (stream, count) in counts {
        assert_eq!(count, 0, "{stream}: {progress}");
    }
    let verdict = &report["verdict"];
    assert_eq!(verdict["non_finite_values"], 0);
    assert!(progress.contains("verdict: "), "{progress}");
    assert_eq!(
        output.status.success(),
        verdict["passed"].as_bool().unwrap(),
        "{progress}"
    );
}
