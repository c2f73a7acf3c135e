"""Scenes: every stand-in settles on the table; clutter drops are seeded and reproducible."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from fgc_sim.sim.objects import STANDINS, load_object
from fgc_sim.sim.scene import Scene
from fgc_sim.sim.scene_config import available_scenes, load_scene_config

MAX_PENETRATION = 0.002


def _assert_settled_on_table(scene: Scene) -> None:
    ws = scene.config.workspace
    for obj in scene.active_objects():
        pos = scene.data.xpos[obj.body_id]
        assert ws.contains_xy(pos, margin=0.05), f"{obj.asset.label} left the workspace: {pos}"
        # lowest point of the object's collision parts stays at (or just below) the table top
        rot = scene.data.xmat[obj.body_id].reshape(3, 3)
        lowest = min(float((v @ rot.T + pos)[:, 2].min()) for v in obj.asset.parts.vertices)
        assert lowest > -MAX_PENETRATION, f"{obj.asset.label} sank {lowest * 1000:.2f} mm into the table"
        assert scene.object_speed(obj) < 0.02, f"{obj.asset.label} still moving"
    assert scene.max_penetration() < MAX_PENETRATION
    assert scene.warnings() == {}


def test_scene_definitions_load():
    names = available_scenes()
    assert {"single", "clutter-1", "clutter-2", "clutter-3", "clutter-4"} <= set(names)
    cfg = load_scene_config("clutter-2")
    assert cfg.object_ids == (30, 42, 53, 59, 61) and cfg.protocol["rounds"] == 5
    assert cfg.camera.intrinsics[0, 0] == 615.0


def test_bad_scene_definitions(tmp_path: Path):
    with pytest.raises(FileNotFoundError, match="available"):
        load_scene_config("no-such-scene")
    bad = tmp_path / "bad.toml"
    bad.write_text("objects = [1, 2\n")
    with pytest.raises(ValueError, match="bad.toml"):
        load_scene_config(bad)
    wrong = tmp_path / "wrong.toml"
    wrong.write_text('objects = ["x"]\n')
    with pytest.raises(ValueError, match="GraspNet ids"):
        load_scene_config(wrong)


@pytest.mark.parametrize("object_id", sorted(STANDINS))
def test_each_standin_settles_without_sinking_or_flying(object_id: int):
    scene = Scene(load_scene_config("single"), [load_object(object_id, standins=True)])
    scene.drop_objects(np.random.default_rng(object_id))
    _assert_settled_on_table(scene)


@pytest.mark.parametrize("name", ["clutter-1", "clutter-2", "clutter-3", "clutter-4"])
def test_clutter_scene_settles(name: str):
    cfg = load_scene_config(name)
    scene = Scene(cfg, [load_object(i) for i in cfg.object_ids])
    scene.drop_objects(np.random.default_rng(0))
    _assert_settled_on_table(scene)
    assert len(scene.active_objects()) >= 4  # at most one may be taken out after repeated roll-offs


def test_same_seed_same_scene_different_seed_different_scene():
    cfg = load_scene_config("clutter-1")
    assets = [load_object(i) for i in cfg.object_ids]

    def settled(seed: int) -> np.ndarray:
        scene = Scene(cfg, assets)
        scene.drop_objects(np.random.default_rng(seed))
        return scene.data.qpos.copy()

    a, b, c = settled(3), settled(3), settled(4)
    assert a.tobytes() == b.tobytes()
    assert not np.allclose(a, c)


def test_redrop_reuses_the_compiled_model():
    cfg = load_scene_config("single")
    scene = Scene(cfg, [load_object(57)])
    model = scene.model
    rng = np.random.default_rng(1)
    first = scene.data.xpos[scene.objects[0].body_id].copy()
    scene.drop_objects(rng)
    p1 = scene.data.xpos[scene.objects[0].body_id].copy()
    scene.drop_objects(rng)
    p2 = scene.data.xpos[scene.objects[0].body_id].copy()
    assert scene.model is model and not np.allclose(p1, p2) and not np.allclose(first, p1)


def test_parked_objects_leave_play():
    cfg = load_scene_config("clutter-1")
    scene = Scene(cfg, [load_object(i) for i in cfg.object_ids])
    scene.drop_objects(np.random.default_rng(0))
    scene.park_object(scene.objects[0])
    assert scene.objects[0] not in scene.active_objects() and len(scene.active_objects()) == 4


@pytest.mark.slow
@pytest.mark.parametrize("folder", ["004_sugar_box", "006_mustard_bottle", "025_mug"])
def test_ycb_scans_settle_on_the_table(ycb_sample: Path, folder: str):
    """Real, non-watertight scans: decomposed by CoACD (minutes cold), then dropped like a stand-in."""
    scene = Scene(load_scene_config("single"), [load_object(ycb_sample / folder)])
    scene.drop_objects(np.random.default_rng(0))
    _assert_settled_on_table(scene)


def test_an_object_that_keeps_rolling_away_is_set_down_in_a_stable_pose(monkeypatch):
    """The cup scan (23) drops on its side and rolls off in most drops; the stable-pose set-down keeps it."""
    from fgc_sim.sim import scene as scene_module

    asset = load_object(23)  # d_cups, a shipped scan
    poses, probs = scene_module.stable_rest_poses(asset)
    assert probs.sum() == pytest.approx(1.0) and np.all(probs >= 0)
    lowest = [float((asset.mesh.vertices @ T[:3, :3].T + T[:3, 3])[:, 2].min()) for T in poses]
    assert np.allclose(lowest, 0.0, atol=1e-6), "every rest pose puts the mesh on z = 0"
    scene = Scene(load_scene_config("single"), [asset])
    (obj,) = scene.objects
    rolled = iter([True] * 6)  # the six random drops "roll away"; the set-downs are judged for real
    real_kept = scene._kept_in_workspace
    monkeypatch.setattr(scene, "_kept_in_workspace", lambda o: not next(rolled, False) and real_kept(o))
    scene.drop_objects(np.random.default_rng(1))
    assert scene.active_objects() == [obj], "set down at rest, the object stays in play"
    _assert_settled_on_table(scene)


def test_a_scan_that_comes_to_rest_wedged_in_the_table_is_dropped_again():
    """The Windex scan's origin lies 28 cm from its far end: at this attempt's seed its first drop
    started partly inside the table and came to rest 14 mm deep in it; it is dropped again."""
    import gymnasium as gym

    import fgc_sim  # noqa: F401  (registers the environments)

    env = gym.make("FGCGrasp-Single-v0", disable_env_checker=True)
    try:
        env.reset(seed=4039813267, options={"object_id": 104})  # real single set, windex, attempt 1
        scene = env.unwrapped.scene
        _assert_settled_on_table(scene)
    finally:
        env.close()
