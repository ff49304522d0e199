//! The world data built once per scenario before stepping: scenes and their navigation grids.

use std::time::Instant;

use rayon::prelude::*;
use vxn_components::ConfigError;
use vxn_systems::navigation::{NavigationGrid, NavigationLibrary};
use vxn_systems::scene::SceneLibrary;

use crate::scenario::Scenario;

/// Everything built once from a scenario before stepping: the scene library and one navigation grid
/// per scene.
pub struct WorldData {
    pub scenes: SceneLibrary,
    pub navigation: NavigationLibrary,
    /// Seconds spent generating scenes and navigation data.
    pub build_seconds: f64,
}

impl WorldData {
    /// Generates or loads the scenario's scenes and builds their navigation grids (in parallel,
    /// deterministically). Fails when a scene file cannot be read or used, or when a scene has
    /// no floor where the agent's body fits.
    pub fn build(scenario: &Scenario) -> Result<WorldData, ConfigError> {
        let started = Instant::now();
        let scenes = SceneLibrary::build(&scenario.world, scenario.seed)?;
        let grids = scenes
            .scenes
            .par_iter()
            .map(|scene| NavigationGrid::from_scene(scene, &scenario.agent, &scenario.navigation))
            .collect::<Result<Vec<NavigationGrid>, ConfigError>>()
            .map_err(|error| error.within("navigation"))?;
        if let Some((scene, _)) = scenes
            .scenes
            .iter()
            .zip(&grids)
            .find(|(_, grid)| grid.island_count() == 0)
        {
            let message = format!(
                "scene `{}` has no navigable floor: nowhere on its floor at y = 0 does a body of \
                 radius {} m and height {} m fit",
                scene.name, scenario.agent.radius, scenario.agent.height
            );
            let error = ConfigError::whole(message);
            return Err(match &scenario.world.scene_files {
                Some(files) => error.in_file(files.directory.join(&scene.name), None),
                None => error,
            });
        }
        Ok(WorldData {
            scenes,
            navigation: NavigationLibrary { grids },
            build_seconds: started.elapsed().as_secs_f64(),
        })
    }
}
