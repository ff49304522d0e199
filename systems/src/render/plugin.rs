use std::time::Instant;

use bevy_ecs::prelude::*;
use image::RgbImage;
use vxn_components::{AgentBody, AgentPose, EpisodeSlot, TargetDescription};

use super::{
    ObservationRenderer, PanoramaBuffers, PanoramaCamera, RenderConfig, RenderError, RenderStats,
};
use crate::episodes::{ActiveEpisode, SlotOrder};
use crate::oracle::OracleSystems;
use crate::{Plugin, SimulationApp, StepClock, StepSet, report_failure};

/// The renderer (CPU ray casters or the wgpu batch renderer, with every scene loaded) and its
/// settings, built once per scenario.
#[derive(Resource)]
pub struct RenderWorld {
    pub config: RenderConfig,
    pub renderer: ObservationRenderer,
}

/// The rendered observations of every slot, indexed by slot number: the panoramas of this step
/// and each image-goal episode's goal image (rendered once, when the episode starts).
#[derive(Resource, Default)]
pub struct VisualObservations {
    /// `[slots, 12, H, W, 3]` RGB and `[slots, 12, Hd, Wd]` depth; see [`PanoramaBuffers`].
    pub panoramas: PanoramaBuffers,
    /// `[slots, H, W, 3]` sRGB goal images; a slot without an image goal keeps zeros.
    pub goal_images: Vec<u8>,
    /// Rays cast and sub-views rendered since the start, goal images included.
    pub stats: RenderStats,
    /// Wall time spent rendering since the start, seconds.
    pub seconds: f64,
    cameras: Vec<PanoramaCamera>,
}

impl VisualObservations {
    /// The goal image of `slot`: `[H, W, 3]` sRGB.
    pub fn goal_image(&self, slot: usize) -> &[u8] {
        let length = self.goal_images.len() / self.cameras.len().max(1);
        &self.goal_images[slot * length..(slot + 1) * length]
    }

    /// The goal image of `slot` as a picture, or `None` when RGB is off.
    pub fn goal_picture(&self, slot: usize) -> Option<RgbImage> {
        let side = self.panoramas.rgb_resolution() as u32;
        if side == 0 {
            return None;
        }
        let picture = RgbImage::from_raw(side, side, self.goal_image(slot).to_vec())
            .expect("a goal image holds side × side × 3 bytes");
        Some(picture)
    }
}

/// The systems of the render domain.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RenderSystems {
    /// Renders every slot's panorama and new episodes' goal images.
    Panoramas,
}

/// Panoramic RGB-D observations of every slot, rendered in one batch per step (Observe), by the
/// renderer and settings it carries.
pub struct RenderPlugin {
    pub world: RenderWorld,
}

impl Plugin for RenderPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.insert_resource(self.world);
        app.world.init_resource::<VisualObservations>();
        app.add_systems(
            StepSet::Observe,
            render_observations
                .pipe(report_failure("render::render_observations"))
                .in_set(RenderSystems::Panoramas)
                .after(OracleSystems::Hints),
        );
    }
}

/// Reads every slot's pose and episode; writes [`VisualObservations`]. Runs in Observe, after
/// Reset, so that the panoramas show where each slot's current episode stands, and goal images
/// are taken for image-goal episodes that began in this step. Idle slots keep their last camera.
/// A renderer failure (a lost GPU device, say) is the step's failure.
pub fn render_observations(
    mut render: ResMut<RenderWorld>,
    body: Res<AgentBody>,
    clock: Res<StepClock>,
    mut observations: ResMut<VisualObservations>,
    slots: Query<(&ActiveEpisode, &AgentPose)>,
    mut slot_order: Local<SlotOrder>,
    entities: Query<(Entity, &EpisodeSlot)>,
) -> Result<(), RenderError> {
    let started = Instant::now();
    let observations = &mut *observations;
    let order = slot_order.of(entities.iter());
    observations.cameras.resize(
        order.len(),
        PanoramaCamera {
            scene: 0,
            position: glam::Vec3::ZERO,
            yaw: 0.0,
        },
    );
    let mut new_goal_views = Vec::new();
    for (slot, &entity) in order.iter().enumerate() {
        let Ok((active, pose)) = slots.get(entity) else {
            continue;
        };
        let Some(prepared) = &active.current else {
            continue;
        };
        let scene = prepared.episode.scene;
        let lift = glam::Vec3::Y * body.camera_height;
        observations.cameras[slot] = PanoramaCamera {
            scene,
            position: pose.position + lift,
            yaw: pose.yaw,
        };
        if let (true, TargetDescription::Image { position, yaw }) = (
            active.is_new(&clock, StepSet::Observe),
            &prepared.episode.target,
        ) {
            new_goal_views.push((
                slot as u32,
                PanoramaCamera {
                    scene,
                    position: *position + lift,
                    yaw: *yaw,
                },
            ));
        }
    }
    let render = &mut *render;
    let stats = render.renderer.render_panoramas(
        &observations.cameras,
        &render.config,
        clock.step,
        &mut observations.panoramas,
    )?;
    let view_length = observations.panoramas.rgb_resolution().pow(2) * 3;
    observations
        .goal_images
        .resize(order.len() * view_length, 0);
    let goal_views =
        render
            .renderer
            .render_views(&new_goal_views, 0, &render.config, clock.step)?;
    for ((slot, _), view) in new_goal_views.iter().zip(&goal_views) {
        let slot = *slot as usize;
        observations.goal_images[slot * view_length..(slot + 1) * view_length]
            .copy_from_slice(&view.rgb);
    }
    observations.stats.rays_cast +=
        stats.rays_cast + goal_views.len() as u64 * render.config.rays_per_view();
    observations.stats.views += stats.views + goal_views.len() as u64;
    observations.seconds += started.elapsed().as_secs_f64();
    Ok(())
}
