"""Which HPM term teaches grasps that push neighbours: the labels' own top grasps per scene, by ranking.

    python diagnostics/diag_hpm_terms.py --data data/sim-real --split train --scenes 120 --top 20 \
        --out eval/hpm_terms/train

The networks trained on HPM labels abort more pile rounds than their FCM twins, mostly with a
finger's outer side on a neighbour on the way down (``diag_pushes.py``), while the grasps they
execute are as wide, as deep and as vertical as the FCM networks' (docs/experiments/hpm-terms.md).
This asks the labels, before any network: in each scene of a dataset split, rank the grasps the
training targets call positive (valid on their object, free of the table and the neighbours under
the label gripper, as stored in the shard) by FCM, by HPM, by HPM with one term left out and by
FCM with one term added (``ObjectLabels.hpm_with_weights``: each object's scores min-max
normalised as the labels are), take each ranking's ``--top`` grasps of the scene (ties broken by
one seeded shuffle per scene, the same for every ranking), and test each against the simulated
RG2 as the executor moves it (``fgc_sim.policies.gripper_check.points_in_gripper``: fingers and
housing opened to width + margin, swept from the pre-grasp, no safety margin) with the other
objects' surface samples: does it meet a neighbour on the way in, or at the grasp itself. Each
``--max-tilt`` keeps only the grasps whose approach is within that many degrees of straight down
(the shipped decode snaps near-vertical grasps to vertical; 180: every grasp).

Per ranking: the share of top grasps that meet a neighbour (swept, and at the pose), the share
that meet their own object with the RG2's longer, thicker fingers, width, depth, tilt and the
distance from the grasp centre to the nearest neighbour point; and each ranking minus FCM, paired
over scenes, with a bootstrap interval. Writes ``terms.json`` and ``terms.md`` (headed by the
command). Labels only: no network, no physics.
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
from fgc_sim.evaluation.ap import dataset_label_params, shard_labels  # noqa: E402
from fgc_sim.evaluation.paired import paired_bootstrap_ci  # noqa: E402
from fgc_sim.grasp.executed_collisions import WorldGrasps, rg2_contacts, world_grasps, world_surfaces  # noqa: E402
from fgc_sim.grasp.hpm import HPM_WEIGHTS  # noqa: E402

LT, LF, LG, LC = HPM_WEIGHTS
#: Ranking name -> HPM weights (lambda_t, lambda_f, lambda_g, lambda_c); None: the FCM label itself.
RANKINGS: dict[str, tuple[float, float, float, float] | None] = {
    "FCM": None,
    "HPM": HPM_WEIGHTS,
    "HPM without flatness": (LT, 0.0, LG, LC),
    "HPM without gravity": (LT, LF, 0.0, LC),
    "HPM without clearance": (LT, LF, LG, 0.0),
    "FCM + flatness": (LT, LF, 0.0, 0.0),
    "FCM + gravity": (LT, 0.0, LG, 0.0),
    "FCM + clearance": (LT, 0.0, 0.0, LC),
}
MEASURES = ("neighbour_swept", "neighbour_at_pose", "own_object_rg2", "width_mm", "depth_mm", "tilt_deg", "gap_mm")
SHARES = ("neighbour_swept", "neighbour_at_pose", "own_object_rg2")


def scene_candidates(scene: Any) -> dict[str, np.ndarray]:
    """The scene's positive training targets: object, flat index, world rotation, centre, width, depth."""
    per_object = []
    for k, (lab, pose, coll) in enumerate(zip(scene.objects, scene.poses, scene.collisions)):
        g = world_grasps(lab, pose, lab.valid & ~coll)
        per_object.append({"object": np.full(len(g.index), k), **vars(g)})
    return {name: np.concatenate([o[name] for o in per_object]) for name in per_object[0]}


def ranking_scores(scene: Any, cand: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Each ranking's score of every candidate (per object as the labels normalise it)."""
    out = {}
    for name, weights in RANKINGS.items():
        s = np.empty(len(cand["index"]))
        for k, lab in enumerate(scene.objects):
            on = cand["object"] == k
            full = lab.fcm if weights is None else lab.hpm_with_weights(weights)
            s[on] = full.reshape(-1)[cand["index"][on]]
        out[name] = s
    return out


def measure(world: list[np.ndarray], cand: dict[str, np.ndarray], picks: np.ndarray) -> dict[str, float]:
    """Means over the picked candidates of every measure (shares as %); ``world``: the objects' surfaces."""
    grasps = WorldGrasps(*(cand[f][picks] for f in ("index", "rotation", "centre", "width", "depth")))
    aimed = cand["object"][picks]
    hits = rg2_contacts(world, aimed, grasps)
    gap = np.full(len(picks), np.inf)
    for k in range(len(world)):
        sel = np.flatnonzero(aimed == k)
        others = [w for j, w in enumerate(world) if j != k]
        if len(sel) and others:
            pts = np.concatenate(others)
            gap[sel] = np.min(np.linalg.norm(pts[None] - grasps.centre[sel][:, None], axis=-1), axis=1)
    tilt = np.degrees(np.arccos(np.clip(-grasps.rotation[:, 2, 0], -1.0, 1.0)))
    finite = np.isfinite(gap)
    return {
        "neighbour_swept": 100.0 * hits["neighbour_swept"].mean(),
        "neighbour_at_pose": 100.0 * hits["neighbour_at_pose"].mean(),
        "own_object_rg2": 100.0 * hits["aimed_object"].mean(),
        "width_mm": 1000.0 * float(grasps.width.mean()),
        "depth_mm": 1000.0 * float(grasps.depth.mean()),
        "tilt_deg": float(tilt.mean()),
        "gap_mm": 1000.0 * float(gap[finite].mean()) if finite.any() else float("nan"),
    }


def scene_rows(scene: Any, top: int, max_tilts: list[float], rng: np.random.Generator) -> dict[float, dict[str, Any]]:
    """Per ``--max-tilt``: each ranking's measures on its top grasps of this scene (None: no candidate)."""
    cand = scene_candidates(scene)
    scores = ranking_scores(scene, cand)
    world = world_surfaces(scene.objects, scene.poses)
    shuffle = rng.permutation(len(cand["index"]))
    tilt = np.degrees(np.arccos(np.clip(-cand["rotation"][:, 2, 0], -1.0, 1.0)))
    out: dict[float, dict[str, Any]] = {}
    for max_tilt in max_tilts:
        pool = shuffle[tilt[shuffle] <= max_tilt]
        if not len(pool):
            out[max_tilt] = {name: None for name in RANKINGS}
            continue
        row = {}
        for name, s in scores.items():
            picks = pool[np.argsort(-s[pool], kind="stable")[:top]]
            row[name] = measure(world, cand, picks)
        out[max_tilt] = row
    return out


def summarise(per_scene: list[dict[str, Any]], seed: int) -> dict[str, Any]:
    """Means over the scenes with candidates, and each ranking minus FCM (paired over scenes)."""
    scenes = [s for s in per_scene if s["FCM"] is not None]
    summary: dict[str, Any] = {"scenes": len(scenes), "rankings": {}}
    for name in RANKINGS:
        entry: dict[str, Any] = {}
        for m in MEASURES:
            vals = np.array([s[name][m] for s in scenes])
            entry[m] = float(np.nanmean(vals)) if len(vals) else float("nan")
        for m in SHARES:
            a = np.array([s["FCM"][m] for s in scenes])
            b = np.array([s[name][m] for s in scenes])
            lo, hi = paired_bootstrap_ci(a, b, np.random.default_rng(seed))
            entry[f"{m}_minus_fcm"] = [float(np.mean(b - a)), lo, hi]
        summary["rankings"][name] = entry
    return summary


def markdown(results: dict[str, Any], command: str) -> str:
    lines = [f"`{command}`", ""]
    for block in results["by_max_tilt"]:
        s = block["summary"]
        lines += [
            f"### {results['split']}, {s['scenes']} scenes, top {results['top']} per scene, "
            f"approach within {block['max_tilt']:g} deg of straight down",
            "",
            "| ranking | meets a neighbour, swept (%) | minus FCM [95 % CI] | at the pose (%) | minus FCM "
            "| own object, RG2 fingers (%) | minus FCM | width (mm) | depth (mm) | tilt (deg) | centre to "
            "nearest neighbour (mm) |",
            "|---|---:|---|---:|---|---:|---|---:|---:|---:|---:|",
        ]
        for name, e in s["rankings"].items():

            def diff(m: str, e: dict[str, Any] = e) -> str:
                d, lo, hi = e[f"{m}_minus_fcm"]
                return f"{d:+.1f} [{lo:+.1f}, {hi:+.1f}]"

            lines.append(
                f"| {name} | {e['neighbour_swept']:.1f} | {diff('neighbour_swept')} | {e['neighbour_at_pose']:.1f} "
                f"| {diff('neighbour_at_pose')} | {e['own_object_rg2']:.1f} | {diff('own_object_rg2')} "
                f"| {e['width_mm']:.1f} | {e['depth_mm']:.1f} | {e['tilt_deg']:.1f} | {e['gap_mm']:.1f} |"
            )
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="dataset folder written by fgc-sim-dataset")
    ap.add_argument("--split", default="train", help="split whose scenes are read (default train)")
    ap.add_argument("--scenes", type=int, default=120, help="first N scenes of the split (default 120)")
    ap.add_argument("--top", type=int, default=20, help="top grasps per scene and ranking (default 20)")
    ap.add_argument(
        "--max-tilt",
        type=float,
        nargs="+",
        default=[180.0, 30.0],
        help="approach within this many degrees of straight down; one table each (default 180 30)",
    )
    ap.add_argument("--seed", type=int, default=0, help="seed of the tie-break shuffles and the bootstrap")
    ap.add_argument("--out", type=Path, required=True, help="folder for terms.json and terms.md")
    args = ap.parse_args(argv)
    if not (args.data / "dataset.json").exists():
        raise SystemExit(f"--data {args.data}: no dataset.json (a folder written by fgc-sim-dataset)")
    if args.scenes < 1 or args.top < 1:
        raise SystemExit("--scenes and --top must be >= 1")
    paths = [shard_path(args.data, args.split, i) for i in range(args.scenes)]
    missing = [p for p in paths if not p.exists()]
    if missing:
        raise SystemExit(f"--data {args.data}: {len(missing)} of the first {args.scenes} {args.split} shards missing")
    command = "python diagnostics/diag_hpm_terms.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    from tqdm import tqdm

    params = dataset_label_params(args.data)
    per_tilt: dict[float, list[dict[str, Any]]] = {t: [] for t in args.max_tilt}
    for i, path in enumerate(tqdm(paths, desc="scenes", unit="scene")):
        rng = np.random.default_rng([args.seed, i])
        rows = scene_rows(shard_labels(read_shard(path), params), args.top, args.max_tilt, rng)
        for t, row in rows.items():
            per_tilt[t].append(row)
    results = {
        "command": command,
        "split": args.split,
        "top": args.top,
        "rankings": {k: list(v) if v else None for k, v in RANKINGS.items()},
        "by_max_tilt": [
            {"max_tilt": t, "summary": summarise(rows, args.seed), "per_scene": rows} for t, rows in per_tilt.items()
        ],
    }
    args.out.mkdir(parents=True, exist_ok=True)
    text = json.dumps(results, indent=1) + "\n"
    atomic_write(args.out / "terms.json", lambda p: p.write_text(text))
    table = markdown(results, command)
    atomic_write(args.out / "terms.md", lambda p: p.write_text(table + "\n"))
    print(table)


if __name__ == "__main__":
    main()
