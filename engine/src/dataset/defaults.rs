use glam::Vec3;
use vxn_components::{EpisodeGoal, InstanceId, SceneId, SoundSource};

/// What fills the fields vxn writes and Habitat's own episode files lack, where the file alone
/// cannot: each needs the world's navigation grids or objects, or the scenario's seed. Every
/// method returns, on failure, why the value cannot be made, as a sentence fragment that
/// completes "... and it cannot be made: {why}".
pub trait EpisodeDefaults {
    /// The geodesic distance from `start` to `goal` in scene `scene`, and the corners of a
    /// shortest path there.
    fn route(
        &self,
        scene: SceneId,
        start: Vec3,
        goal: &EpisodeGoal,
    ) -> Result<(f32, Vec<Vec3>), String>;

    /// The object of scene `scene` that sounds at an audio goal at `goal`, whose file gives it
    /// the radius `radius`.
    fn object_at_goal(
        &self,
        scene: SceneId,
        goal: Vec3,
        radius: Option<f32>,
    ) -> Result<InstanceId, String>;

    /// The sound of object `instance` of scene `scene`.
    fn object_sound(&self, scene: SceneId, instance: InstanceId) -> Result<SoundSource, String>;

    /// The background sound of episode `id` in scene `scene`, whose target does not sound.
    fn background_sound(&self, scene: SceneId, id: u64) -> Result<SoundSource, String>;

    /// The yaw of the camera that takes the goal image of image-goal episode `id`.
    fn goal_image_yaw(&self, id: u64) -> Result<f32, String>;
}

/// No world: a file is read as it is, and every field that would need a default is an error.
pub struct WithoutWorld;

/// Why [`WithoutWorld`] makes no default.
const NO_WORLD: &str = "the file is read without its world (episode_sets::load_episode_file reads \
                        it with one)";

impl EpisodeDefaults for WithoutWorld {
    fn route(&self, _: SceneId, _: Vec3, _: &EpisodeGoal) -> Result<(f32, Vec<Vec3>), String> {
        Err(NO_WORLD.into())
    }

    fn object_at_goal(&self, _: SceneId, _: Vec3, _: Option<f32>) -> Result<InstanceId, String> {
        Err(NO_WORLD.into())
    }

    fn object_sound(&self, _: SceneId, _: InstanceId) -> Result<SoundSource, String> {
        Err(NO_WORLD.into())
    }

    fn background_sound(&self, _: SceneId, _: u64) -> Result<SoundSource, String> {
        Err(NO_WORLD.into())
    }

    fn goal_image_yaw(&self, _: u64) -> Result<f32, String> {
        Err(NO_WORLD.into())
    }
}
