"""GraspNet's discrete grasp orientations: Fibonacci views, in-plane angles, depths.

The label layout (Np, 300, 12, 4) indexes views, angles and depths in exactly the order
graspnetAPI uses, so our labels load where GraspNet-1Billion labels do.
"""

from __future__ import annotations

import numpy as np

NUM_VIEWS = 300
NUM_ANGLES = 12
#: In-plane rotation classes k*pi/12, k = 0..11.
ANGLES = np.arange(NUM_ANGLES) * np.pi / NUM_ANGLES
#: Depth classes (fingertip distance past the grasp centre along approach).
DEPTHS = np.array([0.01, 0.02, 0.03, 0.04])

_PHI = (np.sqrt(5.0) - 1.0) / 2.0


def generate_views(n: int = NUM_VIEWS) -> np.ndarray:
    """Unit view vectors on a Fibonacci lattice, (n, 3); the approach direction is -view."""
    if n < 1:
        raise ValueError(f"number of views must be >= 1, got {n}")
    i = np.arange(n)
    z = (2 * i + 1) / n - 1
    r = np.sqrt(np.clip(1 - z**2, 0.0, None))
    ang = 2 * np.pi * i * _PHI
    return np.stack([r * np.cos(ang), r * np.sin(ang), z], axis=1)


def approach_frames(approach: np.ndarray) -> np.ndarray:
    """Rotations (..., 3, 3) with x = approach at in-plane angle 0 (graspnetAPI's frame).

    y = (-a_y, a_x, 0) normalised, or (0, 1, 0) where the approach is vertical; z = x cross y.
    """
    a = np.asarray(approach, dtype=np.float64)
    x = a / np.linalg.norm(a, axis=-1, keepdims=True)
    y = np.stack([-x[..., 1], x[..., 0], np.zeros_like(x[..., 0])], axis=-1)
    ny = np.linalg.norm(y, axis=-1, keepdims=True)
    degenerate = ny[..., 0] == 0
    y = np.where(degenerate[..., None], np.array([0.0, 1.0, 0.0]), y / np.where(ny == 0, 1.0, ny))
    z = np.cross(x, y)
    return np.stack([x, y, z], axis=-1)


def viewpoint_to_matrix(approach: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Grasp rotations R = [x y z] @ Rx(angle), broadcast over approach (..., 3) and angle (...)."""
    base = approach_frames(approach)
    ang = np.asarray(angle, dtype=np.float64)
    c, s = np.cos(ang), np.sin(ang)
    one, zero = np.ones_like(c), np.zeros_like(c)
    rx = np.stack(
        [np.stack([one, zero, zero], -1), np.stack([zero, c, -s], -1), np.stack([zero, s, c], -1)],
        axis=-2,
    )
    return base @ rx


def grasp_rotations(n_views: int = NUM_VIEWS, angles: np.ndarray = ANGLES) -> np.ndarray:
    """The template rotations (n_views, n_angles, 3, 3) of the label layout."""
    approach = -generate_views(n_views)
    return viewpoint_to_matrix(approach[:, None, :], np.asarray(angles)[None, :])
