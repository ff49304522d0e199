//! Criterion benchmark of the core step: 4096 parallel episodes of all four tasks, random policy,
//! no sensors, on streamed training episodes (the `bench-core` scenario's setting).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vxn_engine::episode_sets::training_source;
use vxn_engine::scenario::Scenario;
use vxn_engine::simulation::{Engine, EngineSettings, WorldData};

fn core_step(criterion: &mut Criterion) {
    let scenario = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/bench-core.toml"
    )))
    .expect("the shipped scenario is valid");
    let world = WorldData::build(&scenario);
    let source =
        training_source(&scenario, &world, &scenario.bench.tasks).expect("train scenes have goals");
    let slots = scenario.bench.parallel_episodes;
    let policy = scenario
        .bench
        .policy
        .build(&scenario, slots as usize, &scenario.bench.tasks)
        .expect("the scenario's policy is built in");
    let settings = EngineSettings {
        slots,
        seed: scenario.seed,
        locomotion: scenario.bench.locomotion,
        source,
        policy,
    };
    let mut engine =
        Engine::new(&scenario, world, settings).expect("the CPU renderer needs no device");
    for _ in 0..scenario.bench.warmup_steps {
        engine.step();
    }
    let mut group = criterion.benchmark_group("core");
    group.throughput(Throughput::Elements(u64::from(slots)));
    group.bench_function("step_4096_agents", |bencher| bencher.iter(|| engine.step()));
    group.finish();
}

criterion_group!(benches, core_step);
criterion_main!(benches);
