"""Stepping from Python against the engine's own bench, measured in one run.

For each scenario this runs `vxn-engine bench SCENARIO --json` (the engine stepping itself with
its random policy) and then the same scenario's slots through `vxn.VectorEnv` with a numpy
random policy, for the same warm-up and measured steps, and prints both agent-steps/s, their
ratio, and how much of each step the engine's step sets take (the rest is the time around them:
the bench loop, or Python and the bindings). Build both in release mode first:

    cargo build --release
    pip install ./python
    python python/benches/step_speed.py            # bench-core and bench-rgbd-32
    python python/benches/step_speed.py scenarios/bench-core.toml --engine target/release/vxn-engine
"""

import argparse
import json
import pathlib
import statistics
import subprocess
import time
import tomllib

import numpy as np

import vxn


class Figure:
    """Agent-steps per second of a run, and milliseconds per step: the whole step and the time
    inside the engine's step sets (the rest is the time around them)."""

    def __init__(self, agent_steps: int, seconds: float, steps: int, set_seconds: float):
        self.agent_steps_per_s = agent_steps / seconds
        self.step_ms = 1e3 * seconds / steps
        self.sets_ms = 1e3 * set_seconds / steps

    def __str__(self) -> str:
        return f"{self.agent_steps_per_s:12,.0f} ({self.sets_ms:6.2f} / {self.step_ms:6.2f} ms)"


def engine_figure(engine: pathlib.Path, scenario: pathlib.Path) -> Figure:
    output = subprocess.run(
        [str(engine), "bench", str(scenario), "--json"],
        check=True,
        capture_output=True,
        text=True,
    )
    report = json.loads(output.stdout)
    seconds = report["agent_steps"] / report["agent_steps_per_s"]
    steps = report["steps"]
    set_seconds = steps * sum(report["seconds_per_step_by_set"].values())
    return Figure(report["agent_steps"], seconds, steps, set_seconds)


def python_figure(scenario: pathlib.Path) -> Figure:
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
    sets_before = sum(env._simulator.stage_seconds().values())
    started = time.perf_counter()
    for _ in range(steps):
        active = env._simulator.active()
        env.step(rng.integers(0, vxn.ACTION_COUNT, size=env.num_envs))
        agent_steps += int(active.sum())
    seconds = time.perf_counter() - started
    set_seconds = sum(env._simulator.stage_seconds().values()) - sets_before
    env.close()
    return Figure(agent_steps, seconds, steps, set_seconds)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "scenarios",
        nargs="*",
        type=pathlib.Path,
        default=[pathlib.Path("scenarios/bench-core.toml"), pathlib.Path("scenarios/bench-rgbd-32.toml")],
    )
    parser.add_argument("--engine", type=pathlib.Path, default=pathlib.Path("target/release/vxn-engine"))
    parser.add_argument(
        "--repeats",
        type=int,
        default=3,
        help="engine and Python runs alternated this many times per scenario; the ratio "
        "printed last is the median of the pairs' ratios (a shared machine's speed drifts)",
    )
    arguments = parser.parse_args()
    print("agent-steps/s (ms per step in the engine's step sets / ms per whole step)")
    print(f"{'scenario':28} {'engine bench':>29} {'python':>29} {'ratio':>7}")
    for scenario in arguments.scenarios:
        ratios = []
        for _ in range(max(arguments.repeats, 1)):
            rust = engine_figure(arguments.engine, scenario)
            python = python_figure(scenario)
            ratios.append(python.agent_steps_per_s / rust.agent_steps_per_s)
            print(f"{str(scenario):28} {rust!s:>29} {python!s:>29} {ratios[-1]:7.3f}")
        print(f"{str(scenario):28} {'median of ' + str(len(ratios)) + ' pairs':>59} {statistics.median(ratios):7.3f}")


if __name__ == "__main__":
    main()
