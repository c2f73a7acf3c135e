"""Surface normals of a point cloud by local PCA, shared by the heuristic policy and the decode.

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
