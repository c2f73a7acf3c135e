"""Gripper-model collision: surface points inside the finger and palm boxes, and the table.

The boxes are graspnetAPI's evaluation model (see ``GripperGeometry``). A grasp collides
when any point of a dense surface sample lies in a box. The test for one grasp point runs
over all its views, angles and depths at once: the points are rotated into each grasp's
frame once (one matrix product over the (view, angle) pairs still in question), the
height band |z| < h/2 and the x-range drop most points, and only the few left are tested
against each depth's boxes.
"""

from __future__ import annotations

import numpy as np

from fgc_sim.grasp.gripper import GripperGeometry

#: Budget of (surface point, grasp rotation) pairs per batch; bounds peak memory.
_PAIR_BUDGET = 1_000_000


def gripper_hits_points(
    rel: np.ndarray,
    rotations: np.ndarray,
    widths: np.ndarray,
    depths: np.ndarray,
    mask: np.ndarray,
    gripper: GripperGeometry,
) -> np.ndarray:
    """Which grasps (V, A, D) at one grasp centre have a point of ``rel`` inside the gripper.

    ``rel`` (M, 3): points relative to the grasp centre, in the frame of ``rotations``
    (V, A, 3, 3). ``widths`` (V, A, D) are the openings; only grasps where ``mask`` is True
    are tested (the rest come back False), and only (view, angle) pairs with one such
    grasp are rotated at all.
    """
    n_v, n_a, n_d = widths.shape
    out = np.zeros((n_v, n_a, n_d), dtype=bool)
    va = np.flatnonzero(mask.reshape(n_v * n_a, n_d).any(axis=1))
    if len(rel) == 0 or len(va) == 0:
        return out
    rel32 = np.asarray(rel, dtype=np.float32)
    rot = np.asarray(rotations, dtype=np.float32).reshape(n_v * n_a, 3, 3)
    w_all = np.where(mask, widths, 0.0).reshape(n_v * n_a, n_d).astype(np.float32)
    out_flat = out.reshape(n_v * n_a, n_d)
    h2, fw = gripper.height / 2, gripper.finger_width
    x_lo = -gripper.depth_base - gripper.plate_thickness
    x_plate_hi = -gripper.depth_base
    d_max = float(np.max(depths))
    step = max(1, _PAIR_BUDGET // len(rel32))
    for start in range(0, len(va), step):
        idx = va[start : start + step]
        coords = np.tensordot(rel32, rot[idx], axes=([1], [1]))  # (M, n, 3) grasp-frame coords
        x, y, z = coords[..., 0], np.abs(coords[..., 1]), coords[..., 2]
        w = w_all[idx]  # (n, D)
        reach = w.max(axis=1) / 2 + fw
        cand = (np.abs(z) < h2) & (x > x_lo) & (x < d_max) & (y <= reach)
        m_idx, g_idx = np.nonzero(cand)
        if len(m_idx) == 0:
            continue
        xk, yk = x[m_idx, g_idx][:, None], y[m_idx, g_idx][:, None]
        half = w[g_idx] / 2  # (K, D)
        in_plate = (xk > x_lo) & (xk <= x_plate_hi)
        in_finger = (xk > x_plate_hi) & (xk < depths[None, :]) & (yk >= half)
        inside = (yk <= half + fw) & (in_plate | in_finger)  # (K, D)
        k_hit, d_hit = np.nonzero(inside)
        out_flat[idx[g_idx[k_hit]], d_hit] = True
    return out & mask


def box_min_z(
    z_row: np.ndarray, centre_z: np.ndarray, width: np.ndarray, depth: np.ndarray, gripper: GripperGeometry
) -> np.ndarray:
    """Lowest world z of any gripper box, per grasp (n,), for the table-plane test.

    ``z_row`` (n, 3) is the third row of each grasp's world rotation, ``centre_z`` (n,) the
    grasp centre's world z; ``width`` and ``depth`` (n,). A box's lowest corner is its
    centre's z minus the sum of |z_row| times its half-extents.
    """
    h2, fw, db, pt = gripper.height / 2, gripper.finger_width, gripper.depth_base, gripper.plate_thickness
    az = np.abs(z_row)
    half_w = width / 2
    lowest = np.full(np.shape(width), np.inf)
    # (centre x, centre |y|, half x, half y) of fingers and plate; z centre 0, half h/2.
    finger = ((depth - db) / 2, half_w + fw / 2, (depth + db) / 2, fw / 2)
    plate = (-db - pt / 2, 0.0 * half_w, pt / 2, half_w + fw)
    for cx, cy, hx, hy in (finger, plate):
        for sign in (-1.0, 1.0):
            mid_z = centre_z + z_row[:, 0] * cx + sign * z_row[:, 1] * cy
            low = mid_z - az[:, 0] * hx - az[:, 1] * hy - az[:, 2] * h2
            lowest = np.minimum(lowest, low)
    return lowest
