//! Tests of the wgpu backend. Those that need an adapter run on whatever wgpu finds (Mesa's
//! lavapipe in CI); without one they are skipped with a line saying so, or fail under CI.

use std::sync::Arc;

use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vxn_components::{
    AgentBody, Material, Pattern, Rect, SUB_VIEW_COUNT, Scene, SceneSplit, SemanticClass, Texture,
    TriangleLabel, TriangleMesh,
};

use super::tests::{add_box, geometry_scene, map_quads, textured_material};
use super::wgpu_batch::{AtlasLayout, BatchLimits};
use super::*;
use crate::navigation::{NavigationConfig, NavigationGrid};
use crate::scene::{HouseConfig, generate_house};
use crate::system_packages::skip_or_fail_without;

/// The wgpu renderer for a test, or `None` when there is no adapter: then the test is skipped
/// with a line naming Mesa's lavapipe, or fails under CI (see [`skip_or_fail_without`]).
fn renderer_or_skip() -> Option<WgpuRenderer> {
    match WgpuRenderer::new() {
        Ok(renderer) => Some(renderer),
        Err(error) => {
            skip_or_fail_without("mesa-vulkan-drivers", &error);
            None
        }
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

/// `count` cameras at the default camera height at seeded navigable points of `scene`, with
/// seeded headings.
fn navigable_cameras(scene: &Scene, count: usize, seed: u64) -> Vec<PanoramaCamera> {
    let body = AgentBody::default();
    let grid = NavigationGrid::from_scene(scene, &body, &NavigationConfig::default()).unwrap();
    let island = grid
        .largest_island()
        .expect("the house has navigable space");
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    (0..count)
        .map(|_| {
            let point = grid.sample_point(island, &mut rng);
            PanoramaCamera {
                scene: 0,
                position: Vec3::new(point.x, body.camera_height, point.y),
                yaw: rng.random_range(0.0..std::f32::consts::TAU),
            }
        })
        .collect()
}

/// How far apart two renderings of the same views are.
#[derive(Debug)]
struct Agreement {
    /// Share of depth pixels within max(1 cm, 1 %) of each other.
    depth_within_tolerance: f64,
    /// Mean absolute difference of the RGB channels, 8-bit levels.
    rgb_mean_absolute_difference: f64,
}

/// Asserts that the CPU and wgpu renderings of the same views, described by `what`, agree: 99 %
/// of depths within tolerance and RGB channels apart by at most 3 levels on average.
fn assert_backends_agree(cpu: &PanoramaBuffers, gpu: &PanoramaBuffers, what: &str) {
    let agreement = agreement(cpu, gpu);
    eprintln!("cpu and wgpu, {what}: {agreement:?}");
    assert!(agreement.depth_within_tolerance >= 0.99, "{agreement:?}");
    assert!(
        agreement.rgb_mean_absolute_difference <= 3.0,
        "{agreement:?}"
    );
}

fn agreement(cpu: &PanoramaBuffers, gpu: &PanoramaBuffers) -> Agreement {
    assert_eq!(cpu.rgb_shape(), gpu.rgb_shape());
    assert_eq!(cpu.depth_shape(), gpu.depth_shape());
    let within = cpu
        .depth()
        .iter()
        .zip(gpu.depth())
        .filter(|(cpu, gpu)| (*cpu - *gpu).abs() <= (0.01 * cpu.abs()).max(0.01))
        .count();
    let difference: u64 = cpu
        .rgb()
        .iter()
        .zip(gpu.rgb())
        .map(|(cpu, gpu)| u64::from(cpu.abs_diff(*gpu)))
        .sum();
    Agreement {
        depth_within_tolerance: within as f64 / cpu.depth().len().max(1) as f64,
        rgb_mean_absolute_difference: difference as f64 / cpu.rgb().len().max(1) as f64,
    }
}

/// Whether two renderings of the same views by the wgpu backend at different places in the
/// atlas agree as rasterisation allows: interpolation relative to the tile's position moves
/// depths by float rounding only (under a relative 2 · 10⁻⁴), and a pixel centre on a triangle edge may
/// fall to either triangle, which changes a few RGB channels (at most 1 in 1,000).
fn agree_up_to_rounding(first: (&[u8], &[f32]), second: (&[u8], &[f32])) {
    let (first_rgb, first_depth) = first;
    let (second_rgb, second_depth) = second;
    assert_eq!(first_rgb.len(), second_rgb.len());
    assert_eq!(first_depth.len(), second_depth.len());
    let rgb = first_rgb
        .iter()
        .zip(second_rgb)
        .filter(|(a, b)| a != b)
        .count();
    assert!(
        rgb * 1000 <= first_rgb.len(),
        "{rgb} of {} channels differ",
        first_rgb.len()
    );
    let worst = first_depth
        .iter()
        .zip(second_depth)
        .map(|(a, b)| (a - b).abs() / a.max(1.0))
        .fold(0.0, f32::max);
    eprintln!("{rgb} channels differ, depths by at most {worst:e} (relative)");
    assert!(worst <= 2e-4, "depths differ by up to {worst:e} (relative)");
}

/// Renders `cameras` in `scene` with both backends through [`ObservationRenderer`].
fn render_both(
    renderer: WgpuRenderer,
    scene: &Scene,
    cameras: &[PanoramaCamera],
    config: &RenderConfig,
) -> (PanoramaBuffers, PanoramaBuffers) {
    let mut cpu = ObservationRenderer::new(RenderBackend::Cpu, std::slice::from_ref(scene))
        .expect("the CPU backend always starts");
    let mut renderer = renderer;
    renderer
        .load_scenes(std::slice::from_ref(scene))
        .expect("the test scene's textures fit on the adapter");
    let mut gpu = ObservationRenderer::Wgpu(Box::new(renderer));
    assert_eq!(
        (cpu.backend(), gpu.backend()),
        (RenderBackend::Cpu, RenderBackend::Wgpu)
    );
    let mut cpu_buffers = PanoramaBuffers::new();
    let mut gpu_buffers = PanoramaBuffers::new();
    cpu.render_panoramas(cameras, config, 0, &mut cpu_buffers)
        .expect("the CPU backend never fails");
    gpu.render_panoramas(cameras, config, 0, &mut gpu_buffers)
        .expect("the wgpu backend renders");
    (cpu_buffers, gpu_buffers)
}

#[test]
fn cpu_and_wgpu_agree_on_a_generated_house() {
    let Some(renderer) = renderer_or_skip() else {
        return;
    };
    let scene = house(3);
    let cameras = navigable_cameras(&scene, 16, 5);
    let (cpu, gpu) = render_both(renderer, &scene, &cameras, &RenderConfig::default());
    assert_backends_agree(&cpu, &gpu, "16 agents, 64²");
}

#[test]
fn cpu_and_wgpu_agree_with_separate_resolutions_and_no_ceiling_lights() {
    let Some(renderer) = renderer_or_skip() else {
        return;
    };
    let scene = house(4);
    let cameras = navigable_cameras(&scene, 4, 6);
    let config = RenderConfig {
        rgb_resolution: 40,
        depth_resolution: 24,
        horizontal_fov_degrees: 70.0,
        depth_max: 4.0,
        ceiling_lights: false,
        ..RenderConfig::default()
    };
    let (cpu, gpu) = render_both(renderer, &scene, &cameras, &config);
    assert_backends_agree(&cpu, &gpu, "4 agents, RGB 40², depth 24²");
    assert!(gpu.depth().iter().all(|depth| (0.0..=4.0).contains(depth)));
}

/// A box room 5 m × 2.7 m × 4.5 m around the origin, every face showing an 8 × 8 texture of
/// seeded colours three and a half times across, wrapping.
fn textured_room(seed: u64) -> Scene {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let texture = Texture {
        width: 8,
        height: 8,
        texels: (0..64)
            .map(|_| std::array::from_fn(|_| rng.random_range(0..=255u8)))
            .collect(),
    };
    let mut mesh = TriangleMesh::default();
    add_box(
        &mut mesh,
        Vec3::new(-2.0, -1.5, -2.5),
        Vec3::new(3.0, 1.2, 2.0),
        0,
    );
    map_quads(&mut mesh, 3.5, Vec2::new(-0.25, 0.5));
    Scene {
        textures: Arc::from([texture]),
        ..geometry_scene(mesh, vec![textured_material([0.9, 0.85, 0.8])])
    }
}

#[test]
fn cpu_and_wgpu_agree_on_a_textured_room() {
    let Some(renderer) = renderer_or_skip() else {
        return;
    };
    let scene = textured_room(11);
    let cameras = [(Vec3::ZERO, 0.3), (Vec3::new(1.5, 0.2, -1.0), 2.0)].map(|(position, yaw)| {
        PanoramaCamera {
            scene: 0,
            position,
            yaw,
        }
    });
    let (cpu, gpu) = render_both(renderer, &scene, &cameras, &RenderConfig::default());
    assert_backends_agree(&cpu, &gpu, "textured room, 2 agents, 64²");
    // The texture shows: the views hold many distinct colours, not one per face.
    let colours: std::collections::HashSet<&[u8]> = gpu.rgb().chunks_exact(3).collect();
    assert!(colours.len() > 100, "{} colours", colours.len());
}

#[test]
fn textures_larger_than_a_storage_buffer_are_an_error_that_keeps_the_loaded_scenes() {
    let Some(mut renderer) = renderer_or_skip() else {
        return;
    };
    // The room's 64 texels take 256 bytes.
    renderer.max_texel_bytes = 255;
    let error = renderer
        .load_scenes(&[textured_room(1)])
        .expect_err("the texels exceed the limit");
    assert!(
        matches!(
            error,
            RenderError::TexturesTooLarge {
                bytes: 256,
                limit: 255,
                ..
            }
        ),
        "{error}"
    );
    assert!(error.to_string().contains("backend = \"cpu\""), "{error}");
    assert_eq!(renderer.scene_count(), 0);
    renderer.max_texel_bytes = 256;
    renderer
        .load_scenes(&[textured_room(1)])
        .expect("the texels fit exactly");
    assert_eq!(renderer.scene_count(), 1);
}

/// A scene of one square wall of `albedo`, 4 m wide, facing +z at z = −`distance`.
fn wall_scene(distance: f32, albedo: [f32; 3]) -> Scene {
    let (half, z) = (2.0, -distance);
    let label = TriangleLabel {
        class: SemanticClass::Wall,
        material: 0,
        instance: None,
    };
    let mesh = TriangleMesh {
        positions: vec![
            Vec3::new(-half, -half, z),
            Vec3::new(half, -half, z),
            Vec3::new(half, half, z),
            Vec3::new(-half, half, z),
        ],
        texture_coordinates: Vec::new(),
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        labels: vec![label, label],
    };
    Scene {
        name: "wall".into(),
        split: SceneSplit::Train,
        seed: 0,
        bounds: Rect::new(Vec2::splat(-half), Vec2::splat(half)),
        wall_height: 2.0,
        rooms: Vec::new(),
        doors: Vec::new(),
        objects: Vec::new(),
        materials: vec![Material {
            name: "wall".into(),
            albedo,
            pattern: Pattern::Solid,
            absorption: [0.0; 6],
            scattering: 0.0,
        }],
        textures: Arc::default(),
        mesh,
    }
}

#[test]
fn a_wall_reads_its_perpendicular_distance_in_every_pixel_and_the_cpu_colour() {
    let Some(mut renderer) = renderer_or_skip() else {
        return;
    };
    let scene = wall_scene(1.5, [0.8, 0.3, 0.2]);
    renderer
        .load_scenes(std::slice::from_ref(&scene))
        .expect("scenes without textures always load");
    let camera = PanoramaCamera {
        scene: 0,
        position: Vec3::ZERO,
        yaw: 0.0,
    };
    let config = RenderConfig {
        rgb_resolution: 16,
        depth_resolution: 16,
        ..RenderConfig::default()
    };
    let gpu = renderer
        .render_view(&camera, 0, &config, 0, 0)
        .expect("the wgpu backend renders");
    for depth in &gpu.depth {
        assert!((depth - 1.5).abs() < 1e-4, "depth {depth}, expected 1.5");
    }
    let cpu = render_view(&SceneRaycaster::new(&scene), &camera, 0, &config, 0, 0);
    for (cpu, gpu) in cpu.rgb.iter().zip(&gpu.rgb) {
        assert!(cpu.abs_diff(*gpu) <= 1, "cpu {cpu}, wgpu {gpu}");
    }
    // Sub-view 6 looks backwards at nothing: black, at the depth limit.
    let behind = renderer
        .render_view(&camera, 6, &config, 0, 0)
        .expect("the wgpu backend renders");
    assert!(behind.rgb.iter().all(|channel| *channel == 0));
    assert!(behind.depth.iter().all(|depth| *depth == config.depth_max));
}

#[test]
fn views_draw_only_the_clusters_their_frustum_reaches() {
    let Some(mut renderer) = renderer_or_skip() else {
        return;
    };
    // The wall spans 53° either side of the heading, each 90° sub-view 45° either side of its
    // own direction, 30° · k to the left.
    renderer
        .load_scenes(&[wall_scene(1.5, [0.5; 3])])
        .expect("scenes without textures always load");
    let camera = PanoramaCamera {
        scene: 0,
        position: Vec3::ZERO,
        yaw: 0.0,
    };
    let views: Vec<_> = (0..SUB_VIEW_COUNT)
        .map(|sub_view| (camera::ViewCamera::of_sub_view(&camera, sub_view, 1.0), 0))
        .collect();
    let draws = renderer.scenes.cull(&views, 1e-3);
    let drawing: Vec<_> = (0..SUB_VIEW_COUNT)
        .filter(|&view| !draws.of_view(view).is_empty())
        .collect();
    assert_eq!(drawing, [0, 1, 2, 3, 9, 10, 11]);
    assert_eq!(draws.of_view(0), std::slice::from_ref(&(0..6)));
}

#[test]
fn a_single_view_matches_the_same_sub_view_of_the_panorama() {
    let Some(mut renderer) = renderer_or_skip() else {
        return;
    };
    let scene = house(5);
    renderer
        .load_scenes(std::slice::from_ref(&scene))
        .expect("scenes without textures always load");
    let cameras = navigable_cameras(&scene, 3, 7);
    let config = RenderConfig::default();
    let mut buffers = PanoramaBuffers::new();
    renderer
        .render_panoramas(&cameras, &config, 0, &mut buffers)
        .expect("the wgpu backend renders");
    for (agent, sub_view) in [(0, 0), (1, 5), (2, 11)] {
        let image = renderer
            .render_view(&cameras[agent], sub_view, &config, 0, agent as u32)
            .expect("the wgpu backend renders");
        agree_up_to_rounding(
            (&image.rgb, &image.depth),
            (
                buffers.rgb_view(agent, sub_view),
                buffers.depth_view(agent, sub_view),
            ),
        );
    }
}

#[test]
fn small_atlases_in_several_chunks_render_the_same_images() {
    let Some(mut renderer) = renderer_or_skip() else {
        return;
    };
    let scene = house(6);
    renderer
        .load_scenes(std::slice::from_ref(&scene))
        .expect("scenes without textures always load");
    let cameras = navigable_cameras(&scene, 2, 8);
    let config = RenderConfig {
        rgb_resolution: 20,
        depth_resolution: 20,
        ..RenderConfig::default()
    };
    let mut one_atlas = PanoramaBuffers::new();
    renderer
        .render_panoramas(&cameras, &config, 0, &mut one_atlas)
        .expect("the wgpu backend renders");
    // Atlases of 3 × 2 tiles: 24 views in 4 chunks.
    renderer.limits = BatchLimits {
        max_side: 60,
        max_pixels: 6 * 400,
    };
    renderer.panorama_batch = None;
    let mut chunked = PanoramaBuffers::new();
    renderer
        .render_panoramas(&cameras, &config, 0, &mut chunked)
        .expect("the wgpu backend renders");
    agree_up_to_rounding(
        (one_atlas.rgb(), one_atlas.depth()),
        (chunked.rgb(), chunked.depth()),
    );
}

#[test]
fn noise_is_seeded_and_modalities_that_are_off_stay_empty() {
    let Some(mut renderer) = renderer_or_skip() else {
        return;
    };
    let scene = house(7);
    renderer
        .load_scenes(std::slice::from_ref(&scene))
        .expect("scenes without textures always load");
    let cameras = navigable_cameras(&scene, 2, 9);
    let noisy = RenderConfig {
        rgb_resolution: 16,
        depth: false,
        noise: Some(SensorNoise::default()),
        ..RenderConfig::default()
    };
    let render = |renderer: &mut WgpuRenderer, config: &RenderConfig| {
        let mut buffers = PanoramaBuffers::new();
        renderer
            .render_panoramas(&cameras, config, 3, &mut buffers)
            .expect("the wgpu backend renders");
        buffers
    };
    let first = render(&mut renderer, &noisy);
    assert_eq!(first, render(&mut renderer, &noisy));
    assert!(first.depth().is_empty());
    assert_eq!(first.depth_shape(), [2, SUB_VIEW_COUNT, 0, 0]);
    let clean = render(
        &mut renderer,
        &RenderConfig {
            noise: None,
            ..noisy.clone()
        },
    );
    assert_ne!(first.rgb(), clean.rgb());
    let depth_only = render(
        &mut renderer,
        &RenderConfig {
            rgb: false,
            depth: true,
            noise: None,
            ..noisy
        },
    );
    assert!(depth_only.rgb().is_empty());
    assert_eq!(depth_only.depth().len(), 2 * SUB_VIEW_COUNT * 64 * 64);
}

#[test]
fn atlases_hold_every_view_within_their_limits() {
    for (resolution, views, max_side, max_pixels) in [
        (64, 12_288, 4096, 1 << 24),
        (224, 12, 4096, 1 << 24),
        (256, 12_288, 4096, 1 << 24),
        (7, 5, 20, 1000),
        (4096, 3, 4096, 1 << 24),
        (64, 1, 4096, 1 << 24),
    ] {
        let layout = AtlasLayout::new(resolution, views, max_side, max_pixels);
        let (width, height) = layout.size();
        assert!(width <= max_side.max(resolution) && height <= max_side.max(resolution));
        assert!(
            u64::from(width) * u64::from(height) <= max_pixels.max(u64::from(resolution).pow(2))
        );
        assert!(layout.tiles() >= 1 && layout.tiles() <= views.max(layout.tiles_across));
        // Tiles do not overlap and lie inside the atlas.
        let corners: std::collections::HashSet<_> = (0..layout.tiles())
            .map(|tile| layout.tile_corner(tile))
            .collect();
        assert_eq!(corners.len(), layout.tiles() as usize);
        assert!(
            corners
                .iter()
                .all(|&(x, y)| x + resolution <= width && y + resolution <= height)
        );
    }
    // 64² views fill 4096² atlases: 4096 views each.
    assert_eq!(AtlasLayout::new(64, 12_288, 4096, 1 << 24).tiles(), 4096);
    // A few views take an atlas no larger than they need.
    assert_eq!(AtlasLayout::new(64, 12, 4096, 1 << 24).size(), (768, 64));
}

#[test]
fn a_missing_adapter_suggests_the_cpu_backend() {
    let message = RenderError::NoAdapter {
        details: "no Vulkan driver".into(),
    }
    .to_string();
    assert!(message.contains("no GPU or Vulkan adapter"), "{message}");
    assert!(message.contains("backend = \"cpu\""), "{message}");
}

#[test]
fn renderers_can_be_shared_between_threads() {
    fn shareable<T: Send + Sync>() {}
    shareable::<WgpuRenderer>();
    shareable::<ObservationRenderer>();
}
