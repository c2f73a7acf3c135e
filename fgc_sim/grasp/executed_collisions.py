"""Scene grasps the simulated RG2 cannot execute: positives of the label gripper that the real hand meets.

The labels' collision test is graspnetAPI's evaluation gripper (``fgc_sim.grasp.gripper``:
10 mm fingers closed to the contacts' width, 2 cm of finger behind the grasp centre). The
executor drives the simulated RG2 instead (``fgc_sim.policies.gripper_check.RG2``): opened to
width + 2 cm, 15 mm fingers 83 mm long with the housing behind them, straight in from a 10 cm
standoff. In the training scenes of ``data/sim-real`` 12-18 % of the labels' top grasps per
scene meet another object that way (``diagnostics/diag_hpm_terms.py``), and the networks' pile
failures are mostly a finger's outer side on a neighbour on the way in
(``diagnostics/diag_pushes.py``). This module finds those grasps, so that training can stop
calling them positive (``TrainConfig.executed_gripper``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np

from fgc_sim.cache import cache_path, content_hash, load_npz, save_npz_atomic
from fgc_sim.grasp.labels import ObjectLabels
from fgc_sim.grasp.views import grasp_rotations
from fgc_sim.policies.gripper_check import RG2, RG2Geometry, points_in_gripper

CACHE_KIND = "executed-collisions"
#: Bump when the test below changes: old cache entries miss.
FORMAT_VERSION = 1


@dataclass(frozen=True)
class WorldGrasps:
    """Some of an object's label grasps in the world frame: flat grid index, rotation, centre, width, depth."""

    index: np.ndarray  # (n,) into the object's (Np, V, A, D) grid
    rotation: np.ndarray  # (n, 3, 3), columns approach, closing, height
    centre: np.ndarray  # (n, 3)
    width: np.ndarray  # (n,)
    depth: np.ndarray  # (n,)


def world_grasps(labels: ObjectLabels, pose: np.ndarray, mask: np.ndarray) -> WorldGrasps:
    """The grasps where ``mask`` (Np, V, A, D) is set, posed by the object-to-world ``pose``."""
    pose = np.asarray(pose, dtype=np.float64)
    idx = np.flatnonzero(mask)
    p_i, v_i, a_i, d_i = np.unravel_index(idx, mask.shape)
    return WorldGrasps(
        index=idx,
        rotation=pose[:3, :3] @ grasp_rotations(labels.params.n_views, labels.angles)[v_i, a_i],
        centre=labels.points[p_i].astype(np.float64) @ pose[:3, :3].T + pose[:3, 3],
        width=labels.width.reshape(-1)[idx].astype(np.float64),
        depth=labels.depths[d_i],
    )


def world_surfaces(labels: Sequence[ObjectLabels], poses: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Each object's dense surface sample in the world frame."""
    return [
        lab.surface_points.astype(np.float64) @ np.asarray(p)[:3, :3].T + np.asarray(p)[:3, 3]
        for lab, p in zip(labels, poses)
    ]


def rg2_contacts(
    world: Sequence[np.ndarray], aimed: np.ndarray, grasps: WorldGrasps, geom: RG2Geometry = RG2
) -> dict[str, np.ndarray]:
    """Per grasp (n,): does the RG2, moved as the executor moves it (no safety margin), meet another
    object's surface sample on the way in (``neighbour_swept``) or at the grasp (``neighbour_at_pose``),
    or its aimed object ``aimed[i]`` (an index into ``world``) beside the pads (``aimed_object``)?"""
    n = len(grasps.index)
    out = {k: np.zeros(n, bool) for k in ("neighbour_swept", "neighbour_at_pose", "aimed_object")}
    for k in range(len(world)):
        sel = np.flatnonzero(aimed == k)
        if not len(sel):
            continue
        args = (grasps.rotation[sel], grasps.centre[sel], grasps.width[sel], grasps.depth[sel], geom)
        others = [w for j, w in enumerate(world) if j != k]
        if others:
            pts = np.concatenate(others)
            out["neighbour_swept"][sel] = points_in_gripper(pts, *args, swept=True, safety=0.0)
            out["neighbour_at_pose"][sel] = points_in_gripper(pts, *args, swept=False, safety=0.0)
        out["aimed_object"][sel] = points_in_gripper(world[k], *args, swept=True, safety=0.0)
    return out


def executed_gripper_collisions(
    labels: Sequence[ObjectLabels],
    poses: Sequence[np.ndarray],
    collisions: Sequence[np.ndarray],
    geom: RG2Geometry = RG2,
) -> list[np.ndarray]:
    """Per object, (Np, V, A, D) bool: grasps that are positive under ``collisions`` (valid on
    their object, free of the table and the others under the label gripper) and that the RG2,
    moved as the executor moves it, meets with any object's surface sample, its own included,
    other than what lies between its pads (swept from the standoff, no safety margin).

    ``poses`` are object-to-world; ``collisions`` the scene collision masks of the same objects
    (``scene_collision_labels``, as a dataset shard stores them).
    """
    if not (len(labels) == len(poses) == len(collisions)):
        raise ValueError(f"got {len(labels)} label sets, {len(poses)} poses and {len(collisions)} collision masks")
    world = world_surfaces(labels, poses)
    every_point = np.concatenate(world) if world else np.zeros((0, 3))
    out = []
    for lab, pose, coll in zip(labels, poses, collisions):
        hit = np.zeros(lab.fcm.shape, dtype=bool)
        g = world_grasps(lab, pose, lab.valid & ~np.asarray(coll, dtype=bool))
        if len(g.index):
            hit.reshape(-1)[g.index] = points_in_gripper(
                every_point, g.rotation, g.centre, g.width, g.depth, geom, swept=True, safety=0.0
            )
        out.append(hit)
    return out


def cached_executed_gripper_collisions(
    labels: Sequence[ObjectLabels],
    poses: Sequence[np.ndarray],
    packed_collisions: Sequence[np.ndarray],
    geom: RG2Geometry = RG2,
) -> list[np.ndarray]:
    """``executed_gripper_collisions`` for a shard (its bit-packed masks), cached on disk.

    Returns bit-packed masks like the shard's (``np.packbits`` of each object's grid). The key
    covers the objects' label keys, the poses, the shard's masks and the RG2's numbers, so the
    two runs of an FCM / HPM pair share one computation (a few seconds per scene).
    """
    key = content_hash(
        f"executed-collisions-v{FORMAT_VERSION}",
        *[lab.key for lab in labels],
        np.asarray(poses, dtype=np.float64),
        *[np.asarray(m, dtype=np.uint8) for m in packed_collisions],
        {k: float(v) for k, v in asdict(geom).items()},
    )
    path = cache_path(CACHE_KIND, key)
    stored = load_npz(path)
    if stored is not None and all(f"hit_{j}" in stored for j in range(len(labels))):
        return [stored[f"hit_{j}"] for j in range(len(labels))]
    grids = [
        np.unpackbits(np.asarray(m, dtype=np.uint8))[: lab.fcm.size].reshape(lab.fcm.shape).astype(bool)
        for lab, m in zip(labels, packed_collisions)
    ]
    packed = [np.packbits(h.reshape(-1)) for h in executed_gripper_collisions(labels, poses, grids, geom)]
    save_npz_atomic(path, **{f"hit_{j}": h for j, h in enumerate(packed)})
    return packed
