"""The GraspNet-1Billion baseline network (Fang et al., CVPR 2020), without its tolerance head.

Same backbone and approach head as FGC-GraspNet. Its crop groups four stacked cylinders
(r 0.05, hmin -0.02, hmax 0.01/0.02/0.03/0.04, K 64) around each seed on the raw input
cloud (xyz only, rotated into the approach frame), runs one shared MLP 3 -> 64 -> 128 ->
256 and max-pools, without attention. ``OperationNet`` then predicts, per cylinder (=
depth), 12 scores, 12 angle logits and 12 widths; there is no depth classification: the
decoded depth is the cylinder whose best-angle score is highest.

The baseline's tolerance head (``ToleranceNet``) is left out: it needs GraspNet's
tolerance labels, which the hybrid-metric labels do not have.
"""

from __future__ import annotations

from fgc_sim.nets.config import NetConfig, make_config
from fgc_sim.nets.model import GraspNetwork


class GraspNetBaseline(GraspNetwork):
    """``GraspNetBaseline(preset="paper"|"cpu")`` or ``GraspNetBaseline(cfg)``."""

    def __init__(self, cfg: NetConfig | None = None, preset: str = "paper", **overrides):
        if cfg is None:
            cfg = make_config("baseline", preset, **overrides)
        elif overrides:
            cfg = cfg.replace(**overrides)
        if cfg.model != "baseline":
            raise ValueError(f"GraspNetBaseline needs model='baseline', got {cfg.model!r}")
        super().__init__(cfg)


__all__ = ["GraspNetBaseline"]
