"""The network's input cloud: which points of a view it sees, the same in training and inference.

GraspNet feeds a random subsample of the whole workspace cloud, table included, and so do
both presets by default. At the ``cpu`` preset's 5,000 points that leaves only about a
fifth of them (and ~60 of its 256 seeds) on the objects of a simulator view. A config may
set ``NetConfig.min_height`` (``fgc-sim-train --min-height``): points at or below that
height above the table top (world ``z = 0``, the benchmark's convention) are dropped
*before* the subsample, the cut the antipodal heuristic makes. Only the input is cut: the
decoder's collision check still sees the full cloud. Measured
(docs/experiments/table-cut.md): no AP gain and fewer successes, so it stays off.

With ``NetConfig.input_normals`` each drawn point also carries its surface normal
(``network_input``), estimated on the drawn points themselves: the same points, with the
same noise, in training and at inference, and a normal that follows a mirror or tilt of the
camera frame because it is computed after it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from fgc_sim.envs.observation import above_table
from fgc_sim.pointcloud import neighbour_normals

#: Fewer points than this above the table: nothing to grasp (the policies return no rows).
MIN_INPUT_POINTS = 100
#: Input points whose principal axes give each point's normal (``network_input``). At the
#: ``cpu`` preset's 5,000 points over the workspace that is a patch of about 1-2 cm across.
NORMAL_NEIGHBOURS = 16


def input_candidates(
    cloud_camera: np.ndarray, camera_to_world: np.ndarray, min_height: float | None
) -> np.ndarray | None:
    """Indices of the points the network may see, or None when fewer than ``MIN_INPUT_POINTS``.

    ``min_height`` None keeps every point (GraspNet's input); otherwise only points above
    the table plane are candidates. Computed once per view; ``sample_input`` draws from it.
    """
    candidates = np.arange(len(cloud_camera))
    if min_height is not None:
        world = cloud_camera.astype(np.float64) @ camera_to_world[:3, :3].T + camera_to_world[:3, 3]
        candidates = np.flatnonzero(above_table(world, min_height))
    return candidates if len(candidates) >= MIN_INPUT_POINTS else None


def sample_input(candidates: np.ndarray, num_points: int, rng: np.random.Generator) -> np.ndarray:
    """``num_points`` indices drawn from ``candidates`` (with repeats when there are too few)."""
    return rng.choice(candidates, size=num_points, replace=len(candidates) < num_points)


def input_indices(
    cloud_camera: np.ndarray,
    camera_to_world: np.ndarray,
    num_points: int,
    min_height: float | None,
    rng: np.random.Generator,
) -> np.ndarray | None:
    """One draw of ``num_points`` input indices (``input_candidates`` + ``sample_input``), or None."""
    candidates = input_candidates(cloud_camera, camera_to_world, min_height)
    return None if candidates is None else sample_input(candidates, num_points, rng)


def normal_neighbours(points: np.ndarray) -> np.ndarray:
    """Each point's ``NORMAL_NEIGHBOURS`` nearest distinct points of ``points`` (N, k indices, itself
    or its first copy first).

    Distinct: a view the camera saw little of is stored with repeated points and drawn with
    repeats (``sample_input``), and a point's nearest neighbours would then be its own copies, a
    degenerate patch whose principal axes are arbitrary. Repeats are searched once and every
    copy gets the neighbours of the first; a cloud without repeats gets exactly the plain search.
    Unchanged by a rigid motion (or mirror) of the cloud, so a training subsample's can be
    computed once and reused under its augmentations.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    distinct, first, copy_of = np.unique(pts, axis=0, return_index=True, return_inverse=True)
    repeats = len(distinct) < len(pts)
    if not repeats:
        distinct = pts  # the plain search, in the cloud's own order
    k = min(NORMAL_NEIGHBOURS, len(distinct))
    found = np.asarray(cKDTree(distinct).query(distinct, k=k)[1]).reshape(len(distinct), k)
    if repeats:
        found = first[found][np.asarray(copy_of).reshape(-1)]
    # int32: a training run keeps one (N, k) table per fixed subsample (half the memory of int64)
    return np.asarray(found, dtype=np.int32)


def network_input(points: np.ndarray, normals: bool, neighbours: np.ndarray | None = None) -> np.ndarray:
    """The network's per-point input (N, 3) or (N, 6), float32: camera-frame xyz, then the unit
    normal turned towards the camera (at the frame's origin) when ``normals``.

    ``neighbours``: ``normal_neighbours`` of these points (or of them before a rigid motion
    and a millimetre of noise); computed here when None.
    """
    xyz = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if not normals:
        return np.ascontiguousarray(xyz)
    pts = xyz.astype(np.float64)
    nb = normal_neighbours(pts) if neighbours is None else neighbours
    n = neighbour_normals(pts, nb, np.zeros(3))
    return np.ascontiguousarray(np.concatenate([xyz, n.astype(np.float32)], axis=1))
