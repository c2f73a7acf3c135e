"""Where the UR3 can still execute a straight-down grasp: the executor's own pre-check on a grid.

For straight-down grasps whose fingertips lie at horizontal distance r from the robot base
(the world origin), at several azimuths, jaw directions, fingertip heights and depths, asks
``GraspExecutor.precheck`` (IK for the pre-grasp, every approach and lift waypoint, robot
self- and table collision; no objects, no physics) whether the grasp can be executed. Prints
the farthest r at which every grasp of a fingertip height passes, the near limit, the line
fitted through the far limits, and the constants of ``fgc_sim.policies.reach.UR3_STRAIGHT_DOWN``
beside them. Why: the networks' clutter top-1 grasps on the pile's far objects fail "no IK for
lift" (docs/experiments/reach-radius.md); this measures where the arm's reach ends from the
robot model, not from the runs whose rows the reach prior re-ranks.

    python diagnostics/diag_reach.py
"""

from __future__ import annotations

import argparse
from collections import Counter

import numpy as np

from fgc_sim.control.executor import OBSERVE_QPOS, GraspExecutor
from fgc_sim.grasp.grasp_row import make_row
from fgc_sim.policies.reach import UR3_STRAIGHT_DOWN
from fgc_sim.sim.objects import load_object
from fgc_sim.sim.scene import Scene
from fgc_sim.sim.scene_config import load_scene_config, with_overrides

#: Azimuths of the fingertips about the base (degrees from the +x axis, where the table is):
#: the antipodal heuristic's workspace box spans about +-30 degrees at 0.3 m.
AZIMUTHS = (-30.0, -15.0, 0.0, 15.0, 30.0)
#: Directions of the jaws' closing axis in the table plane (degrees).
YAWS = (0.0, 30.0, 60.0, 90.0, 120.0, 150.0)
#: Fingertip heights above the table top (m): the clutter rows span about 0-9 cm.
TIP_HEIGHTS = (0.005, 0.035, 0.06, 0.09)
#: Fingertip depths past the grasp centre (m): the labels' shallowest, a middle one, ``deepen``'s cap.
DEPTHS = (0.01, 0.02, 0.04)


def vertical_row(tip: np.ndarray, yaw_deg: float, depth: float, width: float = 0.05) -> np.ndarray:
    """A straight-down grasp row whose fingertips are at ``tip``, jaws closing along ``yaw_deg``."""
    yaw = np.radians(yaw_deg)
    approach = np.array([0.0, 0.0, -1.0])
    closing = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    rotation = np.column_stack([approach, closing, np.cross(approach, closing)])
    return make_row(rotation, tip - depth * approach, width, depth)


def passes(executor: GraspExecutor, r: float, tip_z: float, depth: float, reasons: Counter[str]) -> bool:
    """Whether every azimuth and jaw direction at (r, tip_z) passes the pre-check; failures counted."""
    ok = True
    for az in np.radians(AZIMUTHS):
        for yaw in YAWS:
            tip = np.array([r * np.cos(az), r * np.sin(az), tip_z])
            reason = executor.precheck(vertical_row(tip, yaw, depth))
            if reason:
                reasons[reason.split(" (")[0].split(":")[0]] += 1
                ok = False
    return ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--step", type=float, default=0.005, help="radial resolution (m)")
    args = parser.parse_args(argv)
    # One object off the grid fills the scene; the pre-check is robot-only.
    scene = Scene(with_overrides(load_scene_config("single"), uncertainty="none"), [load_object(58)])
    scene.reset(OBSERVE_QPOS)
    scene.drop_objects(np.random.default_rng(0))
    executor = GraspExecutor(scene)
    far_radii = np.arange(0.30, 0.50, args.step)
    near_radii = np.arange(0.10, 0.20, args.step)
    print(
        "| fingertip depth (m) | fingertip height (m) | nearest r passing (m) | farthest r passing (m) "
        "| why the next one out fails |"
    )
    print("| --: | --: | --: | --: | :-- |")
    fit: list[tuple[float, float]] = []
    for depth in DEPTHS:
        for tip_z in TIP_HEIGHTS:
            reasons: Counter[str] = Counter()
            near = next((r for r in near_radii if passes(executor, r, tip_z, depth, Counter())), float("nan"))
            far = float("nan")
            for r in far_radii:
                if not passes(executor, r, tip_z, depth, reasons):
                    break
                far = r
            why = reasons.most_common(1)[0][0] if reasons else ""
            print(f"| {depth:.3f} | {tip_z:.3f} | {near:.3f} | {far:.3f} | {why} |", flush=True)
            fit.append((tip_z, far))
    z, far = np.array(fit).T
    slope, at_table = np.polyfit(z, far, 1)
    model = UR3_STRAIGHT_DOWN
    print(f"\nfitted far limit: r = {at_table:.3f} - {-slope:.3f} * tip height")
    print(f"shipped model:    r = {model.far_at_table:.3f} - {model.far_slope:.3f} * tip height, near {model.near:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
