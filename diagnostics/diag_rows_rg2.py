"""Do a policy's top rows meet a neighbour with the simulated RG2, on stored views, without physics?

    python diagnostics/diag_rows_rg2.py --data data/sim-real --split train --views-per-scene 1 --scenes 60 \
        --policy network --policy-arg checkpoint=policies/fgc-wide-normals-x8-hpm/model.pt <decode args> \
        --label hpm-x8 --out eval/hpm_terms/rows_hpm_x8

The pile aborts of the networks are mostly a finger's outer side on a neighbour
(``diag_pushes.py``), and the labels' own best grasps explain little of the HPM networks' excess
(``diag_hpm_terms.py``). This reads the step in between: the policy plans on a dataset view as
``fgc-sim-ap`` does (``view_observation``, the same per-view seed), and its first ``--top`` rows
are tested against the objects' true surface samples with the RG2 as the executor moves it
(``points_in_gripper``: opened to width + 2 cm, swept from the standoff, no safety margin). The
aimed object is the one whose surface sample is nearest the row's centre; the others are the
neighbours. Per rank: the share of rows that meet a neighbour (swept, and at the pose) or the aimed
object beside the pads. Writes ``rows.json`` and ``rows.md`` (headed by the command).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fgc_sim.cache import atomic_write  # noqa: E402
from fgc_sim.data.generate import read_shard, shard_path  # noqa: E402
from fgc_sim.evaluation.ap import dataset_label_params, shard_labels, view_observation  # noqa: E402
from fgc_sim.grasp.executed_collisions import WorldGrasps, rg2_contacts, world_surfaces  # noqa: E402
from fgc_sim.grasp.grasp_row import DEPTH, ROTATION, TRANSLATION, WIDTH  # noqa: E402


def row_contacts(rows: np.ndarray, world: list[np.ndarray]) -> dict[str, np.ndarray]:
    """Per row (n,): meets a neighbour swept / at the pose, meets the aimed object (the nearest) beside the pads."""
    n = len(rows)
    grasps = WorldGrasps(
        np.arange(n), rows[:, ROTATION].reshape(n, 3, 3), rows[:, TRANSLATION], rows[:, WIDTH], rows[:, DEPTH]
    )
    if n == 0:
        return rg2_contacts(world, np.zeros(0, int), grasps)
    nearest = np.stack([np.min(np.linalg.norm(w[None] - grasps.centre[:, None], axis=-1), axis=1) for w in world], 1)
    return rg2_contacts(world, np.argmin(nearest, axis=1), grasps)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="dataset folder written by fgc-sim-dataset")
    ap.add_argument("--split", default="train", help="split whose scenes are read (default train)")
    ap.add_argument("--scenes", type=int, default=60, help="first N scenes of the split (default 60)")
    ap.add_argument("--views-per-scene", type=int, default=1, help="first K views of each scene (default 1)")
    ap.add_argument("--top", type=int, default=10, help="rows per view tested (default 10)")
    ap.add_argument("--policy", required=True, help="a registered policy name (as fgc-sim-ap takes it)")
    ap.add_argument("--policy-arg", action="append", default=[], help="KEY=VALUE for the policy (repeatable)")
    ap.add_argument("--label", required=True, help="name of this policy in the tables")
    ap.add_argument("--out", type=Path, required=True, help="folder for rows.json and rows.md")
    args = ap.parse_args(argv)
    if not (args.data / "dataset.json").exists():
        raise SystemExit(f"--data {args.data}: no dataset.json (a folder written by fgc-sim-dataset)")
    if min(args.scenes, args.views_per_scene, args.top) < 1:
        raise SystemExit("--scenes, --views-per-scene and --top must be >= 1")
    paths = [shard_path(args.data, args.split, i) for i in range(args.scenes)]
    if not all(p.exists() for p in paths):
        raise SystemExit(f"--data {args.data}: fewer than {args.scenes} {args.split} shards")
    from tqdm import tqdm

    from fgc_sim.cli.eval import parse_policy_args
    from fgc_sim.evaluation.config import PolicySpec
    from fgc_sim.evaluation.preflight import PreflightError, build_policy

    try:
        policy = build_policy(PolicySpec(args.policy, args.policy, parse_policy_args(args.policy_arg)))
    except PreflightError as exc:
        raise SystemExit(str(exc)) from None
    command = "python diagnostics/diag_rows_rg2.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    params = dataset_label_params(args.data)
    per_rank: dict[str, list[list[bool]]] = {}
    views = 0
    for path in tqdm(paths, desc="scenes", unit="scene"):
        shard = read_shard(path)
        scene = shard_labels(shard, params)
        world = world_surfaces(scene.objects, scene.poses)
        for view in range(min(args.views_per_scene, len(shard["camera_poses"]))):
            if hasattr(policy, "reset"):
                policy.reset(None, seed=views)  # the per-view seed fgc-sim-ap gives (its ordinal)
            rows = np.asarray(policy.plan(view_observation(shard, view)))[: args.top]
            views += 1
            hits = row_contacts(rows, world)
            for name, flags in hits.items():
                per_rank.setdefault(name, [[] for _ in range(args.top)])
                for r, f in enumerate(flags):
                    per_rank[name][r].append(bool(f))
    summary: dict[str, Any] = {
        name: {
            "top1": 100.0 * float(np.mean(ranks[0])) if ranks[0] else float("nan"),
            f"top{args.top}": 100.0 * float(np.mean([f for r in ranks for f in r])) if ranks[0] else float("nan"),
        }
        for name, ranks in per_rank.items()
    }
    results = {"command": command, "label": args.label, "split": args.split, "views": views, "summary": summary}
    lines = [
        f"`{command}`",
        "",
        f"### {args.label} on {views} {args.split} views: rows meeting something with the RG2 (%)",
        "",
        "| rows | meet a neighbour, swept | at the pose | the aimed object beside the pads |",
        "|---|---:|---:|---:|",
    ]
    for key in ("top1", f"top{args.top}"):
        lines.append(
            f"| {key} | {summary['neighbour_swept'][key]:.1f} | {summary['neighbour_at_pose'][key]:.1f} "
            f"| {summary['aimed_object'][key]:.1f} |"
        )
    args.out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(results, indent=1) + "\n"
    atomic_write(args.out / "rows.json", lambda p: p.write_text(text))
    table = "\n".join(lines) + "\n"
    atomic_write(args.out / "rows.md", lambda p: p.write_text(table))
    print(table)


if __name__ == "__main__":
    main()
