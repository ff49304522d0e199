//! `vxn-engine bench SCENARIO --soak MINUTES`: steps the scenario's bench engine on streamed
//! episodes for a long time, samples memory, open file handles and the audio cache as it goes,
//! checks every step's observations, rewards and policy outputs for NaN and infinity, and judges
//! whether memory stays flat after warm-up.
//!
//! Warm-up lasts until memory can have reached its steady state: every slot has ended at least
//! one episode (the policy's per-slot memory has grown to an episode's length and been reused),
//! the audio cache is at its bound, and at least a tenth of the soak has passed.

use std::collections::BTreeSet;
use std::io::Write;
use std::time::{Duration, Instant};

use anyhow::Context;
use serde::Serialize;
use vxn_components::{SceneId, StepReward};
use vxn_systems::acoustics::{AudioObservations, AudioWorld};
use vxn_systems::episodes::ActiveEpisode;
use vxn_systems::render::VisualObservations;

use super::bench::bench_engine;
use super::{open_file_handles, peak_rss_bytes, rss_bytes};
use crate::policy_inference::ActivePolicy;
use crate::scenario::{Scenario, ScenarioFile};
use crate::simulation::Engine;

/// The longest time between two samples.
const SAMPLE_INTERVAL: Duration = Duration::from_secs(60);

/// Samples a soak takes at least: shorter soaks sample every tenth of their time.
const MIN_SAMPLES: u32 = 10;

/// The least share of the soak's time that is warm-up, before the baseline of memory growth.
const WARMUP_SHARE: f64 = 0.1;

/// The share of its bound at which the audio cache counts as full: it evicts before an entry
/// would pass the bound, so it stays below it by less than an entry (kilobytes). At 95 % a
/// 256 MiB cache still grew by 13 MiB after warm-up.
const FULL_CACHE_SHARE: f64 = 0.99;

/// The largest growth of peak resident memory after warm-up that passes, as a share.
pub const MAX_PEAK_RSS_GROWTH: f64 = 0.02;

/// NaN or infinite values seen so far, by stream. Every step's buffers are checked whole, so a
/// value that stays in a buffer for several steps counts once per step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct NonFiniteCounts {
    /// Depth panoramas (`[render]`).
    pub depth: u64,
    /// Binaural spectrograms (`[audio]`).
    pub spectrograms: u64,
    /// Goal sounds of audio-goal episodes (`[audio]`).
    pub goal_sounds: u64,
    /// Every slot's step reward: its total and each of its terms.
    pub rewards: u64,
    /// Action logits, where the policy is a network.
    pub policy_logits: u64,
    /// State values, where the policy is a network.
    pub policy_values: u64,
}

impl NonFiniteCounts {
    pub fn total(&self) -> u64 {
        self.depth
            + self.spectrograms
            + self.goal_sounds
            + self.rewards
            + self.policy_logits
            + self.policy_values
    }
}

/// What the audio cache holds at a sample.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct AudioCacheSample {
    pub bytes: usize,
    /// Its bound, `audio.listening.cache_mebibytes`, in bytes.
    pub bound_bytes: u64,
    pub responses: usize,
    pub spectrograms: usize,
}

/// One sample of a soak.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SoakSample {
    /// Seconds since stepping started (the world and engine are built before).
    pub elapsed_seconds: f64,
    pub steps: u64,
    pub agent_steps: u64,
    /// Episodes every slot has started, its first included.
    pub episodes_started: u64,
    /// Slots that have ended at least one episode.
    pub slots_turned_over: u32,
    /// Distinct scenes the slots' episodes have been in at the end of a step so far.
    pub scenes_seen: usize,
    /// Resident memory now; `None` where the platform does not say.
    pub rss_bytes: Option<u64>,
    /// Peak resident memory so far; 0 where the platform does not say.
    pub peak_rss_bytes: u64,
    /// Open file descriptors; `None` where the platform does not say.
    pub open_file_handles: Option<u64>,
    /// The audio cache, when the scenario hears.
    pub audio_cache: Option<AudioCacheSample>,
    /// The policy's memory of every slot's episode, when it is a network.
    pub policy_memory_bytes: Option<u64>,
    /// NaN or infinite values seen so far.
    pub non_finite: NonFiniteCounts,
}

impl SoakSample {
    /// Whether memory can have reached its steady state by this sample: every one of `agents`
    /// slots has ended an episode and the audio cache, if any, is full.
    fn is_warm(&self, agents: u32) -> bool {
        let cache_full = self
            .audio_cache
            .is_none_or(|cache| cache.bytes as f64 >= FULL_CACHE_SHARE * cache.bound_bytes as f64);
        self.slots_turned_over >= agents && cache_full
    }
}

/// Whether a soak passed: peak resident memory grew by at most [`MAX_PEAK_RSS_GROWTH`] from the
/// first sample after warm-up to the last, and no value was NaN or infinite.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SoakVerdict {
    /// The least warm-up, a share of the soak's time.
    pub min_warmup_seconds: f64,
    /// When warm-up ended: the first sample after the least warm-up at which every slot had
    /// ended an episode and the audio cache was full; `None` when none was.
    pub warm_at_seconds: Option<f64>,
    /// Peak resident memory at the first sample at or after warm-up.
    pub baseline_peak_rss_bytes: u64,
    pub final_peak_rss_bytes: u64,
    /// `(final − baseline) / baseline`; `None` when no sample follows the baseline or the
    /// platform does not report peak memory.
    pub peak_rss_growth: Option<f64>,
    pub non_finite_values: u64,
    pub passed: bool,
    /// Why it failed, empty when it passed.
    pub failures: Vec<String>,
}

/// What `vxn-engine bench --soak` reports.
#[derive(Debug, Serialize)]
pub struct SoakReport {
    pub scenario: String,
    pub agents: u32,
    pub policy: String,
    pub threads: usize,
    pub minutes: f64,
    pub sample_interval_seconds: f64,
    /// Scenes of the training split the episodes are drawn from.
    pub train_scenes: usize,
    pub startup_seconds: f64,
    /// Seconds spent checking for NaN and infinity over the whole soak.
    pub check_seconds: f64,
    /// Seconds spent stepping over the whole soak.
    pub step_seconds: f64,
    pub samples: Vec<SoakSample>,
    pub verdict: SoakVerdict,
}

/// Judges a soak of `agents` slots from its `samples` (in time order), of which at least the
/// first `min_warmup_seconds` are warm-up.
pub fn soak_verdict(samples: &[SoakSample], agents: u32, min_warmup_seconds: f64) -> SoakVerdict {
    let baseline = samples
        .iter()
        .position(|sample| sample.elapsed_seconds >= min_warmup_seconds && sample.is_warm(agents));
    let last = samples.last();
    let peak = |sample: Option<&SoakSample>| sample.map_or(0, |sample| sample.peak_rss_bytes);
    let baseline_peak_rss_bytes = peak(baseline.map(|index| &samples[index]));
    let final_peak_rss_bytes = peak(last);
    let followed = baseline.is_some_and(|index| index + 1 < samples.len());
    let peak_rss_growth = (followed && baseline_peak_rss_bytes > 0).then(|| {
        (final_peak_rss_bytes as f64 - baseline_peak_rss_bytes as f64)
            / baseline_peak_rss_bytes as f64
    });
    let non_finite_values = last.map_or(0, |sample| sample.non_finite.total());
    let mut failures = Vec::new();
    match peak_rss_growth {
        None if baseline.is_none() => failures.push(
            "warm-up never ended: not every slot ended an episode, or the audio cache never \
             filled (soak longer, or with fewer slots or a smaller cache)"
                .into(),
        ),
        None => failures.push(
            "no peak memory growth: no sample after warm-up's, or no peak memory reported".into(),
        ),
        Some(growth) if growth > MAX_PEAK_RSS_GROWTH => failures.push(format!(
            "peak RSS grew by {:.2} % after warm-up (at most {:.0} % passes)",
            growth * 100.0,
            MAX_PEAK_RSS_GROWTH * 100.0
        )),
        Some(_) => {}
    }
    if non_finite_values > 0 {
        failures.push(format!("{non_finite_values} NaN or infinite values"));
    }
    SoakVerdict {
        min_warmup_seconds,
        warm_at_seconds: baseline.map(|index| samples[index].elapsed_seconds),
        baseline_peak_rss_bytes,
        final_peak_rss_bytes,
        peak_rss_growth,
        non_finite_values,
        passed: failures.is_empty(),
        failures,
    }
}

/// The time between samples of a soak of `duration`: a minute, or a tenth of the soak when it
/// is shorter than ten minutes.
pub fn sample_interval(duration: Duration) -> Duration {
    SAMPLE_INTERVAL.min(duration / MIN_SAMPLES)
}

/// Steps the scenario's `[bench]` engine on streamed episodes for `minutes`, printing a line per
/// sample as it is taken (to stderr with `json`, which prints the report as JSON on stdout);
/// fails when the verdict does.
pub fn soak(source: &ScenarioFile, minutes: f64, json: bool) -> anyhow::Result<()> {
    anyhow::ensure!(
        minutes.is_finite() && minutes > 0.0,
        "--soak takes a positive number of minutes, not {minutes}"
    );
    let scenario = source.load()?;
    let mut progress: Box<dyn Write> = if json {
        Box::new(std::io::stderr())
    } else {
        Box::new(std::io::stdout())
    };
    let report = soak_scenario(
        &scenario,
        Duration::from_secs_f64(minutes * 60.0),
        &mut *progress,
    )
    .with_context(|| format!("soaking {}", source.path.display()))?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    }
    let verdict = &report.verdict;
    anyhow::ensure!(
        verdict.passed,
        "soak failed: {}",
        verdict.failures.join("; ")
    );
    Ok(())
}

/// Soaks `scenario` for `duration`, writing the table of samples to `progress` as they are taken.
pub fn soak_scenario(
    scenario: &Scenario,
    duration: Duration,
    progress: &mut dyn Write,
) -> anyhow::Result<SoakReport> {
    let config = &scenario.bench;
    if config.repeat_episodes {
        writeln!(
            progress,
            "note: the soak streams new episodes; the scenario's bench.repeat_episodes is ignored"
        )?;
    }
    let (mut engine, world_build_seconds, engine_build_seconds) = bench_engine(scenario, false)?;
    let cache_bound_bytes = scenario
        .audio
        .as_ref()
        .map(|audio| audio.listening.cache_mebibytes.saturating_mul(1 << 20));
    let interval = sample_interval(duration);
    writeln!(
        progress,
        "soak of {} for {:.1} min after a {:.1} s startup, a sample every {:.1} s; warm-up lasts \
         until every slot has ended an episode and the audio cache is full, and at least {:.0} % \
         of the soak",
        scenario.name,
        duration.as_secs_f64() / 60.0,
        world_build_seconds + engine_build_seconds,
        interval.as_secs_f64(),
        WARMUP_SHARE * 100.0
    )?;
    writeln!(progress, "{}", SAMPLE_HEADER)?;
    let mut health = NumericalHealth::default();
    let mut samples = Vec::new();
    let mut steps = 0_u64;
    let mut step_seconds = 0.0;
    let started = Instant::now();
    let mut next_sample = Duration::ZERO;
    loop {
        let elapsed = started.elapsed();
        if elapsed >= next_sample || elapsed >= duration {
            let sample = health.sample(&engine, elapsed, steps, cache_bound_bytes);
            writeln!(progress, "{}", sample_line(&sample))?;
            progress.flush()?;
            samples.push(sample);
            while next_sample <= elapsed {
                next_sample += interval;
            }
        }
        if elapsed >= duration {
            break;
        }
        let step_started = Instant::now();
        engine.step()?;
        step_seconds += step_started.elapsed().as_secs_f64();
        steps += 1;
        health.check(&mut engine);
    }
    let verdict = soak_verdict(
        &samples,
        config.parallel_episodes,
        duration.as_secs_f64() * WARMUP_SHARE,
    );
    writeln!(progress, "{}", verdict_line(&verdict))?;
    Ok(SoakReport {
        scenario: scenario.name.clone(),
        agents: config.parallel_episodes,
        policy: config.policy.to_string(),
        threads: bevy_tasks::ComputeTaskPool::get().thread_num(),
        minutes: duration.as_secs_f64() / 60.0,
        sample_interval_seconds: interval.as_secs_f64(),
        train_scenes: scenario.world.train_scenes,
        startup_seconds: world_build_seconds + engine_build_seconds,
        check_seconds: health.check_seconds,
        step_seconds,
        samples,
        verdict,
    })
}

/// What the soak accumulates over steps: NaN and infinity counts, the scenes seen, and the time
/// the checks took.
#[derive(Default)]
struct NumericalHealth {
    counts: NonFiniteCounts,
    scenes: BTreeSet<SceneId>,
    episodes_started: u64,
    slots_turned_over: u32,
    check_seconds: f64,
}

impl NumericalHealth {
    /// Checks the buffers and rewards the step just taken left, reads the policy's counts, and
    /// notes the slots' episodes and scenes.
    fn check(&mut self, engine: &mut Engine) {
        let started = Instant::now();
        let world = &mut engine.app.world;
        if let Some(visual) = world.get_resource::<VisualObservations>() {
            self.counts.depth += count_non_finite(visual.panoramas.depth());
        }
        if let Some(audio) = world.get_resource::<AudioObservations>() {
            self.counts.spectrograms += count_non_finite(&audio.spectrograms);
            self.counts.goal_sounds += count_non_finite(&audio.goal_sounds);
        }
        if let Some(outputs) = world
            .resource::<ActivePolicy>()
            .policy()
            .non_finite_outputs()
        {
            self.counts.policy_logits = outputs.logits;
            self.counts.policy_values = outputs.values;
        }
        for reward in world.query::<&StepReward>().iter(world) {
            let StepReward {
                total,
                success,
                progress,
                slack,
                explore,
            } = *reward;
            self.counts.rewards += count_non_finite(&[total, success, progress, slack, explore]);
        }
        self.episodes_started = 0;
        self.slots_turned_over = 0;
        for active in world.query::<&ActiveEpisode>().iter(world) {
            self.episodes_started += active.started_count;
            self.slots_turned_over += u32::from(active.started_count >= 2);
            if let Some(current) = &active.current {
                self.scenes.insert(current.episode.scene);
            }
        }
        self.check_seconds += started.elapsed().as_secs_f64();
    }

    /// A sample of `engine` after `steps` steps and `elapsed` time.
    fn sample(
        &self,
        engine: &Engine,
        elapsed: Duration,
        steps: u64,
        cache_bound_bytes: Option<u64>,
    ) -> SoakSample {
        let world = &engine.app.world;
        let audio_cache = world
            .get_resource::<AudioWorld>()
            .zip(cache_bound_bytes)
            .map(|(audio, bound_bytes)| {
                let (bytes, responses, spectrograms) = audio.observer().cache_usage();
                AudioCacheSample {
                    bytes,
                    bound_bytes,
                    responses,
                    spectrograms,
                }
            });
        SoakSample {
            elapsed_seconds: elapsed.as_secs_f64(),
            steps,
            agent_steps: engine.agent_steps(),
            episodes_started: self.episodes_started,
            slots_turned_over: self.slots_turned_over,
            scenes_seen: self.scenes.len(),
            rss_bytes: rss_bytes(),
            peak_rss_bytes: peak_rss_bytes(),
            open_file_handles: open_file_handles(),
            audio_cache,
            policy_memory_bytes: world
                .resource::<ActivePolicy>()
                .policy()
                .memory_bytes()
                .map(|bytes| bytes as u64),
            non_finite: self.counts,
        }
    }
}

/// How many of `values` are NaN or infinite.
fn count_non_finite(values: &[f32]) -> u64 {
    values.iter().filter(|value| !value.is_finite()).count() as u64
}

const SAMPLE_HEADER: &str = "elapsed      steps  agent-steps  episodes  turned over  scenes   RSS MiB  \
                             peak MiB  policy MiB   fds  audio cache MiB / bound (responses, \
                             spectrograms)  non-finite";

fn mebibytes(bytes: u64) -> f64 {
    bytes as f64 / f64::from(1 << 20)
}

/// One row of the sample table.
fn sample_line(sample: &SoakSample) -> String {
    let unavailable = || "unavailable".to_string();
    let rss = sample
        .rss_bytes
        .map_or_else(unavailable, |bytes| format!("{:.1}", mebibytes(bytes)));
    let handles = sample
        .open_file_handles
        .map_or_else(unavailable, |handles| handles.to_string());
    let cache = sample.audio_cache.map_or_else(
        || "no audio".to_string(),
        |cache| {
            format!(
                "{:.1} / {:.0} ({}, {})",
                mebibytes(cache.bytes as u64),
                mebibytes(cache.bound_bytes),
                cache.responses,
                cache.spectrograms
            )
        },
    );
    let policy_memory = sample.policy_memory_bytes.map_or_else(
        || "none".to_string(),
        |bytes| format!("{:.1}", mebibytes(bytes)),
    );
    format!(
        "{:>7.2} min {:>5} {:>12} {:>9} {:>12} {:>7} {:>9} {:>9.1} {:>11} {:>5}  {:<51} {}",
        sample.elapsed_seconds / 60.0,
        sample.steps,
        sample.agent_steps,
        sample.episodes_started,
        sample.slots_turned_over,
        sample.scenes_seen,
        rss,
        mebibytes(sample.peak_rss_bytes),
        policy_memory,
        handles,
        cache,
        sample.non_finite.total()
    )
}

/// The verdict as the soak's last line.
fn verdict_line(verdict: &SoakVerdict) -> String {
    let growth = verdict.peak_rss_growth.map_or_else(
        || "unknown".to_string(),
        |growth| format!("{:+.2} %", growth * 100.0),
    );
    let warm_at = verdict.warm_at_seconds.map_or_else(
        || "never".to_string(),
        |seconds| format!("{:.1} min", seconds / 60.0),
    );
    format!(
        "verdict: {}: peak RSS {:.1} MiB after warm-up ({warm_at}), {:.1} MiB at the end \
         ({growth}); {} NaN or infinite values{}",
        if verdict.passed { "pass" } else { "FAIL" },
        mebibytes(verdict.baseline_peak_rss_bytes),
        mebibytes(verdict.final_peak_rss_bytes),
        verdict.non_finite_values,
        if verdict.failures.is_empty() {
            String::new()
        } else {
            format!(" ({})", verdict.failures.join("; "))
        }
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A series of samples a minute apart whose peak memory is `peaks` (MiB).
    fn series(peaks: &[u64]) -> Vec<SoakSample> {
        peaks
            .iter()
            .enumerate()
            .map(|(minute, &peak)| SoakSample {
                elapsed_seconds: 60.0 * minute as f64,
                steps: 10 * minute as u64,
                agent_steps: 1000 * minute as u64,
                episodes_started: 100 * minute as u64,
                slots_turned_over: AGENTS,
                scenes_seen: 3,
                rss_bytes: Some(peak << 20),
                peak_rss_bytes: peak << 20,
                open_file_handles: Some(5),
                audio_cache: None,
                policy_memory_bytes: Some(1 << 20),
                non_finite: NonFiniteCounts::default(),
            })
            .collect()
    }

    /// The slots of the soaks [`series`] describes.
    const AGENTS: u32 = 4;

    #[test]
    fn growth_is_measured_from_the_first_sample_after_warm_up() {
        // Warm-up grows from 500 to 1000 MiB; afterwards 1 % more passes.
        let verdict = soak_verdict(&series(&[500, 900, 1000, 1005, 1010]), AGENTS, 120.0);
        assert_eq!(verdict.baseline_peak_rss_bytes, 1000 << 20);
        assert!((verdict.peak_rss_growth.unwrap() - 0.01).abs() < 1e-12);
        assert!(verdict.passed, "{verdict:?}");
    }

    #[test]
    fn three_percent_growth_fails() {
        let verdict = soak_verdict(&series(&[1000, 1000, 1010, 1030]), AGENTS, 60.0);
        assert!((verdict.peak_rss_growth.unwrap() - 0.03).abs() < 1e-12);
        assert!(!verdict.passed);
        assert_eq!(verdict.failures.len(), 1, "{:?}", verdict.failures);
    }

    #[test]
    fn a_nan_fails_a_flat_soak() {
        let mut samples = series(&[1000, 1000, 1000]);
        samples.last_mut().unwrap().non_finite.policy_values = 1;
        let verdict = soak_verdict(&samples, AGENTS, 0.0);
        assert_eq!(verdict.peak_rss_growth, Some(0.0));
        assert_eq!(verdict.non_finite_values, 1);
        assert!(!verdict.passed);
    }

    #[test]
    fn warm_up_lasts_until_every_slot_has_ended_an_episode_and_the_cache_is_full() {
        let mut samples = series(&[500, 900, 1000, 1100, 1105]);
        samples[1].slots_turned_over = AGENTS - 1;
        for (sample, megabytes) in samples.iter_mut().zip([10, 50, 99, 100, 100]) {
            sample.audio_cache = Some(AudioCacheSample {
                bytes: megabytes << 20,
                bound_bytes: 100 << 20,
                responses: 1,
                spectrograms: 1,
            });
        }
        // The least warm-up ends at the second sample, where a slot has not yet ended an
        // episode; the third is the first with every slot turned over and a full cache.
        let verdict = soak_verdict(&samples, AGENTS, 60.0);
        assert_eq!(verdict.warm_at_seconds, Some(120.0));
        assert!((verdict.peak_rss_growth.unwrap() - 0.105).abs() < 1e-12);
        // A cache 2 % below its bound is still filling.
        samples[2].audio_cache.as_mut().unwrap().bytes = 98 << 20;
        let verdict = soak_verdict(&samples, AGENTS, 60.0);
        assert_eq!(verdict.warm_at_seconds, Some(180.0));
        assert!((verdict.peak_rss_growth.unwrap() - 0.005 / 1.1).abs() < 1e-12);
        assert!(verdict.passed, "{verdict:?}");
    }

    #[test]
    fn a_soak_that_never_warms_up_fails() {
        let mut samples = series(&[1000, 1000, 1000]);
        for sample in &mut samples {
            sample.slots_turned_over = AGENTS - 1;
        }
        let verdict = soak_verdict(&samples, AGENTS, 0.0);
        assert_eq!(verdict.warm_at_seconds, None);
        assert!(!verdict.passed);
        assert!(
            verdict.failures[0].contains("warm-up never ended"),
            "{verdict:?}"
        );
    }

    #[test]
    fn a_soak_without_a_sample_after_warm_up_fails() {
        let verdict = soak_verdict(&series(&[1000, 1000]), AGENTS, 60.0);
        assert_eq!(verdict.peak_rss_growth, None);
        assert!(!verdict.passed);
    }

    #[test]
    fn the_check_counts_non_finite_observations_and_rewards() {
        let text = r#"
name = "soak-check"
seed = 2

[world]
train_scenes = 1
val_unseen_scenes = 1

[audio.acoustics]
ray_count = 100
image_source_order = 1
max_duration_seconds = 0.3

[audio.listening]
response_block_points = 2

[bench]
parallel_episodes = 2
"#;
        let scenario = Scenario::parse(text, std::path::Path::new("soak-check.toml")).unwrap();
        let (mut engine, _, _) = bench_engine(&scenario, false).unwrap();
        engine.step().unwrap();
        let mut health = NumericalHealth::default();
        health.check(&mut engine);
        assert_eq!(health.counts, NonFiniteCounts::default());
        assert_eq!(health.episodes_started, 2);
        let world = &mut engine.app.world;
        world.resource_mut::<AudioObservations>().spectrograms[3] = f32::NAN;
        for mut reward in world.query::<&mut StepReward>().iter_mut(world) {
            reward.progress = f32::INFINITY;
        }
        health.check(&mut engine);
        let expected = NonFiniteCounts {
            spectrograms: 1,
            rewards: 2,
            ..NonFiniteCounts::default()
        };
        assert_eq!(health.counts, expected);
        let sample = health.sample(&engine, Duration::from_secs(1), 1, Some(1 << 20));
        assert_eq!(sample.non_finite.total(), 3);
        assert!(sample.audio_cache.unwrap().bytes > 0);
    }

    #[test]
    fn short_soaks_sample_every_tenth_of_their_time() {
        assert_eq!(
            sample_interval(Duration::from_secs(3600)),
            Duration::from_secs(60)
        );
        assert_eq!(
            sample_interval(Duration::from_secs(6)),
            Duration::from_millis(600)
        );
    }
}
