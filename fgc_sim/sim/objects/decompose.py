"""CoACD convex decomposition, cached on disk by mesh content and parameters.

MuJoCo collides meshes through their convex hulls, so a concave object (banana, figurine,
mug) must be a union of convex parts. CoACD is slow (seconds to minutes per object) and
only deterministic for a pinned version and seed, so results are cached as ``.npz``
entries keyed by the mesh bytes, the parameters and ``DECOMPOSITION_VERSION``. Nearly
convex meshes skip CoACD and keep their single hull (fewer contacts, faster physics).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import trimesh

from fgc_sim.cache import cache_path, content_hash, load_npz, save_npz_atomic

DECOMPOSITION_VERSION = 1


@dataclass(frozen=True)
class DecompositionParams:
    """CoACD settings (see ``coacd.run_coacd``) plus our convexity shortcut."""

    threshold: float = 0.05  # concavity tolerance: 0.05 keeps bottle necks and animal legs apart
    max_convex_hull: int = 24  # bounds the contact count per object (physics speed)
    preprocess_resolution: int = 50
    mcts_iterations: int = 100
    max_ch_vertex: int = 64  # decimated hulls: MuJoCo collision cost grows with vertex count
    seed: int = 0
    convex_ratio: float = 0.97  # volume / hull volume above which the hull itself is used


@dataclass(frozen=True)
class ConvexParts:
    """Convex pieces of an object, in the object frame."""

    vertices: list[np.ndarray]
    faces: list[np.ndarray]

    def __len__(self) -> int:
        return len(self.vertices)

    def meshes(self) -> list[trimesh.Trimesh]:
        return [trimesh.Trimesh(v, f, process=False) for v, f in zip(self.vertices, self.faces)]


#: Decimals (metres) of the vertices in ``rounded_decomposition_key``: a nanometre.
KEY_DECIMALS = 9
#: A committed parts folder's index of ``rounded_decomposition_key`` -> file key (``generate_assets``).
MANIFEST = "manifest.json"


def decomposition_key(mesh: trimesh.Trimesh, params: DecompositionParams) -> str:
    return content_hash(
        np.asarray(mesh.vertices, np.float64),
        np.asarray(mesh.faces, np.int64),
        asdict(params),
        f"coacd-v{DECOMPOSITION_VERSION}",
    )


def rounded_decomposition_key(mesh: trimesh.Trimesh, params: DecompositionParams) -> str:
    """The key of the mesh with its vertices rounded to a nanometre.

    Why: a procedural mesh built with numpy's trigonometry differs in the last bits between
    CPUs (numpy dispatches SIMD kernels by CPU: on AVX-512 machines three stand-ins' vertices
    moved by up to 1.4e-17 m), so its exact key misses the committed parts there and CoACD ran
    afresh. Rounding removes such round-off (a vertex within that distance of a rounding
    boundary still flips it: about 3e-8 per coordinate).
    """
    return content_hash(
        np.round(np.asarray(mesh.vertices, np.float64), KEY_DECIMALS),
        np.asarray(mesh.faces, np.int64),
        asdict(params),
        f"coacd-v{DECOMPOSITION_VERSION}-rounded",
    )


def _committed_by_rounded_key(folder: Path, mesh: trimesh.Trimesh, params: DecompositionParams) -> str | None:
    """The file key ``folder``'s manifest records for this mesh up to round-off, or None."""
    import json

    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    objects = json.loads(path.read_text()).get("objects", {})
    wanted = rounded_decomposition_key(mesh, params)
    for entry in objects.values():
        if entry.get("rounded_key") == wanted:
            return str(entry["key"])
    return None


def _pack(parts: ConvexParts) -> dict[str, np.ndarray]:
    return {
        "vertices": np.concatenate(parts.vertices).astype(np.float64),
        "faces": np.concatenate(parts.faces).astype(np.int32),
        "vertex_counts": np.array([len(v) for v in parts.vertices], np.int64),
        "face_counts": np.array([len(f) for f in parts.faces], np.int64),
    }


def _unpack(data: dict[str, np.ndarray]) -> ConvexParts:
    v_split = np.cumsum(data["vertex_counts"])[:-1]
    f_split = np.cumsum(data["face_counts"])[:-1]
    return ConvexParts(list(np.split(data["vertices"], v_split)), list(np.split(data["faces"], f_split)))


def _run_coacd(mesh: trimesh.Trimesh, params: DecompositionParams) -> ConvexParts:
    import coacd

    coacd.set_log_level("error")
    cmesh = coacd.Mesh(np.asarray(mesh.vertices, np.float64), np.asarray(mesh.faces, np.int32))
    result = coacd.run_coacd(
        cmesh,
        threshold=params.threshold,
        max_convex_hull=params.max_convex_hull,
        preprocess_mode="auto",  # remeshes non-manifold scans into a manifold first
        preprocess_resolution=params.preprocess_resolution,
        mcts_iterations=params.mcts_iterations,
        decimate=True,
        max_ch_vertex=params.max_ch_vertex,
        seed=params.seed,
    )
    verts, faces = [], []
    for v, f in result:
        hull = trimesh.Trimesh(np.asarray(v), np.asarray(f), process=True).convex_hull
        verts.append(np.asarray(hull.vertices))
        faces.append(np.asarray(hull.faces))
    return ConvexParts(verts, faces)


def convex_decomposition(
    mesh: trimesh.Trimesh, params: DecompositionParams = DecompositionParams(), search_dirs: tuple[Path, ...] = ()
) -> tuple[ConvexParts, str]:
    """Return the mesh's convex parts and their cache key.

    Looks in ``search_dirs`` (committed, generated assets) first, by the exact key and then by
    the rounded key their manifest records, then the user cache, and only then runs CoACD; a
    fresh result is written atomically to the cache.
    """
    key = decomposition_key(mesh, params)
    for folder in search_dirs:
        data = load_npz(Path(folder) / f"{key}.npz")
        if data is not None:
            return _unpack(data), key
    for folder in search_dirs:  # the same mesh up to round-off (another CPU's float kernels)
        committed = _committed_by_rounded_key(Path(folder), mesh, params)
        data = None if committed is None else load_npz(Path(folder) / f"{committed}.npz")
        if committed is not None and data is not None:
            return _unpack(data), committed
    entry = cache_path("coacd", key)
    data = load_npz(entry)
    if data is not None:
        return _unpack(data), key
    hull = mesh.convex_hull
    if mesh.is_watertight and hull.volume > 0 and mesh.volume / hull.volume >= params.convex_ratio:
        parts = hull_part(mesh, params)
    else:
        parts = _run_coacd(mesh, params)
    if len(parts) == 0:
        raise ValueError("CoACD returned no convex parts")
    save_npz_atomic(entry, **_pack(parts))
    return parts, key


def hull_part(mesh: trimesh.Trimesh, params: DecompositionParams) -> ConvexParts:
    """The mesh's convex hull as its only part, thinned to ``4 * max_ch_vertex`` vertices (farthest points)."""
    hull = mesh.convex_hull
    if len(hull.vertices) > 4 * params.max_ch_vertex:
        hull = trimesh.Trimesh(hull.vertices[_farthest_subset(hull.vertices, 4 * params.max_ch_vertex)]).convex_hull
    return ConvexParts([np.asarray(hull.vertices)], [np.asarray(hull.faces)])


def _farthest_subset(points: np.ndarray, count: int) -> np.ndarray:
    """Indices of a farthest-point subset: keeps a hull's silhouette when thinning its vertices."""
    chosen = [0]
    dist = np.linalg.norm(points - points[0], axis=1)
    for _ in range(count - 1):
        nxt = int(np.argmax(dist))
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(points - points[nxt], axis=1))
    return np.asarray(chosen)


def save_parts(path: Path, parts: ConvexParts) -> None:
    """Write parts in the cache format (used to commit generated assets)."""
    save_npz_atomic(path, **_pack(parts))
