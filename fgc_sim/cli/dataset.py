"""fgc-sim-dataset: generate training / test shards from the simulator (resumable).

    fgc-sim-dataset --out data/sim --workers 2
    fgc-sim-dataset --out data/tiny --train-scenes 4 --test-scenes 1 --splits train test_seen
    fgc-sim-dataset --out data/sim-real --real-objects --workers 2   # procedural + shipped YCB scans

Each scene drops procedural objects of the training families (or the held-out ones for
test_similar / test_novel; with --real-objects the shipped YCB scans join the pools),
renders --views-per-scene depth views from random camera poses and stores their clouds
with the objects' grasp labels. Re-running the same command into the same --out skips
the shards already there.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from fgc_sim.cli.common import (
    UsageError,
    add_backend_flags,
    check_out_dir,
    command,
    make_parser,
    nonnegative_int,
    open_backend,
    positive_int,
)

PROG = "fgc-sim-dataset"
SPLITS = ("train", "test_seen", "test_similar", "test_novel")
#: DatasetConfig's fields: (default, help). Here so that --help imports nothing heavy;
#: tests/test_cli_probes.py checks them against fgc_sim.data.generate.DatasetConfig.
CONFIG_FLAGS: dict[str, tuple[object, str]] = {
    "train_scenes": (120, "scenes of the train split"),
    "test_scenes": (12, "scenes of each test split"),
    "views_per_scene": (4, "depth views rendered per scene, from random camera poses"),
    "objects_per_scene": ((3, 5), "fewest and most objects dropped per scene (two numbers)"),
    "points_per_view": (20000, "points stored per view (the networks' input size)"),
    "per_family_train": (4, "objects per training family (train and test_seen)"),
    "per_family_similar": (2, "new objects per training family (test_similar)"),
    "per_family_novel": (4, "objects per held-out family (test_novel)"),
    "extra_train_per_family": (
        0,
        "more objects per training family for train only (not test_seen); the test splits stay as without them",
    ),
    "scan_variants": (
        0,
        "scale variants per training scan for train only (needs --real-objects): each scan stretched "
        "by up to 25 %% per axis, the committed convex parts with it",
    ),
    "label_points": (80, "grasp points labelled per object"),
    "seed": (0, "seed of the scenes, poses and views"),
    "real_objects": (False, "add the shipped YCB scans to the object pools (train / similar / novel by category)"),
}


def build_parser() -> argparse.ArgumentParser:
    p = make_parser(PROG, __doc__)
    p.add_argument(
        "--out", type=Path, required=True, help="dataset folder (shards go to OUT/<split>/; an existing one is resumed)"
    )
    p.add_argument("--splits", nargs="+", choices=SPLITS, default=list(SPLITS), help="which splits to generate")
    p.add_argument(
        "--workers",
        type=positive_int,
        metavar="N",
        help="worker processes rendering scenes; default: 1 with --backend pool, every CPU of the Ray "
        "cluster (or of this machine) with --backend ray",
    )
    add_backend_flags(p)
    for name, (default, text) in CONFIG_FLAGS.items():
        flag = f"--{name.replace('_', '-')}"
        if isinstance(default, tuple):
            p.add_argument(flag, type=positive_int, nargs=2, metavar=("MIN", "MAX"), default=list(default), help=text)
        elif name == "seed":
            p.add_argument(flag, type=int, default=default, help=text)
        elif isinstance(default, bool):
            p.add_argument(flag, action=argparse.BooleanOptionalAction, default=default, help=text)
        else:  # a count: at least 1, or at least 0 where 0 is the default (none extra)
            p.add_argument(flag, type=nonnegative_int if default == 0 else positive_int, default=default, help=text)
    return p


@command(PROG)
def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    check_out_dir(args.out, allow_existing=True)
    from fgc_sim.data.generate import DatasetConfig, generate_dataset

    values = {name: getattr(args, name) for name in CONFIG_FLAGS}
    values["objects_per_scene"] = tuple(values["objects_per_scene"])
    if values["objects_per_scene"][0] > values["objects_per_scene"][1]:
        raise UsageError(f"--objects-per-scene {values['objects_per_scene']}: MIN is larger than MAX")
    if values["scan_variants"] and not values["real_objects"]:
        n = values["scan_variants"]
        raise UsageError(f"--scan-variants {n}: the variants are of the real scans; add --real-objects")
    config = DatasetConfig(**values)
    backend = open_backend(args, args.workers, pool_default=1)
    try:
        paths = generate_dataset(args.out, config, splits=args.splits, backend=backend)
    except ValueError as exc:
        raise UsageError(str(exc)) from None
    finally:
        backend.close()
    print(f"{len(paths)} shards under {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
