//! Criterion benchmark of the wgpu renderer alone: full panoramas (12 sub-views of 64² RGB-D) of
//! 64 agents at seeded navigable points of one generated house, on whatever adapter wgpu finds.
//! Throughput is in sub-views, so criterion reports sub-views per second. Without an adapter the
//! benchmark says so and measures nothing.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vxn_components::{AgentBody, SUB_VIEW_COUNT, SceneSplit};
use vxn_systems::navigation::{NavigationConfig, NavigationGrid};
use vxn_systems::render::{PanoramaBuffers, PanoramaCamera, RenderConfig, WgpuRenderer};
use vxn_systems::scene::{HouseConfig, generate_house};

/// Agents rendered per iteration.
const AGENTS: usize = 64;

fn wgpu_renderer(criterion: &mut Criterion) {
    let mut renderer = match WgpuRenderer::new() {
        Ok(renderer) => renderer,
        Err(error) => {
            eprintln!("skipping the wgpu renderer benchmark: {error}");
            return;
        }
    };
    let scene = generate_house(
        &HouseConfig::default(),
        "bench_house".into(),
        SceneSplit::Train,
        1,
    );
    renderer
        .load_scenes(std::slice::from_ref(&scene))
        .expect("the benchmark house has no textures");
    let body = AgentBody::default();
    let grid = NavigationGrid::from_scene(&scene, &body, &NavigationConfig::default())
        .expect("the default navigation settings are valid");
    let island = grid
        .largest_island()
        .expect("the house has navigable space");
    let mut rng = Pcg64Mcg::seed_from_u64(2);
    let cameras: Vec<_> = (0..AGENTS)
        .map(|_| {
            let point = grid.sample_point(island, &mut rng);
            PanoramaCamera {
                scene: 0,
                position: Vec3::new(point.x, body.camera_height, point.y),
                yaw: rng.random_range(0.0..std::f32::consts::TAU),
            }
        })
        .collect();
    let config = RenderConfig::default();
    let mut buffers = PanoramaBuffers::new();
    let mut render = move || {
        renderer
            .render_panoramas(&cameras, &config, 0, &mut buffers)
            .expect("the wgpu renderer renders")
    };
    render();
    let mut group = criterion.benchmark_group("wgpu_renderer");
    group.sample_size(10);
    group.throughput(Throughput::Elements((AGENTS * SUB_VIEW_COUNT) as u64));
    group.bench_function(
        format!(
            "panoramas_{AGENTS}_agents_64px_{}_triangles",
            scene.mesh.triangles.len()
        ),
        |bencher| bencher.iter(&mut render),
    );
    group.finish();
}

criterion_group!(benches, wgpu_renderer);
criterion_main!(benches);
