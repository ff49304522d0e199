//! End-to-end checks of evaluation: the oracle solves every task (tasks, distances and locomotion
//! agree), a random policy does not, runs are reproducible, and episode files round-trip.

mod support;

use vxn_agents::PolicyKind;
use vxn_components::{EpisodeGoal, Split, Task};
use vxn_engine::commands::{RunReport, evaluate};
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
