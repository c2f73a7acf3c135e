"""Grasp policies: the contract, the registry, and the built-in non-learned policies."""

from fgc_sim.policies.base import BasePolicy, Policy, empty_plan, finalize_rows
from fgc_sim.policies.registry import available, load, register

__all__ = ["Policy", "BasePolicy", "finalize_rows", "empty_plan", "available", "load", "register"]
