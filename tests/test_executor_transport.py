"""The executor's carry to the storage box: its IK must not stall on the long swing (GraspExecutor.box_ik)."""

from __future__ import annotations

import numpy as np
import pytest

from fgc_sim.control.executor import GraspExecutor
from fgc_sim.grasp.grasp_row import make_row, parse_row


def lifted(executor: GraspExecutor, x: float, y: float, z: float, yaw_deg: float) -> tuple[np.ndarray, np.ndarray]:
    """(carry pose above the box, lifted configuration) for a straight-down grasp at (x, y, z)."""
    yaw = np.radians(yaw_deg)
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([np.cos(yaw), np.sin(yaw), 0.0])
    rotation = np.column_stack([approach, closing, np.cross(approach, closing)])
    plan = executor._motion_plan(parse_row(make_row(rotation, [x, y, z], 0.05, 0.03)))
    assert isinstance(plan, tuple), plan
    tcp_grasp, lift_path = plan[1], plan[4]
    box, cfg = executor.scene.config.box, executor.config
    above = np.eye(4)
    above[:3, :3] = tcp_grasp[:3, :3]
    above[:3, 3] = [box.center[0], box.center[1], box.wall_height + cfg.transport_clearance]
    return above, lift_path[-1]


# Grasps near the base on the side away from the box: recorded "no IK for storage box" misses of the
# antipodal heuristic in eval/hpm_vs_fcm (the differential IK stalled about 5 cm short).
@pytest.mark.parametrize(
    "grasp", [(0.181, 0.037, 0.045, -142.0), (0.171, 0.093, 0.066, 93.0), (0.19, 0.049, 0.035, 53.0)]
)
def test_the_carry_to_the_box_is_solved_where_the_lift_seed_alone_stalls(cell_executor: GraspExecutor, grasp):
    above, q_lift = lifted(cell_executor, *grasp)
    _, plain = cell_executor._ik(above, q_lift, "storage box")
    assert plain.startswith("no IK for storage box")
    q_box, reason = cell_executor.box_ik(above, q_lift, np.array(grasp[:2]))
    assert reason == "", reason
    assert cell_executor._ik(above, q_box, "storage box")[1] == ""  # the answer is a solution of the carry pose


def test_the_lift_seed_is_kept_where_it_suffices(cell_executor: GraspExecutor):
    above, q_lift = lifted(cell_executor, 0.28, 0.0, 0.04, 0.0)
    q_plain, plain = cell_executor._ik(above, q_lift, "storage box")
    q_box, reason = cell_executor.box_ik(above, q_lift, np.array([0.28, 0.0]))
    assert plain == reason == ""
    np.testing.assert_array_equal(q_box, q_plain)
