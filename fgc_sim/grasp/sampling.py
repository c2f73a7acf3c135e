"""Evenly spaced points on a mesh surface, deterministic for a seed.

Used twice with different spacings: sparse grasp points (GraspNet's label ``points``) and a
dense cloud (with face normals) for gripper collision and flatness. An area-weighted
random over-sample thinned to one point per voxel gives roughly even, hole-free coverage,
which the collision test needs, without a sequential Poisson-disk loop.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

#: Random candidates drawn per voxel-sized patch of area before thinning.
OVERSAMPLE = 6.0
#: Upper bound on candidates so a tiny spacing on a big mesh cannot exhaust memory.
MAX_CANDIDATES = 3_000_000


@dataclass(frozen=True)
class SurfaceSample:
    """Points on the surface with the outward normal of the face each lies on."""

    points: np.ndarray  # (M, 3) float64
    normals: np.ndarray  # (M, 3) float64, unit
    faces: np.ndarray  # (M,) int64 face index


def sample_surface_even(
    mesh: trimesh.Trimesh,
    spacing: float,
    seed: int = 0,
    max_points: int | None = None,
) -> SurfaceSample:
    """About one point per ``spacing``-sized voxel of the surface, same seed same points.

    ``max_points`` caps the count by a seeded random subset (the benchmark's 100-point
    object, or a quick preview); ``None`` keeps them all.
    """
    if not spacing > 0:
        raise ValueError(f"sampling spacing must be > 0, got {spacing!r}")
    rng = np.random.default_rng(seed)
    areas = mesh.area_faces
    total = float(areas.sum())
    if not np.isfinite(total) or total <= 0:
        raise ValueError("mesh has no surface area to sample")
    n = int(min(MAX_CANDIDATES, max(64, np.ceil(OVERSAMPLE * total / spacing**2))))
    # Area-weighted face choice and uniform barycentrics, drawn from our own generator.
    cdf = np.cumsum(areas)
    face = np.searchsorted(cdf, rng.random(n) * cdf[-1], side="right")
    face = np.minimum(face, len(areas) - 1)
    u, v = rng.random(n), rng.random(n)
    flip = u + v > 1
    u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
    tri = mesh.triangles[face]
    pts = tri[:, 0] + u[:, None] * (tri[:, 1] - tri[:, 0]) + v[:, None] * (tri[:, 2] - tri[:, 0])
    # One point per voxel: the candidate nearest the voxel centre, which spaces the kept
    # points more regularly than keeping an arbitrary one.
    rel = (pts - pts.min(axis=0)) / spacing
    vox = np.floor(rel).astype(np.int64)
    dims = vox.max(axis=0) + 1
    key = (vox[:, 0] * dims[1] + vox[:, 1]) * dims[2] + vox[:, 2]
    d2 = np.sum((rel - vox - 0.5) ** 2, axis=1)
    order = np.lexsort((d2, key))
    first = np.ones(len(order), dtype=bool)
    first[1:] = key[order][1:] != key[order][:-1]
    keep = np.sort(order[first])
    if max_points is not None and len(keep) > max_points:
        keep = np.sort(rng.choice(keep, size=max_points, replace=False))
    normals = mesh.face_normals[face[keep]]
    return SurfaceSample(points=pts[keep], normals=normals, faces=face[keep])


def sample_grasp_points(
    mesh: trimesh.Trimesh, spacing: float = 0.01, seed: int = 0, max_points: int | None = None
) -> np.ndarray:
    """Grasp centres (Np, 3) on the surface, spaced about ``spacing`` apart."""
    return sample_surface_even(mesh, spacing, seed, max_points).points
