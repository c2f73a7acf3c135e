"""Side-by-side success rates of policies on the real-object set and on the stand-ins.

Reads ``results.json`` files written by ``fgc-sim-eval`` (one folder per run; a folder may
hold several policies) and prints one Markdown row per policy: single-object and clutter
success rate with its Wilson 95% interval on the real scans and on the stand-ins, and
the attempts behind each. ``fgc-sim-eval --merge`` cannot do this: it only merges runs of
one protocol setting, and these two differ in their objects by design.

    python diagnostics/real_vs_standins.py --real eval/real/baselines --standins eval/real/standins-baselines

``--exclude ID ...`` recomputes the real single-object cells without those objects (from the
attempt records), for the rate over the objects a 0-110 mm parallel gripper can hold at all.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from fgc_sim.evaluation.stats import wilson_interval


def _cell(entry: dict[str, Any] | None, unit: str) -> str:
    if entry is None:
        return "–"
    a = entry["all"]
    lo, hi = a["ci95"]
    n = a["attempts"] if unit == "attempts" else a.get("rounds_nominal", a["attempts"])
    return f"{100 * a['rate']:.1f}% [{100 * lo:.1f}, {100 * hi:.1f}] ({n} {unit})"


def _without(aggregate_single: dict[str, Any], records: list[dict[str, Any]], exclude: set[int]) -> dict[str, Any]:
    """The single-object aggregate recomputed from the attempt records without the ``exclude`` ids."""
    kept = [r for r in records if r["object_id"] not in exclude]
    wins = sum(bool(r["success"]) for r in kept)
    n = len(kept)
    rate = wins / n if n else 0.0
    return {**aggregate_single, "all": {"attempts": n, "rate": rate, "ci95": wilson_interval(wins, n)}}


def _runs(folders: list[str], exclude: set[int] = frozenset()) -> dict[str, dict[str, Any]]:
    out: dict[str, dict[str, Any]] = {}
    for folder in folders:
        path = Path(folder) / "results.json"
        if not path.is_file():
            raise FileNotFoundError(f"{path} not found")
        results = json.loads(path.read_text())
        for p in results["policies"]:
            out.setdefault(p["label"], {"source": str(folder)})
            for protocol in ("single", "clutter"):
                if protocol in p:
                    out[p["label"]][protocol] = p[protocol]["aggregate"]
            if exclude and "single" in p:
                out[p["label"]]["single"] = _without(p["single"]["aggregate"], p["single"]["records"], exclude)
    return out


def table(real: dict[str, dict[str, Any]], standins: dict[str, dict[str, Any]]) -> str:
    header = [
        "policy",
        "real single [95% CI]",
        "stand-ins single [95% CI]",
        "real clutter [95% CI]",
        "stand-ins clutter [95% CI]",
        "real from",
        "stand-ins from",
    ]
    lines = ["| " + " | ".join(header) + " |", "| :-- " + "| --: " * 4 + "| :-- | :-- |"]
    for label in real:
        r, s = real[label], standins.get(label, {})
        cells = [
            label,
            _cell(r.get("single"), "attempts"),
            _cell(s.get("single"), "attempts"),
            _cell(r.get("clutter"), "rounds"),
            _cell(s.get("clutter"), "rounds"),
            f"`{r['source']}`",
            f"`{s['source']}`" if s else "–",
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--real", nargs="+", required=True, metavar="DIR", help="fgc-sim-eval folders, real benchmark")
    ap.add_argument("--standins", nargs="+", default=[], metavar="DIR", help="fgc-sim-eval folders, stand-ins")
    ap.add_argument(
        "--exclude",
        nargs="+",
        type=int,
        default=[],
        metavar="ID",
        help="object ids left out of the real single-object cells (objects no 0-110 mm gripper holds from rest)",
    )
    args = ap.parse_args(argv)
    try:
        real, standins = _runs(args.real, set(args.exclude)), _runs(args.standins)
    except (FileNotFoundError, KeyError, json.JSONDecodeError) as exc:
        print(f"real_vs_standins: {exc}", file=sys.stderr)
        return 2
    sys.stdout.write(table(real, standins))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
