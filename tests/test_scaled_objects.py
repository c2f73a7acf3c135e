"""Scale variants of the shipped scans: indices, draws, the stretched asset, and where they join the splits."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from fgc_sim.data.generate import DatasetConfig
from fgc_sim.sim.objects import load_family_object
from fgc_sim.sim.objects.asset import load_real_object
from fgc_sim.sim.objects.families import REAL_FAMILY, split_objects
from fgc_sim.sim.objects.real import real_splits
from fgc_sim.sim.objects.scaled import (
    MAX_STRETCH,
    SCALED_REAL_FAMILY,
    parse_variant_index,
    variant_index,
    variant_scale,
)


def test_variant_indices_round_trip_and_bad_ones_are_refused():
    assert parse_variant_index(variant_index(116, 3)) == (116, 3)
    with pytest.raises(ValueError, match="numbered from 1"):
        variant_index(116, 0)
    with pytest.raises(ValueError, match="outside"):
        variant_index(1000, 1)
    with pytest.raises(ValueError, match="not a variant index"):
        parse_variant_index(116)


def test_variant_scales_are_seeded_bounded_and_differ_between_variants():
    first = variant_scale(5, 1)
    assert np.array_equal(first, variant_scale(5, 1))
    assert not np.allclose(first, variant_scale(5, 2)) and not np.allclose(first, variant_scale(12, 1))
    draws = np.stack([variant_scale(i, k) for i in range(20) for k in range(1, 4)])
    assert draws.min() >= 1 / MAX_STRETCH and draws.max() <= MAX_STRETCH
    assert draws.min() < 0.85 and draws.max() > 1.15  # the range is used, not a near-identity


def test_a_variant_is_its_scan_stretched_with_convex_parts_and_the_same_density():
    base = load_real_object(5)
    variant = load_family_object(SCALED_REAL_FAMILY, variant_index(5, 2))
    scale = variant_scale(5, 2)
    assert np.allclose(variant.mesh.vertices, base.mesh.vertices * scale)
    assert len(variant.parts) == len(base.parts)
    for part in variant.parts.meshes():  # a linear map keeps each part convex: it equals its hull
        assert np.isclose(part.volume, trimesh.convex.convex_hull(part.vertices).volume, rtol=1e-6)
    assert np.isclose(variant.mass, base.mass * np.prod(scale))
    assert np.allclose(variant.center_of_mass, base.center_of_mass * scale)
    assert variant.key not in (base.key, load_family_object(SCALED_REAL_FAMILY, variant_index(5, 1)).key)
    assert variant.origin == "real-scaled" and variant.name == "banana_x2" and "volume ratio" in variant.mass_source


def test_scan_variants_join_extra_train_only_and_need_the_real_objects():
    plain, more = split_objects(2, 1, 1, real=True), split_objects(2, 1, 1, real=True, scan_variants=2)
    assert {k: more[k] for k in ("train", "similar", "novel")} == {k: plain[k] for k in ("train", "similar", "novel")}
    train_scans = real_splits()["train"]
    assert more["extra_train"] == [(SCALED_REAL_FAMILY, variant_index(i, k)) for i in train_scans for k in (1, 2)]
    assert all(f == REAL_FAMILY for f, _ in plain["train"] if f.startswith("ycb"))
    with pytest.raises(ValueError, match="real objects"):
        split_objects(2, 1, 1, scan_variants=1)
    with pytest.raises(ValueError, match="real_objects"):  # before generate_dataset writes anything
        DatasetConfig(scan_variants=1)
    assert DatasetConfig(scan_variants=1, real_objects=True).scan_variants == 1
