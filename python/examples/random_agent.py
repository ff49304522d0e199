"""A random agent on the quickstart scenario: steps 64 episodes for 200 steps and prints the
success rate and SPL of the episodes that ended, per task.

    pip install ./python
    python python/examples/random_agent.py
"""

import collections

import numpy as np

import vxn

env = vxn.VectorEnv("scenarios/quickstart.toml", num_envs=64, seed=1)
observations, infos = env.reset(seed=1)
rng = np.random.default_rng(1)
ended = collections.defaultdict(list)
for step in range(200):
    actions = rng.integers(0, vxn.ACTION_COUNT, size=env.num_envs)
    tasks = observations["task"].copy()  # A view: read before stepping.
    observations, rewards, terminated, truncated, infos = env.step(actions)
    if "final_info" in infos:
        mask = infos["_final_info"]
        for env_index in np.flatnonzero(mask):
            task = vxn.TASKS[tasks[env_index]]
            ended[task].append(
                (infos["final_info"]["success"][env_index], infos["final_info"]["spl"][env_index])
            )
for task, outcomes in sorted(ended.items()):
    success, spl = np.mean(outcomes, axis=0)
    print(f"{task:12} {len(outcomes):5} episodes  SR {success:.1%}  SPL {spl:.3f}")
env.close()
