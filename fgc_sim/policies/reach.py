"""Where the UR3 can execute a straight-down grasp: a cheap reach model a policy ranks its rows by.

The executor lifts every grasp 15 cm straight up after closing; for a grasp far from the
robot's base that lift is what the arm cannot reach ("no IK for lift", "IK branch jump on
the lift line"), and the higher the fingertips, the sooner (the wrist must rise further out).
Close to the base the upper arm and the gripper housing collide. ``GraspExecutor.precheck``
on a grid of straight-down grasps (``python diagnostics/diag_reach.py``: 5 azimuths, 6 jaw
directions, fingertip heights 0.5-9 cm) puts the boundary on a line in (horizontal distance
from the base, fingertip height) and the near limit at about 0.14 m; the same for fingertip
depths 1, 2 and 4 cm. ``StraightDownReach`` is that boundary with the grid's 5 mm resolution;
``tests/test_reach.py`` checks it against the executor's pre-check. A deployed cell knows its
arm's workspace the same way; the harness's ``--selection reachable`` runs the IK itself.

Why a policy needs it: the protocol executes only the best row (top-1); the networks rank
grasps by what the labels score, which knows nothing of the arm. In clutter, 26-31 of the
29-33 unreachable top-1 rounds of the ``-vertical`` networks lay beyond this boundary
(docs/experiments/reach-radius.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fgc_sim.grasp.grasp_row import DEPTH, ROTATION, ROW_SIZE, SCORE, TRANSLATION


@dataclass(frozen=True)
class StraightDownReach:
    """Fingertips reachable when ``near <= r <= far_at_table - far_slope * max(tip z, 0)``.

    ``r`` is the fingertips' horizontal distance from the robot base (the world origin), ``tip
    z`` their height above the table top (z = 0); measured for straight-down grasps.
    """

    near: float = 0.145
    far_at_table: float = 0.446
    far_slope: float = 1.18

    def reachable(self, rows: np.ndarray) -> np.ndarray:
        """(N,) bool: whether each world-frame grasp row's fingertips lie inside the reach."""
        rows = np.asarray(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
        approach = rows[:, ROTATION].reshape(-1, 3, 3)[:, :, 0]
        tips = rows[:, TRANSLATION] + rows[:, DEPTH, None] * approach
        r = np.hypot(tips[:, 0], tips[:, 1])
        return (r >= self.near) & (r <= self.far_at_table - self.far_slope * np.maximum(tips[:, 2], 0.0))


#: The UR3 + RG2 cell of ``envs/world.toml`` under the default executor.
UR3_STRAIGHT_DOWN = StraightDownReach()


def reachable_first(rows: np.ndarray, reach: StraightDownReach = UR3_STRAIGHT_DOWN) -> np.ndarray:
    """World-frame rows with those inside ``reach`` ranked ahead of the rest, nothing dropped.

    Each tier keeps its own order; the outside tier's scores are lowered below the inside
    tier's lowest, so the plan stays sorted by score (as ``prefer_downward`` ranks its tiers).
    """
    if len(rows) == 0:
        return rows
    inside = reach.reachable(rows)
    if inside.all() or not inside.any():
        return rows
    near, far = rows[inside], rows[~inside].copy()
    overlap = far[:, SCORE].max() - near[:, SCORE].min()
    if overlap >= 0:
        far[:, SCORE] -= overlap + 1e-6
    return np.concatenate([near, far])
