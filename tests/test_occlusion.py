"""The unseen space behind the cloud (fgc_sim.policies.occlusion) in the collision check."""

from __future__ import annotations

import numpy as np
import pytest

from fgc_sim.grasp.grasp_row import make_row, transform_rows
from fgc_sim.nets.decode import DecodeConfig, collision_mask
from fgc_sim.policies.occlusion import shadow_points

#: A camera 10 cm above the table looking along world +x (image x = world -y, image down = world -z).
CAM_TO_WORLD = np.eye(4)
CAM_TO_WORLD[:3, :3] = np.column_stack([[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]])
CAM_TO_WORLD[:3, 3] = [0.0, 0.0, 0.10]
WORLD_TO_CAM = np.linalg.inv(CAM_TO_WORLD)
STEP = 0.003


def to_camera(world: np.ndarray) -> np.ndarray:
    return (world @ WORLD_TO_CAM[:3, :3].T + WORLD_TO_CAM[:3, 3]).astype(np.float32)


def front_face() -> np.ndarray:
    """World points of a box face towards the camera: x = 0.5, 6 cm wide, 2-10 cm high (its body unseen)."""
    y, z = np.meshgrid(np.arange(-0.03, 0.0301, 0.002), np.arange(0.02, 0.1001, 0.002))
    return np.column_stack([np.full(y.size, 0.5), y.ravel(), z.ravel()])


def test_shadow_points_lie_on_the_camera_rays_behind_the_cloud_up_to_the_depth():
    face = to_camera(front_face())
    shadow = shadow_points(face, CAM_TO_WORLD, depth=0.02, step=STEP)
    assert len(shadow) > 0
    seen = face.astype(np.float64)
    # every shadow point is on the ray of a seen point (within a voxel), behind it, at most depth + a voxel
    rays = seen / np.linalg.norm(seen, axis=1, keepdims=True)
    shadow64 = shadow.astype(np.float64)
    along = shadow64 @ rays.T  # (M, N)
    off_ray = np.linalg.norm(shadow64[:, None, :] - along[..., None] * rays[None], axis=2)
    nearest = off_ray.argmin(axis=1)
    assert (off_ray[np.arange(len(shadow)), nearest] < STEP).all()
    behind = along[np.arange(len(shadow)), nearest] - np.linalg.norm(seen[nearest], axis=1)
    assert behind.min() > 0 and behind.max() <= 0.02 + STEP
    # in the world, the shadow of a face at x = 0.5 seen along +x lies at x in (0.5, 0.52]
    world = shadow64 @ CAM_TO_WORLD[:3, :3].T + CAM_TO_WORLD[:3, 3]
    assert world[:, 0].min() > 0.5 and world[:, 0].max() <= 0.5 + 0.02 + STEP


def test_the_table_shadows_nothing_and_bad_lengths_are_refused():
    x, y = np.meshgrid(np.arange(0.2, 0.5, 0.004), np.arange(-0.05, 0.05, 0.004))
    table = to_camera(np.column_stack([x.ravel(), y.ravel(), np.zeros(x.size)]))
    assert len(shadow_points(table, CAM_TO_WORLD, depth=0.02, step=STEP)) == 0
    with pytest.raises(ValueError, match="shadow depth"):
        shadow_points(table, CAM_TO_WORLD, depth=0.0, step=STEP)


def test_a_finger_in_the_unseen_body_collides_only_with_the_shadow_added():
    """A top-down grasp across the box, too narrow for its depth: the near finger lands 1-2 cm
    behind the seen face, inside the box the camera cannot see."""
    approach, closing = np.array([0.0, 0.0, -1.0]), np.array([1.0, 0.0, 0.0])
    rotation = np.column_stack([approach, closing, np.cross(approach, closing)])
    narrow = make_row(rotation, [0.545, 0.0, 0.08], 0.04, 0.02)  # fingers (1.5 cm) at x 0.51-0.525, 0.565-0.58
    wide = make_row(rotation, [0.53, 0.0, 0.08], 0.07, 0.02)  # near finger in front of the face
    rows = transform_rows(np.stack([narrow, wide]), WORLD_TO_CAM)
    face = to_camera(front_face())
    cfg = DecodeConfig(voxel_size=STEP)
    assert not collision_mask(rows, face, cfg).any()
    deep = np.concatenate([face, shadow_points(face, CAM_TO_WORLD, depth=0.02, step=STEP)])
    assert collision_mask(rows, deep, cfg).tolist() == [True, False]
    shallow = np.concatenate([face, shadow_points(face, CAM_TO_WORLD, depth=0.006, step=STEP)])
    assert not collision_mask(rows, shallow, cfg).any()


def test_the_policy_names_a_bad_shadow_depth():
    from fgc_sim.policies import registry

    with pytest.raises(ValueError, match="shadow_depth"):
        registry.load("fgc-wide-hpm", shadow_depth=-0.01)
    assert registry.load("fgc-wide-hpm", shadow_depth=0.015).shadow_depth == 0.015
    assert registry.load("fgc-wide-hpm").shadow_depth is None
