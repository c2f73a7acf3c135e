"""Training's per-scene label cache: dense half tables against shared per-object tables (SceneTable).

    python bench/bench_label_cache.py --data data/sim-real --scenes 24

For the first ``--scenes`` scenes of a training split, side by side in one run: the bytes one
scene's labels hold in the cache as dense ``(M, V, A, D)`` half-precision score and width
tables (what ``ShardViews`` kept before ``fgc_sim.nets.scene_tables``) and as ``SceneTable``s
(the scene's packed collision bits; the objects' own tables counted once, apart), the cache
for the whole split projected from them, and the time of the lookup the targets make per
sample (``table[points, views]`` for ``--seeds`` x 32 slide candidates), dense against shared,
with the values compared. Goal: a 960-scene split's cache fits beside a training run in this
machine's 24 GB, and a lookup costs a few per cent of a training step (about 0.5 s here).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402
import torch  # noqa: E402

from fgc_sim.nets.scene_tables import SceneTable  # noqa: E402
from fgc_sim.training.data import ShardViews  # noqa: E402


def scene_bytes(table: SceneTable) -> int:
    """What a scene adds to the cache: its masks and index vectors (not the shared object tables)."""
    masks = sum(m.numel() for m in table.masks) if table.masks is not None else 0
    return masks + (table.owner.numel() + table.offsets.numel()) * 8


def lookup_ms(tables, points: torch.Tensor, views: torch.Tensor, repeats: int) -> float:
    """Best-of-``repeats`` milliseconds of ``table[points, views]`` on every table (a sample's lookups)."""
    times = []
    for _ in range(repeats + 1):  # the first one warms up
        start = time.perf_counter()
        for table in tables:
            table[points, views]
        times.append(time.perf_counter() - start)
    return 1e3 * min(times[1:])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", type=Path, default=Path("data/sim-real"))
    ap.add_argument("--scenes", type=int, default=24)
    ap.add_argument("--seeds", type=int, default=1024, help="seeds per lookup (x 32 slide candidates)")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    views = ShardViews(args.data, "train", "hpm", 5000)
    n = min(args.scenes, len(views.shards))
    dense_bytes, shared_bytes, dense_ms, shared_ms, same = [], [], [], [], True
    gen = torch.Generator().manual_seed(0)
    for k in range(n):
        prep = views.prepared_world(k)
        assert isinstance(prep.scores, SceneTable) and isinstance(prep.widths, SceneTable)
        small = sum(
            v.numel() * v.element_size()
            for f in prep.__dataclass_fields__
            if f not in ("scores", "widths") and isinstance(v := getattr(prep, f), torch.Tensor)
        )
        dense_scores, dense_widths = prep.scores.dense(), prep.widths.dense()
        dense_bytes.append(small + 2 * dense_scores.numel() * dense_scores.element_size())
        shared_bytes.append(small + scene_bytes(prep.scores) + scene_bytes(prep.widths))
        points = torch.randint(0, len(prep.scores), (args.seeds, 32), generator=gen)
        view = torch.randint(0, prep.scores.shape[1], (args.seeds, 1), generator=gen).expand(-1, 32)
        same &= torch.equal(prep.scores[points, view], dense_scores[points, view])
        same &= torch.equal(prep.widths[points, view], dense_widths[points, view])
        dense_ms.append(lookup_ms((dense_scores, dense_widths), points, view, args.repeats))
        shared_ms.append(lookup_ms((prep.scores, prep.widths), points, view, args.repeats))
    objects = sum(a.numel() * a.element_size() + b.numel() * b.element_size() for a, b in views._tables.values())
    per_dense, per_shared = float(np.mean(dense_bytes)) / 1e6, float(np.mean(shared_bytes)) / 1e6
    total = len(views.shards)
    print(f"`python bench/bench_label_cache.py {' '.join(argv if argv is not None else sys.argv[1:])}`\n")
    print(f"{n} of {total} training scenes of {args.data}; {len(views._tables)} distinct objects among them.\n")
    print("| label cache | MB per scene | MB for the split's scenes | lookup ms per sample |")
    print("|---|---:|---:|---:|")
    print(f"| dense half tables | {per_dense:.2f} | {per_dense * total:.0f} | {np.median(dense_ms):.1f} |")
    print(
        f"| SceneTable (+ {objects / 1e6:.0f} MB of object tables, once) | {per_shared:.2f} | "
        f"{per_shared * total + objects / 1e6:.0f} | {np.median(shared_ms):.1f} |"
    )
    print(
        f"\nShared / dense: memory x{per_shared / per_dense:.3f}, lookup time "
        f"x{np.median(shared_ms) / np.median(dense_ms):.1f}; lookups equal: {same}."
    )
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
