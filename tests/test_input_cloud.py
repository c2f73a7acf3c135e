"""The networks' input cut (fgc_sim.nets.input_cloud) and its config field."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from fgc_sim.nets.config import HEURISTIC_MIN_HEIGHT, NetConfig, make_config
from fgc_sim.nets.input_cloud import MIN_INPUT_POINTS, input_indices


def _tilted_camera() -> np.ndarray:
    """A camera 0.5 m above the table looking down at 40 degrees (camera-to-world)."""
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("xz", [180 - 40, 30], degrees=True).as_matrix()
    pose[:3, 3] = [0.1, -0.3, 0.5]
    return pose


def _scene(rng: np.random.Generator, n_table: int, n_object: int) -> np.ndarray:
    table = np.column_stack([rng.uniform(-0.2, 0.2, (n_table, 2)), np.zeros(n_table)])
    objects = rng.uniform([-0.05, -0.05, 0.01], [0.05, 0.05, 0.1], (n_object, 3))
    return np.concatenate([table, objects])


def _to_camera(world: np.ndarray, cam_to_world: np.ndarray) -> np.ndarray:
    inv = np.linalg.inv(cam_to_world)
    return (world @ inv[:3, :3].T + inv[:3, 3]).astype(np.float32)


def test_cut_keeps_only_points_above_the_table_in_the_world_frame():
    rng = np.random.default_rng(0)
    world = _scene(rng, 4000, 1000)
    cam = _tilted_camera()
    pick = input_indices(_to_camera(world, cam), cam, 500, HEURISTIC_MIN_HEIGHT, rng)
    assert pick is not None and len(pick) == 500
    assert np.all(world[pick, 2] > HEURISTIC_MIN_HEIGHT)
    assert len(np.unique(pick)) == 500  # 1000 candidates: no repeats needed


def test_no_cut_samples_the_whole_cloud_and_small_clouds_repeat_points():
    rng = np.random.default_rng(1)
    world = _scene(rng, 4000, 1000)
    cam = _tilted_camera()
    pick = input_indices(_to_camera(world, cam), cam, 2000, None, rng)
    assert (world[pick, 2] == 0).mean() > 0.6  # mostly table, as in the cloud
    few = input_indices(_to_camera(world, cam), cam, 3000, HEURISTIC_MIN_HEIGHT, rng)
    assert len(few) == 3000 and len(np.unique(few)) <= 1000


def test_too_few_points_above_the_table_give_none():
    rng = np.random.default_rng(2)
    world = _scene(rng, 4000, MIN_INPUT_POINTS - 1)
    cam = _tilted_camera()
    assert input_indices(_to_camera(world, cam), cam, 500, HEURISTIC_MIN_HEIGHT, rng) is None
    assert input_indices(_to_camera(world, cam), cam, 500, None, rng) is not None


def test_presets_keep_the_table_and_old_checkpoint_configs_load():
    for model in ("fgc", "baseline"):
        for preset in ("cpu", "paper"):
            assert make_config(model, preset).min_height is None  # GraspNet keeps the table
    cut = make_config("fgc", "cpu", min_height=HEURISTIC_MIN_HEIGHT)
    assert NetConfig.from_dict(cut.to_dict()).min_height == HEURISTIC_MIN_HEIGHT
    old = make_config("fgc", "cpu").to_dict()
    del old["min_height"]  # checkpoints written before the field existed
    assert NetConfig.from_dict(old).min_height is None


@pytest.mark.parametrize("seed", [0, 1])
def test_same_rng_same_input(seed: int):
    world = _scene(np.random.default_rng(3), 2000, 800)
    cam = _tilted_camera()
    cloud = _to_camera(world, cam)
    a = input_indices(cloud, cam, 300, HEURISTIC_MIN_HEIGHT, np.random.default_rng(seed))
    b = input_indices(cloud, cam, 300, HEURISTIC_MIN_HEIGHT, np.random.default_rng(seed))
    np.testing.assert_array_equal(a, b)


def test_non_finite_cut_is_rejected():
    with pytest.raises(ValueError, match="min_height"):
        make_config("fgc", "cpu", min_height=float("nan"))
