"""vxn-engine from Python: many audio-visual navigation episodes as one batched environment.

``VectorEnv`` follows gymnasium 1.x's ``gymnasium.vector.VectorEnv`` (and subclasses it when
gymnasium is installed); ``Env`` is a one-episode ``gymnasium.Env`` over it, for tools that take
single environments. Both step every episode in one native call with the GIL released.

    import numpy as np, vxn
    env = vxn.VectorEnv("scenarios/quickstart.toml", num_envs=8, seed=1)
    observations, infos = env.reset(seed=1)
    for _ in range(100):
        actions = env.action_space.sample()
        observations, rewards, terminated, truncated, infos = env.step(actions)
    env.close()
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _native
from ._native import (
    ACTION_COUNT,
    INSTRUCTION_TOKENS,
    OBJECT_CATEGORIES,
    SUB_VIEWS,
    TASKS,
    VOCABULARY_SIZE,
)

try:
    import gymnasium
    from gymnasium import spaces
    from gymnasium.vector import AutoresetMode

    _VectorEnvBase: type = gymnasium.vector.VectorEnv
    _EnvBase: type = gymnasium.Env
except ImportError:  # gymnasium is optional: the environments work without it.
    gymnasium = None
    spaces = None
    AutoresetMode = None
    _VectorEnvBase = object
    _EnvBase = object

__all__ = [
    "ACTION_COUNT",
    "INSTRUCTION_TOKENS",
    "OBJECT_CATEGORIES",
    "SUB_VIEWS",
    "TASKS",
    "VOCABULARY_SIZE",
    "Env",
    "VectorEnv",
]

#: The metrics of an ended episode, in ``infos["final_info"]``.
METRICS: tuple[str, ...] = tuple(_native.METRICS)


def _single_observation_space(layout: dict, depth_max: float):
    """The gymnasium ``Dict`` space of one environment's observations."""
    bounds = {
        "rgb": (0, 255),
        "depth": (0.0, max(depth_max, 1e-6)),
        "audio": (0.0, np.inf),
        "goal_image": (0, 255),
        "goal_sound": (0.0, np.inf),
    }
    entries = {}
    for name, (shape, dtype) in layout.items():
        if name == "task":
            entries[name] = spaces.Discrete(len(TASKS))
        elif name == "object_category":
            # The last value means "no object goal" (episodes of the other tasks).
            entries[name] = spaces.Discrete(OBJECT_CATEGORIES + 1)
        elif name == "instruction":
            entries[name] = spaces.MultiDiscrete(
                np.full(tuple(shape), VOCABULARY_SIZE, dtype=np.int64)
            )
        elif name == "instruction_length":
            entries[name] = spaces.Discrete(INSTRUCTION_TOKENS + 1)
        else:
            low, high = bounds[name]
            entries[name] = spaces.Box(low, high, tuple(shape), np.dtype(dtype))
    return spaces.Dict(entries)


def _rows(observations: dict, rows) -> dict:
    """The observation dict of the given rows."""
    return {name: values[rows] for name, values in observations.items()}


class VectorEnv(_VectorEnvBase):
    """``num_envs`` navigation episodes of a scenario, stepped together.

    Args:
        scenario: path of a scenario TOML file.
        num_envs: episodes stepped at once (default: the scenario's ``bench.parallel_episodes``).
        seed: replaces the scenario's ``seed`` (the houses, the episodes, the sensor noise).
        overrides: scenario keys to replace, dotted: ``{"render.rgb_resolution": 32}``. They are
            validated with the file; a bad key or value raises ``ValueError`` naming it.
        split: ``"train"`` (the default: an endless stream of training episodes), or
            ``"val_seen"`` / ``"val_unseen"`` (the scenario's fixed evaluation episodes, each
            run once; ``infos["active"]`` says which envs still run one).
        oracle: also compute the oracle's next actions, for :meth:`oracle_actions`.
        copy: return observations as arrays of their own instead of views.

    Observations are a dict of arrays ``[num_envs, ...]``: ``rgb`` ``[12, H, W, 3]`` uint8 and
    ``depth`` ``[12, H, W]`` float32 metres (with ``[render]``), ``audio`` ``[12, F, T, 2]``
    float32 (with ``[audio]``), ``task`` (an index into ``vxn.TASKS``), and the target:
    ``goal_image``, ``goal_sound``, ``object_category`` and ``instruction`` tokens with their
    ``instruction_length`` (zeros, or the "none" category, where the task has no such target).

    Unless ``copy=True``, observation arrays are read-only numpy views of the engine's own
    buffers, not copies: each ``step`` or ``reset`` overwrites them in place, so a view always
    shows the latest observations. Copy what you keep across steps (``np.array(view)``); a
    view stays readable (its memory alive) as long as it exists, even after ``close``.

    Ended episodes are replaced in the same step (gymnasium's ``AutoresetMode.SAME_STEP``): the
    observation returned is the new episode's first, and ``infos["final_obs"]`` (an object
    array, ``None`` where no episode ended) holds the ended episode's last observation, with its
    metrics (SR, SPL, NE, OR, nDTW, SDTW, steps, ...) in ``infos["final_info"]``, each with a
    ``_name`` mask as gymnasium lays infos out.
    """

    metadata = {
        "autoreset_mode": AutoresetMode.SAME_STEP if AutoresetMode else "SameStep",
        "render_modes": ["rgb_array"],
    }

    def __init__(
        self,
        scenario,
        num_envs: int | None = None,
        seed: int | None = None,
        overrides: dict[str, Any] | None = None,
        split: str | None = None,
        oracle: bool = False,
        copy: bool = False,
    ):
        self._simulator = _native.Simulator(
            str(scenario),
            num_envs=num_envs,
            seed=seed,
            overrides=overrides,
            split=split,
            oracle=oracle,
        )
        self._copy = copy
        # Views of the engine's buffers, made at the first reset (which allocates them): they
        # never change, for the engine writes every step into the same buffers.
        self._views = None
        self.num_envs = self._simulator.num_envs
        self.render_mode = "rgb_array"
        self._layout = self._simulator.observation_layout()
        if spaces is not None:
            self.single_observation_space = _single_observation_space(
                self._layout, self._simulator.depth_max
            )
            self.single_action_space = spaces.Discrete(ACTION_COUNT)
            self.observation_space = gymnasium.vector.utils.batch_space(
                self.single_observation_space, self.num_envs
            )
            self.action_space = spaces.MultiDiscrete(
                np.full(self.num_envs, ACTION_COUNT, dtype=np.int64)
            )

    @property
    def observation_layout(self) -> dict:
        """``{name: (shape of one env's value, dtype)}`` of the observations."""
        return dict(self._layout)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Starts a new episode in every env; returns ``(observations, infos)``.

        With ``seed`` the episode streams restart from it, so equal seeds give equal episodes.
        """
        self._simulator.reset(seed)
        return self._observations(), self._simulator.infos()

    def step(self, actions):
        """Takes one action per env (``[num_envs]`` integers, 0..11 a heading, 12 STOP).

        Returns ``(observations, rewards, terminated, truncated, infos)``: terminated where an
        episode ended by STOP, truncated where it ran out of steps.
        """
        actions = np.asarray(actions)
        if actions.dtype.kind not in "iu":
            if actions.dtype.kind == "f" and np.all(np.isfinite(actions)) and np.all(
                actions == np.round(actions)
            ):
                actions = actions.astype(np.int64)
            else:
                raise ValueError(
                    f"actions must be integers 0..{ACTION_COUNT - 1}, found dtype {actions.dtype}"
                )
        rewards, terminated, truncated = self._simulator.step(
            np.ascontiguousarray(actions, dtype=np.int64)
        )
        return self._observations(), rewards, terminated, truncated, self._simulator.infos()

    def _observations(self) -> dict:
        if self._copy:
            return self._simulator.observations(copy=True)
        if self._views is None:
            self._views = self._simulator.observations()
        return dict(self._views)

    def oracle_actions(self) -> np.ndarray:
        """The oracle's next action per env (``[num_envs]``), for imitation learning; needs
        ``oracle=True``."""
        return self._simulator.oracle_actions()

    def render(self, env: int = 0):
        """Env ``env``'s panorama as an RGB array ``[H, W, 3]`` (12 RGB sub-views above 12 depth
        sub-views), or ``None`` when the scenario renders nothing."""
        return self._simulator.render(env)

    def close(self, **kwargs):
        """Ends the environment; later calls raise ``RuntimeError``."""
        self._simulator.close()

    @property
    def closed(self) -> bool:
        return self._simulator.closed


class Env(_EnvBase):
    """One navigation episode at a time: a ``gymnasium.Env`` over a one-env ``VectorEnv``, for
    tools that take single environments (gymnasium's checker, Stable-Baselines3). Arguments are
    ``VectorEnv``'s, without ``num_envs``; observations are copies."""

    metadata = {"render_modes": ["rgb_array"]}

    def __init__(self, scenario, seed=None, overrides=None, split=None, oracle=False):
        self._vector = VectorEnv(
            scenario,
            num_envs=1,
            seed=seed,
            overrides=overrides,
            split=split,
            oracle=oracle,
            copy=True,
        )
        self.render_mode = "rgb_array"
        if spaces is not None:
            self.observation_space = self._vector.single_observation_space
            self.action_space = self._vector.single_action_space

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        if _EnvBase is not object:
            super().reset(seed=seed)
        observations, _ = self._vector.reset(seed=seed)
        return _rows(observations, 0), {}

    def step(self, action):
        observations, rewards, terminated, truncated, infos = self._vector.step(
            np.asarray([action])
        )
        info: dict[str, Any] = {}
        if "final_obs" in infos:
            # The episode ended: report its last observation, as a single env does, and its
            # metrics; the next reset starts the episode the vector env began already.
            info = {name: infos["final_info"][name][0] for name in METRICS}
            observation = infos["final_obs"][0]
        else:
            observation = _rows(observations, 0)
        return (
            observation,
            float(rewards[0]),
            bool(terminated[0]),
            bool(truncated[0]),
            info,
        )

    def oracle_action(self) -> int:
        """The oracle's next action; needs ``oracle=True``."""
        return int(self._vector.oracle_actions()[0])

    def render(self):
        return self._vector.render(0)

    def close(self):
        self._vector.close()
