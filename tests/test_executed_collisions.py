"""Grasps the simulated RG2 cannot execute (``fgc_sim.grasp.executed_collisions``)."""

from __future__ import annotations

import numpy as np
import pytest

from fgc_sim.grasp.executed_collisions import cached_executed_gripper_collisions, executed_gripper_collisions
from fgc_sim.grasp.scene_labels import scene_collision_labels
from fgc_sim.grasp.views import grasp_rotations
from fgc_sim.policies.gripper_check import RG2, points_in_gripper


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FGC_SIM_CACHE", str(tmp_path / "cache"))


def _pose(t):
    p = np.eye(4)
    p[:3, 3] = t
    return p


def test_a_neighbour_the_label_gripper_clears_is_met_by_the_rg2(box_labels):
    lab = box_labels
    # 15 mm gap along y: wider than the label finger beside a 6 cm face, narrower than the RG2's
    # finger opened 2 cm wider (15 mm thick)
    poses = [_pose([0.0, 0.0, 0.05]), _pose([0.0, 0.075, 0.05])]
    label_coll = scene_collision_labels([lab, lab], poses, table_z=None)
    hits = executed_gripper_collisions([lab, lab], poses, label_coll)
    positive = lab.valid & ~label_coll[0]
    assert hits[0].any() and np.all(positive[hits[0]])  # only positives are tested
    assert hits[0].sum() < positive.sum()  # some grasps stay executable
    far_poses = [poses[0], _pose([1.0, 1.0, 0.05])]
    far_coll = scene_collision_labels([lab, lab], far_poses, table_z=None)
    far = executed_gripper_collisions([lab, lab], far_poses, far_coll)
    assert far[0].sum() < hits[0].sum()  # alone, only what the longer fingers meet on the box itself
    # the same as the policies' RG2 check, grasp by grasp
    p, v, a, d = np.nonzero(positive)
    rot = grasp_rotations(lab.params.n_views, lab.angles)[v, a]
    centre = lab.points[p] + poses[0][:3, 3]
    pts = np.concatenate([lab.surface_points + q[:3, 3] for q in poses])
    expect = points_in_gripper(pts, rot, centre, lab.width[p, v, a, d], lab.depths[d], RG2, swept=True, safety=0.0)
    np.testing.assert_array_equal(hits[0][p, v, a, d], expect)


def test_the_cached_form_packs_like_a_shard_and_is_reused(box_labels, tmp_path):
    lab = box_labels
    poses = [_pose([0.0, 0.0, 0.05]), _pose([0.0, 0.075, 0.05])]
    label_coll = scene_collision_labels([lab, lab], poses, table_z=None)
    packed = [np.packbits(c.reshape(-1)) for c in label_coll]
    first = cached_executed_gripper_collisions([lab, lab], poses, packed)
    direct = executed_gripper_collisions([lab, lab], poses, label_coll)
    for f, d in zip(first, direct):
        np.testing.assert_array_equal(np.unpackbits(f)[: d.size].reshape(d.shape).astype(bool), d)
    entries = list((tmp_path / "cache" / "executed-collisions").glob("*.npz"))
    assert len(entries) == 1
    again = cached_executed_gripper_collisions([lab, lab], poses, packed)
    assert all(np.array_equal(a, b) for a, b in zip(first, again))
    with pytest.raises(ValueError, match="2 label sets, 1 poses"):
        executed_gripper_collisions([lab, lab], poses[:1], label_coll)
