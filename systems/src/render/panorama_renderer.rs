use rayon::prelude::*;
use vxn_components::SUB_VIEW_COUNT;

use super::camera::{PanoramaCamera, ViewCamera};
use super::panorama_buffers::{PanoramaBuffers, ViewImage};
use super::render_config::RenderConfig;
use super::scene_raycaster::SceneRaycaster;
use super::sensor_noise::{NoiseStream, add_sensor_noise};
use super::view_caster::{NO_TRIANGLE, ViewCaster};

/// The colour of pixels that see nothing.
const BACKGROUND: [u8; 3] = [0, 0, 0];

/// What one call of the renderer did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RenderStats {
    /// Rays cast: one per pixel of each enabled modality, shared when RGB and depth have the
    /// same resolution.
    pub rays_cast: u64,
    /// Sub-views rendered.
    pub views: u64,
}

/// Renders the 12 sub-views of every camera into `buffers` (sized here for `cameras.len()`
/// agents; agent `a` is `cameras[a]`), on the CPU, in parallel over sub-views with rayon.
/// `cameras[a].scene` indexes `raycasters`. `step` only matters when `config.noise` is set:
/// sub-view `k` of agent `a` at step `step` draws its own noise stream. The result is the same
/// for any number of threads. `config` must be valid ([`RenderConfig::validate`]); its
/// `backend` is not consulted.
///
/// # Panics
/// If a camera's scene has no raycaster.
pub fn render_panoramas(
    raycasters: &[SceneRaycaster],
    cameras: &[PanoramaCamera],
    config: &RenderConfig,
    step: u64,
    buffers: &mut PanoramaBuffers,
) -> RenderStats {
    render_panoramas_numbered(
        raycasters,
        cameras,
        |camera| camera as u64,
        config,
        step,
        buffers,
    )
}

/// Renders as [`render_panoramas`] does, except that camera `a` draws the sensor noise of agent
/// `agents[a]`: some agents' panoramas exactly as a batch of every agent would render them (the
/// final observations of the episodes that ended in a step, say).
///
/// # Panics
/// If a camera's scene has no raycaster, or `agents` and `cameras` differ in length.
pub fn render_agent_panoramas(
    raycasters: &[SceneRaycaster],
    cameras: &[PanoramaCamera],
    agents: &[u32],
    config: &RenderConfig,
    step: u64,
    buffers: &mut PanoramaBuffers,
) -> RenderStats {
    assert_eq!(agents.len(), cameras.len(), "one agent number per camera");
    render_panoramas_numbered(
        raycasters,
        cameras,
        |camera| u64::from(agents[camera]),
        config,
        step,
        buffers,
    )
}

/// [`render_panoramas`] with camera `a`'s sensor noise drawn for agent `noise_agent(a)`.
fn render_panoramas_numbered(
    raycasters: &[SceneRaycaster],
    cameras: &[PanoramaCamera],
    noise_agent: impl Fn(usize) -> u64 + Sync,
    config: &RenderConfig,
    step: u64,
    buffers: &mut PanoramaBuffers,
) -> RenderStats {
    if let Some(camera) = cameras
        .iter()
        .find(|camera| camera.scene as usize >= raycasters.len())
    {
        panic!(
            "camera in scene {} but only {} scene raycasters",
            camera.scene,
            raycasters.len()
        );
    }
    buffers.prepare(cameras.len(), config);
    let (rgb_len, depth_len) = (buffers.rgb_view_len(), buffers.depth_view_len());
    let (rgb, depth) = buffers.arrays_mut();
    let render = |caster: &mut ViewCaster, view: usize, rgb: &mut [u8], depth: &mut [f32]| {
        let (agent, sub_view) = (view / SUB_VIEW_COUNT, view % SUB_VIEW_COUNT);
        let camera = &cameras[agent];
        let request = ViewRequest {
            raycaster: &raycasters[camera.scene as usize],
            camera,
            sub_view,
            config,
            noise: NoiseStream {
                step,
                agent: noise_agent(agent),
                sub_view: sub_view as u64,
            },
        };
        request.render(caster, rgb, depth);
    };
    match (rgb_len > 0, depth_len > 0) {
        (true, true) => rgb
            .par_chunks_mut(rgb_len)
            .zip(depth.par_chunks_mut(depth_len))
            .enumerate()
            .for_each_init(ViewCaster::default, |caster, (view, (rgb, depth))| {
                render(caster, view, rgb, depth)
            }),
        (true, false) => rgb
            .par_chunks_mut(rgb_len)
            .enumerate()
            .for_each_init(ViewCaster::default, |caster, (view, rgb)| {
                render(caster, view, rgb, &mut [])
            }),
        (false, true) => depth
            .par_chunks_mut(depth_len)
            .enumerate()
            .for_each_init(ViewCaster::default, |caster, (view, depth)| {
                render(caster, view, &mut [], depth)
            }),
        (false, false) => {}
    }
    let views = (cameras.len() * SUB_VIEW_COUNT) as u64;
    RenderStats {
        rays_cast: views * config.rays_per_view(),
        views,
    }
}

/// Renders sub-view `sub_view` of one camera alone, exactly as [`render_panoramas`] renders it
/// for agent `agent` at step `step` (the same pixels, the same noise). Goal images are sub-view 0
/// at the goal pose.
pub fn render_view(
    raycaster: &SceneRaycaster,
    camera: &PanoramaCamera,
    sub_view: usize,
    config: &RenderConfig,
    step: u64,
    agent: u32,
) -> ViewImage {
    let mut image = ViewImage::blank(config);
    let request = ViewRequest {
        raycaster,
        camera,
        sub_view,
        config,
        noise: NoiseStream {
            step,
            agent: u64::from(agent),
            sub_view: sub_view as u64,
        },
    };
    request.render(&mut ViewCaster::default(), &mut image.rgb, &mut image.depth);
    image
}

/// One sub-view to render.
pub(super) struct ViewRequest<'a> {
    pub raycaster: &'a SceneRaycaster,
    pub camera: &'a PanoramaCamera,
    pub sub_view: usize,
    pub config: &'a RenderConfig,
    pub noise: NoiseStream,
}

impl ViewRequest<'_> {
    /// Renders into `rgb` (`[H, W, 3]`, empty when RGB is off) and `depth` (`[Hd, Wd]`, empty
    /// when depth is off).
    fn render(&self, caster: &mut ViewCaster, rgb: &mut [u8], depth: &mut [f32]) {
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, as checked just above.
            return unsafe { self.render_with_avx2(caster, rgb, depth) };
        }
        self.render_portable(caster, rgb, depth)
    }

    /// [`ViewRequest::render_portable`] compiled for AVX2, whose eight-wide vectors speed up
    /// the ray loops. Without fused multiply-add (not enabled), every operation rounds exactly
    /// as in the portable build, so both give identical images.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    pub(super) fn render_with_avx2(
        &self,
        caster: &mut ViewCaster,
        rgb: &mut [u8],
        depth: &mut [f32],
    ) {
        self.render_portable(caster, rgb, depth)
    }

    /// Renders for any CPU; everything it calls in the hot loops is inlined, so that it is
    /// compiled again inside [`ViewRequest::render_with_avx2`].
    #[inline(always)]
    pub(super) fn render_portable(
        &self,
        caster: &mut ViewCaster,
        rgb: &mut [u8],
        depth: &mut [f32],
    ) {
        let config = self.config;
        let view = ViewCamera::of_sub_view(self.camera, self.sub_view, config.tan_half_fov());
        let bvh = &self.raycaster.bvh;
        if config.shares_rays() {
            caster.cast(bvh, &view, config.rgb_resolution as usize, f32::INFINITY);
            self.write_rgb(caster, &view, rgb);
            self.write_depth(caster, depth);
        } else {
            if config.rgb {
                caster.cast(bvh, &view, config.rgb_resolution as usize, f32::INFINITY);
                self.write_rgb(caster, &view, rgb);
            }
            if config.depth {
                caster.cast(
                    bvh,
                    &view,
                    config.depth_resolution as usize,
                    config.depth_max,
                );
                self.write_depth(caster, depth);
            }
        }
        if let Some(noise) = &config.noise {
            add_sensor_noise(noise, self.noise, config.depth_max, rgb, depth);
        }
    }

    /// Shades the caster's hits into an sRGB image.
    #[inline(always)]
    fn write_rgb(&self, caster: &ViewCaster, view: &ViewCamera, rgb: &mut [u8]) {
        let resolution = self.config.rgb_resolution as usize;
        let shader = &self.raycaster.shader;
        for (pixel, (hit, colour)) in caster.hits.iter().zip(rgb.chunks_exact_mut(3)).enumerate() {
            let rgb = if hit.triangle == NO_TRIANGLE {
                BACKGROUND
            } else {
                let (row, column) = (pixel / resolution, pixel % resolution);
                let direction = view.direction(
                    view.column_x(column, resolution),
                    view.row_y(row, resolution),
                );
                let point = view.origin + hit.depth * direction;
                shader.shade(hit.triangle, point, view.origin, self.config.ceiling_lights)
            };
            colour.copy_from_slice(&rgb);
        }
    }

    /// Writes the caster's depths, clamped to the depth limit.
    #[inline(always)]
    fn write_depth(&self, caster: &ViewCaster, depth: &mut [f32]) {
        for (hit, value) in caster.hits.iter().zip(depth.iter_mut()) {
            *value = hit.depth.min(self.config.depth_max);
        }
    }
}
