"""An aborting contact is recorded with where it was (fgc_sim.control.contacts.RobotHit, Outcome.contact)."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

import fgc_sim
from fgc_sim.control.outcome import Reason
from fgc_sim.grasp.grasp_row import make_row


def test_a_push_on_the_way_down_records_the_pad_the_object_and_the_point_in_the_tcp_frame():
    """A straight-down grasp on the apple opened 3 cm (1 cm + the executor's 2 cm): a pad lands on it."""
    env = gym.make(fgc_sim.SINGLE_ID)
    env.reset(seed=0, options={"object_id": 12})
    executor = env.unwrapped.world.executor
    centre = executor.scene.data.xipos[executor.scene.objects[0].body_id].copy()
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([0.0, 1.0, 0.0])
    rotation = np.column_stack([approach, closing, np.cross(approach, closing)])
    narrow = executor.execute(make_row(rotation, centre, 0.01, 0.03))
    assert narrow.reason is Reason.COLLISION_BEFORE_CLOSE and "pushed" in narrow.detail
    contact = narrow.contact
    assert contact is not None and contact["robot_geom"].startswith("rg2_") and contact["force"] > 15.0
    assert contact["object_id"] == 12 and contact["aimed_object_id"] == 12
    assert contact["other_geom"] in narrow.detail
    x, y, _ = contact["point_tcp"]
    assert 0.0 < x < 0.05  # ahead of the TCP, at the fingertips, on the way down
    assert abs(abs(y) - 0.015) < 0.005  # on a pad's face: the opening is 3 cm
    assert 0.0 < contact["tcp_to_grasp"] < 0.1  # stopped on the approach, short of the grasp
    wide = executor.execute(make_row(rotation, centre, 0.08, 0.03))
    assert wide.reason is not Reason.COLLISION_BEFORE_CLOSE and wide.contact is None
    assert narrow.as_dict()["contact"] == contact
    env.close()
