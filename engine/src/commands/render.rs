use std::path::Path;

use anyhow::Context;
use vxn_components::TargetDescription;
use vxn_systems::episodes::ActiveEpisode;
use vxn_systems::render::{RenderConfig, VisualObservations, panorama_strip};

use super::first_step_of_validation_episodes;
use crate::maps::save_png_atomically;
use crate::scenario::ScenarioFile;

/// Writes, for `per_task` val_seen episodes of every task, the panorama at the episode's start as
/// a PNG strip (12 RGB sub-views above 12 depth sub-views), and each image-goal episode's goal
/// image. Uses the scenario's `[render]` settings, or the defaults when it has none.
pub fn render(source: &ScenarioFile, output: &Path, per_task: u32) -> anyhow::Result<()> {
    let mut scenario = source.load()?;
    let config = scenario
        .render
        .get_or_insert_with(RenderConfig::default)
        .clone();
    let mut engine = first_step_of_validation_episodes(&scenario, per_task)?;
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
