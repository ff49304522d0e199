use glam::Vec3;
use vxn_components::Scene;

use super::surface_shader::SurfaceShader;
use crate::triangle_bvh::TriangleBvh;

/// What a ray hit: the triangle (its index in the scene's mesh) and the ray parameter `t` of the
/// hit point `origin + t · direction` (the distance when the direction is a unit vector).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RayHit {
    pub triangle: u32,
    pub distance: f32,
}

/// One scene prepared for the CPU renderer, built once per scene: a four-wide bounding-volume
/// hierarchy of its triangles and the shading data of every triangle.
#[derive(Clone, Debug)]
pub struct SceneRaycaster {
    pub(crate) bvh: TriangleBvh,
    pub(crate) shader: SurfaceShader,
}

impl SceneRaycaster {
    /// Builds the hierarchy and shading data of `scene`'s mesh.
    ///
    /// # Panics
    /// If the mesh has 2²⁷ triangles or more.
    pub fn new(scene: &Scene) -> Self {
        let bvh = TriangleBvh::build(&scene.mesh);
        let shader = SurfaceShader::new(scene, &bvh.mesh_indices);
        Self { bvh, shader }
    }

    /// Bytes of memory the raycaster holds.
    pub fn memory_bytes(&self) -> usize {
        self.bvh.memory_bytes() + self.shader.memory_bytes()
    }

    /// Triangles in the scene's mesh.
    pub fn triangle_count(&self) -> usize {
        self.bvh.triangles.len()
    }

    /// Nodes (four children each) in the hierarchy.
    pub fn node_count(&self) -> usize {
        self.bvh.nodes.len()
    }

    /// The nearest hit of the ray `origin + t · direction` with `1e-3 < t < max_distance`,
    /// either side of a triangle.
    pub fn cast_ray(&self, origin: Vec3, direction: Vec3, max_distance: f32) -> Option<RayHit> {
        self.bvh
            .cast_ray(origin, direction, max_distance)
            .map(|(triangle, distance)| RayHit {
                triangle: self.bvh.mesh_indices[triangle as usize],
                distance,
            })
    }
}
