"""Training pipeline end to end on a tiny dataset: train, resume, load as a policy, AP."""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch

import fgc_sim
from fgc_sim.data.generate import DatasetConfig, generate_dataset
from fgc_sim.evaluation.ap import evaluate_ap, precision_at_k
from fgc_sim.grasp.grasp_row import parse_row
from fgc_sim.nets.decode import DecodeConfig
from fgc_sim.nets.model import load_checkpoint
from fgc_sim.policies.network import NetworkPolicy
from fgc_sim.training.trainer import TrainConfig, train

TINY = DatasetConfig(
    train_scenes=1,
    test_scenes=1,
    views_per_scene=2,
    objects_per_scene=(2, 2),
    points_per_view=6000,
    per_family_train=1,
    per_family_similar=1,
    per_family_novel=1,
    label_points=20,
)


@pytest.fixture(scope="module")
def tiny_data(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("data")
    generate_dataset(root, TINY, progress=False)
    return root


@pytest.fixture(scope="module")
def trained(tiny_data: Path, tmp_path_factory) -> Path:
    torch.set_num_threads(2)
    out = tmp_path_factory.mktemp("run")
    train(TrainConfig(data=str(tiny_data), epochs=2, labels="hpm"), out, progress=False)
    return out


def test_training_writes_checkpoint_logs_and_resumes(trained: Path, tiny_data: Path):
    summary = json.loads((trained / "summary.json").read_text())
    assert summary["epochs_done"] == 2 and summary["steps"] == 2 and np.isfinite(summary["final_loss"])
    assert (trained / "loss.png").is_file() and (trained / "loss.csv").read_text().count("\n") == 3
    before = (trained / "model.pt").read_bytes()
    again = train(TrainConfig(data=str(tiny_data), epochs=2, labels="hpm"), trained, progress=False)
    assert again["steps"] == 2  # resumed at the end: nothing more to do
    with pytest.raises(ValueError, match="different configuration"):
        train(TrainConfig(data=str(tiny_data), epochs=2, labels="fcm"), trained, progress=False)
    assert len(before) < 8_000_000  # shipped checkpoints stay small


def test_a_run_started_before_a_field_existed_resumes_at_its_default(trained: Path, tiny_data: Path, tmp_path: Path):
    """A last.pt whose stored config lacks a later field resumes when the field is at its default."""
    import shutil

    run = tmp_path / "old_run"
    shutil.copytree(trained, run)
    ckpt = torch.load(run / "last.pt", weights_only=False)
    del ckpt["train_config"]["score_rank_weight"]  # as written before the field existed
    torch.save(ckpt, run / "last.pt")
    again = train(TrainConfig(data=str(tiny_data), epochs=2, labels="hpm"), run, progress=False)
    assert again["steps"] == 2
    with pytest.raises(ValueError, match="different configuration"):
        train(TrainConfig(data=str(tiny_data), epochs=2, labels="hpm", score_rank_weight=1.0), run, progress=False)


def test_trained_checkpoint_plans_valid_world_rows(trained: Path):
    policy = NetworkPolicy(trained / "model.pt", top_k=20)
    env = gym.make(fgc_sim.SINGLE_ID)
    obs, _ = env.reset(seed=0, options={"object_id": 58})
    policy.reset(env.unwrapped, seed=0)
    rows = policy.plan(obs)
    env.close()
    assert rows.ndim == 2 and rows.shape[1] == 17 and len(rows) <= 20
    assert np.all(np.diff(rows[:, 0]) <= 0)
    for row in rows:
        parse_row(row)


def test_more_passes_and_views_widen_the_candidate_pool(trained: Path, tmp_path: Path):
    """passes / views_per_seed pool more candidates; 1 / 1 is the plain single-pass decode."""
    env = gym.make(fgc_sim.SINGLE_ID)
    obs, _ = env.reset(seed=0, options={"object_id": 58})
    env.close()
    # Two training steps leave objectness at "background" and widths near 0 everywhere:
    # push them to "object" and 5 cm so that every seed yields a candidate.
    net = load_checkpoint(str(trained / "model.pt"))
    a, d = net.cfg.num_angle, net.cfg.num_depth
    with torch.no_grad():
        net.approach_net.net[-1].bias[1] += 100.0
        net.operation.net[-1].bias[a * d + a : a * d + a + d] = 0.05
    checkpoint = tmp_path / "model.pt"
    torch.save(net.checkpoint(), checkpoint)
    rows = {}
    for passes, views in ((1, 1), (3, 2)):
        policy = NetworkPolicy(checkpoint, passes=passes, views_per_seed=views)
        policy.decode_config = DecodeConfig(nms=False, collision=False, top_k=None)  # the whole pool
        rows[passes, views] = policy.plan(obs)
    plain, wide = rows[1, 1], rows[3, 2]
    assert len(plain) > 0 and len(wide) > len(plain)
    # The first pass draws the same subsample, so the plain candidates are all in the pool.
    assert {tuple(np.round(r, 9)) for r in plain} <= {tuple(np.round(r, 9)) for r in wide}
    for row in wide:
        parse_row(row)
    first = NetworkPolicy(checkpoint, passes=3, views_per_seed=2).plan(obs)
    np.testing.assert_array_equal(first, NetworkPolicy(checkpoint, passes=3, views_per_seed=2).plan(obs))
    with pytest.raises(ValueError, match="passes"):
        NetworkPolicy(checkpoint, passes=0)
    # min_downward keeps exactly the pooled grasps whose approach points at least that far down
    down = -wide[:, 10]  # row field R[2][0]: the world z of the approach (R's first column)
    levels = np.unique(np.round(down, 6))
    assert len(levels) > 1  # the pool holds approaches of several steepnesses
    mid = len(levels) // 2
    threshold = float(levels[mid - 1] + levels[mid]) / 2  # between two steepnesses: some pass, some do not
    steep = NetworkPolicy(checkpoint, passes=3, views_per_seed=2, min_downward=threshold)
    steep.decode_config = DecodeConfig(nms=False, collision=False, top_k=None)
    kept = steep.plan(obs)
    assert len(kept) == int((down >= threshold).sum()) and 0 < len(kept) < len(wide)
    assert np.all(-kept[:, 10] >= threshold)
    with pytest.raises(ValueError, match="min_downward"):
        NetworkPolicy(checkpoint, min_downward=2.0)
    # prefer_downward drops nothing: the same grasps, the steep ones first, each tier best-scored first
    prefer = NetworkPolicy(checkpoint, passes=3, views_per_seed=2, prefer_downward=threshold)
    prefer.decode_config = DecodeConfig(nms=False, collision=False, top_k=None)
    ranked = prefer.plan(obs)
    n_steep = len(kept)
    assert len(ranked) == len(wide)
    assert np.all(-ranked[:n_steep, 10] >= threshold) and np.all(-ranked[n_steep:, 10] < threshold)
    np.testing.assert_allclose(ranked[:n_steep], kept)
    others = wide[down < threshold]
    np.testing.assert_allclose(ranked[n_steep:, 1:], others[:, 1:])  # the same rows in the same order
    assert ranked[n_steep:, 0].max() < ranked[:n_steep, 0].min()
    shift = ranked[n_steep:, 0] - others[:, 0]  # one constant, and never upwards
    assert np.ptp(shift) < 1e-9 and shift[0] <= 0
    with pytest.raises(ValueError, match="prefer_downward"):
        NetworkPolicy(checkpoint, prefer_downward=-1.5)
    # snap_vertical turns exactly the grasps at least that steep to straight down, about their
    # centre; the others, and every centre, width and depth, stay as they were
    snap = NetworkPolicy(checkpoint, passes=3, views_per_seed=2, snap_vertical=threshold)
    snap.decode_config = DecodeConfig(nms=False, collision=False, top_k=None)
    snapped = snap.plan(obs)
    assert len(snapped) == len(wide)
    turned = -snapped[:, 10] > 1 - 1e-6
    assert turned.sum() == n_steep
    np.testing.assert_allclose(snapped[:, [1, 2, 3, 13, 14, 15]], wide[:, [1, 2, 3, 13, 14, 15]])
    np.testing.assert_allclose(np.sort(snapped[~turned, 4:13], axis=0), np.sort(wide[down < threshold, 4:13], axis=0))
    with pytest.raises(ValueError, match="snap_vertical"):
        NetworkPolicy(checkpoint, snap_vertical=1.5)


def test_training_samples_follow_the_table_cut(tiny_data: Path):
    """With min_height set, every sampled input point lies above the table in the world frame."""
    from fgc_sim.data.generate import read_shard
    from fgc_sim.training.data import ShardViews

    heights = {}
    for cut in (None, 0.004):
        views = ShardViews(tiny_data, "train", "hpm", 3000, seed=0, min_height=cut)
        sample = views.sample(0)
        cam = read_shard(views.shards[0])["camera_poses"][sample.view]
        heights[cut] = sample.points.numpy().astype(np.float64) @ cam[:3, :3].T[:, 2] + cam[2, 3]
    assert np.all(heights[0.004] > 0.004)
    assert np.mean(heights[None] <= 0.004) > 0.2  # the uncut cloud is mostly table


def test_a_network_with_input_normals_trains_and_plans(tiny_data: Path, tmp_path: Path):
    """``--input-normals``: training samples carry unit normals facing the camera (the bank's cached
    neighbour sets under augmentation and noise), the run trains, and its checkpoint plans rows."""
    from fgc_sim.nets.input_cloud import network_input
    from fgc_sim.training.data import ShardViews

    views = ShardViews(tiny_data, "train", "hpm", 3000, seed=0, bank=2, augment=True, depth_noise=True, normals=True)
    for epoch, keys in ((0, 1), (2, 1), (1, 2)):  # epoch 2 reuses epoch 0's subsample and neighbour sets
        x = views.sample(1, epoch).points.numpy()
        assert x.shape == (3000, 6) and len(views._normal_neighbours) == keys
        np.testing.assert_allclose(np.linalg.norm(x[:, 3:], axis=1), 1.0, atol=1e-5)
        assert (np.einsum("ij,ij->i", x[:, 3:], -x[:, :3]) >= 0).all()  # towards the camera at the origin
        fresh = network_input(x[:, :3], True)[:, 3:]  # neighbours found anew on these noisy, moved points
        assert np.median(np.einsum("ij,ij->i", x[:, 3:], fresh)) > 0.99
    unbanked = ShardViews(tiny_data, "train", "hpm", 3000, seed=0, bank=0, augment=True, depth_noise=True, normals=True)
    x = unbanked.sample(1, 0).points.numpy()  # fresh subsamples: neighbour sets found per sample, none cached
    assert not unbanked._normal_neighbours
    assert np.median(np.einsum("ij,ij->i", x[:, 3:], network_input(x[:, :3], True)[:, 3:])) > 0.99
    cfg = TrainConfig(data=str(tiny_data), epochs=1, labels="hpm", input_normals=True, bank=2, augment=True)
    summary = train(cfg, tmp_path / "run", progress=False)
    assert np.isfinite(summary["final_loss"])
    policy = NetworkPolicy(tmp_path / "run" / "model.pt", top_k=10, passes=1)
    assert policy.model.cfg.input_normals
    env = gym.make(fgc_sim.SINGLE_ID)
    obs, _ = env.reset(seed=0, options={"object_id": 58})
    policy.reset(env.unwrapped, seed=0)
    rows = policy.plan(obs)
    env.close()
    assert rows.ndim == 2 and rows.shape[1] == 17 and len(rows) <= 10  # two steps: few rows, if any
    for row in rows:
        parse_row(row)


def test_default_passes_decode_the_paper_seed_count():
    from fgc_sim.nets.config import make_config
    from fgc_sim.policies.network import PAPER_SEEDS, default_passes

    assert PAPER_SEEDS == make_config("fgc", "paper").num_seed
    assert default_passes(make_config("fgc", "paper").num_seed) == 1
    assert default_passes(make_config("fgc", "cpu").num_seed) == 4
    assert default_passes(make_config("baseline", "cpu").num_seed) == 4
    assert default_passes(4096) == 1


def test_ap_on_test_splits(tiny_data: Path, trained: Path):
    res = evaluate_ap(NetworkPolicy(trained / "model.pt"), tiny_data, progress=False)
    assert set(res) == {"test_seen", "test_similar", "test_novel"}
    assert all(0.0 <= r["mAP"] <= 100.0 and r["views"] == 2 for r in res.values())


def test_label_lookup_finds_the_labels_own_grasps(tiny_data: Path):
    """Ground-truth rows built from the labels score their own label and hit every level."""
    from fgc_sim.data.generate import read_shard
    from fgc_sim.evaluation.ap import HIT_LEVELS, dataset_label_params, label_hits, label_scores, shard_labels
    from fgc_sim.grasp.scene_labels import grasp_rows

    shard = read_shard(sorted((tiny_data / "test_seen").glob("scene_*.npz"))[0])
    scene = shard_labels(shard, dataset_label_params(tiny_data))
    rows = grasp_rows(scene.objects[0], scene.poses[0], "hpm", collision=scene.collisions[0])[:40]
    assert len(rows) > 0
    np.testing.assert_allclose(label_scores(rows, scene, "hpm"), rows[:, 0], atol=1e-6)
    assert label_hits(rows, scene, "hpm").all() and label_hits(rows, scene, "hpm").shape == (len(rows), len(HIT_LEVELS))
    turned = rows.copy()  # the same grasps approached from the opposite side: a different view cell
    turned[:, 4:13] = (rows[:, 4:13].reshape(-1, 3, 3) * np.array([-1.0, -1.0, 1.0])).reshape(-1, 9)
    hits = label_hits(turned, scene, "hpm")
    assert hits[:, :2].all()  # same label points, still graspable
    assert np.all(hits[:, 1:] <= hits[:, :-1])  # each level implies the looser one before it
    np.testing.assert_array_equal(hits[:, 4], label_scores(turned, scene, "hpm") > 0)
    away = rows.copy()
    away[:, 13:16] += 1.0  # a metre off: no label point near
    assert not label_hits(away, scene, "hpm").any() and not label_scores(away, scene, "hpm").any()


def test_mesh_rescoring_agrees_with_the_labels_on_their_own_grasps(tiny_data: Path):
    """Label-grid grasps re-evaluated on the meshes in the scene get their lookup scores, collisions included.

    The rows carry their label widths, so the fingers re-evaluated at the row's own width
    stand where the labels put them."""
    from fgc_sim.data.generate import read_shard
    from fgc_sim.evaluation.ap import dataset_label_params, label_scores, mesh_scores, shard_labels
    from fgc_sim.grasp.scene_labels import grasp_rows

    shard = read_shard(sorted((tiny_data / "test_seen").glob("scene_*.npz"))[0])
    scene = shard_labels(shard, dataset_label_params(tiny_data), meshes=True)
    rng = np.random.default_rng(0)
    rows = []
    for lab, pose in zip(scene.objects, scene.poses):
        own = grasp_rows(lab, pose, "hpm")  # free of self-collision; table and neighbours not yet checked
        rows.append(own[rng.choice(len(own), min(60, len(own)), replace=False)])
    rows = np.concatenate(rows)
    for metric in ("hpm", "fcm"):
        lookup = label_scores(rows, scene, metric)
        assert (lookup > 0).any() and (lookup == 0).any()  # both free and scene-colliding grasps are in the test
        np.testing.assert_allclose(mesh_scores(rows, scene, metric), lookup, atol=2e-3)
    away = rows.copy()
    away[:, 13:16] += 1.0
    assert not mesh_scores(away, scene, "hpm").any()
    shallow = rows.copy()
    shallow[:, 3] = 0.0  # no depth: not a grasp, scores 0 instead of raising mid-evaluation
    assert not mesh_scores(shallow, scene, "hpm").any()
    shut = rows.copy()
    shut[:, 1] = 0.0  # no opening: not a grasp either
    assert not mesh_scores(shut, scene, "hpm").any()
    with pytest.raises(ValueError, match="without meshes"):
        mesh_scores(rows, shard_labels(shard, dataset_label_params(tiny_data)), "hpm")


def test_label_ceiling_rows_are_the_seen_labels_best_first(tiny_data: Path):
    """The ceiling's rows are feasible label grasps at points the camera sees, NMS-separated, best first."""
    from scipy.spatial import cKDTree

    from fgc_sim.data.generate import read_shard
    from fgc_sim.evaluation.ap import (
        MATCH_RADIUS,
        dataset_label_params,
        label_ceiling_rows,
        label_scores,
        shard_labels,
        view_observation,
    )
    from fgc_sim.nets.decode import grasp_nms

    shard = read_shard(sorted((tiny_data / "test_seen").glob("scene_*.npz"))[0])
    scene = shard_labels(shard, dataset_label_params(tiny_data))
    cloud = view_observation(shard, 0)["points"].astype(np.float64)
    rows = label_ceiling_rows(scene, cloud, "hpm")
    assert 0 < len(rows) <= 50
    assert np.all(np.diff(rows[:, 0]) <= 0)  # best label score first
    np.testing.assert_allclose(label_scores(rows, scene, "hpm"), rows[:, 0], atol=1e-6)  # feasible, scored as labelled
    assert (rows[:, 0] > 0).all()
    assert len(grasp_nms(rows)) == len(rows)  # already NMS-separated
    assert (cKDTree(cloud).query(rows[:, 13:16])[0] <= MATCH_RADIUS).all()  # only points the camera sees
    assert len(label_ceiling_rows(scene, cloud + 1.0, "hpm")) == 0  # a cloud a metre off sees no label point
    assert len(label_ceiling_rows(scene, cloud, "hpm", top_k=3)) == min(3, len(rows))


def test_ap_with_mesh_scoring(tiny_data: Path, trained: Path):
    res = evaluate_ap(
        NetworkPolicy(trained / "model.pt"), tiny_data, splits=("test_seen",), progress=False, scoring="mesh"
    )
    assert 0.0 <= res["test_seen"]["mAP"] <= 100.0 and res["test_seen"]["views"] == 2
    with pytest.raises(ValueError, match="unknown scoring"):
        evaluate_ap(NetworkPolicy(trained / "model.pt"), tiny_data, scoring="dexnet")


def test_precision_keeps_k_as_denominator():
    p = precision_at_k(np.array([0.9, 0.0]), 0.5, top_k=4)
    np.testing.assert_allclose(p, [1.0, 0.5, 1 / 3, 0.25])


def test_model_card_records_the_training_scheme(trained: Path, tiny_data: Path, tmp_path: Path):
    from fgc_sim.training.model_card import ship

    dest = ship(trained, tmp_path / "fgc-hpm", "fgc-hpm", ["fgc-sim-train --epochs 2"], tiny_data)
    card = (dest / "README.md").read_text()
    assert (dest / "model.pt").read_bytes() == (trained / "model.pt").read_bytes()
    assert "fgc-sim-train --epochs 2" in card and "**HPM** labels" in card
    assert "50% of labelled seeds at their best labelled view" in card  # TrainConfig default
    assert "| view loss | MSE, targets > 0 weighted 10x |" in card
    assert "| seed-to-label matching | nearest label point of the seed's object within 10 mm |" in card
    assert "| seed features | FP2 output (GraspNet's) |" in card
    ap = {"test_seen": {"mAP": 12.345, "AP0.3": 1.0, "AP0.7": 0.5, "views": 4}}
    card = (ship(trained, tmp_path / "fgc-hpm", "fgc-hpm", [], tiny_data, ap={"mesh": ap}) / "README.md").read_text()
    assert "| AP test_seen (HPM ground truth, mesh) | mAP 12.35, AP0.3 1.00, AP0.7 0.50 (4 views) |" in card
    assert "decode variant" not in card  # fgc-hpm has none; fgc-wide-hpm has its -steep variant
    card = (ship(trained, tmp_path / "wide", "fgc-wide-hpm", [], tiny_data) / "README.md").read_text()
    assert "Registered decode variant `fgc-wide-hpm-steep`: these weights with `prefer_downward=0.95`" in card


def test_match_radius_must_be_a_positive_distance():
    assert TrainConfig(match_radius=0.005).match_radius == 0.005
    for bad in (0.0, -0.01, float("nan")):
        with pytest.raises(ValueError, match="match_radius"):
            TrainConfig(match_radius=bad)


def test_ap_cli_keep_adds_rows_and_refuses_other_settings(tiny_data: Path, tmp_path: Path):
    from fgc_sim.cli import ap as ap_cli
    from fgc_sim.policies import registry
    from fgc_sim.policies.base import BasePolicy, empty_plan

    class NoGrasp(BasePolicy):
        name = "no-grasp"

        def plan(self, observation):
            return empty_plan()

    registry.register("no-grasp-test", NoGrasp)
    out = tmp_path / "ap"
    base = ["--data", str(tiny_data), "--out", str(out)]
    assert ap_cli.main([*base, "--policies", "random"]) == 0
    assert ap_cli.main([*base, "--policies", "no-grasp-test", "--keep"]) == 0
    saved = json.loads((out / "ap.json").read_text())
    assert list(saved["results"]) == ["random", "no-grasp-test"]
    assert saved["results"]["no-grasp-test"]["test_seen"]["mAP"] == 0.0
    assert saved["commands"]["random"] != saved["commands"]["no-grasp-test"]
    table = (out / "table_ap.md").read_text()
    assert "| random |" in table and "| no-grasp-test |" in table and "Commands" in table
    assert ap_cli.main([*base, "--policies", "random", "--keep", "--metric", "fcm"]) == 2  # other ground truth
    assert ap_cli.main([*base, "--policies", "random", "--keep", "--scoring", "mesh"]) == 2  # other scoring
    assert ap_cli.main([*base, "--policies", "random", "--keep", "--policy-arg", "no_such_arg=1"]) == 2
    assert ap_cli.main([*base, "--policies", "random", "--keep", "--policy-arg", "not-a-pair"]) == 2
    assert json.loads((out / "ap.json").read_text()) == saved  # nothing lost


def test_model_card_train_command_reproduces_the_run_config():
    """The card's ``fgc-sim-train`` line parses back to the run's model, labels and architecture flags."""
    import shlex

    from fgc_sim.cli.train import build_parser
    from fgc_sim.training.model_card import train_command

    run = TrainConfig(
        epochs=12,
        seed=3,
        seed_sa1_skip=True,
        lr=5e-4,
        steps=900,
        matching="any_object",
        visible_radius=0.01,
        rd_targets="soft",
        bank=4,
        augment=True,
        bn_recalibration=16,
        threads=1,
    )
    tc = {**asdict(run), "depth_classification": False}
    args = build_parser().parse_args(shlex.split(train_command(tc, "runs/x"))[1:])
    assert (args.model, args.labels, args.epochs, args.seed) == ("fgc", tc["labels"], 12, 3)
    assert args.no_depth and args.seed_sa1_skip and str(args.out) == "runs/x"
    from fgc_sim.cli.train import config_from_args

    again = asdict(config_from_args(args))
    machine = ("data", "threads", "device", "max_minutes")  # where a run ran, not what it learned
    assert {k: v for k, v in again.items() if k not in machine} == {k: v for k, v in tc.items() if k not in machine}
    with pytest.raises(ValueError, match="lr"):
        train_command({**tc, "lr": None}, "runs/x")


def test_model_card_cli_ships_a_run_with_its_ap_and_names_a_missing_row(
    trained: Path, tiny_data: Path, tmp_path: Path, capsys, monkeypatch
):
    """``python -m fgc_sim.training.model_card`` writes nothing when an ap.json lacks the policy's row;
    a dataset folder given relative (``data/sim-real-x8``) is the one its commands name."""
    from fgc_sim.training.model_card import main

    row = {"test_seen": {"mAP": 7.0, "AP0.3": 8.0, "AP0.7": 2.0, "views": 4}}
    ap = tmp_path / "ap.json"
    ap.write_text(json.dumps({"scoring": "mesh", "results": {"other": row}}))
    dest = tmp_path / "card"
    args = ["--run", str(trained), "--name", "fgc-hpm", "--data", str(tiny_data), "--ap", str(ap), "--dest", str(dest)]
    assert main(args) == 2 and "no row named 'fgc-hpm'" in capsys.readouterr().err and not dest.exists()
    ap.write_text(json.dumps({"scoring": "mesh", "results": {"fgc-hpm": row}}))
    assert main(args) == 0
    card = (dest / "README.md").read_text()
    assert (
        "--epochs 2 --data data/sim --out runs/fgc-hpm" in card
        and "| AP test_seen (HPM ground truth, mesh) | mAP 7.00" in card
    )
    monkeypatch.chdir(tiny_data.parent)
    relative = ["--run", str(trained), "--name", "fgc-hpm", "--data", tiny_data.name, "--dest", str(tmp_path / "card2")]
    assert main(relative) == 0
    card = (tmp_path / "card2" / "README.md").read_text()
    assert f"fgc-sim-dataset --out {tiny_data.name} " in card and f"--data {tiny_data.name} --out runs/fgc-hpm" in card
    renamed = [*relative[:-1], str(tmp_path / "card3"), "--ap", str(ap), "--ap-row", "fgc-hpm"]
    renamed[3] = "fgc-wide-hpm"  # shipped under another name than the one its AP row was written under
    assert (
        main(renamed) == 0
        and "| AP test_seen (HPM ground truth, mesh) | mAP 7.00" in (tmp_path / "card3" / "README.md").read_text()
    )


def test_step_schedule_follows_the_run_length_not_the_epoch():
    """lr steps at 8/18, 12/18, 16/18 of the steps; BN momentum halves every 1/9 of the run, floored."""
    from fgc_sim.training.schedule import StepSchedule

    for total in (144, 12_800):
        s = StepSchedule(total_steps=total, lr=1e-3)
        assert s.lr_at(0) == pytest.approx(1e-3) and s.lr_at(round(total * 8 / 18) - 1) == pytest.approx(1e-3)
        assert s.lr_at(round(total * 8 / 18)) == pytest.approx(1e-4) and s.lr_at(total - 1) == pytest.approx(1e-6)
        assert s.bn_momentum_at(0) == pytest.approx(0.5)
        assert s.bn_momentum_at(total // 9) == pytest.approx(0.25, rel=0.05)
        # the per-epoch formula on 8-step epochs hit its 0.001 floor at step 144; by steps it is still 0.5 * 2^-1
        assert s.bn_momentum_at(total // 2) > 0.01
    assert StepSchedule(total_steps=100).bn_momentum_at(99) == pytest.approx(0.01)


def test_snapshots_are_the_weights_along_the_run_and_change_nothing(tiny_data: Path, tmp_path: Path):
    """``snapshot_every`` writes policy-loadable checkpoints every N steps; the run they come from
    trains exactly as one without them, and resumes under another ``snapshot_every``."""
    from fgc_sim.training.trainer import snapshot_path

    cfg = TrainConfig(data=str(tiny_data), steps=4, threads=1)
    train(cfg, tmp_path / "plain", progress=False)
    train(TrainConfig(**{**asdict(cfg), "snapshot_every": 2}), tmp_path / "snap", progress=False)
    assert sorted(p.name for p in (tmp_path / "snap" / "snapshots").iterdir()) == ["step_0000002.pt", "step_0000004.pt"]
    final = load_checkpoint(str(tmp_path / "plain" / "model.pt")).state_dict()
    for key, value in load_checkpoint(str(tmp_path / "snap" / "model.pt")).state_dict().items():
        torch.testing.assert_close(value, final[key], rtol=0, atol=0)  # snapshots do not touch training
    last = load_checkpoint(str(snapshot_path(tmp_path / "snap", 4))).state_dict()
    for key, value in last.items():  # no bn_recalibration: the last snapshot is model.pt's weights
        torch.testing.assert_close(value, final[key], rtol=0, atol=0)
    first = load_checkpoint(str(snapshot_path(tmp_path / "snap", 2))).state_dict()
    assert any(not torch.equal(first[k], last[k]) for k in last)
    assert NetworkPolicy(snapshot_path(tmp_path / "snap", 2)).model.cfg.preset == "cpu"
    # a run resumes under another snapshot_every (it changes what is written, not what is trained)
    more = train(TrainConfig(**{**asdict(cfg), "snapshot_every": 3}), tmp_path / "snap", progress=False)
    assert more["steps"] == 4
    with pytest.raises(ValueError, match="snapshot_every"):
        TrainConfig(data=str(tiny_data), snapshot_every=-1)


def test_saved_batchnorm_statistics_equal_a_fresh_estimate_on_training_batches(tiny_data: Path, tmp_path: Path):
    """model.pt's running mean / variance are the average batch statistics of the recalibration batches."""
    from fgc_sim.training.data import ShardViews
    from fgc_sim.training.schedule import batchnorm_layers
    from fgc_sim.training.trainer import BatchMaker, _step_generator, recalibration_batches

    cfg = TrainConfig(data=str(tiny_data), steps=6, bank=2, augment=True, bn_recalibration=3, threads=1)
    train(cfg, tmp_path, progress=False)
    saved = load_checkpoint(str(tmp_path / "model.pt"))
    fresh = load_checkpoint(str(tmp_path / "model.pt")).train()
    layers = batchnorm_layers(fresh)
    seen: dict[int, list[tuple[torch.Tensor, torch.Tensor]]] = {id(m.running_mean): [] for m in layers}
    batch_norm = torch.nn.functional.batch_norm

    def record(x, running_mean, *args, **kwargs):  # every BN layer's input, however it is called
        flat = x.transpose(0, 1).reshape(x.shape[1], -1)  # (C, everything else)
        seen[id(running_mean)].append((flat.mean(dim=1), flat.var(dim=1, unbiased=True)))
        return batch_norm(x, running_mean, *args, **kwargs)

    data = ShardViews(tiny_data, "train", "hpm", fresh.cfg.num_points, cfg.seed, bank=cfg.bank, augment=True)
    maker = BatchMaker(fresh, data, torch.device("cpu"))
    with torch.no_grad(), pytest.MonkeyPatch.context() as mp:
        mp.setattr(torch.nn.functional, "batch_norm", record)
        for k, (indices, epoch) in enumerate(recalibration_batches(cfg, len(data), cfg.bn_recalibration)):
            points, labels, nbrs = maker.batch(indices, epoch)
            fresh(
                points, labels, teacher_views=cfg.teacher_views, generator=_step_generator(cfg, k), neighbourhoods=nbrs
            )
    for m_saved, m_fresh in zip(batchnorm_layers(saved), layers):
        stats = seen[id(m_fresh.running_mean)]
        assert len(stats) == cfg.bn_recalibration
        mean = torch.stack([s[0] for s in stats]).mean(dim=0)
        var = torch.stack([s[1] for s in stats]).mean(dim=0)
        torch.testing.assert_close(m_saved.running_mean, mean, rtol=1e-4, atol=1e-5)
        torch.testing.assert_close(m_saved.running_var, var, rtol=1e-3, atol=1e-5)


@pytest.mark.slow
def test_memorisation_of_sixteen_training_views(tmp_path: Path):
    """The newest shipped recipe (fgc-wide-*) fits the 16-view memorisation set: mesh mAP well above zero.

    ``bench/bench_memorisation.py`` is the measurement (800 steps: see docs/experiments/memorisation.md);
    this lower bar catches a pipeline that stops learning (broken targets, BatchNorm, augmentation).
    """
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "bench_memorisation", Path(__file__).parent.parent / "bench" / "bench_memorisation.py"
    )
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    data = tmp_path / "memorise16"
    generate_dataset(data, bench.MEMORISATION_SET, splits=("train",), progress=False)
    cfg = bench.variant_config(list(bench.VARIANTS)[-1], data, steps=800, threads=1)
    train(cfg, tmp_path / "run", progress=False)
    fitted = bench.mesh_map(NetworkPolicy(tmp_path / "run" / "model.pt"), data)
    ceiling = bench.ceiling(data)
    assert ceiling > 80 and fitted > 15, (fitted, ceiling)


def test_model_card_dataset_line_writes_boolean_flags_as_flags():
    from fgc_sim.training.model_card import dataset_command

    line = dataset_command({"train_scenes": 240, "real_objects": True}, "data/sim-real")
    assert line == "fgc-sim-dataset --out data/sim-real --workers 2 --train-scenes 240 --real-objects"
    assert dataset_command({"real_objects": False}) == "fgc-sim-dataset --out data/sim --workers 2"


def test_wide_head_widens_only_the_cpu_rd_head_and_round_trips_through_a_checkpoint(tmp_path: Path):
    from fgc_sim.nets.model import build_model

    narrow, wide = TrainConfig(preset="cpu").net_config(), TrainConfig(preset="cpu", wide_head=True).net_config()
    assert (narrow.crop.nsample, narrow.crop.mlp, narrow.operation_mlp) == (16, (128,), (64, 64))
    assert (wide.crop.nsample, wide.crop.mlp, wide.operation_mlp) == (32, (128, 128), (128, 128))
    assert wide.sa == narrow.sa and wide.fp_mlps == narrow.fp_mlps  # the backbone is the preset's
    torch.manual_seed(0)
    model = build_model(wide).eval()
    torch.save(model.checkpoint(), tmp_path / "model.pt")
    again = load_checkpoint(str(tmp_path / "model.pt")).eval()
    points = torch.rand(1, wide.num_points, 3) * 0.3 + torch.tensor([0.0, 0.0, 0.4])
    with torch.no_grad():
        assert torch.equal(model(points)["grasp_score"], again(points)["grasp_score"])
    with pytest.raises(ValueError, match="wide_head"):
        TrainConfig(preset="paper", wide_head=True)


def test_score_weight_reaches_the_loss():
    assert TrainConfig().loss_config().score_weight == 1.0
    assert TrainConfig(score_weight=7.0).loss_config().score_weight == 7.0


def test_shard_label_cache_holds_the_dense_cleaned_tables_values(tiny_data: Path):
    """The training cache's shared-table form (nets.scene_tables) reads exactly what prepare_labels builds."""
    import numpy as np
    import torch

    from fgc_sim.nets.targets import CloudLabels, object_labels_to_camera, prepare_labels
    from fgc_sim.training.data import ShardViews

    views = ShardViews(tiny_data, "train", "hpm", 1024)
    for k in range(len(views.shards)):
        shard, prep = views._shard(k), views.prepared_world(k)
        objects = []
        for j, spec in enumerate(shard["objects"]):
            labels = views._object_labels(str(spec))
            grid = labels.fcm.shape
            scene = np.unpackbits(shard[f"collision_{j}"])[: int(np.prod(grid))].reshape(grid).astype(bool)
            objects.append(object_labels_to_camera(labels, shard["object_poses"][j], "hpm", collision=scene))
        dense = prepare_labels(CloudLabels(torch.zeros(0, dtype=torch.long), objects))
        assert (dense.scores > 0).any()
        assert torch.equal(prep.scores.dense(), dense.scores.half())
        assert torch.equal(prep.widths.dense(), dense.widths.half())


def test_executed_gripper_turns_only_positives_the_rg2_meets_into_negatives(tiny_data: Path):
    """``--executed-gripper``: the targets lose exactly the grasps the RG2 meets something with."""
    import numpy as np

    from fgc_sim.grasp.executed_collisions import executed_gripper_collisions
    from fgc_sim.training.data import ShardViews

    plain = ShardViews(tiny_data, "train", "fcm", 1024)
    executed = ShardViews(tiny_data, "train", "fcm", 1024, executed_gripper=True)
    removed = 0
    for k in range(len(plain.shards)):
        before, after = plain.prepared_world(k).scores.dense(), executed.prepared_world(k).scores.dense()
        changed = before != after
        assert bool((after[changed] == 0).all()) and bool((before[changed] > 0).all())
        removed += int(changed.sum())
        shard = plain._shard(k)
        labels = [plain._object_labels(str(s)) for s in shard["objects"]]
        grids = [
            np.unpackbits(shard[f"collision_{j}"])[: lab.fcm.size].reshape(lab.fcm.shape).astype(bool)
            for j, lab in enumerate(labels)
        ]
        hits = executed_gripper_collisions(labels, list(shard["object_poses"]), grids)
        assert int(changed.sum()) <= sum(int(h.sum()) for h in hits)  # cleaning may already zero a few
    assert removed > 0


def test_a_scene_without_objects_keeps_empty_label_tables(tiny_data: Path, tmp_path: Path):
    """Every object fell off the table: the shard still gives samples (no grasp labels), not an error."""
    import shutil

    import numpy as np

    from fgc_sim.data.generate import read_shard
    from fgc_sim.training.data import ShardViews

    (tmp_path / "train").mkdir()
    shutil.copy(tiny_data / "dataset.json", tmp_path / "dataset.json")
    shard = read_shard(sorted((tiny_data / "train").glob("scene_*.npz"))[0])
    empty = {k: v for k, v in shard.items() if not k.startswith("collision_")}
    empty |= {"objects": np.array([], dtype=str), "object_poses": np.zeros((0, 4, 4))}
    empty["point_object"] = np.full_like(shard["point_object"], -1)
    np.savez(tmp_path / "train" / "scene_00000.npz", **empty)
    views = ShardViews(tmp_path, "train", "hpm", 1024)
    sample = views.sample(0)
    assert sample.points.shape == (1024, 3)
    assert sample.labels.scores.shape[0] == 0 and len(sample.labels.points) == 0
