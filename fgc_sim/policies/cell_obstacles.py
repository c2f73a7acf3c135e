"""The work cell's fixed obstacles as points, for a policy's collision check: the storage box's walls.

The observation's cloud is cropped to the workspace plus 5 cm (``envs.observation.CROP_MARGIN``),
as GraspNet-style pipelines crop theirs; the clutter protocol's storage box stands beside the
workspace (``envs/world.toml``, ``[box]``), its +y wall 4 cm outside that crop. A grasp on an
object near that edge can open its fingers into a wall the policy never saw: 11 of the HPM
network's 45 clutter collisions on the way down were the gripper pressing a box wall
(docs/experiments/reach-radius.md). A deployed cell knows its fixed obstacles (the table plane,
the box) as a motion planner's scene does; these points put the walls into the same
collision check that the cloud goes through, so nothing else changes.
"""

from __future__ import annotations

import numpy as np

from fgc_sim.sim.scene_config import BoxConfig, load_scene_config

#: Spacing of the sampled wall points (m): under the RG2 fingers' 1 cm thickness, so a finger
#: that enters a wall contains points, and about the collision check's 3 mm voxel.
WALL_POINT_SPACING = 0.004


def box_wall_points(box: BoxConfig, spacing: float = WALL_POINT_SPACING) -> np.ndarray:
    """(N, 3) world points on the mid-planes of the box's four walls, table top to rim.

    The geometry is ``sim.scene``'s: walls ``wall_thickness`` thick around ``inner_size``,
    ``wall_height`` tall, the box standing on the table (z = 0).
    """
    cx, cy = box.center
    hx, hy, t = box.inner_size[0] / 2, box.inner_size[1] / 2, box.wall_thickness
    z = np.arange(0.0, box.wall_height + spacing / 2, spacing)
    xs = np.arange(-hx - t, hx + t + spacing / 2, spacing)
    ys = np.arange(-hy - t, hy + t + spacing / 2, spacing)
    walls = []
    for y_wall in (hy + t / 2, -hy - t / 2):  # the +y and -y walls run along x
        gx, gz = np.meshgrid(xs, z)
        walls.append(np.column_stack([gx.ravel() + cx, np.full(gx.size, cy + y_wall), gz.ravel()]))
    for x_wall in (hx + t / 2, -hx - t / 2):  # the +x and -x walls run along y
        gy, gz = np.meshgrid(ys, z)
        walls.append(np.column_stack([np.full(gy.size, cx + x_wall), gy.ravel() + cy, gz.ravel()]))
    return np.concatenate(walls)


def cell_obstacle_points(scene: str = "clutter-1") -> np.ndarray:
    """World points of the cell's fixed obstacles beside the cropped cloud (the storage box of
    ``envs/world.toml``; every shipped scene shares it)."""
    return box_wall_points(load_scene_config(scene).box)
