"""The unseen space just behind the cloud, as points for a policy's collision check.

A depth camera says that the space in front of each point it returns is empty; the space
behind the point, along the camera ray, is unknown, and for a solid object it is occupied for
as far as the object is thick. A collision check that tests the gripper against the cloud
alone treats that space as free, and the gripper's pushes on the way down looked like pushes of
object parts the camera does not see (docs/experiments/executor-check.md; 25-43 clutter rounds
of 200 against the heuristic's 4-17, docs/experiments/reach-radius.md). Occupancy-grid planners
handle the same blind spot by treating unknown cells near observed surfaces as occupied;
these points do it for the point-based check: each (voxelised) cloud point is extended
``depth`` metres along its camera ray, in ``step`` increments, and the extension below the
table top is dropped (the table is solid and known; ``clear_of_table`` keeps the gripper
above it).

Too long a shadow covers the free space behind a thin object where the far finger goes; too
short a shadow covers nothing the fingers reach. The length is a decode option
(``NetworkPolicy(shadow_depth=...)``), off by default: measured, 1.5 cm changes nothing and
3 cm costs success; the pushes turned out to be of neighbours low beside the grasp and of the
aimed object where the planned width is too narrow (docs/experiments/occlusion-shadow.md).
"""

from __future__ import annotations

import numpy as np

from fgc_sim.nets.decode import voxelize

#: Shadow points below this world height are dropped (m): the table top is z = 0 and its own
#: points are in the cloud; a shadow under it is the table.
TABLE_TOP = 0.0


def shadow_points(
    cloud_in_camera: np.ndarray,
    cam_to_world: np.ndarray,
    depth: float,
    step: float,
    min_height: float = TABLE_TOP,
) -> np.ndarray:
    """(M, 3) camera-frame points up to ``depth`` behind each ``step``-voxel of the cloud, along its ray.

    The camera sits at the camera frame's origin, so a point's ray is its own direction. The
    cloud is voxelised at ``step`` first (the collision check's voxel), so a dense patch does
    not multiply into redundant shadow; points behind it at ``step``, ``2 step``, ... up to
    ``depth``. Shadow points whose world height is at or under ``min_height`` are dropped.
    """
    if depth <= 0 or step <= 0:
        raise ValueError(f"shadow depth and step are positive lengths in metres; got {depth!r}, {step!r}")
    seen = voxelize(np.asarray(cloud_in_camera, dtype=np.float32), step).numpy().astype(np.float64)
    if len(seen) == 0:
        return np.zeros((0, 3), dtype=np.float32)
    rays = seen / np.maximum(np.linalg.norm(seen, axis=1, keepdims=True), 1e-9)
    offsets = step * np.arange(1, int(np.floor(depth / step + 1e-9)) + 1)  # (K,)
    behind = (seen[:, None, :] + rays[:, None, :] * offsets[None, :, None]).reshape(-1, 3)
    height = behind @ cam_to_world[2, :3] + cam_to_world[2, 3]
    return behind[height > min_height].astype(np.float32)


__all__ = ["TABLE_TOP", "shadow_points"]
