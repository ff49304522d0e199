use std::path::Path;

use anyhow::Context;
use vxn_components::{Split, Task};

use crate::dataset::{episode_file_path, write_episode_file};
use crate::episode_sets::{episode_file, sample_episode_set, scene_names};
use crate::scenario::ScenarioFile;
use crate::world_data::WorldData;

/// Writes `episodes` fixed episodes per task for `val_seen` and `val_unseen`, one Habitat gzip JSON
/// file per task and split under `output`.
pub fn generate_dataset(source: &ScenarioFile, output: &Path, episodes: u32) -> anyhow::Result<()> {
    let scenario = source.load()?;
    if episodes == 0 {
        anyhow::bail!("--episodes must be at least 1");
    }
    let world = WorldData::build(&scenario)?;
    let names = scene_names(&world);
    for split in [Split::ValSeen, Split::ValUnseen] {
        for task in Task::ALL {
            let set: Vec<_> = sample_episode_set(&scenario, &world, task, split, episodes)?
                .into_iter()
                .map(|sampled| sampled.episode)
                .collect();
            let count = set.len();
            let file = episode_file(&scenario, &world, task, split, set);
            let file_path = episode_file_path(output, task, split);
            write_episode_file(&file_path, &file, &names)
                .with_context(|| format!("writing {}", file_path.display()))?;
            println!(
                "{:<12} {:<11} {count:>6} episodes  {}",
                task.name(),
                split.name(),
                file_path.display()
            );
        }
    }
    Ok(())
}
