"""The parallel-jaw gripper as the labeller sees it: boxes for collision, lines for contacts.

All lengths in metres, in the graspnetAPI grasp frame: x = approach (fingertips at
x = depth), y = closing axis (fingers at y = +-width/2), z = finger height. The defaults
are graspnetAPI's evaluation collision model (height 0.02, finger width 0.01, depth_base
0.02, bottom plate x in (-0.03, -0.02)) with the OnRobot RG2's stroke (0.11 m) and pad
length (0.03 m); one dataclass holds them so another gripper's numbers plug in.

``RG2Boxes`` are the simulated RG2's own (larger) boxes, for the checks that run against a
point cloud before execution rather than against labels.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True)
class GripperGeometry:
    """Dimensions of the labelling gripper model (see docs/labels.md for the definitions)."""

    #: Finger extent along z (graspnetAPI GRASP_HEIGHT): fingers occupy |z| < height/2.
    height: float = 0.02
    #: Finger thickness along y: a finger occupies y in [w/2, w/2 + finger_width].
    finger_width: float = 0.01
    #: Fingers start this far behind the grasp centre: x in (-depth_base, depth).
    depth_base: float = 0.02
    #: Bottom plate (palm) thickness along x: x in (-depth_base - plate_thickness, -depth_base].
    plate_thickness: float = 0.01
    #: Largest opening (RG2 stroke); wider grasps are invalid.
    max_width: float = 0.11
    #: Opening added to the contact distance so the fingers start clear of the contacts.
    width_margin: float = 0.01
    #: Length of the finger pad along x, ending at the fingertip; contacts lie on it.
    pad_length: float = 0.03
    #: Distance of the outermost contact line behind the fingertip (FGC uses 0.002).
    tip_offset: float = 0.002
    #: Spacing of the parallel contact lines that sample the pad along x.
    line_step: float = 0.01
    #: Thinnest object slice a grasp may close on (contact distance below this is empty).
    min_thickness: float = 1e-4

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not np.isfinite(value) or value < 0:
                raise ValueError(f"GripperGeometry.{name} must be finite and >= 0, got {value!r}")
        if self.max_width <= 0 or self.height <= 0 or self.line_step <= 0:
            raise ValueError("GripperGeometry: max_width, height and line_step must be > 0")
        if self.tip_offset > self.pad_length:
            raise ValueError("GripperGeometry.tip_offset must not exceed pad_length")

    def as_dict(self) -> dict[str, float]:
        """Plain dict, for cache keys and metadata."""
        return asdict(self)

    @property
    def ray_reach(self) -> float:
        """Half-length of a closing line: the outer face of a fully opened finger."""
        return self.max_width / 2 + self.finger_width

    @property
    def plate_x(self) -> float:
        """x of the bottom plate's centre line (depth-independent)."""
        return -self.depth_base - self.plate_thickness / 2

    def pad_line_levels(self, depth: float) -> np.ndarray:
        """x of the contact lines that sample the pad of a grasp at ``depth``, tip first.

        Why several lines: the pad is an area, and the finger touches the object where the
        object sticks out furthest inside the pad's x-range, not only at one line.
        """
        n = int(np.floor((self.pad_length - self.tip_offset) / self.line_step + 1e-9)) + 1
        return depth - self.tip_offset - self.line_step * np.arange(n)

    def bounding_radius(self, max_depth: float) -> float:
        """Radius around the grasp centre that contains every box of the model."""
        x = max(max_depth, self.depth_base + self.plate_thickness)
        return float(np.sqrt(x**2 + self.ray_reach**2 + (self.height / 2) ** 2))

    def box_extents(self, width: np.ndarray, depth: np.ndarray) -> dict[str, np.ndarray]:
        """Axis-aligned boxes (lo, hi) in the grasp frame, broadcast over width and depth.

        Returns arrays of shape (..., 2, 3) for ``left``, ``right`` and ``plate``, for
        drawing and for the table-plane test.
        """
        w = np.asarray(width, dtype=np.float64)
        d = np.broadcast_to(np.asarray(depth, dtype=np.float64), w.shape)
        h2, fw, db, pt = self.height / 2, self.finger_width, self.depth_base, self.plate_thickness

        def box(xlo, xhi, ylo, yhi):
            lo = np.stack(np.broadcast_arrays(xlo, ylo, -h2 + 0 * w), axis=-1)
            hi = np.stack(np.broadcast_arrays(xhi, yhi, h2 + 0 * w), axis=-1)
            return np.stack([lo, hi], axis=-2)

        return {
            "left": box(-db + 0 * w, d, -w / 2 - fw, -w / 2),
            "right": box(-db + 0 * w, d, w / 2, w / 2 + fw),
            "plate": box(-db - pt + 0 * w, -db + 0 * w, -w / 2 - fw, w / 2 + fw),
        }


#: graspnetAPI evaluation model with RG2 stroke: the default everywhere.
DEFAULT_GRIPPER = GripperGeometry()


@dataclass(frozen=True)
class RG2Boxes:
    """The simulated OnRobot RG2's collision boxes (numbers of ``assets/ur3_rg2.xml``), metres.

    In the grasp frame (x approach, y closing, z height; fingertips at x = depth): the two
    finger boxes x in [depth - finger_length, depth], |y| in [w/2, w/2 + finger_thickness],
    |z| <= finger_height/2, and the housing box behind them. Shared by the decode-time
    cloud check (``fgc_sim.nets.decode``) and the policies' gripper check
    (``fgc_sim.policies.gripper_check``), which adds the executor's numbers to it.
    """

    #: Finger from the housing face to the tip: 2 x 0.0415 (finger collision box).
    finger_length: float = 0.083
    #: Pad (3 mm) plus the aluminium plate behind it (12 mm).
    finger_thickness: float = 0.015
    #: Finger and pad extent along z.
    finger_height: float = 0.02
    #: Housing box 130 x 65 x 36 mm (x, y, z) behind the fingers.
    housing_length: float = 0.13
    housing_width: float = 0.065
    housing_height: float = 0.036
