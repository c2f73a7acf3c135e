"""The networks' optional normal input (``NetConfig.input_normals``, fgc_sim.nets.input_cloud.network_input)."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from scipy.spatial.transform import Rotation

from fgc_sim.nets import make_config
from fgc_sim.nets.config import CropConfig
from fgc_sim.nets.geometry import approach_frames
from fgc_sim.nets.heads import CloudCrop
from fgc_sim.nets.input_cloud import NORMAL_NEIGHBOURS, network_input, normal_neighbours
from fgc_sim.nets.model import build_model
from fgc_sim.nets.synthetic import box_scene
from fgc_sim.training.augment import view_augmentation

torch.set_num_threads(1)


def _plane(normal: np.ndarray, n: int = 600, seed: int = 0) -> np.ndarray:
    """Points on a plane through (0, 0, 0.6) with unit ``normal``, a noiseless 20 cm patch."""
    rng = np.random.default_rng(seed)
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    a, b = rng.uniform(-0.1, 0.1, (2, n))
    return np.array([0.0, 0.0, 0.6]) + a[:, None] * u + b[:, None] * v


def test_normals_of_a_plane_face_the_camera():
    """A tilted plane's points all get its normal, signed towards the camera at the origin; without
    normals the input is the xyz alone."""
    normal = np.array([0.3, -0.2, -1.0]) / np.linalg.norm([0.3, -0.2, -1.0])  # faces the camera (-z side)
    for sign in (1.0, -1.0):  # the estimate is unsigned; the camera decides the sign
        pts = _plane(sign * normal)
        x = network_input(pts, normals=True)
        assert x.shape == (len(pts), 6) and x.dtype == np.float32
        np.testing.assert_allclose(x[:, :3], pts.astype(np.float32))
        np.testing.assert_allclose(x[:, 3:], np.broadcast_to(normal, (len(pts), 3)), atol=1e-4)
    xyz = network_input(pts, normals=False)
    assert xyz.shape == (len(pts), 3)


def test_repeated_points_get_the_normals_of_their_distinct_neighbours():
    """A view drawn with repeats (fewer points stored than the input takes): a point's neighbours
    are distinct points, not its own copies, so every copy gets the plane's normal; a cloud
    without repeats gets the plain nearest-neighbour search."""
    from scipy.spatial import cKDTree

    normal = np.array([0.2, 0.1, -1.0]) / np.linalg.norm([0.2, 0.1, -1.0])
    plane = _plane(normal, n=200)
    repeated = np.repeat(plane, 25, axis=0)[np.random.default_rng(3).permutation(200 * 25)]
    neighbours = normal_neighbours(repeated)
    assert neighbours.shape == (len(repeated), NORMAL_NEIGHBOURS)
    for i in range(0, len(repeated), 97):  # first column: the point or a copy of it; the rest distinct
        np.testing.assert_array_equal(repeated[neighbours[i, 0]], repeated[i])
        assert len(np.unique(repeated[neighbours[i]], axis=0)) == NORMAL_NEIGHBOURS
    x = network_input(repeated, True)
    np.testing.assert_allclose(x[:, 3:], np.broadcast_to(normal, (len(repeated), 3)), atol=1e-4)
    np.testing.assert_array_equal(normal_neighbours(plane), cKDTree(plane).query(plane, k=NORMAL_NEIGHBOURS)[1])


def test_normals_follow_a_mirror_and_tilt_of_the_camera_frame():
    """Training computes the normals after GraspNet's augmentation; cached neighbour sets stay valid
    under it, and the normals come out as the map applied to the unaugmented ones."""
    cloud = box_scene(n_points=3000, n_boxes=3, seed=2, labels=False).cloud.astype(np.float64)
    neighbours = normal_neighbours(cloud)
    assert neighbours.shape == (len(cloud), NORMAL_NEIGHBOURS) and (neighbours[:, 0] == np.arange(len(cloud))).all()
    before = network_input(cloud, True, neighbours)[:, 3:]
    rng = np.random.default_rng(5)
    for _ in range(4):  # some of the draws mirror x
        t = view_augmentation(rng)
        moved = cloud @ t.T
        after = network_input(moved, True, neighbours)[:, 3:]
        fresh = network_input(moved, True)[:, 3:]
        expected = before @ t.T.astype(np.float32)
        agree = np.abs(np.einsum("ij,ij->i", after, expected))
        assert np.quantile(agree, 0.99) > 1 - 1e-4
        np.testing.assert_allclose(after, fresh, atol=1e-4)


def test_the_crop_sees_each_points_normal_in_the_crop_frame():
    """Channels 3-5 of a grouped point are its normal rotated by ``rot^T``; a crop built for
    normals refuses to run without them and one built without refuses them."""
    cfg = CropConfig(source="sa1", hmax=(0.02,), nsample=8, mlp=(16,), attention=False)
    crop = CloudCrop(cfg, source_feature_dim=2, normals=True)
    assert crop.mlp[0].weight.shape[1] == 3 + 3 + 2
    rng = np.random.default_rng(0)
    xyz = torch.from_numpy(rng.uniform(-0.03, 0.03, (1, 200, 3)).astype(np.float32))
    normals = torch.nn.functional.normalize(torch.randn(1, 200, 3), dim=2)
    features = torch.randn(1, 2, 200)
    centres = torch.zeros(1, 2, 3)
    approach = torch.from_numpy(Rotation.random(2, random_state=1).apply([1.0, 0.0, 0.0]).astype(np.float32))[None]
    rot = approach_frames(approach)  # (1, 2, 3, 3)
    g = crop.group(centres, rot, xyz, features, normals)  # (1, 3 + 3 + 2, S, H, K)
    assert g.shape[1] == 8
    local, turned = g[0, :3, :, 0], g[0, 3:6, :, 0]  # (3, S, K)
    for s in range(2):
        for k in range(g.shape[-1]):
            # find the grouped point by its local offset, and check its normal turned the same way
            p = rot[0, s] @ local[:, s, k]
            j = int(torch.cdist(p[None], xyz[0]).argmin())
            np.testing.assert_allclose(turned[:, s, k], rot[0, s].T @ normals[0, j], atol=1e-5)
            np.testing.assert_allclose(g[0, 6:, s, 0, k], features[0, :, j], atol=1e-6)
    with pytest.raises(ValueError, match="do not match the points"):  # e.g. the input's normals, not the SA1 points'
        crop.group(centres, rot, xyz, features, normals[:, :150])
    with pytest.raises(ValueError, match="needs point normals"):
        crop.group(centres, rot, xyz, features)
    with pytest.raises(ValueError, match="takes no point normals"):
        CloudCrop(cfg, 2).group(centres, rot, xyz, features, normals)


def test_a_network_with_normals_reads_them_in_the_backbone_and_the_crop():
    """Six input channels (three refused); the grasp outputs change with the normals alone, and a
    checkpoint written before the field loads as an xyz network."""
    cfg = make_config("fgc", "cpu", num_points=1024, input_normals=True)
    assert cfg.point_channels == 6
    torch.manual_seed(0)
    net = build_model(cfg).eval()
    cloud = box_scene(n_points=1024, n_boxes=3, seed=0, labels=False).cloud
    x = torch.from_numpy(network_input(cloud, True))[None]
    with torch.no_grad():
        out = net(x)
        flipped = x.clone()
        flipped[..., 3:] *= -1
        other = net(flipped)
    assert "input_normals" in out and out["grasp_score"].shape[1] == cfg.num_seed
    torch.testing.assert_close(out["seed_xyz"], other["seed_xyz"])  # the same points sampled
    assert not torch.allclose(out["grasp_score"], other["grasp_score"])
    with pytest.raises(ValueError, match=r"\(B, N, 6\)"):
        net(x[..., :3])
    # the crop reads each SA1 point's own input normal, rotated into the crop frame
    sa1_normals = out["input_normals"].gather(1, out["sa1_inds"][..., None].expand(-1, -1, 3))
    g = net.crop.group(out["crop_center"], out["crop_rot"], out["sa1_xyz"], out["sa1_features"], sa1_normals)
    local, turned = g[0, :3, :, 0], g[0, 3:6, :, 0]  # (3, S, K)
    for s in range(0, cfg.num_seed, 37):
        k = 0
        p = out["crop_rot"][0, s] @ local[:, s, k] + out["crop_center"][0, s]
        j = int(torch.cdist(p[None], out["sa1_xyz"][0]).argmin())
        torch.testing.assert_close(turned[:, s, k], out["crop_rot"][0, s].T @ sa1_normals[0, j], atol=1e-5, rtol=0)
    old = net.checkpoint()
    old["config"] = {k: v for k, v in old["config"].items() if k != "input_normals"}
    old["state_dict"] = build_model(make_config("fgc", "cpu", num_points=1024)).state_dict()
    from fgc_sim.nets.model import load_checkpoint

    assert load_checkpoint(old).cfg.input_normals is False
