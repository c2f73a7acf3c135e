"""CPU latency and training throughput of the grasp networks (fgc_sim.nets).

    python bench/bench_nets.py                         # all models, both presets, 1 thread
    python bench/bench_nets.py --models fgc --presets cpu --repeats 5 --threads 2
    python bench/bench_nets.py --device cuda --presets paper --train-presets paper   # the CUDA check

Inference: a synthetic 20,000-point table-top cloud (``fgc_sim.nets.synthetic``) is
randomly subsampled to the preset's input size (20,000 for ``paper``: all of it; 5,000 for
``cpu``), then forward (eval, no grad) and decode (objectness, NMS, collision check
against the full voxelised 20,000-point cloud, top 50). Times are medians over
``--repeats`` runs after one warm-up. Training: samples/s of forward with labels + loss +
backward + Adam step per preset (labels prepared once, as a data loader would), and the
hours that many samples/s needs for the shipped ``fgc-hpm``'s training run (steps x batch
from its ``summary.json``: 12 epochs of 120 scenes x 4 views = 5,760 samples), which is
why only the ``cpu`` preset is trained on this machine.

``--device cuda`` runs the forward passes and training steps on the GPU (timed after a
``torch.cuda.synchronize``; the decode stays on the CPU, as in ``NetworkPolicy``, whose
rows are NumPy) and exits with a message when no CUDA device is present.

Reference: Contact-GraspNet is reported at about 1.5 s per 20,000-point scene here.
Prints a Markdown table.
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
import time

import numpy as np
import torch

from fgc_sim.nets import DecodeConfig, build_model, compute_loss, decode, make_config, prepare_labels
from fgc_sim.nets.synthetic import box_scene
from fgc_sim.policies.network import policies_dir

VARIANTS = {
    "fgc": ("fgc", True),
    "fgc_nodepth": ("fgc", False),
    "baseline": ("baseline", False),
}


def _sync(device: torch.device) -> None:
    """Wait for queued GPU work, so a wall-clock interval holds the kernels it launched."""
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def _median_time(fn, repeats: int, device: torch.device = torch.device("cpu")) -> tuple[float, object]:
    out = fn()  # warm-up
    _sync(device)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        _sync(device)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def bench_inference(
    variant: str,
    preset: str,
    cloud: np.ndarray,
    repeats: int,
    seed: int = 0,
    device: torch.device = torch.device("cpu"),
) -> dict:
    model, depth_cls = VARIANTS[variant]
    cfg = make_config(model, preset, depth_cls)
    torch.manual_seed(seed)
    net = build_model(cfg).to(device).eval()
    rng = np.random.default_rng(seed)
    dcfg = DecodeConfig()

    def subsample() -> torch.Tensor:
        idx = rng.choice(len(cloud), cfg.num_points, replace=len(cloud) < cfg.num_points)
        return torch.from_numpy(cloud[idx])[None].to(device)

    def forward(pts):
        with torch.no_grad():
            return net(pts)

    t_sub, pts = _median_time(subsample, repeats, device)
    t_fwd, end = _median_time(lambda: forward(pts), repeats, device)
    end = {k: v.cpu() if isinstance(v, torch.Tensor) else v for k, v in end.items()}
    # Untrained weights: make every seed a positive with a valid width, so decode handles
    # all of them (the worst case for NMS and the collision check).
    end["objectness"][:, 1] += 100.0
    end["grasp_width"] = end["grasp_width"].abs() + 0.02
    t_dec, rows = _median_time(lambda: decode(end, dcfg, depths=cfg.depths, clouds=[cloud]), repeats)
    return {
        "model": cfg.name,
        "params": net.num_parameters(),
        "points": cfg.num_points,
        "seeds": cfg.num_seed,
        "subsample_s": t_sub,
        "forward_s": t_fwd,
        "decode_s": t_dec,
        "total_s": t_sub + t_fwd + t_dec,
        "rows": len(rows[0]),
    }


def shipped_training_samples(name: str = "fgc-hpm") -> int:
    """Samples a shipped checkpoint was trained on (steps x batch, from its ``summary.json``)."""
    summary = json.loads((policies_dir() / name / "summary.json").read_text())
    return int(summary["steps"]) * int(summary["train_config"]["batch_size"])


def bench_training(
    variant: str, batch: int, iters: int, preset: str = "cpu", seed: int = 0, device: torch.device = torch.device("cpu")
) -> dict:
    model, depth_cls = VARIANTS[variant]
    cfg = make_config(model, preset, depth_cls)
    torch.manual_seed(seed)
    net = build_model(cfg).to(device).train()
    scenes = [box_scene(n_points=cfg.num_points, n_boxes=3, seed=seed + b) for b in range(batch)]
    labels = [prepare_labels(s.labels).to(device) for s in scenes]
    pts = torch.from_numpy(np.stack([s.cloud for s in scenes])).to(device)
    opt = torch.optim.Adam(net.parameters(), lr=1e-3)

    def step():
        end = net(pts, labels=labels)
        loss, _ = compute_loss(end)
        opt.zero_grad()
        loss.backward()
        opt.step()
        return loss.item()

    step()  # warm-up
    _sync(device)
    t0 = time.perf_counter()
    for _ in range(iters):
        step()
    _sync(device)
    sec = time.perf_counter() - t0
    return {
        "model": cfg.name,
        "batch": batch,
        "iters": iters,
        "step_s": sec / iters,
        "samples_per_s": batch * iters / sec,
    }


def _legacy_labels(views, index: int, epoch: int):
    """A sample as the first training pipeline built it (timing only): a fresh subsample and a
    ``CloudLabels`` posed per sample, prepared again inside every forward pass."""
    from fgc_sim.nets.input_cloud import input_indices
    from fgc_sim.nets.targets import CloudLabels, object_labels_to_camera

    k, view = divmod(index, views.views_per_shard)
    shard = views._shard(k)
    rng = np.random.default_rng(np.random.SeedSequence([views.seed, epoch, index]))
    cloud = shard["points"][view].astype(np.float32)
    cam_to_world = shard["camera_poses"][view]
    pick = input_indices(cloud, cam_to_world, views.num_points, views.min_height, rng)
    world_to_cam = np.linalg.inv(cam_to_world)
    objects = []
    for j, spec in enumerate(shard["objects"]):
        labels = views._object_labels(str(spec))
        grid = labels.fcm.shape
        coll = np.unpackbits(shard[f"collision_{j}"])[: int(np.prod(grid))].reshape(grid).astype(bool)
        objects.append(object_labels_to_camera(labels, world_to_cam @ shard["object_poses"][j], "hpm", collision=coll))
    index_t = torch.from_numpy(shard["point_object"][view][pick].astype(np.int64))
    return torch.from_numpy(cloud[pick]), CloudLabels(index_t, objects)


def _samples_per_s(net, batch, loss_cfg, steps: int, warm_epochs: int) -> float:
    """Train ``net`` on ``batch(i, epoch)`` for ``warm_epochs`` x ``steps`` untimed steps, then time ``steps``.

    Each step first applies the lr / BatchNorm-momentum schedule, as ``fgc-sim-train`` does: the
    momentum changes at every step, and a compiled network that recompiles for it (as one did)
    must show it here.
    """
    from fgc_sim.training.schedule import StepSchedule

    opt = torch.optim.Adam(net.parameters(), lr=1e-3)
    schedule = StepSchedule(total_steps=(warm_epochs + 1) * steps)

    def step(i: int, epoch: int) -> None:
        schedule.apply(net, opt, epoch * steps + i)
        points, labels, nbrs = batch(i, epoch)
        end = net(points, labels, teacher_views=0.5, neighbourhoods=nbrs)
        loss, _ = compute_loss(end, loss_cfg)
        opt.zero_grad()
        loss.backward()
        opt.step()

    for epoch in range(warm_epochs):
        for i in range(steps):
            step(i, epoch)
    t0 = time.perf_counter()
    for i in range(steps):
        step(i, warm_epochs)
    return 2 * steps / (time.perf_counter() - t0)


def bench_training_step(data, preset: str, steps: int, compile_dense: bool, seed: int = 0) -> dict:
    """samples/s of the first training step and of today's, on the same real views, side by side.

    First: a fresh subsample per step, labels posed and prepared in every forward, the
    backbone's FPS / ball query / three-NN every step. Today's (the shipped runs' options): a
    bank of 4 fixed subsamples per view with their neighbourhoods cached, each shard's labels
    prepared once, mirror + tilt augmentation, optionally compiled dense layers. Both time
    ``steps`` steps of batch 2 after the caches are warm (every subsample of the views used)
    and after the compiler's first steps.
    """
    from pathlib import Path

    from fgc_sim.training.data import ShardViews
    from fgc_sim.training.trainer import BatchMaker, TrainConfig

    tc = TrainConfig(
        data=str(data),
        preset=preset,
        seed_sa1_skip=True,
        bank=4,
        augment=True,
        matching="any_object",
        visible_radius=0.01,
        rd_targets="soft",
    )
    torch.manual_seed(seed)
    first_net = build_model(tc.net_config()).train()
    first_views = ShardViews(Path(data), "train", "hpm", first_net.cfg.num_points, seed)

    def first_batch(i: int, epoch: int):
        pairs = [_legacy_labels(first_views, (2 * i + j) % len(first_views), epoch) for j in range(2)]
        return torch.stack([p for p, _ in pairs]), [lab for _, lab in pairs], None

    today_net = build_model(tc.net_config()).train()
    today_net.matching = tc.matching
    today_views = ShardViews(
        Path(data),
        "train",
        "hpm",
        today_net.cfg.num_points,
        seed,
        bank=tc.bank,
        visible_radius=tc.visible_radius,
        augment=True,
    )
    maker = BatchMaker(today_net, today_views, torch.device("cpu"))

    def today_batch(i: int, epoch: int):
        return maker.batch([(2 * i + j) % len(today_views) for j in range(2)], epoch)

    loss_cfg = tc.loss_config()
    out = {
        "first": _samples_per_s(first_net, first_batch, loss_cfg, steps, 1),
        "today": _samples_per_s(today_net, today_batch, loss_cfg, steps, tc.bank),
    }
    if compile_dense:  # the same network and batches again, its dense layers compiled (warm: caches full)
        today_net.compile_dense()
        out["compiled"] = _samples_per_s(today_net, today_batch, loss_cfg, steps, 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--models", nargs="+", default=list(VARIANTS), choices=list(VARIANTS))
    ap.add_argument("--presets", nargs="+", default=["paper", "cpu"], choices=["paper", "cpu"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--train-batch", type=int, default=2)
    ap.add_argument("--train-iters", type=int, default=5)
    ap.add_argument("--train-presets", nargs="+", default=["paper", "cpu"], choices=["paper", "cpu"])
    ap.add_argument("--no-train", action="store_true")
    ap.add_argument("--device", choices=("cpu", "cuda"), default="cpu")
    ap.add_argument("--data", default=None, help="a dataset root: also time the first and today's training step on it")
    ap.add_argument("--step-iters", type=int, default=8, help="steps per scheme timed on --data")
    ap.add_argument(
        "--compile", action="store_true", help="also time today's step with its dense layers compiled, on --data"
    )
    args = ap.parse_args()
    if args.device == "cuda" and not torch.cuda.is_available():
        raise SystemExit(
            "bench_nets: --device cuda, but torch sees no CUDA device (torch.cuda.is_available() is False)"
        )
    device = torch.device(args.device)
    torch.set_num_threads(args.threads)
    cloud = box_scene(n_points=20000, n_boxes=3, seed=0, labels=False).cloud

    where = torch.cuda.get_device_name(device) if device.type == "cuda" else platform.processor() or platform.machine()
    print(
        f"torch {torch.__version__}, {args.device}, {args.threads} CPU thread(s), {where}, "
        f"repeats {args.repeats} (median)\n"
    )
    print("| model | params | input pts | seeds | subsample s | forward s | decode s | total s | rows |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for preset in args.presets:
        for variant in args.models:
            r = bench_inference(variant, preset, cloud, args.repeats, device=device)
            print(
                f"| {r['model']} | {r['params']:,} | {r['points']:,} | {r['seeds']} | {r['subsample_s']:.4f} | "
                f"{r['forward_s']:.3f} | {r['decode_s']:.3f} | {r['total_s']:.3f} | {r['rows']} |",
                flush=True,
            )
    print("\nReference: Contact-GraspNet, about 1.5 s per 20,000-point scene.")
    if args.data:
        extra = " today's compiled samples / s | ratio |" if args.compile else ""
        print(f"\n| training step on {args.data} (batch 2) | first samples / s | today's samples / s | ratio |{extra}")
        print("|---|---:|---:|---:|" + ("---:|---:|" if args.compile else ""))
        for preset in args.train_presets:
            r = bench_training_step(args.data, preset, args.step_iters, args.compile)
            row = f"| fgc_graspnet-{preset} | {r['first']:.2f} | {r['today']:.2f} | {r['today'] / r['first']:.2f} |"
            if "compiled" in r:
                row += f" {r['compiled']:.2f} | {r['compiled'] / r['first']:.2f} |"
            print(row, flush=True)
    if args.no_train:
        return
    samples = shipped_training_samples()
    print(f"\n| model (training) | batch | s / step | samples / s | h for {samples:,} samples (shipped fgc-hpm) |")
    print("|---|---:|---:|---:|---:|")
    for preset in args.train_presets:
        for variant in args.models:
            r = bench_training(variant, args.train_batch, args.train_iters, preset, device=device)
            hours = samples / r["samples_per_s"] / 3600
            print(
                f"| {r['model']} | {r['batch']} | {r['step_s']:.3f} | {r['samples_per_s']:.2f} | {hours:.1f} |",
                flush=True,
            )


if __name__ == "__main__":
    main()
