"""Ship a trained run as a policy: ``policies/<name>/model.pt`` plus a model card.

The card records what anyone needs to reproduce or judge the checkpoint: the commands
(dataset and training), the dataset configuration, seed, wall time, device, final losses,
parameter count, and the AP when it has been measured.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

from fgc_sim.cache import atomic_write
from fgc_sim.nets.targets import DEFAULT_MATCH_RADIUS


def render_card(name: str, summary: dict[str, Any], dataset: dict[str, Any], commands: list[str],
                ap: dict[str, Any] | None = None) -> str:
    tc = summary["train_config"]
    model = "FGC-GraspNet" if tc["model"] == "fgc" else "GraspNet baseline (Fang et al.)"
    if tc["model"] == "fgc" and tc.get("depth_classification") is False:
        model += ", no depth classification (ablation)"
    hist = summary.get("history", [])
    per_epoch = ", ".join(f"{h['loss']:.4f}" for h in hist)
    lines = [
        f"# {name}", "",
        f"{model}, `{tc['preset']}` preset, trained by fgc-sim on **{tc['labels'].upper()}** labels of the simulator's "
        "procedural training objects. Not trained on GraspNet-1Billion.", "",
        "## Reproduce", "", "```bash", *commands, "```", "",
        "## Facts", "",
        "| | |", "|---|---|",
        f"| parameters | {summary['parameters']:,} |",
        f"| epochs / steps | {summary['epochs_done']} / {summary['steps']} (batch {tc['batch_size']}) |",
        f"| seed | {tc['seed']} |",
        f"| training views (`--teacher-views`) | {_teacher(tc)} |",
        f"| view-loss weight of targets > 0 | {tc.get('view_positive_weight', 1.0):g} |",
        f"| seed-to-label match radius | {1000 * tc.get('match_radius', DEFAULT_MATCH_RADIUS):g} mm |",
        f"| wall time | {summary['wall_seconds'] / 60:.1f} min on {summary['device']} |",
        f"| final epoch loss | {summary['final_loss']:.4f} |",
        f"| loss per epoch | {per_epoch} |",
        f"| dataset | {dataset.get('train_scenes')} train scenes x {dataset.get('views_per_scene')} views, "
        f"{dataset.get('points_per_view')} points/view, seed {dataset.get('seed')} |",
    ]
    if ap:
        for split, r in ap.items():
            lines.append(f"| AP {split} (HPM ground truth) | mAP {r['mAP']:.2f}, AP0.3 {r['AP0.3']:.2f}, "
                         f"AP0.7 {r['AP0.7']:.2f} ({r['views']} views) |")
    lines += ["", "Loss curves: `loss.png`. Success rates of this policy: `eval/` tables.", ""]
    return "\n".join(lines)


def _teacher(tc: dict[str, Any]) -> str:
    share = tc.get("teacher_views", 0.0)
    if not share:
        return "predicted top view (GraspNet's scheme)"
    return f"{share:.0%} of labelled seeds at their best labelled view, the rest at the predicted one"


def ship(run_dir: Path, dest: Path, name: str, commands: list[str], dataset_root: Path,
         ap: dict[str, Any] | None = None) -> Path:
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
