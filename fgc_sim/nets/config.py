"""Network configurations: one dataclass for every size and variant, serialisable to a dict.

Two size presets share all code; only the numbers differ:

- ``paper``: FGC-GraspNet / GraspNet-1Billion as published (20,000 input points, PointNet++
  SSG with SA 2048/1024/512/256 points, 1024 seeds with 256-d features);
- ``cpu``: a narrow version for CPU training and inference in the simulator (5,000 points,
  SA 512/256/128/64, 256 seeds with 128-d features).

Three model variants (``model`` / ``depth_classification``):

- ``fgc`` + ``depth_classification=True``: FGC-GraspNet. One cylinder (r 0.05, hmin -0.02,
  hmax 0.02) around each seed on the SA1 points and features, local attention, max-pool,
  then the RD-head (48 scores + 12 angle logits + 4 widths + 4 depth logits).
- ``fgc`` + ``depth_classification=False``: the paper's "Ours (no depth)" ablation. The same
  SA1 crop and attention but four stacked cylinders (hmax 0.01..0.04); each depth's
  cylinder gets its own 12 scores, 12 angle logits and 12 widths (the depth is the
  cylinder's), like the baseline.
- ``baseline``: GraspNet-1Billion's baseline (Fang et al.): four stacked cylinders (K 64)
  on the raw input cloud (xyz only), a shared MLP, no attention, per-depth heads.

``NetConfig.to_dict()`` goes into checkpoints; ``NetConfig.from_dict`` rebuilds it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import asdict, dataclass, field
from typing import Any

MODELS = ("fgc", "baseline")
PRESETS = ("paper", "cpu")
#: GraspNet's depth classes (m): the fingertips reach this far past the grasp centre.
DEFAULT_DEPTHS = (0.01, 0.02, 0.03, 0.04)
#: The table cut ``fgc-sim-train --min-height`` suggests (m): the antipodal heuristic's, 4 mm.
HEURISTIC_MIN_HEIGHT = 0.004


@dataclass(frozen=True)
class SAConfig:
    """One PointNet++ set-abstraction level (single-scale grouping)."""

    npoint: int
    radius: float
    nsample: int
    #: Output widths of the shared MLP; its input is the previous features + 3 (xyz).
    mlp: tuple[int, ...]


@dataclass(frozen=True)
class CropConfig:
    """Grouping around each seed along its approach axis (GraspNet's ``CloudCrop``)."""

    #: ``"sa1"``: SA1 points with their features (FGC); ``"input"``: raw xyz cloud (baseline).
    source: str = "sa1"
    radius: float = 0.05
    hmin: float = -0.02
    #: One height: a single cylinder (depth is classified). Several: stacked cylinders,
    #: one per depth class (depth comes from the cylinder).
    hmax: tuple[float, ...] = (0.02,)
    nsample: int = 32
    #: Shared-MLP output widths on [local xyz (3) + source features].
    mlp: tuple[int, ...] = (256,)
    #: PCT-style offset attention over the K grouped points (FGC's ``Local_attention``).
    attention: bool = True
    #: Width of the shared query/key projection.
    attention_dim: int = 64
    #: Also divide the attention map by its column sums (PCT). FGC's code re-normalises
    #: the softmax axis instead, which does nothing, so the default is False.
    attention_pct_norm: bool = False


@dataclass(frozen=True)
class NetConfig:
    """Everything that defines a network; ``build_model(cfg)`` makes it."""

    model: str = "fgc"
    preset: str = "paper"
    #: Points fed to the network per cloud (the dataset samples / duplicates to this).
    num_points: int = 20000
    #: Input points at or below this height above the table top (m) are dropped before
    #: the subsample (``fgc_sim.nets.input_cloud``); None keeps the table (GraspNet, both
    #: presets). Measured with the ``cpu`` preset: no AP gain, lower success (docs/experiments/table-cut.md).
    min_height: float | None = None
    #: Extra per-point input channels beyond xyz (0: xyz only, as in both papers).
    input_feature_dim: int = 0
    #: Give every input point the cloud's estimated unit surface normal (the least principal
    #: axis of its nearest input points, turned towards the camera; ``fgc_sim.nets.input_cloud``):
    #: three input channels after xyz for the backbone, and in the crop each grouped point's
    #: normal rotated into the crop frame beside its offset. Why: whether two fingers hold is
    #: decided by the surface's orientation where they close (the antipodal heuristic reads it
    #: from the cloud directly), while the crop holds only 16-32 SA1 points, too few to recover
    #: it on a shape the network has not seen. Off in both papers (xyz only) and in checkpoints
    #: written before this field.
    input_normals: bool = False
    sa: tuple[SAConfig, ...] = (
        SAConfig(2048, 0.04, 64, (64, 64, 128)),
        SAConfig(1024, 0.1, 32, (128, 128, 256)),
        SAConfig(512, 0.2, 16, (128, 128, 256)),
        SAConfig(256, 0.3, 16, (128, 128, 256)),
    )
    #: Feature-propagation MLPs: FP1 (SA4 into SA3), FP2 (into SA2, whose points are the seeds).
    fp_mlps: tuple[tuple[int, ...], ...] = ((256, 256), (256, 256))
    #: Also feed each seed's own SA1 feature into FP2 (a skip connection one level finer
    #: than PointNet++'s). Why: SA2 max-pools 16-32 neighbours from a 10 cm ball, which
    #: washes out the seed's local surface orientation that decides its approach view
    #: (docs/experiments/seed-sa1-skip.md). Off in both papers.
    seed_sa1_skip: bool = False
    #: Divide grouped xyz offsets by the ball radius (votenet's ``normalize_xyz``).
    normalize_xyz: bool = True
    num_view: int = 300
    num_angle: int = 12
    depths: tuple[float, ...] = DEFAULT_DEPTHS
    #: Hidden width of the approach head's first layer (None: the seed feature width).
    approach_hidden: int | None = None
    crop: CropConfig = field(default_factory=CropConfig)
    #: Hidden widths of the operation (RD) head.
    operation_mlp: tuple[int, ...] = (128, 128)
    #: True: classify the depth from one cylinder (FGC). False: one cylinder per depth.
    depth_classification: bool = True
    #: Also regress, per (angle, depth) cell, where the grasp centre lies along the cell's
    #: closing axis relative to the seed (``grasp_offset``, metres). Why: a label grasp is only
    #: valid where its centre sits in the middle of what the fingers close on (a finger must
    #: not start inside the object), while seeds lie anywhere on the surface; a seed's grasp
    #: then has to slide along its closing axis to the middle. Off in both papers (their
    #: grasps stand at the seed), and in checkpoints written before this field.
    centre_offset: bool = False

    def __post_init__(self) -> None:
        if self.model not in MODELS:
            raise ValueError(f"model must be one of {MODELS}, got {self.model!r}")
        if len(self.sa) != 4 or len(self.fp_mlps) != 2:
            raise ValueError("the backbone has exactly 4 SA and 2 FP levels")
        if any(self.sa[i + 1].npoint > self.sa[i].npoint for i in range(3)):
            raise ValueError("SA point counts must not increase")
        if self.sa[0].npoint > self.num_points:
            raise ValueError(f"SA1 samples {self.sa[0].npoint} points from a {self.num_points}-point cloud")
        if self.min_height is not None and not math.isfinite(self.min_height):
            raise ValueError(f"min_height must be a finite height in metres or None, got {self.min_height!r}")
        if self.crop.source not in ("sa1", "input"):
            raise ValueError(f"crop.source must be 'sa1' or 'input', got {self.crop.source!r}")
        if self.depth_classification and len(self.crop.hmax) != 1:
            raise ValueError("depth classification uses one cylinder: crop.hmax must have one value")
        if not self.depth_classification and len(self.crop.hmax) != self.num_depth:
            raise ValueError(f"per-depth cylinders need {self.num_depth} crop.hmax values, got {self.crop.hmax}")
        if self.model == "baseline" and self.depth_classification:
            raise ValueError("the GraspNet baseline has no depth classification")

    @property
    def point_channels(self) -> int:
        """Channels of each input point: xyz, the normal when ``input_normals``, the extra features."""
        return 3 + 3 * self.input_normals + self.input_feature_dim

    @property
    def num_depth(self) -> int:
        return len(self.depths)

    @property
    def num_seed(self) -> int:
        return self.sa[1].npoint

    @property
    def seed_feature_dim(self) -> int:
        return self.fp_mlps[-1][-1]

    @property
    def name(self) -> str:
        if self.model == "baseline":
            return f"graspnet_baseline-{self.preset}"
        return f"fgc_graspnet{'' if self.depth_classification else '_nodepth'}-{self.preset}"

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict[str, Any]) -> NetConfig:
        d = dict(d)
        d["sa"] = tuple(SAConfig(**{**s, "mlp": tuple(s["mlp"])}) for s in d["sa"])
        d["fp_mlps"] = tuple(tuple(m) for m in d["fp_mlps"])
        d["depths"] = tuple(d["depths"])
        d["operation_mlp"] = tuple(d["operation_mlp"])
        c = dict(d["crop"])
        c["hmax"], c["mlp"] = tuple(c["hmax"]), tuple(c["mlp"])
        d["crop"] = CropConfig(**c)
        return NetConfig(**d)

    def replace(self, **changes: Any) -> NetConfig:
        return dataclasses.replace(self, **changes)


def _crop_for(model: str, preset: str, depth_classification: bool) -> CropConfig:
    stacked = DEFAULT_DEPTHS
    if model == "baseline":
        if preset == "paper":
            return CropConfig(source="input", hmax=stacked, nsample=64, mlp=(64, 128, 256), attention=False)
        return CropConfig(source="input", hmax=stacked, nsample=32, mlp=(32, 64, 128), attention=False)
    hmax = (0.02,) if depth_classification else stacked
    if preset == "paper":
        return CropConfig(source="sa1", hmax=hmax, nsample=32, mlp=(256,), attention=True, attention_dim=64)
    return CropConfig(source="sa1", hmax=hmax, nsample=16, mlp=(128,), attention=True, attention_dim=32)


def make_config(
    model: str = "fgc", preset: str = "paper", depth_classification: bool | None = None, **overrides: Any
) -> NetConfig:
    """A preset configuration; ``overrides`` replace top-level fields (e.g. ``num_points``).

    ``depth_classification`` defaults to True for ``fgc`` and is always False for the
    baseline.
    """
    if preset not in PRESETS:
        raise ValueError(f"preset must be one of {PRESETS}, got {preset!r}")
    if model not in MODELS:
        raise ValueError(f"model must be one of {MODELS}, got {model!r}")
    if depth_classification is None:
        depth_classification = model == "fgc"
    crop = _crop_for(model, preset, depth_classification)
    if preset == "paper":
        cfg = NetConfig(model=model, preset=preset, crop=crop, depth_classification=depth_classification)
    else:
        cfg = NetConfig(
            model=model,
            preset=preset,
            num_points=5000,
            sa=(
                SAConfig(512, 0.04, 32, (32, 32, 64)),
                SAConfig(256, 0.1, 16, (64, 64, 128)),
                SAConfig(128, 0.2, 16, (64, 64, 128)),
                SAConfig(64, 0.3, 16, (64, 64, 128)),
            ),
            fp_mlps=((128, 128), (128, 128)),
            crop=crop,
            operation_mlp=(64, 64),
            depth_classification=depth_classification,
        )
    if "crop" in overrides and isinstance(overrides["crop"], dict):
        overrides["crop"] = dataclasses.replace(cfg.crop, **overrides["crop"])
    return dataclasses.replace(cfg, **overrides) if overrides else cfg


__all__ = ["CropConfig", "DEFAULT_DEPTHS", "MODELS", "NetConfig", "PRESETS", "SAConfig", "make_config"]
