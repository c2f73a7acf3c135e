"""Grasp networks (fgc_sim.nets): configs, module shapes, targets, loss, decode, NMS, collision."""

from __future__ import annotations

import io

import numpy as np
import pytest
import torch

from fgc_sim.grasp.grasp_row import parse_row
from fgc_sim.grasp.views import approach_frames as np_frames
from fgc_sim.grasp.views import generate_views, grasp_rotations
from fgc_sim.grasp.views import viewpoint_to_matrix as np_vp
from fgc_sim.nets import (
    DecodeConfig,
    FGCGraspNet,
    GraspNetBaseline,
    LossConfig,
    NetConfig,
    build_model,
    compute_loss,
    decode,
    grasp_nms,
    load_checkpoint,
    make_config,
    prepare_labels,
    raw_grasps,
)
from fgc_sim.nets.backbone import FeaturePropagation, PointNet2Backbone, SetAbstraction
from fgc_sim.nets.decode import collision_mask, filter_rows, voxelize
from fgc_sim.nets.geometry import approach_frames, rotation_angle, template_views, viewpoint_to_matrix
from fgc_sim.nets.heads import ApproachNet, CloudCrop, LocalAttention, OperationNet
from fgc_sim.nets.synthetic import box_scene
from fgc_sim.nets.targets import CloudLabels, ObjectGraspLabels, seed_targets, view_map_for_rotation

torch.set_num_threads(1)

VARIANTS = [("fgc", True), ("fgc", False), ("baseline", False)]


def _cfg(model, depth_cls, preset, **kw):
    return make_config(model, preset, depth_cls, **kw)


def _scene_points(n, b=2, seed=0):
    sc = box_scene(n_points=n, n_boxes=3, seed=seed, labels=False)
    pts = torch.from_numpy(sc.cloud)[None].repeat(b, 1, 1)
    return pts + 0.001 * torch.randn(pts.shape, generator=torch.Generator().manual_seed(seed))


# --- configuration ------------------------------------------------------------------


@pytest.mark.parametrize("preset", ["paper", "cpu"])
@pytest.mark.parametrize("model,depth_cls", VARIANTS)
def test_config_roundtrip_and_numbers(preset, model, depth_cls):
    cfg = _cfg(model, depth_cls, preset)
    again = NetConfig.from_dict(cfg.to_dict())
    assert again == cfg
    assert cfg.num_seed == (1024 if preset == "paper" else 256)
    if preset == "paper":
        assert cfg.num_points == 20000
        assert [(s.npoint, s.radius, s.nsample, s.mlp) for s in cfg.sa] == [
            (2048, 0.04, 64, (64, 64, 128)),
            (1024, 0.1, 32, (128, 128, 256)),
            (512, 0.2, 16, (128, 128, 256)),
            (256, 0.3, 16, (128, 128, 256)),
        ]
        assert cfg.fp_mlps == ((256, 256), (256, 256)) and cfg.seed_feature_dim == 256
    if model == "fgc" and depth_cls:
        assert cfg.crop.hmax == (0.02,) and cfg.crop.source == "sa1" and cfg.crop.attention
        assert (cfg.crop.radius, cfg.crop.hmin) == (0.05, -0.02)
    else:
        assert cfg.crop.hmax == (0.01, 0.02, 0.03, 0.04)
    if model == "baseline":
        assert cfg.crop.source == "input" and not cfg.crop.attention


def test_config_rejects_inconsistent_settings():
    with pytest.raises(ValueError):
        make_config("baseline", "cpu", depth_classification=True)
    with pytest.raises(ValueError):
        make_config("fgc", "cpu", num_points=100)  # SA1 needs 512 points
    with pytest.raises(ValueError):
        make_config("fgc", "cpu", crop={"hmax": (0.01, 0.02)})
    with pytest.raises(ValueError):
        make_config("nope")


# --- geometry -----------------------------------------------------------------------


def test_torch_rotations_match_views_module():
    views = template_views(300, dtype=torch.float64)
    np.testing.assert_allclose(views.numpy(), generate_views(300))
    rng = np.random.default_rng(0)
    a = rng.normal(size=(50, 3))
    a[0] = [0, 0, -1.0]  # vertical: the degenerate branch
    ang = rng.uniform(0, np.pi, 50)
    np.testing.assert_allclose(approach_frames(torch.from_numpy(a)).numpy(), np_frames(a), atol=1e-12)
    np.testing.assert_allclose(
        viewpoint_to_matrix(torch.from_numpy(a), torch.from_numpy(ang)).numpy(), np_vp(a, ang), atol=1e-12
    )
    r = viewpoint_to_matrix(torch.from_numpy(a), torch.from_numpy(ang))
    np.testing.assert_allclose(rotation_angle(r, r).numpy(), 0, atol=1e-6)


# --- module shapes ------------------------------------------------------------------


@pytest.mark.parametrize("preset", ["paper", "cpu"])
def test_module_shapes(preset):
    cfg = make_config("fgc", preset)
    torch.manual_seed(0)
    n = min(cfg.num_points, 4096)  # shapes do not depend on N; keep the paper preset quick
    pts = _scene_points(n)
    bb = PointNet2Backbone(cfg).eval()
    with torch.no_grad():
        end = bb(pts)
    s, c = cfg.num_seed, cfg.seed_feature_dim
    assert end["seed_xyz"].shape == (2, s, 3) and end["seed_features"].shape == (2, c, s)
    for k, sa in enumerate(cfg.sa, start=1):
        assert end[f"sa{k}_xyz"].shape == (2, sa.npoint, 3)
        assert end[f"sa{k}_features"].shape == (2, sa.mlp[-1], sa.npoint)
        np.testing.assert_array_equal(
            end[f"sa{k}_xyz"].numpy(), torch.stack([pts[b][end[f"sa{k}_inds"][b]] for b in range(2)]).numpy()
        )
    np.testing.assert_array_equal(end["seed_inds"].numpy(), end["sa2_inds"].numpy())
    sa = SetAbstraction(cfg.sa[0], 0).eval()
    with torch.no_grad():
        x, f, i = sa(pts, None)
    assert x.shape == (2, cfg.sa[0].npoint, 3) and f.shape == (2, cfg.sa[0].mlp[-1], cfg.sa[0].npoint)
    fp = FeaturePropagation(cfg.sa[3].mlp[-1] + cfg.sa[2].mlp[-1], cfg.fp_mlps[0]).eval()
    with torch.no_grad():
        y = fp(end["sa3_xyz"], end["sa4_xyz"], end["sa3_features"], end["sa4_features"])
    assert y.shape == (2, cfg.fp_mlps[0][-1], cfg.sa[2].npoint)
    an = ApproachNet(c, cfg.num_view).eval()
    with torch.no_grad():
        obj, view = an(end["seed_features"])
    assert obj.shape == (2, 2, s) and view.shape == (2, s, 300)
    rot = approach_frames(-template_views(300)[view.argmax(-1)])
    crop = CloudCrop(cfg.crop, cfg.sa[0].mlp[-1]).eval()
    with torch.no_grad():
        g = crop.group(end["seed_xyz"], rot, end["sa1_xyz"], end["sa1_features"])
        v = crop(end["seed_xyz"], rot, end["sa1_xyz"], end["sa1_features"])
    assert g.shape == (2, 3 + cfg.sa[0].mlp[-1], s, 1, cfg.crop.nsample)
    assert v.shape == (2, cfg.crop.mlp[-1], s, 1)
    att = LocalAttention(cfg.crop.mlp[-1], cfg.crop.attention_dim).eval()
    xin = torch.randn(2, cfg.crop.mlp[-1], 5, cfg.crop.nsample)
    with torch.no_grad():
        assert att(xin).shape == xin.shape
    op = OperationNet(cfg.crop.mlp[-1], cfg.operation_mlp, 68).eval()
    with torch.no_grad():
        assert op(v).shape == (2, 68, s, 1)


@pytest.mark.parametrize("pct_norm", [False, True])
def test_local_attention_matches_its_formula(pct_norm):
    torch.manual_seed(0)
    att = LocalAttention(8, 4, pct_norm=pct_norm).eval()
    with torch.no_grad():
        att.norm.running_mean.uniform_(-0.5, 0.5)
        att.norm.running_var.uniform_(0.5, 2.0)
        x = torch.randn(2, 8, 3, 5)  # (B, C, S, K)
        out = att(x)
        ref = torch.empty_like(x)
        for b in range(2):
            for s in range(3):
                g = x[b, :, s]  # (C, K)
                q = att.qk.weight @ g
                a = torch.softmax(q.T @ q, dim=-1)  # a[i, j], softmax over j
                if pct_norm:
                    a = a / (1e-9 + a.sum(dim=0, keepdim=True))
                v = att.v.weight @ g + att.v.bias[:, None]
                t = att.trans.weight @ (g - v @ a) + att.trans.bias[:, None]
                bn = (t - att.norm.running_mean[:, None]) / torch.sqrt(att.norm.running_var[:, None] + att.norm.eps)
                bn = bn * att.norm.weight[:, None] + att.norm.bias[:, None]
                ref[b, :, s] = g + torch.relu(bn)
    torch.testing.assert_close(out, ref, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("preset", ["paper", "cpu"])
@pytest.mark.parametrize("model,depth_cls", VARIANTS)
def test_model_output_shapes(preset, model, depth_cls):
    cfg = _cfg(model, depth_cls, preset)
    n = min(cfg.num_points, 4096)
    torch.manual_seed(0)
    net = build_model(cfg.replace(num_points=n)).eval()
    assert isinstance(net, GraspNetBaseline if model == "baseline" else FGCGraspNet)
    with torch.no_grad():
        end = net(_scene_points(n))
    s, a, d = cfg.num_seed, cfg.num_angle, cfg.num_depth
    assert end["objectness"].shape == (2, 2, s)
    assert end["view_score"].shape == (2, s, 300)
    assert end["grasp_score"].shape == (2, s, a, d)
    assert end["view_rot"].shape == (2, s, 3, 3) and end["approach"].shape == (2, s, 3)
    if depth_cls:
        assert end["angle_logits"].shape == (2, s, a)
        assert end["depth_logits"].shape == (2, s, d)
        assert end["grasp_width"].shape == (2, s, d)
    else:
        assert "depth_logits" not in end
        assert end["angle_logits"].shape == (2, s, a, d)
        assert end["grasp_width"].shape == (2, s, a, d)
    # The crop frame is the predicted template frame at inference.
    torch.testing.assert_close(end["crop_rot"], end["view_rot"])
    torch.testing.assert_close(end["approach"], end["view_rot"][..., 0])
    for v in end.values():
        if torch.is_tensor(v) and v.is_floating_point():
            assert torch.isfinite(v).all()


def test_paper_preset_full_size_forward():
    net = FGCGraspNet(preset="paper").eval()
    with torch.no_grad():
        end = net(_scene_points(20000, b=1))
    assert end["grasp_score"].shape == (1, 1024, 12, 4)
    rows = decode(end, depths=net.cfg.depths)[0]
    assert rows.shape[1] == 17


def test_seed_sa1_skip_feeds_each_seed_its_own_sa1_feature():
    torch.manual_seed(0)
    cfg = make_config("fgc", "cpu", num_points=1024, seed_sa1_skip=True)
    assert NetConfig.from_dict(cfg.to_dict()).seed_sa1_skip
    old = make_config("fgc", "cpu").to_dict()
    del old["seed_sa1_skip"]  # checkpoints written before the field existed
    assert not NetConfig.from_dict(old).seed_sa1_skip
    backbone = PointNet2Backbone(cfg).eval()
    with torch.no_grad():
        out = backbone(_scene_points(1024))
        # SA2 centres are SA1 points: find each seed among the SA1 points by input index
        local = (out["sa2_inds"][:, :, None] == out["sa1_inds"][:, None, :]).float().argmax(dim=2)
        own = torch.stack([out["sa1_features"][b][:, local[b]] for b in range(local.shape[0])])
        f3 = backbone.fp1(out["sa3_xyz"], out["sa4_xyz"], out["sa3_features"], out["sa4_features"])
        expected = backbone.fp2(out["sa2_xyz"], out["sa3_xyz"], torch.cat([out["sa2_features"], own], 1), f3)
    assert backbone.fp2.mlp[0].weight.shape[1] == 128 + 128 + 64  # FP1 out + SA2 + SA1 features
    assert torch.allclose(out["seed_features"], expected, atol=1e-5)
    plain = PointNet2Backbone(make_config("fgc", "cpu", num_points=1024))
    assert plain.fp2.mlp[0].weight.shape[1] == 128 + 128


@pytest.mark.parametrize("model,depth_cls", VARIANTS)
def test_training_step_all_variants(model, depth_cls):
    torch.manual_seed(0)
    sc = box_scene(n_points=1024, n_boxes=2, seed=3)
    lab = prepare_labels(sc.labels)
    net = build_model(_cfg(model, depth_cls, "cpu", num_points=1024))
    pts = torch.from_numpy(sc.cloud)[None].repeat(2, 1, 1)
    end = net(pts, labels=[lab, sc.labels])
    loss, stats = compute_loss(end)
    assert torch.isfinite(loss) and stats["positive_fraction"] > 0.05
    assert (stats["depth"] > 0) == depth_cls  # no depth term without depth classification
    loss.backward()
    assert all(p.grad is not None for n, p in net.named_parameters()), "unused parameters"
    # authors' weights, score at the best angle only, graspable mask: all run
    for cfg in (
        LossConfig.authors_code(),
        LossConfig(score_entries="best_angle", graspable_threshold=0.1),
        LossConfig(regression="huber", width_regression="mse"),
    ):
        lo, _ = compute_loss(end, cfg)
        assert torch.isfinite(lo)


def test_checkpoint_roundtrip():
    torch.manual_seed(0)
    net = FGCGraspNet(preset="cpu", num_points=1024).eval()
    buf = io.BytesIO()
    torch.save(net.checkpoint(epoch=3), buf)
    buf.seek(0)
    again = load_checkpoint(torch.load(buf, weights_only=True)).eval()
    assert again.cfg == net.cfg
    pts = _scene_points(1024, b=1)
    with torch.no_grad():
        torch.testing.assert_close(again(pts)["grasp_score"], net(pts)["grasp_score"])


# --- targets ------------------------------------------------------------------------


def _yaw_pitch(yaw, pitch):
    cz, sz, cy, sy = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return rz @ ry


def test_targets_follow_the_posed_object_views():
    rot = _yaw_pitch(0.7, 0.4)
    views = generate_views(300)
    vmap = view_map_for_rotation(torch.tensor(rot, dtype=torch.float32), template_views(300)).numpy()
    # One label point whose only grasps are at (view u0, angle a0, depth d0) in the object frame.
    u0, a0, d0 = int(vmap[37]), 5, 2
    v0 = int(np.flatnonzero(vmap == u0)[0])  # the first camera view that maps to u0
    gap = np.degrees(np.arccos(np.clip(views[v0] @ (rot @ views[u0]), -1, 1)))
    assert gap < 10  # the rotated label view is close to the camera view
    scores = np.full((1, 300, 12, 4), -1.0, dtype=np.float32)
    scores[0, u0, a0, d0] = 0.9
    scores[0, u0, (a0 + 1) % 12, d0] = 0.3
    widths = np.full((1, 300, 12, 4), 0.05, dtype=np.float32)
    point = np.array([[0.05, -0.02, 0.55]])
    obj = ObjectGraspLabels(
        torch.tensor(point, dtype=torch.float32),
        torch.from_numpy(scores),
        torch.from_numpy(widths),
        torch.tensor(rot, dtype=torch.float32),
    )
    lab = prepare_labels(CloudLabels(torch.tensor([0, -1, 0]), [obj]))
    seed_xyz = torch.tensor([[0.05, -0.02, 0.553], [0.05, -0.02, 0.553], [0.2, 0.2, 0.5]], dtype=torch.float32)
    t = seed_targets(lab, seed_xyz, torch.tensor([0, 1, 2]), torch.tensor([v0, v0, v0]), 12, 4)
    assert t["objectness"].tolist() == [1, 0, 1]  # on the object / on background / on it, between labels
    assert t["label_mask"].tolist() == [True, False, False]  # only the first is near a label point
    assert int(t["view_score"][0].argmax()) == v0 and float(t["view_score"][0].max()) == pytest.approx(0.9)
    np.testing.assert_array_equal(np.flatnonzero(t["view_score"][0].numpy() > 0), np.flatnonzero(vmap == u0))
    assert t["label_view"][0] == u0
    assert (int(t["angle"][0]), int(t["depth"][0])) == (a0, d0)
    assert float(t["score"][0, a0, d0]) == pytest.approx(0.9) and float(t["score"][0].sum()) == pytest.approx(1.2)
    assert float(t["score"][1].abs().sum()) == 0 and float(t["view_score"][1].abs().sum()) == 0
    torch.testing.assert_close(t["crop_center"][0], torch.tensor(point[0], dtype=torch.float32))
    # The crop frame is the label's frame: crop_rot @ Rx(angle) is the labelled grasp's camera rotation.
    grasp_cam = rot @ grasp_rotations()[u0, a0]
    crop_then_angle = t["crop_rot"][0].double().numpy() @ np_vp(np.array([1.0, 0, 0]), a0 * np.pi / 12)
    np.testing.assert_allclose(crop_then_angle, grasp_cam, atol=1e-5)
    # Background seeds crop in the predicted template frame at the seed.
    np.testing.assert_allclose(t["crop_rot"][2].numpy(), np_frames(-views[v0]), atol=1e-6)
    torch.testing.assert_close(t["crop_center"][2], seed_xyz[2])
    # Width targets: at each depth's best angle (all 0.05 here); invalid widths are cleaned.
    assert torch.allclose(t["width"][0], torch.full((4,), 0.05))
    wide = ObjectGraspLabels(obj.points, obj.scores, torch.full_like(obj.widths, 0.2), obj.rotation)
    lab2 = prepare_labels(CloudLabels(torch.tensor([0, -1, 0]), [wide]))
    assert float(lab2.scores.max()) == 0.0


def test_targets_from_real_object_labels():
    trimesh = pytest.importorskip("trimesh")
    from fgc_sim.grasp.labels import compute_point_labels
    from fgc_sim.nets.targets import object_labels_to_camera

    mesh = trimesh.creation.box((0.04, 0.06, 0.08))
    lab = compute_point_labels(mesh, np.zeros(3), np.array([[0.02, 0.0, 0.0], [0.0, 0.0, 0.04]]))
    pose = np.eye(4)
    pose[:3, :3] = _yaw_pitch(-1.1, 0.3)
    pose[:3, 3] = [0.1, 0.0, 0.5]
    obj = object_labels_to_camera(lab, pose, metric="hpm")
    prep = prepare_labels(CloudLabels(torch.tensor([0, 0]), [obj]))
    expect = np.where((lab.hpm > 0) & ~lab.collision & (lab.width <= 0.1), lab.hpm, 0.0)
    np.testing.assert_allclose(prep.scores.numpy(), expect)
    # Seeds on the two label points, each at the camera view nearest its best object view.
    u, a, d = np.unravel_index(np.argmax(expect[0]), expect[0].shape)
    vmap = prep.view_map[0].numpy()
    hits = np.flatnonzero(vmap == u)
    if len(hits) == 0:
        pytest.skip("best object view is not the nearest view of any camera view")
    v = int(hits[0])
    t = seed_targets(prep, obj.points, torch.tensor([0, 1]), torch.tensor([v, v]), 12, 4)
    assert t["objectness"].tolist() == [1, 1] and t["label_mask"].tolist() == [True, True]
    np.testing.assert_allclose(t["score"][0].numpy(), expect[0, u])
    assert int(t["angle"][0]) == int(np.argmax(expect[0, u].max(1)))
    assert int(t["depth"][0]) == int(np.argmax(expect[0, u].max(0)))
    best_a = expect[0, u].argmax(0)
    np.testing.assert_allclose(t["width"][0].numpy(), lab.width[0, u, best_a, np.arange(4)], rtol=1e-6)
    grasp_cam = pose[:3, :3] @ grasp_rotations()[u, a]
    np.testing.assert_allclose(
        t["crop_rot"][0].double().numpy() @ np_vp(np.array([1.0, 0, 0]), a * np.pi / 12), grasp_cam, atol=1e-5
    )


def test_targets_without_objects_or_points():
    empty_obj = ObjectGraspLabels(
        torch.zeros(0, 3), torch.zeros(0, 300, 12, 4), torch.zeros(0, 300, 12, 4), torch.eye(3)
    )
    for objs, objectness in (([], [0, 0, 0]), ([empty_obj], [1, 0, 1])):
        lab = prepare_labels(CloudLabels(torch.tensor([0, -1, 0]), objs))
        t = seed_targets(lab, torch.rand(3, 3), torch.tensor([0, 1, 2]), torch.tensor([1, 2, 3]), 12, 4)
        assert t["objectness"].tolist() == objectness and t["score"].shape == (3, 12, 4)
        assert not t["label_mask"].any()  # no label point to match


def test_synthetic_scene_labels_make_positive_seeds():
    sc = box_scene(n_points=2000, n_boxes=3, seed=0)
    assert sc.cloud.shape == (2000, 3) and (sc.object_index >= 0).mean() == pytest.approx(0.45, abs=0.01)
    lab = prepare_labels(sc.labels)
    assert lab.scores.shape[1:] == (300, 12, 4) and float(lab.scores.max()) <= 1.0
    assert (lab.view_max > 0).any(dim=1).float().mean() > 0.9  # most label points have grasps
    idx = torch.arange(0, 2000, 7)
    t = seed_targets(lab, torch.from_numpy(sc.cloud[idx.numpy()]), idx, torch.zeros(len(idx), dtype=torch.long), 12, 4)
    on_obj = torch.from_numpy(sc.object_index[idx.numpy()]) >= 0
    assert t["objectness"].bool().tolist() == on_obj.tolist()
    assert bool((t["label_mask"] <= on_obj).all()) and t["label_mask"][on_obj].float().mean() > 0.9


# --- decode -------------------------------------------------------------------------


def _fake_end(depth_cls, s=40, seed=0):
    g = torch.Generator().manual_seed(seed)
    a, d = 12, 4
    views = template_views(300)
    top = torch.randint(0, 300, (1, s), generator=g)
    end = {
        "objectness": torch.randn(1, 2, s, generator=g),
        "grasp_score": torch.rand(1, s, a, d, generator=g),
        "seed_xyz": torch.rand(1, s, 3, generator=g) * 0.3,
        "approach": -views[top],
        "top_view": top,
    }
    if depth_cls:
        end["angle_logits"] = torch.randn(1, s, a, generator=g)
        end["depth_logits"] = torch.randn(1, s, d, generator=g)
        end["grasp_width"] = torch.rand(1, s, d, generator=g) * 0.09 + 0.005
    else:
        end["angle_logits"] = torch.randn(1, s, a, d, generator=g)
        end["grasp_width"] = torch.rand(1, s, a, d, generator=g) * 0.09 + 0.005
    end["grasp_width"][0, 0] = -0.05  # a negative width: clamped to 0 and dropped
    end["input_xyz"] = end["seed_xyz"]
    return end


@pytest.mark.parametrize("depth_cls", [True, False])
def test_raw_grasps_follow_the_decoding_rules(depth_cls):
    end = _fake_end(depth_cls)
    rows = raw_grasps(end)[0]
    pos = (end["objectness"][0].argmax(0) == 1).numpy()
    pos[0] = False
    assert len(rows) == pos.sum() > 0
    assert np.all(np.diff(rows[:, 0]) <= 0)
    by_centre = {tuple(np.round(r[13:16], 6)): r for r in rows}
    for i in np.flatnonzero(pos):
        r = by_centre[tuple(np.round(end["seed_xyz"][0, i].double().numpy(), 6))]
        if depth_cls:
            ai = int(end["angle_logits"][0, i].argmax())
            di = int(end["depth_logits"][0, i].argmax())
            w = float(end["grasp_width"][0, i, di])
        else:
            ang_d = end["angle_logits"][0, i].argmax(0)  # (D,)
            sc_d = end["grasp_score"][0, i][ang_d, torch.arange(4)]
            di = int(sc_d.argmax())
            ai = int(ang_d[di])
            w = float(end["grasp_width"][0, i, ai, di])
        assert r[0] == pytest.approx(float(end["grasp_score"][0, i, ai, di]), abs=1e-6)
        assert r[3] == pytest.approx((di + 1) * 0.01)
        assert r[1] == pytest.approx(min(1.2 * w, 0.1), abs=1e-6) and r[2] == 0.02 and r[16] == -1
        np.testing.assert_allclose(
            r[4:13].reshape(3, 3), np_vp(end["approach"][0, i].double().numpy(), ai * np.pi / 12), atol=1e-6
        )


@pytest.mark.parametrize("depth_cls", [True, False])
def test_cells_per_seed_adds_each_seeds_best_scored_cells(depth_cls):
    end = _fake_end(depth_cls)
    plain = raw_grasps(end)[0]
    k = 3
    rows = raw_grasps(end, cfg=DecodeConfig(cells_per_seed=k))[0]
    assert DecodeConfig().cells_per_seed is None
    assert np.all(np.diff(rows[:, 0]) <= 0)
    # The classified row of every seed is still there, bit for bit.
    as_set = {tuple(np.round(r, 9)) for r in rows}
    assert all(tuple(np.round(r, 9)) in as_set for r in plain)
    pos = (end["objectness"][0].argmax(0) == 1).numpy()
    pos[0] = False  # its widths are negative: every row of seed 0 is dropped
    assert len(rows) == pos.sum() * (k + 1)
    for i in np.flatnonzero(pos):
        centre = end["seed_xyz"][0, i].double().numpy()
        mine = rows[np.all(np.abs(rows[:, 13:16] - centre) < 1e-6, axis=1)]
        best = torch.topk(end["grasp_score"][0, i].flatten(), k).values.double().numpy()
        extra = np.sort(mine[:, 0])[::-1]
        # The k best-scored cells plus the classified one (which may be one of them).
        assert all(np.isclose(extra, b, atol=1e-6).any() for b in best)
        for r in mine:  # each row's depth, width and rotation belong to its cell
            ai, di = np.argwhere(np.isclose(end["grasp_score"][0, i].double().numpy(), r[0], atol=1e-7))[0]
            assert r[3] == pytest.approx((di + 1) * 0.01)
            w = end["grasp_width"][0, i, di] if depth_cls else end["grasp_width"][0, i, ai, di]
            assert r[1] == pytest.approx(min(1.2 * float(w), 0.1), abs=1e-6)
            np.testing.assert_allclose(
                r[4:13].reshape(3, 3), np_vp(end["approach"][0, i].double().numpy(), ai * np.pi / 12), atol=1e-6
            )
    with pytest.raises(ValueError, match="cells_per_seed"):
        raw_grasps(end, cfg=DecodeConfig(cells_per_seed=0))


@pytest.mark.parametrize("cells_per_seed", [None, 3])
def test_a_rank_score_table_reorders_the_rows_but_keeps_their_cells(cells_per_seed):
    """``end["rank_score"]`` replaces each row's score by its cell's entry; the cells stay the grasp score's."""
    end = _fake_end(True)
    cfg = DecodeConfig(cells_per_seed=cells_per_seed)
    plain = raw_grasps(end, cfg=cfg)[0]
    rank = torch.rand(end["grasp_score"].shape, generator=torch.Generator().manual_seed(5))
    ranked = raw_grasps({**end, "rank_score": rank}, cfg=cfg)[0]
    assert np.all(np.diff(ranked[:, 0]) <= 0)  # best first, by the new score
    key = lambda rows: sorted(tuple(np.round(r[1:], 9)) for r in rows)  # noqa: E731 - every column but the score
    assert key(ranked) == key(plain)  # the same grasps ...
    scores = end["grasp_score"][0].double().numpy()
    for r in ranked:  # ... each scored by the rank table at its own cell
        seed = np.flatnonzero(np.all(np.abs(end["seed_xyz"][0].double().numpy() - r[13:16]) < 1e-6, axis=1))[0]
        di = int(round(r[3] / 0.01)) - 1
        ai = [
            a
            for a in range(12)
            if np.allclose(
                r[4:13].reshape(3, 3), np_vp(end["approach"][0, seed].double().numpy(), a * np.pi / 12), atol=1e-6
            )
        ][0]
        assert r[0] == pytest.approx(float(rank[0, seed, ai, di]), abs=1e-6)
        assert np.isclose(plain[:, 0], scores[seed, ai, di], atol=1e-6).any()  # a cell the grasp score chose


def test_cells_per_seed_keeps_a_seed_whose_classified_grasp_collides():
    """A seed whose classified grasp is too narrow for what it grasps survives through its next-best cell."""
    seed = torch.tensor([[[0.0, 0.0, 0.5]]])
    score = torch.full((1, 1, 12, 4), 0.5)
    score[0, 0, 0, 0], score[0, 0, 3, 2] = 0.9, 0.8
    angle_logits, depth_logits = torch.zeros(1, 1, 12), torch.zeros(1, 1, 4)
    angle_logits[0, 0, 0] = depth_logits[0, 0, 0] = 5.0  # classified: angle 0, depth 1 cm ...
    width = torch.full((1, 1, 4), 0.08 / 1.2)
    width[0, 0, 0] = 0.01 / 1.2  # ... 1 cm wide: its fingers land inside a 4 cm ball
    end = {
        "objectness": torch.tensor([[[-5.0], [5.0]]]),
        "grasp_score": score,
        "seed_xyz": seed,
        "approach": torch.tensor([[[0.0, 0.0, 1.0]]]),
        "angle_logits": angle_logits,
        "depth_logits": depth_logits,
        "grasp_width": width,
    }
    g = np.random.default_rng(0)
    ball = g.normal(size=(400, 3))
    ball = (0.02 * ball / np.linalg.norm(ball, axis=1, keepdims=True) + seed[0, 0].numpy()).astype(np.float32)
    cfg = DecodeConfig(voxel_size=0.003)
    assert len(filter_rows(raw_grasps(end, cfg=cfg)[0], ball, cfg)) == 0
    cfg = DecodeConfig(voxel_size=0.003, cells_per_seed=2)
    kept = filter_rows(raw_grasps(end, cfg=cfg)[0], ball, cfg)
    assert len(kept) == 1
    assert kept[0, 0] == pytest.approx(0.8) and kept[0, 3] == pytest.approx(0.03)
    assert kept[0, 1] == pytest.approx(0.08)


def _forced_topdown_output():
    """An untrained cpu net on a box scene, every seed forced positive, top-down (camera +z), 8 cm wide."""
    torch.manual_seed(0)
    sc = box_scene(n_points=20000, n_boxes=3, seed=2, labels=False)
    sub = np.random.default_rng(0).choice(20000, 1024, replace=False)
    net = FGCGraspNet(preset="cpu", num_points=1024).eval()
    with torch.no_grad():
        end = net(torch.from_numpy(sc.cloud[sub])[None])
    end["objectness"][:, 1] += 100.0
    end["approach"][:] = torch.tensor([0.0, 0.0, 1.0])
    end["grasp_width"][:] = 0.08 / 1.2
    return sc, net, end


def test_decode_returns_valid_sorted_rows():
    sc, net, end = _forced_topdown_output()
    cfg = DecodeConfig(top_k=30)
    rows = decode(end, cfg, depths=net.cfg.depths)[0]
    raw = raw_grasps(end, net.cfg.depths, cfg)[0]
    assert 0 < len(rows) <= 30 and len(raw) >= len(rows)
    for r in rows:
        parse_row(r)
    assert np.all(np.diff(rows[:, 0]) <= 0)
    kept = raw[grasp_nms(raw)]
    assert len(kept) <= len(raw)
    no_coll = decode(end, DecodeConfig(collision=False, top_k=None), depths=net.cfg.depths)[0]
    assert len(no_coll) == len(kept)
    # Top-down grasps on the table put the fingers into it (except at the patch's edge);
    # some on the boxes (narrower than the opening) survive.
    survivors = decode(end, DecodeConfig(top_k=None), depths=net.cfg.depths, clouds=[sc.cloud])[0]
    inner_table = (survivors[:, 15] > 0.6 - 1e-4) & (np.abs(survivors[:, 13]) < 0.2) & (np.abs(survivors[:, 14]) < 0.15)
    on_box = survivors[:, 15] < 0.6 - 1e-3
    assert on_box.sum() >= 2 and not inner_table.any()


def test_forward_views_rank_zero_is_forward_and_ranks_follow_view_scores():
    torch.manual_seed(0)
    net = FGCGraspNet(preset="cpu", num_points=1024).eval()
    pts = _scene_points(1024, b=1)
    with torch.no_grad():
        plain = net(pts)
        ranks = net.forward_views(pts, views_per_seed=3)
    assert len(ranks) == 3
    torch.testing.assert_close(ranks[0]["grasp_score"], plain["grasp_score"])
    torch.testing.assert_close(ranks[0]["top_view"], plain["top_view"])
    order = plain["view_score"].argsort(dim=2, descending=True)
    for r, end in enumerate(ranks):
        assert torch.equal(end["top_view"], order[..., r])
        torch.testing.assert_close(end["approach"], -net.views[order[..., r]])
    assert not torch.equal(ranks[1]["grasp_score"], ranks[0]["grasp_score"])  # other crops, other scores
    with pytest.raises(ValueError, match="views_per_seed"):
        net.forward_views(pts, views_per_seed=0)


def test_filter_rows_matches_decode_on_shuffled_candidates():
    sc, net, end = _forced_topdown_output()
    cfg = DecodeConfig(top_k=30)
    expected = decode(end, cfg, depths=net.cfg.depths, clouds=[sc.cloud])[0]
    raw = raw_grasps(end, net.cfg.depths, cfg)[0]
    shuffled = raw[np.random.default_rng(1).permutation(len(raw))]
    got = filter_rows(shuffled, sc.cloud, cfg)
    np.testing.assert_allclose(got[:, 0], expected[:, 0])
    assert len(got) == len(expected) > 0


def _nms_reference(rows, dist, deg):
    order = sorted(range(len(rows)), key=lambda i: -rows[i, 0])
    kept = []
    for i in order:
        ok = True
        for j in kept:
            dt = np.linalg.norm(rows[i, 13:16] - rows[j, 13:16])
            ri, rj = rows[i, 4:13].reshape(3, 3), rows[j, 4:13].reshape(3, 3)
            ang = np.degrees(np.arccos(np.clip((np.trace(ri @ rj.T) - 1) / 2, -1, 1)))
            if dt < dist and ang < deg:
                ok = False
                break
        if ok:
            kept.append(i)
    return kept


def test_grasp_nms_matches_brute_force():
    rng = np.random.default_rng(0)
    n = 300
    from fgc_sim.grasp.grasp_row import make_rows

    approach = -generate_views(300)[rng.integers(0, 30, n)]  # few views: many close pairs
    base = np_vp(approach, rng.uniform(0, np.pi, n))  # continuous angles: no ties at 30 degrees
    rows = make_rows(base, rng.random((n, 3)) * 0.1, np.full(n, 0.05), np.full(n, 0.02), rng.random(n))
    kept = grasp_nms(rows, 0.03, 30.0)
    assert kept.tolist() == _nms_reference(rows, 0.03, 30.0)
    assert 0 < len(kept) < n
    assert grasp_nms(rows[:0]).tolist() == []


def test_collision_mask_uses_finger_and_housing_boxes():
    from fgc_sim.grasp.grasp_row import make_rows

    # A top-down grasp at the origin: grasp x (approach) = -z, y (closing) = +y, z = +x.
    rot = np_vp(np.array([0.0, 0.0, -1.0]), 0.0)
    rows = make_rows(rot[None].repeat(4, 0), np.zeros((4, 3)), np.full(4, 0.04), np.full(4, 0.02), np.ones(4))
    y_axis = rot[:, 1]
    between = np.zeros((1, 3))  # the object between the fingers
    on_finger = 0.027 * y_axis[None] + np.array([0, 0, -0.01])  # inside the finger box
    above_palm = np.array([[0.0, 0.0, 0.12]])  # in the housing (x = -0.12 in the grasp frame)
    far = np.array([[0.3, 0.3, 0.3]])
    cfg = DecodeConfig(voxel_size=0.0)
    for cloud, hit in ((between, False), (on_finger, True), (above_palm, True), (far, False)):
        assert collision_mask(rows[:1], cloud, cfg)[0] == hit
    assert collision_mask(rows, np.concatenate([between, far]), cfg).tolist() == [False] * 4
    # The authors' fractional rule needs more than 0.01 x the boxes' voxel capacity (~5 points here).
    frac = DecodeConfig(voxel_size=0.01, collision_thresh=0.01)
    assert not collision_mask(rows[:1], on_finger, frac)[0]
    assert collision_mask(rows[:1], on_finger, DecodeConfig(voxel_size=0.01))[0]
    # With the executor's 2 cm wider opening the fingers move out 1 cm each side.
    t = cfg.gripper.finger_thickness
    beside = (0.02 + t + 0.004) * y_axis[None] + np.array([0, 0, -0.01])  # just outside at the grasp width
    assert not collision_mask(rows[:1], beside, cfg)[0]
    assert collision_mask(rows[:1], beside, DecodeConfig(voxel_size=0.0, open_margin=0.02))[0]
    assert not collision_mask(rows[:1], on_finger, DecodeConfig(voxel_size=0.0, open_margin=0.02))[0]
    # outer_margin checks the union of both: the finger at the grasp width and the one opened 2 cm wider
    union = DecodeConfig(voxel_size=0.0, outer_margin=0.02)
    assert collision_mask(rows[:1], beside, union)[0] and collision_mask(rows[:1], on_finger, union)[0]
    assert not collision_mask(rows[:1], between, union)[0]
    beyond = (0.02 + t + 0.012) * y_axis[None] + np.array([0, 0, -0.01])  # past the opened finger's outer face
    assert not collision_mask(rows[:1], beyond, union)[0]
    # A point 14 cm up the finger's line (beside the housing) is on the way down from the executor's
    # pre-grasp 10 cm back, beyond GraspNet's 5 cm sweep.
    up_the_path = (0.02 + 0.014) * y_axis[None] + np.array([0, 0, 0.14])
    assert not collision_mask(rows[:1], up_the_path, cfg)[0]
    assert collision_mask(rows[:1], up_the_path, DecodeConfig(voxel_size=0.0, approach_dist=0.10))[0]
    vox = voxelize(np.array([[0.001, 0, 0], [0.002, 0, 0], [0.5, 0, 0]]), 0.01)
    assert len(vox) == 2


def test_recentre_slides_grasps_to_the_middle_of_the_cloud_between_the_fingers():
    from fgc_sim.grasp.grasp_row import make_rows
    from fgc_sim.nets.decode import recentre_rows

    # A 4 cm wide block under a top-down grasp whose seed sits 1.5 cm off its middle along y.
    rot = np_vp(np.array([0.0, 0.0, -1.0]), 0.0)
    y_axis = rot[:, 1]
    g = np.mgrid[-0.02:0.0201:0.004, -0.02:0.0201:0.004, -0.03:0.0001:0.004].reshape(3, -1).T
    block = g[:, 0:1] * rot[:, 2] + g[:, 1:2] * y_axis + g[:, 2:3] * np.array([0, 0, 1.0])
    seed = 0.015 * y_axis
    rows = make_rows(
        rot[None].repeat(2, 0), np.stack([seed, [0.5, 0.5, 0.5]]), np.full(2, 0.03), np.full(2, 0.02), np.ones(2)
    )
    cfg = DecodeConfig(voxel_size=0.0)
    out = recentre_rows(rows, block, cfg)
    np.testing.assert_allclose(out[0, 13:16], [0.0, 0.0, 0.0], atol=1e-6)  # the block's middle
    assert out[0, 1] == pytest.approx(0.04 + cfg.recentre_margin, abs=1e-6)
    np.testing.assert_array_equal(out[1], rows[1])  # nothing between its fingers: unchanged
    np.testing.assert_array_equal(out[:, 4:13], rows[:, 4:13])  # orientation kept
    assert out is not rows and rows[0, 13:16] @ y_axis == pytest.approx(0.015)  # input untouched
    # Off by default; filter_rows applies it before the collision check when asked.
    assert not DecodeConfig().recentre
    kept = filter_rows(rows[:1], block, DecodeConfig(voxel_size=0.0, recentre=True, collision=False))
    np.testing.assert_allclose(kept[0, 13:16], 0.0, atol=1e-6)


def test_deepen_pushes_fingertips_down_to_the_table_and_no_further():
    from fgc_sim.grasp.grasp_row import make_rows
    from fgc_sim.nets.decode import deepen_rows

    # A 2 cm wide, 5 cm tall block standing on a table (z = -0.05), top face at z = 0; a
    # top-down grasp on the top face at depth 0.01 and one far above nothing at depth 0.02.
    rot = np_vp(np.array([0.0, 0.0, -1.0]), 0.0)
    g = np.mgrid[-0.01:0.0101:0.0025, -0.01:0.0101:0.0025, -0.05:0.0001:0.0025].reshape(3, -1).T
    table = np.mgrid[-0.1:0.1001:0.004, -0.1:0.1001:0.004].reshape(2, -1).T
    cloud = np.concatenate([g, np.column_stack([table, np.full(len(table), -0.05)])])
    centres = np.array([[0, 0, 0.0], [0.5, 0.5, 0.5]])
    rows = make_rows(rot[None].repeat(2, 0), centres, np.full(2, 0.05), np.array([0.01, 0.02]), np.ones(2))
    cfg = DecodeConfig(voxel_size=0.0, deepen=0.04)
    out = deepen_rows(rows, cloud, cfg)
    assert out[0, 3] == pytest.approx(0.04) and out[1, 3] == pytest.approx(0.04)  # room for both
    np.testing.assert_array_equal(np.delete(out, 3, axis=1), np.delete(rows, 3, axis=1))
    assert rows[0, 3] == pytest.approx(0.01)  # input untouched
    # The table 3 cm below the top face: the fingertips stop within it (2.5 cm, the deepest free step).
    low = cloud.copy()
    low[len(g) :, 2] = -0.03
    shallow = deepen_rows(rows[:1], np.concatenate([g[g[:, 2] >= -0.03], low[len(g) :]]), cfg)
    assert shallow[0, 3] == pytest.approx(0.025)
    # Off by default; filter_rows applies it to the kept rows when asked.
    assert DecodeConfig().deepen is None
    kept = filter_rows(rows[:1], cloud, DecodeConfig(voxel_size=0.0, deepen=0.03, nms=False))
    assert kept[0, 3] == pytest.approx(0.03)
    with pytest.raises(ValueError, match="deepen"):
        DecodeConfig(deepen=0.5)


def test_turn_to_approach_points_the_gripper_straight_down_and_keeps_the_jaws_direction():
    from fgc_sim.grasp.grasp_row import make_rows
    from fgc_sim.nets.decode import turn_to_approach

    # Two grasps tilted 16 degrees off straight down (about x and about y), at different in-plane
    # angles, and one whose closing axis lies along the new approach (a side grasp).
    tilt = np.deg2rad(16.0)
    approaches = np.array([[0.0, np.sin(tilt), -np.cos(tilt)], [np.sin(tilt), 0.0, -np.cos(tilt)], [1.0, 0.0, 0.0]])
    rot = np.stack([np_vp(approaches[0], 0.3), np_vp(approaches[1], 1.2), np_vp(approaches[2], np.pi / 2)])
    rot[2] = np.column_stack([[1.0, 0, 0], [0, 0, -1.0], [0, 1.0, 0]])  # closing axis straight down
    centres = np.array([[0.1, 0.0, 0.02], [0.3, -0.1, 0.05], [0.2, 0.2, 0.1]])
    widths, depths, scores = np.array([0.04, 0.06, 0.05]), np.array([0.01, 0.02, 0.03]), np.array([0.9, 0.5, 0.1])
    rows = make_rows(rot, centres, widths, depths, scores)
    down = np.array([0.0, 0.0, -1.0])
    out = turn_to_approach(rows, down)
    new = out[:, 4:13].reshape(-1, 3, 3)
    for r in new:
        np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-9)
        assert np.linalg.det(r) == pytest.approx(1.0)
        np.testing.assert_allclose(r[:, 0], down, atol=1e-12)
    # The jaws keep their horizontal direction (the smallest turn), up to normalisation.
    for old, r in zip(rot[:2], new[:2]):
        horizontal = old[:, 1] - old[2, 1] * np.array([0, 0, 1.0])
        np.testing.assert_allclose(r[:, 1], horizontal / np.linalg.norm(horizontal), atol=1e-9)
    # Side grasp: the closing axis was along the new approach; it takes the old approach's direction.
    assert abs(new[2][:, 1] @ np.array([1.0, 0, 0])) < 1e-9 and abs(new[2][:, 1] @ down) < 1e-9
    # Everything but the rotation stays; the input is untouched.
    keep = [0, 1, 2, 3, 13, 14, 15, 16]
    np.testing.assert_array_equal(out[:, keep], rows[:, keep])
    np.testing.assert_array_equal(rows[:, 4:13].reshape(-1, 3, 3), rot)
    assert turn_to_approach(rows[:0], down).shape == (0, 17)


def test_approach_angle_is_measured_from_the_cloud_normal_and_filters_when_asked():
    from fgc_sim.grasp.grasp_row import make_rows
    from fgc_sim.nets.decode import approach_angles

    plane = np.mgrid[-0.05:0.0501:0.005, -0.05:0.0501:0.005].reshape(2, -1).T
    cloud = np.column_stack([plane, np.zeros(len(plane))])  # the table top, normal +z
    tilts = np.deg2rad([0.0, 30.0, 60.0])
    approaches = np.stack([np.zeros(3), np.sin(tilts), -np.cos(tilts)], axis=1)  # down, tilted about x
    rot = np.stack([np_vp(a, 0.0) for a in approaches])
    rows = make_rows(rot, np.zeros((3, 3)), np.full(3, 0.04), np.full(3, 0.02), np.array([3.0, 2.0, 1.0]))
    np.testing.assert_allclose(approach_angles(rows, cloud), [0.0, 30.0, 60.0], atol=1e-4)
    assert DecodeConfig().max_approach_angle is None  # off by default
    kept = filter_rows(rows, cloud, DecodeConfig(collision=False, nms=False, max_approach_angle=45.0))
    np.testing.assert_array_equal(kept, rows[:2])
    with pytest.raises(ValueError, match="max_approach_angle"):
        from fgc_sim.policies.network import NetworkPolicy, policies_dir

        NetworkPolicy(policies_dir() / "fgc-hpm" / "model.pt", max_approach_angle=120)


def test_teacher_views_crop_labelled_seeds_at_their_best_view():
    torch.manual_seed(0)
    sc = box_scene(n_points=1024, n_boxes=2, seed=3)
    lab = prepare_labels(sc.labels)
    net = build_model(_cfg("fgc", True, "cpu", num_points=1024))
    pts = torch.from_numpy(sc.cloud)[None]
    plain = net(pts, labels=[lab])
    assert torch.equal(plain["train_view"], plain["top_view"])  # GraspNet's scheme: the predicted view
    taught = net(pts, labels=[lab], teacher_views=1.0, generator=torch.Generator().manual_seed(0))
    view_t = taught["targets"]["view_score"]
    has = view_t.amax(dim=2) > 0
    assert has.any()
    assert torch.equal(taught["train_view"][has], view_t.argmax(dim=2)[has])
    assert torch.equal(taught["train_view"][~has], taught["top_view"][~has])
    # Every taught seed's RD-head target table holds its best labelled grasp.
    best = taught["targets"]["score"].flatten(2).amax(dim=2)
    torch.testing.assert_close(best[has], view_t.amax(dim=2)[has])


def _box_scene_forward() -> dict:
    """A fresh `cpu` FGC-GraspNet's training forward on a seeded two-box scene (what a loss reads)."""
    torch.manual_seed(0)
    sc = box_scene(n_points=1024, n_boxes=2, seed=3)
    net = build_model(_cfg("fgc", True, "cpu", num_points=1024))
    return net(torch.from_numpy(sc.cloud)[None], labels=[prepare_labels(sc.labels)])


def test_view_positive_weight_scales_only_entries_with_a_grasp():
    end = _box_scene_forward()
    _, plain = compute_loss(end)
    _, heavy = compute_loss(end, LossConfig(view_positive_weight=10.0))
    err = (end["view_score"].detach() - end["targets"]["view_score"]) ** 2
    mask = end["targets"]["label_mask"][..., None].expand_as(err).float()
    w = torch.where(end["targets"]["view_score"] > 0, 10.0, 1.0)
    assert heavy["view"] == pytest.approx(float((err * w * mask).sum() / mask.sum()), rel=1e-5)
    assert heavy["view"] > plain["view"]


def test_listwise_score_ranking_prefers_the_labelled_order_and_ignores_unmatched_seeds():
    """The ranking term is ListNet over a cloud's matched cells: lower when the labelled cells rank first."""
    end = _box_scene_forward()
    _, off = compute_loss(end)
    assert off["score_rank"] == 0.0
    cfg = LossConfig(score_rank_weight=1.0, score_rank_temperature=0.1)
    target, mask = end["targets"]["score"], end["targets"]["label_mask"]
    assert (target[mask] > 0).any()
    good = {**end, "grasp_score": target.clone()}
    bad = {**end, "grasp_score": 1.0 - target}
    _, good_stats = compute_loss(good, cfg)
    _, bad_stats = compute_loss(bad, cfg)
    assert good_stats["score_rank"] < bad_stats["score_rank"]
    # Its value: the cross-entropy of the normalised labelled scores against the softmax.
    t, q = target[0][mask[0]].flatten(), torch.log_softmax(target[0][mask[0]].flatten() / 0.1, 0)
    assert good_stats["score_rank"] == pytest.approx(float(-(t / t.sum() * q).sum()), rel=1e-5)
    # Seeds without targets take no part: their predictions change nothing.
    moved = good["grasp_score"].clone()
    moved[~mask] = 5.0
    _, moved_stats = compute_loss({**end, "grasp_score": moved}, cfg)
    assert moved_stats["score_rank"] == pytest.approx(good_stats["score_rank"], rel=1e-6)
    # The term enters L_post with its weight.
    base, _ = compute_loss(good)
    ranked, _ = compute_loss(good, LossConfig(score_rank_weight=2.0))
    _, t01 = compute_loss(good, LossConfig(score_rank_weight=1.0))
    assert float((ranked - base).detach()) == pytest.approx(LossConfig().beta * 2.0 * t01["score_rank"], rel=1e-4)
    with pytest.raises(ValueError, match="score_rank_temperature"):
        LossConfig(score_rank_temperature=0.0)


def test_slide_targets_reach_label_grasps_along_the_closing_axis():
    """A seed gets a nearby label point's grasp where their offset runs along that cell's closing axis."""
    from fgc_sim.nets.targets import slide_targets

    rot = _yaw_pitch(0.3, -0.2)
    vmap = view_map_for_rotation(torch.tensor(rot, dtype=torch.float32), template_views(300)).numpy()
    v0 = 11
    u0 = int(vmap[v0])
    a0, d0 = 3, 1
    frame = rot @ np_frames(-generate_views(300)[u0])  # the label frame at u0, camera coordinates
    cell = frame @ np_vp(np.array([1.0, 0, 0]), a0 * np.pi / 12)  # cell a0's grasp frame
    seed = np.array([0.0, 0.0, 0.5])
    # point 0 sits 12 mm along cell a0's closing axis, point 1 12 mm along its finger axis (z),
    # which is the closing axis of the cell a quarter turn on, point 2 12 mm along the approach
    points = np.stack([seed + 0.012 * cell[:, 1], seed + 0.012 * cell[:, 2], seed + 0.012 * cell[:, 0]])
    scores = np.full((3, 300, 12, 4), -1.0, dtype=np.float32)
    scores[0, u0, a0, d0] = 0.8
    scores[1, u0, (a0 + 6) % 12, d0] = 0.5
    scores[2, u0, a0, d0 + 1] = 0.9  # reachable by no slide along a closing axis
    obj = ObjectGraspLabels(
        torch.tensor(points, dtype=torch.float32),
        torch.from_numpy(scores),
        torch.from_numpy(np.full((3, 300, 12, 4), 0.04, dtype=np.float32)),
        torch.tensor(rot, dtype=torch.float32),
    )
    lab = prepare_labels(CloudLabels(torch.tensor([0, -1]), [obj]))
    seeds = torch.tensor(np.stack([seed, seed + 1.0]), dtype=torch.float32)
    t = slide_targets(lab, seeds, torch.tensor([0, 1]), torch.tensor([v0, v0]), 12, 4)
    assert t["label_mask"].tolist() == [True, False] and t["objectness"].tolist() == [1, 0]
    assert float(t["score"][0, a0, d0]) == pytest.approx(0.8)
    assert float(t["offset"][0, a0, d0]) == pytest.approx(0.012, abs=1e-5)  # slide 12 mm along y
    a1 = (a0 + 6) % 12
    assert float(t["score"][0, a1, d0]) == pytest.approx(0.5)
    assert abs(float(t["offset"][0, a1, d0])) == pytest.approx(0.012, abs=1e-5)
    assert float(t["score"][0].sum()) == pytest.approx(1.3)  # point 2's grasp is out of reach
    torch.testing.assert_close(t["crop_center"][0], seeds[0])
    np.testing.assert_allclose(t["crop_rot"][0].numpy(), frame, atol=1e-5)


def test_decode_slides_grasps_by_the_predicted_centre_offset():
    end = _fake_end(True)
    s = end["grasp_score"].shape[1]
    plain = raw_grasps(end, cfg=DecodeConfig())[0]
    end["grasp_offset"] = torch.full((1, s, 12, 4), 0.01)
    slid = raw_grasps(end, cfg=DecodeConfig())[0]
    assert len(plain) == len(slid) > 0
    np.testing.assert_array_equal(plain[:, :13], slid[:, :13])  # same grasps, same order
    closing = plain[:, 4:13].reshape(-1, 3, 3)[:, :, 1]
    np.testing.assert_allclose(slid[:, 13:16] - plain[:, 13:16], 0.01 * closing, atol=1e-6)


def test_template_frame_reindexes_cells_to_the_same_grasps():
    """A cell moved to the template frame decodes to the label's grasp (within half a class, up to a half turn)."""
    from fgc_sim.nets.geometry import rot_x
    from fgc_sim.nets.targets import to_template_frame

    template = torch.tensor(np_frames(-generate_views(300)[40]), dtype=torch.float32)[None]
    phi = torch.tensor(2 * np.pi / 12 + 0.05)  # two classes and a bit
    label = template @ rot_x(phi)[None]
    table = torch.zeros(1, 12, 4)
    offset = torch.zeros(1, 12, 4)
    table[0, 11, 2], offset[0, 11, 2] = 0.7, 0.01  # wraps past pi: 11 + 2 = 13 -> class 1, closing axis flipped
    table[0, 4, 0], offset[0, 4, 0] = 0.3, -0.02  # 4 + 2 = 6, no wrap
    frame, (t2, o2) = to_template_frame(label, template, table, offset)
    torch.testing.assert_close(frame, template)
    assert float(t2[0, 1, 2]) == pytest.approx(0.7) and float(o2[0, 1, 2]) == pytest.approx(-0.01)
    assert float(t2[0, 6, 0]) == pytest.approx(0.3) and float(o2[0, 6, 0]) == pytest.approx(-0.02)
    assert float(t2.sum()) == pytest.approx(1.0)
    for a_label, a_tmpl, flip in ((11, 1, True), (4, 6, False)):
        g_label = label[0] @ rot_x(torch.tensor(a_label * np.pi / 12))
        g_tmpl = template[0] @ rot_x(torch.tensor(a_tmpl * np.pi / 12))
        # same approach; closing axes within half a class (7.5 deg), reversed where the class wrapped
        cos = float(g_label[:, 1] @ g_tmpl[:, 1])
        assert (-cos if flip else cos) > np.cos(np.radians(7.5))
        torch.testing.assert_close(g_label[:, 0], g_tmpl[:, 0])


@pytest.mark.slow
def test_compiled_dense_layers_give_the_eager_loss_and_gradients():
    """``compile_dense`` is a speed option only: same parameters, same loss, same gradients;
    every dense module runs compiled (none left eager past Dynamo's recompile limit)."""
    from torch._dynamo.utils import counters

    sc = box_scene(n_points=1024, n_boxes=2, seed=3)
    lab = prepare_labels(sc.labels)
    torch.manual_seed(0)
    net = build_model(_cfg("fgc", True, "cpu", num_points=1024)).train()
    pts = torch.from_numpy(sc.cloud)[None].repeat(2, 1, 1)

    def loss_and_grads():
        torch.manual_seed(1)
        net.zero_grad()
        loss, _ = compute_loss(net(pts, labels=[lab, sc.labels]))
        loss.backward()
        return loss.detach(), {n: p.grad.clone() for n, p in net.named_parameters()}

    eager_loss, eager_grads = loss_and_grads()
    names = [n for n, _ in net.named_parameters()]
    counters.clear()
    net.compile_dense()
    assert [n for n, _ in net.named_parameters()] == names
    compiled_loss, compiled_grads = loss_and_grads()
    assert not counters["frames"].get("recompile_limit_hit") and not any(
        "limit" in k for k in counters["unimplemented"]
    )
    assert counters["stats"]["unique_graphs"] >= len(net.dense_modules())
    assert torch.allclose(compiled_loss, eager_loss, rtol=1e-4, atol=1e-5)
    # Float32 reassociation, amplified by BatchNorm's backward on a batch of 2: about 0.5 % of the
    # gradient's norm overall, up to about 1 % per tensor. Biases in front of a BatchNorm have a
    # gradient of zero up to rounding (1e-8), which is all they differ by.
    flat = torch.cat([eager_grads[n].flatten() for n in names])
    diff = torch.cat([(compiled_grads[n] - eager_grads[n]).flatten() for n in names])
    assert diff.norm() < 0.02 * flat.norm()
    for n in names:
        g = eager_grads[n].norm()
        if g > 1e-4 * flat.norm():
            assert (compiled_grads[n] - eager_grads[n]).norm() < 0.05 * g, n
    net.uncompile_dense()
    assert torch.allclose(loss_and_grads()[0], eager_loss, rtol=1e-5, atol=1e-6)


@pytest.mark.slow
def test_compiled_training_follows_the_batchnorm_schedule_without_recompiling():
    """The training schedule changes every BatchNorm's momentum at every step. Compiled code
    must not recompile for it (it did: each BatchNorm at each step, until Dynamo's limit sent
    it back to eager and a compiled run was slower than an eager one), and its running
    statistics must follow the schedule as eager code's do."""
    import copy

    from torch._dynamo.utils import counters

    from fgc_sim.training.schedule import StepSchedule, batchnorm_layers

    sc = box_scene(n_points=1024, n_boxes=2, seed=3)
    torch.manual_seed(0)
    eager = build_model(_cfg("fgc", False, "cpu", num_points=1024)).train()
    compiled = copy.deepcopy(eager)
    compiled.compile_dense()
    pts = torch.from_numpy(sc.cloud)[None].repeat(2, 1, 1)
    schedule = StepSchedule(total_steps=4)
    counters.clear()
    graphs = []
    for step in range(4):
        for net in (eager, compiled):
            schedule.apply(net, torch.optim.SGD(net.parameters(), lr=0.0), step)
            torch.manual_seed(step)
            compute_loss(net(pts, labels=[sc.labels, sc.labels]))[0].backward()
        graphs.append(counters["stats"]["unique_graphs"])
    assert graphs[1:] == graphs[:1] * 3, f"graphs compiled after each step: {graphs}"
    assert len({m.momentum for m in batchnorm_layers(compiled)}) == 1
    for a, b in zip(batchnorm_layers(eager), batchnorm_layers(compiled)):
        assert int(a.num_batches_tracked) == int(b.num_batches_tracked) == 4
        torch.testing.assert_close(b.running_mean, a.running_mean, rtol=1e-3, atol=1e-4)
        torch.testing.assert_close(b.running_var, a.running_var, rtol=1e-3, atol=1e-4)
    assert set(compiled.state_dict()) == set(eager.state_dict())  # the momentum tensor is not saved
