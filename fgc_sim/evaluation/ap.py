"""GraspNet-style AP on the simulator's held-out test views (paper Table 1).

For every test view a policy plans on the view's cloud; its rows are cut to the top 50
(the learned policies already apply NMS and a collision check of the gripper against the
cloud). Each predicted grasp is then scored with the ground-truth labels: it is assigned
to the object whose label point lies nearest its centre (within ``MATCH_RADIUS``), moved
into that object's frame, and looked up in the label grid at the nearest view, in-plane
angle (the grasp is symmetric under a half turn about its approach) and depth. Grasps
that match nothing, or whose label entry collides with the scene (table or other
objects), score 0. Precision@k (k = 1..50) of "label score >= threshold", averaged over
k and views, is the AP at that threshold; mAP averages the thresholds 0, 0.1, 0.3, 0.5,
0.7, 0.9 (the paper's), AP0.3 and AP0.7 are reported as in the paper. As in GraspNet, the
denominator stays k when a policy returns fewer than k grasps.

That lookup (``scoring="lookup"``, the default) follows FGC-GraspNet's ``test.py``. With
``scoring="mesh"`` each grasp is instead re-evaluated on its object's mesh, as graspnetAPI
does with dex-net: it is assigned to the object whose surface lies nearest its centre (at
any distance, as graspnetAPI assigns them; a grasp far from everything finds no contacts),
its fingers stand at its own width and close from there (graspnetAPI's collision boxes and
dex-net fingers use the predicted width), its contacts, FCM and HPM are computed there
(``fgc_sim.grasp.rescore``), and it scores 0 if its gripper dips below the table or
encloses another object's surface points. Lookup rewards grasps that sit on the label
grid; re-evaluation scores the grasp that was actually predicted. Both are written down in
docs/protocol.md.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from fgc_sim.data.generate import TABLE_CLEARANCE, TABLE_Z, load_labelled_object, read_shard, stored_config
from fgc_sim.grasp.grasp_row import DEPTH, ROTATION, ROW_SIZE, TRANSLATION, WIDTH
from fgc_sim.grasp.rescore import GraspScorer
from fgc_sim.grasp.scene_labels import grasps_collide_in_scene
from fgc_sim.grasp.status import GraspStatus
from fgc_sim.grasp.views import approach_frames, generate_views
from fgc_sim.sim.camera import transform_points

THRESHOLDS = (0.0, 0.1, 0.3, 0.5, 0.7, 0.9)
TOP_K = 50
#: A predicted grasp centre farther than this from every label point matches nothing (m).
MATCH_RADIUS = 0.01
SPLITS = ("test_seen", "test_similar", "test_novel")
#: How a predicted grasp gets its ground-truth score (see the module docstring).
SCORINGS = ("lookup", "mesh")


@dataclass
class SceneLabels:
    """The labels of one shard's objects in the world frame, ready for lookup."""

    objects: list[Any]  # ObjectLabels
    poses: np.ndarray  # (K, 4, 4) object-to-world
    collisions: list[np.ndarray]  # (Np, V, A, D) bool scene collisions
    #: The objects' meshes (object frame), needed only by ``mesh_scores``.
    meshes: list[Any] | None = None
    tree: cKDTree = field(init=False)
    owner: np.ndarray = field(init=False)
    local_index: np.ndarray = field(init=False)
    surface: list[np.ndarray] = field(init=False)
    _scorers: dict[int, GraspScorer] = field(init=False, default_factory=dict)

    def __post_init__(self) -> None:
        world = [transform_points(lab.points.astype(np.float64), p) for lab, p in zip(self.objects, self.poses)]
        self.owner = np.concatenate([np.full(len(w), k) for k, w in enumerate(world)])
        self.local_index = np.concatenate([np.arange(len(w)) for w in world])
        self.tree = cKDTree(np.concatenate(world))
        self.surface = [
            transform_points(lab.surface_points.astype(np.float64), p) for lab, p in zip(self.objects, self.poses)
        ]

    @cached_property
    def surface_tree(self) -> cKDTree:
        """All objects' world-frame surface points (``surface`` concatenated), for ``mesh_outcomes``."""
        return cKDTree(np.concatenate(self.surface))

    @cached_property
    def surface_owner(self) -> np.ndarray:
        """The object index of each point of ``surface_tree``."""
        return np.concatenate([np.full(len(w), k) for k, w in enumerate(self.surface)])

    def scorer(self, k: int) -> GraspScorer:
        """The mesh re-evaluator of object ``k`` (built on first use)."""
        if self.meshes is None:
            raise ValueError("these scene labels were loaded without meshes: use shard_labels(..., meshes=True)")
        if k not in self._scorers:
            self._scorers[k] = GraspScorer(self.meshes[k], self.objects[k])
        return self._scorers[k]


def label_cells(rows: np.ndarray, scene: SceneLabels) -> list[tuple[int, int, int, int, int, int]]:
    """``(row, object, label point, view, angle, depth)`` of each row matched to a label point.

    Rows farther than ``MATCH_RADIUS`` from every label point are left out.
    """
    if len(rows) == 0:
        return []
    dist, idx = scene.tree.query(rows[:, TRANSLATION])
    views = generate_views(scene.objects[0].params.n_views)
    cells = []
    for i in np.flatnonzero(dist <= MATCH_RADIUS):
        k, p = scene.owner[idx[i]], scene.local_index[idx[i]]
        lab, pose = scene.objects[k], scene.poses[k]
        rot = pose[:3, :3].T @ rows[i, ROTATION].reshape(3, 3)  # grasp in the object frame
        v = int(np.argmax(-views @ rot[:, 0]))
        base = approach_frames(-views[v])
        rel = base.T @ rot  # = Rx(angle)
        angle = np.arctan2(rel[2, 1], rel[1, 1]) % np.pi
        n_ang = len(lab.angles)
        a = int(np.rint(angle / (np.pi / n_ang))) % n_ang
        d = int(np.argmin(np.abs(lab.depths - rows[i, DEPTH])))
        cells.append((int(i), int(k), int(p), v, a, d))
    return cells


def feasible_scores(scene: SceneLabels, k: int, p: int, metric: str) -> np.ndarray:
    """(V, A, D) label scores of one label point, 0 where the grasp collides with the scene."""
    scores = scene.objects[k].scores(metric)[p]
    return np.where(scene.collisions[k][p], 0.0, np.maximum(scores, 0.0))


def label_scores(rows: np.ndarray, scene: SceneLabels, metric: str) -> np.ndarray:
    """Ground-truth label score of each world-frame row (0 where unmatched or colliding)."""
    out = np.zeros(len(rows))
    for i, k, p, v, a, d in label_cells(rows, scene):
        if not scene.collisions[k][p, v, a, d]:
            out[i] = max(0.0, float(scene.objects[k].scores(metric)[p, v, a, d]))
    return out


#: What ``mesh_outcomes`` finds for a row, in the order a grasp is tested.
MESH_OUTCOMES = (
    "not a grasp",
    "no contacts",
    "too wide",
    "collides with its object",
    "no force closure",
    "collides with the scene",
    "positive",
)
_STATUS_OUTCOME = {
    GraspStatus.EMPTY: 1,
    GraspStatus.TOO_WIDE: 2,
    GraspStatus.COLLISION: 3,
    GraspStatus.NO_FORCE_CLOSURE: 4,
}
_SCENE_COLLISION, _POSITIVE = MESH_OUTCOMES.index("collides with the scene"), MESH_OUTCOMES.index("positive")


def mesh_outcomes(rows: np.ndarray, scene: SceneLabels, metric: str) -> tuple[np.ndarray, np.ndarray]:
    """Score of each world-frame row re-evaluated on its object's mesh, and why (an index into ``MESH_OUTCOMES``).

    A row belongs to the object with the surface point nearest its centre; rows with a
    non-positive depth or width or a non-finite pose are "not a grasp". Its fingers stand
    at the row's own width and close from there, as graspnetAPI tests the collision boxes
    and closes dex-net's fingers at the predicted width (``GraspScorer.score``): an
    off-centre grasp whose opening clears the object is not penalised for being off
    centre. Scores are 0 unless the outcome is "positive".
    """
    score = np.zeros(len(rows))
    outcome = np.zeros(len(rows), np.int64)
    if len(rows) == 0:
        return score, outcome
    rows = np.asarray(rows, np.float64)
    usable = np.isfinite(rows).all(axis=1) & (rows[:, DEPTH] > 0) & (rows[:, WIDTH] > 0)
    _, idx = scene.surface_tree.query(np.where(usable[:, None], rows[:, TRANSLATION], 0.0))
    owner = scene.surface_owner[idx]
    for k in np.unique(owner[usable]):
        sel = np.flatnonzero(usable & (owner == k))
        pose = scene.poses[k]
        r_pose, t_pose = pose[:3, :3], pose[:3, 3]
        rot = rows[sel][:, ROTATION].reshape(-1, 3, 3)
        centre, depth = rows[sel][:, TRANSLATION], rows[sel, DEPTH]
        res = scene.scorer(int(k)).score((centre - t_pose) @ r_pose, r_pose.T @ rot, depth, rows[sel, WIDTH])
        valid = res.status == GraspStatus.VALID
        others = [w for j, w in enumerate(scene.surface) if j != k]
        coll = grasps_collide_in_scene(
            rot[valid],
            centre[valid],
            res.width[valid].astype(np.float64),
            depth[valid],
            np.concatenate(others) if others else np.zeros((0, 3)),
            scene.objects[k].params.gripper,
            TABLE_Z,
            TABLE_CLEARANCE,
        )
        why = np.array([_STATUS_OUTCOME.get(GraspStatus(st), _POSITIVE) for st in res.status], np.int64)
        why[np.flatnonzero(valid)[coll]] = _SCENE_COLLISION
        outcome[sel] = why
        score[sel] = np.where(why == _POSITIVE, np.maximum(res.scores(metric), 0.0), 0.0)
    return score, outcome


def mesh_scores(rows: np.ndarray, scene: SceneLabels, metric: str) -> np.ndarray:
    """Score of each world-frame row re-evaluated on its object's mesh (0 where none or colliding)."""
    return mesh_outcomes(rows, scene, metric)[0]


#: Columns of ``label_hits``, from the loosest to the AP's own test.
HIT_LEVELS = ("near a label point", "graspable point", "positive view", "positive angle", "positive cell")


def label_hits(rows: np.ndarray, scene: SceneLabels, metric: str) -> np.ndarray:
    """(n, 5) bool per row, the ``HIT_LEVELS``: where on the way to a positive cell a row drops out.

    A row matched to label point p at (view v, angle a, depth d) is *graspable* if p has any
    feasible positive grasp, at a *positive view* if (p, v) has one at some angle and depth,
    at a *positive angle* if (p, v, a) has one at some depth, in a *positive cell* if
    (p, v, a, d) is positive (what ``label_scores`` > 0 means).
    """
    hits = np.zeros((len(rows), len(HIT_LEVELS)), bool)
    for i, k, p, v, a, d in label_cells(rows, scene):
        sc = feasible_scores(scene, k, p, metric)
        hits[i] = (True, sc.max() > 0, sc[v].max() > 0, sc[v, a].max() > 0, sc[v, a, d] > 0)
    return hits


def label_ceiling_rows(scene: SceneLabels, cloud: np.ndarray, metric: str, top_k: int = TOP_K) -> np.ndarray:
    """What a network that reproduced its labels exactly would return for one view (the AP's ceiling).

    Every feasible positive label grasp (valid, free of its own object and of the scene) at a
    label point within ``MATCH_RADIUS`` of the view's world-frame ``cloud`` (one the camera
    sees), best label score first, through the decode's grasp NMS, cut to ``top_k``.
    Privileged ground truth: a diagnostic (``diagnostics/diag_label_ceiling.py``), not a policy.
    """
    from fgc_sim.grasp.scene_labels import grasp_rows
    from fgc_sim.nets.decode import grasp_nms

    rows = np.concatenate(
        [
            grasp_rows(lab, pose, metric, collision=coll).reshape(-1, ROW_SIZE)
            for lab, pose, coll in zip(scene.objects, scene.poses, scene.collisions)
        ]
    )
    if len(rows):
        dist, _ = cKDTree(np.asarray(cloud, np.float64)).query(rows[:, TRANSLATION])
        rows = rows[dist <= MATCH_RADIUS]
    return rows[grasp_nms(rows)][:top_k] if len(rows) else rows


def precision_at_k(scores: np.ndarray, threshold: float, top_k: int = TOP_K) -> np.ndarray:
    """(top_k,) precision of the first k grasps (denominator k even when fewer were given)."""
    hits = np.zeros(top_k)
    good = (scores[:top_k] >= threshold) & (scores[:top_k] > 0)
    hits[: len(good)] = good
    return np.cumsum(hits) / np.arange(1, top_k + 1)


def view_observation(shard: dict[str, np.ndarray], view: int) -> dict[str, np.ndarray]:
    """The environment's observation format rebuilt from a stored view (world-frame points)."""
    cam = shard["camera_poses"][view]
    pts = shard["points"][view].astype(np.float64) @ cam[:3, :3].T + cam[:3, 3]
    n = len(pts)
    return {
        "points": pts.astype(np.float32),
        "points_mask": np.ones(n, np.int8),
        "extrinsics": cam.astype(np.float32),
        "intrinsics": np.array([[615.0, 0, 320], [0, 615.0, 240], [0, 0, 1]], np.float32),
        "depth": np.zeros((480, 640), np.float32),
    }


def dataset_label_params(root: Path) -> Any:
    """The label parameters the dataset under ``root`` was generated with."""
    import json

    return stored_config(json.loads((Path(root) / "dataset.json").read_text())["config"]).label_params()


def shard_labels(shard: dict[str, np.ndarray], params: Any, meshes: bool = False) -> SceneLabels:
    """Ground-truth labels of one shard's objects, with their scene collisions unpacked.

    ``meshes=True`` keeps the objects' meshes for ``mesh_scores``.
    """
    loaded = [load_labelled_object(str(spec), params) for spec in shard["objects"]]
    objs = [lab for _, lab in loaded]
    colls = [
        np.unpackbits(shard[f"collision_{j}"])[: lab.fcm.size].reshape(lab.fcm.shape).astype(bool)
        for j, lab in enumerate(objs)
    ]
    return SceneLabels(objs, shard["object_poses"], colls, [a.mesh for a, _ in loaded] if meshes else None)


def iter_test_views(
    root: Path, split: str, max_views: int | None = None, meshes: bool = False, progress: bool = True
) -> Iterator[tuple[dict[str, np.ndarray], int, SceneLabels]]:
    """``(shard, view index, scene labels)`` for a split's first ``max_views`` views, labels loaded once per shard."""
    from tqdm import tqdm

    params = dataset_label_params(root)
    shards = sorted((Path(root) / split).glob("scene_*.npz"))
    if not shards:
        raise FileNotFoundError(f"no shards in {Path(root) / split}: generate that split first")
    jobs = [(s, v) for s in shards for v in range(read_shard(s)["points"].shape[0])][:max_views]
    cache: dict[Path, SceneLabels] = {}
    for s, v in tqdm(jobs, desc=f"AP {split}", disable=not progress):
        shard = read_shard(s)
        if s not in cache:
            cache = {s: shard_labels(shard, params, meshes=meshes)}
        yield shard, v, cache[s]


def ap_entry(per_view: list[np.ndarray]) -> dict[str, Any]:
    """A split's table entry from each view's (thresholds, k) precision: views, mAP and AP per threshold (percent)."""
    ap = 100 * np.stack(per_view).mean(axis=(0, 2))
    return {"views": len(per_view), "mAP": float(ap.mean()), **{f"AP{t:g}": float(a) for t, a in zip(THRESHOLDS, ap)}}


def split_ap(
    rows_for: Callable[[dict[str, np.ndarray], int, SceneLabels, int], np.ndarray],
    root: Path,
    split: str,
    metric: str = "hpm",
    max_views: int | None = None,
    progress: bool = True,
    scoring: str = "lookup",
) -> dict[str, Any]:
    """One split's table entry for the rows ``rows_for(shard, view, scene labels, view ordinal)`` gives per view."""
    if scoring not in SCORINGS:
        raise ValueError(f"unknown scoring {scoring!r}; expected one of {SCORINGS}")
    score_rows = mesh_scores if scoring == "mesh" else label_scores
    per_view: list[np.ndarray] = []
    for shard, v, scene in iter_test_views(root, split, max_views, meshes=scoring == "mesh", progress=progress):
        rows = np.asarray(rows_for(shard, v, scene, len(per_view)))[:TOP_K]
        scores = score_rows(rows, scene, metric)
        per_view.append(np.stack([precision_at_k(scores, t) for t in THRESHOLDS]))
    return ap_entry(per_view)


def evaluate_ap(
    policy: Any,
    root: Path,
    splits: tuple[str, ...] = SPLITS,
    metric: str = "hpm",
    max_views: int | None = None,
    progress: bool = True,
    scoring: str = "lookup",
) -> dict[str, Any]:
    """AP table entries for ``policy`` on the dataset under ``root``.

    ``scoring``: ``"lookup"`` (nearest label cell) or ``"mesh"`` (re-evaluation on the mesh).
    """

    def plan(shard: dict[str, np.ndarray], view: int, _scene: SceneLabels, ordinal: int) -> np.ndarray:
        if hasattr(policy, "reset"):
            policy.reset(None, seed=ordinal)
        return policy.plan(view_observation(shard, view))

    return {split: split_ap(plan, root, split, metric, max_views, progress, scoring) for split in splits}
