//! Criterion benchmark of the CPU ray caster alone: full panoramas (12 sub-views of 64² and of
//! 32² RGB-D, one shared ray per pixel) of 64 agents standing at seeded free spots of one
//! generated house. Throughput is in rays, so criterion reports rays per second, and the two
//! resolutions show whether small sub-views cost more per ray.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vxn_components::{AgentBody, Scene, SceneSplit};
use vxn_systems::render::{
    PanoramaBuffers, PanoramaCamera, RenderConfig, SceneRaycaster, render_panoramas,
};
use vxn_systems::scene::{HouseConfig, generate_house};

/// Agents rendered per iteration.
const AGENTS: usize = 64;
/// Cameras stay at least this far from every piece of furniture, metres.
const CLEARANCE: f32 = 0.3;

/// Seeded cameras at camera height in the rooms of `scene`, clear of furniture.
fn cameras(scene: &Scene, count: usize, seed: u64) -> Vec<PanoramaCamera> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let height = AgentBody::default().camera_height;
    let mut cameras = Vec::with_capacity(count);
    while cameras.len() < count {
        let room = &scene.rooms[rng.random_range(0..scene.rooms.len())];
        let inner = room.bounds.expanded(-CLEARANCE);
        let point = inner.min + inner.size() * Vec2::new(rng.random(), rng.random());
        let clear = scene
            .objects
            .iter()
            .all(|object| object.footprint_distance(point) > CLEARANCE);
        if clear {
            cameras.push(PanoramaCamera {
                scene: 0,
                position: Vec3::new(point.x, height, point.y),
                yaw: rng.random_range(0.0..std::f32::consts::TAU),
            });
        }
    }
    cameras
}

fn ray_caster(criterion: &mut Criterion) {
    let scene = generate_house(
        &HouseConfig::default(),
        "bench_house".into(),
        SceneSplit::Train,
        1,
    );
    let raycasters = [SceneRaycaster::new(&scene)];
    let cameras = cameras(&scene, AGENTS, 2);
    let mut group = criterion.benchmark_group("ray_caster");
    for resolution in [64, 32] {
        let config = RenderConfig {
            rgb_resolution: resolution,
            depth_resolution: resolution,
            ..RenderConfig::default()
        };
        let mut buffers = PanoramaBuffers::new();
        let rays = render_panoramas(&raycasters, &cameras, &config, 0, &mut buffers).rays_cast;
        group.throughput(Throughput::Elements(rays));
        group.bench_function(
            format!(
                "panoramas_{AGENTS}_agents_{resolution}px_{}_triangles",
                raycasters[0].triangle_count()
            ),
            |bencher| {
                bencher.iter(|| render_panoramas(&raycasters, &cameras, &config, 0, &mut buffers))
            },
        );
    }
    group.finish();
    criterion.bench_function("scene_raycaster_build", |bencher| {
        bencher.iter(|| SceneRaycaster::new(&scene))
    });
}

criterion_group!(benches, ray_caster);
criterion_main!(benches);
