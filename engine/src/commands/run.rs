use std::collections::HashSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

use anyhow::Context;
use glam::Vec2;
use indicatif::{ProgressBar, ProgressStyle};
use serde::Serialize;
use vxn_systems::episodes::{EpisodeQueue, EpisodeSource, PreparedEpisode};
use vxn_systems::metrics::TaskSplitResult;

use crate::episode_sets::{evaluation_episodes, prepare_episodes};
use crate::maps::{MapEpisode, draw_top_down_map, save_png_atomically};
use crate::output::write_atomically;
use crate::policy_choice::PolicyChoice;
use crate::recording::EpisodeRecorder;
use crate::run_recording::{MappedEpisode, RunRecording, RunRecordingPlugin};
use crate::scenario::{Scenario, ScenarioFile};
use crate::simulation::{Engine, EngineBuilder};
use crate::world_data::WorldData;

/// The directory of the top-down maps inside the output directory.
const MAPS: &str = "maps";

/// Command-line values that replace the scenario's.
#[derive(Debug, Default)]
pub struct RunOverrides {
    pub output: Option<PathBuf>,
    pub seed: Option<u64>,
    pub policy: Option<PolicyChoice>,
}

/// `report.json`: what was run and the metrics per task and split.
#[derive(Debug, Serialize)]
pub struct RunReport {
    pub scenario: String,
    pub seed: u64,
    pub policy: String,
    /// A digest of the episodes evaluated (FNV-1a of their JSON, in hexadecimal): equal digests
    /// mean the same episodes, so two reports can be compared.
    pub episodes_digest: String,
    pub results: Vec<TaskSplitResult>,
}

/// The 64-bit FNV-1a hash of the episodes' JSON, in hexadecimal: stable across runs, builds and
/// machines, unlike the standard library's hasher.
fn episodes_digest(episodes: &[Arc<PreparedEpisode>]) -> anyhow::Result<String> {
    const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
    const PRIME: u64 = 0x0100_0000_01b3;
    let mut hash = OFFSET_BASIS;
    for prepared in episodes {
        for byte in serde_json::to_vec(&prepared.episode)? {
            hash = (hash ^ u64::from(byte)).wrapping_mul(PRIME);
        }
    }
    Ok(format!("{hash:016x}"))
}

/// Evaluates the scenario's policy on its tasks and splits; writes the report, the recording and the
/// maps into the output directory.
pub fn run(source: &ScenarioFile, overrides: RunOverrides) -> anyhow::Result<()> {
    let mut scenario = source.load()?;
    if let Some(seed) = overrides.seed {
        scenario.seed = seed;
    }
    if let Some(policy) = overrides.policy {
        scenario.run.policy = policy;
    }
    let output = overrides
        .output
        .unwrap_or_else(|| scenario.output_directory());
    let report = evaluate(&scenario, &output)?;
    print_table(&report);
    println!("wrote {}", output.display());
    Ok(())
}

/// Runs the evaluation and writes every output; returns the report it wrote.
pub fn evaluate(scenario: &Scenario, output: &Path) -> anyhow::Result<RunReport> {
    evaluate_with_plugins(scenario, output, |engine| engine)
}

/// [`evaluate`] with a researcher's plugins: `add_plugins` receives the engine being built (with
/// the run's world, slots, episodes and recording) and adds to it. If a step fails, a panic in a
/// plugin's system included, the error names the system and no output is written: the
/// recording's temporary file is removed and `report.json` and the maps are left as they were.
pub fn evaluate_with_plugins(
    scenario: &Scenario,
    output: &Path,
    add_plugins: impl for<'s> FnOnce(EngineBuilder<'s>) -> EngineBuilder<'s>,
) -> anyhow::Result<RunReport> {
    let started = Instant::now();
    let world = WorldData::build(scenario)?;
    let mut episodes = Vec::new();
    let mut wanted_maps = HashSet::new();
    for &split in &scenario.run.splits {
        for &task in &scenario.run.tasks {
            let set = evaluation_episodes(scenario, &world, task, split)?;
            wanted_maps.extend(
                set.iter()
                    .take(scenario.run.maps_per_task as usize)
                    .map(|sampled| (task, split, sampled.episode.id)),
            );
            episodes.extend(set);
        }
    }
    let prepared = prepare_episodes(episodes, scenario.agent.step_length);
    let digest = episodes_digest(&prepared)?;
    let total = prepared.len() as u64;
    let slots = scenario
        .run
        .parallel_episodes
        .min(prepared.len().max(1) as u32);
    let scene_names: Vec<String> = world
        .scenes
        .scenes
        .iter()
        .map(|scene| scene.name.clone())
        .collect();
    let recording_path = output.join("episodes.mcap");
    let recorder = EpisodeRecorder::create(&recording_path)
        .with_context(|| format!("creating {}", recording_path.display()))?;
    let recording = RunRecording::new(
        recorder,
        scenario.run.record_steps,
        scenario.run.record_images,
        scene_names,
        wanted_maps,
    );
    let mut engine = add_plugins(
        Engine::from_scenario(scenario)
            .world(world)
            .slots(slots)
            .tasks(&scenario.run.tasks)
            .episodes(EpisodeSource::Queue(EpisodeQueue::new(prepared)))
            .plugin(RunRecordingPlugin { recording }),
    )
    .build()?;

    let progress = ProgressBar::new(total).with_style(
        ProgressStyle::with_template("{bar:40} {pos}/{len} episodes  {msg}")
            .expect("a valid template"),
    );
    let stepping = Instant::now();
    while !engine.is_finished() {
        engine.step()?;
        progress.set_position(engine.metrics().episodes());
        let rate = engine.agent_steps() as f64 / stepping.elapsed().as_secs_f64().max(1e-9);
        progress.set_message(format!("{rate:.0} agent-steps/s"));
    }
    progress.finish_and_clear();
    let finished_maps = engine
        .app
        .world
        .remove_resource::<RunRecording>()
        .expect("the recording plugin inserted it, and nothing removes it")
        .finish()
        .with_context(|| format!("writing {}", recording_path.display()))?;

    let report = RunReport {
        scenario: scenario.name.clone(),
        seed: scenario.seed,
        policy: scenario.run.policy.to_string(),
        episodes_digest: digest,
        results: engine.metrics().results(),
    };
    let report_path = output.join("report.json");
    let json = serde_json::to_string_pretty(&report)? + "\n";
    write_atomically(&report_path, json.as_bytes())
        .with_context(|| format!("writing {}", report_path.display()))?;
    write_maps(&engine, &finished_maps, &output.join(MAPS))?;
    eprintln!(
        "{} episodes, {} agent-steps in {:.1} s",
        engine.metrics().episodes(),
        engine.agent_steps(),
        started.elapsed().as_secs_f64()
    );
    Ok(report)
}

/// Draws one top-down map per tracked episode: `maps/{task}_{split}_{episode id}.png`.
fn write_maps(
    engine: &Engine,
    finished_maps: &[MappedEpisode],
    directory: &Path,
) -> anyhow::Result<()> {
    let scenes = engine
        .app
        .world
        .resource::<vxn_systems::scene::SceneLibrary>();
    let navigation = engine
        .app
        .world
        .resource::<vxn_systems::navigation::NavigationLibrary>();
    for mapped in finished_maps {
        let episode = &mapped.prepared.episode;
        let grid = navigation.grid(episode.scene);
        let navigable = |point: Vec2| grid.is_navigable(point);
        let image = draw_top_down_map(
            &scenes.scenes[episode.scene as usize],
            Some(&navigable),
            &MapEpisode::new(episode, &mapped.agent_path),
        );
        let path = directory.join(format!(
            "{}_{}_{}.png",
            episode.task.name(),
            episode.split.name(),
            episode.id
        ));
        save_png_atomically(&image, &path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

fn print_table(report: &RunReport) {
    println!(
        "{} — policy {}, seed {}",
        report.scenario, report.policy, report.seed
    );
    println!(
        "{:<12} {:<11} {:>8} {:>7} {:>7} {:>7} {:>7} {:>7} {:>7}",
        "task", "split", "episodes", "SR %", "NE m", "OR %", "SPL %", "nDTW %", "SDTW %"
    );
    for result in &report.results {
        let percent = |value: Option<f64>| {
            value.map_or("-".to_string(), |value| format!("{:.1}", 100.0 * value))
        };
        println!(
            "{:<12} {:<11} {:>8} {:>7.1} {:>7.2} {:>7.1} {:>7.1} {:>7} {:>7}",
            result.task.name(),
            result.split.name(),
            result.episodes,
            100.0 * result.success_rate,
            result.navigation_error,
            100.0 * result.oracle_success_rate,
            100.0 * result.spl,
            percent(result.ndtw),
            percent(result.sdtw),
        );
    }
}
