"""The policy contract: anything with ``plan(observation) -> (N, 17)`` rows, best first.

A policy receives the environment's observation dict (``fgc_sim.envs.observation``) and
returns GraspNet rows in the WORLD frame, sorted by descending score; an empty (0, 17)
array means "no grasp". ``reset(env, seed)`` is called at the start of every episode with the
(unwrapped) environment and a per-episode seed: privileged policies such as the oracle
read ground truth from ``env``; stochastic policies reseed from ``seed`` so results do not
depend on how episodes are spread over worker processes. ``close()`` frees resources.
"""

from __future__ import annotations

from typing import Any, Protocol, runtime_checkable

import numpy as np

from fgc_sim.grasp.grasp_row import ROW_SIZE, sort_rows


@runtime_checkable
class Policy(Protocol):
    name: str

    def plan(self, observation: dict[str, np.ndarray]) -> np.ndarray: ...


class BasePolicy:
    """Convenience base class: a seeded generator, no-op ``reset``/``close``, and output checks."""

    name = "base"

    def __init__(self, seed: int = 0):
        self.seed = seed
        self.rng = np.random.default_rng(seed)

    def reset(self, env: Any = None, seed: int | None = None) -> None:
        """Called at the start of every episode; ``env`` is the unwrapped environment."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def close(self) -> None:
        """Release models, renderers, processes."""

    def plan(self, observation: dict[str, np.ndarray]) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError


def finalize_rows(rows: np.ndarray, max_grasps: int | None = None) -> np.ndarray:
    """Shape-check, sort best first, cut to ``max_grasps``: what every ``plan`` should return."""
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
    rows = sort_rows(rows)
    return rows if max_grasps is None else rows[:max_grasps]


def empty_plan() -> np.ndarray:
    return np.zeros((0, ROW_SIZE), dtype=np.float64)
