use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use anyhow::Context;
use serde::Serialize;

use super::peak_rss_bytes;
use vxn_systems::acoustics::{
    AudioObservations, AudioWorld, ListenerState, render_mono, room_impulse_response,
    room_impulse_responses,
};
use vxn_systems::render::VisualObservations;

use vxn_agents::vienna::ModuleTimings;

use crate::episode_sets::{repeating_each_slot, training_source};
use crate::policy_inference::ActivePolicy;
use crate::scenario::{Scenario, ScenarioFile};
use crate::simulation::Engine;
use crate::world_data::WorldData;

/// What `vxn-engine bench` measures.
#[derive(Debug, Serialize)]
pub struct BenchReport {
    pub scenario: String,
    pub agents: u32,
    pub policy: String,
    pub threads: usize,
    pub steps: u32,
    pub agent_steps: u64,
    pub agent_steps_per_s: f64,
    pub episodes: u64,
    pub episodes_per_s: f64,
    /// Scene generation and navigation grids, seconds.
    pub world_build_seconds: f64,
    /// Goal fields and engine assembly, seconds.
    pub engine_build_seconds: f64,
    /// World build plus engine build, seconds.
    pub startup_seconds: f64,
    pub peak_rss_bytes: u64,
    /// Rays cast per second of rendering, when the scenario renders (`[render]`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rays_per_s: Option<f64>,
    /// Sub-views rendered per second of rendering, when the scenario renders.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sub_views_per_s: Option<f64>,
    /// Audio observations, when the scenario hears (`[audio]`).
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub audio: Option<AudioBenchReport>,
    /// Learned-policy inference, when the policy is a network.
    #[serde(flatten, skip_serializing_if = "Option::is_none")]
    pub inference: Option<InferenceBenchReport>,
    /// Seconds per step spent in each step set, averaged over the measured steps.
    pub seconds_per_step_by_set: BTreeMap<&'static str, f64>,
}

/// What `vxn-engine bench` measures of a learned policy's batched inference.
#[derive(Debug, Serialize)]
pub struct InferenceBenchReport {
    /// Agent-steps per second of the policy's own time (one batched forward per step, inputs
    /// gathered from the observation buffers included).
    pub policy_agent_steps_per_s: f64,
    /// Seconds per step spent in each VIENNA module, averaged over the measured steps.
    pub policy_seconds_per_step_by_module: BTreeMap<&'static str, f64>,
}

/// What `vxn-engine bench` measures of the acoustics.
#[derive(Debug, Serialize)]
pub struct AudioBenchReport {
    /// Full hybrid responses (image sources, ray-traced tail) of one source–listener pair each,
    /// computed and rendered to a sampled mono impulse response, one after another, for pairs
    /// of the bench's episodes in a furnished house.
    pub rirs_per_s: f64,
    /// Responses per second when the listeners of a block of the listening grid share their
    /// source's rays, as observations compute them.
    pub batched_rirs_per_s: f64,
    /// Twelve-direction binaural observations per second of observing time over the measured
    /// steps (agent-steps).
    pub audio_agent_steps_per_s: f64,
    /// Seconds the first step's observations took, with every cache empty.
    pub audio_cold_start_seconds: f64,
    /// Bytes the response and spectrogram cache holds at the end.
    pub audio_cache_bytes: usize,
}

/// Steps the scenario's `[bench]` configuration and prints throughput.
pub fn bench(source: &ScenarioFile, json: bool) -> anyhow::Result<()> {
    let scenario = source.load()?;
    let report =
        measure(&scenario).with_context(|| format!("benchmarking {}", source.path.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print_table(&report);
    }
    Ok(())
}

/// The engine the scenario's `[bench]` table describes, on training episodes (each slot
/// repeating its first one when `repeat_episodes`), with how long the world (its first member)
/// and the rest of the engine took to build, seconds.
pub(super) fn bench_engine(
    scenario: &Scenario,
    repeat_episodes: bool,
) -> anyhow::Result<(Engine, f64, f64)> {
    let config = &scenario.bench;
    let world = WorldData::build(scenario)?;
    let world_build_seconds = world.build_seconds;
    let engine_started = Instant::now();
    let mut source = training_source(scenario, &world, &config.tasks)?;
    if repeat_episodes {
        source = repeating_each_slot(source, scenario.seed);
    }
    let engine = Engine::from_scenario(scenario)
        .world(world)
        .slots(config.parallel_episodes)
        .tasks(&config.tasks)
        .episodes(source)
        .policy(config.policy.clone())
        .locomotion(config.locomotion)
        .build()?;
    Ok((
        engine,
        world_build_seconds,
        engine_started.elapsed().as_secs_f64(),
    ))
}

/// Builds the world and an engine on streamed training episodes, warms up, then measures.
pub fn measure(scenario: &Scenario) -> anyhow::Result<BenchReport> {
    let config = &scenario.bench;
    let (mut engine, world_build_seconds, engine_build_seconds) =
        bench_engine(scenario, config.repeat_episodes)?;
    engine.step()?;
    let audio_cold_start_seconds = audio_totals(&engine).map(|(_, seconds)| seconds);
    for _ in 1..config.warmup_steps.max(1) {
        engine.step()?;
    }
    engine.clear_timings();
    let before = Counters::read(&engine);
    let started = Instant::now();
    for _ in 0..config.steps {
        engine.step()?;
    }
    let seconds = started.elapsed().as_secs_f64();
    let after = Counters::read(&engine);
    let agent_steps = after.agent_steps - before.agent_steps;
    let episodes = after.episodes - before.episodes;
    let rendering = before.render.zip(after.render).map(|(before, after)| {
        let seconds = (after.2 - before.2).max(1e-9);
        (
            (after.0 - before.0) as f64 / seconds,
            (after.1 - before.1) as f64 / seconds,
        )
    });
    let audio = match (audio_cold_start_seconds, before.audio, after.audio) {
        (Some(cold_start), Some(before), Some(after)) => {
            Some(audio_report(&engine, cold_start, before, after))
        }
        _ => None,
    };
    let inference = before
        .policy
        .zip(after.policy)
        .map(|(before, after)| inference_report(before, after, agent_steps, config.steps));
    let seconds_per_step_by_set = engine
        .set_timings()
        .into_iter()
        .map(|(name, total)| (name, total / f64::from(config.steps)))
        .collect();
    Ok(BenchReport {
        scenario: scenario.name.clone(),
        agents: config.parallel_episodes,
        policy: config.policy.to_string(),
        threads: bevy_tasks::ComputeTaskPool::get().thread_num(),
        steps: config.steps,
        agent_steps,
        agent_steps_per_s: agent_steps as f64 / seconds,
        episodes,
        episodes_per_s: episodes as f64 / seconds,
        world_build_seconds,
        engine_build_seconds,
        startup_seconds: world_build_seconds + engine_build_seconds,
        peak_rss_bytes: peak_rss_bytes(),
        rays_per_s: rendering.map(|(rays, _)| rays),
        sub_views_per_s: rendering.map(|(_, views)| views),
        audio,
        inference,
        seconds_per_step_by_set,
    })
}

/// What the bench reads off an engine before and after the measured steps.
struct Counters {
    agent_steps: u64,
    episodes: u64,
    render: Option<(u64, u64, f64)>,
    audio: Option<(u64, f64)>,
    policy: Option<(Duration, ModuleTimings)>,
}

impl Counters {
    fn read(engine: &Engine) -> Self {
        Self {
            agent_steps: engine.agent_steps(),
            episodes: engine.metrics().episodes(),
            render: render_totals(engine),
            audio: audio_totals(engine),
            policy: policy_totals(engine),
        }
    }
}

/// The acoustics' figures: responses per second, observations per second of observing time
/// between `before` and `after` (listener observations, seconds), the cold start and the cache.
fn audio_report(
    engine: &Engine,
    cold_start_seconds: f64,
    before: (u64, f64),
    after: (u64, f64),
) -> AudioBenchReport {
    let (rirs_per_s, batched_rirs_per_s) = measure_responses(engine);
    AudioBenchReport {
        rirs_per_s,
        batched_rirs_per_s,
        audio_agent_steps_per_s: (after.0 - before.0) as f64 / (after.1 - before.1).max(1e-9),
        audio_cold_start_seconds: cold_start_seconds,
        audio_cache_bytes: engine
            .app
            .world
            .resource::<AudioWorld>()
            .observer()
            .cache_usage()
            .0,
    }
}

/// The policy's figures between `before` and `after` (its own time, per-module times) over
/// `steps` steps of `agent_steps` agent-steps.
fn inference_report(
    (time_before, timings_before): (Duration, ModuleTimings),
    (time_after, timings_after): (Duration, ModuleTimings),
    agent_steps: u64,
    steps: u32,
) -> InferenceBenchReport {
    let policy_seconds_per_step_by_module = timings_after
        .parts()
        .into_iter()
        .zip(timings_before.parts())
        .map(|((name, after), (_, before))| {
            (name, (after - before).as_secs_f64() / f64::from(steps))
        })
        .collect();
    InferenceBenchReport {
        policy_agent_steps_per_s: agent_steps as f64
            / (time_after - time_before).as_secs_f64().max(1e-9),
        policy_seconds_per_step_by_module,
    }
}

/// Rays cast, sub-views rendered and seconds spent rendering so far, when the engine renders.
fn render_totals(engine: &Engine) -> Option<(u64, u64, f64)> {
    let observations = engine.app.world.get_resource::<VisualObservations>()?;
    Some((
        observations.stats.rays_cast,
        observations.stats.views,
        observations.seconds,
    ))
}

/// The policy's time and per-module times so far, when it is a VIENNA network.
fn policy_totals(engine: &Engine) -> Option<(Duration, ModuleTimings)> {
    let policy = engine.app.world.resource::<ActivePolicy>();
    let timings = policy.policy().module_timings()?;
    Some((policy.policy_time, timings))
}

/// Listener observations made and seconds spent observing so far, when the engine hears.
fn audio_totals(engine: &Engine) -> Option<(u64, f64)> {
    let observations = engine.app.world.get_resource::<AudioObservations>()?;
    Some((observations.listener_steps, observations.seconds))
}

/// Responses per second for the last step's first listeners: one pair at a time, and in blocks
/// of the listening grid around them.
fn measure_responses(engine: &Engine) -> (f64, f64) {
    const PAIRS: usize = 16;
    const BLOCK_SIDE: usize = 8;
    let world = &engine.app.world;
    let audio = world.resource::<AudioWorld>();
    let observations = world.resource::<AudioObservations>();
    let slots = observations.spectrograms.len() / observations.observation_len.max(1);
    let listeners: Vec<ListenerState> = (0..slots)
        .filter_map(|slot| observations.listener(slot).copied())
        .take(PAIRS)
        .collect();
    let config = audio.observer().acoustics();
    let grid = audio.observer().grid();
    let started = Instant::now();
    for listener in &listeners {
        let response = room_impulse_response(
            &audio.scenes()[listener.scene],
            config,
            listener.source,
            grid.ear(listener.position),
        );
        std::hint::black_box(render_mono(&response, config));
    }
    let rirs_per_s = listeners.len() as f64 / started.elapsed().as_secs_f64().max(1e-9);
    let started = Instant::now();
    let mut batched = 0;
    for listener in &listeners {
        let block: Vec<glam::Vec3> = (0..BLOCK_SIDE * BLOCK_SIDE)
            .map(|point| {
                let offset = glam::Vec3::new(
                    (point % BLOCK_SIDE) as f32 - (BLOCK_SIDE / 2) as f32,
                    0.0,
                    (point / BLOCK_SIDE) as f32 - (BLOCK_SIDE / 2) as f32,
                );
                grid.ear(listener.position + offset * grid.spacing)
            })
            .collect();
        batched += block.len();
        std::hint::black_box(room_impulse_responses(
            &audio.scenes()[listener.scene],
            config,
            listener.source,
            &block,
        ));
    }
    (
        rirs_per_s,
        batched as f64 / started.elapsed().as_secs_f64().max(1e-9),
    )
}

fn print_table(report: &BenchReport) {
    println!("scenario           {}", report.scenario);
    println!(
        "agents             {} ({} policy, {} threads)",
        report.agents, report.policy, report.threads
    );
    println!("agent-steps/s      {:.0}", report.agent_steps_per_s);
    println!("episodes/s         {:.0}", report.episodes_per_s);
    println!(
        "startup            {:.2} s (world {:.2} s, engine {:.2} s)",
        report.startup_seconds, report.world_build_seconds, report.engine_build_seconds
    );
    println!(
        "peak RSS           {:.1} MiB",
        report.peak_rss_bytes as f64 / (1024.0 * 1024.0)
    );
    if let (Some(rays), Some(views)) = (report.rays_per_s, report.sub_views_per_s) {
        println!(
            "rendering          {:.2} M rays/s, {views:.0} sub-views/s",
            rays / 1e6
        );
    }
    if let Some(audio) = &report.audio {
        println!(
            "audio              {:.0} agent-steps/s (cold start {:.2} s, cache {:.1} MiB)",
            audio.audio_agent_steps_per_s,
            audio.audio_cold_start_seconds,
            audio.audio_cache_bytes as f64 / (1024.0 * 1024.0)
        );
        println!(
            "responses          {:.1}/s one pair at a time, {:.1}/s batched per grid block",
            audio.rirs_per_s, audio.batched_rirs_per_s
        );
    }
    if let Some(inference) = &report.inference {
        println!(
            "policy inference   {:.0} agent-steps/s",
            inference.policy_agent_steps_per_s
        );
        for (module, seconds) in &inference.policy_seconds_per_step_by_module {
            println!("  {module:<26} {:.3} ms/step", seconds * 1e3);
        }
    }
    for (set, seconds) in &report.seconds_per_step_by_set {
        println!("  {set:<16} {:.3} ms/step", seconds * 1e3);
    }
}
