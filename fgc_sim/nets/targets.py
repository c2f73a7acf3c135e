"""Training targets for one cloud from grasp labels (GraspNet / FGC-GraspNet style).

Inputs (plain tensors; the dataset code produces them):

- the network's input cloud ``(N, 3)`` in the camera frame, and ``object_index`` ``(N,)``:
  the object each point belongs to (``-1`` for table / background);
- per object an ``ObjectGraspLabels``: its label grasp points ``(Np, 3)`` in the camera
  frame, the score table ``(Np, V, A, D)`` (<= 0 means no grasp), widths ``(Np, V, A, D)``
  and the object-to-camera rotation ``(3, 3)`` (optionally a collision mask).

**The view frame change.** Label views are defined in the object frame: view ``u`` of a
label point is the grasp with approach ``-views[u]`` *in object coordinates* and in-plane
angle ``a`` measured from that view's frame ``T[u] = approach_frames(-views[u])``. Once
the object is posed with rotation ``R`` the same grasp, in the camera frame, is
``R T[u] Rx(angle_a)``: its approach is ``-R views[u]``, which in general is none of the
camera-frame template views, and its angle-0 frame ``R T[u]`` is not the template frame of
any camera view either. The network predicts camera-frame template views. So, as GraspNet
does, ``prepare_labels`` precomputes per object ``view_map[v]`` = the object view ``u``
whose rotated direction ``R views[u]`` is nearest to camera template view ``v``; the view
score target of template view ``v`` is the label's at ``u``, and when the predicted top
view is ``v`` the 12 x 4 table at ``u`` is the target. During training the crop is then
taken in the *label's* frame ``R T[u]`` (centred on the matched label point), so the angle
classes the RD-head learns are angles relative to the crop frame; at inference the crop
frame is the camera template frame ``T[v]`` and decoding applies ``Rx(angle)`` to that
same frame, so the two agree (up to the ~6 degree spacing of the views).

Per seed (``seed_targets``):

- objectness 1 when the seed lies on a labelled object (GraspNet's objectness is the
  object mask);
- its label point, by ``matching``: ``"own_object"`` takes the nearest label point of the
  seed's own object and *matches* the seed (``label_mask``) only when that point is within
  ``match_radius`` (unmatched seeds get all grasp targets 0 and the loss ignores them);
  ``"any_object"`` (GraspNet's ``label_generation``) takes the nearest label point of any
  object at any distance, so every seed on an object is matched; the label points should
  then be the ones the view sees (``PreparedLabels.candidate``), as GraspNet keeps only
  visible ones; ``"slide"`` is described below (``slide_targets``);
- view scores ``(V,)`` = per camera view, the max over (angle, depth) of the mapped view;
- at the predicted top view: the score table ``(A, D)``, the angle target
  ``argmax_a max_d``, the depth target ``argmax_d max_a``, the width target per depth at
  that depth's best angle ``(D,)``, plus the widths table ``(A, D)`` for per-depth heads;
- soft classification targets over the positive cells: ``angle_dist`` ``(A,)`` proportional
  to ``max_d`` of the table, ``depth_dist`` ``(D,)`` proportional to ``max_a``, and
  ``angle_dist_d`` ``(A, D)`` per depth; all zero for an all-zero table. Why: label tables
  tie (2-3 positive angles and about 2 positive depths per table), and a hard argmax then
  asks the classifier to tell apart cells the labels call equally good.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import Tensor

from fgc_sim.nets.geometry import approach_frames, template_views
from fgc_sim.nets.pointops import square_distance
from fgc_sim.nets.scene_tables import SceneTable

#: ``"own_object"`` matching: a seed farther than this from every label point of its object
#: carries no grasp targets (m).
DEFAULT_MATCH_RADIUS = 0.01
#: How a seed finds its label point (see the module docstring).
MATCHINGS = ("own_object", "any_object", "slide")
#: ``"slide"`` targets: label points of the seed's object within this distance (m) ...
DEFAULT_SLIDE_RADIUS = 0.03
#: ... whose offset from the seed lies at most this far (m) off a cell's closing axis.
DEFAULT_SLIDE_TOLERANCE = 0.01
#: At most this many candidate label points per seed (the nearest).
SLIDE_CANDIDATES = 32
#: Label widths above this are not trained on (GraspNet's GRASP_MAX_WIDTH).
DEFAULT_MAX_WIDTH = 0.1
#: (seed, label point) pairs per chunk of the nearest-point search.
_PAIR_BUDGET = 2_000_000


@dataclass
class ObjectGraspLabels:
    """One object's labels, grasp points already in the camera frame."""

    points: Tensor  # (Np, 3)
    scores: Tensor  # (Np, V, A, D); <= 0: no grasp
    widths: Tensor  # (Np, V, A, D) metres
    rotation: Tensor  # (3, 3) object-to-camera rotation
    collision: Tensor | None = None  # (Np, V, A, D) bool, e.g. scene collisions


@dataclass
class CloudLabels:
    """Labels of one input cloud: per-point object index and the objects' labels."""

    object_index: Tensor  # (N,) long, -1 = background
    objects: list[ObjectGraspLabels]


@dataclass
class PreparedLabels:
    """``CloudLabels`` flattened over objects, with the camera-view remapping precomputed."""

    object_index: Tensor  # (N,) long
    points: Tensor  # (M, 3) float32
    point_object: Tensor  # (M,) long
    #: (M, V, A, D) cleaned (0 = no grasp), object view order; a ``SceneTable`` (the same
    #: lookups, per-object tables shared across scenes) in training's shard cache.
    scores: Tensor | SceneTable
    widths: Tensor | SceneTable  # (M, V, A, D)
    view_max: Tensor  # (M, V) float32: max over (A, D), object view order
    view_map: Tensor  # (n_obj, V) long: camera template view -> object view
    rotations: Tensor  # (n_obj, 3, 3)
    #: (M,) bool: the label points a seed may match (e.g. those the view sees); None: all.
    candidate: Tensor | None = None

    def to(self, device: torch.device | str) -> PreparedLabels:
        moved = {k: getattr(self, k) for k in self.__dataclass_fields__}
        # only the optional fields (``candidate``) can be None
        return PreparedLabels(**{k: None if v is None else v.to(device) for k, v in moved.items()})  # type: ignore[arg-type]

    def posed(self, transform: Tensor) -> PreparedLabels:
        """The same labels in another frame: ``transform`` (4, 4) or (3, 3) maps points and rotations.

        The linear part may be a reflection: a mirrored grasp frame still crops the same
        local points (``(T R)^T (T p) = R^T p`` for orthogonal ``T``), which is why a flip
        augmentation needs no relabelling. The score tables are shared, not copied; only the
        view maps are recomputed, because the posed object views meet other template views.
        """
        t = torch.as_tensor(transform, dtype=torch.float32, device=self.points.device)
        lin = t[:3, :3]
        shift = t[:3, 3] if t.shape == (4, 4) else torch.zeros(3, device=t.device)
        rotations = lin @ self.rotations
        views = template_views(self.view_map.shape[1], device=self.points.device)
        view_map = (
            torch.stack([view_map_for_rotation(r, views) for r in rotations]) if len(rotations) else self.view_map
        )
        return dataclasses.replace(self, points=self.points @ lin.T + shift, rotations=rotations, view_map=view_map)


def view_map_for_rotation(rotation: Tensor, views: Tensor) -> Tensor:
    """``(V,)``: for each template view v, the view u with ``rotation @ views[u]`` nearest to it."""
    rotated = views @ rotation.to(views.dtype).T  # (V, 3): R views[u]
    return torch.argmax(views @ rotated.T, dim=1)  # max cosine = nearest on the sphere


def cleaned_scores(
    scores: Tensor, widths: Tensor, collision: Tensor | None = None, max_width: float = DEFAULT_MAX_WIDTH
) -> Tensor:
    """``scores`` with 0 where there is no grasp to train on: score <= 0, width over ``max_width``, or collision."""
    ok = (scores > 0) & (widths <= max_width)
    if collision is not None:
        ok &= ~collision.to(torch.bool)
    return torch.where(ok, scores, torch.zeros((), dtype=scores.dtype, device=scores.device))


def prepare_labels(
    labels: CloudLabels, num_view: int | None = None, max_width: float = DEFAULT_MAX_WIDTH
) -> PreparedLabels:
    """Concatenate the objects' labels, clean the scores and precompute view maps.

    Scores become 0 where <= 0, where the width exceeds ``max_width`` and where the
    collision mask is set. Objects without label points are allowed (they get no
    positive seeds).
    """
    objs = labels.objects
    dev = labels.object_index.device
    if num_view is None:
        num_view = objs[0].scores.shape[1] if objs else 300
    views = template_views(num_view, device=dev)
    pts, owner, scores, widths, vmax, vmap, rots = [], [], [], [], [], [], []
    for k, o in enumerate(objs):
        if o.scores.shape[:1] != o.points.shape[:1] or o.scores.shape != o.widths.shape:
            raise ValueError(
                f"object {k}: points {tuple(o.points.shape)}, scores {tuple(o.scores.shape)}, "
                f"widths {tuple(o.widths.shape)} do not match"
            )
        if o.scores.shape[1] != num_view:
            raise ValueError(f"object {k}: {o.scores.shape[1]} views, expected {num_view}")
        s = cleaned_scores(o.scores, o.widths, o.collision, max_width)
        rot = torch.as_tensor(o.rotation, dtype=torch.float32, device=dev)
        pts.append(o.points.to(torch.float32))
        owner.append(torch.full((len(o.points),), k, dtype=torch.long, device=dev))
        scores.append(s)
        widths.append(o.widths)
        vmax.append(s.flatten(2).amax(dim=2).to(torch.float32))
        vmap.append(view_map_for_rotation(rot, views))
        rots.append(rot)
    if not objs:
        empty_table = torch.zeros(0, num_view, 1, 1, device=dev)
        return PreparedLabels(
            object_index=labels.object_index.long(),
            points=torch.zeros(0, 3, device=dev),
            point_object=torch.zeros(0, dtype=torch.long, device=dev),
            scores=empty_table,
            widths=empty_table,
            view_max=torch.zeros(0, num_view, device=dev),
            view_map=torch.zeros(0, num_view, dtype=torch.long, device=dev),
            rotations=torch.zeros(0, 3, 3, device=dev),
        )
    return PreparedLabels(
        object_index=labels.object_index.long(),
        points=torch.cat(pts),
        point_object=torch.cat(owner),
        scores=torch.cat(scores),
        widths=torch.cat(widths),
        view_max=torch.cat(vmax),
        view_map=torch.stack(vmap),
        rotations=torch.stack(rots),
    )


def match_seeds(
    labels: PreparedLabels,
    seed_xyz: Tensor,
    seed_obj: Tensor,
    matching: str = "own_object",
) -> tuple[Tensor, Tensor]:
    """Each seed's label point ``(S,)`` and its distance ``(S,)`` (inf where there is none).

    ``"own_object"``: nearest among the seed's own object's points; ``"any_object"``: nearest
    among all points. Only ``labels.candidate`` points take part when it is set.
    """
    if matching not in MATCHINGS:
        raise ValueError(f"matching must be one of {MATCHINGS}, got {matching!r}")
    dev = seed_xyz.device
    s_n = seed_xyz.shape[0]
    best = torch.full((s_n,), float("inf"), device=dev)
    m = torch.zeros(s_n, dtype=torch.long, device=dev)
    n_pts = labels.points.shape[0]
    if n_pts == 0:
        return m, best
    inf = torch.tensor(float("inf"), device=dev)
    step = max(1, _PAIR_BUDGET // n_pts)
    for a in range(0, s_n, step):
        sl = slice(a, min(s_n, a + step))
        d2 = square_distance(seed_xyz[None, sl].float(), labels.points[None])[0]  # (s, M)
        allowed = torch.ones_like(d2, dtype=torch.bool) if labels.candidate is None else labels.candidate[None, :]
        if matching == "own_object":
            allowed = allowed & (seed_obj[sl, None] == labels.point_object[None, :])
        best[sl], m[sl] = torch.where(allowed, d2, inf).min(dim=1)
    return m, best.sqrt()


def _soft(table: Tensor, dim: int) -> Tensor:
    """``table`` (> 0 where a grasp is) normalised to sum 1 along ``dim``; zero where it has none."""
    total = table.sum(dim=dim, keepdim=True)
    return torch.where(total > 0, table / total.clamp_min(1e-12), torch.zeros_like(table))


def to_template_frame(label_frame: Tensor, template: Tensor, *tables: Tensor) -> tuple[Tensor, tuple[Tensor, ...]]:
    """Cell tables ``(S, A, D)`` indexed in ``label_frame`` (S, 3, 3), re-indexed for ``template`` (S, 3, 3).

    Both frames approach along (nearly) the same axis; they differ by an in-plane turn
    ``phi`` about it. A grasp at angle ``theta`` in the label frame is at ``theta + phi`` in
    the template frame, so the angle axis shifts by ``round(phi / (pi / A))`` classes. Angles
    live in ``[0, pi)`` (the gripper is symmetric under a half turn): a class that wraps past
    ``pi`` swaps the closing axis, so the last table (the centre offsets along that axis)
    changes sign there. Why: inference crops in ``T[v]``; training crops in ``R T[u]`` teach the
    RD-head angles relative to a frame it never sees at inference, up to ``phi``. Returns the
    template frames and the re-indexed tables (the quantisation costs at most half a class).
    """
    q = template.transpose(1, 2) @ label_frame  # ~ Rx(phi): label frame in template coordinates
    phi = torch.atan2(q[:, 2, 1], q[:, 1, 1])
    num_angle = tables[0].shape[1]
    shift = torch.round(phi / (torch.pi / num_angle)).long()  # (S,)
    src = torch.arange(num_angle, device=phi.device)[None, :] - shift[:, None]  # template class a <- label class
    wrapped = (src < 0) | (src >= num_angle)
    src = src % num_angle
    out = [t.gather(1, src[:, :, None].expand_as(t)) for t in tables]
    out[-1] = torch.where(wrapped[:, :, None], -out[-1], out[-1])
    return template, tuple(out)


def slide_targets(
    labels: PreparedLabels,
    seed_xyz: Tensor,
    seed_inds: Tensor,
    top_view: Tensor,
    num_angle: int,
    num_depth: int,
    radius: float = DEFAULT_SLIDE_RADIUS,
    tolerance: float = DEFAULT_SLIDE_TOLERANCE,
    crop_frame: str = "label",
) -> dict[str, Tensor]:
    """Targets for grasps centred at the seeds themselves, slid along their closing axes.

    A label grasp at label point ``p`` is valid only when ``p`` lies in the middle of what its
    fingers close on, and a seed rarely does. So the seed's own crop (centre = the seed,
    frame = the label frame ``R T[u]`` of its object at the training view ``u``) is trained on
    what the seed can reach by sliding: for each (angle, depth) cell, the best score among
    the label points ``p`` of the seed's object within ``radius`` whose offset ``p - s`` is at
    most ``tolerance`` off that cell's closing axis ``y``; the cell's ``offset`` target is
    ``(p - s) . y`` of that best point, its width that point's. The view scores are the best
    of the label points within ``radius / 2``. Same keys as ``seed_targets``, plus ``offset``
    ``(S, A, D)``; ``match_dist`` is the distance to the nearest candidate.

    ``crop_frame="template"`` crops in the camera template frame ``T[v]`` of the training view
    instead, the frame inference crops in (``to_template_frame``).
    """
    with torch.no_grad():
        dev = seed_xyz.device
        s_n = seed_xyz.shape[0]
        n_views = labels.view_map.shape[1]
        views = template_views(n_views, device=dev)
        frames = approach_frames(-views)
        seed_obj = labels.object_index[seed_inds]
        n_obj = labels.view_map.shape[0]
        on_object = (seed_obj >= 0) & (seed_obj < n_obj)
        n_pts = labels.points.shape[0]
        k = min(SLIDE_CANDIDATES, n_pts)
        if k == 0:
            near_d2 = torch.full((s_n, 1), float("inf"), device=dev)
            idx = torch.zeros(s_n, 1, dtype=torch.long, device=dev)
        else:
            d2 = square_distance(seed_xyz[None].float(), labels.points[None])[0]  # (S, M)
            allowed = (seed_obj[:, None] == labels.point_object[None, :]) & (d2 < radius**2)
            if labels.candidate is not None:
                allowed &= labels.candidate[None, :]
            near_d2, idx = torch.where(allowed, d2, torch.tensor(float("inf"), device=dev)).topk(
                k, dim=1, largest=False
            )
        valid = torch.isfinite(near_d2)  # (S, K)
        pos = on_object & valid.any(dim=1)
        obj = torch.where(on_object, seed_obj, torch.zeros_like(seed_obj)).clamp(0, max(n_obj - 1, 0))
        if n_obj == 0 or k == 0:
            return seed_targets(labels, seed_xyz, seed_inds, top_view, num_angle, num_depth) | {
                "offset": torch.zeros(s_n, num_angle, num_depth, device=dev)
            }
        vmap = labels.view_map[obj]  # (S, V)
        u = vmap.gather(1, top_view[:, None])[:, 0]
        frame = labels.rotations[obj] @ frames[u]  # (S, 3, 3) label frame at the training view
        u_k = u[:, None].expand_as(idx)
        tables = labels.scores[idx, u_k].to(torch.float32) * valid[..., None, None]  # (S, K, A, D)
        widths = labels.widths[idx, u_k].to(torch.float32)
        delta = labels.points[idx] - seed_xyz[:, None].float()  # (S, K, 3)
        theta = torch.arange(num_angle, device=dev, dtype=torch.float32) * (torch.pi / num_angle)
        closing = (
            torch.cos(theta)[None, :, None] * frame[:, None, :, 1]
            + torch.sin(theta)[None, :, None] * frame[:, None, :, 2]
        )  # (S, A, 3): R Rx(theta) e_y
        along = torch.einsum("skc,sac->ska", delta, closing)  # (S, K, A)
        off_axis = (delta * delta).sum(-1)[..., None] - along * along
        reach = off_axis <= tolerance**2
        reached = tables * reach[..., None]  # (S, K, A, D)
        table, best = reached.max(dim=1)  # (S, A, D)
        offset = along[..., None].expand_as(reached).gather(1, best[:, None])[:, 0]
        wtab = widths.gather(1, best[:, None])[:, 0]
        if crop_frame == "template":  # re-express the cells in the template frame inference crops in
            frame, (table, wtab, offset) = to_template_frame(frame, frames[top_view], table, wtab, offset)
        near = valid & (near_d2 <= (radius / 2) ** 2)
        vmax = labels.view_max[idx].to(torch.float32).gather(2, vmap[:, None, :].expand(-1, idx.shape[1], -1))
        view_score = (vmax * near[..., None]).amax(dim=1)  # (S, V)
        f = pos.to(torch.float32)
        table = table * f[:, None, None]
        best_a = table.argmax(dim=1)  # (S, D)
        return {
            "objectness": on_object.long(),
            "label_mask": pos,
            "view_score": view_score * f[:, None],
            "score": table,
            "width_table": wtab * f[:, None, None],
            "angle": table.amax(dim=2).argmax(dim=1) * pos,
            "depth": table.amax(dim=1).argmax(dim=1) * pos,
            "width": wtab.gather(1, best_a[:, None])[:, 0] * f[:, None],
            "offset": offset * (table > 0),
            "angle_dist": _soft(table.amax(dim=2), 1),
            "depth_dist": _soft(table.amax(dim=1), 1),
            "angle_dist_d": _soft(table, 1),
            "crop_center": seed_xyz.detach().float().clone(),
            "crop_rot": torch.where(pos[:, None, None], frame, frames[top_view]),
            "match_dist": near_d2[:, 0].sqrt(),
            "label_view": torch.where(pos, u, torch.full_like(u, -1)),
        }


def seed_targets(
    labels: PreparedLabels,
    seed_xyz: Tensor,
    seed_inds: Tensor,
    top_view: Tensor,
    num_angle: int,
    num_depth: int,
    match_radius: float = DEFAULT_MATCH_RADIUS,
    matching: str = "own_object",
) -> dict[str, Tensor]:
    """Targets for the S seeds of one cloud; see the module docstring. All outputs are detached.

    Returns ``objectness`` (S,) long, ``label_mask`` (S,) bool, ``view_score`` (S, V), ``score`` (S, A, D),
    ``width_table`` (S, A, D), ``angle`` (S,) long, ``depth`` (S,) long, ``width`` (S, D),
    ``angle_dist`` (S, A), ``depth_dist`` (S, D), ``angle_dist_d`` (S, A, D),
    ``crop_center`` (S, 3), ``crop_rot`` (S, 3, 3), ``match_dist`` (S,) and
    ``label_view`` (S,) (the object-frame view of the mapped top view, -1 for background).
    """
    with torch.no_grad():
        dev = seed_xyz.device
        s_n = seed_xyz.shape[0]
        views = template_views(labels.view_map.shape[1], device=dev)
        frames = approach_frames(-views)  # (V, 3, 3) template frames at angle 0
        seed_obj = labels.object_index[seed_inds]
        n_views = views.shape[0]
        m, dist = match_seeds(labels, seed_xyz, seed_obj, matching)
        on_object = (seed_obj >= 0) & (seed_obj < labels.view_map.shape[0])
        pos = on_object & torch.isfinite(dist)
        if matching == "own_object":
            pos &= dist < match_radius
        m = torch.where(pos, m, torch.zeros_like(m))
        if labels.points.shape[0] == 0:
            zeros = torch.zeros
            return {
                "objectness": on_object.long(),
                "label_mask": pos,
                "view_score": zeros(s_n, n_views, device=dev),
                "score": zeros(s_n, num_angle, num_depth, device=dev),
                "width_table": zeros(s_n, num_angle, num_depth, device=dev),
                "angle": zeros(s_n, dtype=torch.long, device=dev),
                "depth": zeros(s_n, dtype=torch.long, device=dev),
                "width": zeros(s_n, num_depth, device=dev),
                "angle_dist": zeros(s_n, num_angle, device=dev),
                "depth_dist": zeros(s_n, num_depth, device=dev),
                "angle_dist_d": zeros(s_n, num_angle, num_depth, device=dev),
                "crop_center": seed_xyz.detach().clone(),
                "crop_rot": frames[top_view],
                "match_dist": dist,
                "label_view": torch.full((s_n,), -1, dtype=torch.long, device=dev),
            }
        obj = labels.point_object[m]
        vmap = labels.view_map[obj]  # (S, V)
        view_score = labels.view_max[m].gather(1, vmap).to(torch.float32)
        u = vmap.gather(1, top_view[:, None])[:, 0]
        table = labels.scores[m, u].to(torch.float32)  # (S, A, D)
        wtab = labels.widths[m, u].to(torch.float32)
        if table.shape[1:] != (num_angle, num_depth):
            raise ValueError(f"label tables are {tuple(table.shape[1:])}, network expects {(num_angle, num_depth)}")
        f = pos.to(torch.float32)
        table = table * f[:, None, None]
        angle = table.amax(dim=2).argmax(dim=1)
        depth = table.amax(dim=1).argmax(dim=1)
        best_a = table.argmax(dim=1)  # (S, D): best angle per depth
        width = wtab.gather(1, best_a[:, None])[:, 0]
        crop_rot = torch.where(pos[:, None, None], labels.rotations[obj] @ frames[u], frames[top_view])
        crop_center = torch.where(pos[:, None], labels.points[m], seed_xyz.detach().float())
        return {
            "objectness": on_object.long(),
            "label_mask": pos,
            "view_score": view_score * f[:, None],
            "score": table,
            "width_table": wtab * f[:, None, None],
            "angle": angle * pos,
            "depth": depth * pos,
            "width": width * f[:, None],
            "angle_dist": _soft(table.amax(dim=2), 1),
            "depth_dist": _soft(table.amax(dim=1), 1),
            "angle_dist_d": _soft(table, 1),
            "crop_center": crop_center,
            "crop_rot": crop_rot,
            "match_dist": dist,
            "label_view": torch.where(pos, u, torch.full_like(u, -1)),
        }


def batch_targets(
    labels: Sequence[CloudLabels | PreparedLabels],
    seed_xyz: Tensor,
    seed_inds: Tensor,
    top_view: Tensor,
    num_angle: int,
    num_depth: int,
    match_radius: float = DEFAULT_MATCH_RADIUS,
    matching: str = "own_object",
    crop_frame: str = "label",
) -> dict[str, Tensor]:
    """``seed_targets`` (or ``slide_targets``) for each cloud of a batch, stacked to ``(B, S, ...)``."""
    if len(labels) != seed_xyz.shape[0]:
        raise ValueError(f"{len(labels)} label sets for a batch of {seed_xyz.shape[0]} clouds")
    per = []
    for b, lab in enumerate(labels):
        if isinstance(lab, CloudLabels):
            lab = prepare_labels(lab)
        if lab.points.device != seed_xyz.device:
            lab = lab.to(seed_xyz.device)
        if matching == "slide":
            per.append(
                slide_targets(lab, seed_xyz[b], seed_inds[b], top_view[b], num_angle, num_depth, crop_frame=crop_frame)
            )
        else:
            per.append(
                seed_targets(lab, seed_xyz[b], seed_inds[b], top_view[b], num_angle, num_depth, match_radius, matching)
            )
    return {k: torch.stack([p[k] for p in per]) for k in per[0]}


def object_labels_to_camera(
    labels: Any,
    pose: np.ndarray,
    metric: str = "hpm",
    collision: np.ndarray | None = None,
    point_subset: np.ndarray | None = None,
) -> ObjectGraspLabels:
    """``ObjectGraspLabels`` from an ``fgc_sim.grasp.labels.ObjectLabels`` posed by ``pose``.

    ``pose`` is the 4x4 object-to-camera transform; ``metric`` picks ``"hpm"`` (FGC) or
    ``"fcm"``; ``collision`` (Np, V, A, D), e.g. from ``scene_collision_labels``, is
    combined with the object's own collision flags; ``point_subset`` selects label points.
    """
    pose = np.asarray(pose, dtype=np.float64)
    sel = slice(None) if point_subset is None else np.asarray(point_subset)
    pts = np.asarray(labels.points, dtype=np.float64)[sel] @ pose[:3, :3].T + pose[:3, 3]
    coll = np.asarray(labels.collision)[sel]
    if collision is not None:
        coll = coll | np.asarray(collision, dtype=bool)[sel]
    return ObjectGraspLabels(
        points=torch.from_numpy(pts.astype(np.float32)),
        scores=torch.from_numpy(np.ascontiguousarray(labels.scores(metric)[sel], dtype=np.float32)),
        widths=torch.from_numpy(np.ascontiguousarray(labels.width[sel], dtype=np.float32)),
        rotation=torch.from_numpy(pose[:3, :3].astype(np.float32)),
        collision=torch.from_numpy(np.ascontiguousarray(coll)),
    )


__all__ = [
    "CloudLabels",
    "DEFAULT_MATCH_RADIUS",
    "DEFAULT_MAX_WIDTH",
    "MATCHINGS",
    "ObjectGraspLabels",
    "PreparedLabels",
    "batch_targets",
    "cleaned_scores",
    "match_seeds",
    "object_labels_to_camera",
    "prepare_labels",
    "seed_targets",
    "slide_targets",
    "to_template_frame",
    "view_map_for_rotation",
]
