use vxn_components::SUB_VIEW_COUNT;

use super::render_config::RenderConfig;

/// The observations of every agent in one step, in two contiguous arrays the policy side can
/// wrap as tensors without copying or per-agent allocation:
///
/// - `rgb`: `u8`, shape `[agents, 12, H, W, 3]`, sRGB, row 0 at the top, sub-view `k` looking
///   `k · 30°` left of the heading;
/// - `depth`: `f32`, shape `[agents, 12, Hd, Wd]`, metres along each sub-view's optical axis,
///   clamped to the configured `depth_max` (which pixels that see nothing also read).
///
/// Agent `a` is the `a`-th camera given to the renderer. A modality that is off has an empty
/// array and zero resolution. The arrays are reused from step to step and only resized when the
/// agent count or the configuration changes.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PanoramaBuffers {
    agents: usize,
    rgb_resolution: usize,
    depth_resolution: usize,
    rgb: Vec<u8>,
    depth: Vec<f32>,
}

impl PanoramaBuffers {
    /// Empty buffers for no agents; the renderer sizes them.
    pub fn new() -> Self {
        Self::default()
    }

    /// Sizes the buffers for `agents` agents under `config`, reallocating only when the shape
    /// changes.
    pub fn prepare(&mut self, agents: usize, config: &RenderConfig) {
        self.agents = agents;
        self.rgb_resolution = if config.rgb {
            config.rgb_resolution as usize
        } else {
            0
        };
        self.depth_resolution = if config.depth {
            config.depth_resolution as usize
        } else {
            0
        };
        let rgb_len = agents * SUB_VIEW_COUNT * self.rgb_view_len();
        let depth_len = agents * SUB_VIEW_COUNT * self.depth_view_len();
        if self.rgb.len() != rgb_len {
            self.rgb.resize(rgb_len, 0);
        }
        if self.depth.len() != depth_len {
            self.depth.resize(depth_len, 0.0);
        }
    }

    /// How many agents the buffers hold.
    pub fn agent_count(&self) -> usize {
        self.agents
    }

    /// Width and height of the RGB sub-views, 0 when RGB is off.
    pub fn rgb_resolution(&self) -> usize {
        self.rgb_resolution
    }

    /// Width and height of the depth sub-views, 0 when depth is off.
    pub fn depth_resolution(&self) -> usize {
        self.depth_resolution
    }

    /// The RGB array's shape: `[agents, 12, H, W, 3]`.
    pub fn rgb_shape(&self) -> [usize; 5] {
        let resolution = self.rgb_resolution;
        [self.agents, SUB_VIEW_COUNT, resolution, resolution, 3]
    }

    /// The depth array's shape: `[agents, 12, Hd, Wd]`.
    pub fn depth_shape(&self) -> [usize; 4] {
        let resolution = self.depth_resolution;
        [self.agents, SUB_VIEW_COUNT, resolution, resolution]
    }

    /// All RGB observations, laid out as [`PanoramaBuffers::rgb_shape`] (row-major).
    pub fn rgb(&self) -> &[u8] {
        &self.rgb
    }

    /// All depth observations, laid out as [`PanoramaBuffers::depth_shape`] (row-major).
    pub fn depth(&self) -> &[f32] {
        &self.depth
    }

    /// One agent's RGB sub-view, `[H, W, 3]`.
    pub fn rgb_view(&self, agent: usize, sub_view: usize) -> &[u8] {
        let length = self.rgb_view_len();
        let start = (agent * SUB_VIEW_COUNT + sub_view) * length;
        &self.rgb[start..start + length]
    }

    /// One agent's depth sub-view, `[Hd, Wd]`.
    pub fn depth_view(&self, agent: usize, sub_view: usize) -> &[f32] {
        let length = self.depth_view_len();
        let start = (agent * SUB_VIEW_COUNT + sub_view) * length;
        &self.depth[start..start + length]
    }

    /// Bytes of one RGB sub-view.
    pub(crate) fn rgb_view_len(&self) -> usize {
        self.rgb_resolution * self.rgb_resolution * 3
    }

    /// Values of one depth sub-view.
    pub(crate) fn depth_view_len(&self) -> usize {
        self.depth_resolution * self.depth_resolution
    }

    /// Copies agent `from`'s panorama in `source` (of the same shape) into this buffer's agent
    /// `to`.
    pub(crate) fn copy_agent(&mut self, to: usize, source: &PanoramaBuffers, from: usize) {
        let rgb_row = SUB_VIEW_COUNT * self.rgb_view_len();
        let depth_row = SUB_VIEW_COUNT * self.depth_view_len();
        self.rgb[to * rgb_row..][..rgb_row]
            .copy_from_slice(&source.rgb[from * rgb_row..][..rgb_row]);
        self.depth[to * depth_row..][..depth_row]
            .copy_from_slice(&source.depth[from * depth_row..][..depth_row]);
    }

    /// Both arrays, mutably, for the renderer.
    pub(crate) fn arrays_mut(&mut self) -> (&mut [u8], &mut [f32]) {
        (&mut self.rgb, &mut self.depth)
    }
}

/// One rendered sub-view: an RGB image `[H, W, 3]` and a depth image `[Hd, Wd]`, laid out as one
/// sub-view of [`PanoramaBuffers`]. A modality that is off is empty with zero resolution.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ViewImage {
    pub rgb_resolution: usize,
    pub depth_resolution: usize,
    pub rgb: Vec<u8>,
    pub depth: Vec<f32>,
}

impl ViewImage {
    /// A zeroed sub-view sized for `config`, for a renderer to fill.
    pub(crate) fn blank(config: &RenderConfig) -> Self {
        let rgb_resolution = if config.rgb {
            config.rgb_resolution as usize
        } else {
            0
        };
        let depth_resolution = if config.depth {
            config.depth_resolution as usize
        } else {
            0
        };
        Self {
            rgb_resolution,
            depth_resolution,
            rgb: vec![0; rgb_resolution * rgb_resolution * 3],
            depth: vec![0.0; depth_resolution * depth_resolution],
        }
    }
}
