"""The shipped real-object set: committed parts (no CoACD on a fresh machine), masses, names, splits, manifests."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from fgc_sim.paths import cache_dir
from fgc_sim.sim.objects import STANDINS, load_object
from fgc_sim.sim.objects import decompose as decompose_module
from fgc_sim.sim.objects.asset import identify_object
from fgc_sim.sim.objects.decompose import DecompositionParams
from fgc_sim.sim.objects.families import REAL_FAMILY, split_objects
from fgc_sim.sim.objects.manifest import read_manifest
from fgc_sim.sim.objects.real import HELD_OUT_CATEGORIES, real_objects, real_set_dir, real_splits

CHEAP = DecompositionParams(threshold=0.2, max_convex_hull=4, preprocess_resolution=20, mcts_iterations=20)
#: The folders of ../shared/data/ycb_scans (43 scans); all but the skipped one are shipped.
YCB_FOLDERS_COUNT = 43
SHIPPED_COUNT = 42


def _coacd_entries() -> set[Path]:
    folder = cache_dir() / "coacd"
    return set(folder.glob("*.npz")) if folder.exists() else set()


def test_shipped_set_is_complete_and_attributed():
    objects = real_objects()
    assert len(objects) == SHIPPED_COUNT
    assert len({o.folder for o in objects.values()}) == SHIPPED_COUNT
    assert len({o.name for o in objects.values()}) == SHIPPED_COUNT
    root = real_set_dir()
    attribution = (root / "ATTRIBUTION.md").read_text()
    assert "CC BY 4.0" in attribution and "Calli" in attribution
    assert not list(root.rglob("*.png")) and not list(root.rglob("*.jpg")), "textures are not shipped"
    size = sum(p.stat().st_size for p in root.rglob("*") if p.is_file())
    assert size < 5e6, f"real-object set is {size / 1e6:.1f} MB"
    # The paper's single-object ids with a scan keep their GraspNet ids.
    assert objects[5].folder == "011_banana" and objects[12].folder == "013_apple"
    for obj in objects.values():
        assert 0.001 < obj.mass < 2.0, obj
        assert obj.mass_source.startswith(("official YCB mass", "estimated"))


def test_every_shipped_scan_loads_without_running_coacd(monkeypatch):
    """A fresh clone (no cache, no ../shared) gets every real object's parts from assets/objects/ycb."""

    def forbidden(*args, **kwargs):
        raise AssertionError("CoACD was called for a shipped object: its committed parts were not found")

    monkeypatch.setattr(decompose_module, "_run_coacd", forbidden)
    before = _coacd_entries()
    for object_id, obj in real_objects().items():
        asset = load_object(object_id)
        assert asset.origin == "real" and asset.name == obj.name and asset.object_id == object_id
        assert asset.mass == pytest.approx(obj.mass) and asset.mass_source == obj.mass_source
        assert 1 <= len(asset.parts) <= obj.decomposition.max_convex_hull
        assert len(asset.mesh.faces) <= 3100
        assert np.all(np.linalg.eigvalsh(asset.inertia) > 0)
        lo, hi = asset.mesh.bounds
        assert np.all(asset.center_of_mass >= lo - 0.01) and np.all(asset.center_of_mass <= hi + 0.01)
    assert _coacd_entries() == before


def test_real_scan_is_the_default_and_the_standin_stays_selectable():
    for object_id in (5, 12):
        assert identify_object(object_id).origin == "real"
        assert load_object(object_id).origin == "real"
        standin = load_object(object_id, standins=True)
        assert standin.origin == "standin" and standin.name == STANDINS[object_id].name
    assert identify_object(42).origin == "standin"  # no scan: the stand-in either way
    assert identify_object(100, standins=True).origin == "real"  # no stand-in: the scan either way


def test_real_splits_are_deterministic_disjoint_and_hold_out_categories():
    splits = real_splits()
    ids = [i for s in splits.values() for i in s]
    assert sorted(ids) == sorted(real_objects()) and len(ids) == len(set(ids))
    cats = {s: {real_objects()[i].category for i in splits[s]} for s in splits}
    assert cats["novel"] == set(HELD_OUT_CATEGORIES)
    assert not cats["novel"] & (cats["train"] | cats["similar"])
    assert cats["similar"] <= cats["train"]  # similar = new objects of trained categories
    assert 5 in splits["train"] and 12 in splits["train"]  # the paper's two scans are "seen" objects
    assert splits == real_splits()
    with_real = split_objects(1, 1, 1, real=True)
    assert [i for f, i in with_real["novel"] if f == REAL_FAMILY] == splits["novel"]
    assert not any(f == REAL_FAMILY for f, _ in split_objects(1, 1, 1)["train"])


def test_build_record_measures_decimation_cost():
    build = json.loads((real_set_dir() / "build.json").read_text())
    assert len(build["objects"]) == YCB_FOLDERS_COUNT  # every scan has a record ...
    skipped = {f for f, r in build["objects"].items() if "skipped" in r}
    assert set(build["objects"]) - skipped == {o.folder for o in real_objects().values()}  # ... shipped or why not
    assert all(build["objects"][f]["skipped"] for f in skipped)
    for folder, record in build["objects"].items():
        if folder in skipped:
            continue
        assert record["faces_shipped"] <= record["faces_scan"], folder
        assert record["deviation"]["p99_mm"] < 5.0, folder  # decimation keeps the shape to millimetres


# -- manifests beside external meshes (--objects-dir) ---------------------------------------------
def _models(tmp_path: Path, manifest: str | None) -> Path:
    models = tmp_path / "models"
    for object_id in (5, 21):
        folder = models / f"{object_id:03d}"
        folder.mkdir(parents=True)
        trimesh.creation.box(extents=(0.06, 0.04, 0.03)).export(folder / "nontextured.ply")
    if manifest is not None:
        (models / "objects.toml").write_text(manifest)
    return models


def test_objects_dir_manifest_gives_mass_and_name(tmp_path: Path):
    models = _models(
        tmp_path,
        '[objects.5]\nname = "my_banana"\nmass = 0.066\nmass_source = "kitchen scale"\n\n'
        "[objects.21]\ndensity = 1000.0\n",
    )
    banana = load_object(5, objects_dir=models, params=CHEAP)
    assert banana.name == "my_banana" and banana.mass == pytest.approx(0.066)
    assert banana.origin == "external" and banana.mass_source == "kitchen scale"
    ball = load_object(21, objects_dir=models, params=CHEAP)
    assert ball.name == "racquetball"  # GraspNet's name where the manifest gives none
    assert ball.mass_source.startswith("estimated: 1000 kg/m^3")
    assert ball.mass == pytest.approx(1000.0 * 0.06 * 0.04 * 0.03, rel=0.05)


def test_objects_dir_without_manifest_says_it_estimates(tmp_path: Path):
    models = _models(tmp_path, None)
    who = identify_object(5, objects_dir=models)
    assert who.mass is None and who.mass_source == "estimated: 500 kg/m^3 x volume (no objects.toml entry)"
    assert who.name == "banana"


@pytest.mark.parametrize(
    "text,match",
    [("[objects.five]\nmass = 1.0\n", "integer"), ("[objects.5]\nmass = -1\n", "positive"), ("[objects.5\n", "TOML")],
)
def test_bad_manifest_names_the_file(tmp_path: Path, text: str, match: str):
    models = _models(tmp_path, text)
    with pytest.raises(ValueError, match=match) as info:
        read_manifest(models)
    assert "objects.toml" in str(info.value)


def test_eval_cli_real_benchmark_and_standins_flag():
    from fgc_sim.cli.eval import _parser, build_config

    config = build_config(_parser().parse_args(["--policy", "oracle", "--benchmark", "real"]))
    assert len(config.objects) == SHIPPED_COUNT and config.attempts_single == 10
    assert [s.name for s in config.scenes] == [f"real-clutter-{k}" for k in range(1, 5)]
    assert {v["origin"] for _, v in config.object_info} == {"real"}
    paper = build_config(_parser().parse_args(["--policy", "oracle"]))
    origins = dict(paper.object_info)
    assert origins[5]["origin"] == "real" and origins[12]["origin"] == "real" and origins[42]["origin"] == "standin"
    flagged = build_config(_parser().parse_args(["--policy", "oracle", "--standins"]))
    assert {v["origin"] for _, v in flagged.object_info} == {"standin"}
    assert flagged.as_dict()["objects_info"]["5"]["origin"] == "standin"


def test_eval_cli_rejects_unknown_objects(capsys):
    from fgc_sim.cli.eval import main

    out = Path("/nonexistent/never")
    assert main(["--policy", "oracle", "--objects", "99", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "object 99" in err and len(err.strip().splitlines()) == 1 and not out.exists()


def test_dataset_option_adds_real_objects_to_the_splits():
    from fgc_sim.data.generate import DatasetConfig, load_labelled_object, split_object_ids
    from fgc_sim.grasp.labels import LabelParams

    plain = split_object_ids(DatasetConfig(per_family_train=1, per_family_similar=1, per_family_novel=1))
    real = split_object_ids(
        DatasetConfig(per_family_train=1, per_family_similar=1, per_family_novel=1, real_objects=True)
    )
    splits = real_splits()
    for split, key in (
        ("train", "train"),
        ("test_seen", "train"),
        ("test_similar", "similar"),
        ("test_novel", "novel"),
    ):
        assert real[split][: len(plain[split])] == plain[split]
        assert [i for f, i in real[split] if f == REAL_FAMILY] == splits[key]
    asset, labels = load_labelled_object("ycb/5", LabelParams(max_points=4))
    assert asset.origin == "real" and asset.name == "banana" and labels.valid.any()


# -- the oracle as a ceiling on real shapes ----------------------------------------------------
def _oracle_attempt(object_id: int, seed: int = 0, policy_seed: int | None = None):
    import gymnasium as gym

    import fgc_sim  # noqa: F401  (registers the environments)
    from fgc_sim.policies import registry

    env = gym.make("FGCGrasp-Single-v0", disable_env_checker=True)
    try:
        obs, _ = env.reset(seed=seed, options={"object_id": object_id})
        oracle = registry.load("oracle")
        oracle.reset(env.unwrapped, seed=seed if policy_seed is None else policy_seed)
        rows = oracle.plan(obs)
        info = env.step(rows[0])[4] if len(rows) else None
        return oracle, rows, info
    finally:
        env.close()


def test_oracle_says_why_it_proposes_nothing_for_a_ball_wider_than_the_stroke():
    oracle, rows, _ = _oracle_attempt(113)  # mini soccer ball, 128 mm across
    assert len(rows) == 0
    assert "stroke" in oracle.no_grasp_reason


def test_the_relaxed_pass_holds_a_knife_whose_edge_contacts_need_more_than_the_first_pass_friction():
    """Real single set, knife, attempt 1: every first-pass candidate needs friction above 0.4 at
    the pads (the scan's edges lean); the relaxed pass accepts up to the pads' nominal 0.6 and
    the physics verification picks one that holds."""
    oracle, rows, info = _oracle_attempt(18, seed=1927634446, policy_seed=2885634942)
    assert oracle.stats["pass"] == 2 and info is not None and info["outcome"] == "success"
    assert oracle.no_grasp_reason == ""  # it proposed grasps: pass 1's reason is gone


def test_a_verified_oracle_grasp_succeeds_when_executed():
    """The oracle tries its best grasps on a copy of the physics state, at the nominal pose and
    under the cell's pose error; the winner, robust to every trial, succeeds when executed."""
    oracle, rows, info = _oracle_attempt(5, seed=3)  # the real banana
    trials = 1 + oracle.robust_trials
    assert len(rows) and oracle.stats["trials"][-trials:] == ["success"] * trials
    assert info["outcome"] == "success"


def test_the_oracle_draws_trial_pose_errors_from_the_cells_model_only_when_it_has_one():
    from types import SimpleNamespace

    from fgc_sim.policies.oracle import OraclePolicy
    from fgc_sim.sim.scene_config import load_scene_config, with_overrides

    cfg = load_scene_config("single")
    assert cfg.uncertainty.pose_translation > 0  # the default cell has an executed-pose error
    oracle = OraclePolicy(robust_trials=3)
    oracle.reset(SimpleNamespace(config=cfg), seed=0)
    errors = oracle._trial_pose_errors()
    assert errors[0] is None and len(errors) == 4
    shifts = np.array([np.linalg.norm(e[:3, 3]) for e in errors[1:]])
    assert np.all((shifts > 0) & (shifts < 10 * cfg.uncertainty.pose_translation * np.sqrt(3)))
    oracle.reset(SimpleNamespace(config=with_overrides(cfg, uncertainty="none")), seed=0)
    assert oracle._trial_pose_errors() == [None]  # noise-free: the nominal trial replays exactly


def test_real_vs_standins_leaves_excluded_objects_out_of_the_single_cell(tmp_path: Path, capsys):
    """``--exclude`` recomputes the real single-object rate from the records without those ids."""
    import importlib.util

    script = Path(__file__).resolve().parents[1] / "diagnostics" / "real_vs_standins.py"
    spec = importlib.util.spec_from_file_location("real_vs_standins", script)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    records = [{"object_id": 113, "success": False}] * 3 + [{"object_id": 5, "success": s} for s in (1, 1, 0, 1)]
    aggregate = {"all": {"attempts": 7, "rate": 3 / 7, "ci95": [0.1, 0.8]}}
    run = tmp_path / "run"
    run.mkdir()
    (run / "results.json").write_text(
        json.dumps({"policies": [{"label": "oracle", "single": {"aggregate": aggregate, "records": records}}]})
    )
    assert module.main(["--real", str(run)]) == 0
    out = capsys.readouterr().out
    assert "42.9% [" in out and "(7 attempts)" in out
    assert module.main(["--real", str(run), "--exclude", "113"]) == 0
    out = capsys.readouterr().out
    assert "75.0% [" in out and "(4 attempts)" in out
