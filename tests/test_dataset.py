"""Simulator dataset shards: content, determinism, resumability."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fgc_sim.data.generate import DatasetConfig, generate_dataset, generate_scene, read_shard, split_object_ids

TINY = DatasetConfig(
    train_scenes=1,
    test_scenes=1,
    views_per_scene=2,
    objects_per_scene=(2, 2),
    points_per_view=4000,
    per_family_train=1,
    per_family_similar=1,
    per_family_novel=1,
    label_points=20,
)


def test_splits_follow_graspnet():
    ids = split_object_ids(TINY)
    assert ids["test_seen"] == ids["train"]
    assert not set(ids["test_similar"]) & set(ids["train"])
    assert {f for f, _ in ids["test_novel"]} == {"mug", "tool"}


def test_extra_training_objects_join_train_only():
    from dataclasses import replace

    plain, more = split_object_ids(TINY), split_object_ids(replace(TINY, extra_train_per_family=2))
    assert {k: more[k] for k in ("test_seen", "test_similar", "test_novel")} == {
        k: plain[k] for k in ("test_seen", "test_similar", "test_novel")
    }
    extra = set(more["train"]) - set(plain["train"])
    assert len(extra) == 14 and not extra & (set(more["test_similar"]) | set(more["test_novel"]))
    shard, same = (generate_scene(c, "test_similar", 0) for c in (TINY, replace(TINY, extra_train_per_family=2)))
    assert all(np.array_equal(shard[k], same[k]) for k in shard)  # the test shards do not change


def test_shard_contents_and_determinism(tmp_path: Path):
    paths = generate_dataset(tmp_path, TINY, splits=("train",), progress=False)
    shard = read_shard(Path(paths[0]))
    assert shard["points"].shape == (2, 4000, 3) and shard["point_object"].shape == (2, 4000)
    n_obj = len(shard["objects"])
    assert n_obj == 2 and shard["object_poses"].shape == (2, 4, 4)
    assert set(np.unique(shard["point_object"])) <= {-1, 0, 1}
    assert (shard["point_object"] >= 0).mean() > 0.03  # objects are visible
    depth = shard["points"][..., 2].astype(float)
    assert np.all(depth > 0.2) and np.all(depth < 1.2)  # camera frame: z forward, metres
    again = generate_scene(TINY, "train", 0)
    assert np.array_equal(again["points"], shard["points"])
    # resumable: existing shards are kept, not regenerated
    mtime = Path(paths[0]).stat().st_mtime_ns
    generate_dataset(tmp_path, TINY, splits=("train",), progress=False)
    assert Path(paths[0]).stat().st_mtime_ns == mtime


def test_config_mismatch_is_refused(tmp_path: Path):
    generate_dataset(tmp_path, TINY, splits=(), progress=False)
    with pytest.raises(ValueError, match="different configuration"):
        generate_dataset(tmp_path, DatasetConfig(train_scenes=9), splits=(), progress=False)


def test_a_dataset_json_without_a_newer_field_reads_at_its_default(tmp_path: Path):
    import json

    generate_dataset(tmp_path, TINY, splits=(), progress=False)
    meta = tmp_path / "dataset.json"
    stored = json.loads(meta.read_text())
    del stored["config"]["extra_train_per_family"]  # as written before the field existed
    meta.write_text(json.dumps(stored))
    generate_dataset(tmp_path, TINY, splits=(), progress=False)  # resumes: same configuration
    stored["config"]["no_such_field"] = 1
    meta.write_text(json.dumps(stored))
    with pytest.raises(ValueError, match="cannot read"):
        generate_dataset(tmp_path, TINY, splits=(), progress=False)


def test_a_blocked_view_is_redrawn_and_an_always_blocked_one_refused(monkeypatch):
    """A camera pose whose workspace crop is (nearly) empty -- the arm in front of the lens -- is drawn again."""
    import fgc_sim.envs.observation as observation

    real_crop = observation.workspace_crop
    calls = {"n": 0}

    def first_view_blocked(points, workspace):
        calls["n"] += 1
        mask = real_crop(points, workspace)
        return mask & False if calls["n"] == 1 else mask

    monkeypatch.setattr(observation, "workspace_crop", first_view_blocked)
    shard = generate_scene(TINY, "train", 0)
    assert calls["n"] == TINY.views_per_scene + 1  # one redraw
    assert (shard["point_object"] >= 0).mean() > 0.03
    monkeypatch.setattr(observation, "workspace_crop", lambda points, workspace: real_crop(points, workspace) & False)
    with pytest.raises(RuntimeError, match="scene train/0: 32 camera poses"):
        generate_scene(TINY, "train", 0)


def test_an_object_that_cannot_be_prepared_stops_the_dataset_naming_it(tmp_path: Path, monkeypatch):
    import fgc_sim.data.generate as generate

    def broken(spec: str, params: object) -> None:
        raise ValueError("CoACD failed")

    monkeypatch.setattr(generate, "load_labelled_object", broken)
    with pytest.raises(RuntimeError, match=r"object \S+/0: .*CoACD failed"):
        generate_dataset(tmp_path, TINY, splits=("train",), progress=False)
    assert not (tmp_path / "train").exists()  # no scene was rendered
