"""What one grasp attempt ended in: success or exactly one named failure reason."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum
from typing import Any


class Reason(str, Enum):  # noqa: UP042 (str() of a member must stay "Reason.X", as before)
    """Every way an attempt ends. The string values appear in results files and tables."""

    SUCCESS = "success"
    NO_GRASP = "no_grasp"  # the policy proposed nothing
    INVALID_GRASP = "invalid_grasp"  # the row is not a grasp (NaN, bad rotation, width out of stroke, ...)
    UNREACHABLE = "unreachable"  # no IK solution for pre-grasp, grasp or lift
    COLLISION_BEFORE_CLOSE = "collision_before_close"  # arm or gripper hit something on the way in
    EMPTY_CLOSE = "empty_close"  # the fingers closed on nothing (or on one pad only)
    SLIPPED = "slipped"  # the object left the grip during lift, hold or shake
    DROPPED_IN_TRANSIT = "dropped_in_transit"  # clutter: lost on the way to the storage box
    MISSED_BOX = "missed_box"  # clutter: released but did not end inside the box
    CRASHED = "crashed"  # an exception inside the harness (recorded, the run goes on)


@dataclass
class Outcome:
    """Result of one executed grasp, with the timings the benchmark reports."""

    reason: Reason
    object_index: int | None = None  # index into the scene's objects of the grasped object
    object_id: int | None = None  # its GraspNet id (stand-in or real model)
    lift_height: float = 0.0  # how far the grasped object rose (m)
    detail: str = ""
    physics_steps: int = 0
    timings: dict[str, float] = field(default_factory=dict)  # seconds: physics, ik, ...
    grip_rotation: float | None = None  # rad the object turned in the grip from close to judgement (None: no grip)
    grip_slip: float | None = None  # m its centre of mass moved in the TCP frame over the same span
    strict_success: bool | None = None  # success, turned <= the limit (and survived the shake with strict_shake)
    pose_error: list[float] | None = None  # executed-pose error applied [dx, dy, dz, rx, ry, rz] (m, rad)
    # collision_before_close by a contact: which robot geom touched what, the contact point in the TCP
    # frame at that moment (m; x approach, y closing axis, z finger height), the normal force (N), the
    # touched object's id and that of the object nearest the planned grasp centre (centre of mass)
    contact: dict[str, Any] | None = None

    @property
    def success(self) -> bool:
        return self.reason is Reason.SUCCESS

    @property
    def strict(self) -> bool:
        """The stricter verdict: a success whose object stayed put in the grip (see the executor)."""
        return self.success and bool(self.strict_success)

    def as_dict(self) -> dict[str, Any]:
        out = asdict(self)
        out["reason"] = self.reason.value
        out["success"] = self.success
        out["strict_success"] = self.strict
        return out
