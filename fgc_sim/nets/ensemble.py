"""Several trained networks of one configuration read as one: their heads averaged at shared seeds.

Why: the learned detectors fit their training shapes and lose 12-20 mesh-AP points on new ones
(docs/experiments/training-shapes.md); averaging independently trained networks is the standard
test of how much of that gap is variance (it shrinks with members) and how much bias (it does
not). docs/experiments/ensemble.md measures it.

How the heads are combined, so that the result is exactly what one network's decode expects
(``fgc_sim.nets.decode.raw_grasps`` reads the same keys):

- the members share their seeds: every member runs the same deterministic point operations
  (furthest point sampling from index 0, ball queries) on the same input, so the index work is
  done once (``PointNet2Backbone.neighbourhoods``) and each member's dense layers run on it;
- classifier outputs (objectness, angle and depth classes) are averaged as probabilities and
  returned as their logarithm, the usual ensemble of classifiers (an argmax of the result is
  the class the members' mean probability ranks first);
- regressions (view scores, the 48 grasp scores, widths, centre offsets) are averaged;
- the views each seed is cropped at come from the averaged view scores, and every member's
  RD-head is evaluated at those same views, so the cells it scores are the same grasps.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import torch
from torch import Tensor, nn

from fgc_sim.nets.config import NetConfig
from fgc_sim.nets.model import GraspNetwork

#: Outputs averaged as class probabilities (dimension of the classes), then returned as log-probabilities.
CLASSIFIERS: dict[str, int] = {"objectness": 1, "angle_logits": 2, "depth_logits": 2}
#: Stage-2 regressions averaged as they are.
REGRESSIONS: tuple[str, ...] = ("grasp_score", "grasp_width", "grasp_offset")


def _mean_log_probability(tensors: Sequence[Tensor], dim: int) -> Tensor:
    """log(mean of softmax(t, dim)) over the members: the log of the averaged class probabilities."""
    stacked = torch.stack([t.float().log_softmax(dim) for t in tensors])
    return stacked.logsumexp(0) - math.log(len(tensors))


def _mean(tensors: Sequence[Tensor]) -> Tensor:
    return torch.stack([t.float() for t in tensors]).mean(0)


class EnsembleNetwork(nn.Module):
    """``members`` (at least two, one ``NetConfig``) behind one network's ``forward_views``."""

    def __init__(self, members: Sequence[GraspNetwork]):
        super().__init__()
        if len(members) < 2:
            raise ValueError(f"an ensemble needs at least two networks, got {len(members)}")
        first = members[0].cfg.to_dict()
        for i, m in enumerate(members[1:], start=1):
            if m.cfg.to_dict() != first:
                diff = sorted(k for k, v in m.cfg.to_dict().items() if first.get(k) != v)
                raise ValueError(
                    f"ensemble member {i} has another network configuration than member 0 ({', '.join(diff)}): "
                    "members must share seeds, views and cells"
                )
        self.members = nn.ModuleList(members)  # registers the members' parameters and buffers
        self.networks: list[GraspNetwork] = list(members)  # the same modules, typed
        self.cfg: NetConfig = members[0].cfg

    def forward_views(self, points: Tensor, views_per_seed: int = 1) -> list[dict[str, Any]]:
        """``GraspNetwork.forward_views`` of the averaged members: one output dict per view rank.

        The members' stage 1 runs once on shared neighbourhoods; stage 2 runs per member at each
        view rank of the averaged view scores, so that every member scores the same crops. The
        backbone features in the result (``seed_features``, ``sa*_features``) are member 0's:
        the decode does not read them.
        """
        if views_per_seed < 1:
            raise ValueError(f"views_per_seed must be >= 1, not {views_per_seed}")
        nets = self.networks
        hoods = nets[0].backbone.neighbourhoods(points)
        stage1 = [net.stage1(points, hoods) for net in nets]
        end = dict(stage1[0])
        end["objectness"] = _mean_log_probability([e["objectness"] for e in stage1], CLASSIFIERS["objectness"])
        end["view_score"] = _mean([e["view_score"] for e in stage1])
        ranked = end["view_score"].topk(min(views_per_seed, self.cfg.num_view), dim=2).indices  # (B, S, k)
        outs = []
        for r in range(ranked.shape[2]):
            at_view = nets[0].at_view(end["view_score"], ranked[..., r])
            heads = [net.stage2(dict(e, **at_view), e["seed_xyz"], at_view["view_rot"]) for net, e in zip(nets, stage1)]
            out = dict(end, **at_view, crop_center=heads[0]["crop_center"], crop_rot=heads[0]["crop_rot"])
            for key in REGRESSIONS:
                if key in heads[0]:
                    out[key] = _mean([h[key] for h in heads])
            for key in ("angle_logits", "depth_logits"):
                if key in heads[0]:
                    out[key] = _mean_log_probability([h[key] for h in heads], CLASSIFIERS[key])
            outs.append(out)
        return outs


__all__ = ["CLASSIFIERS", "REGRESSIONS", "EnsembleNetwork"]
