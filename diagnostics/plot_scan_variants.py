"""A picture of what ``fgc-sim-dataset --scan-variants`` trains on: scans beside their variants.

    python diagnostics/plot_scan_variants.py --ids 3 5 100 116 --variants 3 \
        --out docs/experiments/scan-variants.png

One row per scan, the scan as shipped then its variants 1..N (``fgc_sim.sim.objects.scaled``),
each drawn from the same side on the same metric axes, titled with its per-axis factors: a
reader sees how far a stretch of at most 25 % per axis moves a shape. Diagnostic only.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from fgc_sim.sim.objects.asset import load_real_object, load_scaled_real_object  # noqa: E402
from fgc_sim.sim.objects.scaled import variant_index, variant_scale  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--ids", type=int, nargs="+", default=[3, 5, 100, 116], help="shipped real object ids")
    p.add_argument("--variants", type=int, default=3, help="variants per scan (1..N)")
    p.add_argument("--out", type=Path, required=True, help="PNG to write")
    args = p.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = args.variants + 1
    fig = plt.figure(figsize=(2.6 * cols, 2.6 * len(args.ids)))
    for r, object_id in enumerate(args.ids):
        assets = [load_real_object(object_id)] + [
            load_scaled_real_object(variant_index(object_id, k)) for k in range(1, cols)
        ]
        lo = np.min([a.mesh.bounds[0] for a in assets], axis=0)
        hi = np.max([a.mesh.bounds[1] for a in assets], axis=0)
        centre, half = (lo + hi) / 2, float((hi - lo).max()) / 2
        for c, asset in enumerate(assets):
            ax = fig.add_subplot(len(args.ids), cols, r * cols + c + 1, projection="3d")
            v, f = asset.mesh.vertices, asset.mesh.faces
            ax.plot_trisurf(v[:, 0], v[:, 1], v[:, 2], triangles=f, color="0.7", edgecolor="none", shade=True)
            for setter, mid in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre):
                setter(mid - half, mid + half)
            ax.set_box_aspect((1, 1, 1))
            ax.view_init(elev=20, azim=-60)
            ax.set_axis_off()
            scale = "as scanned" if c == 0 else "x " + " / ".join(f"{s:.2f}" for s in variant_scale(object_id, c))
            ax.set_title(f"{asset.name}\n{scale}", fontsize=8)
    fig.suptitle("Shipped scans and their scale variants (per-axis factors x / y / z), same axes per row", fontsize=10)
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
