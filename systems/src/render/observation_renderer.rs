use rayon::prelude::*;
use vxn_components::Scene;

use super::camera::PanoramaCamera;
use super::panorama_buffers::{PanoramaBuffers, ViewImage};
use super::panorama_renderer::{
    RenderStats, render_agent_panoramas, render_panoramas, render_view,
};
use super::render_config::{RenderBackend, RenderConfig};
use super::render_error::RenderError;
use super::scene_raycaster::SceneRaycaster;
use super::wgpu_renderer::WgpuRenderer;

/// The renderer of the configured backend with its scenes prepared: what the engine holds to
/// render observations, whichever backend the scenario chose. Both backends fill the same
/// [`PanoramaBuffers`] layout.
#[derive(Debug)]
pub enum ObservationRenderer {
    /// Ray casting on the CPU, one raycaster per scene.
    Cpu(Vec<SceneRaycaster>),
    /// Batched rasterisation on a GPU.
    Wgpu(Box<WgpuRenderer>),
}

impl ObservationRenderer {
    /// Prepares `scenes` (scene `s` is scene id `s`) for `backend`: builds their raycasters on
    /// the CPU, or opens a GPU adapter and uploads them. Fails when the wgpu backend finds no
    /// adapter, or the scenes' textures do not fit on it, with a message suggesting
    /// `backend = "cpu"`.
    pub fn new(backend: RenderBackend, scenes: &[Scene]) -> Result<Self, RenderError> {
        Ok(match backend {
            RenderBackend::Cpu => Self::Cpu(scenes.par_iter().map(SceneRaycaster::new).collect()),
            RenderBackend::Wgpu => {
                let mut renderer = WgpuRenderer::new()?;
                renderer.load_scenes(scenes)?;
                Self::Wgpu(Box::new(renderer))
            }
        })
    }

    /// Which backend renders.
    pub fn backend(&self) -> RenderBackend {
        match self {
            Self::Cpu(_) => RenderBackend::Cpu,
            Self::Wgpu(_) => RenderBackend::Wgpu,
        }
    }

    /// Renders the 12 sub-views of every camera into `buffers`; see [`render_panoramas`] and
    /// [`WgpuRenderer::render_panoramas`]. The CPU backend never fails.
    ///
    /// # Panics
    /// If a camera's scene was not given to [`ObservationRenderer::new`].
    pub fn render_panoramas(
        &mut self,
        cameras: &[PanoramaCamera],
        config: &RenderConfig,
        step: u64,
        buffers: &mut PanoramaBuffers,
    ) -> Result<RenderStats, RenderError> {
        match self {
            Self::Cpu(raycasters) => {
                Ok(render_panoramas(raycasters, cameras, config, step, buffers))
            }
            Self::Wgpu(renderer) => renderer.render_panoramas(cameras, config, step, buffers),
        }
    }

    /// Renders the 12 sub-views of every camera into `buffers`, camera `a` drawing the sensor
    /// noise of agent `agents[a]`: some agents' panoramas as a batch of every agent renders them
    /// (exactly on the CPU; see [`render_agent_panoramas`] and
    /// [`WgpuRenderer::render_agent_panoramas`]).
    ///
    /// # Panics
    /// If a camera's scene was not given to [`ObservationRenderer::new`], or `agents` and
    /// `cameras` differ in length.
    pub fn render_agent_panoramas(
        &mut self,
        cameras: &[PanoramaCamera],
        agents: &[u32],
        config: &RenderConfig,
        step: u64,
        buffers: &mut PanoramaBuffers,
    ) -> Result<RenderStats, RenderError> {
        match self {
            Self::Cpu(raycasters) => Ok(render_agent_panoramas(
                raycasters, cameras, agents, config, step, buffers,
            )),
            Self::Wgpu(renderer) => {
                renderer.render_agent_panoramas(cameras, agents, config, step, buffers)
            }
        }
    }

    /// Renders sub-view `sub_view` of each `(agent, camera)` alone, exactly as
    /// [`ObservationRenderer::render_panoramas`] renders it for that agent at step `step` (see
    /// [`render_view`]): in parallel on the CPU, one batch per view on the GPU. Goal images are
    /// sub-view 0 at the goal pose.
    ///
    /// # Panics
    /// If a camera's scene was not given to [`ObservationRenderer::new`].
    pub fn render_views(
        &mut self,
        views: &[(u32, PanoramaCamera)],
        sub_view: usize,
        config: &RenderConfig,
        step: u64,
    ) -> Result<Vec<ViewImage>, RenderError> {
        match self {
            Self::Cpu(raycasters) => Ok(views
                .par_iter()
                .map(|(agent, camera)| {
                    let raycaster = &raycasters[camera.scene as usize];
                    render_view(raycaster, camera, sub_view, config, step, *agent)
                })
                .collect()),
            Self::Wgpu(renderer) => views
                .iter()
                .map(|(agent, camera)| renderer.render_view(camera, sub_view, config, step, *agent))
                .collect(),
        }
    }
}
