"""Find policies by name: built-ins, ``fgc_sim.policies`` entry points, or ``module:Class``.

Third-party packages add a policy without editing fgc-sim by declaring an entry point::

    [project.entry-points."fgc_sim.policies"]
    my-policy = "mypkg.policy:MyPolicy"

and ``fgc-sim-eval --policy my-policy`` (or ``--policy mypkg.policy:MyPolicy``) loads it.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

ENTRY_POINT_GROUP = "fgc_sim.policies"

#: Built-in policies: name -> "module:attribute" (imported only when used).
BUILTIN: dict[str, str] = {
    "antipodal-heuristic": "fgc_sim.policies.heuristic:AntipodalHeuristicPolicy",
    "oracle": "fgc_sim.policies.oracle:OraclePolicy",
    "random": "fgc_sim.policies.random_policy:RandomPolicy",
    "fgc-hpm": "fgc_sim.policies.network:fgc_hpm",
    "fgc-fcm": "fgc_sim.policies.network:fgc_fcm",
    "graspnet-hpm": "fgc_sim.policies.network:graspnet_hpm",
    "graspnet-fcm": "fgc_sim.policies.network:graspnet_fcm",
    "fgc-nodepth-hpm": "fgc_sim.policies.network:fgc_nodepth_hpm",  # "Ours (no depth)" ablation
    "fgc-seed1-hpm": "fgc_sim.policies.network:fgc_seed1_hpm",  # the fgc-* recipe at training seed 1
    "fgc-seed1-fcm": "fgc_sim.policies.network:fgc_seed1_fcm",
    "fgc-seed2-hpm": "fgc_sim.policies.network:fgc_seed2_hpm",  # ... and at training seed 2
    "fgc-seed2-fcm": "fgc_sim.policies.network:fgc_seed2_fcm",
    "fgc-wide-hpm": "fgc_sim.policies.network:fgc_wide_hpm",  # template-frame crops, wider RD-head
    "fgc-wide-fcm": "fgc_sim.policies.network:fgc_wide_fcm",
    # the fgc-wide-* checkpoints with the steep-first reach prior in the decode (prefer_downward=0.95)
    "fgc-wide-hpm-steep": "fgc_sim.policies.network:fgc_wide_hpm_steep",
    "fgc-wide-fcm-steep": "fgc_sim.policies.network:fgc_wide_fcm_steep",
    # the same, and each kept grasp's fingertips pushed down to 4 cm where the collision check allows
    "fgc-wide-hpm-steep-deep": "fgc_sim.policies.network:fgc_wide_hpm_steep_deep",
    "fgc-wide-fcm-steep-deep": "fgc_sim.policies.network:fgc_wide_fcm_steep_deep",
    # ... and no grasp planned into the known table plane (table_clearance=0)
    "fgc-wide-hpm-steep-deep-clear": "fgc_sim.policies.network:fgc_wide_hpm_steep_deep_clear",
    "fgc-wide-fcm-steep-deep-clear": "fgc_sim.policies.network:fgc_wide_fcm_steep_deep_clear",
    "fgc-wide-hpm-steep-deep-clear-vertical": "fgc_sim.policies.network:fgc_wide_hpm_steep_deep_clear_vertical",
    "fgc-wide-fcm-steep-deep-clear-vertical": "fgc_sim.policies.network:fgc_wide_fcm_steep_deep_clear_vertical",
    "fgc-wide-hpm-steep-deep-clear-vertical-reach": (
        "fgc_sim.policies.network:fgc_wide_hpm_steep_deep_clear_vertical_reach"
    ),
    "fgc-wide-fcm-steep-deep-clear-vertical-reach": (
        "fgc_sim.policies.network:fgc_wide_fcm_steep_deep_clear_vertical_reach"
    ),
    "fgc-wide-hpm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:fgc_wide_hpm_steep_deep_clear_vertical_reach_box"
    ),
    "fgc-wide-fcm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:fgc_wide_fcm_steep_deep_clear_vertical_reach_box"
    ),
    # the GraspNet baseline by the fgc-wide-* recipe (its own head), plain and with that decode
    "graspnet-v2-hpm": "fgc_sim.policies.network:graspnet_v2_hpm",
    "graspnet-v2-fcm": "fgc_sim.policies.network:graspnet_v2_fcm",
    "graspnet-v2-hpm-steep-deep": "fgc_sim.policies.network:graspnet_v2_hpm_steep_deep",
    "graspnet-v2-fcm-steep-deep": "fgc_sim.policies.network:graspnet_v2_fcm_steep_deep",
    "graspnet-v2-hpm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:graspnet_v2_hpm_steep_deep_clear_vertical_reach_box"
    ),
    "graspnet-v2-fcm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:graspnet_v2_fcm_steep_deep_clear_vertical_reach_box"
    ),
    # the "Ours (no depth)" ablation by the fgc-wide-* recipe, plain and with the best decode
    "fgc-wide-nodepth-hpm": "fgc_sim.policies.network:fgc_wide_nodepth_hpm",
    "fgc-wide-nodepth-hpm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:fgc_wide_nodepth_hpm_steep_deep_clear_vertical_reach_box"
    ),
    # the fgc-wide-* recipe with the cloud's normals as input (--input-normals), plain and with the final decode
    "fgc-wide-normals-hpm": "fgc_sim.policies.network:fgc_wide_normals_hpm",
    "fgc-wide-normals-fcm": "fgc_sim.policies.network:fgc_wide_normals_fcm",
    "fgc-wide-normals-hpm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:fgc_wide_normals_hpm_steep_deep_clear_vertical_reach_box"
    ),
    "fgc-wide-normals-fcm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:fgc_wide_normals_fcm_steep_deep_clear_vertical_reach_box"
    ),
    # the same with 3x the procedural training objects (data/sim-real-x8), plain and with the final decode
    "fgc-wide-normals-x8-hpm": "fgc_sim.policies.network:fgc_wide_normals_x8_hpm",
    "fgc-wide-normals-x8-fcm": "fgc_sim.policies.network:fgc_wide_normals_x8_fcm",
    "fgc-wide-normals-x8-hpm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:fgc_wide_normals_x8_hpm_steep_deep_clear_vertical_reach_box"
    ),
    "fgc-wide-normals-x8-fcm-steep-deep-clear-vertical-reach-box": (
        "fgc_sim.policies.network:fgc_wide_normals_x8_fcm_steep_deep_clear_vertical_reach_box"
    ),
    "network": "fgc_sim.policies.network:NetworkPolicy",  # --policy-arg checkpoint=PATH
    # Peer detector; needs the cgn extra (see fgc_sim.policies.contact_graspnet); research-only weights.
    "contact-graspnet": "fgc_sim.policies.contact_graspnet:ContactGraspNetPolicy",
}

_registered: dict[str, Callable[..., Any]] = {}


def register(name: str, factory: Callable[..., Any]) -> None:
    """Register a policy factory under ``name`` at run time (tests, notebooks)."""
    _registered[name] = factory


def _import(target: str) -> Callable[..., Any]:
    module_name, _, attr = target.partition(":")
    if not attr:
        raise ValueError(f"policy {target!r}: expected 'module:Class'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ImportError(f"policy {target!r}: cannot import {module_name}: {exc}") from exc
    try:
        return getattr(module, attr)
    except AttributeError:
        raise ImportError(f"policy {target!r}: {module_name} has no attribute {attr!r}") from None


def _entry_points() -> dict[str, Any]:
    return {ep.name: ep for ep in entry_points(group=ENTRY_POINT_GROUP)}


def available() -> list[str]:
    """Every policy name ``load`` accepts (besides ``module:Class``)."""
    return sorted(set(BUILTIN) | set(_registered) | set(_entry_points()))


def resolve(name: str) -> Callable[..., Any]:
    """The factory (usually a class) behind a policy name."""
    if name in _registered:
        return _registered[name]
    if name in BUILTIN:
        return _import(BUILTIN[name])
    eps = _entry_points()
    if name in eps:
        return eps[name].load()
    if ":" in name:
        return _import(name)
    raise KeyError(f"unknown policy {name!r}; available: {', '.join(available())}, or 'module:Class'")


def load(name: str, /, **kwargs: Any) -> Any:
    """Instantiate a policy by name, e.g. ``load("antipodal-heuristic", seed=0)``.

    ``name`` is positional-only so that a policy's own ``name=`` keyword (a display name,
    as ``NetworkPolicy`` takes) passes through ``--policy-arg name=...`` to the constructor.
    """
    policy = resolve(name)(**kwargs)
    if not callable(getattr(policy, "plan", None)):
        raise TypeError(f"policy {name!r} has no plan(observation) method")
    if not getattr(policy, "name", None):
        policy.name = name
    return policy
