use serde::{Deserialize, Serialize};
use vxn_components::{ConfigChecks, ConfigError};

/// The largest resolution (pixels per side) a sub-view may have.
pub const MAX_RESOLUTION: u32 = 4096;

/// Which renderer produces the observations.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RenderBackend {
    /// Ray casting against a bounding-volume hierarchy on the CPU, batched over agents.
    #[default]
    Cpu,
    /// Batched rasterisation on a GPU through wgpu ([`super::WgpuRenderer`]), the same images up
    /// to rasterisation at triangle edges; needs a GPU or Vulkan adapter (Mesa's lavapipe serves
    /// without a GPU). [`super::ObservationRenderer::new`] opens it.
    Wgpu,
}

/// Seeded Gaussian noise added to the rendered images, as a simple model of a real sensor.
/// Every sub-view of every agent at every step draws its own noise from `seed`, the step, the
/// agent and the sub-view, so noise is reproducible and independent of thread count.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorNoise {
    /// Seed of the noise streams.
    pub seed: u64,
    /// Standard deviation of the noise added to each RGB channel, in 8-bit levels (0–255 scale);
    /// default 3.
    pub rgb_stddev: f32,
    /// Standard deviation of the noise added to each depth pixel, metres; default 0.01. Noisy
    /// depth stays within [0, `depth_max`].
    pub depth_stddev: f32,
}

impl SensorNoise {
    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        for (key, value) in [
            ("rgb_stddev", self.rgb_stddev),
            ("depth_stddev", self.depth_stddev),
        ] {
            if !(value.is_finite() && value >= 0.0) {
                checks.fail(
                    key,
                    format!("expected a non-negative standard deviation, found {value}"),
                );
            }
        }
        checks.finish()
    }
}

impl Default for SensorNoise {
    fn default() -> Self {
        Self {
            seed: 0,
            rgb_stddev: 3.0,
            depth_stddev: 0.01,
        }
    }
}

/// Settings of the panoramic RGB-D sensor: what is rendered, at what resolution, with which
/// camera and by which backend. Every sub-view is a square pinhole image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RenderConfig {
    /// The renderer; default `cpu`.
    pub backend: RenderBackend,
    /// Whether RGB images are rendered; default true.
    pub rgb: bool,
    /// Whether depth images are rendered; default true.
    pub depth: bool,
    /// Width and height of each RGB sub-view, pixels, in [1, [`MAX_RESOLUTION`]]; default 64
    /// (the paper uses 224, see [`RenderConfig::paper`]).
    pub rgb_resolution: u32,
    /// Width and height of each depth sub-view, pixels, in [1, [`MAX_RESOLUTION`]]; default 64
    /// (the paper uses 256).
    pub depth_resolution: u32,
    /// Horizontal (and, images being square, vertical) field of view of each sub-view, degrees,
    /// in (0, 180); default 90.
    pub horizontal_fov_degrees: f32,
    /// Depth is clamped to this, metres, and pixels that see nothing read it; positive;
    /// default 10.
    pub depth_max: f32,
    /// Whether each room has a light in the middle of its ceiling whose brightness falls off
    /// with distance; default true. Off, only the ambient and directional lights shine.
    pub ceiling_lights: bool,
    /// Sensor noise; default none, so images are exact and deterministic.
    pub noise: Option<SensorNoise>,
}

impl Default for RenderConfig {
    fn default() -> Self {
        Self {
            backend: RenderBackend::Cpu,
            rgb: true,
            depth: true,
            rgb_resolution: 64,
            depth_resolution: 64,
            horizontal_fov_degrees: 90.0,
            depth_max: 10.0,
            ceiling_lights: true,
            noise: None,
        }
    }
}

impl RenderConfig {
    /// The sensor of the paper's released configuration: RGB 224², depth 256², 90° sub-views,
    /// depth clamped at 10 m.
    pub fn paper() -> Self {
        Self {
            rgb_resolution: 224,
            depth_resolution: 256,
            ..Self::default()
        }
    }

    /// Checks value ranges; on failure gives the key (relative to the table) and what was
    /// expected.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut checks = ConfigChecks::default();
        for (key, resolution) in [
            ("rgb_resolution", self.rgb_resolution),
            ("depth_resolution", self.depth_resolution),
        ] {
            if !(1..=MAX_RESOLUTION).contains(&resolution) {
                checks.fail(
                    key,
                    format!(
                        "expected a resolution from 1 to {MAX_RESOLUTION} pixels, found {resolution}"
                    ),
                );
            }
        }
        let fov = self.horizontal_fov_degrees;
        if !(fov.is_finite() && fov > 0.0 && fov < 180.0) {
            checks.fail(
                "horizontal_fov_degrees",
                format!("expected a field of view above 0 and below 180 degrees, found {fov}"),
            );
        }
        if !(self.depth_max.is_finite() && self.depth_max > 0.0) {
            checks.fail(
                "depth_max",
                format!(
                    "expected a positive distance in metres, found {}",
                    self.depth_max
                ),
            );
        }
        if let Some(noise) = &self.noise {
            checks.nested("noise", noise.validate());
        }
        checks.finish()
    }

    /// Whether RGB and depth are both on at the same resolution, so one ray per pixel serves
    /// both.
    pub(crate) fn shares_rays(&self) -> bool {
        self.rgb && self.depth && self.rgb_resolution == self.depth_resolution
    }

    /// The rays cast to render one sub-view: one per pixel of each enabled modality, shared
    /// when the resolutions match.
    pub fn rays_per_view(&self) -> u64 {
        let rgb = u64::from(self.rgb_resolution).pow(2);
        let depth = u64::from(self.depth_resolution).pow(2);
        if self.shares_rays() {
            rgb
        } else {
            u64::from(self.rgb) * rgb + u64::from(self.depth) * depth
        }
    }

    /// Half the field of view's tangent: the image plane at unit distance spans ± this.
    pub(crate) fn tan_half_fov(&self) -> f32 {
        (0.5 * self.horizontal_fov_degrees.to_radians()).tan()
    }
}
