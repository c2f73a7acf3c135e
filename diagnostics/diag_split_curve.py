"""Learning curve on the test splits: mesh mAP of a run's snapshots against steps, per split.

    python diagnostics/diag_split_curve.py --run runs/fgc-wide-normals-hpm-x8-s1 --data data/sim-real \
        --max-views 16 --reference eval/ap-mesh-real-wide/ap_graspnet_v2_reach_box.json:antipodal-heuristic \
        --out eval/normals_x8_s1/curve_hpm

``bench/bench_memorisation.py --curve`` answers "does the network still fit its training views
better with more steps"; this answers the question a step budget needs: does it still get
better on views it was not trained on (seen, similar, novel objects), or has it stopped, or
does it start to overfit? The run must have been trained with ``--snapshot-every N``. Each
snapshot and the run's ``model.pt`` plan through ``NetworkPolicy``'s plain decode (no priors)
on the first ``--max-views`` views of every split, scored by ``fgc-sim-ap``'s mesh
re-evaluation (``fgc_sim.evaluation.ap.evaluate_ap``, the same per-view seeds). Snapshots keep
BatchNorm statistics as training left them; ``model.pt`` has them re-estimated
(``--bn-recalibration``), so its point is marked apart. Writes ``curve.json``, ``curve.md``
(a Markdown table headed by the command) and ``curve.png`` (mAP per split against steps over
the training loss, with the reference policy's mAP per split as dashed lines).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fgc_sim.cache import atomic_write  # noqa: E402
from fgc_sim.evaluation.ap import SPLITS, evaluate_ap  # noqa: E402
from fgc_sim.policies.network import NetworkPolicy  # noqa: E402
from fgc_sim.training.trainer import plot_loss_on_twin_axis, snapshot_path  # noqa: E402

SPLIT_COLOURS = {"test_seen": "tab:blue", "test_similar": "tab:orange", "test_novel": "tab:red"}


def snapshot_steps(run: Path) -> list[tuple[int, Path]]:
    """``(step, path)`` of every ``snapshots/step_NNNNNNN.pt`` in ``run``, by step."""
    found = []
    for path in snapshot_path(run, 0).parent.glob("step_*.pt"):
        stem = path.stem.removeprefix("step_")
        if stem.isdigit():
            found.append((int(stem), path))
    return sorted(found)


def final_step(run: Path) -> int:
    """The step count of ``run/model.pt`` from ``run/summary.json``."""
    summary = json.loads((run / "summary.json").read_text())
    return int(summary["steps"])


def read_reference(spec: str, max_views: int | None) -> tuple[str, dict[str, float]]:
    """``ap.json:ROW`` -> (row name, mAP per split) from a committed ``fgc-sim-ap`` mesh result on as many views."""
    path, _, row = spec.rpartition(":")
    if not path:
        raise SystemExit(f"--reference takes AP_JSON:ROW (an fgc-sim-ap ap.json and one of its rows); got {spec!r}")
    stored = json.loads(Path(path).read_text())
    if stored.get("scoring") != "mesh" or stored.get("max_views") != max_views:
        raise SystemExit(
            f"--reference: {path} was scored {stored.get('scoring')!r} on max_views={stored.get('max_views')}, "
            f"not mesh on {max_views} views per split"
        )
    results = stored["results"]
    if row not in results:
        raise SystemExit(f"--reference: {path} has no row {row!r}; rows: {', '.join(results)}")
    return row, {split: float(entry["mAP"]) for split, entry in results[row].items()}


def curve_points(run: Path, data: Path, max_views: int | None) -> list[dict]:
    """mAP per split of each snapshot, then of ``model.pt``."""
    checkpoints = [(step, path, "as trained") for step, path in snapshot_steps(run)]
    checkpoints.append((final_step(run), run / "model.pt", "re-estimated"))
    points = []
    for step, path, bn in checkpoints:
        result = evaluate_ap(NetworkPolicy(str(path)), data, scoring="mesh", max_views=max_views, progress=False)
        points.append({"step": step, "checkpoint": str(path), "bn": bn, **{s: result[s]["mAP"] for s in SPLITS}})
        print(f"step {step}: " + " / ".join(f"{points[-1][s]:.2f}" for s in SPLITS), flush=True)
    return points


def markdown(points: list[dict], reference: tuple[str, dict[str, float]] | None, command: str) -> str:
    header = "| step | BatchNorm statistics | seen | similar | novel |\n|---:|---|---:|---:|---:|"
    lines = [f"`{command}`", "", header]
    for p in points:
        lines.append(f"| {p['step']} | {p['bn']} | " + " | ".join(f"{p[s]:.2f}" for s in SPLITS) + " |")
    if reference:
        name, maps = reference
        lines.append(f"| ({name}) | | " + " | ".join(f"{maps[s]:.2f}" for s in SPLITS) + " |")
    return "\n".join(lines) + "\n"


def plot(run: Path, points: list[dict], reference: tuple[str, dict[str, float]] | None, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    trained = [p for p in points if p["bn"] == "as trained"]
    for split in SPLITS:
        c = SPLIT_COLOURS[split]
        label = split.removeprefix("test_")
        ax.plot([p["step"] for p in trained], [p[split] for p in trained], "o-", c=c, label=f"{label} (snapshots)")
        ax.plot([points[-1]["step"]], [points[-1][split]], "s", c=c, mfc="none", ms=9)
        if reference:
            ax.axhline(reference[1][split], ls="--", c=c, lw=0.8)
    ax.plot([], [], "s", c="grey", mfc="none", label="model.pt (BN re-estimated)")
    if reference:
        ax.plot([], [], "--", c="grey", lw=0.8, label=reference[0])
    ax.set_xlabel("optimiser step")
    ax.set_ylabel("mesh mAP on the test views (%)")
    plot_loss_on_twin_axis(ax, run / "loss.csv", alpha=0.3)
    ax.legend(loc="lower right", fontsize=7)
    ax.set_title(f"{run.name}: mesh mAP on the test splits against steps")
    fig.tight_layout()
    fig.savefig(out / "curve.png", dpi=120)
    plt.close(fig)


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--run", type=Path, required=True, help="a run folder trained with --snapshot-every")
    ap.add_argument("--data", type=Path, required=True, help="dataset folder with the test splits")
    ap.add_argument("--max-views", type=int, default=16, help="views per split (default 16)")
    ap.add_argument("--reference", help="AP_JSON:ROW, a committed fgc-sim-ap row on the same views, drawn as lines")
    ap.add_argument("--out", type=Path, required=True, help="folder for curve.json, curve.md, curve.png")
    args = ap.parse_args(argv)
    if not snapshot_steps(args.run):
        raise SystemExit(f"{args.run}: no snapshots/step_*.pt (train with --snapshot-every N)")
    if not (args.run / "model.pt").exists() or not (args.run / "summary.json").exists():
        raise SystemExit(f"{args.run}: no model.pt / summary.json (the run has not finished)")
    if not (args.data / "dataset.json").exists():
        raise SystemExit(f"--data {args.data}: no dataset.json (a folder written by fgc-sim-dataset)")
    reference = read_reference(args.reference, args.max_views) if args.reference else None
    command = "python diagnostics/diag_split_curve.py " + shlex.join(sys.argv[1:] if argv is None else argv)
    points = curve_points(args.run, args.data, args.max_views)
    args.out.mkdir(parents=True, exist_ok=True)
    payload = {"command": command, "max_views": args.max_views, "points": points}
    if reference:
        payload["reference"] = {"row": reference[0], "mAP": reference[1]}
    text = json.dumps(payload, indent=1) + "\n"
    atomic_write(args.out / "curve.json", lambda p: p.write_text(text))
    table = markdown(points, reference, command)
    atomic_write(args.out / "curve.md", lambda p: p.write_text(table))
    plot(args.run, points, reference, args.out)
    print(table)


if __name__ == "__main__":
    main()
