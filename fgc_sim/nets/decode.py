"""Inference decode: network outputs -> GraspNet 17-float rows (camera frame), NMS, collision, top-k.

Per seed whose objectness argmax is 1 (``fgc_sim.grasp.grasp_row`` layout, object id -1):

- approach = ``-views[top_view]``; in-plane angle = ``k pi / A`` of the angle argmax;
- with depth classification (FGC): depth class = argmax of the depth logits, score =
  ``grasp_score[angle, depth]``, width = ``width[depth]``;
- per-depth heads (baseline, "no depth"): per depth the angle argmax of that depth's
  logits, its score and width; the depth is the one with the highest such score;
- networks with a centre-offset output (``NetConfig.centre_offset``) move the grasp centre
  from the seed along the grasp's closing axis by the cell's predicted offset;
- width = ``width_scale * w`` (1.2) clamped to ``[0, max_width]`` (0.1); grasps left
  narrower than ``min_width`` are dropped (a zero-width row is not a grasp, and
  ``parse_row`` rejects it), height 0.02, translation = the seed, rotation =
  ``viewpoint_to_matrix(approach, angle)`` (``fgc_sim.grasp.views`` convention).

Optionally (``DecodeConfig.recentre``, off by default) each grasp is first slid along its
closing axis to the middle of the cloud points between its fingers (``recentre_rows``).
Why: the network's grasp centre is its seed, a surface point, and a parallel gripper
closes symmetrically about its centre; a seed off the middle of what it grasps puts one
finger onto the object (the labels call that a collision, the simulator pushes the object).

Then a model-free collision check against the voxelised input cloud, grasp NMS (0.03 m
and 30 degrees, greedy in score order) and the top k (50) by score. The authors' test
script runs NMS before the collision check (``collision_before_nms=False``); checking
first keeps the feasible neighbours of a colliding winner.

The collision model is the simulated RG2's boxes (``fgc_sim.grasp.gripper.RG2Boxes``,
numbers of ``assets/ur3_rg2.xml``, shared with the policies' gripper check), in the grasp
frame (x approach, y closing, z height; fingertips at x = depth): two finger boxes x in
[depth - finger_length, depth], |y| in [w/2, w/2 + finger_thickness], |z| <= h_f/2, and
the housing behind them; both are extended ``approach_dist`` backwards (the volume swept
on the final approach, the authors' "shifting" box). A grasp collides when at least
``collision_points`` (1) voxel points lie in those boxes, or, with ``collision_thresh``
set, when their count exceeds that fraction of the boxes' volume in voxels (the authors'
rule; 0.01 is about 2 points for their smaller boxes, about 5 for these). Points between
the fingers are what is grasped and do not count.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import torch
from scipy.spatial import cKDTree
from torch import Tensor

from fgc_sim.grasp.grasp_row import ROTATION, ROW_SIZE, SCORE, TRANSLATION, WIDTH, make_rows
from fgc_sim.grasp.gripper import RG2Boxes
from fgc_sim.nets.config import DEFAULT_DEPTHS
from fgc_sim.nets.geometry import viewpoint_to_matrix
from fgc_sim.pointcloud import pca_normals

#: How ``raw_grasps`` picks each seed's own cell (``DecodeConfig.cell_choice``).
CELL_CHOICES = ("classified", "score")


@dataclass(frozen=True)
class DecodeConfig:
    width_scale: float = 1.2
    max_width: float = 0.1
    min_width: float = 1e-3
    height: float = 0.02
    nms: bool = True
    nms_translation: float = 0.03
    nms_rotation_deg: float = 30.0
    collision: bool = True
    voxel_size: float = 0.01
    approach_dist: float = 0.05
    #: A grasp collides when at least this many voxel points lie in its boxes ...
    collision_points: int = 1
    #: ... or, if set, when that count exceeds this fraction of the boxes' volume in voxels
    #: (the authors' rule: 0.01, which is about 2 points for their smaller boxes).
    collision_thresh: float | None = None
    gripper: RG2Boxes = field(default_factory=RG2Boxes)
    #: Opening beyond the row's width (m) the fingers of the collision check stand at: 0 is
    #: GraspNet's (the fingers at the grasp width); the simulated executor opens to width + 0.02
    #: before it approaches (``ExecutorConfig.open_margin``), capped at ``max_opening``.
    open_margin: float = 0.0
    #: Extra opening (m) the fingers' *outer* faces are checked at, the inner faces staying where
    #: ``open_margin`` puts them: the checked finger is the union of the finger at the row's width
    #: and the finger as the executor opens it (0.02 wider), so neither the aimed object between
    #: the pads nor a neighbour beside the opened fingers is missed (docs/experiments/occlusion-shadow.md).
    outer_margin: float = 0.0
    #: The RG2's stroke: the collision check's opening never exceeds it (m).
    max_opening: float = 0.11
    #: Drop colliding grasps before NMS (True), so NMS picks among feasible grasps, or after
    #: it as the authors' test script does (False), where a colliding winner suppresses its
    #: feasible neighbours and the scene is left with fewer grasps.
    collision_before_nms: bool = True
    #: Keep the best k after NMS and collision (None: all).
    top_k: int | None = 50
    #: Slide each grasp along its closing axis to the middle of the cloud between its fingers
    #: (``recentre_rows``) before the collision check; off in the shipped policies' default.
    recentre: bool = False
    #: Approach-axis band (behind the fingertips, m) whose cloud points ``recentre`` centres on:
    #: the RG2 pad length; the band never starts behind the grasp centre's surface (x < 0).
    recentre_band: float = 0.03
    #: Opening added to the span of those points when ``recentre`` resets the width (m).
    recentre_margin: float = 0.01
    #: Drop grasps whose approach is more than this many degrees off the cloud's surface
    #: normal at their centre (``approach_angles``); None (the shipped default) keeps all.
    max_approach_angle: float | None = None
    #: Cloud points (nearest the grasp centre) whose principal axes give that normal.
    normal_neighbours: int = 16
    #: Also emit each seed's this many best (angle, depth) cells by predicted grasp score,
    #: besides its classified one, so the collision check can fall back on a feasible
    #: rotation or depth of the same seed; None (the shipped default) emits one row per seed.
    cells_per_seed: int | None = None
    #: Each seed's own (first) cell: ``"classified"`` takes the angle and depth classifiers'
    #: argmaxes (FGC-GraspNet's decode; per depth for per-depth heads), ``"score"`` the
    #: (angle, depth) cell with the highest predicted grasp score, one joint choice instead
    #: of two independent ones that need not meet on a labelled grasp.
    cell_choice: str = "classified"
    #: Push each kept grasp's fingertips as deep as this (m) where the collision check allows
    #: (``deepen_rows``), the deepest free depth in ``deepen_step`` steps; None (the shipped
    #: default) keeps the predicted depth. The antipodal heuristic grasps as deep as the
    #: table lets it; the networks' labels hardly rank depths, and shallow pads slip.
    deepen: float | None = None
    #: Depth step (m) of ``deepen``.
    deepen_step: float = 0.005

    def __post_init__(self) -> None:
        if self.cells_per_seed is not None and self.cells_per_seed < 1:
            raise ValueError(f"cells_per_seed must be >= 1 or None, got {self.cells_per_seed!r}")
        if self.cell_choice not in CELL_CHOICES:
            raise ValueError(f"cell_choice must be one of {CELL_CHOICES}, got {self.cell_choice!r}")
        if self.deepen is not None and not 0 < self.deepen <= 0.1:
            raise ValueError(f"deepen is a fingertip depth in metres, in (0, 0.1]; got {self.deepen!r}")
        if not self.deepen_step > 0:
            raise ValueError(f"deepen_step must be > 0 metres, got {self.deepen_step!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def raw_grasps(
    end: dict[str, Any], depths: Sequence[float] = DEFAULT_DEPTHS, cfg: DecodeConfig | None = None
) -> list[np.ndarray]:
    """Unfiltered rows (n_b, 17) per cloud, one per objectness-positive seed, best first."""
    cfg = cfg or DecodeConfig()
    with torch.no_grad():
        score = end["grasp_score"].float()  # (B, S, A, D)
        b, s, a, d = score.shape
        if len(depths) != d:
            raise ValueError(f"{len(depths)} depth values for {d} depth classes")
        angle_logits = end["angle_logits"].float()
        if angle_logits.dim() == 3:  # FGC: classified angle and depth
            ang = angle_logits.argmax(dim=2)  # (B, S)
            dep = end["depth_logits"].argmax(dim=2)
            sc = score.gather(2, ang[..., None, None].expand(b, s, 1, d))[:, :, 0]  # (B, S, D)
            sc = sc.gather(2, dep[..., None])[..., 0]
            width = end["grasp_width"].float().gather(2, dep[..., None])[..., 0]
        else:  # per-depth heads: the best depth cylinder wins
            ang_d = angle_logits.argmax(dim=2)  # (B, S, D)
            sc_d = score.gather(2, ang_d[:, :, None])[:, :, 0]  # (B, S, D)
            w_d = end["grasp_width"].float().gather(2, ang_d[:, :, None])[:, :, 0]
            sc, dep = sc_d.max(dim=2)
            ang = ang_d.gather(2, dep[..., None])[..., 0]
            width = w_d.gather(2, dep[..., None])[..., 0]
        w_all = end["grasp_width"].float()
        if cfg.cell_choice == "score":  # the best predicted (angle, depth) cell
            sc, cell = score.reshape(b, s, a * d).max(dim=2)
            ang, dep = cell // d, cell % d
            if w_all.dim() == 4:  # per-(angle, depth) widths
                width = w_all.reshape(b, s, a * d).gather(2, cell[..., None])[..., 0]
            else:
                width = w_all.gather(2, dep[..., None])[..., 0]
        # The score each row is ranked by: the grasp score of its cell, or, where the caller put a
        # ``rank_score`` table (B, S, A, D) in ``end``, that table's entry for the same cell (the
        # cells themselves are always chosen by the grasp score).
        rank = end.get("rank_score")
        rank = None if rank is None else rank.float().reshape(b, s, a * d)
        bi, si = torch.arange(b)[:, None], torch.arange(s)[None]
        if rank is not None:
            sc = rank[bi, si, ang * d + dep]
        slide = end.get("grasp_offset")  # (B, S, A, D) centre offsets along the closing axis, or None
        offset = None if slide is None else slide.float()[bi, si, ang, dep]
        approach, seed_xyz = end["approach"].float(), end["seed_xyz"]
        objectness = end["objectness"].argmax(dim=1)  # (B, S)
        if cfg.cells_per_seed is not None:  # the classified cell, then the k best cells by score
            top_sc, cell = score.reshape(b, s, a * d).topk(min(cfg.cells_per_seed, a * d), dim=2)  # (B, S, k)
            if rank is not None:
                top_sc = rank.gather(2, cell)
            top_ang, top_dep = cell // d, cell % d
            if w_all.dim() == 4:  # per-(angle, depth) widths
                top_w = w_all.reshape(b, s, a * d).gather(2, cell)
            else:  # one width per depth class
                top_w = w_all.gather(2, top_dep)
            k = cell.shape[2]
            if offset is not None:
                assert slide is not None  # offset is None exactly when slide is
                offset = torch.cat([offset[..., None], slide.float().reshape(b, s, a * d).gather(2, cell)], 2)
                offset = offset.reshape(b, s * (k + 1))
            ang, dep = torch.cat([ang[..., None], top_ang], 2), torch.cat([dep[..., None], top_dep], 2)
            sc, width = torch.cat([sc[..., None], top_sc], 2), torch.cat([width[..., None], top_w], 2)
            approach = approach[:, :, None].expand(b, s, k + 1, 3)
            seed_xyz = seed_xyz[:, :, None].expand(b, s, k + 1, 3)
            ang, dep, sc, width = (t.reshape(b, s * (k + 1)) for t in (ang, dep, sc, width))
            approach, seed_xyz = approach.reshape(b, -1, 3), seed_xyz.reshape(b, -1, 3)
            objectness = objectness.repeat_interleave(k + 1, dim=1)
        width = (cfg.width_scale * width).clamp(0.0, cfg.max_width)
        angle = ang.float() * (np.pi / a)
        rot = viewpoint_to_matrix(approach, angle)  # (B, S', 3, 3)
        centre = seed_xyz.float()
        if offset is not None:  # slide each grasp along its closing axis (the rotation's y column)
            centre = centre + offset[..., None] * rot[..., :, 1]
        keep = (objectness == 1) & (width >= cfg.min_width) & torch.isfinite(sc)
        depth_val = torch.as_tensor(depths, dtype=torch.float64)[dep.cpu()]
        out = []
        for i in range(b):
            k = keep[i].cpu().numpy()  # a numpy mask: a 1-element tensor would index as the integer 1
            rows = make_rows(
                rot[i].cpu().double().numpy()[k],
                centre[i].cpu().double().numpy()[k],
                width[i].cpu().double().numpy()[k],
                depth_val[i].numpy()[k],
                sc[i].cpu().double().numpy()[k],
                heights=cfg.height,
            )
            out.append(rows[np.argsort(-rows[:, SCORE], kind="stable")])
        return out


def grasp_nms(rows: np.ndarray, translation: float = 0.03, rotation_deg: float = 30.0) -> np.ndarray:
    """Indices of rows kept by greedy grasp NMS, best score first.

    In descending score order (stable), a grasp is dropped when a kept one is both
    closer than ``translation`` (centre distance) and closer than ``rotation_deg``
    (geodesic angle ``arccos((tr(R1 R2^T) - 1) / 2)``). Only kept grasps ever compare
    against the rest, so memory stays O(n).
    """
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
    n = len(rows)
    order = np.argsort(-rows[:, SCORE], kind="stable")
    t = rows[order][:, TRANSLATION]
    r = rows[order][:, ROTATION]  # (n, 9): tr(R_i R_j^T) = r_i . r_j
    t2 = translation**2
    cos_thr = np.cos(np.deg2rad(rotation_deg))
    removed = np.zeros(n, dtype=bool)
    keep = []
    for i in range(n):
        if removed[i]:
            continue
        keep.append(i)
        rest = slice(i + 1, n)
        dt = t[rest] - t[i]
        close = (dt * dt).sum(1) < t2
        if close.any():
            cos = (r[rest] @ r[i] - 1.0) / 2.0
            removed[rest] |= close & (np.clip(cos, -1.0, 1.0) > cos_thr)
    return order[np.asarray(keep, dtype=np.int64)]


def voxelize(points: np.ndarray | Tensor, voxel: float) -> Tensor:
    """Centroids of the occupied ``voxel``-sized cells of a cloud (M, 3), float32 tensor."""
    p = torch.as_tensor(points, dtype=torch.float32).reshape(-1, 3)
    if len(p) == 0 or voxel <= 0:
        return p
    key = torch.floor((p - p.min(0).values) / voxel).long()
    _, inv = torch.unique(key, dim=0, return_inverse=True)
    n = int(inv.max()) + 1
    sums = torch.zeros(n, 3).index_add_(0, inv, p)
    counts = torch.bincount(inv, minlength=n).clamp_min(1)
    return sums / counts[:, None]


def collision_mask(
    rows: np.ndarray, cloud: np.ndarray | Tensor, cfg: DecodeConfig | None = None, max_pairs: int = 2_000_000
) -> np.ndarray:
    """Which rows (n,) collide with the voxelised ``cloud`` (camera frame, like the rows)."""
    cfg = cfg or DecodeConfig()
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
    n = len(rows)
    out = np.zeros(n, dtype=bool)
    pts = voxelize(cloud, cfg.voxel_size)
    if n == 0 or len(pts) == 0:
        return out
    g = cfg.gripper
    rot = torch.as_tensor(rows[:, ROTATION].reshape(n, 3, 3), dtype=torch.float32)
    ctr = torch.as_tensor(rows[:, TRANSLATION], dtype=torch.float32)
    opening = (
        np.minimum(rows[:, 1] + cfg.open_margin, max(cfg.max_opening, rows[:, 1].max()))
        if cfg.open_margin
        else rows[:, 1]
    )
    half_w = torch.as_tensor(opening / 2, dtype=torch.float32)[:, None]
    outer = torch.as_tensor(
        np.maximum(np.minimum(opening + cfg.outer_margin, max(cfg.max_opening, opening.max())) - opening, 0.0) / 2,
        dtype=torch.float32,
    )[:, None]
    tip = torch.as_tensor(rows[:, 3], dtype=torch.float32)[:, None]
    back = cfg.approach_dist
    capacity = 0.0
    if cfg.collision_thresh is not None:
        finger_volume = 2 * (g.finger_length + back) * g.finger_thickness * g.finger_height
        housing_volume = (g.housing_length + back) * g.housing_width * g.housing_height
        capacity = (finger_volume + housing_volume) / max(cfg.voxel_size, 1e-6) ** 3
    step = max(1, max_pairs // len(pts))
    for a in range(0, n, step):
        sl = slice(a, min(n, a + step))
        rel = pts[None] - ctr[sl, None]  # (k, M, 3)
        loc = torch.bmm(rel, rot[sl])  # grasp-frame coordinates
        x, y, z = loc[..., 0], loc[..., 1].abs(), loc[..., 2].abs()
        d, hw = tip[sl], half_w[sl]
        finger = (
            (x <= d)
            & (x >= d - g.finger_length - back)
            & (y >= hw)
            & (y <= hw + g.finger_thickness + outer[sl])
            & (z <= g.finger_height / 2)
        )
        hx = d - g.finger_length
        housing = (
            (x <= hx) & (x >= hx - g.housing_length - back) & (y <= g.housing_width / 2) & (z <= g.housing_height / 2)
        )
        hits = (finger | housing).sum(dim=1)
        if cfg.collision_thresh is None:
            out[sl] = (hits >= cfg.collision_points).numpy()
        else:
            out[sl] = (hits > cfg.collision_thresh * capacity).numpy()
    return out


def decode(
    end: dict[str, Any],
    cfg: DecodeConfig | None = None,
    depths: Sequence[float] = DEFAULT_DEPTHS,
    clouds: Sequence[np.ndarray | Tensor] | None = None,
) -> list[np.ndarray]:
    """Rows (k_b, 17) per cloud in the camera frame, best first, after NMS / collision / top-k.

    ``clouds`` (one (N, 3) per batch element) are what the collision check tests; the
    default is the network's input cloud ``end["input_xyz"]``.
    """
    cfg = cfg or DecodeConfig()
    out = []
    for i, rows in enumerate(raw_grasps(end, depths, cfg)):
        cloud = clouds[i] if clouds is not None else end["input_xyz"][i].detach().cpu()
        out.append(filter_rows(rows, cloud, cfg))
    return out


def recentre_rows(
    rows: np.ndarray, cloud: np.ndarray | Tensor, cfg: DecodeConfig | None = None, max_pairs: int = 2_000_000
) -> np.ndarray:
    """Rows slid along their closing axis to the middle of the cloud points between the fingers.

    In each grasp's frame the points of the voxelised ``cloud`` with x in
    ``[max(0, depth - recentre_band) - voxel, depth]``, |z| within the finger height and
    |y| within half the maximum opening are what the pads would close on; the centre moves
    to the middle of their y-span and the width becomes that span plus ``recentre_margin``
    (capped at ``max_width``). Rows with fewer than two such points are left as they are.
    """
    cfg = cfg or DecodeConfig()
    rows = np.array(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
    pts = voxelize(cloud, cfg.voxel_size)
    n = len(rows)
    if n == 0 or len(pts) < 2:
        return rows
    rot = torch.as_tensor(rows[:, ROTATION].reshape(n, 3, 3), dtype=torch.float32)
    ctr = torch.as_tensor(rows[:, TRANSLATION], dtype=torch.float32)
    tip = torch.as_tensor(rows[:, 3], dtype=torch.float32)[:, None]
    lo = (tip - cfg.recentre_band).clamp_min(0.0) - cfg.voxel_size
    lo_y = np.zeros(n)
    hi_y = np.zeros(n)
    count = np.zeros(n, dtype=np.int64)
    step = max(1, max_pairs // len(pts))
    for a in range(0, n, step):
        sl = slice(a, min(n, a + step))
        loc = torch.bmm(pts[None] - ctr[sl, None], rot[sl])  # grasp-frame coordinates (k, M, 3)
        x, y, z = loc[..., 0], loc[..., 1], loc[..., 2].abs()
        inside = (x >= lo[sl]) & (x <= tip[sl]) & (z <= cfg.gripper.finger_height / 2) & (y.abs() <= cfg.max_width / 2)
        inf = torch.tensor(float("inf"))
        lo_y[sl] = torch.where(inside, y, inf).amin(dim=1).double().numpy()
        hi_y[sl] = torch.where(inside, y, -inf).amax(dim=1).double().numpy()
        count[sl] = inside.sum(dim=1).numpy()
    ok = np.flatnonzero(count >= 2)
    closing = rows[ok][:, ROTATION].reshape(-1, 3, 3)[:, :, 1]  # the rotation's y column
    rows[ok, TRANSLATION] += ((lo_y[ok] + hi_y[ok]) / 2)[:, None] * closing
    rows[ok, WIDTH] = np.minimum(hi_y[ok] - lo_y[ok] + cfg.recentre_margin, cfg.max_width)
    return rows


def approach_angles(rows: np.ndarray, cloud: np.ndarray | Tensor, neighbours: int = 16) -> np.ndarray:
    """Angle (degrees, in [0, 90]) between each row's approach and the cloud's surface normal at its centre.

    The normal is the least principal axis of the ``neighbours`` cloud points nearest the
    centre (unsigned: a grasp approaches a surface from outside). Why: a grasp that comes
    in along the surface rather than against it tends to put a finger or the palm into the
    object (docs/experiments/mesh-failures.md).
    """
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
    pts = torch.as_tensor(cloud, dtype=torch.float64).reshape(-1, 3).numpy()
    if len(rows) == 0 or len(pts) < 3:
        return np.zeros(len(rows))
    normal = pca_normals(pts, cKDTree(pts), rows[:, TRANSLATION], neighbours)
    approach = rows[:, ROTATION].reshape(-1, 3, 3)[:, :, 0]
    cos = np.abs(np.einsum("ij,ij->i", normal, approach))
    return np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))


def turn_to_approach(rows: np.ndarray, approach: np.ndarray) -> np.ndarray:
    """Rows with their approach turned to the unit vector ``approach``, about the grasp centre.

    The closing axis becomes the old one with its component along the new approach removed
    (the smallest turn of the jaws); a row whose closing axis lay along ``approach`` takes the
    old approach's in-plane direction instead. Centre, width, depth and score stay. Why: the
    300 approach views nearest straight down are 8 and 16 degrees off it, and at the edges of
    the UR3's workspace those tilts are what the arm cannot reach (docs/experiments/vertical-snap.md).
    """
    rows = np.array(rows, dtype=np.float64, copy=True).reshape(-1, ROW_SIZE)
    if len(rows) == 0:
        return rows
    a = np.asarray(approach, dtype=np.float64).reshape(3)
    a = a / np.linalg.norm(a)
    rot = rows[:, ROTATION].reshape(-1, 3, 3)
    closing = rot[:, :, 1] - (rot[:, :, 1] @ a)[:, None] * a
    fallback = rot[:, :, 0] - (rot[:, :, 0] @ a)[:, None] * a
    degenerate = np.linalg.norm(closing, axis=1) < 1e-6
    closing[degenerate] = np.cross(a, fallback[degenerate])
    closing /= np.linalg.norm(closing, axis=1, keepdims=True)
    height = np.cross(a, closing)
    rows[:, ROTATION] = np.stack([np.broadcast_to(a, closing.shape), closing, height], axis=2).reshape(-1, 9)
    return rows


def deepen_rows(rows: np.ndarray, cloud: np.ndarray | Tensor, cfg: DecodeConfig) -> np.ndarray:
    """Each row at the deepest depth up to ``cfg.deepen`` (in ``cfg.deepen_step`` steps) whose
    gripper is free of the cloud; rows already that deep, or with no free deeper depth, stay.

    The grasp centre, rotation and width stay: only the fingertips move further along the
    approach, so more of the pads closes on the object (and the table, in the cloud, stops them).
    """
    if cfg.deepen is None or len(rows) == 0:
        return rows
    rows = np.array(rows, dtype=np.float64, copy=True)
    steps = np.arange(1, int(np.floor((cfg.deepen - rows[:, 3].min()) / cfg.deepen_step + 1e-9)) + 1)
    if len(steps) == 0:
        return rows
    depth = rows[:, 3][:, None] + steps[None, ::-1] * cfg.deepen_step  # deepest first, (n, k)
    depth = np.minimum(depth, cfg.deepen)
    wanted = depth > rows[:, 3][:, None] + 1e-9
    idx, col = np.nonzero(wanted)
    trial = rows[idx].copy()
    trial[:, 3] = depth[idx, col]
    free = np.zeros(depth.shape, dtype=bool)
    free[idx, col] = ~collision_mask(trial, cloud, cfg)
    first = free.argmax(axis=1)  # the deepest free trial of each row
    ok = free[np.arange(len(rows)), first]
    rows[ok, 3] = depth[np.arange(len(rows)), first][ok]
    return rows


def filter_rows(rows: np.ndarray, cloud: np.ndarray | Tensor, cfg: DecodeConfig | None = None) -> np.ndarray:
    """Candidate rows (any order) -> best first after collision check, NMS and top-k.

    Shared by ``decode`` and by callers that pool candidates from several forward passes
    or views (``fgc_sim.policies.network``) before filtering them together.
    """
    cfg = cfg or DecodeConfig()
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, ROW_SIZE)
    rows = rows[np.argsort(-rows[:, SCORE], kind="stable")]
    if cfg.recentre and len(rows):
        rows = recentre_rows(rows, cloud, cfg)
    if cfg.max_approach_angle is not None and len(rows):
        rows = rows[approach_angles(rows, cloud, cfg.normal_neighbours) <= cfg.max_approach_angle]
    if cfg.collision and cfg.collision_before_nms and len(rows):
        rows = rows[~collision_mask(rows, cloud, cfg)]
    if cfg.nms and len(rows):
        rows = rows[grasp_nms(rows, cfg.nms_translation, cfg.nms_rotation_deg)]
    if cfg.collision and not cfg.collision_before_nms and len(rows):
        rows = rows[~collision_mask(rows, cloud, cfg)]
    if cfg.top_k is not None:
        rows = rows[: cfg.top_k]
    if cfg.deepen is not None and cfg.collision:
        rows = deepen_rows(rows, cloud, cfg)
    return rows


__all__ = [
    "DecodeConfig",
    "approach_angles",
    "collision_mask",
    "decode",
    "deepen_rows",
    "filter_rows",
    "grasp_nms",
    "raw_grasps",
    "recentre_rows",
    "turn_to_approach",
    "voxelize",
]
