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
    /// Generates the scenario's scenes and their navigation grids (in parallel, deterministically).
    pub fn build(scenario: &Scenario) -> Result<WorldData, ConfigError> {
        let started = Instant::now();
        let scenes = SceneLibrary::generate(&scenario.world, scenario.seed);
        let grids = scenes
            .scenes
            .par_iter()
            .map(|scene| NavigationGrid::from_scene(scene, &scenario.agent, &scenario.navigation))
            .collect::<Result<Vec<NavigationGrid>, ConfigError>>()
            .map_err(|error| error.within("navigation"))?;
        Ok(WorldData {
            scenes,
            navigation: NavigationLibrary { grids },
            build_seconds: started.elapsed().as_secs_f64(),
        })
    }
}
