"""Scene collision labels, grasp rows and the fgc-sim-label command."""

from __future__ import annotations

import json

import numpy as np
import pytest
import trimesh

from fgc_sim.cli.label import main as label_main
from fgc_sim.grasp.scene_labels import grasp_rows, scene_collision_labels


@pytest.fixture(autouse=True)
def _cache(tmp_path, monkeypatch):
    monkeypatch.setenv("FGC_SIM_CACHE", str(tmp_path / "cache"))


def _pose(t, yaw=0.0):
    c, s = np.cos(yaw), np.sin(yaw)
    p = np.eye(4)
    p[:3, :3] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    p[:3, 3] = t
    return p


def _brute_min_z(lab, pose):
    """Lowest world z of the gripper boxes of every valid grasp, by corner enumeration."""
    p, v, a, d = np.nonzero(lab.valid)
    rot = pose[:3, :3] @ lab.rotations[v, a]
    centre = lab.points[p] @ pose[:3, :3].T + pose[:3, 3]
    boxes = lab.params.gripper.box_extents(lab.width[p, v, a, d], lab.depths[d])
    low = np.full(len(p), np.inf)
    for lo_hi in boxes.values():
        for corner in np.ndindex(2, 2, 2):
            c = np.stack([lo_hi[:, corner[k], k] for k in range(3)], axis=-1)
            low = np.minimum(low, centre[:, 2] + np.einsum("nj,nj->n", rot[:, 2], c))
    return (p, v, a, d), low


def test_table_marks_exactly_the_grasps_below_it(box_labels):
    lab = box_labels
    pose = _pose([0.1, 0.0, 0.05], yaw=0.3)  # resting on the table
    (coll,) = scene_collision_labels([lab], [pose])
    assert np.all(coll[lab.collision])  # object collisions carry over
    idx, low = _brute_min_z(lab, pose)
    np.testing.assert_array_equal(coll[idx], low < 0)
    assert (low < 0).any() and (low >= 0).any()


def test_neighbour_object_adds_collisions_and_is_frame_invariant(box_labels):
    lab = box_labels
    poses = [_pose([0.0, 0.0, 0.05]), _pose([0.0, 0.062, 0.05])]  # 2 mm gap along y
    alone = scene_collision_labels([lab], poses[:1], table_z=None)[0]
    np.testing.assert_array_equal(alone, lab.collision)
    pair = scene_collision_labels([lab, lab], poses, table_z=None)
    assert np.all(pair[0] >= alone) and pair[0].sum() > alone.sum()
    far = scene_collision_labels([lab, lab], [poses[0], _pose([1.0, 1.0, 0.05])], table_z=None)
    np.testing.assert_array_equal(far[0], lab.collision)
    # the same scene moved and turned as a whole gives the same labels
    shift = _pose([0.3, -0.2, 0.0], yaw=1.1)
    moved = scene_collision_labels([lab, lab], [shift @ p for p in poses], table_z=None)
    assert (moved[0] != pair[0]).mean() < 1e-4  # only float round-off at box faces may differ


def test_grasp_rows_are_graspnet_rows(box_labels):
    lab = box_labels
    pose = _pose([0.1, 0.2, 0.05], yaw=0.7)
    rows = grasp_rows(lab, pose, metric="hpm", object_id=42)
    assert rows.shape == (int(lab.valid.sum()), 17) and rows.dtype == np.float64
    assert np.all(np.diff(rows[:, 0]) <= 0)
    r = rows[:, 4:13].reshape(-1, 3, 3).astype(np.float64)
    np.testing.assert_allclose(r @ np.swapaxes(r, 1, 2), np.broadcast_to(np.eye(3), r.shape), atol=1e-5)
    assert np.all((rows[:, 1] > 0) & (rows[:, 1] <= 0.11)) and np.all(rows[:, 16] == 42)
    assert set(np.round(rows[:, 3].astype(float), 3)) <= {0.01, 0.02, 0.03, 0.04}
    # centres are the grasp points moved by the pose
    world = lab.points @ pose[:3, :3].T + pose[:3, 3]
    d = np.linalg.norm(rows[:, None, 13:16] - world[None], axis=-1).min(axis=1)
    assert d.max() < 1e-5
    (coll,) = scene_collision_labels([lab], [pose])
    assert len(grasp_rows(lab, pose, collision=coll)) < len(rows)
    with pytest.raises(ValueError, match="box"):
        grasp_rows(lab, np.zeros((3, 3)))


def test_cli_labels_a_mesh_file_and_plots(tmp_path, capsys):
    mesh_path = tmp_path / "cuboid.stl"
    trimesh.creation.box((0.04, 0.05, 0.07)).export(mesh_path)
    out = tmp_path / "out"
    rc = label_main(["--objects", str(mesh_path), "--max-points", "3", "--plot", "--out", str(out)])
    assert rc == 0
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert row["name"] == "cuboid" and row["points"] == 3 and row["valid"] > 0
    with np.load(out / "cuboid_labels.npz") as f:
        assert f["offsets"].shape == (3, 300, 12, 4, 3)
        assert {"points", "collision", "scores", "fcm", "hpm", "s_f1", "s_c"} <= set(f.files)
    for png in ("cuboid_hist.png", "cuboid_top_fcm.png", "cuboid_top_hpm.png"):
        assert (out / png).stat().st_size > 1000
    # the second run is served from the cache
    label_main(["--objects", str(mesh_path), "--max-points", "3", "--metric", "fcm", "--out", str(out), "--overwrite"])
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1])["cached"] is True


def test_cli_reports_a_broken_mesh_file(tmp_path, capsys):
    bad = tmp_path / "broken.obj"
    bad.write_text("this is not an obj file\n")
    rc = label_main(["--objects", str(bad), "--out", str(tmp_path / "out")])
    assert rc == 2
    assert "broken" in capsys.readouterr().err
