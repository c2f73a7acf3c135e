"""fgc-sim-eval: determinism, crash handling, interruption, tables, Wilson intervals."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from fgc_sim.cli import eval as cli
from fgc_sim.evaluation import job_seeds, strip_timings, wilson_interval
from fgc_sim.evaluation.results import dumps, load
from fgc_sim.policies import registry

# Tiny protocol: 2 objects x 2 attempts, 1 scene x 2 attempts (5 rounds each).
TINY = ["--objects", "5", "12", "--scenes", "clutter-1", "--attempts", "2", "--no-progress", "--workers", "1"]


def _policy(name: str = "random") -> str:
    """A built-in policy, or this module's stand-in while it is not there."""
    try:
        registry.resolve(name)
        return name
    except (KeyError, ImportError):
        return f"{__name__}:TopDownPolicy"


#: Determinism runs use a policy whose grasps succeed: a lifted object leaves solver state
#: behind in its world, which must not leak into the next attempt (random grasps rarely get
#: past the approach).
GRASPING = "antipodal-heuristic"


class TopDownPolicy:
    """Seeded top-down grasps at object centroids (fallback when ``random`` is missing)."""

    name = "test-topdown"
    requires_privileged = True  # reads the ground-truth points_object_id

    def __init__(self):
        self.rng = np.random.default_rng(0)

    def reset(self, env=None, seed=None):
        self.rng = np.random.default_rng(seed)

    def plan(self, obs):
        ids, pts = obs["points_object_id"], obs["points"]
        rows = []
        for oid in sorted(set(ids[ids >= 0].tolist())):
            c = pts[ids == oid].mean(axis=0)
            R = np.column_stack([[0.0, 0.0, -1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]])
            rows.append(np.r_[self.rng.uniform(), 0.08, 0.02, 0.02, R.reshape(-1), c, oid])
        return np.array(rows).reshape(-1, 17)


class RaisingPolicy:
    name = "raising"

    def plan(self, obs):
        raise RuntimeError("policy exploded on purpose")


class InterruptingPolicy:
    """Plans nothing once, then behaves like a user pressing Ctrl-C."""

    name = "interrupting"
    calls = 0

    def plan(self, obs):
        InterruptingPolicy.calls += 1
        if InterruptingPolicy.calls > 1:
            raise KeyboardInterrupt
        return np.zeros((0, 17))


def _run(out: Path, *extra: str, policy: str | None = None, expect: int = 0) -> dict:
    rc = cli.main(["--policy", policy or _policy(), "--out", str(out), *TINY, *extra])
    assert rc == expect
    return load(out / "results.json")


def _canonical(results: dict) -> str:
    return dumps(strip_timings(results))


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval") / "a"
    _run(out, "--seed", "3", policy=_policy(GRASPING))
    return out


# -- statistics --------------------------------------------------------------------------------
def test_wilson_known_values():
    # Newcombe (1998), Stat. Med. 17:857, Table I, method 3 (Wilson score, no continuity correction).
    cases = {
        (81, 263): (0.2553, 0.3662),
        (15, 148): (0.0624, 0.1605),
        (0, 20): (0.0, 0.1611),
        (1, 29): (0.0061, 0.1718),
    }
    for (k, n), expected in cases.items():
        assert np.allclose(wilson_interval(k, n), expected, atol=5e-5), (k, n)
    assert wilson_interval(10, 10)[1] == 1.0 and wilson_interval(0, 10)[0] == 0.0
    assert wilson_interval(0, 0) == (0.0, 1.0)
    lo90, hi90 = wilson_interval(25, 30, confidence=0.90)
    lo95, hi95 = wilson_interval(25, 30)
    assert lo95 < lo90 < 25 / 30 < hi90 < hi95
    with pytest.raises(ValueError):
        wilson_interval(5, 4)


def test_job_seeds_are_a_function_of_the_job():
    assert job_seeds(0, "single", 5, 1) == job_seeds(0, "single", 5, 1)
    seeds = {
        job_seeds(0, p, i, k) for p, i in (("single", 5), ("single", 12), ("clutter", "clutter-1")) for k in range(3)
    }
    assert len(seeds) == 9
    assert job_seeds(1, "single", 5, 0) != job_seeds(0, "single", 5, 0)


# -- CLI resolution ----------------------------------------------------------------------------
def test_policy_names_from_labels_and_compare():
    parse = cli._parser().parse_args
    assert [s.name for s in cli.policy_specs(parse(["--labels", "hpm"]))] == ["fgc-hpm"]
    assert [s.name for s in cli.policy_specs(parse(["--labels", "fcm"]))] == ["fgc-fcm"]
    assert [s.name for s in cli.policy_specs(parse([]))] == ["fgc-hpm"]
    assert [s.name for s in cli.policy_specs(parse(["--compare", "fcm", "hpm", "oracle"]))] == [
        "fgc-fcm",
        "fgc-hpm",
        "oracle",
    ]
    spec = cli.policy_specs(parse(["--policy", "random", "--policy-arg", "num_grasps=5", "--policy-arg", "x=a"]))[0]
    assert dict(spec.kwargs) == {"num_grasps": 5, "x": "a"} and spec.label == "random"
    named = cli.policy_specs(parse(["--policy", "random", "--policy-arg", 'name="random, 5 grasps"']))[0]
    assert named.label == "random, 5 grasps" and named.name == "random"  # the tables' label, as in fgc-sim-ap
    with pytest.raises(cli.UsageError, match="single policy"):
        cli.policy_specs(parse(["--compare", "fcm", "hpm", "--policy-arg", "name=x"]))
    with pytest.raises(cli.UsageError):
        cli.policy_specs(parse(["--policy", "fgc-fcm", "--labels", "hpm"]))


def test_unknown_policy_is_a_usage_error(tmp_path, capsys):
    assert cli.main(["--policy", "no-such-policy", "--out", str(tmp_path / "out"), *TINY]) == 2
    err = capsys.readouterr().err
    assert "no-such-policy" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "out").exists()


# -- determinism -------------------------------------------------------------------------------
def test_same_seed_same_results_file(tiny_run, tmp_path):
    first = load(tiny_run / "results.json")
    second = _run(tmp_path / "b", "--seed", "3", policy=_policy(GRASPING))
    assert _canonical(first) == _canonical(second)
    # The file itself only differs inside timing fields: same text once they are dropped.
    raw = json.loads((tiny_run / "results.json").read_text())
    assert dumps(strip_timings(raw)) == _canonical(second)
    records = first["policies"][0]["single"]["records"]
    assert [(r["object_id"], r["attempt"]) for r in records] == [(5, 0), (5, 1), (12, 0), (12, 1)]
    assert all("timings" in r and "plan" in r["timings"] for r in records)
    clutter = first["policies"][0]["clutter"]["records"]
    assert [r["attempt"] for r in clutter] == [0, 1]
    assert all(r["rounds_executed"] == len(r["rounds"]) for r in clutter)
    assert any(r["success"] for r in records)  # the check covers executed grasps, not only early failures
    other = _run(tmp_path / "c", "--seed", "4", "--protocol", "single")
    assert [r["seed"] for r in other["policies"][0]["single"]["records"]] != [r["seed"] for r in records]


def test_two_workers_same_results_file(tiny_run, tmp_path):
    two = _run(tmp_path / "w2", "--seed", "3", "--workers", "2", policy=_policy(GRASPING))  # the last --workers wins
    assert _canonical(load(tiny_run / "results.json")) == _canonical(two)


# -- failures ----------------------------------------------------------------------------------
def test_raising_policy_is_recorded_as_crashed(tmp_path, capsys):
    # Every attempt crashed: the run still records each one, then exits 1 naming the first reason.
    results = _run(tmp_path / "out", "--attempts", "1", policy=f"{__name__}:RaisingPolicy", expect=1)
    assert "every attempt of" in capsys.readouterr().err
    tmp_path = tmp_path / "out"
    pol = results["policies"][0]
    assert not results["partial"]
    single = pol["single"]["records"]
    assert len(single) == 2 and all(r["outcome"] == "crashed" for r in single)
    assert "policy exploded on purpose" in single[0]["detail"] and single[0]["traceback"]
    rounds = pol["clutter"]["records"][0]["rounds"]
    assert len(rounds) == 5 and all(r["outcome"] == "crashed" for r in rounds)  # the run went on, round by round
    assert pol["single"]["aggregate"]["all"]["reasons"] == {"crashed": 2}
    assert "crashed" in (tmp_path / "table_single.md").read_text()


def test_ctrl_c_writes_partial_results(tmp_path):
    InterruptingPolicy.calls = 0
    rc = cli.main(["--policy", f"{__name__}:InterruptingPolicy", "--out", str(tmp_path), *TINY])
    assert rc == 130
    results = load(tmp_path / "results.json")
    assert results["partial"] is True
    assert results["policies"][0]["single"]["attempts_done"] == 1
    assert results["policies"][0]["single"]["records"][0]["outcome"] == "no_grasp"
    assert "PARTIAL" in (tmp_path / "summary.md").read_text()
    # Every output says PARTIAL; unrun cells read "not run", not 0 %; the pooled cell names what it pools.
    single = (tmp_path / "table_single.md").read_text()
    clutter = (tmp_path / "table_clutter.md").read_text()
    assert single.startswith("**PARTIAL RESULTS**") and clutter.startswith("**PARTIAL RESULTS**")
    assert "| not run |" in single and "(partial: Banana/5)" in single
    assert "not run" in clutter and "0.00% [0.0, 100.0]" not in single + clutter
    pooled = results["policies"][0]["single"]["aggregate"]["all"]
    assert pooled["covers"] == [5] and pooled["complete"] is False
    assert pooled["paper"]["fcm"]["attempts"] == 30  # the paper's number pools the same objects
    assert results["policies"][0]["clutter"]["aggregate"]["per_scene"][0]["rate"] is None
    lines = (tmp_path / "records.jsonl").read_text().splitlines()
    assert len(lines) == 2 and json.loads(lines[1])["record"]["outcome"] == "no_grasp"  # header + the finished one


# -- reports -----------------------------------------------------------------------------------
def test_tables_carry_the_paper_numbers(tiny_run):
    single = (tiny_run / "table_single.md").read_text()
    assert "| Object/ID | Banana/5 | Apple/12 | All |" in single
    assert "| Paper FCM Success | 25 | 25 | 50 |" in single
    assert "| Paper HPM Success | 27 | 25 | 52 |" in single
    assert "90.00%" in single and "83.33%" in single
    clutter = (tiny_run / "table_clutter.md").read_text()
    assert "| Scene1 | 5*,12*,39,44,67 | 2 |" in clutter  # * marks the real scans (banana, apple)
    assert "90.0%" in clutter and "92.0%" in clutter
    summary = (tiny_run / "summary.md").read_text()
    assert "fgc-sim-eval --policy" in summary and "--seed 3" in summary
    assert (tiny_run / "success.png").stat().st_size > 10_000


def test_vgn_episode_reports_gsr_and_dr(tmp_path):
    results = _run(tmp_path, "--protocol", "clutter", "--attempts", "1", "--episode", "vgn")
    agg = results["policies"][0]["clutter"]["aggregate"]["per_scene"][0]
    assert {"gsr", "dr", "gsr_ci95"} <= set(agg)
    table = (tmp_path / "table_clutter.md").read_text()
    assert "GSR" in table and "DR" in table
    assert not (tmp_path / "table_single.md").exists()


def test_merge_puts_earlier_runs_side_by_side(tiny_run, tmp_path, capsys):
    other = tmp_path / "random"
    _run(other, "--seed", "3", policy=_policy("random"))
    out = tmp_path / "merged"
    assert cli.main(["--merge", str(tiny_run), str(other), "--out", str(out)]) == 0
    merged = load(out / "results.json")
    a, b = load(tiny_run / "results.json"), load(other / "results.json")
    assert [p["label"] for p in merged["policies"]] == [a["policies"][0]["label"], b["policies"][0]["label"]]
    assert merged["policies"][1] == b["policies"][0]  # records carried over untouched
    table = (out / "table_single.md").read_text()
    assert all(f"**{p['label']}**" in table for p in merged["policies"])
    assert "merged (nothing re-run)" in (out / "summary.md").read_text()
    # A run with another seed is a different protocol: refused, naming the setting, nothing written.
    third = tmp_path / "seed4"
    _run(third, "--seed", "4", "--protocol", "single", policy=_policy("random"))
    assert cli.main(["--merge", str(tiny_run), str(third), "--out", str(tmp_path / "bad")]) == 2
    assert "setting" in capsys.readouterr().err and not (tmp_path / "bad").exists()


def test_merge_keeps_the_protocols_every_run_ran(tiny_run, tmp_path, capsys):
    """A single-object run merges with the single-object half of a run of both protocols; runs
    that share no protocol are refused before anything is written."""
    single = tmp_path / "single"
    _run(single, "--seed", "3", "--protocol", "single", policy=_policy("random"))
    out = tmp_path / "merged"
    assert cli.main(["--merge", str(tiny_run), str(single), "--out", str(out)]) == 0
    merged, both = load(out / "results.json"), load(tiny_run / "results.json")
    assert merged["config"]["protocols"] == ["single"] and "clutter" not in merged["config"]
    assert all("clutter" not in p for p in merged["policies"])
    assert merged["policies"][0]["single"] == both["policies"][0]["single"]  # the single half, untouched
    assert (out / "table_single.md").is_file() and not (out / "table_clutter.md").exists()
    clutter = tmp_path / "clutter"
    _run(clutter, "--seed", "3", "--protocol", "clutter", policy=_policy("random"))
    assert cli.main(["--merge", str(single), str(clutter), "--out", str(tmp_path / "none")]) == 2
    assert "share no protocol" in capsys.readouterr().err and not (tmp_path / "none").exists()
