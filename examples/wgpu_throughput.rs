//! Measures how many panoramic sub-views per second a render backend makes: `--agents` agents
//! (12 sub-views each, RGB-D at `--resolution`²) at seeded navigable points of one generated
//! house, rendered `--steps` times after one warm-up step. Prints one JSON object: the adapter,
//! the shape, `sub_views_per_s`, and for wgpu the time split per step (upload, encode, render, readback), submissions and draw calls.
//!
//! Run it with
//! `cargo run --release -p vxn-engine --example wgpu_throughput -- --agents 1024 --resolution 64`.
//! Exits with status 2 and a message when the wgpu backend finds no adapter.

use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use glam::Vec3;
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use vxn_components::{AgentBody, SceneSplit};
use vxn_systems::navigation::{NavigationConfig, NavigationGrid};
use vxn_systems::render::{
    ObservationRenderer, PanoramaBuffers, PanoramaCamera, RenderBackend, RenderConfig, WgpuStats,
};
use vxn_systems::scene::{HouseConfig, generate_house};

#[derive(Parser)]
struct Arguments {
    /// Agents per step.
    #[arg(long, default_value_t = 1024)]
    agents: usize,
    /// Width and height of every RGB and depth sub-view, pixels.
    #[arg(long, default_value_t = 64)]
    resolution: u32,
    /// Timed steps (after one warm-up step), at least 1.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..))]
    steps: u32,
    /// `wgpu` or `cpu`.
    #[arg(long, default_value = "wgpu")]
    backend: String,
    /// Seed of the house and of the cameras.
    #[arg(long, default_value_t = 1)]
    seed: u64,
}

fn main() -> ExitCode {
    let arguments = Arguments::parse();
    let backend = match arguments.backend.as_str() {
        "wgpu" => RenderBackend::Wgpu,
        "cpu" => RenderBackend::Cpu,
        other => {
            eprintln!("unknown backend {other:?}: expected wgpu or cpu");
            return ExitCode::FAILURE;
        }
    };
    let config = RenderConfig {
        backend,
        rgb_resolution: arguments.resolution,
        depth_resolution: arguments.resolution,
        ..RenderConfig::default()
    };
    if let Err(error) = config.validate() {
        eprintln!("bad sensor setting: {}", error.within("render"));
        return ExitCode::FAILURE;
    }
    let scene = generate_house(
        &HouseConfig::default(),
        "throughput_house".into(),
        SceneSplit::Train,
        arguments.seed,
    );
    let body = AgentBody::default();
    let grid = NavigationGrid::from_scene(&scene, &body, &NavigationConfig::default())
        .expect("the default navigation settings are valid");
    let island = grid
        .largest_island()
        .expect("the house has navigable space");
    let mut rng = Pcg64Mcg::seed_from_u64(arguments.seed);
    let cameras: Vec<_> = (0..arguments.agents)
        .map(|_| {
            let point = grid.sample_point(island, &mut rng);
            PanoramaCamera {
                scene: 0,
                position: Vec3::new(point.x, body.camera_height, point.y),
                yaw: rng.random_range(0.0..std::f32::consts::TAU),
            }
        })
        .collect();
    let mut renderer = match ObservationRenderer::new(backend, std::slice::from_ref(&scene)) {
        Ok(renderer) => renderer,
        Err(error) => {
            eprintln!("{error}");
            return ExitCode::from(2);
        }
    };
    let adapter = match &renderer {
        ObservationRenderer::Cpu(_) => format!("cpu ({} threads)", rayon::current_num_threads()),
        ObservationRenderer::Wgpu(wgpu) => wgpu.adapter_name().to_owned(),
    };
    let mut buffers = PanoramaBuffers::new();
    let mut split = WgpuStats::default();
    let mut seconds = 0.0;
    for step in 0..=arguments.steps {
        let start = Instant::now();
        if let Err(error) = renderer.render_panoramas(&cameras, &config, 0, &mut buffers) {
            eprintln!("{error}");
            return ExitCode::FAILURE;
        }
        // Step 0 warms up (allocations, shader compilation) and is not timed.
        if step > 0 {
            seconds += start.elapsed().as_secs_f64();
            if let ObservationRenderer::Wgpu(wgpu) = &renderer {
                let stats = wgpu.stats();
                split.upload += stats.upload;
                split.encode += stats.encode;
                split.render += stats.render;
                split.readback += stats.readback;
                split.draw_calls = stats.draw_calls;
                split.submissions = stats.submissions;
                split.triangles_drawn = stats.triangles_drawn;
            }
        }
    }
    let steps = f64::from(arguments.steps);
    let sub_views = (arguments.agents * vxn_components::SUB_VIEW_COUNT) as f64;
    let mut report = serde_json::json!({
        "backend": arguments.backend,
        "adapter": adapter,
        "agents": arguments.agents,
        "resolution": arguments.resolution,
        "triangles": scene.mesh.triangles.len(),
        "steps": arguments.steps,
        "sub_views_per_step": sub_views,
        "seconds_per_step": seconds / steps,
        "sub_views_per_s": sub_views * steps / seconds,
    });
    if backend == RenderBackend::Wgpu {
        report["upload_s_per_step"] = (split.upload.as_secs_f64() / steps).into();
        report["encode_s_per_step"] = (split.encode.as_secs_f64() / steps).into();
        report["render_s_per_step"] = (split.render.as_secs_f64() / steps).into();
        report["readback_s_per_step"] = (split.readback.as_secs_f64() / steps).into();
        report["submissions_per_step"] = split.submissions.into();
        report["draw_calls_per_step"] = split.draw_calls.into();
        report["triangles_drawn_per_step"] = split.triangles_drawn.into();
    }
    println!("{report}");
    ExitCode::SUCCESS
}
