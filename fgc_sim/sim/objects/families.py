"""Procedural training objects in shape families, with held-out families for "novel" tests.

GraspNet-1Billion tests on seen objects, similar objects and novel objects. We mirror that
with families: an object is ``(family, index)``, its shape parameters drawn from a
generator seeded by ``(FAMILY_VERSION, family, index)`` so it never depends on what else
was generated. Training uses the ``TRAIN_FAMILIES``; "similar" objects are new indices of
those families; "novel" objects come from ``HELD_OUT_FAMILIES``, never seen in training.
Every shape fits the RG2's 110 mm stroke along at least one axis.

``split_objects(..., real=True)`` adds the shipped YCB scans as family ``REAL_FAMILY``
(``("ycb", object_id)``) to the same three splits, by ``fgc_sim.sim.objects.real.real_splits``:
held-out categories (thin-walled containers, flat tools: the real counterparts of the
held-out "mug" and "tool" families) are novel, a third of every other category similar,
the rest train.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import trimesh

from fgc_sim.sim.objects import shapes as S

FAMILY_VERSION = 1


@dataclass(frozen=True)
class FamilyObject:
    family: str
    index: int
    name: str
    mesh: trimesh.Trimesh
    mass: float


def _box(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    ext = np.array([r.uniform(0.04, 0.16), r.uniform(0.03, 0.08), r.uniform(0.02, 0.09)])
    return S.superellipsoid(ext / 2, exponent=r.uniform(0.08, 0.25)), r.uniform(250, 700)


def _can(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    radius, height = r.uniform(0.02, 0.045), r.uniform(0.05, 0.14)
    return S.bottle(radius, height, 0.004, radius * 0.9, 0.002, base_round=0.004), r.uniform(300, 900)


def _bottle(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    radius = r.uniform(0.022, 0.04)
    height = r.uniform(0.11, 0.19)
    neck = r.uniform(0.008, 0.5 * radius)
    return S.bottle(
        radius,
        height,
        r.uniform(0.01, 0.035),
        neck,
        r.uniform(0.008, 0.02),
        cap_radius=neck * r.uniform(1.0, 1.5),
        cap_height=r.uniform(0.01, 0.025),
    ), r.uniform(300, 700)


def _fruit(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    half = np.array([r.uniform(0.02, 0.045), r.uniform(0.02, 0.045), r.uniform(0.02, 0.045)])
    return S.superellipsoid(half, exponent=r.uniform(0.8, 1.1), subdivisions=3), r.uniform(500, 1000)


def _tube(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    length, width = r.uniform(0.1, 0.19), r.uniform(0.035, 0.06)
    n = 16
    t = np.linspace(0.0, 1.0, n)
    path = np.stack([(t - 0.5) * length, np.zeros(n), np.zeros(n)], axis=1)
    half_w = width / 2 * (0.7 + 0.3 * np.clip(t * 2, 0, 1))
    half_h = np.maximum(width / 2 * (0.7 - 0.55 * t), 0.003)
    return S.swept_tube(path, half_w, half_h, sections=24), r.uniform(600, 1000)


def _banana(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    arc = r.uniform(0.12, 0.2)
    path = S.arc_path(radius=r.uniform(0.1, 0.25), arc_length=arc, samples=20)
    t = np.linspace(-1, 1, len(path))
    radius = r.uniform(0.012, 0.02) * np.sqrt(np.clip(1 - t**6, 0.05, 1))
    return S.swept_tube(path, radius, radius, sections=20), r.uniform(400, 900)


def _animal(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    body = (r.uniform(0.03, 0.055), r.uniform(0.015, 0.025), r.uniform(0.015, 0.026))
    leg = r.uniform(0.02, 0.06)
    return S.quadruped(
        body,
        leg,
        r.uniform(0.005, 0.01),
        (r.uniform(0.0, 0.03), r.uniform(0.01, 0.07)),
        r.uniform(0.007, 0.014),
        (r.uniform(0.01, 0.018),) * 3,
        tail_length=r.uniform(0, 0.03),
    ), r.uniform(300, 600)


def _mug(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    """Held out: a cup with a handle (a concavity and a thin loop none of the train families has)."""
    radius, height, wall = r.uniform(0.03, 0.045), r.uniform(0.07, 0.11), r.uniform(0.004, 0.007)
    prof = [(0, 0), (radius, 0), (radius, height), (radius - wall, height), (radius - wall, wall), (0, wall)]
    cup = S.revolve(prof)
    handle_path = np.array(
        [
            [radius - 0.003, 0, height * 0.8],
            [radius + 0.02, 0, height * 0.75],
            [radius + 0.025, 0, height * 0.5],
            [radius + 0.02, 0, height * 0.25],
            [radius - 0.003, 0, height * 0.2],
        ]
    )
    handle = S.swept_tube(handle_path, np.full(5, 0.005), sections=12)
    return S.union([cup, handle]), r.uniform(500, 900)


def _tool(r: np.random.Generator) -> tuple[trimesh.Trimesh, float]:
    """Held out: a handle with a head (hammer / spatula / screwdriver-like), long and thin."""
    length = r.uniform(0.12, 0.2)
    handle = S.rotated(
        S.superellipsoid((length / 2, r.uniform(0.008, 0.014), r.uniform(0.008, 0.014)), 0.6), (0, 0, 1), 0.0
    )
    head = S.translated(
        S.box((r.uniform(0.015, 0.03), r.uniform(0.03, 0.07), r.uniform(0.01, 0.03))), (length / 2, 0, 0)
    )
    return S.union([handle, head]), r.uniform(400, 900)


FAMILIES: dict[str, Callable[[np.random.Generator], tuple[trimesh.Trimesh, float]]] = {
    "box": _box,
    "can": _can,
    "bottle": _bottle,
    "fruit": _fruit,
    "tube": _tube,
    "banana": _banana,
    "animal": _animal,
    "mug": _mug,
    "tool": _tool,
}
HELD_OUT_FAMILIES: tuple[str, ...] = ("mug", "tool")
TRAIN_FAMILIES: tuple[str, ...] = tuple(f for f in FAMILIES if f not in HELD_OUT_FAMILIES)
#: Family name of the shipped real scans in object splits; the index is the object id.
REAL_FAMILY = "ycb"


def family_object(family: str, index: int) -> FamilyObject:
    """Object ``index`` of ``family``: same arguments, same mesh, on any machine."""
    if family not in FAMILIES:
        raise KeyError(f"unknown object family {family!r}; families are {', '.join(FAMILIES)}")
    if index < 0:
        raise ValueError(f"object index must be >= 0, got {index}")
    key = [FAMILY_VERSION, list(FAMILIES).index(family), index]
    rng = np.random.default_rng(np.random.SeedSequence(key))
    mesh, density = FAMILIES[family](rng)
    mesh.apply_translation(-mesh.bounds.mean(axis=0))
    if not mesh.is_watertight:
        raise RuntimeError(f"family object {family}/{index} is not watertight: recipe bug")
    return FamilyObject(family, index, f"{family}_{index:03d}", mesh, float(density * mesh.volume))


def split_objects(
    per_family_train: int,
    per_family_similar: int,
    per_family_novel: int,
    real: bool = False,
    extra_train: int = 0,
    scan_variants: int = 0,
) -> dict[str, list[tuple[str, int]]]:
    """GraspNet-style object split: train (also "seen" at test time), similar, novel.

    ``real``: add the shipped YCB scans, ``(REAL_FAMILY, object_id)``, after the procedural ones.
    ``extra_train``: ``"extra_train"`` lists that many more objects per training family, from the
    indices after the similar ones, to train on without changing the other three lists.
    ``scan_variants`` (with ``real``): ``"extra_train"`` also lists that many scale variants of
    each training scan (``fgc_sim.sim.objects.scaled``), after the procedural extras.
    """
    first_extra = per_family_train + per_family_similar
    out = {
        "train": [(f, i) for f in TRAIN_FAMILIES for i in range(per_family_train)],
        "similar": [(f, per_family_train + i) for f in TRAIN_FAMILIES for i in range(per_family_similar)],
        "novel": [(f, i) for f in HELD_OUT_FAMILIES for i in range(per_family_novel)],
        "extra_train": [(f, first_extra + i) for f in TRAIN_FAMILIES for i in range(extra_train)],
    }
    if real:
        from fgc_sim.sim.objects.real import real_splits
        from fgc_sim.sim.objects.scaled import SCALED_REAL_FAMILY, variant_index

        splits = real_splits()
        for split, ids in splits.items():
            out[split] += [(REAL_FAMILY, i) for i in ids]
        out["extra_train"] += [
            (SCALED_REAL_FAMILY, variant_index(i, k)) for i in splits["train"] for k in range(1, scan_variants + 1)
        ]
    elif scan_variants:
        raise ValueError("scan variants need the real objects (real=True)")
    return out
