"""Surface normals of a point cloud by local PCA, shared by the heuristic policy, the decode
and the networks' optional normal input channels.

Kept free of heavy imports (no MuJoCo, no torch): the cloud-only policies and the network
decode both call it.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


def pca_normals(points: np.ndarray, tree: cKDTree, queries: np.ndarray, k: int) -> np.ndarray:
    """Unsigned unit normals (m, 3) at ``queries``: the least principal axis of the k nearest ``points``.

    ``tree`` indexes ``points``; ``k`` is capped at their number.
    """
    k = min(k, len(points))
    _, nb = tree.query(queries, k=k)
    nb = np.asarray(nb).reshape(len(queries), k)
    local = points[nb] - points[nb].mean(axis=1, keepdims=True)
    return np.linalg.eigh(np.einsum("mki,mkj->mij", local, local))[1][:, :, 0]


def neighbour_normals(points: np.ndarray, neighbours: np.ndarray, viewpoint: np.ndarray) -> np.ndarray:
    """Unit normals (N, 3) at every point of ``points``, turned towards ``viewpoint``, from given
    neighbour indices (N, k; row i: the neighbours of point i).

    For callers that keep the neighbour indices of a cloud whose points then move a little
    (the network's training clouds: a cached subsample under fresh depth noise). The
    covariance is a batched matrix product (a few times faster than ``pca_normals``' einsum,
    equal to rounding).
    """
    group = points[neighbours]
    local = group - group.mean(axis=1, keepdims=True)
    normals = np.linalg.eigh(np.matmul(local.transpose(0, 2, 1), local))[1][:, :, 0]
    flip = np.einsum("ij,ij->i", normals, viewpoint - points) < 0
    normals[flip] *= -1
    return normals


def oriented_normals(points: np.ndarray, tree: cKDTree, k: int, viewpoint: np.ndarray) -> np.ndarray:
    """Unit normals (M, 3) at every point of ``points``, turned towards ``viewpoint`` (the camera).

    A single view sees only the camera side of a surface, so the side facing the camera is
    the outward one.
    """
    normals = pca_normals(points, tree, points, k)
    flip = np.einsum("ij,ij->i", normals, viewpoint - points) < 0
    normals[flip] *= -1
    return normals
