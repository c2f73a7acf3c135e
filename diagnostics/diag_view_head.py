"""Does a checkpoint's view head use the local surface, or a scene-wide prior?

    python diagnostics/diag_view_head.py --data data/sim --checkpoint policies/fgc-hpm/model.pt
    python diagnostics/diag_view_head.py --data data/sim --checkpoint runs/x/model.pt --splits train test_seen

On evenly spread views of each split, for every seed matched to a label point that has
at least one positive view (the seeds the view loss trains), how often is the chosen
approach view one whose label holds a grasp? Choices compared:

- ``network``: the checkpoint's top predicted view (what the decode uses);
- ``scene prior``: one view for all seeds of the cloud, the top of their mean prediction;
- ``camera ray``: the view that approaches along the camera ray through the seed;
- ``cloud normal``: the view that approaches against the PCA normal of the full view cloud
  at the seed (``fgc_sim.pointcloud.oriented_normals``, 20 neighbours), i.e. a purely local rule;
- ``random``: the share of positive views.

A network close to ``scene prior`` and far below ``cloud normal`` has learned where
grasps are in general, not which way this surface faces. ``distinct views`` is the
number of different top views per seed. Diagnostic only; docs/experiments/seed-sa1-skip.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

from fgc_sim.nets.geometry import template_views
from fgc_sim.nets.model import load_checkpoint
from fgc_sim.pointcloud import oriented_normals
from fgc_sim.training.data import ShardViews

CHOICES = ("network", "scene prior", "camera ray", "cloud normal", "random")


def split_rates(model, data: Path, split: str, n_views: int) -> tuple[dict[str, float], int, float]:
    """Positive-view rate per choice, the number of seeds counted and distinct top views per seed."""
    cfg = model.cfg
    ds = ShardViews(data, split, "hpm", cfg.num_points, seed=0, min_height=cfg.min_height, normals=cfg.input_normals)
    views = template_views(cfg.num_view)
    hits = dict.fromkeys(CHOICES, 0.0)
    seeds, distinct = 0, []
    for index in np.linspace(0, len(ds) - 1, n_views).astype(int):
        sample = ds.sample(int(index))
        with torch.no_grad():
            end = model(sample.points[None], [sample.labels])
        target = end["targets"]["view_score"][0]
        keep = end["targets"]["label_mask"][0] & (target.amax(dim=1) > 0)
        if not bool(keep.any()):
            continue
        pred, target = end["view_score"][0], target[keep]
        on_object = end["targets"]["objectness"][0] > 0
        xyz = end["seed_xyz"][0][keep]
        shard, view = divmod(int(index), ds.views_per_shard)
        full = ds._shard(shard)["points"][view].astype(np.float64)
        tree = cKDTree(full)  # normals of the full view cloud (camera at the origin), at each seed
        at_seed = tree.query(xyz.numpy().astype(np.float64))[1]
        normals = torch.from_numpy(oriented_normals(full, tree, 20, np.zeros(3))[at_seed].astype(np.float32))
        picks = {
            "network": pred[keep].argmax(dim=1),
            "scene prior": pred[on_object].mean(dim=0).argmax().expand(len(xyz)),
            # template view v approaches along -views[v]: along the ray, views[v] = -xyz / |xyz|
            "camera ray": (-xyz / xyz.norm(dim=1, keepdim=True) @ views.T).argmax(dim=1),
            "cloud normal": (normals @ views.T).argmax(dim=1),
        }
        for name, pick in picks.items():
            hits[name] += float((target.gather(1, pick[:, None]) > 0).sum())
        hits["random"] += float((target > 0).float().mean(dim=1).sum())
        seeds += len(xyz)
        distinct.append(len(set(picks["network"].tolist())) / len(xyz))
    rates = {k: 100.0 * v / max(seeds, 1) for k, v in hits.items()}
    return rates, seeds, float(np.mean(distinct)) if distinct else float("nan")


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, required=True, help="dataset root written by fgc-sim-dataset")
    ap.add_argument("--checkpoint", type=Path, default=Path("policies/fgc-hpm/model.pt"))
    ap.add_argument("--splits", nargs="+", default=["train", "test_seen"])
    ap.add_argument("--views", type=int, default=24, help="views per split, evenly spread")
    args = ap.parse_args(argv)
    model = load_checkpoint(str(args.checkpoint)).eval()
    print(f"{args.checkpoint}: % of graspable matched seeds whose chosen view holds a grasp\n")
    print("| split | seeds | " + " | ".join(CHOICES) + " | distinct views / seed |")
    print("|---|---:|" + "---:|" * len(CHOICES) + "---:|")
    for split in args.splits:
        rates, seeds, distinct = split_rates(model, args.data, split, args.views)
        cells = " | ".join(f"{rates[k]:.1f}" for k in CHOICES)
        print(f"| {split} | {seeds} | {cells} | {distinct:.2f} |")


if __name__ == "__main__":
    main()
