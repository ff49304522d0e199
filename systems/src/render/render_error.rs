/// Why a renderer could not be created or could not render.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// No GPU (or software Vulkan) adapter could be opened for the wgpu backend.
    #[error(
        "the wgpu renderer found no GPU or Vulkan adapter ({details}); install a GPU driver or \
         Mesa's software Vulkan driver lavapipe (Debian: mesa-vulkan-drivers libvulkan1), or set \
         backend = \"cpu\" in the sensor settings"
    )]
    NoAdapter {
        /// What wgpu reported.
        details: String,
    },
    /// The adapter was found but refused to open a device.
    #[error("the wgpu renderer could not open a device on adapter {adapter}: {details}")]
    DeviceRequest {
        /// The adapter's name.
        adapter: String,
        /// What wgpu reported.
        details: String,
    },
    /// A sub-view is larger than the adapter's largest texture.
    #[error(
        "sub-views of {resolution} pixels exceed the largest texture of adapter {adapter} \
         ({limit} pixels); lower the resolution or set backend = \"cpu\""
    )]
    ResolutionTooLarge {
        /// The requested width and height of a sub-view, pixels.
        resolution: u32,
        /// The largest the adapter allows, pixels.
        limit: u32,
        /// The adapter's name.
        adapter: String,
    },
    /// The textures of the scenes to load do not fit in one storage buffer of the adapter.
    #[error(
        "the scenes' textures take {bytes} bytes as the wgpu renderer stores them (4 per texel), \
         more than the {limit} bytes adapter {adapter} binds in one storage buffer; use smaller \
         textures or fewer scenes, or set backend = \"cpu\""
    )]
    TexturesTooLarge {
        /// Bytes the texels of all scenes take.
        bytes: u64,
        /// The most the adapter allows, bytes.
        limit: u64,
        /// The adapter's name.
        adapter: String,
    },
    /// The GPU ran out of memory or failed while rendering or reading back a batch.
    #[error("the wgpu renderer failed on adapter {adapter}: {details}")]
    Gpu {
        /// The adapter's name.
        adapter: String,
        /// What wgpu reported.
        details: String,
    },
}
