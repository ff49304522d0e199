//! Panoramic RGB-D observations: every agent's 12 sub-views, RGB and depth, ray cast in batches on
//! the CPU against a bounding-volume hierarchy of the scene's triangles, or rasterised in one
//! batch by wgpu (see Backends below).
//!
//! # Conventions
//!
//! - **Camera.** Each sub-view is a square pinhole image with horizontal (= vertical) field of
//!   view `f`, no roll or pitch, at the camera position (the agent's floor position raised by its
//!   camera height). Sub-view `k` looks `k · 30°` to the left of the heading; yaw 0 faces −z.
//!   Row 0 is the top. The ray of pixel `(row, column)` of an `N × N` image goes through the
//!   pixel's centre: direction `forward + x · right + y · up` with
//!   `x = tan(f/2) · ((2·column + 1)/N − 1)` and `y = tan(f/2) · (1 − (2·row + 1)/N)`.
//! - **Depth** is the distance along the sub-view's optical axis (the perpendicular-plane
//!   z-depth of a depth camera), not the length of the ray: a wall perpendicular to the axis at
//!   distance `d` reads `d` in every pixel. It is clamped to `depth_max`, which pixels that see
//!   nothing also read. Surfaces nearer than 1 mm are not seen.
//! - **RGB** is 8-bit sRGB, encoded from linear shading: the material's albedo times its pattern
//!   (stripes or checkerboard, evaluated in world coordinates on the hit surface: x–z on floors
//!   and ceilings, the horizontal axis and y on walls; or a texture's colour, decoded from sRGB,
//!   at the hit's texture coordinates interpolated from the triangle's corners, wrapped into
//!   [0, 1) and sampled at the nearest texel, glTF's `REPEAT` and `NEAREST`; a missing texture,
//!   one whose texel count does not match its size, or a mesh without texture coordinates
//!   shades as solid), times an ambient light plus one Lambertian directional light on the side
//!   of the triangle the camera sees, optionally times the falloff of the ceiling light of the
//!   room the surface faces. Pixels that see nothing are
//!   black. Nothing is random unless sensor noise is configured, and then it is seeded per step,
//!   agent and sub-view.
//! - **Buffers**: see [`PanoramaBuffers`].
//!
//! # How the CPU backend is fast
//!
//! A [`SceneRaycaster`] holds a bounding-volume hierarchy built by the binned surface-area
//! heuristic and flattened into four-wide nodes (child boxes stored axis by axis). Every
//! sub-view's rays share an origin, so they are traced in 8 × 8 tiles: one front-to-back
//! traversal per tile culls boxes against the tile's pyramid of rays and its farthest hit so far,
//! and each leaf triangle is tested against all 64 rays as three edge functions affine in the
//! image plane, in a loop the compiler vectorises. Sub-views are rendered in parallel with rayon;
//! on x86-64 CPUs with AVX2 the per-view code runs in a build for AVX2, which rounds exactly like
//! the portable one, so images do not depend on the CPU or the thread count.
//!
//! # Use
//!
//! Build a [`SceneRaycaster`] once per scene, then call [`render_panoramas`] every step with one
//! [`PanoramaCamera`] per agent and reuse the same [`PanoramaBuffers`]; [`render_view`] renders
//! one sub-view alone (goal images), and [`panorama_strip`] makes a picture of a panorama.
//!
//! # Backends
//!
//! [`RenderConfig::backend`] picks the renderer; [`ObservationRenderer`] holds the chosen one
//! with its scenes prepared. `cpu` is the ray caster above. `wgpu` is [`WgpuRenderer`], a batched
//! rasteriser on a GPU (or Mesa's lavapipe) following the same conventions and shading model
//! (textures in one storage buffer of packed texels, texture coordinates per vertex):
//! all sub-views of all agents are tiles of atlas textures rendered in one submission and read
//! back into the same [`PanoramaBuffers`]. Without a GPU or Vulkan adapter it fails with a
//! [`RenderError`] that suggests `backend = "cpu"`, as it does when the scenes' textures exceed
//! the adapter's largest storage buffer binding.

mod camera;
mod observation_renderer;
mod panorama_buffers;
mod panorama_renderer;
mod panorama_strip;
mod plugin;
mod render_config;
mod render_error;
mod scene_raycaster;
mod sensor_noise;
mod surface_shader;
#[cfg(test)]
mod tests;
mod view_caster;
mod wgpu_batch;
mod wgpu_pipelines;
mod wgpu_renderer;
mod wgpu_scenes;
#[cfg(test)]
mod wgpu_tests;

pub use camera::PanoramaCamera;
pub use observation_renderer::ObservationRenderer;
pub use panorama_buffers::{PanoramaBuffers, ViewImage};
pub use panorama_renderer::{RenderStats, render_agent_panoramas, render_panoramas, render_view};
pub use panorama_strip::{colour_map, panorama_strip};
pub use plugin::{
    EndedVisualObservations, RenderPlugin, RenderSystems, RenderWorld, VisualObservations,
    render_ended_observations, render_observations,
};
pub use render_config::{MAX_RESOLUTION, RenderBackend, RenderConfig, SensorNoise};
pub use render_error::RenderError;
pub use scene_raycaster::{RayHit, SceneRaycaster};
pub use wgpu_renderer::{WgpuRenderer, WgpuStats};
