"""Can the training pipeline memorise 16 views? Mesh mAP on the training views next to their label ceiling.

    python bench/bench_memorisation.py                                  # every variant, 800 steps each
    python bench/bench_memorisation.py --variants "+ D435 depth noise" --steps 3000   # one variant
    python bench/bench_memorisation.py --checkpoint runs/x/model.pt     # score an existing run instead
    python bench/bench_memorisation.py --variants "+ template-frame crops, wide RD-head (fgc-wide-*)" \
        --steps 10000 --curve 1000 --set compile=true               # learning curve: mAP against steps

A correctly wired GraspNet-style pipeline fits a handful of training views almost to their
labels. This benchmark builds (once) a 16-view training set (``fgc-sim-dataset --splits
train --train-scenes 4 --per-family-train 1``: 4 scenes, 4 views each), trains the ``cpu``
FGC-GraspNet on HPM labels for ``--steps`` steps per variant, and scores the trained
network on those same 16 views with ``fgc-sim-ap``'s mesh re-evaluation, beside the label
ceiling (the labels' own best grasps, ``bench/diag_label_ceiling.py``) and the antipodal
heuristic. Variants add the training pipeline's options one at a time (``VARIANTS``); each
network is decoded with the classifiers' cell and with the best-scored cell. The fit
checks of ``fgc_sim.training.fit_check`` (view hits, cell hits, train-vs-eval gap) come
with each row. Prints a Markdown table; ``--json`` also writes the numbers.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from fgc_sim.data.generate import DatasetConfig, generate_dataset  # noqa: E402
from fgc_sim.evaluation.ap import evaluate_ap, label_ceiling_rows, split_ap, view_observation  # noqa: E402
from fgc_sim.policies.network import NetworkPolicy  # noqa: E402
from fgc_sim.training.trainer import TrainConfig, train  # noqa: E402

#: The 16-view memorisation set.
MEMORISATION_SET = DatasetConfig(train_scenes=4, per_family_train=1)
#: The options of the training pipeline, added one at a time (later rows keep earlier ones).
VARIANTS: dict[str, dict] = {
    "first scheme": {},
    "+ BN re-estimated": {"bn_recalibration": 32},
    "+ fixed subsamples (bank 4)": {"bank": 4},
    "+ any-object matching, visible labels": {"matching": "any_object", "visible_radius": 0.01},
    "+ soft angle/depth targets": {"rd_targets": "soft"},
    "+ augmentation": {"augment": True},
    "+ slide targets, softmax view loss": {"matching": "slide", "view_loss": "softmax"},
    "+ D435 depth noise": {"depth_noise": True},
    "+ template-frame crops, wide RD-head (fgc-wide-*)": {"crop_frame": "template", "wide_head": True},
}


def variant_config(name: str, data: Path, steps: int, threads: int) -> TrainConfig:
    """A variant's ``TrainConfig``: ``cpu`` FGC-GraspNet, SA1 skip, HPM labels, every option up to ``name``."""
    overrides: dict = {}
    for key, extra in VARIANTS.items():
        overrides.update(extra)
        if key == name:
            break
    else:
        raise KeyError(f"no variant {name!r}; variants: {', '.join(VARIANTS)}")
    return TrainConfig(data=str(data), seed_sa1_skip=True, steps=steps, threads=threads, **overrides)


def ceiling(data: Path) -> float:
    def rows_for(shard, view, scene, _ordinal):
        return label_ceiling_rows(scene, view_observation(shard, view)["points"].astype(float), "hpm")

    return split_ap(rows_for, data, "train", "hpm", None, progress=False, scoring="mesh")["mAP"]


class _OtherSubsamples:
    """A policy whose per-view reset seed is shifted: the same views, other input subsamples."""

    def __init__(self, policy, shift: int):
        self.policy, self.shift = policy, shift

    def reset(self, env, seed: int) -> None:
        self.policy.reset(env, seed=seed + self.shift)

    def plan(self, observation):
        return self.policy.plan(observation)


def mesh_maps(policy, data: Path, draws: int = 1) -> list[float]:
    """Mesh mAP on the training views for each of ``draws`` sets of input subsamples (draw 0 first)."""
    return [
        evaluate_ap(_OtherSubsamples(policy, 1000 * k), data, splits=("train",), scoring="mesh", progress=False)[
            "train"
        ]["mAP"]
        for k in range(draws)
    ]


def mesh_map(policy, data: Path, draws: int = 1) -> float:
    """Mesh mAP on the training views, averaged over ``draws`` sets of input subsamples.

    Why several: one draw of a network's 5,000-of-20,000 input points moves the 16-view mAP
    by about 1.5 points (sd), as much as some of the options compared here.
    """
    return float(np.mean(mesh_maps(policy, data, draws)))


#: The decode's two ways of picking each seed's (angle, depth) cell, scored side by side.
CHOICES = ("classified", "score")


def fit_checks(run: Path, cfg: TrainConfig) -> dict[str, float]:
    from fgc_sim.nets.model import load_checkpoint
    from fgc_sim.training.fit_check import fit_report
    from fgc_sim.training.trainer import BatchMaker, _batches_of_epoch, configure_targets, training_views

    model = load_checkpoint(str(run / "model.pt"))
    configure_targets(model, cfg)
    data = training_views(cfg, model.cfg)
    maker = BatchMaker(model, data, torch.device("cpu"))
    batches = [maker.batch(b, 0) for b in _batches_of_epoch(cfg, 0, len(data))]
    return fit_report(model, batches)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("data/memorise16"), help="the 16-view set (built if missing)")
    ap.add_argument("--runs", type=Path, default=Path("runs/memorise16"), help="one training run per variant")
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS), help="variant names (see VARIANTS)")
    ap.add_argument("--steps", type=int, default=800, help="training steps per variant")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (1 is fastest on a busy 2-core machine)")
    ap.add_argument("--checkpoint", type=Path, nargs="*", default=[], help="score these model.pt files too")
    ap.add_argument("--draws", type=int, default=3, help="input subsample draws each mAP is averaged over")
    ap.add_argument(
        "--set",
        nargs="*",
        default=[],
        metavar="FIELD=VALUE",
        help="TrainConfig fields (JSON values) on top of each variant, e.g. view_loss='\"softmax\"' steps=2400",
    )
    ap.add_argument("--tag", default="", help="suffix of the run folders (keeps runs with --set apart)")
    ap.add_argument("--json", type=Path, default=None, help="also write the rows here")
    ap.add_argument(
        "--curve",
        type=int,
        default=0,
        metavar="N",
        help="also snapshot each run every N steps and print / plot its mesh mAP against steps (curve.png in the run)",
    )
    args = ap.parse_args(argv)
    if args.curve < 0:
        ap.error(f"--curve counts steps between snapshots (0: no curve), got {args.curve}")
    for name in args.variants:
        if name not in VARIANTS:
            ap.error(f"no variant {name!r}; variants: {', '.join(VARIANTS)}")
    extra = {}
    for item in args.set:
        key, sep, value = item.partition("=")
        if not sep:
            ap.error(f"--set {item!r}: expected FIELD=VALUE")
        try:
            extra[key] = json.loads(value)
        except json.JSONDecodeError:
            ap.error(f"--set {item!r}: the value is not JSON (strings need quotes: {key}='\"...\"')")
    torch.set_num_threads(args.threads)
    if not (args.data / "dataset.json").exists():
        generate_dataset(args.data, MEMORISATION_SET, splits=("train",), workers=1, progress=True)
    from fgc_sim.policies.heuristic import AntipodalHeuristicPolicy

    rows = [{"source": "label ceiling", "mAP": ceiling(args.data)}]
    rows.append({"source": "antipodal-heuristic", "mAP": mesh_map(AntipodalHeuristicPolicy(), args.data)})
    print(f"16 training views, mesh mAP: ceiling {rows[0]['mAP']:.2f}, heuristic {rows[1]['mAP']:.2f}", flush=True)
    for name in args.variants:
        try:
            cfg = replace(variant_config(name, args.data, args.steps, args.threads), **extra)
            if args.curve:
                cfg = replace(cfg, snapshot_every=args.curve)
        except (TypeError, ValueError) as exc:
            ap.error(f"--set: {exc}")
        slug = name.strip("+ ").split(" (")[0].replace(" ", "_").replace(",", "").replace("/", "-")
        run = args.runs / (slug + args.tag)
        started = time.perf_counter()
        summary = train(cfg, run, progress=False)
        minutes = (time.perf_counter() - started) / 60
        row = {
            "source": name,
            "steps": summary["steps"],
            "train_minutes": round(minutes, 2),
            "final_loss": summary["final_loss"],
            "config": asdict(cfg),
        }
        draws = {c: mesh_maps(NetworkPolicy(run / "model.pt", cell_choice=c), args.data, args.draws) for c in CHOICES}
        row.update({f"mAP_{c}": float(np.mean(maps)) for c, maps in draws.items()})
        row.update(fit_checks(run, cfg))
        if args.curve:  # the curve's last point is model.pt's first draw, scored above
            final = draws["classified"][0]
            row["curve"] = learning_curve(
                run, args.data, summary["steps"], args.curve, final, rows[0]["mAP"], rows[1]["mAP"]
            )
        rows.append(row)
        print(
            f"{name}: mAP {row['mAP_classified']:.2f} (classified cell) / {row['mAP_score']:.2f} (best-scored cell); "
            f"view hit {row.get('view_hit', float('nan')):.2f}, cell hit {row.get('cell_positive', float('nan')):.2f}, "
            f"train/eval gap {row.get('train_eval_gap_grasp_score', float('nan')):.2f} ({minutes:.1f} min)",
            flush=True,
        )
    for path in args.checkpoint:
        rows.append(
            {
                "source": str(path),
                "mAP_classified": mesh_map(NetworkPolicy(path), args.data, args.draws),
                "mAP_score": mesh_map(NetworkPolicy(path, cell_choice="score"), args.data, args.draws),
            }
        )
    print_table(rows, args.steps)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1) + "\n")


def learning_curve(
    run: Path, data: Path, steps: int, every: int, final_map: float, ceiling_map: float, heuristic_map: float
) -> list:
    """Mesh mAP (classified cell, one draw) of each snapshot of ``run``, then ``final_map`` (its
    ``model.pt``, the same draw); printed as a table and plotted beside the training loss
    (``run/curve.png``).

    The snapshots carry the BatchNorm statistics as training left them; ``model.pt`` has them
    re-estimated (``bn_recalibration``), so the last two points also show what that is worth.
    """
    from fgc_sim.training.trainer import snapshot_path

    points = []
    for step in range(every, steps + 1, every):
        path = snapshot_path(run, step)
        points.append({"step": step, "mAP": mesh_map(NetworkPolicy(path), data), "bn": "as trained"})
    points.append({"step": steps, "mAP": final_map, "bn": "re-estimated"})
    print(f"\n{run.name}: mesh mAP on the 16 training views against steps (classified cell, one draw)\n")
    print("| step | mAP | BatchNorm statistics |\n|---:|---:|---|")
    for p in points:
        print(f"| {p['step']} | {p['mAP']:.2f} | {p['bn']} |")
    plot_curve(run, points, ceiling_map, heuristic_map)
    return points


def plot_curve(run: Path, points: list[dict], ceiling_map: float, heuristic_map: float) -> None:
    """``run/curve.png``: mAP of the snapshots against steps over the loss of ``run/loss.csv``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from fgc_sim.training.trainer import plot_loss_on_twin_axis

    fig, ax = plt.subplots(figsize=(7, 4))
    trained = [p for p in points if p["bn"] == "as trained"]
    ax.plot([p["step"] for p in trained], [p["mAP"] for p in trained], "o-", label="mesh mAP (snapshots)")
    ax.plot([points[-1]["step"]], [points[-1]["mAP"]], "s", label="mesh mAP (model.pt, BN re-estimated)")
    ax.axhline(ceiling_map, ls="--", c="grey", label=f"label ceiling {ceiling_map:.1f}")
    ax.axhline(heuristic_map, ls=":", c="grey", label=f"antipodal heuristic {heuristic_map:.1f}")
    ax.axhline(65, ls="-.", c="red", lw=0.8, label="issue 18 goal 65")
    ax.set_xlabel("optimiser step")
    ax.set_ylabel("mesh mAP on the 16 training views (%)")
    ax.set_ylim(0, 100)
    plot_loss_on_twin_axis(ax, run / "loss.csv")
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title(f"{run.name}: memorisation learning curve")
    fig.tight_layout()
    fig.savefig(run / "curve.png", dpi=120)
    plt.close(fig)


def print_table(rows: list[dict], steps: int) -> None:
    print(f"\n16 training views, {steps} steps, HPM labels, mesh scoring (mAP in percent)\n")
    print(
        "| variant | mAP (classified cell) | mAP (best-scored cell) | view hit | cell hit | angle CE | "
        "train/eval gap | minutes |"
    )
    print("|---|---:|---:|---:|---:|---:|---:|---:|")

    def f(row: dict, key: str, fmt: str = ".2f") -> str:
        return format(row[key], fmt) if key in row else ""

    for row in rows:
        if "mAP" in row:
            print(f"| {row['source']} | {row['mAP']:.2f} | | | | | | |")
            continue
        print(
            f"| {row['source']} | {f(row, 'mAP_classified')} | {f(row, 'mAP_score')} | {f(row, 'view_hit')} | "
            f"{f(row, 'cell_positive')} | {f(row, 'angle_ce')} | {f(row, 'train_eval_gap_grasp_score')} | "
            f"{f(row, 'train_minutes', '.1f')} |"
        )


if __name__ == "__main__":
    main()
