"""The RG2 as the executor moves it: candidate-grasp checks shared by the built-in policies.

The label model (``fgc_sim.grasp.gripper``) is graspnetAPI's evaluation gripper; the
policies check candidates against the *simulated* RG2 instead (``assets/ur3_rg2.xml``),
moved the way ``fgc_sim.control.executor`` moves it: opened to ``width + open_margin``,
then driven ``standoff`` along the approach axis onto the grasp.

Grasp frame (graspnetAPI): x = approach, y = closing axis, z = finger height, origin at
the grasp centre ``t``; the fingertips are at x = ``depth``. In that frame:

- fingers (pad + aluminium plate): x in [depth - finger_length, depth],
  |y| in [opening / 2, opening / 2 + finger_thickness], |z| <= finger_height / 2;
- housing: x in [depth - finger_length - housing_length, depth - finger_length],
  |y| <= housing_width / 2, |z| <= housing_height / 2.

``swept`` tests extend both boxes ``standoff`` backwards: the volume they cross on the
straight approach from the pre-grasp.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fgc_sim.control.executor import ExecutorConfig
from fgc_sim.grasp.grasp_row import MAX_WIDTH
from fgc_sim.grasp.gripper import RG2Boxes
from fgc_sim.sim import robot

#: Budget of (candidate, point) pairs per batch of the point test.
_PAIR_BUDGET = 2_000_000


@dataclass(frozen=True)
class RG2Geometry(RG2Boxes):
    """The simulated RG2's collision boxes (``RG2Boxes``) with its pads and the executor's numbers, metres."""

    #: The plate's inner face is this far behind the pad face.
    pad_thickness: float = 0.003
    #: Pad length along the approach, ending at the fingertip.
    pad_length: float = 0.03
    #: The executor opens to ``width + open_margin`` (capped at the stroke) before approaching.
    open_margin: float = ExecutorConfig.open_margin
    #: Pre-grasp distance back along the approach (executor default).
    standoff: float = ExecutorConfig.standoff
    #: TCP (pad centre) distance behind the fingertips.
    pad_centre_behind_tip: float = robot.FINGERTIP_OFFSET - robot.TCP_OFFSET
    max_width: float = MAX_WIDTH

    def opening(self, width: np.ndarray) -> np.ndarray:
        """Finger opening during the approach for a grasp of ``width``."""
        return np.minimum(self.max_width, np.asarray(width, dtype=np.float64) + self.open_margin)


RG2 = RG2Geometry()


def frames(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """Rotations (N, 3, 3) with columns approach, closing (made orthogonal), height."""
    a = np.asarray(approach, dtype=np.float64).reshape(-1, 3)
    c = np.asarray(closing, dtype=np.float64).reshape(-1, 3)
    x = a / np.linalg.norm(a, axis=1, keepdims=True)
    y = c - np.einsum("ij,ij->i", c, x)[:, None] * x
    y /= np.linalg.norm(y, axis=1, keepdims=True)
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def tilt_about(axis: np.ndarray, vec: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues rotation of ``vec`` (N, 3) about unit ``axis`` (N, 3) by ``angle`` (N,)."""
    c, s = np.cos(angle)[:, None], np.sin(angle)[:, None]
    dot = np.einsum("ij,ij->i", axis, vec)[:, None]
    return vec * c + np.cross(axis, vec) * s + axis * dot * (1 - c)


def lowest_z(
    rotations: np.ndarray, centres: np.ndarray, widths: np.ndarray, depths: np.ndarray, geom: RG2Geometry = RG2
) -> np.ndarray:
    """Lowest world z of the opened fingers and the housing at the grasp pose, per grasp (N,)."""
    rot = np.asarray(rotations, dtype=np.float64).reshape(-1, 3, 3)
    zr = rot[:, 2, :]  # world z of the grasp axes
    half_o = geom.opening(widths) / 2
    d = np.asarray(depths, dtype=np.float64)
    az = np.abs(zr)
    # Finger boxes (both sides): centre x, |y| and half extents.
    fx = d - geom.finger_length / 2
    fy = half_o + geom.finger_thickness / 2
    low = np.full(len(rot), np.inf)
    for sign in (-1.0, 1.0):
        mid = centres[:, 2] + zr[:, 0] * fx + sign * zr[:, 1] * fy
        ext = (
            az[:, 0] * geom.finger_length / 2 + az[:, 1] * geom.finger_thickness / 2 + az[:, 2] * geom.finger_height / 2
        )
        low = np.minimum(low, mid - ext)
    hx = d - geom.finger_length - geom.housing_length / 2
    mid = centres[:, 2] + zr[:, 0] * hx
    ext = az[:, 0] * geom.housing_length / 2 + az[:, 1] * geom.housing_width / 2 + az[:, 2] * geom.housing_height / 2
    return np.minimum(low, mid - ext)


def clear_of_table(rows: np.ndarray, clearance: float, min_depth: float, geom: RG2Geometry = RG2) -> np.ndarray:
    """World-frame grasp rows with fingers and housing at least ``clearance`` above the table
    top (z = 0): a row that dips below it keeps its centre and gives up depth (the fingertips
    rise along the approach) down to ``min_depth``; rows that cannot are dropped.

    Why depth: the lowest point of the gripper moves with the fingertips along the approach
    (``lowest_z`` is linear in depth), and the grasp centre is the point the network chose.
    """
    from fgc_sim.grasp.grasp_row import DEPTH, ROTATION, ROW_SIZE, TRANSLATION, WIDTH

    rows = np.array(rows, dtype=np.float64, copy=True).reshape(-1, ROW_SIZE)
    if len(rows) == 0:
        return rows
    rot = rows[:, ROTATION].reshape(-1, 3, 3)
    low = lowest_z(rot, rows[:, TRANSLATION], rows[:, WIDTH], rows[:, DEPTH], geom)
    down = -rot[:, 2, 0]  # how fast the gripper's lowest point falls per metre of depth
    short = low < clearance
    keep = ~short
    fixable = short & (down > 1e-6)
    new_depth = rows[fixable, DEPTH] - (clearance - low[fixable]) / down[fixable]
    ok = new_depth >= min_depth
    idx = np.flatnonzero(fixable)[ok]
    rows[idx, DEPTH] = new_depth[ok]
    keep[idx] = True
    return rows[keep]


def points_in_gripper(
    points: np.ndarray,
    rotations: np.ndarray,
    centres: np.ndarray,
    widths: np.ndarray,
    depths: np.ndarray,
    geom: RG2Geometry = RG2,
    swept: bool = True,
    safety: float = 0.002,
    min_hits: int = 1,
    tip_safety: float | None = None,
) -> np.ndarray:
    """Which grasps (N,) have at least ``min_hits`` of ``points`` (M, 3) inside the opened fingers or housing.

    Points between the fingers are not collisions (that is what is grasped). ``safety``
    inflates every box (``tip_safety``, default ``safety``, the fingers beyond their tips:
    what lies just below a fingertip is pressed on if the arm lags or the object sits a
    little higher than seen); ``swept`` adds the approach from the pre-grasp.
    """
    tip_safety = safety if tip_safety is None else tip_safety
    rot = np.asarray(rotations, dtype=np.float32).reshape(-1, 3, 3)
    n = len(rot)
    out = np.zeros(n, dtype=bool)
    pts = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    if n == 0 or len(pts) == 0:
        return out
    ctr = np.asarray(centres, dtype=np.float32).reshape(-1, 3)
    half_o = (geom.opening(widths) / 2).astype(np.float32)
    d = np.asarray(depths, dtype=np.float32) * np.ones(n, np.float32)
    back = geom.standoff if swept else 0.0
    s = safety
    step = max(1, _PAIR_BUDGET // len(pts))
    for start in range(0, n, step):
        sl = slice(start, min(n, start + step))
        rel = pts[None, :, :] - ctr[sl, None, :]  # (k, M, 3)
        loc = np.matmul(rel, rot[sl])  # grasp-frame coordinates (k, M, 3)
        x, y, z = loc[..., 0], np.abs(loc[..., 1]), np.abs(loc[..., 2])
        tip = d[sl, None]
        ho = half_o[sl, None]
        finger = (
            (x <= tip + tip_safety)
            & (x >= tip - geom.finger_length - back - s)
            & (y >= ho - s)
            & (y <= ho + geom.finger_thickness + s)
            & (z <= geom.finger_height / 2 + s)
        )
        hx_hi = tip - geom.finger_length
        housing = (
            (x <= hx_hi + s)
            & (x >= hx_hi - geom.housing_length - back - s)
            & (y <= geom.housing_width / 2 + s)
            & (z <= geom.housing_height / 2 + s)
        )
        out[sl] = (finger | housing).sum(axis=1) >= min_hits
    return out


def voxel_downsample(points: np.ndarray, voxel: float) -> np.ndarray:
    """One point (the first) per ``voxel``-sized cell, order preserved."""
    if len(points) == 0:
        return points
    key = np.floor((points - points.min(axis=0)) / voxel).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    return points[np.sort(first)]
