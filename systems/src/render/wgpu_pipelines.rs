use super::wgpu_scenes::GpuVertex;

/// Format of the colour atlas: 8-bit channels holding sRGB-encoded values (the shader encodes).
pub(super) const COLOUR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Format of the atlas of depths along the optical axis, metres.
pub(super) const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// Format of the hardware depth buffer used for the depth test (reversed, near / z).
pub(super) const DEPTH_TEST_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// What a raster pass writes: colour and depth at one resolution, or one of them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum RasterOutputs {
    ColourAndDepth,
    Colour,
    Depth,
}

impl RasterOutputs {
    pub fn colour(self) -> bool {
        matches!(self, Self::ColourAndDepth | Self::Colour)
    }

    pub fn depth(self) -> bool {
        matches!(self, Self::ColourAndDepth | Self::Depth)
    }
}

/// The compiled shaders of the wgpu renderer: a raster pipeline for each [`RasterOutputs`] and
/// the compute pipelines that pack atlases into the observation layout.
#[derive(Debug)]
pub(super) struct Pipelines {
    /// Layout of the raster pipelines' bind group: views, surfaces, parameters, texture
    /// records, texels.
    pub raster_layout: wgpu::BindGroupLayout,
    colour_and_depth: wgpu::RenderPipeline,
    colour: wgpu::RenderPipeline,
    depth: wgpu::RenderPipeline,
    pub pack_rgb: wgpu::ComputePipeline,
    pub pack_depth: wgpu::ComputePipeline,
}

impl Pipelines {
    pub fn new(device: &wgpu::Device) -> Self {
        let raster_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("raster shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("wgpu_raster.wgsl").into()),
        });
        let pack_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("pack shader"),
            source: wgpu::ShaderSource::Wgsl(include_str!("wgpu_pack.wgsl").into()),
        });
        let storage = |binding, visibility| wgpu::BindGroupLayoutEntry {
            binding,
            visibility,
            ty: wgpu::BindingType::Buffer {
                ty: wgpu::BufferBindingType::Storage { read_only: true },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let raster_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("raster bindings"),
            entries: &[
                storage(0, wgpu::ShaderStages::VERTEX_FRAGMENT),
                storage(1, wgpu::ShaderStages::FRAGMENT),
                wgpu::BindGroupLayoutEntry {
                    binding: 2,
                    visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                    ty: wgpu::BindingType::Buffer {
                        ty: wgpu::BufferBindingType::Uniform,
                        has_dynamic_offset: false,
                        min_binding_size: None,
                    },
                    count: None,
                },
                storage(3, wgpu::ShaderStages::FRAGMENT),
                storage(4, wgpu::ShaderStages::FRAGMENT),
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("raster pipeline layout"),
            bind_group_layouts: &[Some(&raster_layout)],
            immediate_size: 0,
        });
        let raster = |outputs: RasterOutputs| {
            let colour = wgpu::ColorTargetState {
                format: COLOUR_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            };
            let depth = wgpu::ColorTargetState {
                format: DEPTH_FORMAT,
                blend: None,
                write_mask: wgpu::ColorWrites::ALL,
            };
            let (entry_point, targets) = match outputs {
                RasterOutputs::ColourAndDepth => {
                    ("fragment_colour_and_depth", vec![Some(colour), Some(depth)])
                }
                RasterOutputs::Colour => ("fragment_colour", vec![Some(colour)]),
                RasterOutputs::Depth => ("fragment_depth", vec![Some(depth)]),
            };
            device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                label: Some(entry_point),
                layout: Some(&pipeline_layout),
                vertex: wgpu::VertexState {
                    module: &raster_module,
                    entry_point: Some("vertex_main"),
                    compilation_options: Default::default(),
                    buffers: &[Some(wgpu::VertexBufferLayout {
                        array_stride: size_of::<GpuVertex>() as u64,
                        step_mode: wgpu::VertexStepMode::Vertex,
                        attributes: &wgpu::vertex_attr_array![
                            0 => Float32x3, 1 => Uint32, 2 => Float32x2
                        ],
                    })],
                },
                primitive: wgpu::PrimitiveState {
                    topology: wgpu::PrimitiveTopology::TriangleList,
                    cull_mode: None,
                    ..Default::default()
                },
                depth_stencil: Some(wgpu::DepthStencilState {
                    format: DEPTH_TEST_FORMAT,
                    depth_write_enabled: Some(true),
                    depth_compare: Some(wgpu::CompareFunction::Greater),
                    stencil: Default::default(),
                    bias: Default::default(),
                }),
                multisample: Default::default(),
                fragment: Some(wgpu::FragmentState {
                    module: &raster_module,
                    entry_point: Some(entry_point),
                    compilation_options: Default::default(),
                    targets: &targets,
                }),
                multiview_mask: None,
                cache: None,
            })
        };
        let pack = |entry_point: &str| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry_point),
                layout: None,
                module: &pack_module,
                entry_point: Some(entry_point),
                compilation_options: Default::default(),
                cache: None,
            })
        };
        Self {
            colour_and_depth: raster(RasterOutputs::ColourAndDepth),
            colour: raster(RasterOutputs::Colour),
            depth: raster(RasterOutputs::Depth),
            raster_layout,
            pack_rgb: pack("pack_rgb"),
            pack_depth: pack("pack_depth"),
        }
    }

    /// The raster pipeline writing `outputs`.
    pub fn raster(&self, outputs: RasterOutputs) -> &wgpu::RenderPipeline {
        match outputs {
            RasterOutputs::ColourAndDepth => &self.colour_and_depth,
            RasterOutputs::Colour => &self.colour,
            RasterOutputs::Depth => &self.depth,
        }
    }
}
