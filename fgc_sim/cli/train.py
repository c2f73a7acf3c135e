"""fgc-sim-train: train FGC-GraspNet or the GraspNet baseline on FCM or HPM labels (resumable).

    fgc-sim-dataset --out data/sim --workers 2
    fgc-sim-train --model fgc --labels hpm --data data/sim --out runs/fgc-hpm
    fgc-sim-train --model baseline --labels fcm --data data/sim --out runs/graspnet-fcm --steps 2000

Writes model.pt (config + weights + summary), last.pt (resume state), loss.csv, loss.png
and summary.json to --out. Re-running the same command resumes. Every flag is a field of
fgc_sim.training.trainer.TrainConfig (same name, dashes for underscores).

Data-parallel on several processes or nodes: start it with torchrun, e.g.
torchrun --standalone --nproc-per-node 2 -m fgc_sim.cli.train --data data/sim --out runs/ddp
(--batch-size is then the global batch, split over the processes; rank 0 writes the files;
docs/scaling.md).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import fields
from pathlib import Path

from fgc_sim.cli.common import UsageError, check_out_dir, command, make_parser

PROG = "fgc-sim-train"

#: Flag help, one per ``TrainConfig`` field with a flag (the parser and the model card's
#: reproduce line are both built from this table, so they cannot drift apart).
FLAG_HELP: dict[str, str] = {
    "labels": "grasp labels to train on: fcm (force closure) or hpm (hybrid physical metric)",
    "preset": "network size: cpu (narrow, 5,000 points) or paper (as published, 20,000 points)",
    "data": "dataset root written by fgc-sim-dataset",
    "epochs": "passes over the training views (ignored when --steps is given)",
    "steps": "optimiser steps in all: the training budget (default: epochs x views / batch size)",
    "batch_size": "clouds per optimiser step",
    "lr": "Adam learning rate (x0.1 at 8/18, 12/18 and 16/18 of the steps)",
    "seed": "seed of the weights, sample order, subsamples and augmentation",
    "max_minutes": "stop after this wall time (a later run with the same flags resumes)",
    "device": "auto (CUDA when present), cpu or cuda",
    "threads": "torch threads (default: every core this process may use)",
    "teacher_views": "fraction of labelled seeds cropped at their best labelled view (0: GraspNet's predicted view)",
    "teacher_choice": "the labelled view a teacher seed crops at: best, or sample (in proportion to the view scores)",
    "view_positive_weight": "loss weight of view-score targets > 0 (1: the paper)",
    "min_height": "drop input points at or below this height above the table (m; default: keep the table)",
    "matching": "how a seed finds its label point: own_object (within --match-radius), any_object (GraspNet's) "
    "or slide (grasps at the seed, slid along the closing axis to the middle; adds a centre-offset output)",
    "match_radius": "own_object matching: a seed this far (m) from its object's label points has no targets",
    "crop_frame": "slide matching: training crops in the label's frame (label) or the camera template frame (template)",
    "visible_radius": "only label points within this distance (m) of the view's cloud can be matched",
    "rd_targets": "angle/depth classification targets: argmax (one class) or soft (all positive cells)",
    "score_positive_weight": "loss weight of grasp-score targets > 0 (1: the paper)",
    "score_weight": "loss weight of the grasp-score regression in L_post (1: the paper)",
    "score_rank_weight": "weight of a listwise ranking term on the grasp scores in L_post (0: off, the papers)",
    "score_rank_temperature": "softmax temperature of that ranking term (scores are in [0, 1])",
    "view_loss": "view head loss: mse (regress all 300 view scores) or softmax (rank the views)",
    "rd_seeds": "seeds that train angle/depth/width: graspable (a grasp at the training view) or all",
    "bank": "fixed subsamples per training view (0: a fresh subsample every epoch)",
    "augment": "random mirror and +-30 degree tilt of each training view (GraspNet's augmentation)",
    "depth_noise": "add the evaluation camera's D435 axial depth noise (1-1.5 mm) to each training cloud",
    "bn_recalibration": "re-estimate BatchNorm statistics on this many training batches before saving (0: off)",
    "seed_sa1_skip": "give each seed its own SA1 feature (a skip into FP2) besides the 10 cm SA2 context",
    "input_normals": "give each input point its estimated surface normal (backbone input; rotated into each crop)",
    "wide_head": "cpu preset: a wider RD-head (32 points per crop, crop and operation MLPs 128-128)",
    "executed_gripper": "grasps the simulated RG2 (opened to width + 2 cm, driven in from its standoff) meets "
    "another object or its own with are not positives",
    "compile": "torch.compile the dense layers (falls back to eager where compiling fails)",
    "snapshot_every": "also write snapshots/step_NNNNNNN.pt every this many steps, for learning curves (0: off)",
}


def _choices() -> dict[str, tuple[str, ...]]:
    from fgc_sim.nets.loss import RD_TARGETS, VIEW_LOSSES
    from fgc_sim.nets.targets import MATCHINGS
    from fgc_sim.training.trainer import CROP_FRAMES, RD_SEEDS

    return {
        "labels": ("fcm", "hpm"),
        "preset": ("cpu", "paper"),
        "matching": MATCHINGS,
        "rd_targets": RD_TARGETS,
        "rd_seeds": RD_SEEDS,
        "view_loss": VIEW_LOSSES,
        "crop_frame": CROP_FRAMES,
        "teacher_choice": ("best", "sample"),
    }


def _flag_type(annotation: str) -> type:
    """The argparse type of a ``TrainConfig`` field from its (string) annotation."""
    for name, kind in (("float", float), ("int", int)):
        if name in annotation:
            return kind
    return str


def build_parser() -> argparse.ArgumentParser:
    from fgc_sim.training.trainer import TrainConfig

    d = TrainConfig()
    p = make_parser(PROG, __doc__)
    p.add_argument(
        "--model",
        choices=("fgc", "graspnet", "baseline"),
        default="fgc",
        help="fgc = FGC-GraspNet; graspnet or baseline = the GraspNet baseline (Fang et al.)",
    )
    p.add_argument(
        "--no-depth", action="store_true", help="ablation 'ours (no depth)': stacked cylinders, no depth classes"
    )
    choices = _choices()
    for f in fields(TrainConfig):
        if f.name not in FLAG_HELP:
            continue
        flag = "--" + f.name.replace("_", "-")
        default = getattr(d, f.name)
        if isinstance(default, bool):
            p.add_argument(flag, action="store_true", help=FLAG_HELP[f.name])
            continue
        p.add_argument(
            flag, type=_flag_type(str(f.type)), default=default, choices=choices.get(f.name), help=FLAG_HELP[f.name]
        )
    p.add_argument("--out", type=Path, required=True, help="run folder (model.pt, last.pt, loss.csv, summary.json)")
    p.add_argument("--restart", action="store_true", help="ignore an existing last.pt and start again")
    return p


def config_from_args(args: argparse.Namespace):
    from fgc_sim.training.trainer import TrainConfig

    values = {name: getattr(args, name) for name in FLAG_HELP}
    model = "baseline" if args.model in ("graspnet", "baseline") else "fgc"
    return TrainConfig(model=model, depth_classification=False if args.no_depth else None, **values)


def _main_rank() -> bool:
    from fgc_sim.training.distributed import from_env

    return from_env().main


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    check_out_dir(args.out, allow_existing=True)  # an existing run folder is resumed
    if not Path(args.data).is_dir():
        raise UsageError(f"--data {args.data}: no such folder (make one with fgc-sim-dataset --out {args.data})")
    try:
        from fgc_sim.training.trainer import train

        cfg = config_from_args(args)
        summary = train(cfg, args.out, resume=not args.restart)
    except (FileNotFoundError, ValueError) as exc:
        raise UsageError(str(exc)) from None
    if summary.get("world_size", 1) > 1 and not _main_rank():
        return 0
    ranks = summary.get("world_size", 1)
    print(
        f"trained {summary['steps']} steps ({summary['epochs_done']} epochs) in {summary['wall_seconds']:.0f} s"
        + (f" on {ranks} processes" if ranks > 1 else "")
        + "; "
        f"final loss {summary['final_loss']:.4f}; wrote {args.out}/model.pt"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
