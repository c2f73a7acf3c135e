"""CPU latency of ``plan()``: the peer ``contact-graspnet`` next to ``fgc-hpm``, same clouds.

    python bench/bench_peer_latency.py                          # 3 single + 2 clutter scenes, 1 thread
    python bench/bench_peer_latency.py --single 5 --clutter 5 --repeats 3 --threads 2

Both policies are loaded by name (``fgc_sim.policies.registry.load``) and plan on the same
rendered observations (``FGCGrasp-Single-v0`` seeds 0.., ``FGCGrasp-Clutter-v0`` seeds
0..; 20,000 world-frame points each). Each policy first plans once on the first cloud
(warm-up: model load, lazy imports, allocator), then is timed with
``time.perf_counter`` around ``plan(obs)`` alone: the whole adapter (cloud handling,
network, decoding, NMS, rows), not rendering. ``reset(seed)`` before every call, so
every call does the same work. A scene's time is the median over ``--repeats``; the summary
takes the median and mean over scenes. Needs the ``cgn`` extra (see
``fgc_sim.policies.contact_graspnet``). Prints a Markdown table.

On a shared machine use ``--threads 1``: with two torch threads on two busy cores the
pointops queries slow down several-fold (OpenMP workers waiting on each other).
"""

from __future__ import annotations

import argparse
import platform
import shlex
import statistics
import sys
import time

import gymnasium
import numpy as np
import torch

import fgc_sim  # noqa: F401  (registers the environments)
from fgc_sim.policies import registry

POLICIES = ("contact-graspnet", "fgc-hpm")


def render_clouds(n_single: int, n_clutter: int) -> list[tuple[str, dict[str, np.ndarray]]]:
    scenes = []
    for env_id, count, tag in (("FGCGrasp-Single-v0", n_single, "single"),
                               ("FGCGrasp-Clutter-v0", n_clutter, "clutter")):
        if count <= 0:
            continue
        env = gymnasium.make(env_id)
        try:
            for seed in range(count):
                obs, _ = env.reset(seed=seed)
                label = f"{tag} seed {seed}"
                if tag == "single":
                    label += f" (object {env.unwrapped.object_id})"
                else:
                    label += f" ({env.unwrapped.config.name})"
                scenes.append((label, {k: np.copy(v) for k, v in obs.items()}))
        finally:
            env.close()
    return scenes


def time_policy(name: str, scenes, repeats: int, threads: int) -> tuple[list[float], list[int]]:
    policy = registry.load(name, seed=0, threads=threads)
    policy.reset(None, seed=0)
    policy.plan(scenes[0][1])  # warm-up
    times, counts = [], []
    for _, obs in scenes:
        runs = []
        for _ in range(repeats):
            policy.reset(None, seed=0)
            t0 = time.perf_counter()
            rows = policy.plan(obs)
            runs.append(time.perf_counter() - t0)
        times.append(statistics.median(runs))
        counts.append(len(rows))
    policy.close()
    return times, counts


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--single", type=int, default=3, help="single-object scenes (seeds 0..)")
    ap.add_argument("--clutter", type=int, default=2, help="clutter scenes (seeds 0..)")
    ap.add_argument("--repeats", type=int, default=1, help="timed plan() calls per scene (median)")
    ap.add_argument("--threads", type=int, default=1, help="torch threads")
    args = ap.parse_args(argv)
    torch.set_num_threads(args.threads)

    t0 = time.perf_counter()
    scenes = render_clouds(args.single, args.clutter)
    t_render = time.perf_counter() - t0
    results = {name: time_policy(name, scenes, args.repeats, args.threads) for name in POLICIES}
    cgn_t, cgn_n = results["contact-graspnet"]
    fgc_t, fgc_n = results["fgc-hpm"]

    cmd = " ".join(shlex.quote(a) for a in [sys.executable.rsplit("/", 1)[-1], *sys.argv])
    print(f"`{cmd}`\n")
    print(f"{platform.processor() or platform.machine()}, torch {torch.__version__}, {args.threads} thread(s), "
          f"{len(scenes)} clouds rendered in {t_render:.1f} s, median of {args.repeats} plan() per scene "
          "after one warm-up\n")
    print("| scene | points | contact-graspnet s (rows) | fgc-hpm s (rows) | cgn / fgc |")
    print("|---|---:|---:|---:|---:|")
    for (label, obs), tc, nc, tf, nf in zip(scenes, cgn_t, cgn_n, fgc_t, fgc_n):
        print(f"| {label} | {int(obs['points_mask'].sum())} | {tc:.2f} ({nc}) | {tf:.2f} ({nf}) | {tc / tf:.1f} |")
    for stat, fn in (("median", statistics.median), ("mean", statistics.fmean)):
        c, f = fn(cgn_t), fn(fgc_t)
        print(f"| **{stat}** | | **{c:.2f}** | **{f:.2f}** | **{c / f:.1f}** |")


if __name__ == "__main__":
    main()
