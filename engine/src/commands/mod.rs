//! The commands of the command line, one file each.

mod acoustics;
mod agent_info;
mod audio;
mod bench;
mod evaluate;
mod generate_dataset;
mod render;
mod run;
mod scene_export;
mod scene_stats;
mod soak;
mod train;

use vxn_agents::PolicyKind;
use vxn_components::{Split, Task};
use vxn_systems::episodes::{EpisodeQueue, EpisodeSource};

use crate::episode_sets::{prepare_episodes, sample_episode_set};
use crate::policy_choice::PolicyChoice;
use crate::scenario::Scenario;
use crate::simulation::Engine;
use crate::world_data::WorldData;

pub use acoustics::acoustics;
pub use agent_info::agent_info;
pub use audio::audio;
pub use bench::{BenchReport, bench, measure};
pub use evaluate::{
    AgentEntry, AgentResult, EvaluationReport, EvaluationSpec, evaluate as evaluate_agents,
};
pub use generate_dataset::generate_dataset;
pub use render::render;
pub use run::{RunOverrides, RunReport, evaluate, evaluate_with_plugins, run};
pub use scene_export::scene_export;
pub use scene_stats::{Summary, scene_report, scene_stats};
pub use soak::{
    NonFiniteCounts, SoakReport, SoakSample, SoakVerdict, soak, soak_scenario, soak_verdict,
};
pub use train::{TrainOverrides, UpdateRecord, train};

/// An engine that has stepped once over `per_task` val_seen episodes of every task, one slot
/// each (random policy): every slot's episode has started and been observed.
fn first_step_of_validation_episodes(scenario: &Scenario, per_task: u32) -> anyhow::Result<Engine> {
    let world = WorldData::build(scenario)?;
    let mut episodes = Vec::new();
    for task in Task::ALL {
        episodes.extend(sample_episode_set(
            scenario,
            &world,
            task,
            Split::ValSeen,
            per_task,
        )?);
    }
    let prepared = prepare_episodes(episodes, scenario.agent.step_length);
    let mut engine = Engine::from_scenario(scenario)
        .world(world)
        .slots(prepared.len() as u32)
        .episodes(EpisodeSource::Queue(EpisodeQueue::new(prepared)))
        .policy(PolicyChoice::Builtin(PolicyKind::Random))
        .build()?;
    engine.step()?;
    Ok(engine)
}

/// Peak resident memory of this process so far, bytes (Linux `VmHWM`; 0 where unavailable).
pub fn peak_rss_bytes() -> u64 {
    process_status_bytes("VmHWM:").unwrap_or(0)
}

/// Resident memory of this process now, bytes (Linux `VmRSS`; `None` where unavailable).
pub fn rss_bytes() -> Option<u64> {
    process_status_bytes("VmRSS:")
}

/// File descriptors this process has open (Linux `/proc/self/fd`; `None` where unavailable).
pub fn open_file_handles() -> Option<u64> {
    let entries = std::fs::read_dir("/proc/self/fd").ok()?;
    // The directory listing itself holds one descriptor while it is read.
    Some((entries.count() as u64).saturating_sub(1))
}

/// The value of a `/proc/self/status` field given in kB (such as `VmRSS:`), in bytes.
fn process_status_bytes(field: &str) -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    status
        .lines()
        .find_map(|line| line.strip_prefix(field))
        .and_then(|value| {
            value
                .trim()
                .trim_end_matches("kB")
                .trim()
                .parse::<u64>()
                .ok()
        })
        .map(|kilobytes| kilobytes * 1024)
}
