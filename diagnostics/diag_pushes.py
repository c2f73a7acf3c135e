"""Where the gripper touched what when a grasp was aborted on the way in, per policy of a run.

Reads the ``records.jsonl`` of ``fgc-sim-eval`` runs made since the contact record
(``Outcome.contact``, docs/protocol.md) and prints, for each policy, its aborting contacts
(``collision_before_close`` rounds and attempts that carry one) by the robot part that touched
(a pad's face, a finger, the housing, an arm link), by what it touched (the object the grasp was
aimed at, another object, the table or box), and where on the part: in the TCP frame at the
moment of the contact: between the pads (|y| more than 3 mm under the opening's half-width),
at a pad's face (within 3 mm of it: something as wide as the opening or wider landed on a
pad), or beyond it (a finger's back or outer side); how far ahead of the TCP along the
approach (x > 0: towards the fingertips), and how far the TCP still was from the grasp. Why:
the networks' clutter failures are mostly these pushes, and two fixes that assumed they were of
unseen object parts changed nothing (docs/experiments/occlusion-shadow.md, executor-check.md).

    python diagnostics/diag_pushes.py eval/occlusion_shadow/contacts_real_clutter
"""

from __future__ import annotations

import argparse
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from fgc_sim.control.executor import ExecutorConfig
from fgc_sim.evaluation.records import FILE_NAME, read_log
from fgc_sim.grasp.grasp_row import DEPTH, ROTATION, WIDTH
from fgc_sim.sim.robot import MAX_WIDTH

#: Half-band about the opening's half-width within which a contact is on a pad's face (m).
FACE_BAND = 0.003
ZONES = ("between", "face", "beyond")


def rounds_of(record: dict[str, Any]) -> list[dict[str, Any]]:
    """A clutter attempt's rounds, or a single-object attempt as its one round."""
    return record.get("rounds") or [record]


def part_of(geom: str) -> str:
    """The robot part a geom name belongs to (the RG2's pads, fingers, housing; else an arm link)."""
    if "pad" in geom:
        return "pad"
    if "finger" in geom:
        return "finger"
    if geom.startswith("rg2_"):
        return "housing"
    return "arm link"


def classify(entry: dict[str, Any], open_margin: float) -> dict[str, Any]:
    """Part, touched (aimed / other object / table or box), inside the opening or not, distance to go."""
    contact = entry["contact"]
    touched = (
        "table or box"
        if contact["object_id"] is None
        else ("aimed object" if contact["object_id"] == contact["aimed_object_id"] else "another object")
    )
    # the executor opens the row's width plus its margin, up to the RG2's stroke
    half_open = min(MAX_WIDTH, float(entry["grasp"][WIDTH]) + open_margin) / 2 if entry.get("grasp") else float("nan")
    y = abs(float(contact["point_tcp"][1]))
    zone = "between" if y < half_open - FACE_BAND else ("face" if y <= half_open + FACE_BAND else "beyond")
    return {
        "part": part_of(contact["robot_geom"]),
        "touched": touched,
        "zone": zone,
        "to_go": float(contact["tcp_to_grasp"]),
        "x": float(contact["point_tcp"][0]),
    }


def executed_table(rounds: list[dict[str, Any]]) -> list[str]:
    """Markdown rows: the executed grasps' width, depth and tilt, all rounds and by outcome."""
    lines = [
        "| rounds | n | width (mm) | depth (mm) | tilt from straight down (deg) |",
        "|---|---:|---:|---:|---:|",
    ]
    groups = {
        "all with a grasp": lambda r: True,
        "collision before the close": lambda r: r.get("outcome") == "collision_before_close",
        "success": lambda r: bool(r.get("success")),
    }
    for name, keep in groups.items():
        rows = np.array([r["grasp"] for r in rounds if r.get("grasp") and keep(r)], dtype=float).reshape(-1, 17)
        if not len(rows):
            lines.append(f"| {name} | 0 | | | |")
            continue
        approach_z = rows[:, ROTATION][:, 6]  # R[2][0]: the approach axis's world z
        tilt = np.degrees(np.arccos(np.clip(-approach_z, -1.0, 1.0)))
        lines.append(
            f"| {name} | {len(rows)} | {1000 * rows[:, WIDTH].mean():.1f} | {1000 * rows[:, DEPTH].mean():.1f} "
            f"| {tilt.mean():.1f} |"
        )
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", type=Path, nargs="+", help="fgc-sim-eval output folders")
    parser.add_argument("--executed", action="store_true", help="also the executed rows' width, depth and tilt")
    args = parser.parse_args(argv)
    open_margin = ExecutorConfig().open_margin
    print(f"`python diagnostics/diag_pushes.py {' '.join(sys.argv[1:] if argv is None else argv)}`\n")
    for run in args.runs:
        header, records, keys, _ = read_log(run / FILE_NAME)
        labels = [p["label"] for p in header["config"]["policies"]]
        for which, label in enumerate(labels):
            rounds = [r for index, rec in records.items() if keys[index][0] == which for r in rounds_of(rec)]
            hits = [classify(r, open_margin) for r in rounds if r.get("contact")]
            unrecorded = sum(r.get("outcome") == "collision_before_close" and not r.get("contact") for r in rounds)
            print(f"### {run} · {label}: {len(hits)} aborting contacts ({unrecorded} aborts without one)\n")
            if args.executed:
                print("\n".join(executed_table(rounds)) + "\n")
            if not hits:
                continue
            print(
                "| part | touched | between the pads | at a pad face | beyond | median x ahead of the TCP (cm) "
                "| median distance to go (cm) |"
            )
            print("|---|---|---:|---:|---:|---:|---:|")
            groups = Counter((h["part"], h["touched"]) for h in hits)
            for (part, touched), _ in sorted(groups.items(), key=lambda kv: -kv[1]):
                mine = [h for h in hits if h["part"] == part and h["touched"] == touched]
                zones = " | ".join(str(sum(h["zone"] == z for h in mine)) for z in ZONES)
                ahead = 100 * float(np.median([h["x"] for h in mine]))
                to_go = 100 * float(np.median([h["to_go"] for h in mine]))
                print(f"| {part} | {touched} | {zones} | {ahead:.1f} | {to_go:.1f} |")
            print()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
