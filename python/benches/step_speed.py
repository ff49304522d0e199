"""Stepping from Python against the engine's own bench, measured in one run.

For each scenario this runs `vxn-engine bench SCENARIO --json` (the engine stepping itself with
its random policy) and then the same scenario's slots through `vxn.VectorEnv` with a numpy
random policy, for the same warm-up and measured steps, and prints both agent-steps/s and their
ratio. Build both in release mode first:

    cargo build --release
    pip install ./python
    python python/benches/step_speed.py            # bench-core and bench-rgbd-32
    python python/benches/step_speed.py scenarios/bench-core.toml --engine target/release/vxn-engine
"""

import argparse
import json
import pathlib
import subprocess
import time
import tomllib

import numpy as np

import vxn


def engine_figure(engine: pathlib.Path, scenario: pathlib.Path) -> float:
    output = subprocess.run(
        [str(engine), "bench", str(scenario), "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    return json.loads(output.stdout)["agent_steps_per_s"]


def python_figure(scenario: pathlib.Path) -> float:
    bench = tomllib.loads(scenario.read_text()).get("bench", {})
    steps = bench.get("steps", 100)
    warmup = max(bench.get("warmup_steps", 3), 1)
    env = vxn.VectorEnv(scenario)
    env.reset()
    rng = np.random.default_rng(1)
    # The first reset stepped once; the engine's bench counts that step as warm-up too.
    for _ in range(warmup - 1):
        env.step(rng.integers(0, vxn.ACTION_COUNT, size=env.num_envs))
    agent_steps = 0
    started = time.perf_counter()
    for _ in range(steps):
        active = env._simulator.active()
        env.step(rng.integers(0, vxn.ACTION_COUNT, size=env.num_envs))
        agent_steps += int(active.sum())
    seconds = time.perf_counter() - started
    env.close()
    return agent_steps / seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenarios",
        nargs="*",
        type=pathlib.Path,
        default=[pathlib.Path("scenarios/bench-core.toml"), pathlib.Path("scenarios/bench-rgbd-32.toml")],
    )
    parser.add_argument("--engine", type=pathlib.Path, default=pathlib.Path("target/release/vxn-engine"))
    arguments = parser.parse_args()
    print(f"{'scenario':28} {'engine bench':>14} {'python':>14} {'ratio':>7}")
    for scenario in arguments.scenarios:
        rust = engine_figure(arguments.engine, scenario)
        python = python_figure(scenario)
        print(f"{str(scenario):28} {rust:14,.0f} {python:14,.0f} {python / rust:7.3f}")


if __name__ == "__main__":
    main()
