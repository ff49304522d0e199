//! Criterion benchmark of the core step: 4096 parallel episodes of all four tasks, random policy,
//! no sensors, on streamed training episodes (the `bench-core` scenario's setting).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use vxn_engine::scenario::Scenario;
use vxn_engine::simulation::Engine;

fn core_step(criterion: &mut Criterion) {
    let scenario = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../scenarios/bench-core.toml"
    )))
    .expect("the shipped scenario is valid");
    let slots = scenario.bench.parallel_episodes;
    let mut engine = Engine::from_scenario(&scenario)
        .slots(slots)
        .tasks(&scenario.bench.tasks)
        .policy(scenario.bench.policy.clone())
        .locomotion(scenario.bench.locomotion)
        .build()
        .expect("the shipped scenario builds on the CPU");
    for _ in 0..scenario.bench.warmup_steps {
        engine.step().expect("the core step has no fallible system");
    }
    let mut group = criterion.benchmark_group("core");
    group.throughput(Throughput::Elements(u64::from(slots)));
    group.bench_function("step_4096_agents", |bencher| {
        bencher.iter(|| engine.step().expect("the core step has no fallible system"))
    });
    group.finish();
}

criterion_group!(benches, core_step);
criterion_main!(benches);
