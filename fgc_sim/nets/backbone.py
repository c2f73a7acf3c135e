"""PointNet++ single-scale-grouping backbone (4 SA + 2 FP levels), as in votenet / GraspNet.

Each set abstraction (SA) level samples ``npoint`` centres by farthest point sampling,
groups the first ``nsample`` points within ``radius`` of each (ball query), concatenates
their xyz offsets (divided by the radius when ``normalize_xyz``) with their features,
runs a shared MLP (pointwise linear, BN, ReLU) and max-pools over the group. Two feature
propagation (FP) levels bring the SA4 features back to the SA3 points and then to the SA2
points by inverse-distance interpolation of the three nearest neighbours, concatenated
with the skip features and a shared MLP. The SA2 points are the seeds. With
``NetConfig.seed_sa1_skip`` FP2's skip features also hold each seed's own SA1 feature
(every SA2 centre is an SA1 point), so the seeds keep their ~4 cm neighbourhood that
SA2's 10 cm max-pool washes out (off by default; docs/networks.md).

Output (``dict`` of tensors):

- ``seed_xyz`` (B, S, 3), ``seed_features`` (B, C, S), ``seed_inds`` (B, S) indices of the
  seeds in the input cloud;
- ``sa{k}_xyz`` (B, N_k, 3), ``sa{k}_features`` (B, C_k, N_k), ``sa{k}_inds`` (B, N_k)
  (indices into the input cloud) for k = 1..4; SA1's are what FGC's local attention
  module crops.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from fgc_sim.nets import pointops as po
from fgc_sim.nets.config import NetConfig, SAConfig


class PointwiseConv(nn.Module):
    """A 1x1 convolution over ``(B, C, ...)`` done as one batched matrix product.

    Same maths as ``nn.Conv1d/2d(kernel_size=1)``; on CPU the matrix product is several
    times faster than the convolution kernels for these shapes, forward and backward.
    """

    def __init__(self, in_channels: int, out_channels: int, bias: bool = True):
        super().__init__()
        self.weight = nn.Parameter(torch.empty(out_channels, in_channels))
        self.bias = nn.Parameter(torch.empty(out_channels)) if bias else None
        bound = 1.0 / in_channels**0.5  # nn.Conv's default initialisation
        nn.init.kaiming_uniform_(self.weight, a=5**0.5)
        if self.bias is not None:
            nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: Tensor) -> Tensor:
        b, c = x.shape[:2]
        # bmm with a stride-0 expanded weight: no copies (torch.matmul would transpose and
        # copy both the input and the output for these shapes).
        y = torch.bmm(self.weight.expand(b, -1, -1), x.reshape(b, c, -1))
        if self.bias is not None:
            y = y + self.bias[:, None]
        return y.reshape(b, -1, *x.shape[2:])

    def forward_last(self, x: Tensor) -> Tensor:
        """The same map on channel-last input ``(..., C)``."""
        return F.linear(x, self.weight, self.bias)


class PointwiseBN(nn.BatchNorm1d):
    """BatchNorm over the channel axis of ``(B, C, ...)`` (any number of trailing axes).

    The momentum is mirrored in a tensor (``momentum_tensor``, not saved) that compiled code
    reads instead of the float. Why: ``torch.compile`` guards on a float attribute's value,
    and the training schedule (``fgc_sim.training.schedule``) changes the momentum every
    step, so every BatchNorm recompiled at every step until Dynamo's recompile limit sent it
    back to eager (a compiled ``fgc-sim-train`` ran slower than an eager one). Compiled
    training-mode code therefore normalises with the batch statistics and updates the
    running ones itself, with the update ``F.batch_norm`` makes; eager code runs
    ``nn.BatchNorm1d`` unchanged.
    """

    def __init__(self, num_features: int, **kwargs: Any):
        super().__init__(num_features, **kwargs)
        momentum = self.momentum
        self.register_buffer("momentum_tensor", torch.tensor(0.0 if momentum is None else momentum), persistent=False)

    momentum_tensor: Tensor

    @property
    def momentum(self) -> float | None:
        return self.__dict__["_momentum"]

    @momentum.setter
    def momentum(self, value: float | None) -> None:
        self.__dict__["_momentum"] = value
        self.__dict__["_cumulative"] = value is None  # a bool: compiled code guards on it, rarely changed
        tensor = self.__dict__.get("_buffers", {}).get("momentum_tensor")
        if tensor is not None:
            tensor.fill_(0.0 if value is None else value)

    def _normalise(self, x: Tensor) -> Tensor:
        """BatchNorm of ``(N, C)`` or ``(N, C, L)``."""
        if not (self.training and self.track_running_stats and torch.compiler.is_compiling()):
            return super().forward(x)
        assert self.running_mean is not None and self.running_var is not None and self.num_batches_tracked is not None
        y = F.batch_norm(x, None, None, self.weight, self.bias, True, 0.0, self.eps)
        with torch.no_grad():
            self.num_batches_tracked.add_(1)
            factor = 1.0 / self.num_batches_tracked if self.__dict__["_cumulative"] else self.momentum_tensor
            dims = [0, *range(2, x.dim())]
            self.running_mean.lerp_(x.mean(dims), factor)
            self.running_var.lerp_(x.var(dims, correction=1), factor)
        return y

    def forward(self, x: Tensor) -> Tensor:
        b, c = x.shape[:2]
        return self._normalise(x.reshape(b, c, -1)).reshape(x.shape)

    def forward_last(self, x: Tensor) -> Tensor:
        """The same normalisation on channel-last input ``(..., C)``."""
        return self._normalise(x.reshape(-1, x.shape[-1])).reshape(x.shape)


def shared_mlp(channels: Sequence[int], last_act: bool = True) -> nn.Sequential:
    """Shared (pointwise) MLP with BatchNorm and ReLU: ``channels[0] -> ... -> channels[-1]``.

    Works on ``(B, C, N)`` and ``(B, C, N, K)``. ``last_act=False`` leaves the last layer a
    plain (biased) linear map.
    """
    layers: list[nn.Module] = []
    for i, (cin, cout) in enumerate(zip(channels[:-1], channels[1:])):
        last = i == len(channels) - 2
        if last and not last_act:
            layers.append(PointwiseConv(cin, cout))
        else:
            layers += [PointwiseConv(cin, cout, bias=False), PointwiseBN(cout), nn.ReLU(inplace=True)]
    return nn.Sequential(*layers)


@dataclass
class Neighbourhoods:
    """The backbone's index structure for a batch: what FPS, ball query and three-NN pick.

    They depend only on distances between input points, so a rigid motion (or mirror) of
    the cloud leaves them unchanged: a training run that feeds a fixed bank of subsamples
    per view, under random rotations and flips, computes them once per subsample and
    reuses them (``PointNet2Backbone.neighbourhoods``). Per SA level ``k``: ``sa_inds[k]``
    ``(B, npoint)`` into that level's input points and ``sa_groups[k]`` ``(B, npoint,
    nsample)``; per FP level: ``fp_idx`` ``(B, n, 3)`` and ``fp_weight`` ``(B, n, 3)``.
    """

    sa_inds: list[Tensor]
    sa_groups: list[Tensor]
    fp_idx: list[Tensor]
    fp_weight: list[Tensor]

    def _map(self, fn) -> Neighbourhoods:
        return Neighbourhoods(
            *([fn(t) for t in getattr(self, f)] for f in ("sa_inds", "sa_groups", "fp_idx", "fp_weight"))
        )

    def to(self, device: torch.device | str) -> Neighbourhoods:
        return self._map(lambda t: t.to(device))

    def compact(self) -> Neighbourhoods:
        """Indices as int32 (half the memory of a cache entry); ``expand`` undoes it."""
        return Neighbourhoods(
            [t.to(torch.int32) for t in self.sa_inds],
            [t.to(torch.int32) for t in self.sa_groups],
            [t.to(torch.int32) for t in self.fp_idx],
            list(self.fp_weight),
        )

    @staticmethod
    def stack(items: Sequence[Neighbourhoods]) -> Neighbourhoods:
        """One batch from per-cloud entries (each with batch size 1), indices as int64."""

        def cat(field: str, k: int) -> Tensor:
            t = torch.cat([getattr(n, field)[k] for n in items])
            return t if field == "fp_weight" else t.long()

        first = items[0]
        return Neighbourhoods(
            *(
                [cat(f, k) for k in range(len(getattr(first, f)))]
                for f in ("sa_inds", "sa_groups", "fp_idx", "fp_weight")
            )
        )


class SetAbstraction(nn.Module):
    """One SSG set-abstraction level."""

    def __init__(self, cfg: SAConfig, in_features: int, normalize_xyz: bool = True):
        super().__init__()
        self.npoint, self.radius, self.nsample = cfg.npoint, cfg.radius, cfg.nsample
        self.normalize_xyz = normalize_xyz
        self.mlp = shared_mlp([in_features + 3, *cfg.mlp])

    def neighbourhood(self, xyz: Tensor) -> tuple[Tensor, Tensor]:
        """FPS centres ``(B, npoint)`` and their ball groups ``(B, npoint, nsample)``."""
        inds = po.furthest_point_sample(xyz, self.npoint)
        return inds, po.ball_query(self.radius, self.nsample, xyz, po.gather_xyz(xyz, inds))

    def forward(
        self, xyz: Tensor, features: Tensor | None, neighbourhood: tuple[Tensor, Tensor] | None = None
    ) -> tuple[Tensor, Tensor, Tensor]:
        inds, idx = self.neighbourhood(xyz) if neighbourhood is None else neighbourhood
        new_xyz = po.gather_xyz(xyz, inds)
        grouped = po.group_points(xyz.transpose(1, 2).contiguous(), idx) - new_xyz.transpose(1, 2)[..., None]
        if self.normalize_xyz:
            grouped = grouped / self.radius
        if features is not None:
            grouped = torch.cat([grouped, po.group_points(features, idx)], dim=1)
        out = self.mlp(grouped).max(dim=3).values  # (B, C, npoint)
        return new_xyz, out, inds


class FeaturePropagation(nn.Module):
    """Three-NN inverse-distance interpolation onto denser points, skip concat, shared MLP."""

    def __init__(self, in_channels: int, mlp: Sequence[int]):
        super().__init__()
        self.mlp = shared_mlp([in_channels, *mlp])

    @staticmethod
    def neighbourhood(unknown_xyz: Tensor, known_xyz: Tensor) -> tuple[Tensor, Tensor]:
        """Three nearest known points ``(B, n, 3)`` and their interpolation weights."""
        dist, idx = po.three_nn(unknown_xyz, known_xyz)
        return idx, po.inverse_distance_weights(dist)

    def forward(
        self,
        unknown_xyz: Tensor,
        known_xyz: Tensor,
        unknown_features: Tensor | None,
        known_features: Tensor,
        neighbourhood: tuple[Tensor, Tensor] | None = None,
    ) -> Tensor:
        idx, weight = self.neighbourhood(unknown_xyz, known_xyz) if neighbourhood is None else neighbourhood
        interp = po.three_interpolate(known_features, idx, weight)
        if unknown_features is not None:
            interp = torch.cat([interp, unknown_features], dim=1)
        return self.mlp(interp)


class PointNet2Backbone(nn.Module):
    """SA1..SA4 + FP1 (SA4 -> SA3) + FP2 (-> SA2 = seeds)."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        # per-point features after xyz: the normals (``input_normals``), then any extra channels
        self.input_feature_dim = cfg.point_channels - 3
        widths = [self.input_feature_dim] + [s.mlp[-1] for s in cfg.sa]
        self.sa = nn.ModuleList(SetAbstraction(s, widths[i], cfg.normalize_xyz) for i, s in enumerate(cfg.sa))
        self.fp1 = FeaturePropagation(widths[4] + widths[3], cfg.fp_mlps[0])
        self.seed_sa1_skip = cfg.seed_sa1_skip
        skip = widths[1] if cfg.seed_sa1_skip else 0
        self.fp2 = FeaturePropagation(cfg.fp_mlps[0][-1] + widths[2] + skip, cfg.fp_mlps[1])

    def neighbourhoods(self, points: Tensor) -> Neighbourhoods:
        """The batch's ``Neighbourhoods`` (index work only, no MLPs); ``forward`` can reuse them."""
        with torch.no_grad():
            xyz = points[..., :3].contiguous()
            levels = [xyz]
            inds_all, groups = [], []
            for sa in self.sa:
                inds, idx = sa.neighbourhood(xyz)  # type: ignore[operator]  # ModuleList items are typed as Module
                xyz = po.gather_xyz(xyz, inds)
                inds_all.append(inds)
                groups.append(idx)
                levels.append(xyz)
            fp1 = self.fp1.neighbourhood(levels[3], levels[4])
            fp2 = self.fp2.neighbourhood(levels[2], levels[3])
        return Neighbourhoods(inds_all, groups, [fp1[0], fp2[0]], [fp1[1], fp2[1]])

    def forward(self, points: Tensor, neighbourhoods: Neighbourhoods | None = None) -> dict[str, Tensor]:
        if points.dim() != 3 or points.shape[-1] != 3 + self.input_feature_dim:
            raise ValueError(f"points must be (B, N, {3 + self.input_feature_dim}), got {tuple(points.shape)}")
        nb = neighbourhoods
        xyz = points[..., :3].contiguous()
        features = points[..., 3:].transpose(1, 2).contiguous() if self.input_feature_dim else None
        out: dict[str, Tensor] = {}
        inds_in_input = None
        for k, sa in enumerate(self.sa, start=1):
            xyz, features, inds = sa(xyz, features, None if nb is None else (nb.sa_inds[k - 1], nb.sa_groups[k - 1]))
            if k == 2:
                sa2_in_sa1 = inds  # the SA2 centres among the SA1 points
            inds_in_input = inds if inds_in_input is None else inds_in_input.gather(1, inds)
            out[f"sa{k}_xyz"], out[f"sa{k}_features"], out[f"sa{k}_inds"] = xyz, features, inds_in_input
        fp = (None, None) if nb is None else ((nb.fp_idx[0], nb.fp_weight[0]), (nb.fp_idx[1], nb.fp_weight[1]))
        f3 = self.fp1(out["sa3_xyz"], out["sa4_xyz"], out["sa3_features"], out["sa4_features"], fp[0])
        skip = out["sa2_features"]
        if self.seed_sa1_skip:  # SA2 centres are SA1 points: gather their own SA1 features
            own = out["sa1_features"].gather(2, sa2_in_sa1[:, None].expand(-1, out["sa1_features"].shape[1], -1))
            skip = torch.cat([skip, own], dim=1)
        f2 = self.fp2(out["sa2_xyz"], out["sa3_xyz"], skip, f3, fp[1])
        out["seed_xyz"], out["seed_features"], out["seed_inds"] = out["sa2_xyz"], f2, out["sa2_inds"]
        return out


__all__ = [
    "FeaturePropagation",
    "Neighbourhoods",
    "PointNet2Backbone",
    "PointwiseBN",
    "PointwiseConv",
    "SetAbstraction",
    "shared_mlp",
]
