"""Regenerate the committed convex decompositions of the 23 stand-ins.

Caches do not survive a move to a new machine, and CoACD takes seconds to minutes per
object, so the stand-ins' parts are committed under ``assets/objects/standins/`` as
``<cache key>.npz`` plus a ``manifest.json`` that records the generator versions and each
object's key with vertices rounded to a nanometre (found on a CPU whose float kernels move
the last bits). The key covers the mesh bytes, the CoACD parameters and both version
numbers, so a changed recipe simply misses and is decomposed afresh.

    python -m fgc_sim.sim.objects.generate_assets
"""

from __future__ import annotations

import json
import time
from typing import Any

from tqdm import tqdm

from fgc_sim.cache import atomic_write
from fgc_sim.paths import assets_dir
from fgc_sim.sim.objects.decompose import (
    DECOMPOSITION_VERSION,
    DecompositionParams,
    convex_decomposition,
    rounded_decomposition_key,
    save_parts,
)
from fgc_sim.sim.objects.standins import STANDIN_VERSION, STANDINS, standin_mesh


def main() -> None:
    out = assets_dir() / "objects" / "standins"
    out.mkdir(parents=True, exist_ok=True)
    params = DecompositionParams()
    manifest: dict[str, Any] = {
        "standin_version": STANDIN_VERSION,
        "decomposition_version": DECOMPOSITION_VERSION,
        "params": params.__dict__,
        "objects": {},
    }
    keep = set()
    for object_id in tqdm(sorted(STANDINS), desc="decomposing stand-ins"):
        t0 = time.perf_counter()
        mesh = standin_mesh(object_id)
        parts, key = convex_decomposition(mesh, params, search_dirs=(out,))
        save_parts(out / f"{key}.npz", parts)
        keep.add(f"{key}.npz")
        manifest["objects"][str(object_id)] = {
            "name": STANDINS[object_id].name,
            "key": key,
            "rounded_key": rounded_decomposition_key(mesh, params),
            "parts": len(parts),
            "seconds": round(time.perf_counter() - t0, 2),
        }
    for stale in out.glob("*.npz"):
        if stale.name not in keep:
            stale.unlink()
    atomic_write(out / "manifest.json", lambda p: p.write_text(json.dumps(manifest, indent=2) + "\n"))
    print(f"wrote {len(keep)} decompositions to {out}")


if __name__ == "__main__":
    main()
