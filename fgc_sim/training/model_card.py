"""Ship a trained run as a policy: ``policies/<name>/model.pt`` plus a model card.

The card records what anyone needs to reproduce or judge the checkpoint: the commands
(dataset and training), the dataset configuration, seed, wall time, device, final losses,
parameter count, and the AP when it has been measured. Shipping a run:

    python -m fgc_sim.training.model_card --run runs/fgc-hpm --name fgc-hpm --data data/sim \
        --ap eval/ap/ap.json --ap eval/ap-mesh/ap.json
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

from fgc_sim.cache import atomic_write
from fgc_sim.nets.targets import DEFAULT_MATCH_RADIUS


def dataset_command(dataset: dict[str, Any], out: str = "data/sim") -> str:
    """The ``fgc-sim-dataset`` line that regenerates a dataset from its ``dataset.json`` config."""
    from fgc_sim.data.generate import DatasetConfig

    def plain(v: Any) -> Any:
        return list(v) if isinstance(v, (list, tuple)) else v

    default = {k: plain(v) for k, v in asdict(DatasetConfig()).items()}
    parts = [f"fgc-sim-dataset --out {out} --workers 2"]
    for name, value in dataset.items():
        value = plain(value)
        if name in default and value != default[name]:
            flag = f"--{name.replace('_', '-')}"
            if isinstance(value, bool):  # BooleanOptionalAction: --flag / --no-flag
                parts.append(flag if value else f"--no-{name.replace('_', '-')}")
                continue
            text = " ".join(map(str, value)) if isinstance(value, list) else str(value)
            parts.append(f"{flag} {text}")
    return " ".join(parts)


def render_card(
    name: str,
    summary: dict[str, Any],
    dataset: dict[str, Any],
    commands: list[str],
    ap: dict[str, dict[str, Any]] | None = None,
) -> str:
    """The card's Markdown; ``ap`` maps a scoring ("lookup", "mesh") to its per-split AP results."""
    tc = summary["train_config"]
    model = "FGC-GraspNet" if tc["model"] == "fgc" else "GraspNet baseline (Fang et al.)"
    if tc["model"] == "fgc" and tc.get("depth_classification") is False:
        model += ", no depth classification (ablation)"
    hist = summary.get("history", [])
    per_epoch = ", ".join(f"{h['loss']:.4f}" for h in hist)
    lines = [
        f"# {name}",
        "",
        f"{model}, `{tc['preset']}` preset, trained by fgc-sim on **{tc['labels'].upper()}** labels of the simulator's "
        + (
            "procedural training objects and the shipped YCB scans of the training split"
            if dataset.get("real_objects")
            else "procedural training objects"
        )
        + ". Not trained on GraspNet-1Billion.",
        "",
        "## Reproduce",
        "",
        "```bash",
        *commands,
        "```",
        "",
        "## Facts",
        "",
        "| | |",
        "|---|---|",
        f"| parameters | {summary['parameters']:,} |",
        f"| epochs / steps | {summary['epochs_done']} / {summary['steps']} (batch {tc['batch_size']}) |",
        f"| seed | {tc['seed']} |",
        f"| training views (`--teacher-views`) | {_teacher(tc)} |",
        f"| view loss | {_view_loss(tc)} |",
        f"| seed-to-label matching | {_matching(tc)} |",
        f"| angle / depth targets, seeds | {tc.get('rd_targets', 'argmax')}, {tc.get('rd_seeds', 'graspable')} |",
        f"| subsamples per view, augmentation | {tc.get('bank', 0) or 'fresh each epoch'}, "
        f"{'mirror + tilt' if tc.get('augment') else 'none'}"
        f"{', D435 depth noise' if tc.get('depth_noise') else ''} |",
        f"| BatchNorm statistics | {_batchnorm(summary)} |",
        f"| seed features | {_seed_features(tc)} |",
        f"| input per point | {_input_channels(tc)} |",
        f"| positives | {_positives(tc)} |",
        f"| training crop frame, RD-head | {_crop_and_head(tc)} |",
        f"| wall time | {summary['wall_seconds'] / 60:.1f} min on {summary['device']} |",
        f"| final epoch loss | {summary['final_loss']:.4f} |",
        f"| loss per epoch | {per_epoch} |",
        f"| dataset | {dataset.get('train_scenes')} train scenes x {dataset.get('views_per_scene')} views, "
        f"{dataset.get('points_per_view')} points/view, seed {dataset.get('seed')} |",
    ]
    for scoring, per_split in (ap or {}).items():
        for split, r in per_split.items():
            lines.append(
                f"| AP {split} (HPM ground truth, {scoring}) | mAP {r['mAP']:.2f}, AP0.3 {r['AP0.3']:.2f}, "
                f"AP0.7 {r['AP0.7']:.2f} ({r['views']} views) |"
            )
    from fgc_sim.policies.network import DECODE_VARIANTS, DEFAULT_CELLS_PER_SEED, DEFAULT_COLLISION_VOXEL

    lines += [
        "",
        f"As a policy (`NetworkPolicy`, and the AP above) it decodes each seed's {DEFAULT_CELLS_PER_SEED} "
        f"best-scored (angle, depth) cells besides its classified one and checks collisions on a "
        f'{1000 * DEFAULT_COLLISION_VOXEL:g} mm voxel grid (docs/networks.md, "The shipped checkpoints").',
        "",
    ]
    for variant, (base, defaults, why, measured) in DECODE_VARIANTS.items():
        if base == name:
            with_args = ", ".join(f"`{k}={v}`" for k, v in defaults.items())
            text = f"Registered decode variant `{variant}`: these weights with {with_args}: {why}"
            lines += [f"{text}; measured in {measured}.", ""]
    lines += [
        "Loss curves: `loss.png`. Success rates of this policy: `eval/` tables.",
        "",
    ]
    return "\n".join(lines)


def _view_loss(tc: dict[str, Any]) -> str:
    if tc.get("view_loss", "mse") == "softmax":
        return "cross-entropy over the 300 views against the normalised label view scores (`--view-loss softmax`)"
    return f"MSE, targets > 0 weighted {tc.get('view_positive_weight', 1.0):g}x"


def _crop_and_head(tc: dict[str, Any]) -> str:
    frame = (
        "the camera template frame inference crops in (`--crop-frame template`)"
        if tc.get("crop_frame") == "template"
        else "the label's own view frame (GraspNet's)"
    )
    head = (
        "wide: 32 points per crop, crop and operation MLPs 128-128 (`--wide-head`)"
        if tc.get("wide_head")
        else "the preset's"
    )
    return f"{frame}; {head}"


def _seed_features(tc: dict[str, Any]) -> str:
    if tc.get("seed_sa1_skip"):
        return "FP2 output plus the seed's own SA1 feature (`--seed-sa1-skip`)"
    return "FP2 output (GraspNet's)"


def _input_channels(tc: dict[str, Any]) -> str:
    if tc.get("input_normals"):
        return "xyz and the cloud's estimated normal, also rotated into each crop (`--input-normals`)"
    return "xyz (both papers')"


def _positives(tc: dict[str, Any]) -> str:
    if tc.get("executed_gripper"):
        return (
            "label grasps free under the label gripper and under the simulated RG2 as the executor moves it "
            "(`--executed-gripper`)"
        )
    return "label grasps free under the label gripper (graspnetAPI's)"


def _matching(tc: dict[str, Any]) -> str:
    visible = tc.get("visible_radius")
    seen = f", label points within {1000 * visible:g} mm of the view's cloud" if visible else ""
    if tc.get("matching", "own_object") == "any_object":
        return "nearest label point of any object (GraspNet's)" + seen
    if tc.get("matching") == "slide":
        return (
            "seed-centred crops, targets the label grasps reached by sliding along each cell's closing axis, "
            "with a centre-offset head (`--matching slide`)" + seen
        )
    return (
        f"nearest label point of the seed's object within {1000 * tc.get('match_radius', DEFAULT_MATCH_RADIUS):g} mm"
        + seen
    )


def _batchnorm(summary: dict[str, Any]) -> str:
    n = summary.get("bn_recalibrated_batches", 0)
    if n:
        return f"re-estimated on {n} training batches with the final weights"
    return (
        "running averages of training (momentum schedule by steps)" if "total_steps" in summary else "running averages"
    )


def _teacher(tc: dict[str, Any]) -> str:
    share = tc.get("teacher_views", 0.0)
    if not share:
        return "predicted top view (GraspNet's scheme)"
    return f"{share:.0%} of labelled seeds at their best labelled view, the rest at the predicted one"


def ship(
    run_dir: Path,
    dest: Path,
    name: str,
    commands: list[str],
    dataset_root: Path,
    ap: dict[str, dict[str, Any]] | None = None,
) -> Path:
    """Copy ``run_dir/model.pt`` and ``loss.png`` to ``dest`` and write ``dest/README.md``."""
    run_dir, dest = Path(run_dir), Path(dest)
    summary = json.loads((run_dir / "summary.json").read_text())
    dataset = json.loads((Path(dataset_root) / "dataset.json").read_text())["config"]
    dest.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run_dir / "model.pt", dest / "model.pt")
    if (run_dir / "loss.png").exists():
        shutil.copyfile(run_dir / "loss.png", dest / "loss.png")
    card = render_card(name, summary, dataset, commands, ap)
    atomic_write(dest / "README.md", lambda p: p.write_text(card))
    atomic_write(dest / "summary.json", lambda p: p.write_text(json.dumps(summary, indent=1) + "\n"))
    return dest


#: ``TrainConfig`` fields a reproduce line leaves out: where and how fast a run ran and what it
#: wrote on the way (snapshots), not what it learned.
MACHINE_FIELDS = ("max_minutes", "device", "threads", "data", "compile", "snapshot_every")


def train_command(tc: dict[str, Any], out: str, data: str = "data/sim") -> str:
    """The ``fgc-sim-train`` line that reproduces a run's ``train_config`` (every non-default flag)."""
    from fgc_sim.cli.train import FLAG_HELP
    from fgc_sim.training.trainer import TrainConfig

    default = TrainConfig()
    parts = [f"fgc-sim-train --model {tc['model']} --labels {tc['labels']} --preset {tc['preset']}"]
    if tc.get("depth_classification") is False:
        parts.append("--no-depth")
    for name in FLAG_HELP:
        if name in MACHINE_FIELDS or name in ("labels", "preset"):
            continue
        value = tc.get(name, getattr(default, name))
        if value == getattr(default, name):
            continue
        flag = "--" + name.replace("_", "-")
        if isinstance(value, bool):
            parts.append(flag)  # store_true flags: only True differs from the default
        elif value is None:
            raise ValueError(f"train_config.{name} = None is not fgc-sim-train's default and has no flag")
        else:
            parts.append(f"{flag} {value}")
    parts.append(f"--data {data} --out {out}")
    return " ".join(parts)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m fgc_sim.training.model_card",
        description="Copy a training run into policies/<name>/ and write its model card.",
    )
    p.add_argument("--run", type=Path, required=True, help="fgc-sim-train's --out folder")
    p.add_argument("--name", required=True, help="the policy name (policies/<name>/)")
    p.add_argument("--data", type=Path, required=True, help="the dataset the run was trained on")
    p.add_argument(
        "--ap",
        type=Path,
        action="append",
        default=[],
        help="an fgc-sim-ap ap.json whose row named --name (or --ap-row) goes into the card (repeatable)",
    )
    p.add_argument(
        "--ap-row",
        default=None,
        help="the row of --ap to take when the run was evaluated under another name (its run folder's, say)",
    )
    p.add_argument("--dest", type=Path, default=None, help="default: policies/<name> in the project")
    args = p.parse_args(argv)
    from fgc_sim.policies.network import policies_dir

    try:
        summary = json.loads((args.run / "summary.json").read_text())
        dataset = json.loads((args.data / "dataset.json").read_text())["config"]
        # the folder as given (data/sim-real-x8, ...); an absolute one by the dataset's usual name
        usual = "data/sim-real" if dataset.get("real_objects") else "data/sim"
        data_dir = usual if args.data.is_absolute() else args.data.as_posix()
        commands = [
            "pip install torch==2.13.0 -e .",
            dataset_command(dataset, data_dir),
            train_command(summary["train_config"], f"runs/{args.name}", data_dir),
            f"mkdir -p policies/{args.name} && cp runs/{args.name}/model.pt policies/{args.name}/",
        ]
        ap = {}
        row = args.ap_row or args.name
        for path in args.ap:
            table = json.loads(path.read_text())
            if row not in table["results"]:
                raise ValueError(f"{path} has no row named {row!r} (rows: {', '.join(table['results'])})")
            ap[table["scoring"]] = table["results"][row]
        dest = ship(args.run, args.dest or policies_dir() / args.name, args.name, commands, args.data, ap)
    except (FileNotFoundError, ValueError, KeyError) as exc:
        print(f"model_card: {exc}", file=sys.stderr)
        return 2
    print(f"wrote {dest}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
