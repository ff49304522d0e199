use std::sync::mpsc;

use bytemuck::{Pod, Zeroable};
use rayon::prelude::*;

use super::render_config::RenderConfig;
use super::wgpu_pipelines::{
    COLOUR_FORMAT, DEPTH_FORMAT, DEPTH_TEST_FORMAT, Pipelines, RasterOutputs,
};
use super::wgpu_scenes::{GpuScenes, ViewDraws};

/// Invocations per workgroup of the pack shaders (`WORKGROUP_SIZE` in wgpu_pack.wgsl).
const PACK_WORKGROUP_SIZE: u32 = 256;
/// The most workgroups a pack dispatch puts along x; more go along y.
const PACK_WORKGROUPS_ACROSS: u32 = 32_768;

/// One sub-view's camera as the raster shader's `View` reads it: origin and basis, each padded
/// to four floats.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub(super) struct GpuView {
    pub origin: [f32; 4],
    pub forward: [f32; 4],
    pub right: [f32; 4],
    pub up: [f32; 4],
}

/// The pack shader's `Atlas` uniform.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuAtlas {
    resolution: u32,
    tiles_across: u32,
    pixels: u32,
    unused: u32,
}

/// How the views of one raster pass are placed in an atlas texture: square tiles of
/// `resolution`² pixels, `tiles_across` by `tiles_down`, view `v` of a chunk in tile
/// `(v mod tiles_across, v div tiles_across)`. A batch with more views than tiles renders them in
/// chunks of [`AtlasLayout::tiles`] views, one atlas each, reusing the textures.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct AtlasLayout {
    pub resolution: u32,
    pub tiles_across: u32,
    pub tiles_down: u32,
}

impl AtlasLayout {
    /// The layout for `views` views (at least one) of `resolution`² pixels in atlases at most
    /// `max_side` texels wide and high (at least `resolution`) and at most `max_pixels` pixels
    /// (rounded up to whole rows of tiles), no larger than the views need.
    pub fn new(resolution: u32, views: u32, max_side: u32, max_pixels: u64) -> Self {
        let tiles_per_side = (max_side / resolution).max(1);
        let tiles_across = tiles_per_side.min(views).max(1);
        let row_pixels = u64::from(tiles_across) * u64::from(resolution).pow(2);
        let rows_within_budget = u32::try_from(max_pixels / row_pixels)
            .unwrap_or(u32::MAX)
            .max(1);
        let tiles_down = tiles_per_side
            .min(rows_within_budget)
            .min(views.div_ceil(tiles_across));
        Self {
            resolution,
            tiles_across,
            tiles_down,
        }
    }

    /// Views per atlas.
    pub fn tiles(&self) -> u32 {
        self.tiles_across * self.tiles_down
    }

    /// Width and height of the atlas, texels.
    pub fn size(&self) -> (u32, u32) {
        (
            self.tiles_across * self.resolution,
            self.tiles_down * self.resolution,
        )
    }

    /// The texel of the top-left corner of tile `tile`.
    pub fn tile_corner(&self, tile: u32) -> (u32, u32) {
        (
            (tile % self.tiles_across) * self.resolution,
            (tile / self.tiles_across) * self.resolution,
        )
    }
}

/// What a batch renders: how many views, and the resolution of each modality (0 when off).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) struct BatchShape {
    pub views: u32,
    pub rgb_resolution: u32,
    pub depth_resolution: u32,
}

impl BatchShape {
    pub fn new(views: u32, config: &RenderConfig) -> Self {
        Self {
            views,
            rgb_resolution: if config.rgb { config.rgb_resolution } else { 0 },
            depth_resolution: if config.depth {
                config.depth_resolution
            } else {
                0
            },
        }
    }

    /// The raster passes: one for both modalities at a shared resolution, else one per
    /// modality that is on.
    fn passes(&self) -> Vec<(RasterOutputs, u32)> {
        let (rgb, depth) = (self.rgb_resolution, self.depth_resolution);
        if rgb > 0 && rgb == depth {
            return vec![(RasterOutputs::ColourAndDepth, rgb)];
        }
        let mut passes = Vec::new();
        if rgb > 0 {
            passes.push((RasterOutputs::Colour, rgb));
        }
        if depth > 0 {
            passes.push((RasterOutputs::Depth, depth));
        }
        passes
    }
}

/// The limits a batch's allocations must respect.
#[derive(Clone, Copy, Debug)]
pub(super) struct BatchLimits {
    /// Largest atlas width and height, texels.
    pub max_side: u32,
    /// Largest atlas, pixels.
    pub max_pixels: u64,
}

/// The GPU resources of batches of one [`BatchShape`], kept from call to call: the cameras of
/// every view and, per raster pass, the atlas textures, the packed buffers and one readback
/// buffer per chunk.
#[derive(Debug)]
pub(super) struct Batch {
    pub shape: BatchShape,
    pub views: wgpu::Buffer,
    raster_bindings: wgpu::BindGroup,
    passes: Vec<RasterPass>,
}

/// One raster pass of a batch: its atlas and the chunks of views it renders in turn.
#[derive(Debug)]
struct RasterPass {
    outputs: RasterOutputs,
    layout: AtlasLayout,
    colour: Option<wgpu::TextureView>,
    depth: Option<wgpu::TextureView>,
    depth_test: wgpu::TextureView,
    packed_rgb: Option<wgpu::Buffer>,
    packed_depth: Option<wgpu::Buffer>,
    chunks: Vec<Chunk>,
}

/// Views `first_view..first_view + view_count` of a batch, rendered into one atlas and read
/// back through `readback`: packed RGB at offset 0, packed depth at `depth_offset`.
#[derive(Debug)]
struct Chunk {
    first_view: u32,
    view_count: u32,
    rgb_bytes: u64,
    depth_offset: u64,
    depth_bytes: u64,
    readback: wgpu::Buffer,
    pack_rgb: Option<wgpu::BindGroup>,
    pack_depth: Option<wgpu::BindGroup>,
}

impl Batch {
    /// Allocates the resources of batches of `shape` (at least one view).
    pub fn new(
        device: &wgpu::Device,
        pipelines: &Pipelines,
        scenes: &GpuScenes,
        parameters: &wgpu::Buffer,
        shape: BatchShape,
        limits: BatchLimits,
    ) -> Self {
        let views = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("batch views"),
            size: u64::from(shape.views) * size_of::<GpuView>() as u64,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let raster_bindings = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("raster bindings"),
            layout: &pipelines.raster_layout,
            entries: &[
                wgpu::BindGroupEntry {
                    binding: 0,
                    resource: views.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 1,
                    resource: scenes.surfaces.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 2,
                    resource: parameters.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 3,
                    resource: scenes.textures.as_entire_binding(),
                },
                wgpu::BindGroupEntry {
                    binding: 4,
                    resource: scenes.texels.as_entire_binding(),
                },
            ],
        });
        let passes = shape
            .passes()
            .into_iter()
            .map(|(outputs, resolution)| {
                RasterPass::new(device, pipelines, shape.views, outputs, resolution, limits)
            })
            .collect();
        Self {
            shape,
            views,
            raster_bindings,
            passes,
        }
    }

    /// Records every raster pass, pack dispatch and readback copy of the batch into `encoder`,
    /// and asks for every readback buffer to be mapped once the work is done, each reporting to
    /// `mapped`. View `v` draws the vertex ranges `draws.of_view(v)`.
    pub fn encode(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        pipelines: &Pipelines,
        scenes: &GpuScenes,
        draws: &ViewDraws,
        depth_max: f32,
        mapped: &mpsc::Sender<Result<(), wgpu::BufferAsyncError>>,
    ) {
        for pass in &self.passes {
            for chunk in &pass.chunks {
                pass.encode_chunk(encoder, pipelines, self, scenes, draws, depth_max, chunk);
                let mapped = mapped.clone();
                encoder.map_buffer_on_submit(
                    &chunk.readback,
                    wgpu::MapMode::Read,
                    ..,
                    move |result| {
                        // The receiver outlives the submission; a failed send cannot happen.
                        let _ = mapped.send(result);
                    },
                );
            }
        }
    }

    /// Readback buffers mapped by one [`Batch::encode`].
    pub fn chunk_count(&self) -> usize {
        self.passes.iter().map(|pass| pass.chunks.len()).sum()
    }

    /// Copies the mapped readback buffers into `rgb` (`[views, H, W, 3]`, empty when RGB is
    /// off) and `depth` (`[views, Hd, Wd]`, empty when depth is off), and unmaps them.
    pub fn read(&self, rgb: &mut [u8], depth: &mut [f32]) {
        for pass in &self.passes {
            let pixels = (pass.layout.resolution as usize).pow(2);
            for chunk in &pass.chunks {
                let mapped = chunk
                    .readback
                    .get_mapped_range(..)
                    .expect("mapped readback");
                let first = chunk.first_view as usize * pixels;
                let count = chunk.view_count as usize * pixels;
                if pass.outputs.colour() {
                    let bytes = &mapped[..chunk.rgb_bytes as usize];
                    parallel_copy(&mut rgb[first * 3..(first + count) * 3], bytes);
                }
                if pass.outputs.depth() {
                    let start = chunk.depth_offset as usize;
                    let bytes = &mapped[start..start + chunk.depth_bytes as usize];
                    parallel_copy(
                        bytemuck::cast_slice_mut(&mut depth[first..first + count]),
                        bytes,
                    );
                }
                drop(mapped);
                chunk.readback.unmap();
            }
        }
    }
}

impl RasterPass {
    fn new(
        device: &wgpu::Device,
        pipelines: &Pipelines,
        views: u32,
        outputs: RasterOutputs,
        resolution: u32,
        limits: BatchLimits,
    ) -> Self {
        let layout = AtlasLayout::new(resolution, views, limits.max_side, limits.max_pixels);
        let (width, height) = layout.size();
        let texture = |label, format, usage| {
            device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some(label),
                    size: wgpu::Extent3d {
                        width,
                        height,
                        depth_or_array_layers: 1,
                    },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format,
                    usage,
                    view_formats: &[],
                })
                .create_view(&Default::default())
        };
        let target_usage =
            wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING;
        let tile_pixels = u64::from(resolution).pow(2);
        let atlas_pixels = u64::from(layout.tiles()) * tile_pixels;
        let storage = |label, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            })
        };
        let colour = outputs
            .colour()
            .then(|| texture("colour atlas", COLOUR_FORMAT, target_usage));
        let depth = outputs
            .depth()
            .then(|| texture("depth atlas", DEPTH_FORMAT, target_usage));
        let packed_rgb = outputs
            .colour()
            .then(|| storage("packed rgb", (atlas_pixels * 3).next_multiple_of(4)));
        let packed_depth = outputs
            .depth()
            .then(|| storage("packed depth", atlas_pixels * 4));
        let chunks = (0..views.div_ceil(layout.tiles()))
            .map(|index| {
                let first_view = index * layout.tiles();
                let view_count = layout.tiles().min(views - first_view);
                let pixels = u64::from(view_count) * tile_pixels;
                let rgb_bytes = if outputs.colour() { pixels * 3 } else { 0 };
                let depth_offset = rgb_bytes.next_multiple_of(8);
                let depth_bytes = if outputs.depth() { pixels * 4 } else { 0 };
                let readback = device.create_buffer(&wgpu::BufferDescriptor {
                    label: Some("readback"),
                    size: depth_offset + depth_bytes,
                    usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
                    mapped_at_creation: false,
                });
                let atlas = GpuAtlas {
                    resolution,
                    tiles_across: layout.tiles_across,
                    pixels: u32::try_from(pixels).expect("atlas pixels fit in 32 bits"),
                    unused: 0,
                };
                let atlas = wgpu::util::DeviceExt::create_buffer_init(
                    device,
                    &wgpu::util::BufferInitDescriptor {
                        label: Some("pack atlas"),
                        contents: bytemuck::bytes_of(&atlas),
                        usage: wgpu::BufferUsages::UNIFORM,
                    },
                );
                let bind = |pipeline: &wgpu::ComputePipeline, texture_binding, texture, buffer| {
                    device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("pack bindings"),
                        layout: &pipeline.get_bind_group_layout(0),
                        entries: &[
                            wgpu::BindGroupEntry {
                                binding: texture_binding,
                                resource: wgpu::BindingResource::TextureView(texture),
                            },
                            wgpu::BindGroupEntry {
                                binding: texture_binding + 1,
                                resource: wgpu::Buffer::as_entire_binding(buffer),
                            },
                            wgpu::BindGroupEntry {
                                binding: 4,
                                resource: atlas.as_entire_binding(),
                            },
                        ],
                    })
                };
                Chunk {
                    first_view,
                    view_count,
                    rgb_bytes,
                    depth_offset,
                    depth_bytes,
                    readback,
                    pack_rgb: colour
                        .as_ref()
                        .zip(packed_rgb.as_ref())
                        .map(|(texture, buffer)| bind(&pipelines.pack_rgb, 0, texture, buffer)),
                    pack_depth: depth
                        .as_ref()
                        .zip(packed_depth.as_ref())
                        .map(|(texture, buffer)| bind(&pipelines.pack_depth, 2, texture, buffer)),
                }
            })
            .collect();
        Self {
            outputs,
            layout,
            colour,
            depth,
            depth_test: texture(
                "depth test",
                DEPTH_TEST_FORMAT,
                wgpu::TextureUsages::RENDER_ATTACHMENT,
            ),
            packed_rgb,
            packed_depth,
            chunks,
        }
    }

    /// Records one chunk: the raster pass drawing every view of the chunk into its tile, the
    /// pack dispatches and the copies into the chunk's readback buffer.
    #[allow(clippy::too_many_arguments)]
    fn encode_chunk(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        pipelines: &Pipelines,
        batch: &Batch,
        scenes: &GpuScenes,
        draws: &ViewDraws,
        depth_max: f32,
        chunk: &Chunk,
    ) {
        let clear = |view, value| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(value),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let far = wgpu::Color {
            r: f64::from(depth_max),
            g: 0.0,
            b: 0.0,
            a: 0.0,
        };
        let attachments: Vec<_> = [
            self.colour.as_ref().map(|view| (view, wgpu::Color::BLACK)),
            self.depth.as_ref().map(|view| (view, far)),
        ]
        .into_iter()
        .flatten()
        .map(|(view, value)| clear(view, value))
        .collect();
        {
            let mut raster = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("raster"),
                color_attachments: &attachments,
                depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                    view: &self.depth_test,
                    depth_ops: Some(wgpu::Operations {
                        load: wgpu::LoadOp::Clear(0.0),
                        store: wgpu::StoreOp::Discard,
                    }),
                    stencil_ops: None,
                }),
                timestamp_writes: None,
                occlusion_query_set: None,
                multiview_mask: None,
            });
            raster.set_pipeline(pipelines.raster(self.outputs));
            raster.set_bind_group(0, &batch.raster_bindings, &[]);
            raster.set_vertex_buffer(0, scenes.vertices.slice(..));
            let resolution = self.layout.resolution;
            for tile in 0..chunk.view_count {
                let view = chunk.first_view + tile;
                let ranges = draws.of_view(view as usize);
                if ranges.is_empty() {
                    continue;
                }
                let (x, y) = self.layout.tile_corner(tile);
                raster.set_viewport(
                    x as f32,
                    y as f32,
                    resolution as f32,
                    resolution as f32,
                    0.0,
                    1.0,
                );
                raster.set_scissor_rect(x, y, resolution, resolution);
                for vertices in ranges {
                    raster.draw(vertices.clone(), view..view + 1);
                }
            }
        }
        let pixels =
            u32::try_from(u64::from(chunk.view_count) * u64::from(self.layout.resolution).pow(2))
                .expect("atlas pixels fit in 32 bits");
        {
            let mut pack = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("pack"),
                timestamp_writes: None,
            });
            if let Some(bindings) = &chunk.pack_rgb {
                pack.set_pipeline(&pipelines.pack_rgb);
                pack.set_bind_group(0, bindings, &[]);
                let (across, down) = workgroups((pixels * 3).div_ceil(4));
                pack.dispatch_workgroups(across, down, 1);
            }
            if let Some(bindings) = &chunk.pack_depth {
                pack.set_pipeline(&pipelines.pack_depth);
                pack.set_bind_group(0, bindings, &[]);
                let (across, down) = workgroups(pixels);
                pack.dispatch_workgroups(across, down, 1);
            }
        }
        if let Some(packed) = &self.packed_rgb {
            let size = chunk.rgb_bytes.next_multiple_of(4);
            encoder.copy_buffer_to_buffer(packed, 0, &chunk.readback, 0, size);
        }
        if let Some(packed) = &self.packed_depth {
            encoder.copy_buffer_to_buffer(
                packed,
                0,
                &chunk.readback,
                chunk.depth_offset,
                chunk.depth_bytes,
            );
        }
    }
}

/// Copies `source` into the equally long `destination` in pieces of 1 MiB spread over rayon's
/// threads: reading mapped GPU memory is faster from several cores.
fn parallel_copy(destination: &mut [u8], source: &[u8]) {
    const PIECE: usize = 1 << 20;
    destination
        .par_chunks_mut(PIECE)
        .zip(source.par_chunks(PIECE))
        .for_each(|(destination, source)| destination.copy_from_slice(source));
}

/// The two-dimensional dispatch covering `invocations` invocations of a pack shader.
fn workgroups(invocations: u32) -> (u32, u32) {
    let groups = invocations.div_ceil(PACK_WORKGROUP_SIZE).max(1);
    let across = groups.min(PACK_WORKGROUPS_ACROSS);
    (across, groups.div_ceil(across))
}
