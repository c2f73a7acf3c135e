"""Why a grasp label is what it is: one code per grasp, stored beside the scores."""

from __future__ import annotations

from enum import IntEnum


class GraspStatus(IntEnum):
    """Outcome of labelling one (point, view, angle, depth) grasp; only VALID scores >= 0."""

    VALID = 0
    #: No object surface between the pads (or only one side found on an open scan).
    EMPTY = 1
    #: The object is wider than the stroke along a pad line (or a fully open finger starts inside it).
    TOO_WIDE = 2
    #: A finger or the palm meets the object, or a finger at +-width/2 would start on it.
    COLLISION = 3
    #: Contacts found and collision-free, but no mu <= mu_max passes the friction-cone test.
    NO_FORCE_CLOSURE = 4
