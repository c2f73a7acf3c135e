"""How a policy's top-50 rows on the test views split between the scans and the procedural objects.

    python diagnostics/diag_ap_by_source.py --data data/sim-real --splits test_novel \
        --policies antipodal-heuristic fgc-wide-hpm --checkpoints runs/fgc-wide-hpm-x8/model.pt

With ``--real-objects`` a test split mixes shipped YCB scans (``ycb/<id>``) and procedural
family objects, and ``fgc-sim-ap`` gives one number for both. Why split it: a training change
that shifts how often the network sees scans (more procedural objects per family,
docs/experiments/training-shapes.md) may help one kind and cost the other. Each row of a
view's top 50 (the rows ``fgc-sim-ap`` scores, mesh-scored the same way) belongs to the object
whose surface point is nearest its centre, as in ``mesh_outcomes``; per source this prints the
share of rows landing on it and their precision (the fraction of those rows scoring at least
each of the AP thresholds, averaged over thresholds: the AP's own mean, without the ranking
over k). The ``all`` line's mAP is ``fgc-sim-ap``'s number for the same rows (a check).
Diagnostic only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from fgc_sim.evaluation.ap import (  # noqa: E402
    SPLITS,
    THRESHOLDS,
    TOP_K,
    iter_test_views,
    mesh_scores,
    precision_at_k,
    view_observation,
)
from fgc_sim.grasp.grasp_row import TRANSLATION  # noqa: E402
from fgc_sim.sim.objects.families import REAL_FAMILY  # noqa: E402

SOURCES = ("scan", "procedural")


def source_of(spec: str) -> str:
    return "scan" if str(spec).startswith(f"{REAL_FAMILY}/") else "procedural"


def rows_by_source(policy, data: Path, split: str, metric: str, views: int | None) -> dict[str, float]:
    """mAP of the policy's rows as ``fgc-sim-ap --scoring mesh`` scores them, and per source row share / precision."""
    per_view: list[np.ndarray] = []
    scores_of: dict[str, list[np.ndarray]] = {s: [] for s in SOURCES}
    total = 0
    for shard, view, scene in iter_test_views(data, split, views, meshes=True, progress=False):
        if hasattr(policy, "reset"):
            policy.reset(None, seed=len(per_view))
        rows = np.asarray(policy.plan(view_observation(shard, view)))[:TOP_K]
        scores = mesh_scores(rows, scene, metric)
        per_view.append(np.stack([precision_at_k(scores, t) for t in THRESHOLDS]))
        if len(rows) == 0:
            continue
        total += len(rows)
        centres = np.nan_to_num(np.asarray(rows, np.float64)[:, TRANSLATION])
        owner = scene.surface_owner[scene.surface_tree.query(centres)[1]]
        source = np.array([source_of(shard["objects"][k]) for k in owner])
        for s in SOURCES:
            scores_of[s].append(scores[source == s])
    out = {"views": float(len(per_view)), "mAP": float(100 * np.stack(per_view).mean())}
    for s in SOURCES:
        got = np.concatenate(scores_of[s]) if scores_of[s] else np.zeros(0)
        out[f"{s} share"] = 100 * len(got) / max(total, 1)
        out[f"{s} precision"] = float(100 * np.mean([(got >= t).mean() for t in THRESHOLDS])) if len(got) else 0.0
    return out


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="dataset root written by fgc-sim-dataset --real-objects")
    ap.add_argument("--splits", nargs="+", default=list(SPLITS), choices=SPLITS)
    ap.add_argument("--views", type=int, default=None, help="first N views of each split (default all)")
    ap.add_argument("--metric", choices=("hpm", "fcm"), default="hpm")
    ap.add_argument("--policies", nargs="*", default=[], help="registry names")
    ap.add_argument("--checkpoints", nargs="*", type=Path, default=[], help="model.pt files, the shipped decode")
    args = ap.parse_args(argv)

    from fgc_sim.policies.network import NetworkPolicy
    from fgc_sim.policies.registry import load

    makers = [(name, lambda n=name: load(n)) for name in args.policies]
    makers += [(str(c), lambda c=c: NetworkPolicy(checkpoint=str(c), name=str(c))) for c in args.checkpoints]
    print(f"{args.metric.upper()} labels, mesh scoring, top {TOP_K}; percent\n")
    print(
        "| split | views | policy | mAP (all rows) | rows on scans | their precision "
        "| rows on procedural | their precision |"
    )
    print("|---|---:|---|---:|---:|---:|---:|---:|")
    for split in args.splits:
        for name, make in makers:
            r = rows_by_source(make(), args.data, split, args.metric, args.views)
            print(
                f"| {split} | {r['views']:.0f} | {name} | {r['mAP']:.2f} | {r['scan share']:.1f} | "
                f"{r['scan precision']:.2f} | {r['procedural share']:.1f} | {r['procedural precision']:.2f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
