"""Hybrid physical metric (HPM, Lu et al. 2022): force closure refined by three geometric terms.

S = 0.7 S_t + 0.2 S_f1 S_f2 + 0.05 S_g + 0.05 S_c, then min-max normalised per object.
Each term is a function here so it can be inspected or reweighted on its own:

- S_f1 flatness: mean cosine between the contact normal and its K nearest surface normals;
- S_f2 alignment: mean |cos| between the contact normals and the contact line;
- S_g gravity: distance from the centre of mass to the contact line, normalised, inverted;
- S_c clearance: smaller distance between a fingertip end point and its contact, normalised.

Choices that differ from the authors' code are listed in docs/labels.md.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

#: lambda_t, lambda_f, lambda_g, lambda_c of the paper.
HPM_WEIGHTS = (0.7, 0.2, 0.05, 0.05)
#: Neighbours for flatness (Open3D's default KNN in the authors' code).
FLATNESS_K = 30
#: Neighbour normals with cos below this are taken as the far side of a thin wall.
FAR_SIDE_COS = -0.5


def contact_flatness(
    tree: cKDTree,
    sample_normals: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    k: int = FLATNESS_K,
    workers: int = 1,
) -> np.ndarray:
    """S_f1 of single contacts (...): mean cos(normal, neighbour normals), negatives -> 0.

    Neighbours are the ``k`` surface-sample points nearest each contact (a ray hit), with
    their face normals; the contact's own normal is its hit face's. Neighbours facing
    away by more than 120 degrees are the far side of a thin wall (a mug's, a box lid's),
    not the contact's surface, and are left out of the mean.
    """
    shape = points.shape[:-1]
    q = points.reshape(-1, 3)
    n = normals.reshape(-1, 3)
    out = np.full(len(q), np.nan)
    ok = np.isfinite(q).all(axis=1) & np.isfinite(n).all(axis=1)
    if ok.any():
        k_eff = min(k, tree.n)
        _, nb = tree.query(q[ok], k=k_eff, workers=workers)
        nb = nb.reshape(-1, k_eff)
        cos = np.einsum("qkj,qj->qk", sample_normals[nb], n[ok])
        same_side = cos > FAR_SIDE_COS
        mean = np.sum(cos * same_side, axis=1) / np.maximum(same_side.sum(axis=1), 1)
        out[ok] = np.clip(mean, 0.0, 1.0)
    return out.reshape(shape)


def normal_alignment(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """S_f2 (...): mean over both contacts of |cos| between normal and contact line."""
    line = points[..., 1, :] - points[..., 0, :]
    with np.errstate(invalid="ignore", divide="ignore"):
        u = line / np.linalg.norm(line, axis=-1, keepdims=True)
    cos = np.abs(np.einsum("...ci,...i->...c", normals, u))
    return cos.mean(axis=-1)


def gravity_distance(points: np.ndarray, center_of_mass: np.ndarray) -> np.ndarray:
    """Distance (...) from the centre of mass to the line through the two contacts (eq. 2)."""
    a = points[..., 0, :] - center_of_mass
    b = points[..., 1, :] - center_of_mass
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.linalg.norm(np.cross(a, b), axis=-1) / np.linalg.norm(a - b, axis=-1)


def end_point_gap(x: np.ndarray, y: np.ndarray, width: np.ndarray, depth: np.ndarray) -> np.ndarray:
    """Smaller distance (...) between a fingertip end point and its finger's contact.

    In the grasp frame the end points are the inner fingertip corners (depth, -+width/2);
    ``x``, ``y`` (..., 2) are the left / right contacts. ``depth`` broadcasts over width.
    """
    half = width / 2
    gap_l = np.hypot(depth - x[..., 0], y[..., 0] + half)
    gap_r = np.hypot(depth - x[..., 1], half - y[..., 1])
    return np.minimum(gap_l, gap_r)


def minmax(values: np.ndarray, valid: np.ndarray, invert: bool = False) -> np.ndarray:
    """Min-max to [0, 1] over ``valid`` entries (1 - that if ``invert``); NaN elsewhere (float32).

    A constant term (one valid grasp, or all equal) maps to 1: it ranks nothing.
    """
    out = np.full(values.shape, np.nan, dtype=np.float32)
    v = values[valid].astype(np.float64)
    if v.size == 0:
        return out
    lo, hi = float(np.min(v)), float(np.max(v))
    scaled = (v - lo) / (hi - lo) if hi > lo else np.ones_like(v)
    out[valid] = 1.0 - scaled if (invert and hi > lo) else scaled
    return out


def hybrid_score(
    s_t: np.ndarray,
    s_f1: np.ndarray,
    s_f2: np.ndarray,
    s_g: np.ndarray,
    s_c: np.ndarray,
    valid: np.ndarray,
    weights: tuple[float, float, float, float] = HPM_WEIGHTS,
    floor: float = 0.01,
) -> np.ndarray:
    """Weighted sum, min-max normalised over valid grasps to [floor, 1]; -1 invalid (float32).

    ``floor`` > 0 keeps the worst valid grasp above 0, so the usual "label > 0 is
    positive" masking does not silently drop it (the authors' code maps it to 0).
    """
    lt, lf, lg, lc = weights
    raw = np.full(valid.shape, np.nan)
    raw[valid] = (
        lt * s_t[valid].astype(np.float64)
        + lf * s_f1[valid].astype(np.float64) * s_f2[valid]
        + lg * s_g[valid].astype(np.float64)
        + lc * s_c[valid].astype(np.float64)
    )
    norm = minmax(raw, valid)
    out = np.full(valid.shape, -1.0, dtype=np.float32)
    out[valid] = floor + (1.0 - floor) * norm[valid]
    return out
