"""Ensembles of trained networks (fgc_sim.nets.ensemble) and the policy that takes a list of checkpoints."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from fgc_sim.grasp.grasp_row import ROW_SIZE
from fgc_sim.nets import make_config
from fgc_sim.nets.ensemble import EnsembleNetwork
from fgc_sim.nets.geometry import approach_frames
from fgc_sim.nets.model import build_model
from fgc_sim.nets.synthetic import box_scene
from fgc_sim.policies.network import NetworkPolicy

torch.set_num_threads(1)


def _net(seed: int, depth_cls: bool = True, num_points: int = 1024, spread_views: bool = False):
    torch.manual_seed(seed)
    net = build_model(make_config("fgc", "cpu", depth_cls, num_points=num_points)).eval()
    # Random BN statistics, so that members differ in eval mode as trained networks do.
    for m in net.modules():
        if isinstance(m, torch.nn.BatchNorm1d):
            m.running_mean.uniform_(-0.1, 0.1)
            m.running_var.uniform_(0.5, 1.5)
    if spread_views:  # a fresh view head ranks one view first for every seed; wide weights make
        for p in net.approach_net.net[-1].parameters():  # the scores depend on the seed, so members disagree
            p.data.normal_(0.0, 1.0)
    return net


def _points(n: int = 1024, seed: int = 0) -> torch.Tensor:
    return torch.from_numpy(box_scene(n_points=n, n_boxes=3, seed=seed, labels=False).cloud)[None]


#: The class axis of each classifier output (objectness (B, 2, S); angles (B, S, A) or (B, S, A, D); depths (B, S, D)).
CLASS_AXIS = {"objectness": 1, "angle_logits": 2, "depth_logits": 2}


def _as_log_probabilities(key: str, value: torch.Tensor) -> torch.Tensor:
    """A single network's output as the ensemble returns it: classifiers as log-probabilities."""
    axis = CLASS_AXIS.get(key)
    return value.float() if axis is None else value.float().log_softmax(axis)


@pytest.mark.parametrize("depth_cls", [True, False])
def test_an_ensemble_of_one_network_twice_is_that_network(depth_cls):
    """Averaging a network with itself changes nothing the decode reads (classifiers as log-probabilities)."""
    net = _net(0, depth_cls)
    points = _points()
    with torch.no_grad():
        alone = net.forward_views(points, 2)
        twice = EnsembleNetwork([net, net]).forward_views(points, 2)
    assert len(alone) == len(twice) == 2
    for one, two in zip(alone, twice):
        assert torch.equal(one["seed_inds"], two["seed_inds"]) and torch.equal(one["top_view"], two["top_view"])
        for key in ("objectness", "view_score", "grasp_score", "angle_logits", "grasp_width") + (
            ("depth_logits",) if depth_cls else ()
        ):
            torch.testing.assert_close(
                _as_log_probabilities(key, one[key]), two[key].float(), atol=1e-5, rtol=0, msg=key
            )


@pytest.mark.parametrize("depth_cls", [True, False])
def test_the_ensemble_averages_probabilities_and_regressions_at_shared_views(depth_cls):
    """Two different networks: class probabilities and regressions are the members' means, and every
    member's RD-head is read at the views the averaged view scores choose (not member 0's)."""
    a, b = _net(0, depth_cls, spread_views=True), _net(1, depth_cls, spread_views=True)
    points = _points()
    with torch.no_grad():
        out = EnsembleNetwork([a, b]).forward_views(points, 2)
        s1 = [m.stage1(points) for m in (a, b)]
    assert torch.equal(s1[0]["seed_inds"], s1[1]["seed_inds"]), "members share their seeds"
    prob = (s1[0]["objectness"].softmax(1) + s1[1]["objectness"].softmax(1)) / 2
    torch.testing.assert_close(out[0]["objectness"].exp(), prob, atol=1e-5, rtol=0)
    view_score = (s1[0]["view_score"] + s1[1]["view_score"]) / 2
    torch.testing.assert_close(out[0]["view_score"], view_score)
    ranked = view_score.topk(2, dim=2).indices
    assert not torch.equal(ranked[..., 0], s1[0]["top_view"]), "the test needs members that disagree on views"
    for r in range(2):
        view = ranked[..., r]
        assert torch.equal(out[r]["top_view"], view)
        rot = approach_frames(-a.views[view])
        with torch.no_grad():
            heads = [m.stage2(dict(e, view_rot=rot), e["seed_xyz"], rot) for m, e in zip((a, b), s1)]
        for key in ("grasp_score", "grasp_width"):
            torch.testing.assert_close(out[r][key], (heads[0][key] + heads[1][key]) / 2, msg=key)
            assert not torch.equal(heads[0][key], heads[1][key])
        classifiers = ("angle_logits", "depth_logits") if depth_cls else ("angle_logits",)
        for key in classifiers:
            axis = CLASS_AXIS[key]
            mean = (heads[0][key].softmax(axis) + heads[1][key].softmax(axis)) / 2
            torch.testing.assert_close(out[r][key].exp(), mean, atol=1e-5, rtol=0, msg=key)


def test_members_of_another_configuration_are_refused():
    with pytest.raises(ValueError, match="num_points"):
        EnsembleNetwork([_net(0), _net(1, num_points=2048)])
    with pytest.raises(ValueError, match="at least two"):
        EnsembleNetwork([_net(0)])


def _observation(seed: int = 0) -> dict[str, np.ndarray]:
    """A box scene's cloud as an observation, the camera 0.6 m above the table looking down."""
    cloud = box_scene(n_points=4096, n_boxes=3, seed=seed, labels=False).cloud.astype(np.float64)
    cam_to_world = np.diag([1.0, -1.0, -1.0, 1.0])
    cam_to_world[2, 3] = 0.6
    world = cloud @ cam_to_world[:3, :3].T + cam_to_world[:3, 3]
    return {"points": world, "points_mask": np.ones(len(world), bool), "extrinsics": cam_to_world}


def test_network_policy_takes_a_list_of_checkpoints(tmp_path):
    """A list of checkpoints is an ensemble; a list of one checkpoint twice plans as that checkpoint; a
    missing member is named before anything runs."""
    paths = []
    for seed, name in ((0, "a"), (1, "b")):
        (tmp_path / name).mkdir()
        paths.append(tmp_path / name / "model.pt")
        torch.save(_net(seed).checkpoint(), paths[-1])
    pair = NetworkPolicy([str(p) for p in paths], passes=1)
    assert isinstance(pair.model, EnsembleNetwork) and pair.name == "a+b" and pair.checkpoints == tuple(paths)
    single, twice = NetworkPolicy(paths[0], passes=1), NetworkPolicy([paths[0], paths[0]], passes=1)
    assert not isinstance(single.model, EnsembleNetwork) and single.checkpoint == paths[0]
    assert single.checkpoints == (paths[0],) and pair.checkpoint == paths[0]
    obs = _observation()
    for policy in (single, twice, pair):
        policy.reset(None, seed=3)
    rows_single, rows_twice, rows_pair = single.plan(obs), twice.plan(obs), pair.plan(obs)
    assert len(rows_single) > 0 and rows_pair.ndim == 2 and rows_pair.shape[1] == ROW_SIZE
    np.testing.assert_allclose(rows_twice, rows_single, atol=1e-5)
    with pytest.raises(FileNotFoundError, match="missing"):
        NetworkPolicy([paths[0], tmp_path / "missing" / "model.pt"])
    with pytest.raises(ValueError, match="empty list"):
        NetworkPolicy([])
