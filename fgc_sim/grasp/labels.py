"""An object's full grasp-label set (GraspNet layout) with FCM and HPM, cached on disk.

``compute_object_labels(mesh, center_of_mass)`` is the core: it only needs a
``trimesh.Trimesh`` in the object frame (metres) and a centre of mass, so it runs on any
mesh; ``labels_for_asset`` is the thin wrapper for ``fgc_sim.sim.objects.ObjectAsset``.
Results are keyed by the mesh's content, the parameters and ``LABEL_FORMAT_VERSION``, and
written atomically, so a changed input misses the cache and an interrupted run leaves
nothing behind.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import trimesh
from scipy.spatial import cKDTree

from fgc_sim.cache import cache_path, content_hash, load_npz, save_npz_atomic
from fgc_sim.grasp.collision import gripper_hits_points
from fgc_sim.grasp.contacts import grasp_contacts
from fgc_sim.grasp.fcm import MU_LEVELS, force_closure_score, friction_angles, min_friction
from fgc_sim.grasp.gripper import DEFAULT_GRIPPER, GripperGeometry
from fgc_sim.grasp.hpm import (
    FLATNESS_K,
    HPM_WEIGHTS,
    contact_flatness,
    end_point_gap,
    gravity_distance,
    hybrid_score,
    minmax,
    normal_alignment,
)
from fgc_sim.grasp.sampling import sample_surface_even
from fgc_sim.grasp.status import GraspStatus
from fgc_sim.grasp.views import DEPTHS, NUM_ANGLES, NUM_VIEWS, generate_views, grasp_rotations

#: Bump when the label definition or the stored layout changes: old cache entries miss.
LABEL_FORMAT_VERSION = 1
CACHE_KIND = "labels"
#: Grasp points per ray-casting batch (each is 300 x 12 x 7 lines x 2 rays).
POINT_CHUNK = 8


@dataclass(frozen=True)
class LabelParams:
    """Everything that changes the labels besides the mesh and its centre of mass."""

    #: Spacing of the grasp points on the surface (m); GraspNet's are denser (~0.005).
    grasp_spacing: float = 0.01
    #: Spacing of the dense surface sample used for collision and flatness (m).
    surface_spacing: float = 0.003
    seed: int = 0
    #: Cap on grasp points (seeded subset); None keeps all.
    max_points: int | None = None
    n_views: int = NUM_VIEWS
    n_angles: int = NUM_ANGLES
    depths: tuple[float, ...] = tuple(float(d) for d in DEPTHS)
    mu_levels: tuple[float, ...] = tuple(float(m) for m in MU_LEVELS)
    flatness_k: int = FLATNESS_K
    weights: tuple[float, float, float, float] = HPM_WEIGHTS
    #: HPM of the worst valid grasp (the authors' code gives it 0).
    hpm_floor: float = 0.01
    gripper: GripperGeometry = DEFAULT_GRIPPER

    def as_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["gripper"] = self.gripper.as_dict()
        return d

    @staticmethod
    def from_dict(d: dict[str, Any]) -> LabelParams:
        d = dict(d)
        d["gripper"] = GripperGeometry(**d["gripper"])
        for k in ("depths", "mu_levels", "weights"):
            d[k] = tuple(d[k])
        return LabelParams(**d)


@dataclass
class ObjectLabels:
    """Grasp labels of one object in its model frame; grasp arrays are (Np, V, A, D).

    Invalid grasps have ``fcm == hpm == -1`` and term values -1; ``status`` says why.
    ``mu`` is GraspNet's raw ``scores``: the smallest passing friction coefficient for the
    contact pair, -1 where none passes or there are no contacts (it ignores collision,
    as GraspNet's does); ``fcm`` = 1.1 - mu also requires no collision and a valid width.
    """

    name: str
    points: np.ndarray  # (Np, 3) float32 grasp centres
    width: np.ndarray  # float32 opening, 0 where no contacts
    collision: np.ndarray  # bool, with the object itself
    status: np.ndarray  # uint8 GraspStatus
    mu: np.ndarray  # float32
    fcm: np.ndarray  # float32 S_t in [0.1, 1] or -1
    hpm: np.ndarray  # float32 in [hpm_floor, 1] or -1
    s_f1: np.ndarray  # float32 terms as weighted in HPM, -1 invalid
    s_f2: np.ndarray
    s_g: np.ndarray
    s_c: np.ndarray
    surface_points: np.ndarray  # (M, 3) float32 dense surface sample (scene collisions)
    surface_normals: np.ndarray  # (M, 3) float32
    center_of_mass: np.ndarray  # (3,)
    params: LabelParams
    key: str
    meta: dict[str, Any] = field(default_factory=dict)
    from_cache: bool = False

    @property
    def valid(self) -> np.ndarray:
        return self.fcm > 0

    @property
    def depths(self) -> np.ndarray:
        return np.asarray(self.params.depths)

    @property
    def angles(self) -> np.ndarray:
        return np.arange(self.params.n_angles) * np.pi / self.params.n_angles

    @property
    def views(self) -> np.ndarray:
        return generate_views(self.params.n_views)

    @property
    def rotations(self) -> np.ndarray:
        """Template grasp rotations (V, A, 3, 3) in the object frame."""
        return grasp_rotations(self.params.n_views, self.angles)

    @property
    def offsets(self) -> np.ndarray:
        """GraspNet ``offsets`` (Np, V, A, D, 3) = [angle, depth, width], float32."""
        a = np.broadcast_to(self.angles[None, None, :, None], self.width.shape)
        d = np.broadcast_to(self.depths[None, None, None, :], self.width.shape)
        return np.stack([a, d, self.width], axis=-1).astype(np.float32)

    def scores(self, metric: str) -> np.ndarray:
        """Label of one metric: ``"fcm"`` (S_t), ``"hpm"``, or ``"mu"`` (GraspNet raw)."""
        if metric not in ("fcm", "hpm", "mu"):
            raise ValueError(f"unknown metric {metric!r}; expected 'fcm', 'hpm' or 'mu'")
        return getattr(self, metric)

    def hpm_with_weights(self, weights: tuple[float, float, float, float]) -> np.ndarray:
        """HPM under other term weights (lambda_t, lambda_f, lambda_g, lambda_c), from the stored terms.

        Why: asking which term of HPM changes which grasps a label prefers needs the label
        with one term left out or alone, without relabelling the mesh. The stored terms are
        float16, so at the default weights this equals ``hpm`` up to that rounding; the
        per-object min-max and the floor are those of the labels.
        """
        if len(weights) != 4 or not all(np.isfinite(w) and w >= 0 for w in weights):
            raise ValueError(f"HPM weights must be four finite numbers >= 0, got {weights!r}")
        return hybrid_score(
            self.fcm, self.s_f1, self.s_f2, self.s_g, self.s_c, self.valid, weights, self.params.hpm_floor
        )

    def graspnet_dict(self) -> dict[str, np.ndarray]:
        """Arrays under GraspNet-1Billion's ``{obj}_labels.npz`` names, plus ours."""
        return {
            "points": self.points,
            "offsets": self.offsets,
            "collision": self.collision,
            "scores": self.mu,
            "fcm": self.fcm,
            "hpm": self.hpm,
            "new_scores": self.hpm,  # FGC-GraspNet's FGC_label name
        }


class _AssetLike(Protocol):
    name: str
    mesh: trimesh.Trimesh
    center_of_mass: np.ndarray


def validate_mesh(mesh: Any, name: str) -> trimesh.Trimesh:
    """Reject what cannot be labelled, with the mesh's name; fix an inside-out closed mesh."""
    if not isinstance(mesh, trimesh.Trimesh):
        raise ValueError(f"mesh {name!r}: expected a trimesh.Trimesh, got {type(mesh).__name__}")
    v = np.asarray(mesh.vertices)
    f = np.asarray(mesh.faces)
    if len(v) == 0 or len(f) == 0:
        raise ValueError(f"mesh {name!r} is empty ({len(v)} vertices, {len(f)} faces)")
    if not np.isfinite(v).all():
        raise ValueError(f"mesh {name!r} has non-finite vertex coordinates")
    if f.min() < 0 or f.max() >= len(v):
        raise ValueError(f"mesh {name!r} has face indices outside its {len(v)} vertices")
    area = float(mesh.area)
    if not np.isfinite(area) or area <= 0:
        raise ValueError(f"mesh {name!r} has no surface area")
    if mesh.is_watertight and mesh.volume < 0:
        mesh = mesh.copy()
        mesh.invert()
    return mesh


def _check_com(center_of_mass: np.ndarray, name: str) -> np.ndarray:
    com = np.asarray(center_of_mass, dtype=np.float64).reshape(-1)
    if com.shape != (3,) or not np.isfinite(com).all():
        raise ValueError(f"mesh {name!r}: centre of mass must be 3 finite numbers, got {center_of_mass!r}")
    return com


def label_key(mesh: trimesh.Trimesh, center_of_mass: np.ndarray, params: LabelParams) -> str:
    """Cache key: mesh content + centre of mass + parameters + format version."""
    return content_hash(
        f"labels-v{LABEL_FORMAT_VERSION}",
        np.asarray(mesh.vertices, dtype=np.float64),
        np.asarray(mesh.faces, dtype=np.int64),
        np.asarray(center_of_mass, dtype=np.float64),
        params.as_dict(),
    )


def label_cache_path(key: str) -> Path:
    return cache_path(CACHE_KIND, key)


def compute_object_labels(
    mesh: trimesh.Trimesh,
    center_of_mass: np.ndarray,
    params: LabelParams | None = None,
    name: str = "mesh",
    cache: bool = True,
    progress: Callable[[int, int], None] | None = None,
    workers: int = 1,
) -> ObjectLabels:
    """Labels of one object: from the cache when present, else computed (and cached).

    ``progress(done, total)`` is called with grasp points finished so far after each
    batch. ``workers`` goes to the KD-tree queries.
    """
    params = params or LabelParams()
    mesh = validate_mesh(mesh, name)
    com = _check_com(center_of_mass, name)
    key = label_key(mesh, com, params)
    path = label_cache_path(key)
    if cache:
        stored = load_npz(path)
        if stored is not None:
            try:
                return _from_arrays(stored, key)
            except (KeyError, ValueError, TypeError):
                path.unlink(missing_ok=True)
    labels = _compute(mesh, com, params, name, key, progress, workers)
    if cache:
        save_npz_atomic(path, **_to_arrays(labels))
    return labels


def compute_point_labels(
    mesh: trimesh.Trimesh,
    center_of_mass: np.ndarray,
    points: np.ndarray,
    params: LabelParams | None = None,
    name: str = "mesh",
    workers: int = 1,
) -> ObjectLabels:
    """Labels for grasp centres you choose (Np, 3) on the mesh surface; never cached.

    For tests, for relabelling a few points, or for points from another sampler. The
    per-object normalisations (S_g, S_c, HPM) run over these points' grasps only.
    """
    params = params or LabelParams()
    mesh = validate_mesh(mesh, name)
    com = _check_com(center_of_mass, name)
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) == 0 or not np.isfinite(pts).all():
        raise ValueError(f"mesh {name!r}: grasp points must be a non-empty finite (N, 3) array")
    key = content_hash(label_key(mesh, com, params), pts)
    return _compute(mesh, com, params, name, key, None, workers, points=pts)


def labels_for_asset(asset: _AssetLike, params: LabelParams | None = None, **kwargs: Any) -> ObjectLabels:
    """``compute_object_labels`` for an ``ObjectAsset`` (its mesh, centre of mass and name)."""
    return compute_object_labels(asset.mesh, asset.center_of_mass, params, name=asset.name, **kwargs)


@dataclass(frozen=True)
class GraspTerms:
    """Per grasp (c, V, A, D): status, opening, self-collision, friction and the raw HPM terms.

    Everything a label needs before the per-object normalisations (S_g, S_c and the HPM
    min-max run over all of an object's valid grasps, see ``GraspScorer``). Terms are nan
    where the grasp is not valid.
    """

    status: np.ndarray  # uint8 GraspStatus
    width: np.ndarray  # float32 finger opening (the contacts' or the given one), 0 where no contacts
    collision: np.ndarray  # bool, with the object itself
    mu: np.ndarray  # float32 smallest passing friction, -1 where none or no contacts
    flatness: np.ndarray  # float32 F1, mean over the two contacts
    alignment: np.ndarray  # float32 F2
    gravity_distance: np.ndarray  # float32 (m)
    end_gap: np.ndarray  # float32 (m)


def grasp_terms(
    mesh: trimesh.Trimesh,
    tree: cKDTree,
    surface_normals: np.ndarray,
    com: np.ndarray,
    points: np.ndarray,
    rotations: np.ndarray,
    depths: np.ndarray,
    params: LabelParams,
    workers: int = 1,
    opening: float | None = None,
) -> GraspTerms:
    """Label terms of the grasps ``points`` (c, 3) x ``rotations`` (V, A, 3, 3) x ``depths``.

    ``tree`` indexes the dense surface sample (its ``data`` are the points) whose normals
    are ``surface_normals``: it serves the gripper-body collision and the flatness term.
    ``opening`` places the fingers at a given width instead of the contacts' (see
    ``grasp_contacts``); the end-gap term then still puts the fingertips where the labels
    would for these contacts (their distance plus the margin, symmetric about the centre),
    widened just enough to clear the farther contact of an off-centre grasp: slack in the
    opening earns nothing, an off-centre grasp gets the smaller gap, and a label-grid grasp
    at its label width keeps its label.
    """
    g = params.gripper
    surface_points = tree.data
    radius = g.bounding_radius(float(np.max(depths)))
    con = grasp_contacts(mesh, points, rotations, depths, g, opening)
    ok = con.status == GraspStatus.VALID
    coll = con.ray_collision.copy()
    for i, p in enumerate(points):
        near = tree.query_ball_point(p, radius)
        rel = surface_points[near] - p
        coll[i] |= gripper_hits_points(rel, rotations, con.width[i], depths, ok[i] & ~coll[i], g)
    coll &= ok
    coll |= con.status == GraspStatus.COLLISION  # a given opening's finger inside the object
    mu = np.where(ok, min_friction(friction_angles(con.points, con.normals), params.mu_levels), -1.0)
    status = con.status.copy()
    status[coll] = GraspStatus.COLLISION
    status[ok & ~coll & (mu <= 0)] = GraspStatus.NO_FORCE_CLOSURE
    valid = status == GraspStatus.VALID

    def on_valid(values: np.ndarray) -> np.ndarray:
        out = np.full(valid.shape, np.nan, dtype=np.float32)
        out[valid] = values
        return out

    cp, cn = con.points[valid], con.normals[valid]  # (n, 2, 3)
    flat = contact_flatness(tree, surface_normals, cp, cn, params.flatness_k, workers)
    d_full = np.broadcast_to(depths, valid.shape)
    gap_w = con.width[valid]
    if opening is not None:  # the labels' opening for these contacts, widened to clear the farther one
        yl, yr = con.y[valid][:, 0], con.y[valid][:, 1]
        gap_w = np.maximum(yr - yl + g.width_margin, 2 * np.maximum(-yl, yr))
    return GraspTerms(
        status=status,
        width=np.where(ok, con.width, 0.0).astype(np.float32),
        collision=coll,
        mu=mu.astype(np.float32),
        flatness=on_valid(flat.mean(axis=-1)),
        alignment=on_valid(normal_alignment(cp, cn)),
        gravity_distance=on_valid(gravity_distance(cp, com)),
        end_gap=on_valid(end_point_gap(con.x[valid], con.y[valid], gap_w, d_full[valid])),
    )


def _compute(
    mesh: trimesh.Trimesh,
    com: np.ndarray,
    params: LabelParams,
    name: str,
    key: str,
    progress: Callable[[int, int], None] | None,
    workers: int,
    points: np.ndarray | None = None,
) -> ObjectLabels:
    t0 = time.perf_counter()
    try:
        if points is None:
            points = sample_surface_even(mesh, params.grasp_spacing, params.seed, params.max_points).points
        surface = sample_surface_even(mesh, params.surface_spacing, params.seed + 1)
    except ValueError as exc:
        raise ValueError(f"mesh {name!r}: {exc}") from exc
    tree = cKDTree(surface.points)
    angles = np.arange(params.n_angles) * np.pi / params.n_angles
    depths = np.asarray(params.depths, dtype=np.float64)
    rotations = grasp_rotations(params.n_views, angles)

    shape = (len(points), params.n_views, params.n_angles, len(depths))
    status = np.empty(shape, dtype=np.uint8)
    width = np.zeros(shape, dtype=np.float32)
    collision = np.zeros(shape, dtype=bool)
    mu = np.full(shape, -1.0, dtype=np.float32)
    f1, f2, g_dist, c_gap = (np.full(shape, np.nan, dtype=np.float32) for _ in range(4))

    for start in range(0, len(points), POINT_CHUNK):
        sl = slice(start, min(start + POINT_CHUNK, len(points)))
        t = grasp_terms(mesh, tree, surface.normals, com, points[sl], rotations, depths, params, workers)
        status[sl], collision[sl], mu[sl], width[sl] = t.status, t.collision, t.mu, t.width
        f1[sl], f2[sl], g_dist[sl], c_gap[sl] = t.flatness, t.alignment, t.gravity_distance, t.end_gap
        if progress is not None:
            progress(sl.stop, len(points))

    valid = status == GraspStatus.VALID
    fcm = np.where(valid, force_closure_score(mu), -1.0).astype(np.float32)
    s_g = minmax(g_dist, valid, invert=True)
    s_c = minmax(c_gap, valid)
    hpm = hybrid_score(fcm, f1, f2, s_g, s_c, valid, params.weights, params.hpm_floor)

    def term(x: np.ndarray) -> np.ndarray:
        # Rounded to the stored float16 so fresh and cached labels are identical.
        return _f16(np.where(valid, x, -1.0))

    gv, cv = g_dist[valid], c_gap[valid]
    meta = {
        "name": name,
        "format_version": LABEL_FORMAT_VERSION,
        "n_points": int(len(points)),
        "n_surface_points": int(len(surface.points)),
        "n_grasps": int(valid.size),
        "n_valid": int(valid.sum()),
        "status_counts": {s.name: int((status == s).sum()) for s in GraspStatus},
        "gravity_distance_range": [float(gv.min()), float(gv.max())] if gv.size else None,
        "end_gap_range": [float(cv.min()), float(cv.max())] if cv.size else None,
        "seconds": round(time.perf_counter() - t0, 3),
        "mesh_watertight": bool(mesh.is_watertight),
    }
    return ObjectLabels(
        name=name,
        points=points.astype(np.float32),
        width=width,
        collision=collision,
        status=status,
        mu=np.where(mu > 0, mu, -1.0).astype(np.float32),
        fcm=fcm,
        hpm=hpm,
        s_f1=term(f1),
        s_f2=term(f2),
        s_g=term(s_g),
        s_c=term(s_c),
        surface_points=surface.points.astype(np.float32),
        surface_normals=_f16(surface.normals),
        center_of_mass=com,
        params=params,
        key=key,
        meta=meta,
    )


def _f16(x: np.ndarray) -> np.ndarray:
    """float32 holding float16-representable values (the on-disk precision)."""
    return np.asarray(x).astype(np.float16).astype(np.float32)


# --- storage: float16 / uint8 where the values allow it, compressed by savez_compressed ---


def _to_arrays(lab: ObjectLabels) -> dict[str, np.ndarray]:
    mu_bin = np.where(lab.mu > 0, np.round(lab.mu * 10), 0).astype(np.uint8)
    return {
        "points": lab.points,
        "width": lab.width,
        "collision": np.packbits(lab.collision, axis=None),
        "status": lab.status,
        "mu_bin": mu_bin,
        "hpm": lab.hpm,
        "s_f1": lab.s_f1.astype(np.float16),
        "s_f2": lab.s_f2.astype(np.float16),
        "s_g": lab.s_g.astype(np.float16),
        "s_c": lab.s_c.astype(np.float16),
        "surface_points": lab.surface_points,
        "surface_normals": lab.surface_normals.astype(np.float16),
        "center_of_mass": lab.center_of_mass,
        "header": np.array(json.dumps({"name": lab.name, "params": lab.params.as_dict(), "meta": lab.meta})),
    }


def _from_arrays(a: dict[str, np.ndarray], key: str) -> ObjectLabels:
    header = json.loads(str(a["header"]))
    params = LabelParams.from_dict(header["params"])
    status = a["status"]
    shape = status.shape
    collision = np.unpackbits(a["collision"], count=int(np.prod(shape))).astype(bool).reshape(shape)
    valid = status == GraspStatus.VALID
    mu_bin = a["mu_bin"].astype(np.float32)
    mu = np.where(mu_bin > 0, mu_bin / 10, -1.0).astype(np.float32)
    fcm = np.where(valid, force_closure_score(mu), -1.0).astype(np.float32)
    return ObjectLabels(
        name=header["name"],
        points=a["points"],
        width=a["width"].astype(np.float32),
        collision=collision,
        status=status,
        mu=mu,
        fcm=fcm,
        hpm=a["hpm"],
        s_f1=a["s_f1"].astype(np.float32),
        s_f2=a["s_f2"].astype(np.float32),
        s_g=a["s_g"].astype(np.float32),
        s_c=a["s_c"].astype(np.float32),
        surface_points=a["surface_points"],
        surface_normals=a["surface_normals"].astype(np.float32),
        center_of_mass=a["center_of_mass"],
        params=params,
        key=key,
        meta=header["meta"],
        from_cache=True,
    )


def save_labels(labels: ObjectLabels, path: Path) -> Path:
    """Write labels to ``path`` (.npz, atomic) in the cache's compact format."""
    return save_npz_atomic(Path(path), **_to_arrays(labels))


def load_labels(path: Path) -> ObjectLabels:
    """Read labels written by ``save_labels``; ValueError naming the file if unreadable."""
    try:
        with np.load(Path(path), allow_pickle=False) as data:
            stored = {k: data[k] for k in data.files}
        return _from_arrays(stored, key=Path(path).stem)
    except (OSError, EOFError, KeyError, ValueError, TypeError) as exc:
        raise ValueError(f"label file {str(path)!r} is not an fgc-sim label file: {exc}") from exc


__all__ = [
    "LABEL_FORMAT_VERSION",
    "LabelParams",
    "ObjectLabels",
    "compute_object_labels",
    "compute_point_labels",
    "labels_for_asset",
    "label_key",
    "label_cache_path",
    "load_labels",
    "save_labels",
    "validate_mesh",
]
