"""Scale variants of the shipped real scans: more real-geometry shapes to train on.

A variant stretches a scan along its own x, y and z axes by factors drawn once from
(object id, variant) seeds, log-uniform in ``[1 / MAX_STRETCH, MAX_STRETCH]`` per axis. Why
this is cheap and sound: a linear map keeps the committed CoACD parts convex, so a variant
needs no new decomposition, only its own grasp labels (computed from the stretched mesh like
any object's); its mass follows the real one at the same density (times the volume ratio).
Variants are for training only (``fgc-sim-dataset --scan-variants N``): the test splits
keep the real objects as scanned.
"""

from __future__ import annotations

import numpy as np

from fgc_sim.cache import content_hash

#: Bumped whenever the scale draw changes (variant meshes and so their labels change with it).
SCALED_VERSION = 1
#: Family name of the variants in object splits (``ycb-scaled/<index>``).
SCALED_REAL_FAMILY = "ycb-scaled"
#: Largest stretch or shrink per axis: 25 % keeps most scans within the RG2's 110 mm stroke
#: in at least one direction while changing aspect ratios visibly.
MAX_STRETCH = 1.25
#: ``index = variant * INDEX_STRIDE + object_id``: one integer per (scan, variant), as the
#: ``family/index`` specs of the datasets need; the shipped ids are below 1000.
INDEX_STRIDE = 1000


def variant_index(object_id: int, variant: int) -> int:
    """The spec index of variant ``variant`` (1, 2, ...) of real object ``object_id``."""
    if variant < 1:
        raise ValueError(f"scan variants are numbered from 1, got {variant}")
    if not 0 <= object_id < INDEX_STRIDE:
        raise ValueError(f"real object id {object_id} outside [0, {INDEX_STRIDE})")
    return variant * INDEX_STRIDE + object_id


def parse_variant_index(index: int) -> tuple[int, int]:
    """``(object_id, variant)`` of a spec index made by ``variant_index``."""
    variant, object_id = divmod(int(index), INDEX_STRIDE)
    if variant < 1:
        raise ValueError(f"{SCALED_REAL_FAMILY}/{index} is not a variant index (variant * {INDEX_STRIDE} + id)")
    return object_id, variant


def variant_scale(object_id: int, variant: int) -> np.ndarray:
    """Per-axis scale factors (3,) of a variant: same arguments, same factors, on any machine."""
    rng = np.random.default_rng(np.random.SeedSequence([SCALED_VERSION, int(object_id), int(variant)]))
    return np.exp(rng.uniform(-np.log(MAX_STRETCH), np.log(MAX_STRETCH), size=3))


def variant_key(base_key: str, scale: np.ndarray) -> str:
    """An asset key for the variant: the scan's key, the factors and this module's version."""
    return content_hash(base_key, np.asarray(scale, np.float64), f"scaled-v{SCALED_VERSION}")
