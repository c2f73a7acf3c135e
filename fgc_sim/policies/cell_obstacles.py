"""The work cell's fixed obstacles as points, for a policy's collision check: the storage box's walls.

The observation's cloud is cropped to the workspace plus 5 cm (``envs.observation.CROP_MARGIN``),
as GraspNet-style pipelines crop theirs; the clutter protocol's storage box stands beside the
workspace (``envs/world.toml``, ``[box]``), its +y wall 4 cm outside that crop. A grasp on an
object near that edge can open its fingers into a wall the policy never saw: 11 of the HPM
network's 45 clutter collisions on the way down were the gripper pressing a box wall
(docs/experiments/reach-radius.md). A deployed cell knows its fixed obstacles (the table plane,
the box) as a motion planner's scene does; these points put the walls into the same
collision check that the cloud goes through, and check the plan's rows against them once more
with the gripper as the executor moves it (opened 2 cm wider than the row, coming down from
10 cm back), since the walls, unlike the cloud, are known exactly: the wall presses were rows
whose fingers clear the wall at the row's width and touch it at the executor's opening.
"""

from __future__ import annotations

import numpy as np

from fgc_sim.control.executor import ExecutorConfig
from fgc_sim.nets.decode import DecodeConfig, collision_mask
from fgc_sim.sim.scene_config import BoxConfig, load_scene_config

#: Spacing of the sampled wall points (m): under the RG2 fingers' 1 cm thickness, so a finger
#: that enters a wall contains points, and about the collision check's 3 mm voxel.
WALL_POINT_SPACING = 0.004
#: Clearance kept beside each finger from a known obstacle (m): the executed grasp's position
#: error (``envs/world.toml``, ``pose_translation``) is 1.4 mm at its 95th percentile; the
#: antipodal heuristic's gripper check keeps the same 2 mm.
OBSTACLE_CLEARANCE = 0.002


def box_wall_points(box: BoxConfig, spacing: float = WALL_POINT_SPACING) -> np.ndarray:
    """(N, 3) world points on both faces and the mid-plane of the box's four walls, table top to rim.

    The geometry is ``sim.scene``'s: walls ``wall_thickness`` thick around ``inner_size``,
    ``wall_height`` tall, the box standing on the table (z = 0). Both faces: a finger that
    only grazes the outer face still contains points.
    """
    cx, cy = box.center
    hx, hy, t = box.inner_size[0] / 2, box.inner_size[1] / 2, box.wall_thickness
    z = np.arange(0.0, box.wall_height + spacing / 2, spacing)
    xs = np.arange(-hx - t, hx + t + spacing / 2, spacing)
    ys = np.arange(-hy - t, hy + t + spacing / 2, spacing)
    layers = (0.0, t / 2, t)  # inner face, mid-plane, outer face
    walls = []
    for sign in (1.0, -1.0):
        for layer in layers:
            gx, gz = np.meshgrid(xs, z)  # the +y and -y walls run along x
            y_wall = cy + sign * (hy + layer)
            walls.append(np.column_stack([gx.ravel() + cx, np.full(gx.size, y_wall), gz.ravel()]))
            gy, gz = np.meshgrid(ys, z)  # the +x and -x walls run along y
            x_wall = cx + sign * (hx + layer)
            walls.append(np.column_stack([np.full(gy.size, x_wall), gy.ravel() + cy, gz.ravel()]))
    return np.concatenate(walls)


def cell_obstacle_points(scene: str = "clutter-1") -> np.ndarray:
    """World points of the cell's fixed obstacles beside the cropped cloud (the storage box of
    ``envs/world.toml``; every shipped scene shares it)."""
    return box_wall_points(load_scene_config(scene).box)


def clear_of_obstacles(
    rows: np.ndarray, obstacles: np.ndarray, executor: ExecutorConfig = ExecutorConfig()
) -> np.ndarray:
    """The world-frame ``rows`` whose gripper, opened and lowered as ``executor`` moves it, misses
    every ``obstacles`` point by ``OBSTACLE_CLEARANCE`` beside each finger (the same RG2 boxes as the
    cloud check, ``nets.decode.collision_mask``; the points are exact, so no voxel grid)."""
    if len(rows) == 0 or len(obstacles) == 0:
        return rows
    as_executed = DecodeConfig(
        voxel_size=0.0, open_margin=executor.open_margin + 2 * OBSTACLE_CLEARANCE, approach_dist=executor.standoff
    )
    return rows[~collision_mask(rows, obstacles, as_executed)]
