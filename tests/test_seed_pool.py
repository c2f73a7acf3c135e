"""Pooling a paired difference over training seeds (fgc_sim.evaluation.seed_pool)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fgc_sim.evaluation import seed_pool


def _outcomes(rate: float, n: int, rng: np.random.Generator) -> np.ndarray:
    return rng.random(n) < rate


def test_one_seed_twice_gives_that_seeds_interval_and_no_spread():
    rng = np.random.default_rng(0)
    a, b = _outcomes(0.3, 240, rng), _outcomes(0.4, 240, rng)
    d, strata = b.astype(float) - a, np.repeat(np.arange(8), 30)
    pooled = seed_pool.pool_differences([d, d], [strata, strata], ["s0", "s0 again"], n_boot=2000)
    assert pooled.between_seed_sd == 0.0 and pooled.t_ci == (pytest.approx(d.mean()), pytest.approx(d.mean()))
    own = pooled.seeds[0].ci
    assert pooled.ci[0] == pytest.approx(own[0], abs=0.02) and pooled.ci[1] == pytest.approx(own[1], abs=0.02)


def test_seeds_that_disagree_widen_the_interval_beyond_either_seeds_own():
    rng = np.random.default_rng(1)
    strata = np.repeat(np.arange(8), 30)
    up = _outcomes(0.5, 240, rng).astype(float) - _outcomes(0.3, 240, rng)
    down = _outcomes(0.3, 240, rng).astype(float) - _outcomes(0.5, 240, rng)
    pooled = seed_pool.pool_differences([up, down], [strata, strata], ["s0", "s1"], n_boot=2000)
    assert abs(pooled.mean_difference) < 0.06 and pooled.between_seed_sd > 0.2
    width = pooled.ci[1] - pooled.ci[0]
    assert all(width > s.ci[1] - s.ci[0] for s in pooled.seeds)
    assert pooled.ci[0] < 0.0 < pooled.ci[1]


def _results(path: Path, rate_a: float, rate_b: float, seed: int, mkdir: bool = False) -> str:
    rng = np.random.default_rng(seed)
    if mkdir:
        path.parent.mkdir(parents=True)

    def records(rate: float) -> list[dict]:
        return [
            {"object_id": o, "attempt": k, "seed": 100 * o + k, "success": bool(rng.random() < rate)}
            for o in (5, 12)
            for k in range(20)
        ]

    policies = [
        {"label": "A", "single": {"records": records(rate_a)}},
        {"label": "B", "single": {"records": records(rate_b)}},
    ]
    path.write_text(json.dumps({"policies": policies}))
    return str(path)


def test_cli_pools_runs_and_names_a_missing_policy(tmp_path: Path, capsys):
    r0 = _results(tmp_path / "r0.json", 0.2, 0.6, 0)
    r1 = _results(tmp_path / "r1.json", 0.3, 0.5, 1)
    out = tmp_path / "seeds.md"
    assert seed_pool.main([f"{r0}:A:B", f"{r1}:A:B", "--out", str(out)]) == 0
    text = out.read_text()
    assert "over 2 training seeds" in text and "**pooled**" in text
    assert json.loads(out.with_suffix(".json").read_text())[0]["protocol"] == "single"
    with pytest.raises(SystemExit) as exc:
        seed_pool.main([f"{r0}:A:C"])
    assert exc.value.code == 2 and "no policy 'C'" in capsys.readouterr().err


def test_a_seeds_runs_joined_by_plus_pool_their_attempts_and_narrow_its_interval(tmp_path: Path):
    r0 = _results(tmp_path / "r0" / "results.json", 0.3, 0.6, 0, mkdir=True)
    r1 = _results(tmp_path / "r1" / "results.json", 0.3, 0.6, 1, mkdir=True)
    alone = seed_pool.pool_results([(r0, "A", "B")], n_boot=2000)
    both = seed_pool.pool_results([(f"{r0}+{r1}", "A", "B")], n_boot=2000)
    first, second = (seed_pool.pool_results([(r, "A", "B")], n_boot=10).mean_difference for r in (r0, r1))
    assert both.seeds[0].pairs == 2 * alone.seeds[0].pairs == 80
    assert both.mean_difference == pytest.approx((first + second) / 2)
    assert both.seeds[0].seed_label == "A / B (r0 + r1)"
    assert both.seeds[0].ci[1] - both.seeds[0].ci[0] < alone.seeds[0].ci[1] - alone.seeds[0].ci[0]
    with pytest.raises(ValueError, match="no run holds clutter"):
        seed_pool.pool_results([(f"{r0}+{r1}", "A", "B")], protocol="clutter")


def test_an_alias_pools_one_networks_runs_under_two_names(tmp_path: Path, capsys):
    r0 = _results(tmp_path / "r0" / "results.json", 0.3, 0.6, 0, mkdir=True)
    r1 = _results(tmp_path / "r1" / "results.json", 0.3, 0.6, 1, mkdir=True)
    renamed = json.loads(Path(r1).read_text())
    for policy, name in zip(renamed["policies"], ("A-registered", "B-registered")):
        policy["label"] = name
    Path(r1).write_text(json.dumps(renamed))
    same = seed_pool.pool_results(
        [(f"{r0}+{r1}", "A", "B")], n_boot=10, aliases={"A-registered": "A", "B-registered": "B"}
    )
    first, second = (
        seed_pool.pool_results([(r, a, b)], n_boot=10).mean_difference
        for r, a, b in ((r0, "A", "B"), (r1, "A-registered", "B-registered"))
    )
    assert same.seeds[0].pairs == 80
    assert same.mean_difference == pytest.approx((first + second) / 2)
    with pytest.raises(SystemExit) as exc:
        seed_pool.main([f"{r0}+{r1}:A:B"])
    assert exc.value.code == 2 and "no policy 'A'" in capsys.readouterr().err
    args = [f"{r0}+{r1}:A:B", "--alias", "A-registered=A", "--alias", "B-registered=B"]
    assert seed_pool.main(args) == 0
    with pytest.raises(SystemExit) as exc:
        seed_pool.main([f"{r0}:A:B", "--alias", "A-registered"])
    assert exc.value.code == 2 and "expected LABEL=AS" in capsys.readouterr().err
