use std::sync::{Arc, LazyLock};

use glam::{Vec2, Vec3};
use vxn_components::{Pattern, Scene, Texture, TextureId, nearest_room};

/// Ambient light: what a surface turned away from the directional light receives.
const AMBIENT_LIGHT: f32 = 0.45;
/// Strength of the directional light on a surface facing it.
const DIRECTIONAL_LIGHT: f32 = 0.55;
/// Direction toward the directional light: from above, a little from +x and +z, so that floors
/// are bright, ceilings dim and walls of different orientations differ.
const TOWARD_LIGHT: Vec3 = Vec3::new(0.35, 0.85, 0.4);
/// Brightness factor of a ceiling light far away.
pub(super) const ROOM_LIGHT_BASE: f32 = 0.55;
/// Extra brightness factor of a ceiling light right at it.
pub(super) const ROOM_LIGHT_PEAK: f32 = 0.65;
/// At this distance from its ceiling light a surface gets half the light's peak, metres.
pub(super) const ROOM_LIGHT_RADIUS: f32 = 3.0;
/// Ceiling lights hang this far below the ceiling, metres.
const ROOM_LIGHT_DROP: f32 = 0.05;
/// How far in front of a surface its room is looked up, metres.
const ROOM_PROBE_DISTANCE: f32 = 0.05;
/// Albedo of triangles whose label or material is missing.
const FALLBACK_ALBEDO: [f32; 3] = [0.5, 0.5, 0.5];
/// Entries of the sRGB encoding table over linear [0, 1].
const SRGB_TABLE_SIZE: usize = 4096;

/// The 8-bit sRGB encoding of linear intensities `i / (SRGB_TABLE_SIZE − 1)`.
static SRGB_TABLE: LazyLock<[u8; SRGB_TABLE_SIZE]> = LazyLock::new(|| {
    std::array::from_fn(|index| {
        let linear = index as f64 / (SRGB_TABLE_SIZE - 1) as f64;
        let encoded = if linear <= 0.003_130_8 {
            12.92 * linear
        } else {
            1.055 * linear.powf(1.0 / 2.4) - 0.055
        };
        (encoded * 255.0).round() as u8
    })
});

/// The linear intensity of every 8-bit sRGB level, by the sRGB decoding function (IEC 61966-2-1).
static SRGB_DECODING_TABLE: LazyLock<[f32; 256]> = LazyLock::new(|| {
    std::array::from_fn(|level| {
        let encoded = level as f64 / 255.0;
        let linear = if encoded <= 0.040_45 {
            encoded / 12.92
        } else {
            ((encoded + 0.055) / 1.055).powf(2.4)
        };
        linear as f32
    })
});

/// Adding this to a float in [0, 2²³) leaves the nearest integer in its mantissa's low bits.
const ROUNDING_OFFSET: f32 = 8_388_608.0;

/// The 8-bit sRGB encoding of a linear intensity (clamped to [0, 1]) by `table`, indexed by the
/// intensity rounded to the nearest table entry (read from the float's bits, which is cheaper
/// than a checked conversion).
#[inline(always)]
fn encode_srgb(table: &[u8; SRGB_TABLE_SIZE], linear: f32) -> u8 {
    let scaled = linear.clamp(0.0, 1.0) * (SRGB_TABLE_SIZE - 1) as f32 + ROUNDING_OFFSET;
    table[(scaled.to_bits() & (SRGB_TABLE_SIZE as u32 - 1)) as usize]
}

/// How the albedo of a surface varies: with the pattern's world coordinates along two axes, or
/// with the colour of a texture at the surface's texture coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum SurfacePattern {
    Solid,
    Stripes {
        inverse_period: f32,
        dark: f32,
    },
    Checker {
        inverse_period: f32,
        dark: f32,
    },
    /// The albedo times the texture colour of [`SurfaceShader::texture_mappings`]`[mapping]`.
    Texture {
        mapping: u32,
    },
}

/// How points on a textured triangle map to texture coordinates: the corners' coordinates
/// interpolated by the point's barycentric weights, which is an affine function of the point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct TextureMapping {
    /// The index of the triangle's texture in [`Scene::textures`].
    pub texture: TextureId,
    /// The triangle's first corner and its texture coordinates.
    corner: Vec3,
    corner_coordinates: Vec2,
    /// The gradients of the two texture coordinates along the triangle's plane.
    u_gradient: Vec3,
    v_gradient: Vec3,
}

impl TextureMapping {
    /// The mapping of the triangle `corners` with texture coordinates `coordinates` at them.
    fn new(texture: TextureId, corners: [Vec3; 3], coordinates: [Vec2; 3]) -> Self {
        let (first_edge, second_edge) = (corners[1] - corners[0], corners[2] - corners[0]);
        let normal = first_edge.cross(second_edge);
        let normal_squared = normal.length_squared();
        // The dual basis of the two edges in the plane: `(point − corner) · first_dual` is the
        // barycentric weight of the second corner, and with `second_dual` that of the third.
        // A degenerate triangle (never hit) gets a constant mapping.
        let (first_dual, second_dual) = if normal_squared > 0.0 {
            (
                second_edge.cross(normal) / normal_squared,
                normal.cross(first_edge) / normal_squared,
            )
        } else {
            (Vec3::ZERO, Vec3::ZERO)
        };
        let (first_step, second_step) = (
            coordinates[1] - coordinates[0],
            coordinates[2] - coordinates[0],
        );
        Self {
            texture,
            corner: corners[0],
            corner_coordinates: coordinates[0],
            u_gradient: first_dual * first_step.x + second_dual * second_step.x,
            v_gradient: first_dual * first_step.y + second_dual * second_step.y,
        }
    }

    /// The texture coordinates at `point` on the triangle.
    #[inline(always)]
    fn coordinates(&self, point: Vec3) -> Vec2 {
        let offset = point - self.corner;
        self.corner_coordinates
            + Vec2::new(offset.dot(self.u_gradient), offset.dot(self.v_gradient))
    }
}

/// The linear colour of `texture` at texture coordinates `coordinates`: coordinates wrap into
/// [0, 1), and the texel the point falls in is decoded from sRGB. This is nearest-texel sampling
/// with glTF's default `REPEAT` wrapping; glTF stores base-colour textures sRGB-encoded (glTF 2.0
/// specification, <https://registry.khronos.org/glTF/specs/2.0/glTF-2.0.html>, materials and
/// samplers).
#[inline(always)]
fn sample_texture(texture: &Texture, decoding: &[f32; 256], coordinates: Vec2) -> Vec3 {
    let wrapped = coordinates - coordinates.floor();
    // Float-to-integer casts saturate, and `min` keeps a wrapped coordinate that rounded up to
    // 1 on the last texel.
    let column = ((wrapped.x * texture.width as f32) as u32).min(texture.width - 1);
    let row = ((wrapped.y * texture.height as f32) as u32).min(texture.height - 1);
    let texel = texture.texels[row as usize * texture.width as usize + column as usize];
    Vec3::from(texel.map(|level| decoding[level as usize]))
}

/// Whether triangles of `scene` with `Pattern::Texture { texture }` can be textured: the texture
/// exists, has texels, as many as its size says, and the mesh has texture coordinates. Others
/// are shaded as solid, by both renderers.
pub(super) fn texture_is_usable(scene: &Scene, texture: TextureId) -> bool {
    scene.textures.get(texture as usize).is_some_and(|image| {
        image.width > 0
            && image.height > 0
            && image.texels.len() as u64 == u64::from(image.width) * u64::from(image.height)
    }) && scene.mesh.texture_coordinates.len() == scene.mesh.positions.len()
}

/// Everything needed to shade a hit on one triangle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct TriangleSurface {
    /// Unit normal of the counter-clockwise side.
    pub normal: Vec3,
    /// `normal · corner`: points with a larger `normal · point` are on the normal's side.
    pub plane_offset: f32,
    /// Linear RGB albedo.
    pub albedo: Vec3,
    pub pattern: SurfacePattern,
    /// The world axes the pattern runs along: the two the normal is most perpendicular to.
    pub pattern_axes: [usize; 2],
    /// Ambient + directional light on the normal's side and on the other side.
    pub light_front: f32,
    pub light_back: f32,
    /// The ceiling light of the room the triangle's visible side faces into.
    pub room_light: Option<Vec3>,
}

/// Shades hits deterministically: material albedo times its stripes, checkerboard or texture
/// colour, times ambient plus Lambertian directional light on the side the camera sees,
/// optionally times the falloff of the room's ceiling light; then encodes to sRGB.
#[derive(Clone, Debug)]
pub(crate) struct SurfaceShader {
    /// One surface per triangle, in the hierarchy's leaf order.
    pub(super) surfaces: Vec<TriangleSurface>,
    /// The texture mappings of the textured triangles, in the order of their surfaces.
    pub(super) texture_mappings: Vec<TextureMapping>,
    /// The scene's textures, shared with it.
    textures: Arc<[Texture]>,
    srgb_table: &'static [u8; SRGB_TABLE_SIZE],
    srgb_decoding_table: &'static [f32; 256],
}

impl SurfaceShader {
    /// Prepares the surfaces of `scene`'s triangles, listed by mesh index in `leaf_order`.
    pub fn new(scene: &Scene, leaf_order: &[u32]) -> Self {
        let toward_light = TOWARD_LIGHT.normalize();
        let mut texture_mappings = Vec::new();
        let surfaces = leaf_order
            .iter()
            .map(|&mesh_index| {
                let corners = scene.mesh.triangle(mesh_index as usize);
                let normal = (corners[1] - corners[0])
                    .cross(corners[2] - corners[0])
                    .normalize_or_zero();
                let label = scene.mesh.labels.get(mesh_index as usize);
                let material = label.and_then(|label| scene.materials.get(label.material as usize));
                let albedo = material.map_or(FALLBACK_ALBEDO, |material| material.albedo);
                let pattern = match material.map(|material| material.pattern) {
                    Some(Pattern::Stripes { period, contrast }) if period > 0.0 => {
                        SurfacePattern::Stripes {
                            inverse_period: period.recip(),
                            dark: 1.0 - contrast.clamp(0.0, 1.0),
                        }
                    }
                    Some(Pattern::Checker { period, contrast }) if period > 0.0 => {
                        SurfacePattern::Checker {
                            inverse_period: period.recip(),
                            dark: 1.0 - contrast.clamp(0.0, 1.0),
                        }
                    }
                    Some(Pattern::Texture { texture }) if texture_is_usable(scene, texture) => {
                        let vertices = scene.mesh.triangles[mesh_index as usize];
                        let coordinates =
                            vertices.map(|vertex| scene.mesh.texture_coordinates[vertex as usize]);
                        texture_mappings.push(TextureMapping::new(texture, corners, coordinates));
                        SurfacePattern::Texture {
                            mapping: texture_mappings.len() as u32 - 1,
                        }
                    }
                    _ => SurfacePattern::Solid,
                };
                let lambert = normal.dot(toward_light);
                let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
                let object_room = label
                    .and_then(|label| label.instance)
                    .and_then(|instance| scene.objects.get(instance as usize))
                    .map(|object| object.room as usize);
                let room = object_room
                    .or_else(|| room_facing(scene, centroid + ROOM_PROBE_DISTANCE * normal));
                TriangleSurface {
                    normal,
                    plane_offset: normal.dot(corners[0]),
                    albedo: Vec3::from(albedo),
                    pattern,
                    pattern_axes: pattern_axes(normal),
                    light_front: AMBIENT_LIGHT + DIRECTIONAL_LIGHT * lambert.max(0.0),
                    light_back: AMBIENT_LIGHT + DIRECTIONAL_LIGHT * (-lambert).max(0.0),
                    room_light: room.and_then(|room| scene.rooms.get(room)).map(|room| {
                        let center = room.bounds.center();
                        Vec3::new(center.x, scene.wall_height - ROOM_LIGHT_DROP, center.y)
                    }),
                }
            })
            .collect();
        Self {
            surfaces,
            texture_mappings,
            textures: scene.textures.clone(),
            srgb_table: &SRGB_TABLE,
            srgb_decoding_table: &SRGB_DECODING_TABLE,
        }
    }

    /// Bytes of memory the shader holds.
    pub fn memory_bytes(&self) -> usize {
        let texels: usize = self
            .textures
            .iter()
            .map(|texture| texture.texels.len())
            .sum();
        self.surfaces.len() * size_of::<TriangleSurface>()
            + self.texture_mappings.len() * size_of::<TextureMapping>()
            + texels * size_of::<[u8; 3]>()
    }

    /// The sRGB colour of a hit on leaf-order triangle `triangle` at `point`, seen from
    /// `viewpoint`.
    #[inline(always)]
    pub fn shade(
        &self,
        triangle: u32,
        point: Vec3,
        viewpoint: Vec3,
        ceiling_lights: bool,
    ) -> [u8; 3] {
        let surface = &self.surfaces[triangle as usize];
        let front = surface.normal.dot(viewpoint) > surface.plane_offset;
        let mut brightness = if front {
            surface.light_front
        } else {
            surface.light_back
        };
        brightness *= surface.pattern_factor(point);
        if ceiling_lights && let Some(light) = surface.room_light {
            let falloff =
                point.distance_squared(light) * (ROOM_LIGHT_RADIUS * ROOM_LIGHT_RADIUS).recip();
            brightness *= ROOM_LIGHT_BASE + ROOM_LIGHT_PEAK / (1.0 + falloff);
        }
        let albedo = match surface.pattern {
            SurfacePattern::Texture { mapping } => {
                let mapping = &self.texture_mappings[mapping as usize];
                surface.albedo
                    * sample_texture(
                        &self.textures[mapping.texture as usize],
                        self.srgb_decoding_table,
                        mapping.coordinates(point),
                    )
            }
            _ => surface.albedo,
        };
        let linear = albedo * brightness;
        [
            encode_srgb(self.srgb_table, linear.x),
            encode_srgb(self.srgb_table, linear.y),
            encode_srgb(self.srgb_table, linear.z),
        ]
    }
}

impl TriangleSurface {
    /// The albedo factor of the pattern at `point`: 1 on light stripes or squares, `dark` on
    /// dark ones, 1 on textures (whose colour the shader multiplies in).
    #[inline(always)]
    fn pattern_factor(&self, point: Vec3) -> f32 {
        let [first, second] = self.pattern_axes;
        let band = |axis: usize, inverse_period: f32| (point[axis] * inverse_period).floor() as i64;
        match self.pattern {
            SurfacePattern::Solid | SurfacePattern::Texture { .. } => 1.0,
            SurfacePattern::Stripes {
                inverse_period,
                dark,
            } => {
                if band(first, inverse_period) & 1 == 1 {
                    dark
                } else {
                    1.0
                }
            }
            SurfacePattern::Checker {
                inverse_period,
                dark,
            } => {
                if (band(first, inverse_period) + band(second, inverse_period)) & 1 == 1 {
                    dark
                } else {
                    1.0
                }
            }
        }
    }
}

/// The world axes a pattern on a surface with this normal runs along: x and z on floors and
/// ceilings, the horizontal axis and y on walls. Stripes vary along the first.
fn pattern_axes(normal: Vec3) -> [usize; 2] {
    let magnitude = normal.abs();
    if magnitude.y >= magnitude.x && magnitude.y >= magnitude.z {
        [0, 2]
    } else if magnitude.x >= magnitude.z {
        [2, 1]
    } else {
        [0, 1]
    }
}

/// The room containing the floor-plane projection of `point`, or else the nearest room.
fn room_facing(scene: &Scene, point: Vec3) -> Option<usize> {
    nearest_room(&scene.rooms, Vec2::new(point.x, point.z))
}
