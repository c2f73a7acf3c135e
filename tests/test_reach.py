"""The UR3 reach model (fgc_sim.policies.reach) against the executor it stands for, and the ranking."""

from __future__ import annotations

import numpy as np
import pytest

from fgc_sim.control.executor import GraspExecutor
from fgc_sim.grasp.grasp_row import SCORE, TRANSLATION, make_row
from fgc_sim.policies.base import finalize_rows
from fgc_sim.policies.reach import UR3_STRAIGHT_DOWN, StraightDownReach, reachable_first

DOWN = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0]])  # approach -z, closing +y


def straight_down(r: float, azimuth_deg: float, tip_z: float, depth: float = 0.03, score: float = 1.0) -> np.ndarray:
    """A straight-down row whose fingertips lie at (r, azimuth) from the base, ``tip_z`` above the table."""
    az = np.radians(azimuth_deg)
    centre = np.array([r * np.cos(az), r * np.sin(az), tip_z + depth])
    return make_row(DOWN, centre, 0.05, depth, score)


@pytest.mark.parametrize("tip_z", [0.01, 0.05, 0.08])
@pytest.mark.parametrize("azimuth", [-20.0, 0.0, 25.0])
def test_reach_model_agrees_with_the_executor_precheck(cell_executor: GraspExecutor, tip_z: float, azimuth: float):
    """1 cm inside the model's boundary the executor can run the grasp and its lift; 1.5 cm outside it cannot."""
    model = UR3_STRAIGHT_DOWN
    far = model.far_at_table - model.far_slope * tip_z
    for r, expect in ((far - 0.01, True), (far + 0.015, False), (model.near + 0.01, True), (model.near - 0.015, False)):
        row = straight_down(r, azimuth, tip_z)
        assert model.reachable(row[None])[0] == expect
        reason = cell_executor.precheck(row)
        assert (reason == "") == expect, f"r {r:.3f} m, tip {tip_z} m, azimuth {azimuth}: {reason or 'passes'}"


def test_reachable_first_ranks_reachable_rows_ahead_and_drops_nothing():
    rows = np.stack(
        [
            straight_down(0.43, 0.0, 0.05, score=0.9),  # beyond the lift's reach at that height
            straight_down(0.30, 10.0, 0.05, score=0.5),
            straight_down(0.10, 0.0, 0.02, score=0.8),  # too close: the upper arm
            straight_down(0.25, -5.0, 0.02, score=0.4),
        ]
    )
    assert UR3_STRAIGHT_DOWN.reachable(rows).tolist() == [False, True, False, True]
    ranked = finalize_rows(reachable_first(rows))
    assert len(ranked) == 4
    np.testing.assert_allclose(
        ranked[:, TRANSLATION][:, 0], [0.30 * np.cos(np.radians(10)), 0.25 * np.cos(np.radians(-5)), 0.43, 0.10]
    )
    assert (np.diff(ranked[:, SCORE]) <= 0).all() and ranked[2, SCORE] < 0.4
    # all rows on one side of the boundary: returned as they came
    np.testing.assert_array_equal(reachable_first(rows[[1, 3]]), rows[[1, 3]])
    np.testing.assert_array_equal(reachable_first(rows[[0, 2]]), rows[[0, 2]])
    assert not StraightDownReach(far_at_table=0.2).reachable(rows[1:2])[0]
