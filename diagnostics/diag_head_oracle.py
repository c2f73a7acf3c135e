"""Which head costs the mesh mAP? Replace a trained network's heads by their own targets, one at a time.

    python diagnostics/diag_head_oracle.py --checkpoint runs/mem/model.pt --data data/memorise16
    python diagnostics/diag_head_oracle.py --checkpoint runs/mem/model.pt --data data/memorise16 \
        --swaps none objectness view rd width offset all

On the training views a network was fitted to, the network plans each view on the very
subsamples training drew (``--bank`` of its ``TrainConfig``; one pass per subsample, the
shipped decode: 8 extra cells per seed, 3 mm collision voxel). Before the decode, the heads
named by a *swap* are overwritten with the training targets of those seeds
(``fgc_sim.nets.targets.slide_targets``, cells in the template frame the decode uses):

- ``objectness``: the seed's object mask;
- ``view``: the seed's best labelled view (where it has one) instead of the predicted top
  view, the crop then taken there;
- ``rd``: the (angle, depth) classifiers and the 48 grasp scores at the decoded view;
- ``score``: only the 48 grasp scores (the ranking the AP reads);
- ``width``, ``offset``: the width per depth and the centre offset along the closing axis;
- ``rank``: the network picks its cells, but its rows are ranked by their labelled scores
  (``rank_score`` of ``nets.decode.raw_grasps``); ``rank-obj`` / ``rank-view``: ranked by
  the grasp score times the objectness / top-view probability (no targets, a decode idea);
- ``all``: every one of them (what a perfect network reaches on these seeds: the
  seed-based ceiling of diag_seed_ceiling.py, with slides), and ``all-X``: all but X.

Mesh mAP per swap (``fgc-sim-ap --scoring mesh``) tells which head's error costs how much
of the gap to that ceiling; docs/experiments/memorisation.md reads it. ``--cell-hits`` first
prints how often the network's own decoded cells are labelled grasps at inference.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from fgc_sim.evaluation.ap import split_ap  # noqa: E402
from fgc_sim.grasp.grasp_row import ROW_SIZE, transform_rows  # noqa: E402
from fgc_sim.nets.decode import filter_rows, raw_grasps  # noqa: E402
from fgc_sim.nets.geometry import approach_frames  # noqa: E402
from fgc_sim.nets.model import GraspNetwork, load_checkpoint  # noqa: E402
from fgc_sim.nets.targets import batch_targets  # noqa: E402
from fgc_sim.policies.network import NetworkPolicy  # noqa: E402
from fgc_sim.training.data import ShardViews  # noqa: E402

HEADS = ("objectness", "view", "rd", "score", "width", "offset", "rank", "rank-obj", "rank-view")
ALL = ("objectness", "view", "rd", "width", "offset")


def heads_of(swap: str) -> set[str]:
    """The heads a swap name overwrites (``none``, a head, ``all``, ``all-<head>``, ``a+b``)."""
    if swap == "none":
        return set()
    if swap == "all":
        return set(ALL)
    if swap.startswith("all-"):
        return set(ALL) - {swap[4:]}
    parts = set(swap.split("+"))
    unknown = parts - set(HEADS)
    if unknown:
        raise SystemExit(f"unknown head(s) {sorted(unknown)}; heads: {', '.join(HEADS)}")
    return parts


def swapped_forward(
    model: GraspNetwork, points: torch.Tensor, labels, swap: set[str], view_rank: int = 0, stage1: dict | None = None
) -> dict:
    """One inference forward pass with the heads in ``swap`` replaced by their targets.

    ``view_rank`` > 0 crops each seed at its ``view_rank``-th best predicted view instead of
    the top one (``GraspNetwork.forward_views``' ranks, for ``--views-per-seed``); ``stage1``,
    ``model.stage1(points)`` already run, is reused for every rank (it is not modified).
    """
    cfg = model.cfg
    a, d = cfg.num_angle, cfg.num_depth
    end = dict(stage1 if stage1 is not None else model.stage1(points))
    if view_rank > 0:
        ranked = end["view_score"].topk(view_rank + 1, dim=2).indices[..., view_rank]
        approach = -model.views[ranked]
        end.update(top_view=ranked, approach=approach, view_rot=approach_frames(approach))

    def targets_at(view: torch.Tensor) -> dict:
        return batch_targets(
            [labels], end["seed_xyz"], end["seed_inds"], view, a, d, matching="slide", crop_frame="template"
        )

    view = end["top_view"]
    tg = targets_at(view)
    if "view" in swap:
        best_score, best_view = tg["view_score"].max(dim=2)
        view = torch.where(tg["label_mask"] & (best_score > 0), best_view, view)
        approach = -model.views[view]
        end.update(top_view=view, approach=approach, view_rot=approach_frames(approach))
        tg = targets_at(view)
    end = model.stage2(end, end["seed_xyz"], end["view_rot"])
    matched = tg["label_mask"]  # (1, S)
    if "objectness" in swap:
        on = tg["objectness"].float()
        end["objectness"] = torch.stack([10 * (1 - on), 10 * on], dim=1)

    def put(key: str, value: torch.Tensor) -> None:
        mask = matched.reshape(matched.shape + (1,) * (value.dim() - 2))
        end[key] = torch.where(mask, value, end[key])

    if "rd" in swap or "score" in swap:
        put("grasp_score", tg["score"])
    if "rd" in swap:
        put("angle_logits", torch.log(tg["angle_dist"] + 1e-6))
        put("depth_logits", torch.log(tg["depth_dist"] + 1e-6))
    if "width" in swap:
        put("grasp_width", tg["width"])
    if "offset" in swap and "grasp_offset" in end:
        put("grasp_offset", tg["offset"])
    if "rank" in swap:  # rows keep the network's cells but are ranked by their labelled scores
        end["rank_score"] = torch.where(matched[..., None, None], tg["score"], end["grasp_score"])
    if "rank-obj" in swap:  # ranked by grasp score x the objectness probability
        end["rank_score"] = end["grasp_score"] * end["objectness"].softmax(dim=1)[:, 1, :, None, None]
    if "rank-view" in swap:  # ranked by grasp score x the top view's softmax probability
        prob = end["view_score"].softmax(dim=2).gather(2, end["top_view"][..., None])
        end["rank_score"] = end["grasp_score"] * prob[..., None]
    return end


def inference_cell_hits(
    model: GraspNetwork, views: ShardViews, passes: int, cells: int, max_views: int | None = None
) -> dict[str, float]:
    """At the network's own views and frame: how often its cells are labelled grasps, over graspable seeds.

    ``classified``: the angle / depth classifiers' cell; ``best_scored``: the highest predicted
    score; ``any_decoded``: any of the classified cell and the ``cells`` best-scored ones (what
    the shipped decode emits per seed). Why here and not ``fgc_sim.training.fit_check``: that
    one reads the training crop (the label frame for ``--crop-frame label``), this one the
    crop inference uses.
    """
    cfg = model.cfg
    a, d = cfg.num_angle, cfg.num_depth
    hits: dict[str, list[float]] = {"classified": [], "best_scored": [], "any_decoded": []}
    with torch.no_grad():
        for index in range(min(len(views), max_views or len(views))):
            for epoch in range(passes):
                sample = views.sample(index, epoch)
                end = model(sample.points[None])
                tg = batch_targets(
                    [sample.labels],
                    end["seed_xyz"],
                    end["seed_inds"],
                    end["top_view"],
                    a,
                    d,
                    matching="slide",
                    crop_frame="template",
                )
                table = tg["score"][0].flatten(1)  # (S, A * D) at the predicted view
                graspable = tg["label_mask"][0] & (table.amax(dim=1) > 0)
                if not bool(graspable.any()):
                    continue
                score = end["grasp_score"][0].flatten(1)
                classified = end["angle_logits"][0].argmax(dim=1) * d + end["depth_logits"][0].argmax(dim=1)
                picks = torch.cat([classified[:, None], score.topk(cells, dim=1).indices], dim=1)
                positive = table.gather(1, picks) > 0
                hits["classified"].append(float(positive[graspable, 0].float().mean()))
                hits["best_scored"].append(float(positive[graspable, 1].float().mean()))
                hits["any_decoded"].append(float(positive[graspable].any(dim=1).float().mean()))
    return {k: float(np.mean(v)) for k, v in hits.items() if v}


def rows_builder(
    model: GraspNetwork, views: ShardViews, swap: set[str], passes: int, decode_cfg, views_per_seed: int = 1
):
    """``split_ap``'s per-view callback: the swapped network's rows on the training subsamples (world frame)."""

    def rows_for(shard, view, _scene, ordinal):
        index = ordinal  # split_ap walks the split's sorted shards and views in ShardViews' order
        cloud = torch.from_numpy(shard["points"][view].astype(np.float32))
        pooled = []
        with torch.no_grad():
            for epoch in range(passes):
                sample = views.sample(index, epoch)
                points = sample.points[None]
                stage1 = model.stage1(points)
                for rank in range(views_per_seed):
                    end = swapped_forward(model, points, sample.labels, swap, rank, stage1)
                    pooled.append(raw_grasps(end, model.cfg.depths, decode_cfg)[0])
        rows = np.concatenate(pooled) if pooled else np.zeros((0, ROW_SIZE))
        rows = filter_rows(rows, cloud, decode_cfg)
        return transform_rows(rows, shard["camera_poses"][view]) if len(rows) else rows

    return rows_for


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", type=Path, required=True, help="model.pt written by fgc-sim-train")
    ap.add_argument("--data", type=Path, required=True, help="the dataset it was trained on (fgc-sim-dataset)")
    ap.add_argument("--split", default="train")
    ap.add_argument("--labels", default="hpm", choices=("hpm", "fcm"))
    ap.add_argument("--passes", type=int, default=4, help="subsamples per view (the training bank's, by epoch)")
    ap.add_argument("--bank", type=int, default=4, help="the run's --bank (its fixed subsamples)")
    ap.add_argument("--seed", type=int, default=0, help="the run's --seed (its banks); with --bank 0 new subsamples")
    ap.add_argument("--max-views", type=int, default=None)
    ap.add_argument(
        "--views-per-seed", type=int, default=1, help="decode each seed at its k best predicted views (the policy's)"
    )
    ap.add_argument("--cell-hits", action="store_true", help="first print how often the decoded cells are labelled")
    ap.add_argument("--swaps", nargs="*", default=["none", *ALL, "score", "all", *(f"all-{h}" for h in ALL)])
    args = ap.parse_args()
    torch.set_num_threads(1)
    model = load_checkpoint(str(args.checkpoint)).eval()
    views = ShardViews(
        args.data,
        args.split,
        args.labels,
        model.cfg.num_points,
        seed=args.seed,
        bank=args.bank,
        visible_radius=0.01,
        normals=model.cfg.input_normals,
    )
    decode_cfg = NetworkPolicy(args.checkpoint).decode_config
    print(f"`{' '.join(sys.argv)}`\n")
    if args.cell_hits:
        hits = inference_cell_hits(model, views, args.passes, decode_cfg.cells_per_seed or 1, args.max_views)
        print("cell hits at inference (graspable seeds): " + ", ".join(f"{k} {v:.3f}" for k, v in hits.items()))
        print()
    print("| heads replaced by their targets | mesh mAP | AP0.3 | AP0.7 |\n|---|---:|---:|---:|")
    for swap in args.swaps:
        builder = rows_builder(model, views, heads_of(swap), args.passes, decode_cfg, args.views_per_seed)
        r = split_ap(builder, args.data, args.split, args.labels, args.max_views, progress=False, scoring="mesh")
        print(f"| {swap} | {r['mAP']:.2f} | {r['AP0.3']:.2f} | {r['AP0.7']:.2f} |", flush=True)


if __name__ == "__main__":
    main()
