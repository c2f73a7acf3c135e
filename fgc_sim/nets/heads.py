"""Grasp heads: approach (FA-head), cylinder crop + local attention, operation (RD-head).

Paper names vs modules: the paper's FA-head (Foreground-Approach) is ``ApproachNet``
(objectness and the 300 view scores from the seed features); its RD-head
(Rotation-Depth) is ``CloudCrop`` (cylinder grouping, optionally with
``LocalAttention``) followed by ``OperationNet``.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from fgc_sim.nets import pointops as po
from fgc_sim.nets.backbone import PointwiseBN, PointwiseConv, shared_mlp
from fgc_sim.nets.config import CropConfig


class ApproachNet(nn.Module):
    """Objectness (2 logits) and one score per template view from each seed's features.

    Pointwise (1x1 conv) ``C -> hidden`` (BN, ReLU), ``hidden -> 2+V`` (BN, ReLU), ``2+V -> 2+V``.
    """

    def __init__(self, in_dim: int, num_view: int, hidden: int | None = None):
        super().__init__()
        hidden = in_dim if hidden is None else hidden
        self.num_view = num_view
        self.net = nn.Sequential(
            PointwiseConv(in_dim, hidden),
            PointwiseBN(hidden),
            nn.ReLU(inplace=True),
            PointwiseConv(hidden, 2 + num_view),
            PointwiseBN(2 + num_view),
            nn.ReLU(inplace=True),
            PointwiseConv(2 + num_view, 2 + num_view),
        )

    def forward(self, seed_features: Tensor) -> tuple[Tensor, Tensor]:
        """``(B, C, S)`` -> objectness logits ``(B, 2, S)``, view scores ``(B, S, V)``."""
        out = self.net(seed_features)
        return out[:, :2], out[:, 2:].transpose(1, 2).contiguous()


class LocalAttention(nn.Module):
    """PCT-style offset attention within each group of K points (FGC's ``Local_attention``).

    For every group x ``(C, K)``: q = k = W_qk x (shared 1x1 conv ``C -> d``, no bias),
    v = W_v x (``C -> C``); A = softmax(q^T k) over the last axis (K x K); x_r = v A;
    output = x + ReLU(BN(W_t (x - x_r))). The BatchNorm statistics are per channel over
    all groups and points (as on ``(B*S, C, K)``).

    ``forward`` takes groups channel-first ``(B, C, S, K)``; ``forward_last`` takes them
    channel-last ``(B, S, K, C)``, which needs no transposes on CPU and is what
    ``CloudCrop`` uses.
    """

    def __init__(self, channels: int, qk_dim: int = 64, pct_norm: bool = False):
        super().__init__()
        self.qk = PointwiseConv(channels, qk_dim, bias=False)
        self.v = PointwiseConv(channels, channels)
        self.trans = PointwiseConv(channels, channels)
        self.norm = PointwiseBN(channels)
        self.pct_norm = pct_norm

    def forward_last(self, x: Tensor) -> Tensor:
        q = self.qk.forward_last(x)  # (B, S, K, d)
        attn = torch.softmax(q @ q.transpose(-1, -2), dim=-1)  # (B, S, K, K): A[i, j]
        if self.pct_norm:
            attn = attn / (1e-9 + attn.sum(dim=-2, keepdim=True))
        x_r = attn.transpose(-1, -2) @ self.v.forward_last(x)  # x_r[j] = sum_i A[i, j] v[i]
        return x + F.relu(self.norm.forward_last(self.trans.forward_last(x - x_r)))

    def forward(self, x: Tensor) -> Tensor:
        return self.forward_last(x.permute(0, 2, 3, 1)).permute(0, 3, 1, 2)


class CloudCrop(nn.Module):
    """Group points in one or several cylinders along each seed's approach and pool them.

    The grouped points' offsets from the centre are rotated into the crop frame
    (``rot^T (p - c)``, not normalised), followed by their surface normals rotated the same
    way (``rot^T n``, only with ``normals``: ``NetConfig.input_normals``) and their features
    (if the source has any); a shared MLP, optional local attention and a max-pool over the K
    points give ``(B, C_out, S, H)`` for H cylinders. The MLP (and attention) is shared by
    the H cylinders, as in GraspNet's baseline.
    """

    def __init__(self, cfg: CropConfig, source_feature_dim: int, normals: bool = False):
        super().__init__()
        self.cfg = cfg
        self.normals = normals
        self.mlp = shared_mlp([3 + 3 * normals + source_feature_dim, *cfg.mlp])
        self.attention = (
            LocalAttention(cfg.mlp[-1], cfg.attention_dim, cfg.attention_pct_norm) if cfg.attention else None
        )

    @property
    def out_dim(self) -> int:
        return self.cfg.mlp[-1]

    def group(
        self, centres: Tensor, rot: Tensor, xyz: Tensor, features: Tensor | None, normals: Tensor | None = None
    ) -> Tensor:
        """Grouped local xyz (+ normals in the crop frame) (+ features): ``(B, 3 [+ 3] + C, S, H, K)``.

        ``normals`` (B, N, 3) are the points' unit normals in the frame of ``xyz``; they are
        required exactly when the crop was built with ``normals``.
        """
        c = self.cfg
        if (normals is not None) != self.normals:
            raise ValueError(f"this crop {'needs' if self.normals else 'takes no'} point normals")
        if normals is not None and normals.shape[:2] != xyz.shape[:2]:  # one normal per crop source point
            raise ValueError(f"normals {tuple(normals.shape)} do not match the points {tuple(xyz.shape)}")
        idx = po.cylinder_query(c.radius, c.hmin, list(c.hmax), c.nsample, xyz, centres, rot)  # (B, S, H, K)
        d = po.group_points(xyz.transpose(1, 2).contiguous(), idx) - centres.transpose(1, 2)[..., None, None]
        parts = [torch.einsum("bsij,bishk->bjshk", rot.to(d.dtype), d)]
        if normals is not None:
            n = po.group_points(normals.transpose(1, 2).contiguous(), idx)
            parts.append(torch.einsum("bsij,bishk->bjshk", rot.to(n.dtype), n))
        if features is not None:
            parts.append(po.group_points(features, idx))
        return parts[0] if len(parts) == 1 else torch.cat(parts, dim=1)

    def forward(
        self, centres: Tensor, rot: Tensor, xyz: Tensor, features: Tensor | None, normals: Tensor | None = None
    ) -> Tensor:
        g = self.group(centres, rot, xyz, features, normals)
        b, ch, s, h, k = g.shape
        x = self.mlp(g.reshape(b, ch, s * h, k))  # (B, C, S*H, K)
        if self.attention is None:
            return x.max(dim=3).values.reshape(b, -1, s, h)
        y = self.attention.forward_last(x.permute(0, 2, 3, 1).contiguous())  # (B, S*H, K, C)
        return y.max(dim=2).values.transpose(1, 2).reshape(b, -1, s, h)


class OperationNet(nn.Module):
    """Per (seed, cylinder) grasp parameters: pointwise ``C -> hidden... -> out`` (BN, ReLU between)."""

    def __init__(self, in_dim: int, hidden: Sequence[int], out_dim: int):
        super().__init__()
        self.net = shared_mlp([in_dim, *hidden, out_dim], last_act=False)

    def forward(self, x: Tensor) -> Tensor:
        """``(B, C, S, H)`` -> ``(B, out, S, H)``."""
        b, c, s, h = x.shape
        return self.net(x.reshape(b, c, s * h)).reshape(b, -1, s, h)


__all__ = ["ApproachNet", "CloudCrop", "LocalAttention", "OperationNet"]
