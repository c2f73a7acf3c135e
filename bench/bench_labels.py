"""Throughput of the grasp labeller: one object's full 300 x 12 x 4 set for 100 points.

    python bench/bench_labels.py                       # YCB mug scan if present, else a capsule
    python bench/bench_labels.py --mesh path/to/mesh.obj --points 100 --tracemalloc

Prints labelled grasps per second, wall time and peak memory (max RSS of the process, and
with --tracemalloc the peak of Python/numpy allocations). Caching is off. Goal: < 2 min.
"""

from __future__ import annotations

import argparse
import json
import platform
import resource
import time
import tracemalloc
from pathlib import Path

import numpy as np
import trimesh

from fgc_sim.grasp.labels import LabelParams, compute_object_labels
from fgc_sim.paths import PROJECT_ROOT

_MUG = PROJECT_ROOT.parent / "shared" / "data" / "ycb_sample" / "025_mug" / "textured.obj"


def _mesh(path: str | None) -> tuple[str, trimesh.Trimesh, np.ndarray]:
    if path is None and _MUG.is_file():
        path = str(_MUG)
    if path is None:
        mesh = trimesh.creation.capsule(height=0.08, radius=0.03, count=[32, 32])
        return "capsule r0.03 h0.08", mesh, mesh.center_mass
    mesh = trimesh.load(path, force="mesh")
    com = mesh.center_mass if mesh.is_watertight else mesh.centroid
    return Path(path).parent.name or Path(path).stem, mesh, np.asarray(com)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mesh", default=None)
    ap.add_argument("--points", type=int, default=100)
    ap.add_argument("--tracemalloc", action="store_true", help="also report numpy/Python peak (slower)")
    args = ap.parse_args()
    name, mesh, com = _mesh(args.mesh)
    params = LabelParams(max_points=args.points)
    if args.tracemalloc:
        tracemalloc.start()
    t0 = time.perf_counter()
    labels = compute_object_labels(mesh, com, params, name=name, cache=False)
    seconds = time.perf_counter() - t0
    traced = tracemalloc.get_traced_memory()[1] if args.tracemalloc else None
    n = int(labels.fcm.size)
    result = {
        "object": name,
        "faces": int(len(mesh.faces)),
        "grasp_points": int(len(labels.points)),
        "grasps": n,
        "valid": int(labels.valid.sum()),
        "seconds": round(seconds, 2),
        "grasps_per_second": round(n / seconds),
        "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "tracemalloc_peak_mib": None if traced is None else round(traced / 2**20, 1),
        "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
    }
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
