"""Where a policy's single-object top-1 grasps are unreachable, and what another policy did there.

Reads the ``records.jsonl`` of ``fgc-sim-eval`` runs (every attempt's executed grasp row and
outcome) and prints, for one policy, its unreachable attempts: the approach's downward
component and horizontal direction in the world, the grasp centre, the executor's reason;
with ``--against``, the other policy's outcome and approach at the same attempt (the runs
share their attempt seeds, so object and pose are the same). Then a table of outcomes per
approach-steepness bin. Why: it tells grasps the UR3 cannot reach from an IK that fails
(docs/experiments/vertical-snap.md, docs/experiments/reach-prior.md).

    python diagnostics/diag_unreachable.py eval/hpm_vs_fcm_wide_clear fgc-wide-hpm-steep-deep-clear \\
        --against eval/hpm_vs_fcm antipodal-heuristic
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from fgc_sim.evaluation.records import FILE_NAME, read_log
from fgc_sim.grasp.grasp_row import ROTATION, TRANSLATION

#: Steepness bins (downward component of the approach) of the outcome table.
BINS = (-1.0, 0.5, 0.9, 0.95, 0.99, 0.9999, 1.0001)


def single_records(run: Path, label: str) -> dict[tuple[int, int], dict[str, Any]]:
    """(object id, attempt) -> record of ``label``'s single-object attempts in ``run``."""
    header, records, keys, _ = read_log(run / FILE_NAME)
    labels = [p["label"] for p in header["config"]["policies"]]
    if label not in labels:
        raise SystemExit(f"diag_unreachable: {run} has no policy {label!r} (it has {', '.join(labels)})")
    which = labels.index(label)
    return {
        (rec["object_id"], rec["attempt"]): rec
        for index, rec in records.items()
        if keys[index][0] == which and keys[index][1] == "single"
    }


def approach(record: dict[str, Any]) -> tuple[float, np.ndarray, np.ndarray]:
    """(downward component, horizontal approach (x, y), grasp centre) of an attempt's executed row."""
    if not record.get("grasp"):
        return float("nan"), np.full(2, np.nan), np.full(3, np.nan)
    row = np.asarray(record["grasp"], dtype=np.float64)
    a = row[ROTATION].reshape(3, 3)[:, 0]
    return float(-a[2]), a[:2], row[TRANSLATION]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run", type=Path, help="fgc-sim-eval output folder")
    parser.add_argument("policy", help="policy label in that run")
    parser.add_argument("--against", nargs=2, metavar=("RUN", "POLICY"), help="another run's policy to set beside it")
    args = parser.parse_args(argv)
    mine = single_records(args.run, args.policy)
    other = single_records(Path(args.against[0]), args.against[1]) if args.against else {}
    print(f"`python diagnostics/diag_unreachable.py {' '.join(sys.argv[1:] if argv is None else argv)}`\n")
    head = "| object | attempt | downward | approach (x, y) | centre (m) | reason |"
    rule = "|---:|---:|---:|---|---|---|"
    if other:
        head += " other: outcome | other: downward |"
        rule += "---|---:|"
    print(head + "\n" + rule)
    for key in sorted(k for k, r in mine.items() if r["outcome"] == "unreachable"):
        down, horizontal, centre = approach(mine[key])
        line = (
            f"| {key[0]} | {key[1]} | {down:.3f} | ({horizontal[0]:+.2f}, {horizontal[1]:+.2f}) "
            f"| ({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f}) | {mine[key]['detail'][:60]} |"
        )
        if other:
            theirs = other.get(key)
            line += f" {theirs['outcome'] if theirs else '–'} | {approach(theirs)[0] if theirs else float('nan'):.3f} |"
        print(line)
    print("\n| downward in | attempts | " + " | ".join(("success", "unreachable", "other")) + " |")
    print("|---|---:|---:|---:|---:|")
    for lo, hi in zip(BINS[:-1], BINS[1:]):
        outcomes = Counter(r["outcome"] for r in mine.values() if lo <= approach(r)[0] < hi)
        n = sum(outcomes.values())
        if n:
            rest = n - outcomes["success"] - outcomes["unreachable"]
            won, lost = outcomes["success"], outcomes["unreachable"]
            print(f"| [{lo:.4g}, {min(hi, 1.0):.4g}) | {n} | {won} | {lost} | {rest} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
