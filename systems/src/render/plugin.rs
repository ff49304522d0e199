use std::time::Instant;

use bevy_ecs::prelude::*;
use image::RgbImage;
use vxn_components::{AgentBody, AgentPose, EpisodeSlot, TargetDescription};

use super::{
    ObservationRenderer, PanoramaBuffers, PanoramaCamera, RenderConfig, RenderError, RenderStats,
};
use crate::episodes::{ActiveEpisode, EndedEpisodes, FinalObservationsWanted, SlotOrder};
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

/// The panoramas of the episodes that ended in the last step, seen from the poses they ended
/// at, when [`FinalObservationsWanted`] asks for them; empty otherwise.
#[derive(Resource, Default)]
pub struct EndedVisualObservations {
    /// The slots whose episodes ended, in increasing slot order.
    pub slots: Vec<u32>,
    /// Row `r` is the final panorama of slot `slots[r]`, laid out as
    /// [`VisualObservations::panoramas`] and with the same sensor noise as that slot's
    /// observation would have had.
    pub panoramas: PanoramaBuffers,
    /// The rows reused from the step before's panoramas, and those rendered.
    reused_rows: Vec<usize>,
    rendered_rows: Vec<usize>,
    /// The rendered rows' slots and cameras, and their panoramas in that order.
    rendered_slots: Vec<u32>,
    cameras: Vec<PanoramaCamera>,
    rendered: PanoramaBuffers,
}

/// The systems of the render domain.
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RenderSystems {
    /// Renders every slot's panorama and new episodes' goal images.
    Panoramas,
    /// Renders the final panoramas of the episodes that ended in this step.
    EndedPanoramas,
}

/// Panoramic RGB-D observations of every slot, rendered in one batch per step (Observe), by the
/// renderer and settings it carries; and, when [`FinalObservationsWanted`] asks, the final
/// panoramas of ended episodes (ObserveEnded).
pub struct RenderPlugin {
    pub world: RenderWorld,
}

impl Plugin for RenderPlugin {
    fn build(self, app: &mut SimulationApp) {
        app.insert_resource(self.world);
        app.world.init_resource::<VisualObservations>();
        app.world.init_resource::<EndedVisualObservations>();
        app.world.init_resource::<FinalObservationsWanted>();
        app.add_systems(
            StepSet::ObserveEnded,
            render_ended_observations
                .pipe(report_failure("render::render_ended_observations"))
                .in_set(RenderSystems::EndedPanoramas),
        );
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
        observations.cameras[slot] =
            PanoramaCamera::standing_at(scene, pose.position, pose.yaw, &body);
        if let (true, TargetDescription::Image { position, yaw }) = (
            active.is_new(&clock, StepSet::Observe),
            &prepared.episode.target,
        ) {
            new_goal_views.push((
                slot as u32,
                PanoramaCamera::standing_at(scene, *position, *yaw, &body),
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

/// Reads [`FinalObservationsWanted`], the ended episodes with their final poses
/// ([`EndedEpisodes`]) and the panoramas Observe made in the step before ([`VisualObservations`]);
/// writes [`EndedVisualObservations`]. Runs in ObserveEnded, after Terminate has marked which
/// episodes ended and before Reset replaces them, so that each ended episode is seen from the
/// pose it ended at, through the camera [`render_observations`] would place there, with the
/// sensor noise of this step and slot. Without sensor noise, a slot whose camera has not moved
/// since that panorama (a STOP, a blocked move) reuses it: the renderer would draw the same
/// pixels. Does nothing unless final observations are wanted. A renderer failure is the step's
/// failure.
pub fn render_ended_observations(
    mut ended_episodes: EndedEpisodes,
    mut render: ResMut<RenderWorld>,
    body: Res<AgentBody>,
    clock: Res<StepClock>,
    observations: Res<VisualObservations>,
    mut ended: ResMut<EndedVisualObservations>,
) -> Result<(), RenderError> {
    if !ended_episodes.observations_wanted() {
        return Ok(());
    }
    let ended = &mut *ended;
    let render = &mut *render;
    let reusable = render.config.noise.is_none();
    ended.slots.clear();
    ended.reused_rows.clear();
    ended.rendered_rows.clear();
    ended.cameras.clear();
    ended.rendered_slots.clear();
    ended_episodes.for_each(|slot, _, prepared, pose| {
        let camera =
            PanoramaCamera::standing_at(prepared.episode.scene, pose.position, pose.yaw, &body);
        let row = ended.slots.len();
        ended.slots.push(slot);
        if reusable && observations.cameras.get(slot as usize) == Some(&camera) {
            ended.reused_rows.push(row);
        } else {
            ended.rendered_rows.push(row);
            ended.rendered_slots.push(slot);
            ended.cameras.push(camera);
        }
    });
    ended.panoramas.prepare(ended.slots.len(), &render.config);
    for &row in &ended.reused_rows {
        let slot = ended.slots[row] as usize;
        ended
            .panoramas
            .copy_agent(row, &observations.panoramas, slot);
    }
    if ended.cameras.is_empty() {
        // Nothing to draw: no batch for the renderer to submit.
        return Ok(());
    }
    render.renderer.render_agent_panoramas(
        &ended.cameras,
        &ended.rendered_slots,
        &render.config,
        clock.step,
        &mut ended.rendered,
    )?;
    for (rendered, &row) in ended.rendered_rows.iter().enumerate() {
        ended.panoramas.copy_agent(row, &ended.rendered, rendered);
    }
    Ok(())
}
