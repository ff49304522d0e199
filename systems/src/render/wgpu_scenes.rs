use std::ops::Range;

use bytemuck::{Pod, Zeroable};
use glam::Vec3;
use rayon::prelude::*;
use vxn_components::Scene;
use wgpu::util::DeviceExt;

use super::camera::ViewCamera;
use super::render_error::RenderError;
use super::surface_shader::{SurfacePattern, SurfaceShader, TriangleSurface};

/// One corner of a triangle in the GPU's vertex buffer: its position, the triangle's index in
/// the surface buffer and the corner's texture coordinates ((0, 0) in meshes without any).
/// Triangles are unindexed, three consecutive vertices each.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub(super) struct GpuVertex {
    pub position: [f32; 3],
    pub triangle: u32,
    pub texture_coordinates: [f32; 2],
}

/// Where one texture's texels start in the texel buffer and its size, as the raster shader's
/// `TextureRecord` reads it.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuTexture {
    offset: u32,
    width: u32,
    height: u32,
}

/// The shading data of one triangle as the raster shader's `Surface` reads it (80 bytes, the
/// WGSL storage layout of that struct).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
struct GpuSurface {
    normal: [f32; 3],
    plane_offset: f32,
    albedo: [f32; 3],
    light_front: f32,
    room_light: [f32; 3],
    light_back: f32,
    /// 0: solid, 1: stripes, 2: checkerboard, 3: texture.
    pattern: u32,
    first_axis: u32,
    second_axis: u32,
    has_room_light: u32,
    inverse_period: f32,
    dark: f32,
    /// The index of the texture in the texture records (textured surfaces only).
    texture: u32,
    padding: f32,
}

impl GpuSurface {
    /// The GPU form of `surface`, one of `shader`'s; the scene's textures start at record
    /// `first_texture`.
    fn new(surface: &TriangleSurface, shader: &SurfaceShader, first_texture: u32) -> Self {
        let (pattern, inverse_period, dark, texture) = match surface.pattern {
            SurfacePattern::Solid => (0, 0.0, 1.0, 0),
            SurfacePattern::Stripes {
                inverse_period,
                dark,
            } => (1, inverse_period, dark, 0),
            SurfacePattern::Checker {
                inverse_period,
                dark,
            } => (2, inverse_period, dark, 0),
            SurfacePattern::Texture { mapping } => {
                let texture = shader.texture_mappings[mapping as usize].texture;
                (3, 0.0, 1.0, first_texture + u32::from(texture))
            }
        };
        Self {
            normal: surface.normal.to_array(),
            plane_offset: surface.plane_offset,
            albedo: surface.albedo.to_array(),
            light_front: surface.light_front,
            room_light: surface.room_light.unwrap_or_default().to_array(),
            light_back: surface.light_back,
            pattern,
            first_axis: surface.pattern_axes[0] as u32,
            second_axis: surface.pattern_axes[1] as u32,
            has_room_light: u32::from(surface.room_light.is_some()),
            inverse_period,
            dark,
            texture,
            padding: 0.0,
        }
    }
}

/// Triangles are grouped into clusters by the square cell of this side, metres, that their
/// centroid falls in on the floor plane; each view draws only the clusters its frustum reaches.
const CLUSTER_CELL_SIZE: f32 = 1.0;

/// A run of consecutive triangles of one scene in the vertex buffer and the box around them.
#[derive(Clone, Debug, PartialEq)]
struct Cluster {
    vertices: Range<u32>,
    min: Vec3,
    max: Vec3,
}

/// The triangles of every scene on the GPU, uploaded once: all scenes' vertices in one buffer
/// (each scene's triangles sorted into clusters), all their triangles' shading data in
/// another, and all their textures: every texel (packed `r | g << 8 | b << 16`) in one buffer,
/// and where each texture starts in it and its size in another.
#[derive(Debug)]
pub(super) struct GpuScenes {
    pub vertices: wgpu::Buffer,
    pub surfaces: wgpu::Buffer,
    pub textures: wgpu::Buffer,
    pub texels: wgpu::Buffer,
    /// The clusters of scene `s`, in vertex buffer order.
    clusters: Vec<Vec<Cluster>>,
}

impl GpuScenes {
    /// Uploads the triangles and textures of `scenes` (scene `s` becomes scene id `s`), shaded
    /// as the CPU renderer shades them. Fails when the texels of all scenes together take more
    /// than `max_texel_bytes` (the adapter's largest storage buffer binding, named `adapter`).
    ///
    /// # Panics
    /// If the scenes have 2³² / 3 triangles or more together.
    pub fn upload(
        device: &wgpu::Device,
        scenes: &[Scene],
        max_texel_bytes: u64,
        adapter: &str,
    ) -> Result<Self, RenderError> {
        let texel_bytes: u64 = scenes
            .iter()
            .flat_map(|scene| scene.textures.iter())
            .map(|texture| texture.texels.len() as u64 * size_of::<u32>() as u64)
            .sum();
        if texel_bytes > max_texel_bytes {
            return Err(RenderError::TexturesTooLarge {
                bytes: texel_bytes,
                limit: max_texel_bytes,
                adapter: adapter.to_owned(),
            });
        }
        let mut textures = Vec::new();
        let mut texels: Vec<u32> = Vec::new();
        let mut vertices = Vec::new();
        let mut surfaces = Vec::new();
        let mut clusters = Vec::with_capacity(scenes.len());
        for scene in scenes {
            let first_texture = textures.len() as u32;
            for texture in scene.textures.iter() {
                // The texel bytes fit in `max_texel_bytes`, which is below 2³² (see
                // `WgpuRenderer::new`), so offsets fit in 32 bits.
                textures.push(GpuTexture {
                    offset: texels.len() as u32,
                    width: texture.width,
                    height: texture.height,
                });
                texels.extend(texture.texels.iter().map(|&[red, green, blue]| {
                    u32::from(red) | u32::from(green) << 8 | u32::from(blue) << 16
                }));
            }
            let triangle_count = scene.mesh.triangles.len();
            let shader = SurfaceShader::new(scene, &(0..triangle_count as u32).collect::<Vec<_>>());
            let cells: Vec<(i32, i32)> = (0..triangle_count)
                .map(|triangle| {
                    let corners = scene.mesh.triangle(triangle);
                    let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
                    let cell = (centroid / CLUSTER_CELL_SIZE).floor();
                    (cell.z as i32, cell.x as i32)
                })
                .collect();
            let mut order: Vec<usize> = (0..triangle_count).collect();
            order.sort_by_key(|&triangle| cells[triangle]);
            let mut scene_clusters: Vec<Cluster> = Vec::new();
            for (position, &triangle) in order.iter().enumerate() {
                let index = u32::try_from(surfaces.len())
                    .ok()
                    .filter(|index| *index < u32::MAX / 3)
                    .expect("fewer than 2³² / 3 triangles in all scenes");
                let corners = scene.mesh.triangle(triangle);
                surfaces.push(GpuSurface::new(
                    &shader.surfaces[triangle],
                    &shader,
                    first_texture,
                ));
                let first_vertex = vertices.len() as u32;
                vertices.extend(scene.mesh.triangles[triangle].map(|vertex| {
                    GpuVertex {
                        position: scene.mesh.positions[vertex as usize].to_array(),
                        triangle: index,
                        texture_coordinates: scene
                            .mesh
                            .texture_coordinates
                            .get(vertex as usize)
                            .copied()
                            .unwrap_or_default()
                            .to_array(),
                    }
                }));
                let (min, max) = (
                    corners[0].min(corners[1]).min(corners[2]),
                    corners[0].max(corners[1]).max(corners[2]),
                );
                let same_cell = position > 0 && cells[order[position - 1]] == cells[triangle];
                match scene_clusters.last_mut() {
                    Some(cluster) if same_cell => {
                        cluster.vertices.end = first_vertex + 3;
                        cluster.min = cluster.min.min(min);
                        cluster.max = cluster.max.max(max);
                    }
                    _ => scene_clusters.push(Cluster {
                        vertices: first_vertex..first_vertex + 3,
                        min,
                        max,
                    }),
                }
            }
            clusters.push(scene_clusters);
        }
        // Buffers may not be empty: an unused vertex, surface and one-texel texture stand in
        // for none.
        if surfaces.is_empty() {
            surfaces.push(GpuSurface::zeroed());
            vertices.push(GpuVertex::zeroed());
        }
        if texels.is_empty() {
            texels.push(0);
            textures.push(GpuTexture {
                offset: 0,
                width: 1,
                height: 1,
            });
        }
        let buffer = |label, contents: &[u8], usage| {
            device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some(label),
                contents,
                usage,
            })
        };
        let storage = wgpu::BufferUsages::STORAGE;
        let vertices = buffer(
            "scene vertices",
            bytemuck::cast_slice(&vertices),
            wgpu::BufferUsages::VERTEX,
        );
        let surfaces = buffer("scene surfaces", bytemuck::cast_slice(&surfaces), storage);
        let textures = buffer("scene textures", bytemuck::cast_slice(&textures), storage);
        let texels = buffer("scene texels", bytemuck::cast_slice(&texels), storage);
        Ok(Self {
            vertices,
            surfaces,
            textures,
            texels,
            clusters,
        })
    }

    /// Scenes uploaded.
    pub fn scene_count(&self) -> usize {
        self.clusters.len()
    }

    /// Bytes of GPU memory the scenes take.
    pub fn memory_bytes(&self) -> u64 {
        self.vertices.size() + self.surfaces.size() + self.textures.size() + self.texels.size()
    }

    /// The vertex ranges each view must draw: the clusters of its scene whose boxes reach into
    /// its frustum (a view sees the image plane `± tan_half_fov` at unit depth, from `near` on),
    /// adjacent clusters merged into one range. Computed in parallel.
    pub fn cull(&self, views: &[(ViewCamera, u32)], near: f32) -> ViewDraws {
        let per_view: Vec<Vec<Range<u32>>> = views
            .par_iter()
            .map(|(view, scene)| {
                let planes = frustum_planes(view, near);
                let mut ranges: Vec<Range<u32>> = Vec::new();
                for cluster in &self.clusters[*scene as usize] {
                    let (low, high) = (cluster.min - view.origin, cluster.max - view.origin);
                    let reaches = planes.iter().all(|(normal, offset)| {
                        let farthest = (*normal * low).max(*normal * high);
                        farthest.x + farthest.y + farthest.z >= *offset
                    });
                    if !reaches {
                        continue;
                    }
                    match ranges.last_mut() {
                        Some(range) if range.end == cluster.vertices.start => {
                            range.end = cluster.vertices.end;
                        }
                        _ => ranges.push(cluster.vertices.clone()),
                    }
                }
                ranges
            })
            .collect();
        let mut draws = ViewDraws {
            ranges: Vec::with_capacity(per_view.iter().map(Vec::len).sum()),
            starts: Vec::with_capacity(views.len() + 1),
        };
        for ranges in per_view {
            draws.starts.push(draws.ranges.len());
            draws.ranges.extend(ranges);
        }
        draws.starts.push(draws.ranges.len());
        draws
    }
}

/// The half-spaces `normal · (point − origin) ≥ offset` whose intersection is a view's
/// frustum: the four sides through the image edges and the near plane.
fn frustum_planes(view: &ViewCamera, near: f32) -> [(Vec3, f32); 5] {
    let t = view.tan_half_fov;
    let (forward, right, up) = (view.forward, view.right, view.up);
    [
        (right + t * forward, 0.0),
        (t * forward - right, 0.0),
        (up + t * forward, 0.0),
        (t * forward - up, 0.0),
        (forward, near),
    ]
}

/// The vertex ranges to draw for every view of a batch.
#[derive(Debug)]
pub(super) struct ViewDraws {
    ranges: Vec<Range<u32>>,
    /// View `v` draws `ranges[starts[v]..starts[v + 1]]`.
    starts: Vec<usize>,
}

impl ViewDraws {
    /// The ranges view `view` draws.
    pub fn of_view(&self, view: usize) -> &[Range<u32>] {
        &self.ranges[self.starts[view]..self.starts[view + 1]]
    }

    /// Draw calls in all.
    pub fn draw_count(&self) -> usize {
        self.ranges.len()
    }

    /// Triangles drawn in all.
    pub fn triangle_count(&self) -> u64 {
        self.ranges
            .iter()
            .map(|range| u64::from(range.len() as u32 / 3))
            .sum()
    }
}
