//! End-to-end checks of evaluation: the oracle solves every task (tasks, distances and locomotion
//! agree), a random policy does not, runs are reproducible, episode files round-trip, and
//! `evaluate` tabulates several agents on the same episodes.

mod support;

use vxn_agents::PolicyKind;
use vxn_components::{EpisodeGoal, Split, Task};
use vxn_engine::commands::{RunReport, evaluate, evaluate_agents};
use vxn_engine::dataset::{episode_file_path, read_episode_file, write_episode_file};
use vxn_engine::episode_sets::{episode_file, sample_episode_set, scene_names};
use vxn_engine::policy_choice::PolicyChoice;
use vxn_engine::world_data::WorldData;

fn success_rates(report: &RunReport) -> Vec<(Task, Split, f64)> {
    report
        .results
        .iter()
        .map(|result| (result.task, result.split, result.success_rate))
        .collect()
}

#[test]
fn the_oracle_succeeds_and_a_random_policy_fails_on_every_task_and_split() {
    let mut scenario = support::small_scenario(24);
    let output = tempfile::tempdir().unwrap();
    let oracle = evaluate(&scenario, output.path()).unwrap();
    assert_eq!(oracle.results.len(), 8, "four tasks on two splits");
    for result in &oracle.results {
        assert_eq!(result.episodes, 24);
        assert!(result.success_rate >= 0.95, "oracle {result:?}");
        assert!(
            result.spl > 0.8,
            "the oracle walks shortest paths: {result:?}"
        );
        assert!(result.navigation_error.is_finite());
    }
    let vln = oracle
        .results
        .iter()
        .find(|result| result.task == Task::Vln)
        .unwrap();
    assert!(vln.ndtw.unwrap() > 0.8, "{vln:?}");
    assert!(output.path().join("episodes.mcap").exists());
    assert!(
        std::fs::read_dir(output.path().join("maps"))
            .unwrap()
            .count()
            >= 8
    );

    scenario.run.policy = PolicyChoice::Builtin(PolicyKind::Random);
    scenario.run.episodes_per_task = 60;
    let random = evaluate(&scenario, output.path()).unwrap();
    for (task, split, success_rate) in success_rates(&random) {
        assert!(
            success_rate <= 0.05,
            "random {task:?} {split:?}: {success_rate}"
        );
    }
}

#[test]
fn the_same_seed_gives_byte_identical_outputs() {
    let scenario = support::small_scenario(6);
    let (first, second) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    evaluate(&scenario, first.path()).unwrap();
    evaluate(&scenario, second.path()).unwrap();
    for file in ["report.json", "episodes.mcap"] {
        let (a, b) = (
            std::fs::read(first.path().join(file)).unwrap(),
            std::fs::read(second.path().join(file)).unwrap(),
        );
        assert!(a == b, "{file} differs between two runs of the same seed");
    }
}

#[test]
fn evaluating_from_written_episode_files_matches_evaluating_the_sampled_episodes() {
    let mut scenario = support::small_scenario(5);
    let world = WorldData::build(&scenario).unwrap();
    let dataset = tempfile::tempdir().unwrap();
    for split in [Split::ValSeen, Split::ValUnseen] {
        for task in Task::ALL {
            let episodes = sample_episode_set(&scenario, &world, task, split, 5).unwrap();
            let file = episode_file(
                &scenario,
                &world,
                task,
                split,
                episodes
                    .into_iter()
                    .map(|sampled| sampled.episode)
                    .collect(),
            );
            write_episode_file(
                &episode_file_path(dataset.path(), task, split),
                &file,
                &scene_names(&world),
            )
            .unwrap();
        }
    }
    let output = tempfile::tempdir().unwrap();
    let sampled = evaluate(&scenario, output.path()).unwrap();
    scenario.run.dataset = Some(dataset.path().to_path_buf());
    let loaded = evaluate(&scenario, output.path()).unwrap();
    assert_eq!(sampled.results, loaded.results);
}

#[test]
fn an_episode_file_with_an_unreachable_goal_is_rejected_by_name() {
    let mut scenario = support::small_scenario(3);
    let world = WorldData::build(&scenario).unwrap();
    let dataset = tempfile::tempdir().unwrap();
    let path = episode_file_path(dataset.path(), Task::ImageGoal, Split::ValSeen);
    let mut episodes: Vec<_> =
        sample_episode_set(&scenario, &world, Task::ImageGoal, Split::ValSeen, 3)
            .unwrap()
            .into_iter()
            .map(|sampled| sampled.episode)
            .collect();
    // A goal far outside every house cannot be reached.
    episodes[1].goal = EpisodeGoal::Point {
        position: glam::Vec3::new(500.0, 0.0, 500.0),
    };
    let file = episode_file(
        &scenario,
        &world,
        Task::ImageGoal,
        Split::ValSeen,
        episodes.clone(),
    );
    write_episode_file(&path, &file, &scene_names(&world)).unwrap();
    assert_eq!(
        read_episode_file(&path, Task::ImageGoal, Split::ValSeen, &scene_names(&world))
            .unwrap()
            .episodes,
        episodes
    );
    scenario.run.dataset = Some(dataset.path().to_path_buf());
    let error = format!(
        "{:#}",
        evaluate(&scenario, tempfile::tempdir().unwrap().path()).unwrap_err()
    );
    assert!(error.contains(&path.display().to_string()), "{error}");
    assert!(
        error.contains(&format!("episode {}", episodes[1].id)),
        "{error}"
    );
}

/// Writes the small scenario and an evaluation spec of it (with `agents`, TOML `[[agents]]`
/// tables) into `directory`; gives the spec's path.
fn write_evaluation_spec(directory: &std::path::Path, agents: &str) -> std::path::PathBuf {
    let scenario = directory.join("small.toml");
    std::fs::write(&scenario, support::small_scenario_text(6)).unwrap();
    let spec = directory.join("spec.toml");
    let text = format!(
        "scenario = {:?}\ntasks = [\"image_goal\", \"vln\"]\n{agents}",
        scenario.to_str().unwrap()
    );
    std::fs::write(&spec, text).unwrap();
    spec
}

#[test]
fn evaluate_tabulates_each_agent_as_its_own_run_measures_it() {
    let directory = tempfile::tempdir().unwrap();
    let spec = write_evaluation_spec(
        directory.path(),
        r#"
[[agents]]
name = "Random"
policy = "random"

[[agents]]
name = "Oracle, shortest paths"
policy = "oracle"
"#,
    );
    let output = directory.path().join("table");
    let report = evaluate_agents(&spec, Some(output.clone())).unwrap();

    // Each agent's row holds what a plain run of its policy on the scenario measures.
    let mut scenario = support::small_scenario(6);
    scenario.run.tasks = vec![Task::ImageGoal, Task::Vln];
    let mut alone = Vec::new();
    for kind in [PolicyKind::Random, PolicyKind::Oracle] {
        scenario.run.policy = PolicyChoice::Builtin(kind);
        let run = tempfile::tempdir().unwrap();
        alone.push(evaluate(&scenario, run.path()).unwrap());
    }
    assert_eq!(report.agents.len(), 2);
    for (agent, alone) in report.agents.iter().zip(&alone) {
        assert_eq!(agent.results, alone.results, "{}", agent.name);
        assert_eq!(report.episodes_digest, alone.episodes_digest);
        assert_eq!(
            agent.parameters, None,
            "built-in policies have no parameters"
        );
    }
    assert!(
        report.agents[1]
            .results
            .iter()
            .all(|result| result.success_rate >= 0.95)
    );

    // One Markdown table per task evaluated, a row per agent.
    let markdown = std::fs::read_to_string(output.join("table.md")).unwrap();
    assert!(markdown.contains("## image_goal") && markdown.contains("## vln"));
    assert!(!markdown.contains("## audio_goal"), "{markdown}");
    assert!(
        markdown.contains("val_unseen nDTW"),
        "VLN has path fidelity: {markdown}"
    );
    assert_eq!(
        markdown.matches("| Oracle, shortest paths | - |").count(),
        2
    );

    // The CSV has a row per agent and task whose values are the report's, rounded.
    let csv = std::fs::read_to_string(output.join("table.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..5],
        ["agent", "policy", "parameters", "task", "val_seen_SR"]
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4, "{csv}");
    let oracle_vln = rows
        .iter()
        .find(|row| row.starts_with("\"Oracle, shortest paths\",oracle,,vln,"))
        .expect("the quoted name");
    let unseen_sr = header
        .iter()
        .position(|name| *name == "val_unseen_SR")
        .unwrap();
    // The quoted name holds one comma of its own.
    let value: f64 = oracle_vln
        .split(',')
        .nth(unseen_sr + 1)
        .unwrap()
        .parse()
        .unwrap();
    let expected = report.agents[1]
        .results
        .iter()
        .find(|result| result.task == Task::Vln && result.split == Split::ValUnseen)
        .unwrap()
        .success_rate;
    assert!(
        (value - 100.0 * expected).abs() <= 0.05,
        "{value} against {expected}"
    );

    // A bar panel per split, and the report with every number.
    let picture = image::open(output.join("table.png")).unwrap();
    assert_eq!((picture.width(), picture.height()), (1280, 420));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(output.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(json["agents"][1]["results"].as_array().unwrap().len(), 4);
    assert!(
        output
            .join("agents/01-Oracle__shortest_paths/report.json")
            .exists()
    );
}

#[test]
fn an_agent_whose_scenario_gives_other_episodes_stops_the_evaluation() {
    let directory = tempfile::tempdir().unwrap();
    let other = directory.path().join("other-seed.toml");
    std::fs::write(
        &other,
        support::small_scenario_text(6).replace("seed = 3", "seed = 4"),
    )
    .unwrap();
    let spec = write_evaluation_spec(
        directory.path(),
        &format!(
            "[[agents]]\nname = \"A\"\npolicy = \"oracle\"\n\n[[agents]]\nname = \"B\"\n\
             policy = \"oracle\"\nscenario = {:?}\n",
            other.to_str().unwrap()
        ),
    );
    let output = directory.path().join("table");
    let message = format!(
        "{:#}",
        evaluate_agents(&spec, Some(output.clone())).unwrap_err()
    );
    assert!(
        message.contains("the agent \"B\" ran other episodes than \"A\""),
        "{message}"
    );
    assert!(!output.join("table.md").exists());
}

#[test]
fn a_bad_evaluation_spec_fails_naming_the_file_the_line_and_the_key() {
    let directory = tempfile::tempdir().unwrap();
    let cases = [
        (
            "[[agents]]\nname = \"A\"\npolicy = \"oracle\"\ncolour = \"red\"\n",
            "agents[0].colour",
            "expected one of `name`, `policy`, `scenario`",
        ),
        (
            "[[agents]]\nname = \"A\"\npolicy = \"oracle\"\n[[agents]]\nname = \"A\"\npolicy = \"random\"\n",
            "agents",
            "distinct, non-empty names",
        ),
        (
            "[[agents]]\nname = \"A\"\npolicy = \"greedy\"\n",
            "agents[0].policy",
            "checkpoint:PATH",
        ),
    ];
    for (agents, key, expected) in cases {
        let spec = write_evaluation_spec(directory.path(), agents);
        let output = directory.path().join("out");
        let result = support::vxn_engine(
            &[
                "evaluate".as_ref(),
                spec.as_os_str(),
                "--output".as_ref(),
                output.as_os_str(),
            ],
            "2",
        );
        let stderr = String::from_utf8_lossy(&result.stderr);
        assert_eq!(result.status.code(), Some(1), "{stderr}");
        assert!(
            stderr.contains("spec.toml")
                && stderr.contains("line ")
                && stderr.contains(key)
                && stderr.contains(expected),
            "expected spec.toml, a line, {key} and {expected:?} in: {stderr}"
        );
        assert!(!output.exists(), "nothing is written");
    }
}
