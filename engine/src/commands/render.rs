use std::path::Path;

use anyhow::Context;
use vxn_agents::PolicyKind;
use vxn_components::{Split, TargetDescription, Task};
use vxn_systems::episodes::{ActiveEpisode, EpisodeQueue, EpisodeSource};
use vxn_systems::render::{RenderConfig, VisualObservations, panorama_strip};

use crate::episode_sets::{prepare_episodes, sample_episode_set};
use crate::maps::save_png_atomically;
use crate::scenario::Scenario;
use crate::simulation::{Engine, EngineSettings, WorldData, builtin_policy};

/// Writes, for `per_task` val_seen episodes of every task, the panorama at the episode's start as
/// a PNG strip (12 RGB sub-views above 12 depth sub-views), and each image-goal episode's goal
/// image. Uses the scenario's `[render]` settings, or the defaults when it has none.
pub fn render(path: &Path, output: &Path, per_task: u32) -> anyhow::Result<()> {
    let mut scenario = Scenario::load(path)?;
    let config = scenario
        .render
        .get_or_insert_with(RenderConfig::default)
        .clone();
    let world = WorldData::build(&scenario);
    let mut episodes = Vec::new();
    for task in Task::ALL {
        episodes.extend(sample_episode_set(
            &scenario,
            &world,
            task,
            Split::ValSeen,
            per_task,
        )?);
    }
    let prepared = prepare_episodes(episodes, scenario.agent.step_length);
    let slots = prepared.len() as u32;
    let settings = EngineSettings {
        slots,
        seed: scenario.seed,
        locomotion: scenario.run.locomotion,
        source: EpisodeSource::Queue(EpisodeQueue::new(prepared)),
        policy: builtin_policy(PolicyKind::Random, slots as usize, scenario.seed),
    };
    let mut engine = Engine::new(&scenario, world, settings)?;
    engine.app.initialize().map_err(anyhow::Error::msg)?;
    // The first step starts every slot's episode and renders its first observation.
    engine.step();
    let mut slots = engine
        .app
        .world
        .query::<(&vxn_components::EpisodeSlot, &ActiveEpisode)>();
    let observations = engine.app.world.resource::<VisualObservations>();
    for (slot, active) in slots.iter(&engine.app.world) {
        let Some(prepared) = &active.current else {
            continue;
        };
        let episode = &prepared.episode;
        let name = format!("{}_{}", episode.task.name(), episode.id);
        let strip = panorama_strip(&observations.panoramas, slot.0 as usize, config.depth_max);
        let strip_path = output.join(format!("panorama_{name}.png"));
        save_png_atomically(&strip, &strip_path)
            .with_context(|| format!("writing {}", strip_path.display()))?;
        if let (TargetDescription::Image { .. }, Some(goal)) =
            (&episode.target, observations.goal_picture(slot.0 as usize))
        {
            let goal_path = output.join(format!("goal_{name}.png"));
            save_png_atomically(&goal, &goal_path)
                .with_context(|| format!("writing {}", goal_path.display()))?;
        }
        println!("{}", strip_path.display());
    }
    Ok(())
}
