"""Gymnasium environments, registered on ``import fgc_sim``."""

from __future__ import annotations

import gymnasium as gym

SINGLE_ID = "FGCGrasp-Single-v0"
CLUTTER_ID = "FGCGrasp-Clutter-v0"


def register_envs() -> None:
    """Register both environments (idempotent)."""
    if SINGLE_ID not in gym.registry:
        gym.register(SINGLE_ID, entry_point="fgc_sim.envs.grasp_env:SingleObjectEnv")
    if CLUTTER_ID not in gym.registry:
        gym.register(CLUTTER_ID, entry_point="fgc_sim.envs.grasp_env:ClutterEnv")
