"""Type stubs of the native module behind ``vxn`` (built from python/src by maturin)."""

from os import PathLike
from typing import Any

import numpy as np
import numpy.typing as npt

ACTION_COUNT: int
SUB_VIEWS: int
TASKS: list[str]
OBJECT_CATEGORIES: int
INSTRUCTION_TOKENS: int
VOCABULARY_SIZE: int
METRICS: list[str]

class Simulator:
    """One engine whose actions come from Python: the native half of ``vxn.VectorEnv``.

    Observation arrays are read-only numpy views of the engine's own buffers: valid for the
    simulator's lifetime, and overwritten in place by the next ``reset`` or ``step``.
    """

    def __init__(
        self,
        scenario: str | PathLike[str],
        num_envs: int | None = None,
        seed: int | None = None,
        overrides: dict[str, Any] | None = None,
        split: str | None = None,
        oracle: bool = False,
    ) -> None: ...
    @property
    def num_envs(self) -> int: ...
    @property
    def depth_max(self) -> float: ...
    @property
    def closed(self) -> bool: ...
    def observation_layout(self) -> dict[str, tuple[list[int], str]]: ...
    def reset(self, seed: int | None = None) -> None: ...
    def step(
        self, actions: npt.NDArray[np.int64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_], npt.NDArray[np.bool_]]: ...
    def observations(self, copy: bool = False) -> dict[str, np.ndarray]: ...
    def infos(self) -> dict[str, Any]:
        """The infos of the last ``reset`` or ``step`` in gymnasium's same-step autoreset layout:
        ``active``, and where episodes ended ``final_obs`` / ``_final_obs`` and ``final_info`` /
        ``_final_info``."""
    def stage_seconds(self) -> dict[str, float]: ...
    def active(self) -> npt.NDArray[np.bool_]: ...
    def oracle_actions(self) -> npt.NDArray[np.int64]: ...
    def render(self, env: int = 0) -> npt.NDArray[np.uint8] | None: ...
    def close(self) -> None: ...
