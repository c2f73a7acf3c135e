"""Procedural training families: deterministic, watertight, graspable, with held-out families."""

from __future__ import annotations

import numpy as np
import pytest

from fgc_sim.sim.objects import load_family_object
from fgc_sim.sim.objects.decompose import DecompositionParams
from fgc_sim.sim.objects.families import FAMILIES, HELD_OUT_FAMILIES, TRAIN_FAMILIES, family_object, split_objects
from fgc_sim.sim.scene import Scene
from fgc_sim.sim.scene_config import load_scene_config


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_family_objects_are_deterministic_watertight_and_graspable(family: str):
    for index in range(3):
        a, b = family_object(family, index), family_object(family, index)
        assert np.array_equal(a.mesh.vertices, b.mesh.vertices)
        assert a.mesh.is_watertight and a.mass > 0
        assert a.mesh.extents.min() <= 0.105 and a.mesh.extents.max() <= 0.22
    assert not np.array_equal(family_object(family, 0).mesh.vertices, family_object(family, 1).mesh.vertices)


def test_split_keeps_held_out_families_out_of_training():
    split = split_objects(3, 1, 2)
    train_families = {f for f, _ in split["train"]}
    assert train_families == set(TRAIN_FAMILIES) and not train_families & set(HELD_OUT_FAMILIES)
    assert {f for f, _ in split["novel"]} == set(HELD_OUT_FAMILIES)
    assert not set(split["train"]) & set(split["similar"])


def test_extra_training_objects_leave_the_other_lists_unchanged():
    plain, more = split_objects(3, 1, 2), split_objects(3, 1, 2, extra_train=2)
    assert {k: more[k] for k in ("train", "similar", "novel")} == {k: plain[k] for k in ("train", "similar", "novel")}
    assert plain["extra_train"] == [] and len(more["extra_train"]) == 2 * len(TRAIN_FAMILIES)
    taken = set(more["train"]) | set(more["similar"]) | set(more["novel"])
    assert not set(more["extra_train"]) & taken and {i for _, i in more["extra_train"]} == {4, 5}


def test_bad_family_requests():
    with pytest.raises(KeyError, match="unknown object family"):
        family_object("spaceship", 0)
    with pytest.raises(ValueError, match=">= 0"):
        family_object("box", -1)


@pytest.mark.slow  # tens of seconds; run with -m slow
def test_family_objects_settle_in_a_scene():
    cheap = DecompositionParams(threshold=0.1, max_convex_hull=8, mcts_iterations=40)
    assets = [load_family_object(f, 0, params=cheap) for f in ("box", "mug", "animal")]
    scene = Scene(load_scene_config("clutter-1"), assets)
    scene.drop_objects(np.random.default_rng(0))
    assert scene.max_penetration() < 0.002 and scene.warnings() == {}
