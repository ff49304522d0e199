//! The ray-casting view of a scene: its triangles in a BVH, each with the acoustic properties of
//! its material.

use std::collections::HashMap;

use glam::Vec3;
use thiserror::Error;
use vxn_components::{Material, Scene, TriangleMesh};

use super::{BAND_COUNT, BandValues};
use crate::triangle_bvh::TriangleBvh;

/// Ray hits closer than this to a ray's origin are ignored, so that rays leaving a surface do not
/// hit it again, metres.
pub(crate) const SURFACE_EPSILON: f32 = 1e-4;

/// Why a scene cannot be simulated.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum AcousticsError {
    #[error("the mesh has {triangles} triangles but {labels} triangle labels")]
    LabelCount { triangles: usize, labels: usize },
    #[error("triangle {triangle} refers to vertex {vertex}, but the mesh has {vertices} vertices")]
    VertexOutOfRange {
        triangle: usize,
        vertex: u32,
        vertices: usize,
    },
    #[error("vertex {vertex} is not finite: {position}")]
    NonFiniteVertex { vertex: usize, position: Vec3 },
    #[error(
        "triangle {triangle} uses material {material}, but the scene has {materials} materials"
    )]
    UnknownMaterial {
        triangle: usize,
        material: u16,
        materials: usize,
    },
    #[error("material {name:?} has {property} {value}, expected a number from 0 to 1")]
    InvalidMaterial {
        name: String,
        property: &'static str,
        value: f32,
    },
}

/// A plane: the points `p` with `normal · p = offset`; `normal` is a unit vector pointing to the
/// plane's front side.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Plane {
    pub normal: Vec3,
    pub offset: f32,
}

impl Plane {
    /// How far `point` lies in front of the plane (negative behind it).
    pub fn signed_distance(&self, point: Vec3) -> f32 {
        self.normal.dot(point) - self.offset
    }

    /// The mirror image of `point` in the plane.
    pub fn mirror(&self, point: Vec3) -> Vec3 {
        point - 2.0 * self.signed_distance(point) * self.normal
    }
}

/// The acoustics of a triangle's material, and its plane.
#[derive(Clone, Debug)]
pub(crate) struct AcousticTriangle {
    /// Unit normal of the side the triangle's corners wind counter-clockwise on.
    pub normal: Vec3,
    /// Index of the triangle's plane in [`AcousticScene::plane`]; coplanar triangles facing the
    /// same way share it.
    pub plane: u32,
    /// Per band, the fraction of the incident energy the triangle reflects, `1 − α`.
    pub reflectance: BandValues,
    /// The fraction of the reflected energy scattered diffusely.
    pub scattering: f32,
}

/// Where a ray first met the mesh.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct RayHit {
    pub distance: f32,
    pub triangle: u32,
}

/// A scene's triangles in a bounding volume hierarchy for ray casts, each with the per-band
/// reflectance and the scattering of its material. Degenerate (zero-area) triangles are left out;
/// a scene without triangles is a free field.
pub struct AcousticScene {
    /// In the hierarchy's leaf order, so that a hit's index is the triangle's.
    triangles: Vec<AcousticTriangle>,
    planes: Vec<Plane>,
    bvh: TriangleBvh,
}

impl AcousticScene {
    /// The acoustic view of `scene`'s mesh and materials.
    pub fn from_scene(scene: &Scene) -> Result<Self, AcousticsError> {
        Self::from_mesh(&scene.mesh, &scene.materials)
    }

    /// The acoustic view of a labelled mesh whose labels index `materials`.
    pub fn from_mesh(mesh: &TriangleMesh, materials: &[Material]) -> Result<Self, AcousticsError> {
        if mesh.labels.len() != mesh.triangles.len() {
            return Err(AcousticsError::LabelCount {
                triangles: mesh.triangles.len(),
                labels: mesh.labels.len(),
            });
        }
        if let Some(vertex) = mesh.positions.iter().position(|p| !p.is_finite()) {
            return Err(AcousticsError::NonFiniteVertex {
                vertex,
                position: mesh.positions[vertex],
            });
        }
        for material in materials {
            let properties = material
                .absorption
                .iter()
                .map(|&value| ("absorption", value))
                .chain([("scattering", material.scattering)]);
            for (property, value) in properties {
                if !(0.0..=1.0).contains(&value) {
                    return Err(AcousticsError::InvalidMaterial {
                        name: material.name.clone(),
                        property,
                        value,
                    });
                }
            }
        }

        let mut triangles = Vec::with_capacity(mesh.triangles.len());
        let mut corners = Vec::with_capacity(mesh.triangles.len());
        let mut planes = Vec::new();
        let mut plane_ids = HashMap::new();
        for (index, (vertices, label)) in mesh.triangles.iter().zip(&mesh.labels).enumerate() {
            if let Some(&vertex) = vertices
                .iter()
                .find(|&&vertex| vertex as usize >= mesh.positions.len())
            {
                return Err(AcousticsError::VertexOutOfRange {
                    triangle: index,
                    vertex,
                    vertices: mesh.positions.len(),
                });
            }
            let material =
                materials
                    .get(label.material as usize)
                    .ok_or(AcousticsError::UnknownMaterial {
                        triangle: index,
                        material: label.material,
                        materials: materials.len(),
                    })?;
            let [a, b, c] = mesh.triangle(index);
            let Some(normal) = (b - a).cross(c - a).try_normalize() else {
                continue;
            };
            let offset = normal.dot(a);
            // Coplanar triangles share a plane; the key rounds the plane to a tenth of a
            // millimetre (two triangles that round differently only get separate images).
            let key = (normal * 1e4)
                .round()
                .as_ivec3()
                .extend((offset * 1e4).round() as i32);
            let plane = *plane_ids.entry(key).or_insert_with(|| {
                planes.push(Plane { normal, offset });
                planes.len() as u32 - 1
            });
            let mut reflectance = [0.0; BAND_COUNT];
            for (value, absorption) in reflectance.iter_mut().zip(material.absorption) {
                *value = 1.0 - absorption;
            }
            corners.push([a, b, c]);
            triangles.push(AcousticTriangle {
                normal,
                plane,
                reflectance,
                scattering: material.scattering,
            });
        }
        let bvh = TriangleBvh::from_triangles(corners);
        let triangles = bvh
            .mesh_indices
            .iter()
            .map(|&index| triangles[index as usize].clone())
            .collect();
        Ok(Self {
            triangles,
            planes,
            bvh,
        })
    }

    /// The number of (non-degenerate) triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The number of distinct planes the triangles lie in.
    pub fn plane_count(&self) -> usize {
        self.planes.len()
    }

    /// Whether the segment from `from` to `to` crosses no triangle (hits within
    /// [`SURFACE_EPSILON`] of either end do not count, so points on surfaces see each other).
    pub fn is_unobstructed(&self, from: Vec3, to: Vec3) -> bool {
        let offset = to - from;
        let length = offset.length();
        if length <= 2.0 * SURFACE_EPSILON {
            return true;
        }
        self.triangles.is_empty()
            || !self.bvh.hits_any(
                from,
                offset / length,
                SURFACE_EPSILON..length - SURFACE_EPSILON,
            )
    }

    /// The first triangle a ray from `origin` along the unit vector `direction` crosses, from
    /// either side, between [`SURFACE_EPSILON`] and `max_distance`.
    pub(crate) fn cast_ray(
        &self,
        origin: Vec3,
        direction: Vec3,
        max_distance: f32,
    ) -> Option<RayHit> {
        self.cast_ray_leaving(origin, direction, max_distance, None)
    }

    /// The first triangle, not in plane `leaving` (the one a reflected ray leaves from, if
    /// any), that a ray from `origin` along the unit vector `direction` crosses, from either
    /// side, closer than `max_distance` (and, without a plane to leave, farther than
    /// [`SURFACE_EPSILON`]). With a plane to leave, hits at any distance count, so that a ray
    /// reflected next to a corner cannot slip through the other wall.
    pub(crate) fn cast_ray_leaving(
        &self,
        origin: Vec3,
        direction: Vec3,
        max_distance: f32,
        leaving: Option<u32>,
    ) -> Option<RayHit> {
        if self.triangles.is_empty() {
            return None;
        }
        let nearest = if leaving.is_some() {
            0.0
        } else {
            SURFACE_EPSILON
        };
        self.bvh
            .first_hit(origin, direction, nearest..max_distance, |triangle| {
                leaving == Some(self.triangles[triangle as usize].plane)
            })
            .map(|(triangle, distance)| RayHit { distance, triangle })
    }

    /// Triangle `index` of [`Self::cast_ray`]'s hits.
    pub(crate) fn triangle(&self, index: u32) -> &AcousticTriangle {
        &self.triangles[index as usize]
    }

    /// Plane `index` of [`AcousticTriangle::plane`].
    pub(crate) fn plane(&self, index: u32) -> &Plane {
        &self.planes[index as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::acoustics::test_rooms::{RoomBuilder, uniform_material};

    #[test]
    fn shoebox_has_six_planes_and_rays_hit_the_right_wall() {
        let scene = RoomBuilder::shoebox(Vec3::new(5.0, 3.0, 4.0), 0.25, 0.0);
        let acoustic = AcousticScene::from_scene(&scene).unwrap();
        assert_eq!(acoustic.triangle_count(), 12);
        assert_eq!(acoustic.plane_count(), 6);
        let centre = Vec3::new(2.5, 1.5, 2.0);
        let hit = acoustic.cast_ray(centre, Vec3::X, 100.0).unwrap();
        assert!((hit.distance - 2.5).abs() < 1e-5);
        let triangle = acoustic.triangle(hit.triangle);
        // The wall at x = 5 faces into the room.
        assert_eq!(triangle.normal, Vec3::NEG_X);
        assert_eq!(triangle.reflectance, [0.75; BAND_COUNT]);
        let plane = acoustic.plane(triangle.plane);
        assert!((plane.signed_distance(centre) - 2.5).abs() < 1e-5);
        assert!((plane.mirror(centre) - Vec3::new(7.5, 1.5, 2.0)).length() < 1e-5);
        // Through the shared diagonal of the floor's two triangles.
        let down = acoustic.cast_ray(centre, Vec3::NEG_Y, 100.0).unwrap();
        assert!((down.distance - 1.5).abs() < 1e-5);
        assert!(acoustic.is_unobstructed(centre, Vec3::new(4.0, 2.0, 1.0)));
        assert!(!acoustic.is_unobstructed(centre, Vec3::new(6.0, 1.5, 2.0)));
    }

    #[test]
    fn malformed_meshes_and_materials_are_errors() {
        let mut scene = RoomBuilder::shoebox(Vec3::splat(3.0), 0.25, 0.0);
        scene.mesh.labels.pop();
        assert!(matches!(
            AcousticScene::from_scene(&scene),
            Err(AcousticsError::LabelCount { .. })
        ));
        let mut scene = RoomBuilder::shoebox(Vec3::splat(3.0), 0.25, 0.0);
        scene.mesh.triangles[3][1] = 1000;
        assert!(matches!(
            AcousticScene::from_scene(&scene),
            Err(AcousticsError::VertexOutOfRange { triangle: 3, .. })
        ));
        let mut scene = RoomBuilder::shoebox(Vec3::splat(3.0), 0.25, 0.0);
        scene.mesh.labels[0].material = 7;
        assert!(matches!(
            AcousticScene::from_scene(&scene),
            Err(AcousticsError::UnknownMaterial { material: 7, .. })
        ));
        let mut scene = RoomBuilder::shoebox(Vec3::splat(3.0), 0.25, 0.0);
        scene.materials[0] = uniform_material(1.5, 0.0);
        assert!(matches!(
            AcousticScene::from_scene(&scene),
            Err(AcousticsError::InvalidMaterial { .. })
        ));
    }

    #[test]
    fn a_scene_without_triangles_is_a_free_field() {
        let scene = RoomBuilder::default().finish();
        let acoustic = AcousticScene::from_scene(&scene).unwrap();
        assert_eq!(acoustic.triangle_count(), 0);
        assert!(acoustic.cast_ray(Vec3::ZERO, Vec3::X, 1e6).is_none());
        assert!(acoustic.is_unobstructed(Vec3::ZERO, Vec3::splat(10.0)));
    }
}
