"""fgc-sim-ap: GraspNet-style AP of policies on the simulator's seen / similar / novel test views.

    fgc-sim-ap --data data/sim --policy graspnet-hpm fgc-hpm antipodal-heuristic
    fgc-sim-ap --data data/sim --policy fgc-hpm antipodal-heuristic --scoring mesh --out runs/ap-mesh
    fgc-sim-ap --data data/sim --policy fgc-hpm --policy-arg recentre=true \
        --policy-arg name='"fgc-hpm +recentre"' --scoring mesh --keep --out runs/ap-mesh

--scoring lookup scores each predicted grasp by the nearest label cell, as FGC-GraspNet's
test code does; --scoring mesh re-evaluates it on the object mesh, as graspnetAPI does.
Writes ap.json and table_ap.md in the layout of the paper's Table 1 (mAP, AP0.3 and AP0.7
per split), with the paper's RealSense numbers alongside for reference. --policies is
accepted as another name for --policy.
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
from pathlib import Path

from fgc_sim.cli.common import UsageError, check_out_dir, command, make_out_dir, make_parser, positive_int

PROG = "fgc-sim-ap"
#: Test splits a dataset must hold (fgc_sim.evaluation.ap.SPLITS; not imported here: --help stays fast).
SPLITS = ("test_seen", "test_similar", "test_novel")

#: Paper Table 1, RealSense (mAP / AP0.3 / AP0.7 for seen, unseen=similar, novel).
PAPER_TABLE1 = {
    "Fang et al.": [(37.40, 34.75, 18.79), (35.01, 30.25, 17.54), (23.22, 12.36, 3.21)],
    "Ours (no depth)": [(41.88, 41.59, 24.11), (36.75, 33.47, 19.21), (24.48, 14.61, 3.89)],
    "Ours": [(49.68, 53.06, 33.73), (40.09, 38.40, 23.31), (26.01, 17.37, 5.03)],
}


def build_parser() -> argparse.ArgumentParser:
    p = make_parser(PROG, __doc__)
    p.add_argument("--data", type=Path, required=True, help="dataset folder from fgc-sim-dataset")
    p.add_argument(
        "--policy",
        "--policies",
        dest="policies",
        nargs="+",
        required=True,
        metavar="NAME",
        help="one or more policy names (see fgc-sim-eval --list-policies) or module:Class",
    )
    p.add_argument(
        "--policy-arg",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="keyword argument for every listed policy's constructor (VALUE parsed as JSON when it "
        "can be); with name=..., that name labels the row",
    )
    p.add_argument("--metric", choices=("hpm", "fcm"), default="hpm", help="label score used as ground truth")
    p.add_argument(
        "--scoring",
        choices=("lookup", "mesh"),
        default="lookup",
        help="lookup: nearest label cell; mesh: re-evaluate each grasp on its object's mesh",
    )
    p.add_argument("--max-views", type=positive_int, default=None, help="views per split (default: all)")
    p.add_argument("--out", type=Path, default=Path("runs/ap"), help="output folder (ap.json, table_ap.md)")
    p.add_argument(
        "--keep",
        action="store_true",
        help="keep the other policies already in OUT/ap.json (same metric and views) and "
        "(re)run only the named ones; each row records the command that produced it",
    )
    p.add_argument("--overwrite", action="store_true", help="replace the results in a non-empty --out")
    return p


def check_data(root: Path) -> None:
    """A dataset folder from fgc-sim-dataset with shards in every test split, or a UsageError naming the gap."""
    if not root.is_dir():
        raise UsageError(f"--data {root}: no such folder (make one with fgc-sim-dataset --out {root})")
    if not (root / "dataset.json").is_file():
        raise UsageError(f"--data {root}: no dataset.json; not a folder written by fgc-sim-dataset")
    for split in SPLITS:
        if not any((root / split).glob("scene_*.npz")):
            raise UsageError(
                f"--data {root}: no shards in {split}/ (generate it with fgc-sim-dataset --splits {split})"
            )


SCORING_TITLES = {"lookup": "nearest label cell", "mesh": "each grasp re-evaluated on the mesh"}


def render(results: dict, metric: str, commands: dict[str, str], scoring: str = "lookup") -> str:
    from fgc_sim.evaluation.ap import SPLITS

    head = "| policy | " + " | ".join(f"{s.removeprefix('test_')} mAP | AP0.3 | AP0.7" for s in SPLITS) + " |"
    distinct = list(dict.fromkeys(commands.values()))
    if len(distinct) == 1:
        produced = [f"Command: `{distinct[0]}`"]
    else:
        produced = [
            "Commands (the rows were run at different times):",
            "",
            *[f"- {', '.join(n for n, c in commands.items() if c == cmd)}: `{cmd}`" for cmd in distinct],
        ]
    lines = [
        f"# AP on the simulator's test views ({metric.upper()} as ground truth, {SCORING_TITLES[scoring]})",
        "",
        *produced,
        "",
        head,
        "|---|" + "---|" * (3 * len(SPLITS)),
    ]
    for name, res in results.items():
        cells = [f"{res[s]['mAP']:.2f} | {res[s]['AP0.3']:.2f} | {res[s]['AP0.7']:.2f}" for s in SPLITS]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Paper Table 1 (real GraspNet-1Billion RealSense data; not comparable in absolute terms):",
        "",
        head,
        "|---|" + "---|" * (3 * len(SPLITS)),
    ]
    for name, rows in PAPER_TABLE1.items():
        lines.append(f"| {name} | " + " | ".join(f"{a:.2f} | {b:.2f} | {c:.2f}" for a, b, c in rows) + " |")
    lines += [
        "",
        "The paper's rows here: Fang et al. = `graspnet-hpm` / `graspnet-fcm` (the GraspNet baseline), "
        "Ours (no depth) = `fgc-nodepth-hpm`, Ours = `fgc-hpm` / `fgc-fcm`; by the current training recipe "
        "`graspnet-v2-*`, `fgc-wide-nodepth-hpm` and `fgc-wide-*`.",
    ]
    views = {s: next(iter(results.values()))[s]["views"] for s in SPLITS} if results else {}
    lines += ["", f"Views per split: {views}. AP in percent; protocol in docs/protocol.md.", ""]
    return "\n".join(lines)


def _previous(path: Path, metric: str, max_views: int | None, scoring: str) -> tuple[dict, dict[str, str]]:
    """Rows of an earlier ``ap.json`` that ``--keep`` may reuse (same metric, scoring and view budget)."""
    if not path.is_file():
        return {}, {}
    old = json.loads(path.read_text())
    made = (old.get("metric"), old.get("max_views"), old.get("scoring", "lookup"))
    if made != (metric, max_views, scoring):
        raise ValueError(
            f"{path} was made with metric {made[0]!r}, max_views {made[1]!r}, scoring {made[2]!r}; "
            f"this run uses {metric!r}, {max_views!r}, {scoring!r}: use another --out or drop --keep"
        )
    results = old.get("results", {})
    commands = old.get("commands") or {name: old.get("command", "?") for name in results}
    return results, commands


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    check_data(args.data)
    out = check_out_dir(
        args.out, overwrite=args.overwrite, allow_existing=args.keep, how_to_reuse="--overwrite or --keep"
    )
    from fgc_sim.cache import atomic_write
    from fgc_sim.cli.eval import parse_policy_args
    from fgc_sim.evaluation.ap import evaluate_ap
    from fgc_sim.evaluation.config import PolicySpec
    from fgc_sim.evaluation.preflight import PreflightError, build_policy

    command_line = shlex.join([PROG, *(argv if argv is not None else sys.argv[1:])])
    out_json = out / "ap.json"
    results: dict = {}
    commands: dict[str, str] = {}
    if args.keep:
        try:
            results, commands = _previous(out_json, args.metric, args.max_views, args.scoring)
        except (ValueError, OSError) as exc:
            raise UsageError(str(exc)) from None
    kwargs = parse_policy_args(args.policy_arg)
    policies = []
    for name in args.policies:  # pre-flight: every policy builds before the first one runs
        try:
            policies.append((name, build_policy(PolicySpec(name, name, kwargs))))
        except PreflightError as exc:
            raise UsageError(str(exc)) from None
    for name, policy in policies:
        label = str(dict(kwargs).get("name", name))
        results[label] = evaluate_ap(
            policy, args.data, metric=args.metric, max_views=args.max_views, scoring=args.scoring
        )
        commands[label] = command_line
    make_out_dir(out)
    payload = {
        "metric": args.metric,
        "scoring": args.scoring,
        "max_views": args.max_views,
        "commands": commands,
        "results": results,
    }
    atomic_write(out_json, lambda p: p.write_text(json.dumps(payload, indent=1) + "\n"))
    table = render(results, args.metric, commands, args.scoring)
    atomic_write(out / "table_ap.md", lambda p: p.write_text(table))
    print(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
