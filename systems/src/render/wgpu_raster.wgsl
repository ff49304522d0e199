// Rasterises sub-views of a batch: each draw renders the whole scene into one atlas tile for one
// view (the instance index is the view's index in the batch), writing 8-bit sRGB colour and the
// depth along the view's optical axis. The shading follows the CPU renderer's model exactly
// (surface_shader.rs): albedo times the stripes or checkerboard pattern in world coordinates or
// times the colour of the nearest texel of a texture at the interpolated texture coordinates
// (wrapping, decoded from sRGB), times ambient plus Lambertian directional light on the side the camera sees, optionally times
// the falloff of the ceiling light of the room the surface faces, then sRGB encoding.

// One sub-view's camera: origin and orthonormal basis (the w components are unused).
struct View {
    origin: vec4<f32>,
    forward: vec4<f32>,
    right: vec4<f32>,
    up: vec4<f32>,
}

// The shading data of one triangle, precomputed on the CPU by the CPU renderer's shader.
struct Surface {
    normal: vec3<f32>,
    plane_offset: f32,
    albedo: vec3<f32>,
    light_front: f32,
    room_light: vec3<f32>,
    light_back: f32,
    // 0: solid, 1: stripes, 2: checkerboard, 3: texture.
    pattern: u32,
    first_axis: u32,
    second_axis: u32,
    has_room_light: u32,
    inverse_period: f32,
    dark: f32,
    // The surface's index in `textures` when the pattern is a texture.
    texture: u32,
}

// Where a texture's texels start in `texels` (row-major from the top-left, packed
// r | g << 8 | b << 16, sRGB) and its size.
struct TextureRecord {
    offset: u32,
    width: u32,
    height: u32,
}

// Settings shared by every view of a batch.
struct Parameters {
    inverse_tan_half_fov: f32,
    near: f32,
    depth_max: f32,
    ceiling_lights: u32,
    room_light_base: f32,
    room_light_peak: f32,
    inverse_room_light_radius_squared: f32,
    unused: f32,
}

@group(0) @binding(0) var<storage, read> views: array<View>;
@group(0) @binding(1) var<storage, read> surfaces: array<Surface>;
@group(0) @binding(2) var<uniform> parameters: Parameters;
@group(0) @binding(3) var<storage, read> textures: array<TextureRecord>;
@group(0) @binding(4) var<storage, read> texels: array<u32>;

struct Fragment {
    @builtin(position) clip: vec4<f32>,
    @location(0) world: vec3<f32>,
    @location(1) depth: f32,
    @location(2) @interpolate(flat) triangle: u32,
    @location(3) @interpolate(flat) view: u32,
    @location(4) texture_coordinates: vec2<f32>,
}

// Projects a corner into the view's tile. The image-plane point (x, y) of a point at depth z is
// its offset along right and up divided by z, and pixel centres span ± tan(fov/2), as the CPU
// renderer's rays do. Depth is reversed with an infinite far plane (near / z), so the depth test
// keeps the greatest value and points nearer than `near` are clipped.
@vertex
fn vertex_main(
    @location(0) position: vec3<f32>,
    @location(1) triangle: u32,
    @location(2) texture_coordinates: vec2<f32>,
    @builtin(instance_index) view: u32,
) -> Fragment {
    let camera = views[view];
    let offset = position - camera.origin.xyz;
    let depth = dot(offset, camera.forward.xyz);
    let x = dot(offset, camera.right.xyz) * parameters.inverse_tan_half_fov;
    let y = dot(offset, camera.up.xyz) * parameters.inverse_tan_half_fov;
    var fragment: Fragment;
    fragment.clip = vec4<f32>(x, y, parameters.near, depth);
    fragment.world = position;
    fragment.depth = depth;
    fragment.triangle = triangle;
    fragment.view = view;
    fragment.texture_coordinates = texture_coordinates;
    return fragment;
}

// The index of the band of the pattern along `axis` that `point` lies in.
fn band(point: vec3<f32>, axis: u32, inverse_period: f32) -> i32 {
    return i32(floor(point[axis] * inverse_period));
}

// The albedo factor of the pattern at `point`: 1 on light stripes or squares, `dark` on dark ones.
fn pattern_factor(surface: Surface, point: vec3<f32>) -> f32 {
    var parity = 0;
    if surface.pattern == 1u {
        parity = band(point, surface.first_axis, surface.inverse_period) & 1;
    } else if surface.pattern == 2u {
        parity = (band(point, surface.first_axis, surface.inverse_period)
            + band(point, surface.second_axis, surface.inverse_period)) & 1;
    }
    return select(1.0, surface.dark, parity == 1);
}

// The linear intensities of sRGB-encoded values in [0, 1].
fn decode_srgb(encoded: vec3<f32>) -> vec3<f32> {
    let curve = pow((encoded + 0.055) / 1.055, vec3<f32>(2.4));
    return select(curve, encoded / 12.92, encoded <= vec3<f32>(0.04045));
}

// The linear colour of texture `index` at texture coordinates `coordinates`: they wrap into
// [0, 1), and the texel they fall in is decoded from sRGB.
fn texture_colour(index: u32, coordinates: vec2<f32>) -> vec3<f32> {
    let texture = textures[index];
    let wrapped = coordinates - floor(coordinates);
    let column = min(u32(wrapped.x * f32(texture.width)), texture.width - 1u);
    let row = min(u32(wrapped.y * f32(texture.height)), texture.height - 1u);
    let texel = texels[texture.offset + row * texture.width + column];
    return decode_srgb(unpack4x8unorm(texel).rgb);
}

// The sRGB encoding of linear intensities, clamped to [0, 1].
fn encode_srgb(linear: vec3<f32>) -> vec3<f32> {
    let clamped = clamp(linear, vec3<f32>(0.0), vec3<f32>(1.0));
    let curve = 1.055 * pow(clamped, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(curve, 12.92 * clamped, clamped <= vec3<f32>(0.0031308));
}

// The sRGB colour of a fragment.
fn shade(fragment: Fragment) -> vec4<f32> {
    let surface = surfaces[fragment.triangle];
    let viewpoint = views[fragment.view].origin.xyz;
    let front = dot(surface.normal, viewpoint) > surface.plane_offset;
    var brightness = select(surface.light_back, surface.light_front, front);
    brightness *= pattern_factor(surface, fragment.world);
    if parameters.ceiling_lights != 0u && surface.has_room_light != 0u {
        let to_light = fragment.world - surface.room_light;
        let falloff = dot(to_light, to_light) * parameters.inverse_room_light_radius_squared;
        brightness *= parameters.room_light_base + parameters.room_light_peak / (1.0 + falloff);
    }
    var albedo = surface.albedo;
    if surface.pattern == 3u {
        albedo *= texture_colour(surface.texture, fragment.texture_coordinates);
    }
    return vec4<f32>(encode_srgb(albedo * brightness), 1.0);
}

struct ColourAndDepth {
    @location(0) colour: vec4<f32>,
    @location(1) depth: f32,
}

@fragment
fn fragment_colour_and_depth(fragment: Fragment) -> ColourAndDepth {
    return ColourAndDepth(shade(fragment), min(fragment.depth, parameters.depth_max));
}

@fragment
fn fragment_colour(fragment: Fragment) -> @location(0) vec4<f32> {
    return shade(fragment);
}

@fragment
fn fragment_depth(fragment: Fragment) -> @location(0) f32 {
    return min(fragment.depth, parameters.depth_max);
}
