"""The storage box's walls as collision points (fgc_sim.policies.cell_obstacles) match the simulated box."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from fgc_sim.grasp.grasp_row import make_row
from fgc_sim.nets.decode import DecodeConfig, collision_mask
from fgc_sim.policies import registry
from fgc_sim.policies.cell_obstacles import cell_obstacle_points, clear_of_obstacles
from fgc_sim.sim.objects import load_object
from fgc_sim.sim.scene import Scene
from fgc_sim.sim.scene_config import load_scene_config


def test_wall_points_lie_inside_the_simulated_box_walls():
    scene = Scene(load_scene_config("clutter-1"), [load_object(58)])
    model, data = scene.model, scene.data
    mujoco.mj_forward(model, data)
    points = cell_obstacle_points()
    inside = np.zeros(len(points), dtype=bool)
    for name in ("box_wall_px", "box_wall_nx", "box_wall_py", "box_wall_ny"):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        half = model.geom_size[g] + 1e-9  # axis-aligned boxes
        inside |= (np.abs(points - data.geom_xpos[g]) <= half).all(axis=1)
    assert inside.all()
    # every wall is sampled from the table top to the rim
    box = load_scene_config("clutter-1").box
    assert points[:, 2].min() == 0.0 and np.isclose(points[:, 2].max(), box.wall_height)


def test_a_grasp_opening_into_the_box_wall_collides_only_with_the_walls_added():
    """A recorded clutter grasp (HPM network, eval/hpm_vs_fcm_wide_reach_clutter) that pressed the +y wall."""
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    rotation = np.column_stack([approach, closing, np.cross(approach, closing)])
    row = make_row(rotation, [0.168, -0.170, 0.099], 0.074, 0.04)
    clear = make_row(rotation, [0.30, 0.0, 0.05], 0.074, 0.04)
    cfg = DecodeConfig(voxel_size=0.003)
    walls = cell_obstacle_points()
    assert collision_mask(np.stack([row, clear]), walls, cfg).tolist() == [True, False]
    assert not collision_mask(row[None], np.zeros((0, 3)), cfg)[0]
    pol = registry.load("fgc-wide-hpm-steep-deep-clear-vertical-reach-box")
    assert pol.obstacle_points is not None and len(pol.obstacle_points) == len(walls)
    assert registry.load("fgc-wide-hpm-steep-deep-clear-vertical-reach").obstacle_points is None
    with pytest.raises(ValueError, match="cell_obstacles"):
        registry.load("fgc-wide-hpm", cell_obstacles=1)


def test_rows_that_touch_a_wall_only_at_the_executors_opening_are_dropped():
    """Recorded presses of the +y wall (eval/hpm_vs_fcm_wide_box_more/walls_at_row_width): at the row's
    width the fingers clear the wall, opened 2 cm wider as the executor opens them they touch it."""
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([0.04, -1.0, 0.0]) / np.hypot(0.04, 1.0)
    rotation = np.column_stack([approach, closing, np.cross(approach, closing)])
    press = make_row(rotation, [0.175, -0.143, 0.039], 0.073, 0.035)
    free = make_row(rotation, [0.30, 0.0, 0.039], 0.073, 0.035)
    walls = cell_obstacle_points()
    assert not collision_mask(press[None], walls, DecodeConfig(voxel_size=0.003))[0]  # the cloud check's geometry
    kept = clear_of_obstacles(np.stack([press, free]), walls)
    np.testing.assert_array_equal(kept, free[None])
    assert len(clear_of_obstacles(kept[:0], walls)) == 0
