"""The joint loss of FGC-GraspNet (paper Sec. IV-D) and the baseline's variant of it.

With m_i = 1 for seeds matched to a label point (``label_mask``; seeds on an object but
between the sparse label points carry no grasp targets) and "masked mean" = sum over the
entries of matched seeds / their number:

- L_pre = w_obj * CE(objectness) (mean over all seeds; objectness = on an object)
          + w_view * masked mean over (seed, view) of c * L_reg(view score), where c is
          ``view_positive_weight`` for views with a grasp and 1 elsewhere;
- L_post = w_score * masked mean over (seed, 48 entries) of L_reg(score)
           + w_angle * masked mean CE(angle) + w_depth * masked mean CE(depth)
           + alpha * masked mean over (seed, depth) of L_reg((width - target) / width_scale);
- L = L_pre + beta * L_post, beta = 0.3, alpha = 0.2 (the paper).

``score_rank_weight`` > 0 adds to L_post a listwise ranking term on the same 48 scores
(ListNet, Cao et al. 2007): per cloud, the cross-entropy between the labelled scores of
all matched seeds' cells, normalised to a distribution, and the softmax of the predicted
scores / ``score_rank_temperature`` over the same cells. Why: the decode ranks every
seed's cells against each other by these scores, and the regression alone hedges towards 0
on cells it cannot tell apart (docs/experiments/score-ranking.md).

Models without depth classification (the baseline, "Ours (no depth)") have per-depth
angle logits and widths: the angle CE runs over (seed, depth) with target ``argmax_a``
of that depth's scores, the width is read at that target angle, and there is no depth
term. ``score_entries="best_angle"`` regresses only the score at each depth's target
angle, as Fang et al.'s baseline does; the default regresses all 48 (the paper).

``LossConfig.authors_code()`` gives the weights of the released FGC code instead
(objectness + 3 view + 0.2 (score + angle + depth + 0.2 width Huber)).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor

#: Classification targets of the RD-head (``LossConfig.rd_targets``).
RD_TARGETS = ("argmax", "soft")
#: View-head losses (``LossConfig.view_loss``).
VIEW_LOSSES = ("mse", "softmax")


@dataclass(frozen=True)
class LossConfig:
    objectness_weight: float = 1.0
    view_weight: float = 1.0
    #: Weight of L_post.
    beta: float = 0.3
    score_weight: float = 1.0
    angle_weight: float = 1.0
    depth_weight: float = 1.0
    #: Weight of the width term inside L_post.
    alpha: float = 0.2
    #: Weight of view-score entries whose target is > 0. Our labels are sparse (about 1 % of
    #: the views of a label point hold a collision-free grasp), so with 1.0 the regression
    #: settles near 0 everywhere and the top view is noise; the paper uses 1.0.
    view_positive_weight: float = 1.0
    #: ``"mse"`` or ``"huber"`` (smooth L1, delta 1) for view and score regression.
    regression: str = "mse"
    #: Weight of grasp-score entries whose target is > 0 (1: the paper). About 2 % of a seed's
    #: 48 cells hold a grasp; weighting them keeps the regression from settling near 0.
    score_positive_weight: float = 1.0
    #: ``"huber"`` or ``"mse"`` on (width error / width_scale), like the authors' code.
    width_regression: str = "huber"
    width_scale: float = 0.1
    #: Centre-offset regression (networks with ``centre_offset``): Huber on (error / offset_scale)
    #: over the cells with a labelled grasp, weighted inside L_post.
    offset_weight: float = 1.0
    offset_scale: float = 0.01
    #: ``"all"`` (48 entries, the paper) or ``"best_angle"`` (per depth, at the target angle).
    score_entries: str = "all"
    #: If set, the angle / depth / width terms also need the seed's best score above it
    #: (the baseline's graspable mask); None trains them on every positive seed (FGC).
    graspable_threshold: float | None = None
    #: Angle / depth classification targets: ``"argmax"`` (one class, FGC's and GraspNet's) or
    #: ``"soft"`` (cross-entropy against the label table's positive cells, weighted by their
    #: scores: ``angle_dist`` / ``depth_dist`` of ``fgc_sim.nets.targets``). Soft targets only
    #: train seeds whose table has a grasp; ties between equally good cells stop being noise.
    rd_targets: str = "argmax"
    #: View head: ``"mse"`` regresses all 300 view scores (the papers'); ``"softmax"`` treats them
    #: as logits and minimises the cross-entropy against the positive views' scores, so the loss
    #: is about which view ranks first (what the decode uses) rather than about the ~99 % of
    #: views that hold no grasp.
    view_loss: str = "mse"
    #: Weight of the listwise ranking term on the grasp scores inside L_post (0: off, the papers).
    score_rank_weight: float = 0.0
    #: Softmax temperature of that term: predicted scores are divided by it (scores live in [0, 1]).
    score_rank_temperature: float = 0.1

    def __post_init__(self) -> None:
        if self.regression not in ("mse", "huber") or self.width_regression not in ("mse", "huber"):
            raise ValueError("regression losses are 'mse' or 'huber'")
        if self.score_entries not in ("all", "best_angle"):
            raise ValueError("score_entries is 'all' or 'best_angle'")
        if self.view_loss not in VIEW_LOSSES:
            raise ValueError(f"view_loss must be one of {VIEW_LOSSES}, got {self.view_loss!r}")
        if self.rd_targets not in RD_TARGETS:
            raise ValueError(f"rd_targets must be one of {RD_TARGETS}, got {self.rd_targets!r}")
        if not (self.score_rank_weight >= 0.0 and math.isfinite(self.score_rank_weight)):
            raise ValueError(f"score_rank_weight must be a finite weight >= 0, got {self.score_rank_weight!r}")
        if not (self.score_rank_temperature > 0.0 and math.isfinite(self.score_rank_temperature)):
            raise ValueError(f"score_rank_temperature must be finite and > 0, got {self.score_rank_temperature!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def authors_code() -> LossConfig:
        return LossConfig(view_weight=3.0, beta=0.2, alpha=0.2)


def _reg(pred: Tensor, target: Tensor, kind: str) -> Tensor:
    if kind == "mse":
        return (pred - target) ** 2
    return F.smooth_l1_loss(pred, target, reduction="none", beta=1.0)


#: Data-parallel training (``fgc_sim.training.distributed.global_masked_means``) sets this: it turns a
#: rank's count of masked entries into the global count over the ranks / the number of ranks, so
#: the mean of the ranks' losses (what DDP's averaged gradients follow) is the global batch's
#: masked mean, not a mean of per-rank means (which under-weights a rank with few entries).
COUNT_REDUCER: Callable[[Tensor], Tensor] | None = None


def _masked_mean(x: Tensor, mask: Tensor) -> Tensor:
    m = mask.to(x.dtype).expand_as(x)
    count = m.sum()
    return (x * m).sum() / (count.clamp_min(1.0) if COUNT_REDUCER is None else COUNT_REDUCER(count))


def _soft_ce(logits: Tensor, dist: Tensor, dim: int) -> Tensor:
    """Cross-entropy of ``logits`` against the distribution ``dist`` along ``dim`` (0 where ``dist`` is all 0)."""
    return -(dist * F.log_softmax(logits, dim=dim)).sum(dim=dim)


def _listwise_rank_loss(pred: Tensor, target: Tensor, mask: Tensor, temperature: float) -> Tensor:
    """ListNet cross-entropy per cloud over the entries ``mask`` keeps, averaged over clouds with a positive target.

    ``pred`` and ``target`` are (B, ...) tables, ``mask`` broadcasts to them. Entries outside
    the mask take no part in either distribution.
    """
    keep = mask.expand_as(pred).flatten(1)
    logits = (pred.float() / temperature).flatten(1).masked_fill(~keep, float("-inf"))
    weights = (target.float().clamp_min(0.0).flatten(1)) * keep
    total = weights.sum(dim=1, keepdim=True)
    has = total[:, 0] > 0
    log_q = F.log_softmax(logits, dim=1).masked_fill(~keep, 0.0)
    per_cloud = -(weights / total.clamp_min(1e-12) * log_q).sum(dim=1)
    count = has.to(per_cloud.dtype).sum()
    return (per_cloud * has).sum() / (count.clamp_min(1.0) if COUNT_REDUCER is None else COUNT_REDUCER(count))


def _accuracy(correct: Tensor, mask: Tensor) -> float | None:
    mask = mask.expand_as(correct)
    n = int(mask.sum())
    return float(correct[mask].float().mean()) if n else None


def compute_loss(end: dict[str, Any], cfg: LossConfig | None = None) -> tuple[Tensor, dict[str, float]]:
    """Total loss and a dict of detached terms / accuracies for logging.

    ``end`` is a forward output computed with ``labels`` (so it has ``end["targets"]``).
    """
    cfg = cfg or LossConfig()
    if "targets" not in end:
        raise KeyError("forward the model with labels=... to get targets for the loss")
    t = end["targets"]
    obj_t = t["objectness"]  # (B, S)
    pos = t["label_mask"] if "label_mask" in t else obj_t > 0

    obj_loss = F.cross_entropy(end["objectness"], obj_t)
    if cfg.view_loss == "softmax":  # rank the views: cross-entropy against the positive views' scores
        view_dist = t["view_score"].clamp_min(0.0)
        total = view_dist.sum(dim=2, keepdim=True)
        has_view = pos & (total[..., 0] > 0)
        view_loss = _masked_mean(_soft_ce(end["view_score"], view_dist / total.clamp_min(1e-12), 2), has_view)
    else:
        view_err = _reg(end["view_score"], t["view_score"], cfg.regression)
        if cfg.view_positive_weight != 1.0:
            view_err = view_err * torch.where(t["view_score"] > 0, cfg.view_positive_weight, 1.0)
        view_loss = _masked_mean(view_err, pos[..., None])
    l_pre = cfg.objectness_weight * obj_loss + cfg.view_weight * view_loss

    score_t = t["score"]  # (B, S, A, D)
    best = score_t.flatten(2).amax(dim=2)
    cls_mask = pos if cfg.graspable_threshold is None else pos & (best > cfg.graspable_threshold)
    per_depth = end["angle_logits"].dim() == 4
    target_angle_d = score_t.argmax(dim=2)  # (B, S, D) best angle per depth
    if cfg.score_entries == "all":
        score_err = _reg(end["grasp_score"], score_t, cfg.regression)
        if cfg.score_positive_weight != 1.0:
            score_err = score_err * torch.where(score_t > 0, cfg.score_positive_weight, 1.0)
        score_loss = _masked_mean(score_err, pos[..., None, None])
    else:
        idx = target_angle_d[:, :, None]
        pred = end["grasp_score"].gather(2, idx)[:, :, 0]
        score_loss = _masked_mean(_reg(pred, score_t.gather(2, idx)[:, :, 0], cfg.regression), pos[..., None])
    rank_loss = torch.zeros((), device=obj_loss.device)
    if cfg.score_rank_weight > 0.0:
        rank_loss = _listwise_rank_loss(end["grasp_score"], score_t, pos[..., None, None], cfg.score_rank_temperature)

    stats: dict[str, float] = {}
    soft = cfg.rd_targets == "soft"
    if per_depth:
        logits = end["angle_logits"]  # (B, S, A, D)
        if soft:
            dist = t["angle_dist_d"]  # (B, S, A, D)
            has = cls_mask[..., None] & (dist.sum(dim=2) > 0)
            angle_loss = _masked_mean(_soft_ce(logits, dist, 2), has)
        else:
            angle_loss = _masked_mean(
                F.cross_entropy(logits.permute(0, 2, 1, 3), target_angle_d, reduction="none"), cls_mask[..., None]
            )
        width_pred = end["grasp_width"].gather(2, target_angle_d[:, :, None])[:, :, 0]  # (B, S, D)
        depth_loss = torch.zeros((), device=obj_loss.device)
        angle_acc = _accuracy(logits.argmax(dim=2) == target_angle_d, cls_mask[..., None])
        depth_acc = None
    else:
        logits = end["angle_logits"]  # (B, S, A)
        if soft:
            has = cls_mask & (t["angle_dist"].sum(dim=2) > 0)
            angle_loss = _masked_mean(_soft_ce(logits, t["angle_dist"], 2), has)
            depth_loss = _masked_mean(_soft_ce(end["depth_logits"], t["depth_dist"], 2), has)
        else:
            angle_loss = _masked_mean(F.cross_entropy(logits.transpose(1, 2), t["angle"], reduction="none"), cls_mask)
            depth_loss = _masked_mean(
                F.cross_entropy(end["depth_logits"].transpose(1, 2), t["depth"], reduction="none"), cls_mask
            )
        width_pred = end["grasp_width"]  # (B, S, D)
        angle_acc = _accuracy(logits.argmax(dim=2) == t["angle"], cls_mask)
        depth_acc = _accuracy(end["depth_logits"].argmax(dim=2) == t["depth"], cls_mask)
        with torch.no_grad():  # is the classified (angle, depth) cell a labelled grasp?
            a_hat, d_hat = logits.argmax(dim=2), end["depth_logits"].argmax(dim=2)
            cell = score_t.gather(2, a_hat[..., None, None].expand(*a_hat.shape, 1, score_t.shape[3]))[:, :, 0]
            graspable = cls_mask & (best > 0)
            stats["cell_positive"] = _accuracy(cell.gather(2, d_hat[..., None])[..., 0] > 0, graspable) or 0.0
    width_err = (width_pred - t["width"]) / cfg.width_scale
    width_loss = _masked_mean(_reg(width_err, torch.zeros_like(width_err), cfg.width_regression), cls_mask[..., None])
    offset_loss = torch.zeros((), device=obj_loss.device)
    if "grasp_offset" in end and "offset" in t:  # where the grasp centre slides to, on the labelled cells
        offset_err = (end["grasp_offset"] - t["offset"]) / cfg.offset_scale
        offset_loss = _masked_mean(_reg(offset_err, torch.zeros_like(offset_err), "huber"), score_t > 0)

    l_post = (
        cfg.score_weight * score_loss
        + cfg.score_rank_weight * rank_loss
        + cfg.angle_weight * angle_loss
        + cfg.depth_weight * depth_loss
        + cfg.alpha * width_loss
        + cfg.offset_weight * offset_loss
    )
    loss = l_pre + cfg.beta * l_post

    with torch.no_grad():
        obj_pred = end["objectness"].argmax(dim=1)
        stats.update(
            loss=float(loss),
            l_pre=float(l_pre),
            l_post=float(l_post),
            objectness=float(obj_loss),
            view=float(view_loss),
            score=float(score_loss),
            score_rank=float(rank_loss),
            angle=float(angle_loss),
            depth=float(depth_loss),
            width=float(width_loss),
            offset=float(offset_loss),
            objectness_acc=float((obj_pred == obj_t).float().mean()),
            positive_fraction=float(pos.float().mean()),
            graspable_fraction=float(cls_mask.float().mean()),
        )
        if angle_acc is not None:
            stats["angle_acc"] = angle_acc
        if depth_acc is not None:
            stats["depth_acc"] = depth_acc
    return loss, stats


__all__ = ["LossConfig", "compute_loss"]
