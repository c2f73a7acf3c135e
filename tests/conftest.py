"""Shared test set-up: a private cache per test session and paths to optional data."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

# Hermetic caches: tests must not depend on (or pollute) the user's ~/.cache/fgc-sim.
# FGC_SIM_TEST_CACHE keeps one between runs (handy for the slow YCB tests).
os.environ["FGC_SIM_CACHE"] = os.environ.get("FGC_SIM_TEST_CACHE") or tempfile.mkdtemp(prefix="fgc-sim-test-cache-")
os.environ.setdefault("MUJOCO_GL", "egl")

PROJECT_ROOT = Path(__file__).resolve().parent.parent
YCB_SAMPLE = PROJECT_ROOT.parent / "shared" / "data" / "ycb_sample"
YCB_OBJECTS = ("004_sugar_box", "006_mustard_bottle", "025_mug")


@pytest.fixture(scope="session")
def ycb_sample() -> Path:
    """The three real YCB scans; tests using them skip where the folder is absent (fresh clones)."""
    if not YCB_SAMPLE.is_dir():
        pytest.skip(f"YCB sample meshes not found at {YCB_SAMPLE}")
    return YCB_SAMPLE


@pytest.fixture(scope="module")
def cell_executor():
    """A ``GraspExecutor`` in the clutter cell (storage box included) with one settled object,
    uncertainty off: for robot-only checks (``precheck``, the carry's IK) that need no pile."""
    import numpy as np

    from fgc_sim.control.executor import OBSERVE_QPOS, GraspExecutor
    from fgc_sim.sim.objects import load_object
    from fgc_sim.sim.scene import Scene
    from fgc_sim.sim.scene_config import load_scene_config, with_overrides

    scene = Scene(with_overrides(load_scene_config("clutter-1"), uncertainty="none"), [load_object(58)])
    scene.reset(OBSERVE_QPOS)
    scene.drop_objects(np.random.default_rng(0))
    return GraspExecutor(scene)


@pytest.fixture(scope="module")
def box_labels():
    """Labels of a 5 x 6 x 10 cm box (16 grasp points, uncached): the scene-label and RG2 tests' object."""
    import trimesh

    from fgc_sim.grasp.labels import LabelParams, compute_object_labels

    mesh = trimesh.creation.box((0.05, 0.06, 0.1))
    return compute_object_labels(mesh, mesh.center_mass, LabelParams(max_points=16), name="box", cache=False)
