"""Training loop: seeded, resumable, scheduled by optimiser steps, logged to CSV and PNG; CUDA when present.

The schedule is the authors' ``train.py`` expressed as fractions of the run's steps
(``fgc_sim.training.schedule``): Adam (lr 1e-3), lr x 0.1 at 8/18, 12/18 and 16/18 of the
steps, BatchNorm momentum halving every 1/9 of the run. The step budget is ``steps``
(or ``epochs`` passes over the training views). Before ``model.pt`` is written the
BatchNorm statistics are re-estimated with the final weights over ``bn_recalibration``
training batches, so eval mode (every policy) normalises with numbers that belong to the
weights it runs. Every epoch ends with an atomic ``last.pt`` (weights, optimiser, step,
history), so an interrupted run resumes where it stopped and reproduces the uninterrupted
one: every random draw is seeded by (seed, epoch, sample) or (seed, step).

Under ``torchrun`` the same loop runs data-parallel (``fgc_sim.training.distributed``):
``batch_size`` is the global batch, split by rank; DistributedDataParallel averages the
gradients; the logged loss is the mean over the ranks; rank 0 alone writes ``last.pt``,
``model.pt`` and the logs, and every rank resumes from the same ``last.pt``.

What each option changes, measured on the 16-view memorisation set and on the test splits:
docs/networks.md ("Training").
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from fgc_sim.cache import atomic_write
from fgc_sim.nets.backbone import Neighbourhoods
from fgc_sim.nets.config import NetConfig, make_config
from fgc_sim.nets.loss import RD_TARGETS, VIEW_LOSSES, LossConfig, compute_loss
from fgc_sim.nets.model import GraspNetwork, build_model
from fgc_sim.nets.targets import DEFAULT_MATCH_RADIUS, MATCHINGS
from fgc_sim.training import distributed
from fgc_sim.training.data import Sample, ShardViews
from fgc_sim.training.schedule import StepSchedule, recalibrate_batchnorm

#: Which seeds train the angle / depth / width terms (``TrainConfig.rd_seeds``): "graspable"
#: (the seed's table at its training view holds a grasp; the baseline: best score > 0.1) or
#: "all" (every matched seed, all-zero tables included, as FGC-GraspNet's code does).
RD_SEEDS = ("graspable", "all")
#: Training crop frames (``TrainConfig.crop_frame``).
CROP_FRAMES = ("label", "template")
#: ``TrainConfig.wide_head``: the ``cpu`` preset's RD-head widened (``make_config`` overrides).
WIDE_HEAD: dict = {"crop": {"nsample": 32, "mlp": (128, 128)}, "operation_mlp": (128, 128)}


@dataclass
class TrainConfig:
    model: str = "fgc"  # "fgc" or "baseline"
    labels: str = "hpm"  # "hpm" or "fcm"
    preset: str = "cpu"
    data: str = "data/sim"
    epochs: int = 6
    #: Optimiser steps in all (the budget); None: ``epochs`` passes over the training views.
    steps: int | None = None
    batch_size: int = 2
    lr: float = 1e-3
    seed: int = 0
    depth_classification: bool | None = None  # None: the model's default ("ours" vs "ours, no depth")
    max_minutes: float | None = None  # stop (and save) after this much wall time
    device: str = "auto"
    #: Torch threads (None: every core this process may use).
    threads: int | None = None
    #: Fraction of labelled seeds whose RD-head crop uses their best labelled view instead
    #: of the predicted one (``GraspNetwork.forward``); 0 is GraspNet's scheme.
    teacher_views: float = 0.5
    #: Which labelled view a teacher seed crops at: "best" or "sample" (drawn by view score).
    teacher_choice: str = "best"
    #: ``LossConfig.view_positive_weight``: weight of view-score targets > 0.
    view_positive_weight: float = 10.0
    #: ``NetConfig.min_height``: drop input points this close to the table (None: keep them).
    min_height: float | None = None
    #: How a seed finds its label point (``fgc_sim.nets.targets``): "own_object" (nearest of its
    #: object within ``match_radius``), "any_object" (nearest of any object, GraspNet's) or
    #: "slide" (grasps at the seed, slid along their closing axes: ``slide_targets``; the network
    #: then also regresses the slide, ``NetConfig.centre_offset``).
    matching: str = "own_object"
    #: "own_object" matching: a seed farther than this from its object's label points (m) carries
    #: no grasp targets.
    match_radius: float = DEFAULT_MATCH_RADIUS
    #: "slide" matching: the training crop's frame, "label" (the label's own view frame ``R T[u]``,
    #: GraspNet's) or "template" (the camera template frame ``T[v]`` inference crops in, the
    #: cells re-indexed to it: ``fgc_sim.nets.targets.to_template_frame``).
    crop_frame: str = "label"
    #: Only label points within this distance (m) of the view's cloud may be matched (None: all).
    visible_radius: float | None = None
    #: ``LossConfig.rd_targets``: "argmax" or "soft" angle / depth classification targets.
    rd_targets: str = "argmax"
    #: ``LossConfig.score_positive_weight``: weight of grasp-score targets > 0.
    score_positive_weight: float = 1.0
    #: ``LossConfig.score_weight``: weight of the grasp-score regression inside L_post (1: the
    #: paper). The 48 scores are what the decode picks cells by and ranks rows by, and at weight
    #: 1 their error is a hundredth of the angle / depth cross-entropies beside it; 10 and 30
    #: were tried and fitted no better (docs/experiments/memorisation.md), so 1 stays.
    score_weight: float = 1.0
    #: ``LossConfig.view_loss``: "mse" (regress every view score) or "softmax" (rank the views).
    view_loss: str = "mse"
    #: ``LossConfig.score_rank_weight``: weight of the listwise ranking term on the 48 grasp
    #: scores (0: off, the papers; docs/experiments/score-ranking.md).
    score_rank_weight: float = 0.0
    #: ``LossConfig.score_rank_temperature``: that term's softmax temperature.
    score_rank_temperature: float = 0.1
    #: Which seeds train angle / depth / width (``RD_SEEDS``).
    rd_seeds: str = "graspable"
    #: Fixed subsamples per training view (0: a fresh subsample every epoch).
    bank: int = 0
    #: GraspNet's random mirror and +-30 degree tilt of each training view.
    augment: bool = False
    depth_noise: bool = False
    #: Training batches over which BatchNorm statistics are re-estimated before ``model.pt`` (0: off).
    bn_recalibration: int = 0
    #: ``NetConfig.seed_sa1_skip``: each seed also gets its own SA1 feature.
    seed_sa1_skip: bool = False
    #: ``NetConfig.input_normals``: each input point carries its estimated surface normal.
    input_normals: bool = False
    #: ``cpu`` preset only: the RD-head of ``WIDE_HEAD`` (32 points per crop, crop MLP 128-128,
    #: operation MLP 128-128) instead of the preset's 16 / 128 / 64-64. Why: on the 16-view
    #: memorisation set the narrow head is what limits the fit (docs/experiments/memorisation.md).
    wide_head: bool = False
    #: Grasps the simulated RG2, opened and driven in as the executor does, meets something with
    #: (another object, or its own beside the pads) are not positives (``fgc_sim.grasp.executed_collisions``).
    #: Why: the label gripper is graspnetAPI's thinner, shorter one, and 12-18 % of the labels' top
    #: grasps per training scene push a neighbour with the real hand (docs/experiments/executed-gripper.md).
    executed_gripper: bool = False
    #: ``torch.compile`` the dense layers (``GraspNetwork.compile_dense``); eager when compiling fails.
    compile: bool = False
    #: Also write ``snapshots/step_NNNNNNN.pt`` every this many steps (0: off): policy-loadable
    #: checkpoints of the weights and BatchNorm statistics as they stand (not re-estimated), so a
    #: run's mAP can be plotted against its steps (``bench/bench_memorisation.py --curve``).
    snapshot_every: int = 0

    def __post_init__(self) -> None:
        if not (self.match_radius > 0 and math.isfinite(self.match_radius)):
            raise ValueError(f"match_radius must be a positive distance in metres, got {self.match_radius!r}")
        if self.matching not in MATCHINGS:
            raise ValueError(f"matching must be one of {MATCHINGS}, got {self.matching!r}")
        if self.rd_targets not in RD_TARGETS:
            raise ValueError(f"rd_targets must be one of {RD_TARGETS}, got {self.rd_targets!r}")
        if self.teacher_choice not in ("best", "sample"):
            raise ValueError(f"teacher_choice must be 'best' or 'sample', got {self.teacher_choice!r}")
        if self.crop_frame not in CROP_FRAMES:
            raise ValueError(f"crop_frame must be one of {CROP_FRAMES}, got {self.crop_frame!r}")
        if self.crop_frame == "template" and self.matching != "slide":
            raise ValueError('crop_frame="template" needs matching="slide" (its targets are re-indexed per cell)')
        if self.view_loss not in VIEW_LOSSES:
            raise ValueError(f"view_loss must be one of {VIEW_LOSSES}, got {self.view_loss!r}")
        if self.rd_seeds not in RD_SEEDS:
            raise ValueError(f"rd_seeds must be one of {RD_SEEDS}, got {self.rd_seeds!r}")
        if self.steps is not None and self.steps < 1:
            raise ValueError(f"steps must be >= 1 or None, got {self.steps!r}")
        if self.epochs < 1:
            raise ValueError(f"epochs must be >= 1, got {self.epochs!r}")
        if self.bn_recalibration < 0 or self.bank < 0:
            raise ValueError("bank and bn_recalibration count batches / subsamples: >= 0")
        if self.snapshot_every < 0:
            raise ValueError(f"snapshot_every counts steps (0: no snapshots), got {self.snapshot_every!r}")
        if self.wide_head and (self.preset != "cpu" or self.model != "fgc"):
            raise ValueError("wide_head widens the cpu preset's FGC-GraspNet head; the paper preset is already wide")
        self.loss_config()  # the loss fields' own checks (LossConfig's), before anything is written

    def net_config(self):
        # "slide" targets place grasps at the seed and train where they slide to: the network
        # needs the centre-offset output for that (NetConfig.centre_offset).
        wide = dict(WIDE_HEAD) if self.wide_head else {}
        return make_config(
            self.model,
            self.preset,
            depth_classification=self.depth_classification,
            min_height=self.min_height,
            seed_sa1_skip=self.seed_sa1_skip,
            input_normals=self.input_normals,
            centre_offset=self.matching == "slide",
            **wide,
        )

    def loss_config(self) -> LossConfig:
        # The baseline trains angle/width only on seeds whose best label beats 0.1 (Fang et al.);
        # FGC on seeds with any grasp at the cropped view (an all-zero table has no angle to learn),
        # or, with rd_seeds="all", on every matched seed as the authors' code does.
        threshold = None if self.rd_seeds == "all" else (0.1 if self.model == "baseline" else 0.0)
        return LossConfig(
            graspable_threshold=threshold,
            view_positive_weight=self.view_positive_weight,
            rd_targets=self.rd_targets,
            view_loss=self.view_loss,
            score_positive_weight=self.score_positive_weight,
            score_weight=self.score_weight,
            score_rank_weight=self.score_rank_weight,
            score_rank_temperature=self.score_rank_temperature,
        )


@dataclass
class TrainState:
    epoch: int = 0
    step: int = 0
    wall_seconds: float = 0.0
    history: list[dict[str, float]] = field(default_factory=list)


def usable_cores() -> int:
    """Cores this process may run on (the affinity mask, not the machine's count)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def configure_targets(model: GraspNetwork, cfg: TrainConfig) -> None:
    """The training-only choices a model's forward pass with labels reads (not part of its config)."""
    model.match_radius, model.matching, model.crop_frame = cfg.match_radius, cfg.matching, cfg.crop_frame
    model.teacher_choice = cfg.teacher_choice


def total_steps(cfg: TrainConfig, num_views: int) -> int:
    return cfg.steps if cfg.steps is not None else cfg.epochs * math.ceil(num_views / cfg.batch_size)


class BatchMaker:
    """Turns sample indices into model inputs, caching each fixed subsample's neighbourhoods."""

    def __init__(self, model: GraspNetwork, data: ShardViews, device: torch.device):
        self.model, self.data, self.device = model, data, device
        self.neighbourhoods: dict[tuple[int, int], Neighbourhoods] = {}

    def _neighbourhoods(self, samples: list[Sample], points: torch.Tensor) -> Neighbourhoods | None:
        if any(s.sample_key is None for s in samples):
            return None
        entries = []
        for i, s in enumerate(samples):
            key = s.sample_key
            assert key is not None  # checked above
            if key not in self.neighbourhoods:
                self.neighbourhoods[key] = self.model.backbone.neighbourhoods(points[i : i + 1]).compact()
            entries.append(self.neighbourhoods[key])
        return Neighbourhoods.stack(entries).to(self.device)

    def batch(self, indices, epoch: int) -> tuple[torch.Tensor, list, Neighbourhoods | None]:
        samples = [self.data.sample(int(i), epoch) for i in indices]
        points = torch.stack([s.points for s in samples])
        nbrs = self._neighbourhoods(samples, points)
        labels = [s.labels if self.device.type == "cpu" else s.labels.to(self.device) for s in samples]
        return points.to(self.device), labels, nbrs


def training_views(cfg: TrainConfig, net_cfg: NetConfig) -> ShardViews:
    """The training split exactly as ``train`` samples it (subsample banks, augmentation, noise)."""
    return ShardViews(
        Path(cfg.data),
        "train",
        cfg.labels,
        net_cfg.num_points,
        cfg.seed,
        net_cfg.min_height,
        bank=cfg.bank,
        visible_radius=cfg.visible_radius,
        augment=cfg.augment,
        depth_noise=cfg.depth_noise,
        normals=net_cfg.input_normals,
        executed_gripper=cfg.executed_gripper,
    )


def _batches_of_epoch(cfg: TrainConfig, epoch: int, n: int) -> list[np.ndarray]:
    order = np.random.default_rng(np.random.SeedSequence([cfg.seed, epoch])).permutation(n)
    return [order[i : i + cfg.batch_size] for i in range(0, n, cfg.batch_size)]


def _step_generator(cfg: TrainConfig, step: int, rank: int | None = None) -> torch.Generator:
    """The teacher-view draw of one step, seeded by (seed, step) so a resumed run repeats it.

    ``rank``: a data-parallel rank's own stream (its share of the batch draws its own views).
    """
    entropy = [cfg.seed, step, 1] if rank is None else [cfg.seed, step, 1, rank]
    return torch.Generator().manual_seed(int(np.random.SeedSequence(entropy).generate_state(1)[0]))


def train(cfg: TrainConfig, out: Path, resume: bool = True, progress: bool = True) -> dict[str, Any]:
    """Train (or resume) a model into ``out``; returns the final summary (also ``out/summary.json``)."""
    out = Path(out)
    ranks = distributed.from_env()
    distributed.check_batch(cfg.batch_size, ranks)
    if ranks.main:
        out.mkdir(parents=True, exist_ok=True)
    # Several ranks on one node share its cores.
    torch.set_num_threads(cfg.threads or max(1, usable_cores() // ranks.local_world))
    torch.manual_seed(cfg.seed)
    device = distributed.device_for(cfg.device, ranks)
    started_group = distributed.start(ranks, device)
    distributed.global_masked_means(ranks)  # the loss of the global batch, not a mean of per-rank means
    try:
        return _train(cfg, out, resume, progress, ranks, device)
    finally:
        distributed.global_masked_means(distributed.Ranks())
        distributed.stop(started_group)


def _train(
    cfg: TrainConfig, out: Path, resume: bool, progress: bool, ranks: distributed.Ranks, device: torch.device
) -> dict[str, Any]:
    net_cfg = cfg.net_config()
    model = build_model(net_cfg).to(device)
    configure_targets(model, cfg)
    optimizer = torch.optim.Adam(model.parameters(), lr=cfg.lr)
    state = TrainState()
    last = out / "last.pt"
    distributed.barrier(ranks)  # rank 0 made the folder; nobody reads last.pt while it is written
    if resume and last.exists():
        ckpt = torch.load(last, map_location=device, weights_only=False)
        # Fields added since the run started take their defaults (what the run trained with).
        stored = {**asdict(TrainConfig()), **ckpt["train_config"]}
        if _training_settings(stored) != _training_settings(asdict(cfg)):
            raise ValueError(f"{last} was trained with a different configuration; use another --out")
        model.load_state_dict(ckpt["state_dict"])
        optimizer.load_state_dict(ckpt["optimizer"])
        state = TrainState(**ckpt["state"])
    data = training_views(cfg, net_cfg)
    maker = BatchMaker(model, data, device)
    loss_cfg = cfg.loss_config()
    n_steps = total_steps(cfg, len(data))
    per_epoch = math.ceil(len(data) / cfg.batch_size)
    schedule = StepSchedule(total_steps=n_steps, lr=cfg.lr)
    log_path = out / "loss.csv"
    if ranks.main and state.step == 0 and log_path.exists():  # a fresh run (or --restart): not this run's log
        log_path.unlink()
    started = time.perf_counter()
    budget = None if cfg.max_minutes is None else cfg.max_minutes * 60.0
    stopped_early = False
    model.train()
    compiled = cfg.compile and compile_or_warn(model)
    net: torch.nn.Module = model
    if ranks.active:  # gradients averaged over the ranks; every rank starts from rank 0's weights
        from torch.nn.parallel import DistributedDataParallel

        distributed.sync_batchnorm(model)  # BatchNorm over the global batch, as in one process
        # find_unused_parameters: a rank whose share of a batch has no graspable seed leaves heads without a
        # gradient in that step; DDP must not wait for them.
        net = DistributedDataParallel(
            model, device_ids=[device.index] if device.type == "cuda" else None, find_unused_parameters=True
        )
    bar = tqdm(total=n_steps, initial=state.step, desc="training steps", disable=not (progress and ranks.main))
    rows: list[dict[str, float]] = []
    while state.step < n_steps:
        epoch, position = divmod(state.step, per_epoch)
        batch = distributed.local_share(_batches_of_epoch(cfg, epoch, len(data))[position], ranks)
        schedule.apply(model, optimizer, state.step)
        points, labels, nbrs = maker.batch(batch, epoch)

        rank = ranks.rank if ranks.active else None
        args = (net, optimizer, cfg, loss_cfg, state.step, points, labels, nbrs, rank)
        try:
            loss, stats = _loss_and_gradients(*args)
        except Exception as exc:  # any compiler failure: fall back to eager
            if not compiled:
                raise
            warnings.warn(f"torch.compile failed ({type(exc).__name__}: {exc}); training eagerly", stacklevel=1)
            model.uncompile_dense()
            compiled = False
            loss, stats = _loss_and_gradients(*args)
        optimizer.step()
        state.step += 1
        if cfg.snapshot_every and state.step % cfg.snapshot_every == 0 and ranks.main:
            _save_snapshot(out, model, cfg, state.step)
        mean_loss = distributed.mean_over_ranks(float(loss.detach()), ranks, device)
        row = {"epoch": epoch, "step": state.step, "lr": schedule.lr_at(state.step - 1), "loss": mean_loss}
        rows.append(row | {k: v for k, v in stats.items() if v is not None and k != "loss"})
        bar.update(1)
        bar.set_postfix(loss=f"{row['loss']:.4f}", epoch=epoch + 1)
        epoch_done = state.step % per_epoch == 0 or state.step == n_steps
        if epoch_done:
            if ranks.main:
                _append_csv(log_path, rows)
            state.history.append(
                {"epoch": epoch, "step": state.step, "loss": float(np.mean([r["loss"] for r in rows]))}
            )
            rows = []
            state.epoch = epoch + 1
            state.wall_seconds += time.perf_counter() - started
            started = time.perf_counter()
            if ranks.main:
                _save_last(last, model, optimizer, cfg, state)
            over = budget is not None and state.wall_seconds > budget
            if distributed.any_rank(over, ranks, device) and state.step < n_steps:
                stopped_early = True
                break
    bar.close()
    recalibrated = 0
    if cfg.bn_recalibration:
        recalibrated = recalibrate(model, maker, cfg, len(data), cfg.bn_recalibration)
    summary = {
        "train_config": asdict(cfg),
        "net_config": net_cfg.to_dict(),
        "epochs_done": state.epoch,
        "steps": state.step,
        "total_steps": n_steps,
        "wall_seconds": round(state.wall_seconds, 1),
        "history": state.history,
        "parameters": model.num_parameters(),
        "device": str(device),
        "threads": torch.get_num_threads(),
        "stopped_early": stopped_early,
        "bn_recalibrated_batches": recalibrated,
        "compiled": bool(compiled),
        "final_loss": state.history[-1]["loss"] if state.history else None,
        "world_size": ranks.world,
    }
    if not ranks.main:  # rank 0 writes the run's files
        return summary
    ckpt = model.checkpoint(train_config=asdict(cfg), summary={k: v for k, v in summary.items() if k != "net_config"})
    atomic_write(out / "model.pt", lambda p: torch.save(ckpt, p))
    atomic_write(out / "summary.json", lambda p: p.write_text(json.dumps(summary, indent=1) + "\n"))
    plot_losses(log_path, out / "loss.png")
    return summary


def _loss_and_gradients(
    model, optimizer, cfg: TrainConfig, loss_cfg: LossConfig, step: int, points, labels, nbrs, rank: int | None = None
):
    """One step's forward pass, loss and backward pass (the optimiser step is the caller's).

    ``model`` may be the DistributedDataParallel wrapper: its backward pass averages the gradients.
    """
    end = model(
        points,
        labels,
        teacher_views=cfg.teacher_views,
        generator=_step_generator(cfg, step, rank),
        neighbourhoods=nbrs,
    )
    loss, stats = compute_loss(end, loss_cfg)
    optimizer.zero_grad(set_to_none=True)
    loss.backward()
    return loss, stats


def compile_or_warn(model: GraspNetwork) -> bool:
    """``model.compile_dense()`` where torch can compile here (a C++ compiler on CPU); False otherwise."""
    import shutil

    if next(model.parameters()).device.type == "cpu" and not (shutil.which("g++") or shutil.which("c++")):
        warnings.warn("torch.compile needs a C++ compiler on CPU and none was found; training eagerly", stacklevel=2)
        return False
    model.compile_dense()
    return True


def recalibration_batches(cfg: TrainConfig, num_views: int, count: int) -> list[tuple[np.ndarray, int]]:
    """The (indices, epoch) of the ``count`` training batches BN statistics are re-estimated on.

    The batches of the first epochs in their training order: the same views, subsamples and
    augmentations the weights were trained on.
    """
    out: list[tuple[np.ndarray, int]] = []
    epoch = 0
    while len(out) < count:
        out += [(b, epoch) for b in _batches_of_epoch(cfg, epoch, num_views)]
        epoch += 1
    return out[:count]


def recalibrate(model: GraspNetwork, maker: BatchMaker, cfg: TrainConfig, num_views: int, count: int) -> int:
    """Re-estimate ``model``'s BatchNorm statistics on ``count`` training batches (training-mode forwards)."""

    def forward(indices: np.ndarray, epoch: int, k: int):
        def run():
            points, labels, nbrs = maker.batch(indices, epoch)
            model(
                points, labels, teacher_views=cfg.teacher_views, generator=_step_generator(cfg, k), neighbourhoods=nbrs
            )

        return run

    batches = recalibration_batches(cfg, num_views, count)
    return recalibrate_batchnorm(model, [forward(b, e, k) for k, (b, e) in enumerate(batches)])


#: ``TrainConfig`` fields that change how a run is carried out, not what it trains: a run may
#: resume under other values of these.
RUN_ONLY_FIELDS = ("max_minutes", "threads", "snapshot_every")


def _training_settings(train_config: dict[str, Any]) -> dict[str, Any]:
    """A stored or current ``TrainConfig`` as a dict without ``RUN_ONLY_FIELDS``, for the resume check."""
    return {k: v for k, v in train_config.items() if k not in RUN_ONLY_FIELDS}


def snapshot_path(out: Path, step: int) -> Path:
    """Where ``TrainConfig.snapshot_every`` writes the snapshot of ``step``."""
    return out / "snapshots" / f"step_{step:07d}.pt"


def _save_snapshot(out: Path, model: GraspNetwork, cfg: TrainConfig, step: int) -> None:
    path = snapshot_path(out, step)
    path.parent.mkdir(parents=True, exist_ok=True)
    ckpt = model.checkpoint(train_config=asdict(cfg), summary={"steps": step, "snapshot": True})
    atomic_write(path, lambda p: torch.save(ckpt, p))


def _save_last(path: Path, model: GraspNetwork, optimizer, cfg: TrainConfig, state: TrainState) -> None:
    ckpt = {
        "state_dict": model.state_dict(),
        "optimizer": optimizer.state_dict(),
        "train_config": asdict(cfg),
        "state": asdict(state),
    }
    atomic_write(path, lambda p: torch.save(ckpt, p))


def _append_csv(path: Path, rows: list[dict[str, float]]) -> None:
    if not rows:
        return
    keys = list(dict.fromkeys(k for r in rows for k in r))
    new = not path.exists()
    if not new:
        with open(path, newline="") as fh:
            keys = next(csv.reader(fh))
    with open(path, "a", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=keys, extrasaction="ignore")
        if new:
            writer.writeheader()
        writer.writerows(rows)


def plot_loss_on_twin_axis(ax: Any, csv_path: Path, alpha: float = 0.35, max_points: int = 400) -> None:
    """A run's training loss (its ``loss.csv``) on a second y axis of ``ax``, thinned to about
    ``max_points``: learning curves (mAP against steps) are read against it. Nothing is drawn
    when the run has no log."""
    if not csv_path.exists():
        return
    with open(csv_path, newline="") as fh:
        log = [(int(r["step"]), float(r["loss"])) for r in csv.DictReader(fh)]
    k = max(1, len(log) // max_points)
    twin = ax.twinx()
    twin.plot([s for s, _ in log[::k]], [v for _, v in log[::k]], c="tab:green", alpha=alpha, lw=0.8)
    twin.set_ylabel("training loss", color="tab:green")


def plot_losses(csv_path: Path, png_path: Path) -> None:
    if not csv_path.exists():
        return
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    with open(csv_path) as fh:
        rows = list(csv.DictReader(fh))
    if not rows:
        return
    steps = np.array([float(r["step"]) for r in rows])
    fig, ax = plt.subplots(figsize=(7, 4))
    for key in [
        k for k in ("loss", "l_pre", "l_post", "objectness", "view", "score", "angle", "depth", "width") if k in rows[0]
    ]:
        values = np.array([float(r[key]) if r.get(key) not in (None, "") else np.nan for r in rows])
        window = max(1, len(values) // 50)
        smooth = np.convolve(np.nan_to_num(values), np.ones(window) / window, mode="valid")
        ax.plot(steps[window - 1 :], smooth, label=key)
    ax.set_yscale("log")
    ax.set_xlabel("step")
    ax.legend(fontsize=7)
    ax.set_title(png_path.parent.name)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
