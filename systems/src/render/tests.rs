use std::sync::Arc;

use glam::{DVec3, Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Deserialize;
use serde::de::IntoDeserializer;
use vxn_components::{
    Material, Pattern, Rect, SUB_VIEW_COUNT, Scene, SceneSplit, SemanticClass, Texture,
    TriangleLabel, TriangleMesh, forward_of,
};

use super::camera::ViewCamera;
use super::view_caster::{NO_TRIANGLE, ViewCaster};
use super::*;
use crate::scene::{HouseConfig, generate_house};
use crate::triangle_bvh::{Child, EMPTY_CHILD, TriangleBvh};

/// A material of one colour.
fn material(name: &str, albedo: [f32; 3], pattern: Pattern) -> Material {
    Material {
        name: name.into(),
        albedo,
        pattern,
        absorption: [0.0; 6],
        scattering: 0.0,
    }
}

/// Adds a quad (corners counter-clockwise seen from the side it faces) of material `material`.
fn add_quad(mesh: &mut TriangleMesh, corners: [Vec3; 4], material: u16) {
    let base = mesh.positions.len() as u32;
    mesh.positions.extend_from_slice(&corners);
    mesh.triangles
        .extend([[base, base + 1, base + 2], [base, base + 2, base + 3]]);
    let label = TriangleLabel {
        class: SemanticClass::Wall,
        material,
        instance: None,
    };
    mesh.labels.extend([label, label]);
}

/// Adds the six outward faces of an axis-aligned box.
pub(super) fn add_box(mesh: &mut TriangleMesh, min: Vec3, max: Vec3, material: u16) {
    let corner = |x: bool, y: bool, z: bool| {
        Vec3::new(
            if x { max.x } else { min.x },
            if y { max.y } else { min.y },
            if z { max.z } else { min.z },
        )
    };
    let faces = [
        [
            corner(true, false, false),
            corner(true, true, false),
            corner(true, true, true),
            corner(true, false, true),
        ],
        [
            corner(false, false, false),
            corner(false, false, true),
            corner(false, true, true),
            corner(false, true, false),
        ],
        [
            corner(false, true, false),
            corner(false, true, true),
            corner(true, true, true),
            corner(true, true, false),
        ],
        [
            corner(false, false, false),
            corner(true, false, false),
            corner(true, false, true),
            corner(false, false, true),
        ],
        [
            corner(false, false, true),
            corner(true, false, true),
            corner(true, true, true),
            corner(false, true, true),
        ],
        [
            corner(false, false, false),
            corner(false, true, false),
            corner(true, true, false),
            corner(true, false, false),
        ],
    ];
    for face in faces {
        add_quad(mesh, face, material);
    }
}

/// A scene of hand-made geometry, without rooms (so without ceiling lights).
pub(super) fn geometry_scene(mesh: TriangleMesh, materials: Vec<Material>) -> Scene {
    Scene {
        name: "test".into(),
        split: SceneSplit::Train,
        seed: 0,
        bounds: Rect::new(Vec2::splat(-100.0), Vec2::splat(100.0)),
        wall_height: 2.6,
        rooms: Vec::new(),
        doors: Vec::new(),
        objects: Vec::new(),
        materials,
        textures: Arc::default(),
        mesh,
    }
}

/// A square wall of material 0 facing +z at `z = −distance`, `2 · half` wide, its corners from
/// the bottom left, counter-clockwise.
fn wall_mesh(distance: f32, half: f32) -> TriangleMesh {
    let mut mesh = TriangleMesh::default();
    let z = -distance;
    add_quad(
        &mut mesh,
        [
            Vec3::new(-half, -half, z),
            Vec3::new(half, -half, z),
            Vec3::new(half, half, z),
            Vec3::new(-half, half, z),
        ],
        0,
    );
    mesh
}

/// A wall facing +z at `z = -distance`, far wider than any field of view sees.
fn wall_scene(distance: f32, albedo: [f32; 3]) -> Scene {
    geometry_scene(
        wall_mesh(distance, 1000.0),
        vec![material("wall", albedo, Pattern::Solid)],
    )
}

/// The texture coordinates of the corners of a quad added by [`add_quad`] that map a texture
/// once over it, upright when the quad's first corner is its bottom left (glTF's (0, 0) is the
/// image's top-left corner).
pub(super) const QUAD_TEXTURE_COORDINATES: [Vec2; 4] = [
    Vec2::new(0.0, 1.0),
    Vec2::new(1.0, 1.0),
    Vec2::new(1.0, 0.0),
    Vec2::new(0.0, 0.0),
];

/// Gives every quad of a mesh built by [`add_quad`] the texture coordinates
/// `offset + repeats · QUAD_TEXTURE_COORDINATES`, so that each maps its texture `repeats` times
/// along both axes.
pub(super) fn map_quads(mesh: &mut TriangleMesh, repeats: f32, offset: Vec2) {
    mesh.texture_coordinates = (0..mesh.positions.len())
        .map(|vertex| offset + repeats * QUAD_TEXTURE_COORDINATES[vertex % 4])
        .collect();
}

/// A material of albedo `albedo` textured with texture 0.
pub(super) fn textured_material(albedo: [f32; 3]) -> Material {
    material("textured", albedo, Pattern::Texture { texture: 0 })
}

/// A wall facing +z at `z = −distance`, as wide and high as a 90° view sees from the origin,
/// with `texture` mapped `repeats` times over it from texture coordinates `offset` at its
/// top-left corner.
fn textured_wall_scene(
    distance: f32,
    albedo: [f32; 3],
    texture: Texture,
    repeats: f32,
    offset: Vec2,
) -> Scene {
    let mut mesh = wall_mesh(distance, distance);
    map_quads(&mut mesh, repeats, offset);
    Scene {
        textures: Arc::from([texture]),
        ..geometry_scene(mesh, vec![textured_material(albedo)])
    }
}

/// A 2 × 2 texture of four distinct colours, row-major from the top-left.
fn four_colour_texture() -> Texture {
    Texture {
        width: 2,
        height: 2,
        texels: vec![
            [240, 100, 100],
            [100, 240, 100],
            [100, 100, 240],
            [230, 230, 120],
        ],
    }
}

fn house(seed: u64) -> Scene {
    generate_house(
        &HouseConfig::default(),
        format!("house_{seed}"),
        SceneSplit::Train,
        seed,
    )
}

/// Cameras at camera height in the middle of each room of a house, headings spread around.
fn room_cameras(scene: &Scene) -> Vec<PanoramaCamera> {
    scene
        .rooms
        .iter()
        .enumerate()
        .map(|(index, room)| {
            let center = room.bounds.center();
            PanoramaCamera {
                scene: 0,
                position: Vec3::new(center.x, 1.25, center.y),
                yaw: index as f32 * 0.7,
            }
        })
        .collect()
}

fn camera_at_origin(yaw: f32) -> PanoramaCamera {
    PanoramaCamera {
        scene: 0,
        position: Vec3::ZERO,
        yaw,
    }
}

/// The linear value of an 8-bit sRGB level.
fn decode_srgb(level: u8) -> f64 {
    let encoded = f64::from(level) / 255.0;
    if encoded <= 0.04045 {
        encoded / 12.92
    } else {
        ((encoded + 0.055) / 1.055).powf(2.4)
    }
}

#[test]
fn wall_depth_is_the_perpendicular_distance_in_every_pixel() {
    let distance = 3.0;
    let raycasters = [SceneRaycaster::new(&wall_scene(distance, [0.5; 3]))];
    // 20 is not a multiple of the tile size, so partial tiles are covered too.
    let config = RenderConfig {
        rgb_resolution: 20,
        depth_resolution: 20,
        ..RenderConfig::default()
    };
    let mut buffers = PanoramaBuffers::new();
    render_panoramas(
        &raycasters,
        &[camera_at_origin(0.0)],
        &config,
        0,
        &mut buffers,
    );
    let depth = buffers.depth_view(0, 0);
    let center = depth[10 * 20 + 10];
    assert!((center - distance).abs() < 1e-5, "centre depth {center}");
    // The corner pixel's ray is about 1.37 times longer than the axis distance; depth is not.
    for (pixel, &value) in depth.iter().enumerate() {
        assert!(
            (value - distance).abs() < 1e-5 * distance,
            "pixel {pixel} reads {value}, expected {distance}"
        );
    }
    // Sub-view 6 looks backwards, away from the wall: nothing there.
    assert!(
        buffers
            .depth_view(0, 6)
            .iter()
            .all(|&value| value == config.depth_max)
    );
}

#[test]
fn sub_view_k_looks_k_times_30_degrees_left() {
    let bearing = 65f32.to_radians();
    let heading = 0.4f32;
    let distance = 4.0;
    let toward = forward_of(heading + bearing) * distance;
    let mut mesh = TriangleMesh::default();
    let half = Vec3::new(0.15, 2.0, 0.15);
    let center = Vec3::new(toward.x, 0.0, toward.y);
    add_box(&mut mesh, center - half, center + half, 0);
    let scene = geometry_scene(
        mesh,
        vec![material("red", [0.9, 0.02, 0.02], Pattern::Solid)],
    );
    let raycasters = [SceneRaycaster::new(&scene)];
    let config = RenderConfig::default();
    let resolution = config.rgb_resolution as usize;
    let mut buffers = PanoramaBuffers::new();
    render_panoramas(
        &raycasters,
        &[camera_at_origin(heading)],
        &config,
        0,
        &mut buffers,
    );
    let tan_half = config.tan_half_fov();
    for sub_view in 0..SUB_VIEW_COUNT {
        let rgb = buffers.rgb_view(0, sub_view);
        let red_columns: Vec<usize> = rgb
            .chunks_exact(3)
            .enumerate()
            .filter(|(_, colour)| colour[0] > 100 && colour[1] < 60)
            .map(|(pixel, _)| pixel % resolution)
            .collect();
        // The object's bearing from this sub-view's axis, positive to the left.
        let relative = (65.0 - 30.0 * sub_view as f32 + 540.0).rem_euclid(360.0) - 180.0;
        if relative.abs() < 40.0 {
            let x = -relative.to_radians().tan();
            let expected = (x / tan_half + 1.0) * resolution as f32 / 2.0 - 0.5;
            let mean = red_columns.iter().sum::<usize>() as f32 / red_columns.len().max(1) as f32;
            assert!(
                !red_columns.is_empty() && (mean - expected).abs() < 1.5,
                "sub-view {sub_view}: red at column {mean}, expected {expected}"
            );
        } else if relative.abs() > 50.0 {
            assert!(
                red_columns.is_empty(),
                "sub-view {sub_view} sees the red box"
            );
        }
    }
}

#[test]
fn a_red_wall_reads_red_in_proportion_to_its_albedo() {
    let albedo = [0.8, 0.1, 0.05];
    let raycasters = [SceneRaycaster::new(&wall_scene(2.0, albedo))];
    let config = RenderConfig {
        ceiling_lights: false,
        ..RenderConfig::default()
    };
    let mut buffers = PanoramaBuffers::new();
    render_panoramas(
        &raycasters,
        &[camera_at_origin(0.0)],
        &config,
        0,
        &mut buffers,
    );
    let rgb = buffers.rgb_view(0, 0);
    let first = &rgb[..3];
    // A solid wall under a directional light is one colour everywhere.
    assert!(rgb.chunks_exact(3).all(|colour| colour == first));
    assert!(
        first[0] > 150 && first[1] < 80 && first[2] < 60,
        "{first:?}"
    );
    let linear = first
        .iter()
        .map(|&level| decode_srgb(level))
        .collect::<Vec<_>>();
    for channel in 1..3 {
        let ratio = linear[channel] / linear[0];
        let expected = f64::from(albedo[channel] / albedo[0]);
        assert!(
            (ratio - expected).abs() < 0.1 * expected,
            "channel {channel}: ratio {ratio}, albedo ratio {expected}"
        );
    }
}

#[test]
fn checkerboard_squares_alternate_in_world_coordinates() {
    let mut mesh = TriangleMesh::default();
    add_quad(
        &mut mesh,
        [
            Vec3::new(-10.0, 0.0, -10.0),
            Vec3::new(-10.0, 0.0, 10.0),
            Vec3::new(10.0, 0.0, 10.0),
            Vec3::new(10.0, 0.0, -10.0),
        ],
        0,
    );
    let checker = Pattern::Checker {
        period: 1.0,
        contrast: 0.5,
    };
    let scene = geometry_scene(mesh, vec![material("tiles", [0.6; 3], checker)]);
    let raycaster = SceneRaycaster::new(&scene);
    let viewpoint = Vec3::new(0.0, 1.25, 0.0);
    let shade = |x: f32, z: f32| {
        raycaster
            .shader
            .shade(0, Vec3::new(x, 0.0, z), viewpoint, false)
    };
    let light = decode_srgb(shade(0.5, 0.5)[0]);
    let dark = decode_srgb(shade(1.5, 0.5)[0]);
    assert!(
        (dark / light - 0.5).abs() < 0.02,
        "dark/light = {}",
        dark / light
    );
    assert_eq!(shade(1.5, 1.5), shade(0.5, 0.5));
    assert_eq!(shade(-0.5, 0.5), shade(1.5, 0.5));
}

#[test]
fn each_quadrant_of_a_wall_shows_its_texel_times_the_albedo_and_the_light() {
    let (distance, albedo) = (1.5, [0.9, 0.8, 0.7]);
    let texture = four_colour_texture();
    let scene = textured_wall_scene(distance, albedo, texture.clone(), 1.0, Vec2::ZERO);
    let config = RenderConfig {
        rgb_resolution: 16,
        depth_resolution: 16,
        ..RenderConfig::default()
    };
    let camera = camera_at_origin(0.0);
    let image = render_view(&SceneRaycaster::new(&scene), &camera, 0, &config, 0, 0);
    let half = 8;
    // The texture colour multiplies the albedo: a solid wall of that product looks the same.
    let solid_views: Vec<ViewImage> = texture
        .texels
        .iter()
        .map(|texel| {
            let product =
                std::array::from_fn(|channel| albedo[channel] * decode_srgb(texel[channel]) as f32);
            let solid = wall_scene(distance, product);
            render_view(&SceneRaycaster::new(&solid), &camera, 0, &config, 0, 0)
        })
        .collect();
    let mut brightness = Vec::new();
    for (pixel, colour) in image.rgb.chunks_exact(3).enumerate() {
        let (row, column) = (pixel / 16, pixel % 16);
        let quadrant = usize::from(row >= half) * 2 + usize::from(column >= half);
        assert_eq!(
            colour,
            &solid_views[quadrant].rgb[3 * pixel..3 * pixel + 3],
            "pixel ({row}, {column})"
        );
        // Independently of the shader: the linear colour over albedo times decoded texel is
        // the light, the same in every channel and quadrant.
        for channel in 0..3 {
            let expected =
                f64::from(albedo[channel]) * decode_srgb(texture.texels[quadrant][channel]);
            brightness.push(decode_srgb(colour[channel]) / expected);
        }
    }
    let (low, high) = brightness
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(low, high), &value| {
            (low.min(value), high.max(value))
        });
    assert!(
        high / low < 1.06 && low > 0.4 && high < 1.0,
        "light between {low} and {high}"
    );
}

#[test]
fn texture_coordinates_wrap_outside_the_unit_square() {
    let texture = four_colour_texture();
    // The texture repeats twice across the 3 m wall: u = (x + 1.5) / 1.5, v = (1.5 − y) / 1.5.
    let scene = textured_wall_scene(1.5, [0.8; 3], texture.clone(), 2.0, Vec2::ZERO);
    let raycaster = SceneRaycaster::new(&scene);
    let viewpoint = Vec3::ZERO;
    let shade_at = |u: f32, v: f32| {
        let point = Vec3::new(1.5 * u - 1.5, 1.5 - 1.5 * v, -1.5);
        raycaster.shader.shade(0, point, viewpoint, false)
    };
    for v in [0.25, 0.75] {
        assert_eq!(shade_at(1.25, v), shade_at(0.25, v), "v = {v}");
        assert_eq!(shade_at(-0.75, v), shade_at(0.25, v), "v = {v}");
        assert_eq!(shade_at(1.75, v), shade_at(0.75, v), "v = {v}");
        assert_ne!(shade_at(0.25, v), shade_at(0.75, v), "v = {v}");
    }
    assert_eq!(shade_at(0.25, 1.25), shade_at(0.25, 0.25));
    assert_ne!(shade_at(0.25, 0.25), shade_at(0.25, 0.75));
    // Shifting every texture coordinate by whole repeats changes no pixel.
    let config = RenderConfig {
        rgb_resolution: 16,
        depth_resolution: 16,
        ..RenderConfig::default()
    };
    let render = |offset: Vec2| {
        let shifted = textured_wall_scene(1.5, [0.8; 3], texture.clone(), 2.0, offset);
        render_view(
            &SceneRaycaster::new(&shifted),
            &camera_at_origin(0.0),
            0,
            &config,
            0,
            0,
        )
    };
    let unshifted = render(Vec2::ZERO);
    assert_eq!(render(Vec2::new(1.0, -3.0)).rgb, unshifted.rgb);
    assert_eq!(render(Vec2::new(-2.0, 5.0)).rgb, unshifted.rgb);
}

#[test]
fn textures_that_do_not_match_their_size_or_mesh_shade_as_solid() {
    let solid = render_view(
        &SceneRaycaster::new(&wall_scene(1.5, [0.8; 3])),
        &camera_at_origin(0.0),
        0,
        &RenderConfig::default(),
        0,
        0,
    );
    let mut too_few_texels = four_colour_texture();
    too_few_texels.texels.pop();
    let mut no_coordinates =
        textured_wall_scene(1.5, [0.8; 3], four_colour_texture(), 1.0, Vec2::ZERO);
    no_coordinates.mesh.texture_coordinates.clear();
    let mut missing_texture =
        textured_wall_scene(1.5, [0.8; 3], four_colour_texture(), 1.0, Vec2::ZERO);
    missing_texture.textures = Arc::default();
    for scene in [
        textured_wall_scene(1.5, [0.8; 3], too_few_texels, 1.0, Vec2::ZERO),
        no_coordinates,
        missing_texture,
    ] {
        let image = render_view(
            &SceneRaycaster::new(&scene),
            &camera_at_origin(0.0),
            0,
            &RenderConfig::default(),
            0,
            0,
        );
        assert_eq!(image.rgb, solid.rgb);
    }
}

#[test]
fn depth_clamps_at_depth_max_and_far_walls_still_show_in_rgb() {
    let raycasters = [SceneRaycaster::new(&wall_scene(15.0, [0.7; 3]))];
    for (rgb_resolution, depth_resolution) in [(16, 16), (16, 24)] {
        let config = RenderConfig {
            rgb_resolution,
            depth_resolution,
            ..RenderConfig::default()
        };
        let mut buffers = PanoramaBuffers::new();
        render_panoramas(
            &raycasters,
            &[camera_at_origin(0.0)],
            &config,
            0,
            &mut buffers,
        );
        assert_eq!(
            buffers.depth_view(0, 0).len(),
            (depth_resolution * depth_resolution) as usize
        );
        assert!(
            buffers
                .depth()
                .iter()
                .all(|&value| value == config.depth_max)
        );
        assert!(buffers.rgb_view(0, 0).iter().all(|&level| level > 0));
        // Looking away from the wall, rays hit nothing: black.
        assert!(buffers.rgb_view(0, 6).iter().all(|&level| level == 0));
    }
}

#[test]
fn hierarchy_hits_equal_brute_force_on_random_rays_in_a_house() {
    let scene = house(3);
    let raycaster = SceneRaycaster::new(&scene);
    let triangles: Vec<[DVec3; 3]> = (0..scene.mesh.triangles.len())
        .map(|index| scene.mesh.triangle(index).map(|corner| corner.as_dvec3()))
        .collect();
    let mut rng = Pcg64Mcg::seed_from_u64(11);
    let (min, max) = (scene.bounds.min, scene.bounds.max);
    let mut hits = 0;
    for ray in 0..1500 {
        let origin = Vec3::new(
            min.x + (max.x - min.x) * rng.random::<f32>(),
            0.05 + (scene.wall_height - 0.1) * rng.random::<f32>(),
            min.y + (max.y - min.y) * rng.random::<f32>(),
        );
        let direction = Vec3::new(
            rng.random::<f32>() - 0.5,
            rng.random::<f32>() - 0.5,
            rng.random::<f32>() - 0.5,
        )
        .normalize();
        let reference = brute_force(&triangles, origin.as_dvec3(), direction.as_dvec3());
        let found = raycaster.cast_ray(origin, direction, f32::INFINITY);
        match (found, reference) {
            (None, None) => {}
            (Some(found), Some((triangle, distance))) => {
                hits += 1;
                assert!(
                    (f64::from(found.distance) - distance).abs() < 1e-4 * distance.max(1.0),
                    "ray {ray}: distance {} instead of {distance}",
                    found.distance
                );
                // Another triangle only counts when it is hit at the same distance (a shared
                // edge or coplanar faces).
                if found.triangle as usize != triangle {
                    let other = moller_trumbore(
                        &triangles[found.triangle as usize],
                        origin.as_dvec3(),
                        direction.as_dvec3(),
                    );
                    assert!(
                        other.is_some_and(|other| (other - distance).abs() < 1e-4),
                        "ray {ray}: triangle {} instead of {triangle}",
                        found.triangle
                    );
                }
            }
            (found, reference) => panic!("ray {ray}: found {found:?}, brute force {reference:?}"),
        }
    }
    assert!(hits > 1000, "only {hits} rays hit");
}

/// The nearest triangle a ray hits beyond 1e-3 and the distance, by testing every triangle.
fn brute_force(triangles: &[[DVec3; 3]], origin: DVec3, direction: DVec3) -> Option<(usize, f64)> {
    triangles
        .iter()
        .enumerate()
        .filter_map(|(index, triangle)| {
            moller_trumbore(triangle, origin, direction).map(|distance| (index, distance))
        })
        .min_by(|a, b| a.1.total_cmp(&b.1))
}

/// Möller–Trumbore ray–triangle intersection in double precision, either side.
fn moller_trumbore(triangle: &[DVec3; 3], origin: DVec3, direction: DVec3) -> Option<f64> {
    let [v0, v1, v2] = *triangle;
    let (edge1, edge2) = (v1 - v0, v2 - v0);
    let p = direction.cross(edge2);
    let determinant = edge1.dot(p);
    if determinant.abs() < 1e-12 {
        return None;
    }
    let inverse = 1.0 / determinant;
    let s = origin - v0;
    let u = s.dot(p) * inverse;
    let q = s.cross(edge1);
    let v = direction.dot(q) * inverse;
    let t = edge2.dot(q) * inverse;
    (u >= 0.0 && v >= 0.0 && u + v <= 1.0 && t > 1e-3).then_some(t)
}

#[test]
fn panorama_pixels_equal_single_rays_through_the_hierarchy() {
    let scene = house(5);
    let raycaster = SceneRaycaster::new(&scene);
    let mut caster = ViewCaster::default();
    let (mut pixels, mut disagreements) = (0, 0);
    // Views traced in tiles of 4 × 4 (up to 32²) and of 8 × 8 pixels, each with tiles cut by
    // the image's edge at 18² and 44².
    for (camera, resolution) in room_cameras(&scene)
        .into_iter()
        .zip([18, 32, 44].iter().cycle())
    {
        let resolution = *resolution;
        for sub_view in [0, 4, 7] {
            let view = ViewCamera::of_sub_view(&camera, sub_view, 1.0);
            caster.cast(&raycaster.bvh, &view, resolution, f32::INFINITY);
            for (pixel, hit) in caster.hits.iter().enumerate() {
                let direction = view.direction(
                    view.column_x(pixel % resolution, resolution),
                    view.row_y(pixel / resolution, resolution),
                );
                let single = raycaster
                    .bvh
                    .cast_ray(view.origin, direction, f32::INFINITY);
                pixels += 1;
                let agrees = match single {
                    None => hit.triangle == NO_TRIANGLE,
                    Some((triangle, depth)) => {
                        (hit.depth - depth).abs() <= 1e-4 * depth
                            && (hit.triangle == triangle || (hit.depth - depth).abs() < 1e-5)
                    }
                };
                disagreements += usize::from(!agrees);
            }
        }
    }
    // Rays exactly through an edge may go either way in one of the two methods.
    assert!(
        disagreements * 1000 <= pixels,
        "{disagreements} of {pixels} pixels disagree"
    );
}

#[test]
fn every_triangle_is_in_exactly_one_leaf_inside_its_boxes() {
    let scene = house(2);
    let bvh = TriangleBvh::build(&scene.mesh);
    let mut sorted = bvh.mesh_indices.clone();
    sorted.sort_unstable();
    assert_eq!(
        sorted,
        (0..scene.mesh.triangles.len() as u32).collect::<Vec<_>>()
    );
    let mut covered = vec![0usize; bvh.triangles.len()];
    let mut pending = vec![0usize];
    while let Some(index) = pending.pop() {
        let node = &bvh.nodes[index];
        for slot in 0..4 {
            let contains = |corner: Vec3| {
                (0..3).all(|axis| {
                    node.min[axis][slot] <= corner[axis] && corner[axis] <= node.max[axis][slot]
                })
            };
            match Child::decode(node.children[slot]) {
                Child::Empty => {}
                Child::Node(child) => {
                    let child_node = &bvh.nodes[child as usize];
                    for child_slot in 0..4 {
                        if child_node.children[child_slot] != EMPTY_CHILD {
                            let min = Vec3::from_array(std::array::from_fn(|axis| {
                                child_node.min[axis][child_slot]
                            }));
                            let max = Vec3::from_array(std::array::from_fn(|axis| {
                                child_node.max[axis][child_slot]
                            }));
                            assert!(contains(min) && contains(max));
                        }
                    }
                    pending.push(child as usize);
                }
                Child::Leaf { first, count } => {
                    assert!(count >= 1);
                    for triangle in first..first + count {
                        covered[triangle as usize] += 1;
                        assert!(
                            bvh.triangles[triangle as usize]
                                .iter()
                                .all(|&corner| contains(corner))
                        );
                    }
                }
            }
        }
    }
    assert!(covered.iter().all(|&count| count == 1));
}

#[test]
fn the_goal_view_equals_sub_view_zero_of_the_panorama_at_the_same_pose() {
    let scene = house(4);
    let raycasters = [SceneRaycaster::new(&scene)];
    let cameras = room_cameras(&scene);
    for noise in [None, Some(SensorNoise::default())] {
        let config = RenderConfig {
            rgb_resolution: 24,
            depth_resolution: 24,
            noise,
            ..RenderConfig::default()
        };
        let mut buffers = PanoramaBuffers::new();
        render_panoramas(&raycasters, &cameras, &config, 7, &mut buffers);
        for (agent, camera) in cameras.iter().enumerate() {
            for sub_view in [0, 5] {
                let view = render_view(&raycasters[0], camera, sub_view, &config, 7, agent as u32);
                assert_eq!(view.rgb, buffers.rgb_view(agent, sub_view));
                assert_eq!(view.depth, buffers.depth_view(agent, sub_view));
            }
        }
    }
}

#[test]
fn rendering_is_deterministic_across_thread_counts_and_noise_is_seeded() {
    let scene = house(6);
    let raycasters = [SceneRaycaster::new(&scene)];
    let cameras = room_cameras(&scene);
    let render = |config: &RenderConfig, step: u64, threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("a thread pool");
        let mut buffers = PanoramaBuffers::new();
        pool.install(|| render_panoramas(&raycasters, &cameras, config, step, &mut buffers));
        buffers
    };
    let clean = RenderConfig {
        rgb_resolution: 16,
        depth_resolution: 24,
        ..RenderConfig::default()
    };
    assert_eq!(render(&clean, 0, 1), render(&clean, 0, 3));
    assert_eq!(render(&clean, 0, 2), render(&clean, 9, 2));
    let noisy = RenderConfig {
        noise: Some(SensorNoise::default()),
        ..clean.clone()
    };
    assert_eq!(render(&noisy, 3, 1), render(&noisy, 3, 3));
    assert_ne!(render(&noisy, 3, 2).rgb(), render(&noisy, 4, 2).rgb());
    assert_ne!(render(&noisy, 3, 2).depth(), render(&clean, 3, 2).depth());
}

#[test]
fn different_rgb_and_depth_resolutions_give_the_same_depth_as_shared_rays() {
    let scene = house(7);
    let raycasters = [SceneRaycaster::new(&scene)];
    let cameras = room_cameras(&scene);
    let shared = RenderConfig {
        rgb_resolution: 32,
        depth_resolution: 32,
        ..RenderConfig::default()
    };
    let separate = RenderConfig {
        rgb_resolution: 20,
        ..shared.clone()
    };
    let (mut shared_buffers, mut separate_buffers) =
        (PanoramaBuffers::new(), PanoramaBuffers::new());
    let shared_stats = render_panoramas(&raycasters, &cameras, &shared, 0, &mut shared_buffers);
    let separate_stats =
        render_panoramas(&raycasters, &cameras, &separate, 0, &mut separate_buffers);
    assert_eq!(shared_buffers.depth(), separate_buffers.depth());
    let views = (cameras.len() * SUB_VIEW_COUNT) as u64;
    assert_eq!(shared_stats.rays_cast, views * 32 * 32);
    assert_eq!(separate_stats.rays_cast, views * (20 * 20 + 32 * 32));
    assert_eq!(separate_buffers.rgb_shape(), [cameras.len(), 12, 20, 20, 3]);
    assert_eq!(separate_buffers.depth_shape(), [cameras.len(), 12, 32, 32]);
    assert_eq!(
        separate_buffers.rgb().len(),
        cameras.len() * 12 * 20 * 20 * 3
    );
}

#[test]
fn modalities_that_are_off_stay_empty() {
    let raycasters = [SceneRaycaster::new(&wall_scene(2.0, [0.5; 3]))];
    let depth_only = RenderConfig {
        rgb: false,
        ..RenderConfig::default()
    };
    let mut buffers = PanoramaBuffers::new();
    let stats = render_panoramas(
        &raycasters,
        &[camera_at_origin(0.0)],
        &depth_only,
        0,
        &mut buffers,
    );
    assert!(buffers.rgb().is_empty());
    assert_eq!(buffers.depth().len(), 12 * 64 * 64);
    assert_eq!(stats.rays_cast, 12 * 64 * 64);
    let image = panorama_strip(&buffers, 0, depth_only.depth_max);
    assert_eq!(image.dimensions(), (12 * 64, 64));
}

#[test]
fn the_panorama_strip_puts_rgb_above_depth() {
    let raycasters = [SceneRaycaster::new(&wall_scene(2.0, [0.8, 0.1, 0.1]))];
    let config = RenderConfig {
        rgb_resolution: 8,
        depth_resolution: 16,
        ..RenderConfig::default()
    };
    let mut buffers = PanoramaBuffers::new();
    render_panoramas(
        &raycasters,
        &[camera_at_origin(0.0)],
        &config,
        0,
        &mut buffers,
    );
    let image = panorama_strip(&buffers, 0, config.depth_max);
    assert_eq!(image.dimensions(), (12 * 16, 8 + 16));
    assert_eq!(
        image.get_pixel(3, 3).0.to_vec(),
        buffers.rgb_view(0, 0)[..3].to_vec()
    );
    // Sub-view 6 looks away from the wall: its depth reads the maximum, yellow.
    let far = image.get_pixel(6 * 16 + 3, 8 + 3).0;
    assert!(far[0] > 200 && far[1] > 200 && far[2] < 80, "{far:?}");
}

#[test]
fn bad_settings_are_rejected_with_their_key() {
    let cases: Vec<(RenderConfig, &str)> = vec![
        (
            RenderConfig {
                rgb_resolution: 0,
                ..RenderConfig::default()
            },
            "rgb_resolution",
        ),
        (
            RenderConfig {
                depth_resolution: 5000,
                ..RenderConfig::default()
            },
            "depth_resolution",
        ),
        (
            RenderConfig {
                horizontal_fov_degrees: 180.0,
                ..RenderConfig::default()
            },
            "horizontal_fov_degrees",
        ),
        (
            RenderConfig {
                horizontal_fov_degrees: 0.0,
                ..RenderConfig::default()
            },
            "horizontal_fov_degrees",
        ),
        (
            RenderConfig {
                horizontal_fov_degrees: f32::NAN,
                ..RenderConfig::default()
            },
            "horizontal_fov_degrees",
        ),
        (
            RenderConfig {
                depth_max: 0.0,
                ..RenderConfig::default()
            },
            "depth_max",
        ),
        (
            RenderConfig {
                noise: Some(SensorNoise {
                    rgb_stddev: -1.0,
                    ..SensorNoise::default()
                }),
                ..RenderConfig::default()
            },
            "noise.rgb_stddev",
        ),
    ];
    for (config, key) in cases {
        let error = config.validate().expect_err(key);
        assert_eq!(error.key.as_deref(), Some(key), "{error}");
    }
    assert_eq!(RenderConfig::default().validate(), Ok(()));
    assert_eq!(RenderConfig::paper().validate(), Ok(()));
    let backend = |name: &str| {
        RenderBackend::deserialize(
            IntoDeserializer::<serde::de::value::Error>::into_deserializer(name),
        )
    };
    assert_eq!(backend("wgpu"), Ok(RenderBackend::Wgpu));
    let unknown = backend("opengl").expect_err("unknown backend").to_string();
    assert!(
        unknown.contains("opengl") && unknown.contains("cpu"),
        "{unknown}"
    );
}

#[test]
fn buffers_are_reused_while_the_agent_count_stays() {
    let raycasters = [SceneRaycaster::new(&wall_scene(2.0, [0.5; 3]))];
    let config = RenderConfig::default();
    let mut buffers = PanoramaBuffers::new();
    let cameras = [camera_at_origin(0.0), camera_at_origin(1.0)];
    render_panoramas(&raycasters, &cameras, &config, 0, &mut buffers);
    let (rgb, depth) = (buffers.rgb().as_ptr(), buffers.depth().as_ptr());
    render_panoramas(&raycasters, &cameras, &config, 1, &mut buffers);
    assert_eq!(
        (rgb, depth),
        (buffers.rgb().as_ptr(), buffers.depth().as_ptr())
    );
    assert_eq!(buffers.agent_count(), 2);
    assert!(raycasters[0].memory_bytes() > 0);
}

#[cfg(target_arch = "x86_64")]
#[test]
fn the_avx2_build_renders_the_same_pixels_as_the_portable_build() {
    use super::panorama_renderer::ViewRequest;
    use super::sensor_noise::NoiseStream;
    if !std::arch::is_x86_feature_detected!("avx2") {
        return;
    }
    let scene = house(8);
    let raycaster = SceneRaycaster::new(&scene);
    let config = RenderConfig {
        rgb_resolution: 24,
        depth_resolution: 40,
        ..RenderConfig::default()
    };
    for camera in room_cameras(&scene) {
        for sub_view in [0, 3, 8] {
            let request = ViewRequest {
                raycaster: &raycaster,
                camera: &camera,
                sub_view,
                config: &config,
                noise: NoiseStream {
                    step: 0,
                    agent: 0,
                    sub_view: 0,
                },
            };
            let mut portable = (vec![0u8; 24 * 24 * 3], vec![0f32; 40 * 40]);
            let mut vectorised = portable.clone();
            request.render_portable(&mut ViewCaster::default(), &mut portable.0, &mut portable.1);
            // SAFETY: the CPU supports AVX2, as checked above.
            unsafe {
                request.render_with_avx2(
                    &mut ViewCaster::default(),
                    &mut vectorised.0,
                    &mut vectorised.1,
                )
            };
            assert_eq!(portable, vectorised);
        }
    }
}

#[test]
fn l_shaped_and_courtyard_houses_are_closed_to_every_camera_ray() {
    use crate::scene::LayoutFamily;
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    for family in [LayoutFamily::LShaped, LayoutFamily::Courtyard] {
        let seed = (0..)
            .find(|&seed| LayoutFamily::of_seed(seed) == family)
            .expect("every family has seeds");
        let scene = house(seed);
        let raycaster = SceneRaycaster::new(&scene);
        // Seen from inside, the outline's notch or courtyard is behind walls: every ray from
        // every room, in any direction, hits the house within its bounding box.
        for room in &scene.rooms {
            let center = room.bounds.center();
            let origin = Vec3::new(center.x, 1.25, center.y);
            for _ in 0..200 {
                let direction = Vec3::new(
                    rng.random::<f32>() - 0.5,
                    rng.random::<f32>() - 0.5,
                    rng.random::<f32>() - 0.5,
                )
                .normalize();
                let hit = raycaster
                    .cast_ray(origin, direction, f32::INFINITY)
                    .unwrap_or_else(|| panic!("{family:?}: a ray from {room:?} escapes"));
                let point = origin + direction * hit.distance;
                assert!(
                    scene
                        .bounds
                        .expanded(1e-3)
                        .contains(Vec2::new(point.x, point.z)),
                    "{family:?}: {point} outside the house"
                );
            }
        }
    }
}
