use std::sync::mpsc;
use std::time::{Duration, Instant};

use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;
use vxn_components::{SUB_VIEW_COUNT, Scene};

use super::camera::{PanoramaCamera, ViewCamera};
use super::panorama_buffers::{PanoramaBuffers, ViewImage};
use super::panorama_renderer::RenderStats;
use super::render_config::RenderConfig;
use super::render_error::RenderError;
use super::sensor_noise::{NoiseStream, add_sensor_noise};
use super::surface_shader::{ROOM_LIGHT_BASE, ROOM_LIGHT_PEAK, ROOM_LIGHT_RADIUS};
use super::wgpu_batch::{Batch, BatchLimits, BatchShape, GpuView};
use super::wgpu_pipelines::Pipelines;
use super::wgpu_scenes::GpuScenes;
use crate::triangle_bvh::MIN_HIT_DISTANCE;

/// The widest and highest atlas texture, texels (less where the adapter allows less).
const MAX_ATLAS_SIDE: u32 = 4096;
/// The most pixels of one atlas: 2²⁴, about 200 MB of render targets.
const MAX_ATLAS_PIXELS: u64 = 1 << 24;

/// The raster shader's `Parameters` uniform.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuParameters {
    inverse_tan_half_fov: f32,
    near: f32,
    depth_max: f32,
    ceiling_lights: u32,
    room_light_base: f32,
    room_light_peak: f32,
    inverse_room_light_radius_squared: f32,
    unused: f32,
}

/// What the last [`WgpuRenderer::render_panoramas`] call did and where its time went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WgpuStats {
    /// Command submissions to the GPU: 1 (0 without cameras).
    pub submissions: u32,
    /// Draw calls: one per run of adjacent triangle clusters that a view's frustum reaches.
    pub draw_calls: u64,
    /// Triangles drawn, over all views (those of the clusters each view's frustum reaches).
    pub triangles_drawn: u64,
    /// Computing the sub-view cameras, choosing the triangle clusters each view draws and
    /// queueing the cameras (and the settings) for upload, plus allocating the batch's GPU
    /// resources when its shape changed.
    pub upload: Duration,
    /// Recording the batch's commands on the CPU (render passes, draws, pack dispatches,
    /// copies).
    pub encode: Duration,
    /// Submitting the commands and waiting for the GPU to finish them: the rasterisation, the
    /// packing into the observation layout and the copy into readback buffers.
    pub render: Duration,
    /// Copying the mapped readback buffers into the observation buffers (and adding sensor
    /// noise when configured).
    pub readback: Duration,
}

/// The batched rasteriser of panoramic RGB-D observations on a GPU through wgpu (the `wgpu`
/// backend), giving the same images as the CPU renderer up to rasterisation rules at triangle
/// edges.
///
/// Created once, headless (no window or surface). [`WgpuRenderer::load_scenes`] uploads every
/// scene's triangles and textures once. Each [`WgpuRenderer::render_panoramas`] call then renders the 12
/// sub-views of all agents in one command submission: the views are tiles of atlas textures
/// (as many views per atlas as fit in 4096² texels; more views take more atlases, rendered in
/// turn within the same submission), each drawn by one draw of its scene with its camera taken
/// from a storage buffer by instance index; a compute pass packs every atlas into the
/// observation layout, and the results are copied into readback buffers that are mapped and
/// read once per call. Colour is shaded in the fragment shader with the CPU renderer's model;
/// depth is the distance along the optical axis written to a 32-bit float target (not the depth
/// buffer's value), clamped to `depth_max`.
#[derive(Debug)]
pub struct WgpuRenderer {
    device: wgpu::Device,
    queue: wgpu::Queue,
    adapter_name: String,
    pub(super) limits: BatchLimits,
    /// The most bytes the texels of all loaded scenes may take: the largest storage buffer
    /// binding, below 4 GiB so that texel offsets fit in 32 bits.
    pub(super) max_texel_bytes: u64,
    pipelines: Pipelines,
    pub(super) scenes: GpuScenes,
    parameters: wgpu::Buffer,
    /// Resources of the last panorama batch and of the last single view, kept separately so
    /// that goal images between steps do not reallocate the panorama batch.
    pub(super) panorama_batch: Option<Batch>,
    single_view_batch: Option<Batch>,
    stats: WgpuStats,
}

impl WgpuRenderer {
    /// Opens the best GPU adapter wgpu finds (a discrete GPU first; Mesa's lavapipe serves
    /// where there is none), without a window, and compiles the shaders. No scenes are loaded.
    /// The `WGPU_BACKEND` and `WGPU_ADAPTER_NAME` environment variables narrow the choice.
    pub fn new() -> Result<Self, RenderError> {
        let instance =
            wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))
        .map_err(|error| RenderError::NoAdapter {
            details: error.to_string(),
        })?;
        let info = adapter.get_info();
        let adapter_name = format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type);
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("vxn renderer"),
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|error| RenderError::DeviceRequest {
            adapter: adapter_name.clone(),
            details: error.to_string(),
        })?;
        let device_limits = device.limits();
        let largest_binding = device_limits
            .max_storage_buffer_binding_size
            .min(device_limits.max_buffer_size);
        let limits = BatchLimits {
            max_side: device_limits.max_texture_dimension_2d.min(MAX_ATLAS_SIDE),
            max_pixels: MAX_ATLAS_PIXELS.min(largest_binding / 4),
        };
        let max_texel_bytes = largest_binding.min(u64::from(u32::MAX));
        let pipelines = Pipelines::new(&device);
        let scenes = GpuScenes::upload(&device, &[], max_texel_bytes, &adapter_name)?;
        let parameters = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("parameters"),
            size: size_of::<GpuParameters>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        Ok(Self {
            device,
            queue,
            adapter_name,
            limits,
            max_texel_bytes,
            pipelines,
            scenes,
            parameters,
            panorama_batch: None,
            single_view_batch: None,
            stats: WgpuStats::default(),
        })
    }

    /// The adapter's name, backend and kind, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan,
    /// Cpu)`.
    pub fn adapter_name(&self) -> &str {
        &self.adapter_name
    }

    /// Uploads the triangles, shading data and textures of `scenes`, replacing those loaded
    /// before: cameras in scene `s` see `scenes[s]`. Fails, keeping the scenes loaded before,
    /// when the scenes' textures together do not fit in one storage buffer of the adapter.
    pub fn load_scenes(&mut self, scenes: &[Scene]) -> Result<(), RenderError> {
        self.scenes = GpuScenes::upload(
            &self.device,
            scenes,
            self.max_texel_bytes,
            &self.adapter_name,
        )?;
        self.panorama_batch = None;
        self.single_view_batch = None;
        Ok(())
    }

    /// Scenes loaded.
    pub fn scene_count(&self) -> usize {
        self.scenes.scene_count()
    }

    /// Bytes of GPU memory the loaded scenes take.
    pub fn scene_memory_bytes(&self) -> u64 {
        self.scenes.memory_bytes()
    }

    /// What the last [`WgpuRenderer::render_panoramas`] call did and where its time went.
    pub fn stats(&self) -> WgpuStats {
        self.stats
    }

    /// Renders the 12 sub-views of every camera into `buffers` (sized here for
    /// `cameras.len()` agents; agent `a` is `cameras[a]`) in one GPU submission, exactly as
    /// [`super::render_panoramas`] lays them out; `cameras[a].scene` indexes the loaded scenes.
    /// Sensor noise, when configured, is the CPU renderer's (the same streams). `config` must be
    /// valid ([`RenderConfig::validate`]); its `backend` is not consulted. `rays_cast` counts
    /// rendered pixels as the CPU renderer counts rays.
    ///
    /// # Panics
    /// If a camera's scene is not loaded.
    pub fn render_panoramas(
        &mut self,
        cameras: &[PanoramaCamera],
        config: &RenderConfig,
        step: u64,
        buffers: &mut PanoramaBuffers,
    ) -> Result<RenderStats, RenderError> {
        self.render_panoramas_numbered(cameras, |camera| camera as u64, config, step, buffers)
    }

    /// Renders as [`WgpuRenderer::render_panoramas`] does, except that camera `a` draws the
    /// sensor noise of agent `agents[a]`, as [`super::render_agent_panoramas`] does on the CPU.
    /// The pixels equal those of a batch of every agent up to rasterisation rounding (the views
    /// sit elsewhere in the atlas; see [`WgpuRenderer::render_view`]).
    ///
    /// # Panics
    /// If a camera's scene is not loaded, or `agents` and `cameras` differ in length.
    pub fn render_agent_panoramas(
        &mut self,
        cameras: &[PanoramaCamera],
        agents: &[u32],
        config: &RenderConfig,
        step: u64,
        buffers: &mut PanoramaBuffers,
    ) -> Result<RenderStats, RenderError> {
        assert_eq!(agents.len(), cameras.len(), "one agent number per camera");
        self.render_panoramas_numbered(
            cameras,
            |camera| u64::from(agents[camera]),
            config,
            step,
            buffers,
        )
    }

    /// [`WgpuRenderer::render_panoramas`] with camera `a`'s sensor noise drawn for agent
    /// `noise_agent(a)`.
    fn render_panoramas_numbered(
        &mut self,
        cameras: &[PanoramaCamera],
        noise_agent: impl Fn(usize) -> u64 + Sync,
        config: &RenderConfig,
        step: u64,
        buffers: &mut PanoramaBuffers,
    ) -> Result<RenderStats, RenderError> {
        let start = Instant::now();
        self.check_scenes(cameras);
        buffers.prepare(cameras.len(), config);
        let tan_half_fov = config.tan_half_fov();
        let views: Vec<(ViewCamera, u32)> = cameras
            .iter()
            .flat_map(|camera| {
                (0..SUB_VIEW_COUNT).map(move |sub_view| {
                    (
                        ViewCamera::of_sub_view(camera, sub_view, tan_half_fov),
                        camera.scene,
                    )
                })
            })
            .collect();
        let (rgb_len, depth_len) = (buffers.rgb_view_len(), buffers.depth_view_len());
        let (rgb, depth) = buffers.arrays_mut();
        let cameras_time = start.elapsed();
        let stats = self.render_batch(BatchSlot::Panoramas, &views, config, rgb, depth)?;
        let noise_start = Instant::now();
        if let Some(noise) = &config.noise {
            let view_count = views.len();
            let rgb_views = split_views(rgb, rgb_len, view_count);
            let depth_views = split_views(depth, depth_len, view_count);
            rgb_views
                .into_par_iter()
                .zip(depth_views)
                .enumerate()
                .for_each(|(view, (rgb, depth))| {
                    let stream = NoiseStream {
                        step,
                        agent: noise_agent(view / SUB_VIEW_COUNT),
                        sub_view: (view % SUB_VIEW_COUNT) as u64,
                    };
                    add_sensor_noise(noise, stream, config.depth_max, rgb, depth);
                });
        }
        self.stats = WgpuStats {
            upload: cameras_time + stats.upload,
            readback: stats.readback + noise_start.elapsed(),
            ..stats
        };
        let views = views.len() as u64;
        Ok(RenderStats {
            rays_cast: views * config.rays_per_view(),
            views,
        })
    }

    /// Renders sub-view `sub_view` of one camera alone, as [`WgpuRenderer::render_panoramas`]
    /// renders it for agent `agent` at step `step`: the same noise, and the same pixels up to
    /// rasterisation rounding (the view sits elsewhere in the atlas, which moves interpolated
    /// depths by float rounding and may give a pixel centre on a triangle edge to the other
    /// triangle). Goal images are sub-view 0 at the goal pose.
    ///
    /// # Panics
    /// If the camera's scene is not loaded.
    pub fn render_view(
        &mut self,
        camera: &PanoramaCamera,
        sub_view: usize,
        config: &RenderConfig,
        step: u64,
        agent: u32,
    ) -> Result<ViewImage, RenderError> {
        self.check_scenes(std::slice::from_ref(camera));
        let mut image = ViewImage::blank(config);
        let view = ViewCamera::of_sub_view(camera, sub_view, config.tan_half_fov());
        self.render_batch(
            BatchSlot::SingleView,
            &[(view, camera.scene)],
            config,
            &mut image.rgb,
            &mut image.depth,
        )?;
        if let Some(noise) = &config.noise {
            let stream = NoiseStream {
                step,
                agent: u64::from(agent),
                sub_view: sub_view as u64,
            };
            add_sensor_noise(
                noise,
                stream,
                config.depth_max,
                &mut image.rgb,
                &mut image.depth,
            );
        }
        Ok(image)
    }

    /// Panics if a camera's scene is not loaded, as the CPU renderer does.
    fn check_scenes(&self, cameras: &[PanoramaCamera]) {
        let loaded = self.scene_count();
        if let Some(camera) = cameras
            .iter()
            .find(|camera| camera.scene as usize >= loaded)
        {
            panic!(
                "camera in scene {} but only {loaded} scenes loaded in the wgpu renderer",
                camera.scene
            );
        }
    }

    /// Renders `views` (each a camera and its scene) into `rgb` (`[views, H, W, 3]`, empty
    /// when RGB is off) and `depth` (`[views, Hd, Wd]`, empty when depth is off) with the batch
    /// resources of `slot`, in one submission; each view draws only the clusters of triangles
    /// its frustum reaches.
    fn render_batch(
        &mut self,
        slot: BatchSlot,
        views: &[(ViewCamera, u32)],
        config: &RenderConfig,
        rgb: &mut [u8],
        depth: &mut [f32],
    ) -> Result<WgpuStats, RenderError> {
        let mut stats = WgpuStats::default();
        if views.is_empty() {
            return Ok(stats);
        }
        let upload_start = Instant::now();
        let shape = BatchShape::new(
            u32::try_from(views.len()).expect("fewer than 2³² views in a batch"),
            config,
        );
        self.prepare_batch(slot, shape)?;
        let batch = match slot {
            BatchSlot::Panoramas => &self.panorama_batch,
            BatchSlot::SingleView => &self.single_view_batch,
        }
        .as_ref()
        .expect("batch prepared above");
        let gpu_views: Vec<GpuView> = views.iter().map(|(view, _)| gpu_view(view)).collect();
        self.queue
            .write_buffer(&batch.views, 0, bytemuck::cast_slice(&gpu_views));
        let draws = self.scenes.cull(views, MIN_HIT_DISTANCE);
        stats.draw_calls = draws.draw_count() as u64;
        stats.triangles_drawn = draws.triangle_count();
        stats.submissions = 1;
        let parameters = GpuParameters {
            inverse_tan_half_fov: config.tan_half_fov().recip(),
            near: MIN_HIT_DISTANCE,
            depth_max: config.depth_max,
            ceiling_lights: u32::from(config.ceiling_lights),
            room_light_base: ROOM_LIGHT_BASE,
            room_light_peak: ROOM_LIGHT_PEAK,
            inverse_room_light_radius_squared: (ROOM_LIGHT_RADIUS * ROOM_LIGHT_RADIUS).recip(),
            unused: 0.0,
        };
        self.queue
            .write_buffer(&self.parameters, 0, bytemuck::bytes_of(&parameters));
        stats.upload = upload_start.elapsed();

        let encode_start = Instant::now();
        let mut encoder = self
            .device
            .create_command_encoder(&wgpu::CommandEncoderDescriptor {
                label: Some("batch"),
            });
        let (mapped, map_results) = mpsc::channel();
        batch.encode(
            &mut encoder,
            &self.pipelines,
            &self.scenes,
            &draws,
            config.depth_max,
            &mapped,
        );
        drop(mapped);
        let commands = encoder.finish();
        stats.encode = encode_start.elapsed();

        let render_start = Instant::now();
        self.queue.submit([commands]);
        self.device
            .poll(wgpu::PollType::wait_indefinitely())
            .map_err(|error| self.gpu_error(error.to_string()))?;
        let results: Vec<_> = map_results.try_iter().collect();
        if results.len() != batch.chunk_count() || results.iter().any(Result::is_err) {
            return Err(self.gpu_error("a readback buffer could not be mapped".into()));
        }
        stats.render = render_start.elapsed();

        let readback_start = Instant::now();
        batch.read(rgb, depth);
        stats.readback = readback_start.elapsed();
        Ok(stats)
    }

    /// Makes the batch resources of `slot` fit `shape`, allocating them anew when the shape
    /// changed.
    fn prepare_batch(&mut self, slot: BatchSlot, shape: BatchShape) -> Result<(), RenderError> {
        for resolution in [shape.rgb_resolution, shape.depth_resolution] {
            if resolution > self.limits.max_side {
                return Err(RenderError::ResolutionTooLarge {
                    resolution,
                    limit: self.limits.max_side,
                    adapter: self.adapter_name.clone(),
                });
            }
        }
        let cached = match slot {
            BatchSlot::Panoramas => &mut self.panorama_batch,
            BatchSlot::SingleView => &mut self.single_view_batch,
        };
        if cached.as_ref().is_none_or(|batch| batch.shape != shape) {
            *cached = None;
            let scope = self.device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
            let batch = Batch::new(
                &self.device,
                &self.pipelines,
                &self.scenes,
                &self.parameters,
                shape,
                self.limits,
            );
            if let Some(error) = pollster::block_on(scope.pop()) {
                return Err(RenderError::Gpu {
                    adapter: self.adapter_name.clone(),
                    details: format!("allocating a batch of {} views: {error}", shape.views),
                });
            }
            *cached = Some(batch);
        }
        Ok(())
    }

    fn gpu_error(&self, details: String) -> RenderError {
        RenderError::Gpu {
            adapter: self.adapter_name.clone(),
            details,
        }
    }
}

/// Which cached batch a render uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum BatchSlot {
    Panoramas,
    SingleView,
}

/// A sub-view camera in the raster shader's layout.
fn gpu_view(view: &ViewCamera) -> GpuView {
    GpuView {
        origin: view.origin.extend(0.0).to_array(),
        forward: view.forward.extend(0.0).to_array(),
        right: view.right.extend(0.0).to_array(),
        up: view.up.extend(0.0).to_array(),
    }
}

/// `values` cut into `views` slices of `view_len` values each (empty slices when `view_len` is
/// 0, a modality that is off).
fn split_views<T>(values: &mut [T], view_len: usize, views: usize) -> Vec<&mut [T]> {
    if view_len == 0 {
        (0..views).map(|_| &mut [][..]).collect()
    } else {
        values.chunks_mut(view_len).collect()
    }
}
