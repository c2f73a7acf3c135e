"""Replay the oracle on chosen single-object attempts of a run, optionally with other settings.

Why an attempt failed is often a question of which of the oracle's checks stopped its
candidates; this re-runs those attempts (the same drop and policy seeds, read from the run's
``results.json``) and prints the outcome, the oracle's candidate counts per check, its
verification trials and its no-grasp reason. ``--set KEY=VALUE`` passes constructor
arguments (JSON values), e.g. to ask whether any friction would do:

    python diagnostics/oracle_replay.py eval/real/oracle_single 106:0 106:1 --set mu_max=1.2 --set verify_max=30
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def _attempts(folder: str, wanted: list[str]) -> list[dict[str, Any]]:
    path = Path(folder) / "results.json"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found")
    results = json.loads(path.read_text())
    oracle = [p for p in results["policies"] if p["name"] == "oracle" and "single" in p]
    if not oracle:
        raise KeyError(f"{path} holds no single-object run of the oracle")
    keys = set()
    for item in wanted:
        obj, _, attempt = item.partition(":")
        if not (obj.isdigit() and attempt.isdigit()):
            raise ValueError(f"attempt {item!r}: expected OBJECT_ID:ATTEMPT, e.g. 106:0")
        keys.add((int(obj), int(attempt)))
    records = [r for r in oracle[0]["single"]["records"] if (r["object_id"], r["attempt"]) in keys]
    missing = keys - {(r["object_id"], r["attempt"]) for r in records}
    if missing:
        raise KeyError(f"{path} has no attempt {', '.join(f'{o}:{a}' for o, a in sorted(missing))}")
    return records


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run", help="an fgc-sim-eval folder with an oracle single-object run")
    ap.add_argument("attempts", nargs="+", metavar="OBJECT_ID:ATTEMPT")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="OraclePolicy argument")
    args = ap.parse_args(argv)
    try:
        from fgc_sim.cli.validate_labels import parse_assignments

        records, settings = _attempts(args.run, args.attempts), parse_assignments(args.set, "--set")
        import gymnasium as gym

        import fgc_sim  # noqa: F401  (registers the environments)
        from fgc_sim.policies.oracle import OraclePolicy

        oracle = OraclePolicy(**settings)
    except (FileNotFoundError, KeyError, ValueError, TypeError, json.JSONDecodeError) as exc:
        print(f"oracle_replay: {exc.args[0] if isinstance(exc, KeyError) else exc}", file=sys.stderr)
        return 2
    env = gym.make("FGCGrasp-Single-v0", privileged=True, disable_env_checker=True)
    try:
        for r in records:
            obs, _ = env.reset(seed=r["seed"], options={"object_id": r["object_id"]})
            oracle = OraclePolicy(**settings)
            oracle.reset(env.unwrapped, seed=r["policy_seed"])
            rows = oracle.plan(obs)
            info = env.step(rows[0])[4] if len(rows) else {"outcome": "no_grasp", "detail": oracle.no_grasp_reason}
            print(f"{r['object_id']}:{r['attempt']} recorded {r['outcome']} -> now {info['outcome']} {info['detail']}")
            counts = {k: v for k, v in oracle.stats.items() if k != "trials"}
            print(f"   checks {counts}")
            print(f"   trials {oracle.stats.get('trials', [])}")
    finally:
        env.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
