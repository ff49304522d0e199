//! Assembling a runnable engine: the world data built once per scenario (scenes, navigation grids),
//! the slot entities, the default plugins and the policy.

use std::time::Instant;

use rayon::prelude::*;
use vxn_agents::{OraclePolicy, Policy, PolicyKind, RandomPolicy};
use vxn_systems::acoustics::{AudioPlugin, AudioSetupError, AudioWorld};
use vxn_systems::episodes::{ActiveEpisode, EpisodeSource, EpisodesPlugin, spawn_slots};
use vxn_systems::locomotion::{Locomotion, LocomotionMode, LocomotionPlugin, RapierLocomotion};
use vxn_systems::metrics::{MetricsPlugin, MetricsSummary};
use vxn_systems::navigation::{NavigationGrid, NavigationLibrary, NavigationPlugin};
use vxn_systems::render::{ObservationRenderer, RenderError, RenderPlugin, RenderWorld};
use vxn_systems::reward::RewardPlugin;
use vxn_systems::scene::SceneLibrary;
use vxn_systems::{Plugin, SimulationApp, StepSet, StepTimings};

use crate::policy_inference::{ActivePolicy, PolicyPlugin};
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
    pub fn build(scenario: &Scenario) -> WorldData {
        let started = Instant::now();
        let scenes = SceneLibrary::generate(&scenario.world, scenario.seed);
        let grids: Vec<NavigationGrid> = scenes
            .scenes
            .par_iter()
            .map(|scene| NavigationGrid::from_scene(scene, &scenario.agent, &scenario.navigation))
            .collect();
        WorldData {
            scenes,
            navigation: NavigationLibrary { grids },
            build_seconds: started.elapsed().as_secs_f64(),
        }
    }
}

/// The built-in policy of a kind, for `slots` slots.
pub fn builtin_policy(kind: PolicyKind, slots: usize, seed: u64) -> Box<dyn Policy> {
    match kind {
        PolicyKind::Random => Box::new(RandomPolicy::new(slots, seed)),
        PolicyKind::Oracle => Box::new(OraclePolicy::default()),
    }
}

/// The plugins every engine runs: episodes, locomotion, navigation, reward and metrics.
pub struct DefaultPlugins;

impl Plugin for DefaultPlugins {
    fn build(self, app: &mut SimulationApp) {
        app.add_plugin(EpisodesPlugin)
            .add_plugin(LocomotionPlugin)
            .add_plugin(NavigationPlugin)
            .add_plugin(RewardPlugin)
            .add_plugin(MetricsPlugin);
    }
}

/// What an engine is made of, besides the world data.
pub struct EngineSettings {
    pub slots: u32,
    pub seed: u64,
    pub locomotion: LocomotionMode,
    pub source: EpisodeSource,
    pub policy: Box<dyn Policy>,
}

/// Why an engine cannot be assembled from a scenario.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error(transparent)]
    Render(#[from] RenderError),
    #[error(transparent)]
    Audio(#[from] AudioSetupError),
}

/// A simulation ready to step: the ECS app with the default plugins, the world data as resources,
/// one entity per slot, and the policy.
pub struct Engine {
    pub app: SimulationApp,
}

impl Engine {
    /// Assembles an engine; further plugins may be added before the first step. Fails when the
    /// scenario asks for a renderer this machine cannot provide (e.g. no GPU adapter for wgpu),
    /// or for sounds that cannot be read.
    pub fn new(
        scenario: &Scenario,
        world: WorldData,
        settings: EngineSettings,
    ) -> Result<Engine, EngineError> {
        let mut app = SimulationApp::new();
        let locomotion = match settings.locomotion {
            LocomotionMode::Grid => Locomotion::Grid,
            LocomotionMode::Rapier => Locomotion::Rapier(
                world
                    .scenes
                    .scenes
                    .par_iter()
                    .map(|scene| RapierLocomotion::from_scene(scene, &scenario.agent))
                    .collect(),
            ),
        };
        if let Some(config) = &scenario.render {
            let renderer = ObservationRenderer::new(config.backend, &world.scenes.scenes)?;
            app.insert_resource(RenderWorld {
                config: config.clone(),
                renderer,
            })
            .add_plugin(RenderPlugin);
        }
        if let Some(config) = &scenario.audio {
            app.insert_resource(AudioWorld::new(config, &world.scenes)?)
                .add_plugin(AudioPlugin);
        }
        app.insert_resource(scenario.agent.clone())
            .insert_resource(scenario.rules.clone())
            .insert_resource(scenario.reward.clone())
            .insert_resource(locomotion)
            .insert_resource(world.scenes)
            .insert_resource(world.navigation)
            .insert_resource(settings.source)
            .add_plugin(DefaultPlugins)
            .add_plugin(PolicyPlugin::new(settings.policy, settings.slots as usize));
        spawn_slots(&mut app.world, settings.slots, settings.seed);
        Ok(Engine { app })
    }

    /// Adds a plugin (e.g. a researcher's extra reward term).
    pub fn add_plugin(&mut self, plugin: impl Plugin) -> &mut Self {
        self.app.add_plugin(plugin);
        self
    }

    /// Runs one step of every slot.
    pub fn step(&mut self) {
        self.app.step();
    }

    /// True once a fixed episode queue is used up and every slot is idle.
    pub fn is_finished(&mut self) -> bool {
        let world = &mut self.app.world;
        let queue_empty = match world.resource::<EpisodeSource>() {
            EpisodeSource::Stream(_) => return false,
            EpisodeSource::Queue(queue) => queue.remaining() == 0,
        };
        queue_empty
            && world
                .query::<&ActiveEpisode>()
                .iter(world)
                .all(|active| active.current.is_none())
    }

    pub fn metrics(&self) -> &MetricsSummary {
        self.app.world.resource::<MetricsSummary>()
    }

    /// Agent-steps taken so far (actions of active slots).
    pub fn agent_steps(&self) -> u64 {
        self.app.world.resource::<ActivePolicy>().actions_taken
    }

    /// Seconds per step set, summed since the last [`StepTimings::clear`].
    pub fn set_timings(&self) -> Vec<(&'static str, f64)> {
        let timings = self.app.world.resource::<StepTimings>();
        StepSet::ALL
            .iter()
            .map(|set| (set.name(), timings.seconds[*set as usize]))
            .collect()
    }

    pub fn clear_timings(&mut self) {
        self.app.world.resource_mut::<StepTimings>().clear();
    }
}
