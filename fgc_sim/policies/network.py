"""Learned policies: a trained FGC-GraspNet / GraspNet-baseline checkpoint behind ``plan(obs)``.

The networks work in the camera frame, as on the real robot: the observation's world-frame
cloud is moved into the camera frame with the extrinsics, subsampled to the model's input
size (seeded; above the table only when the checkpoint's config sets ``min_height``), run
through the network, decoded (NMS 3 cm / 30 deg, collision check of the gripper against
the cloud, top-k), and the rows are moved back to the world frame.

Two inference options widen the candidate pool before that filter: ``passes`` runs the
network on that many independent random subsamples of the cloud (other seeds each time),
``views_per_seed`` decodes each seed at its k best predicted views. Candidates from all
passes and views go through one collision check, NMS and top-k. The default number of
passes decodes as many seeds as the paper's network has (1024): 1 for the ``paper``
preset (GraspNet's single pass), 4 for the ``cpu`` preset's 256 seeds, of which only about
60 lie on objects and a handful survive the collision check in one pass. One view per
seed is GraspNet's and the default. ``cells_per_seed`` (8 by default) also decodes each
seed's k best (angle, depth) cells by predicted score besides its classified one, and
``collision_voxel`` (3 mm by default, the antipodal heuristic's) sets the collision check's
voxel: a colliding classified grasp then leaves its seed with feasible alternatives, and a
grasp is not rejected for cloud points a 1 cm voxel moved into its fingers. GraspNet's own
decode is ``cells_per_seed=None, collision_voxel=0.01``. Measured effect on success and AP:
docs/experiments/ (README.md indexes them).
``min_downward`` (off by default) drops candidates whose approach points less steeply down
in the world than that before the filter: the reach prior the antipodal heuristic applies
(it keeps approaches with a downward component of at least 0.25), because the arm reaches
down from beside the table and executes only the best row. ``prefer_downward`` is the same
prior without dropping anything: candidates at least that steep are filtered and ranked
first, the others fill the plan behind them, so a cloud with no steep grasp still gets
one (docs/experiments/reach-prior.md measures both). ``deepen`` (off by default) pushes each
kept grasp's fingertips further along its approach, to the deepest depth up to that value the
collision check allows (the table in the cloud stops them): the heuristic grasps as deep as the
table lets it, and the networks' shallow grasps slipped (docs/experiments/deepen.md).
``snap_vertical`` (off by default) turns every candidate at least that steep to straight down
about its centre before the filter: the 300-view grid has no vertical view (the nearest are 8
and 16 degrees off), the heuristic grasps straight down, and at the edges of the workspace the
tilt is what the UR3 cannot reach (docs/experiments/vertical-snap.md).
``table_clearance`` keeps the gripper that far above the known table plane (giving up depth),
``collision_open_margin`` and ``collision_sweep`` make the cloud check's gripper open and come
down as the executor's does (width + 2 cm, from 10 cm back) instead of GraspNet's (the
grasp width, 5 cm); the first off, the other two GraspNet's by default
(docs/experiments/executor-check.md). ``reach_prior`` (off by default) ranks the rows whose
fingertips the UR3 can reach straight down and lift from ahead of the rest, by the cell's
reach model (``fgc_sim.policies.reach``, measured with the executor's pre-check): the
clutter top-1 grasps on the pile's far objects were unliftable (docs/experiments/reach-radius.md).
``cell_obstacles`` (off by default) adds the storage box's walls, which the workspace crop leaves
out of the cloud, to the collision check, and drops the rows whose gripper would touch them as
the executor opens and lowers it (``fgc_sim.policies.cell_obstacles``; same page).
``shadow_depth`` (off by default) also puts the unseen space up to that far behind each cloud
point, along its camera ray, into the collision check (``fgc_sim.policies.occlusion``); it did
not reduce the gripper's pushes (docs/experiments/occlusion-shadow.md).
``checkpoint`` may be a list of checkpoints of one configuration: an ensemble
(``fgc_sim.nets.ensemble``), the members' heads averaged at shared seeds and views before the
same decode (``--policy-arg 'checkpoint=["a/model.pt", "b/model.pt"]'``;
docs/experiments/ensemble.md).

Shipped checkpoints live in ``policies/<name>/model.pt`` with a model card beside them
(``policies/<name>/README.md``); ``fgc-hpm``, ``fgc-fcm``, ``graspnet-hpm`` and
``graspnet-fcm`` are registered by name.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch

from fgc_sim.grasp.grasp_row import ROTATION, SCORE, transform_rows
from fgc_sim.paths import PROJECT_ROOT
from fgc_sim.policies.base import BasePolicy, empty_plan, finalize_rows
from fgc_sim.policies.cell_obstacles import cell_obstacle_points, clear_of_obstacles
from fgc_sim.policies.gripper_check import clear_of_table
from fgc_sim.policies.occlusion import shadow_points
from fgc_sim.policies.reach import reachable_first

#: The shipped checkpoints (``policies/<name>/``): FGC-GraspNet and the GraspNet baseline on
#: each label set, and the paper's "Ours (no depth)" ablation on HPM labels (for Table 1).
#: ``fgc-seed1-*``, ``fgc-seed2-*``: the ``fgc-*`` recipe again at training seeds 1 and 2,
#: for the seed spread of the HPM-vs-FCM comparison (eval/hpm_vs_fcm/seeds.md).
#: ``fgc-wide-*``: the recipe with template-frame training crops and a wider RD-head
#: (docs/experiments/memorisation.md, "Which head costs the mAP"). ``graspnet-v2-*``: the GraspNet
#: baseline trained by the same recipe (its preset head; ``--wide-head`` widens FGC's only).
#: ``fgc-wide-nodepth-hpm``: the "Ours (no depth)" ablation by the ``fgc-wide-*`` recipe.
#: ``fgc-wide-normals-*``: the ``fgc-wide-*`` recipe with the cloud's normals as input
#: (docs/experiments/input-normals.md); ``fgc-wide-normals-x8-*``: the same trained on 3x the
#: procedural training objects (``data/sim-real-x8``, docs/experiments/normals-more-shapes.md).
SHIPPED = (
    "fgc-hpm",
    "fgc-fcm",
    "graspnet-hpm",
    "graspnet-fcm",
    "fgc-nodepth-hpm",
    "fgc-seed1-hpm",
    "fgc-seed1-fcm",
    "fgc-seed2-hpm",
    "fgc-seed2-fcm",
    "fgc-wide-hpm",
    "fgc-wide-fcm",
    "graspnet-v2-hpm",
    "graspnet-v2-fcm",
    "fgc-wide-nodepth-hpm",
    "fgc-wide-normals-hpm",
    "fgc-wide-normals-fcm",
    "fgc-wide-normals-x8-hpm",
    "fgc-wide-normals-x8-fcm",
)


#: The shipped decode (docs/experiments/decode-cells-voxel.md): each
#: seed's 8 best-scored (angle, depth) cells besides its classified one, collision check on a
#: 3 mm voxel grid. It raises the shipped networks' mesh AP by 25-60 % over GraspNet's decode
#: (one cell per seed, 1 cm voxel: ``cells_per_seed=None, collision_voxel=0.01``).
DEFAULT_CELLS_PER_SEED = 8
DEFAULT_COLLISION_VOXEL = 0.003
#: ``table_clearance`` gives up depth down to this (m, the labels' shallowest depth) before it
#: drops a grasp: shallower, the pads hardly cover the object.
MIN_CLEAR_DEPTH = 0.01


def policies_dir() -> Path:
    return PROJECT_ROOT / "policies"


#: Seeds the paper's network decodes per cloud; smaller presets make up for it with passes.
PAPER_SEEDS = 1024


def default_passes(num_seed: int) -> int:
    """Forward passes that decode about ``PAPER_SEEDS`` seeds in all (at least 1)."""
    return max(1, round(PAPER_SEEDS / num_seed))


def _check_length(key: str, value: Any, low: float, high: float, what: str) -> None:
    """A ValueError naming ``key`` unless ``value`` is None or a number of metres in [low, high]."""
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise ValueError(f"{key} is {what} in metres, in [{low}, {high}]; got {value!r}")


class NetworkPolicy(BasePolicy):
    """A checkpoint written by ``fgc-sim-train`` (``model.pt``) as a policy."""

    def __init__(
        self,
        checkpoint: str | Path | Sequence[str | Path],
        seed: int = 0,
        device: str = "auto",
        top_k: int = 50,
        name: str | None = None,
        threads: int | None = None,
        passes: int | None = None,
        views_per_seed: int = 1,
        recentre: bool = False,
        max_approach_angle: float | None = None,
        min_downward: float | None = None,
        prefer_downward: float | None = None,
        cells_per_seed: int | None = DEFAULT_CELLS_PER_SEED,
        collision_voxel: float = DEFAULT_COLLISION_VOXEL,
        cell_choice: str = "classified",
        width_scale: float = 1.2,
        deepen: float | None = None,
        table_clearance: float | None = None,
        collision_open_margin: float = 0.0,
        collision_outer_margin: float = 0.0,
        collision_sweep: float = 0.05,
        snap_vertical: float | None = None,
        reach_prior: bool = False,
        cell_obstacles: bool = False,
        shadow_depth: float | None = None,
    ):
        super().__init__(seed)
        if (passes is not None and passes < 1) or views_per_seed < 1:
            raise ValueError(f"passes ({passes}) and views_per_seed ({views_per_seed}) must be >= 1")
        if max_approach_angle is not None and not 0 < max_approach_angle <= 90:
            raise ValueError(f"max_approach_angle must be in (0, 90] degrees, got {max_approach_angle!r}")
        for key, value in (
            ("min_downward", min_downward),
            ("prefer_downward", prefer_downward),
            ("snap_vertical", snap_vertical),
        ):
            if value is not None and (not isinstance(value, (int, float)) or not -1 <= value <= 1):
                raise ValueError(f"{key} is the approach's downward component, in [-1, 1]; got {value!r}")
        _check_length("deepen", deepen, 0.0, 0.1, "a fingertip depth")
        _check_length("table_clearance", table_clearance, 0.0, 0.05, "a height above the table")
        _check_length("collision_open_margin", collision_open_margin, 0.0, 0.05, "an opening beyond the grasp width")
        _check_length(
            "collision_outer_margin", collision_outer_margin, 0.0, 0.05, "an opening of the fingers' outer faces"
        )
        _check_length("collision_sweep", collision_sweep, 0.0, 0.3, "an approach length swept by the collision check")
        # Keep the simulated RG2 this far above the table top (z = 0), giving up depth where needed,
        # as the antipodal heuristic does (5 mm there). Off here.
        self.table_clearance = None if table_clearance is None else float(table_clearance)
        # Drop grasps whose unit approach points less than this far down in the world (the arm
        # stands beside the table and reaches down; the antipodal heuristic keeps >= 0.25). Off here.
        self.min_downward = None if min_downward is None else float(min_downward)
        # Rank grasps at least this steep ahead of the rest (nothing dropped). Off here.
        self.prefer_downward = None if prefer_downward is None else float(prefer_downward)
        # Turn grasps at least this steep to straight down, about their centre, before the
        # collision check (the view grid has no vertical view; the tilts cost reach). Off here.
        self.snap_vertical = None if snap_vertical is None else float(snap_vertical)
        # Rank grasps whose fingertips the UR3 can reach straight down (and lift from) ahead of
        # the rest, by the cell's reach model (fgc_sim.policies.reach). Off here.
        if not isinstance(reach_prior, bool):
            raise ValueError(f"reach_prior is true or false; got {reach_prior!r}")
        self.reach_prior = reach_prior
        # Add the cell's fixed obstacles beside the cropped cloud (the storage box's walls,
        # fgc_sim.policies.cell_obstacles) to the collision check's cloud, and drop the rows that
        # touch them with the gripper opened and lowered as the executor moves it. Off here.
        if not isinstance(cell_obstacles, bool):
            raise ValueError(f"cell_obstacles is true or false; got {cell_obstacles!r}")
        self.obstacle_points = cell_obstacle_points() if cell_obstacles else None
        # Treat the unseen space up to this far behind each cloud point (along its camera ray) as
        # occupied in the collision check (fgc_sim.policies.occlusion). Off here.
        _check_length("shadow_depth", shadow_depth, 0.001, 0.1, "a length behind the cloud")
        self.shadow_depth = None if shadow_depth is None else float(shadow_depth)
        self.views_per_seed = int(views_per_seed)
        from fgc_sim.nets.decode import DecodeConfig
        from fgc_sim.nets.ensemble import EnsembleNetwork
        from fgc_sim.nets.model import load_checkpoint

        # A list of checkpoints is an ensemble (fgc_sim.nets.ensemble): one configuration, the
        # members' heads averaged at shared seeds and views.
        paths = [Path(checkpoint)] if isinstance(checkpoint, (str, Path)) else [Path(c) for c in checkpoint]
        if not paths:
            raise ValueError("checkpoint is a model.pt path or a list of them; got an empty list")
        for path in paths:
            if not path.is_file():
                raise FileNotFoundError(f"checkpoint {path} not found (train one with fgc-sim-train)")
        if threads:
            torch.set_num_threads(threads)
        self.device = torch.device(
            "cuda" if device == "auto" and torch.cuda.is_available() else ("cpu" if device == "auto" else device)
        )
        members = [load_checkpoint(str(p), map_location=self.device) for p in paths]
        model = members[0] if len(members) == 1 else EnsembleNetwork(members)
        self.model = model.to(self.device).eval()
        # recentre: slide grasps to the middle of the cloud between the fingers; max_approach_angle:
        # drop grasps that approach more than that off the cloud's normal (both nets.decode, off here).
        # cells_per_seed: also decode each seed's k best (angle, depth) cells by score (None: only the
        # classified one, GraspNet's); collision_voxel: the collision check's voxel (m; GraspNet's 1 cm);
        # cell_choice: each seed's own cell from the classifiers or from the best predicted score;
        # width_scale: the opening is the predicted width times this (GraspNet's 1.2); deepen: push
        # each kept grasp's fingertips as deep as this where the collision check allows (off here).
        if not isinstance(collision_voxel, (int, float)) or not 0 < collision_voxel <= 0.05:
            raise ValueError(
                f"collision_voxel is the collision check's voxel size in metres, in (0, 0.05]; got {collision_voxel!r}"
            )
        self.decode_config = DecodeConfig(
            top_k=top_k,
            recentre=bool(recentre),
            max_approach_angle=None if max_approach_angle is None else float(max_approach_angle),
            cells_per_seed=None if cells_per_seed is None else int(cells_per_seed),
            cell_choice=cell_choice,
            width_scale=float(width_scale),
            voxel_size=float(collision_voxel),
            deepen=None if deepen is None else float(deepen),
            # the collision check's fingers this much wider than the row (the executor opens 2 cm wider)
            open_margin=float(collision_open_margin),
            # the fingers' outer faces checked this much wider still (inner faces where open_margin puts them)
            outer_margin=float(collision_outer_margin),
            # the approach length the collision check sweeps the gripper back over: GraspNet's 5 cm;
            # the executor comes down from a pre-grasp 10 cm back (``ExecutorConfig.standoff``)
            approach_dist=float(collision_sweep),
        )
        self.passes = default_passes(self.model.cfg.num_seed) if passes is None else int(passes)
        self.name = name or "+".join(p.parent.name for p in paths)
        # ``checkpoints``: every member's path; ``checkpoint``: the first (the only one of a single network).
        self.checkpoints = tuple(paths)
        self.checkpoint = paths[0]

    def plan(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        from fgc_sim.nets.decode import filter_rows, raw_grasps, turn_to_approach
        from fgc_sim.nets.input_cloud import input_candidates, network_input, sample_input

        mask = observation["points_mask"].astype(bool)
        world = observation["points"][mask].astype(np.float64)
        if len(world) < 100:
            return empty_plan()
        cam_to_world = observation["extrinsics"].astype(np.float64)
        world_to_cam = np.linalg.inv(cam_to_world)
        cloud = (world @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]).astype(np.float32)
        cfg = self.model.cfg
        allowed = input_candidates(cloud, cam_to_world, cfg.min_height)
        if allowed is None:
            return empty_plan()
        candidates = []
        with torch.no_grad():
            for _ in range(self.passes):
                pick = sample_input(allowed, cfg.num_points, self.rng)
                points = torch.from_numpy(network_input(cloud[pick], cfg.input_normals)).to(self.device)[None]
                for end in self.model.forward_views(points, self.views_per_seed):
                    candidates.append(raw_grasps(end, cfg.depths, self.decode_config)[0])
        pooled = np.concatenate(candidates)
        downward = -(pooled[:, ROTATION].reshape(-1, 3, 3)[:, :, 0] @ cam_to_world[:3, :3].T)[:, 2]
        if self.snap_vertical is not None:
            turn = downward >= self.snap_vertical
            world_down_in_camera = cam_to_world[:3, :3].T @ np.array([0.0, 0.0, -1.0])
            pooled[turn] = turn_to_approach(pooled[turn], world_down_in_camera)
            downward[turn] = 1.0
        if self.min_downward is not None:
            pooled, downward = pooled[downward >= self.min_downward], downward[downward >= self.min_downward]
        check = cloud
        if self.obstacle_points is not None:  # the network never sees them; the collision check does
            walls = self.obstacle_points @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
            check = np.concatenate([cloud, walls.astype(np.float32)])
        if self.shadow_depth is not None:  # what the camera cannot see behind the cloud is not free
            unseen = shadow_points(cloud, cam_to_world, self.shadow_depth, self.decode_config.voxel_size)
            check = np.concatenate([check, unseen])
        cloud_t = torch.from_numpy(check)
        if self.prefer_downward is None:
            rows = filter_rows(pooled, cloud_t, self.decode_config)
        else:
            steep = downward >= self.prefer_downward
            rows = filter_rows(pooled[steep], cloud_t, self.decode_config)
            if self.decode_config.top_k is None or len(rows) < self.decode_config.top_k:
                rest = filter_rows(pooled[~steep], cloud_t, self.decode_config)
                overlap = rest[:, SCORE].max() - rows[:, SCORE].min() if len(rows) and len(rest) else -1.0
                if overlap >= 0:  # the rest keep their order, scored below the steep tier's lowest
                    rest[:, SCORE] -= overlap + 1e-6
                rows = np.concatenate([rows, rest])[: self.decode_config.top_k]
        rows = transform_rows(rows, cam_to_world) if len(rows) else rows
        if self.table_clearance is not None:
            rows = clear_of_table(rows, self.table_clearance, min_depth=MIN_CLEAR_DEPTH)
        if self.obstacle_points is not None:
            rows = clear_of_obstacles(rows, self.obstacle_points)
        if self.reach_prior:
            rows = reachable_first(rows)
        if len(rows) == 0:
            return empty_plan()
        return finalize_rows(rows)


def shipped_policy(checkpoint: str, /, **kwargs: Any) -> NetworkPolicy:
    """One of the shipped checkpoints by name (``fgc-hpm``, ...); ``name=`` in kwargs relabels it."""
    if checkpoint not in SHIPPED:
        raise KeyError(f"no shipped checkpoint named {checkpoint!r}; shipped: {', '.join(SHIPPED)}")
    return NetworkPolicy(policies_dir() / checkpoint / "model.pt", **{"name": checkpoint, **kwargs})


def _shipped_factory(checkpoint: str, variant: str = "", **defaults: Any) -> Callable[..., NetworkPolicy]:
    """The registry's factory for one shipped checkpoint (``policies/<checkpoint>/``); a
    ``variant`` is the same checkpoint under ``<checkpoint>-<variant>`` with other decode defaults."""
    name = f"{checkpoint}-{variant}" if variant else checkpoint

    def factory(**kwargs: Any) -> NetworkPolicy:
        return shipped_policy(checkpoint, **{"name": name, **defaults, **kwargs})

    factory.__name__ = factory.__qualname__ = name.replace("-", "_")
    factory.__doc__ = f"The shipped checkpoint policies/{checkpoint}/ as a NetworkPolicy" + (
        f" with {defaults}." if defaults else "."
    )
    return factory


#: The reach prior of the ``-steep`` variants (docs/experiments/reach-prior.md): grasps within
#: about 18 degrees of vertical (downward component >= 0.95) lead the plan, the others follow.
STEEP_PRIOR = 0.95
#: The fingertip depth of the ``-steep-deep`` variants (docs/experiments/deepen.md): the deepest of
#: the labels' four depths, the antipodal heuristic's cap; fixed before it was measured.
DEEPEN_TO = 0.04

#: The table clearance of the ``-steep-deep-clear`` variants (docs/experiments/executor-check.md):
#: the planned gripper stays out of the known table plane (z = 0), with no margin; the cloud alone
#: misses the table in the object's shadow, where deepened fingertips went into it.
TABLE_CLEARANCE = 0.0

#: The vertical snap of the ``-steep-deep-clear-vertical`` variants (docs/experiments/vertical-snap.md):
#: the reach prior's steep tier (the same threshold, fixed before it was measured) is turned to
#: straight down, as the antipodal heuristic grasps.
SNAP_VERTICAL = STEEP_PRIOR

#: What each decode step adds to the variant its name extends (``steep-deep`` is ``steep`` plus
#: ``deepen``), and why.
_DECODE_STEPS: dict[str, tuple[dict[str, Any], str]] = {
    "steep": (
        {"prefer_downward": STEEP_PRIOR},
        "grasps within about 18 degrees of vertical ranked first, the rest behind them (a reach prior)",
    ),
    "steep-deep": (
        {"deepen": DEEPEN_TO},
        "the reach prior, and each kept grasp's fingertips pushed down to 4 cm where the collision check allows",
    ),
    "steep-deep-clear": (
        {"table_clearance": TABLE_CLEARANCE},
        "the -steep-deep decode with no grasp planned into the table plane (depth given up where it would be)",
    ),
    "steep-deep-clear-vertical": (
        {"snap_vertical": SNAP_VERTICAL},
        "the -steep-deep-clear decode with the steep grasps turned to straight down about their centre",
    ),
    "steep-deep-clear-vertical-reach": (
        {"reach_prior": True},
        "the -steep-deep-clear-vertical decode with the grasps the UR3 can reach and lift ranked first",
    ),
    "steep-deep-clear-vertical-reach-box": (
        {"cell_obstacles": True},
        "the -steep-deep-clear-vertical-reach decode with the storage box's walls in the collision check (as executed)",
    ),
}


def _decode_defaults(suffix: str) -> dict[str, Any]:
    """A variant suffix's decode defaults: those of the suffix less its last step, plus its own."""
    parent = suffix.rpartition("-")[0]
    return {**(_decode_defaults(parent) if parent else {}), **_DECODE_STEPS[suffix][0]}


_WIDE = ("fgc-wide-hpm", "fgc-wide-fcm")
#: The checkpoints registered with each decode step, and where that was measured.
_REGISTERED: tuple[tuple[str, tuple[str, ...], str], ...] = (
    ("steep", _WIDE, "docs/experiments/reach-prior.md, eval/hpm_vs_fcm_wide_steep, eval/real/single_wide_steep"),
    ("steep-deep", _WIDE, "docs/experiments/deepen.md, eval/hpm_vs_fcm_wide_deep, eval/real/single_wide_deep"),
    ("steep-deep", ("graspnet-v2-hpm", "graspnet-v2-fcm"), "docs/experiments/deepen.md, eval/graspnet_v2"),
    (
        "steep-deep-clear",
        _WIDE,
        "docs/experiments/executor-check.md, eval/hpm_vs_fcm_wide_clear, eval/hpm_vs_fcm_wide_clear_reachable",
    ),
    ("steep-deep-clear-vertical", _WIDE, "docs/experiments/vertical-snap.md, eval/hpm_vs_fcm_wide_vertical"),
    (
        "steep-deep-clear-vertical-reach",
        _WIDE,
        "docs/experiments/reach-radius.md, eval/hpm_vs_fcm_wide_reach_clutter, eval/hpm_vs_fcm_wide_reach_single",
    ),
    (
        "steep-deep-clear-vertical-reach-box",
        _WIDE,
        "docs/experiments/reach-radius.md, eval/hpm_vs_fcm_wide_box_clutter, eval/hpm_vs_fcm_wide_box_more, "
        "eval/hpm_vs_fcm_wide_box_single",
    ),
    ("steep-deep-clear-vertical-reach-box", ("fgc-wide-nodepth-hpm",), "eval/nodepth_wide_single"),
    (
        "steep-deep-clear-vertical-reach-box",
        ("fgc-wide-normals-hpm", "fgc-wide-normals-fcm"),
        "docs/experiments/input-normals.md, eval/input_normals",
    ),
    (
        "steep-deep-clear-vertical-reach-box",
        ("fgc-wide-normals-x8-hpm", "fgc-wide-normals-x8-fcm"),
        "docs/experiments/normals-more-shapes.md, eval/normals_x8",
    ),
    ("steep-deep-clear-vertical-reach-box", ("graspnet-v2-hpm", "graspnet-v2-fcm"), "eval/graspnet_v2_box"),
)

#: Registered decode variants: name -> (shipped checkpoint, its decode defaults, why, where measured).
DECODE_VARIANTS: dict[str, tuple[str, dict[str, Any], str, str]] = {
    f"{base}-{suffix}": (base, _decode_defaults(suffix), _DECODE_STEPS[suffix][1], measured)
    for suffix, bases, measured in _REGISTERED
    for base in bases
}


def _variant_factory(name: str) -> Callable[..., NetworkPolicy]:
    """The registry's factory for the decode variant ``name`` of ``DECODE_VARIANTS``."""
    base, defaults = DECODE_VARIANTS[name][:2]
    return _shipped_factory(base, name.removeprefix(f"{base}-"), **defaults)


fgc_hpm = _shipped_factory("fgc-hpm")
fgc_fcm = _shipped_factory("fgc-fcm")
graspnet_hpm = _shipped_factory("graspnet-hpm")
graspnet_fcm = _shipped_factory("graspnet-fcm")
fgc_nodepth_hpm = _shipped_factory("fgc-nodepth-hpm")
fgc_seed1_hpm = _shipped_factory("fgc-seed1-hpm")
fgc_seed1_fcm = _shipped_factory("fgc-seed1-fcm")
fgc_seed2_hpm = _shipped_factory("fgc-seed2-hpm")
fgc_seed2_fcm = _shipped_factory("fgc-seed2-fcm")
fgc_wide_hpm = _shipped_factory("fgc-wide-hpm")
fgc_wide_fcm = _shipped_factory("fgc-wide-fcm")
fgc_wide_hpm_steep = _variant_factory("fgc-wide-hpm-steep")
fgc_wide_fcm_steep = _variant_factory("fgc-wide-fcm-steep")
fgc_wide_hpm_steep_deep = _variant_factory("fgc-wide-hpm-steep-deep")
fgc_wide_fcm_steep_deep = _variant_factory("fgc-wide-fcm-steep-deep")
fgc_wide_hpm_steep_deep_clear = _variant_factory("fgc-wide-hpm-steep-deep-clear")
fgc_wide_fcm_steep_deep_clear = _variant_factory("fgc-wide-fcm-steep-deep-clear")
fgc_wide_hpm_steep_deep_clear_vertical = _variant_factory("fgc-wide-hpm-steep-deep-clear-vertical")
fgc_wide_fcm_steep_deep_clear_vertical = _variant_factory("fgc-wide-fcm-steep-deep-clear-vertical")
fgc_wide_hpm_steep_deep_clear_vertical_reach = _variant_factory("fgc-wide-hpm-steep-deep-clear-vertical-reach")
fgc_wide_fcm_steep_deep_clear_vertical_reach = _variant_factory("fgc-wide-fcm-steep-deep-clear-vertical-reach")
fgc_wide_hpm_steep_deep_clear_vertical_reach_box = _variant_factory("fgc-wide-hpm-steep-deep-clear-vertical-reach-box")
fgc_wide_fcm_steep_deep_clear_vertical_reach_box = _variant_factory("fgc-wide-fcm-steep-deep-clear-vertical-reach-box")
graspnet_v2_hpm = _shipped_factory("graspnet-v2-hpm")
graspnet_v2_fcm = _shipped_factory("graspnet-v2-fcm")
graspnet_v2_hpm_steep_deep = _variant_factory("graspnet-v2-hpm-steep-deep")
graspnet_v2_fcm_steep_deep = _variant_factory("graspnet-v2-fcm-steep-deep")
graspnet_v2_hpm_steep_deep_clear_vertical_reach_box = _variant_factory(
    "graspnet-v2-hpm-steep-deep-clear-vertical-reach-box"
)
graspnet_v2_fcm_steep_deep_clear_vertical_reach_box = _variant_factory(
    "graspnet-v2-fcm-steep-deep-clear-vertical-reach-box"
)
fgc_wide_nodepth_hpm = _shipped_factory("fgc-wide-nodepth-hpm")
fgc_wide_nodepth_hpm_steep_deep_clear_vertical_reach_box = _variant_factory(
    "fgc-wide-nodepth-hpm-steep-deep-clear-vertical-reach-box"
)
fgc_wide_normals_hpm = _shipped_factory("fgc-wide-normals-hpm")
fgc_wide_normals_fcm = _shipped_factory("fgc-wide-normals-fcm")
fgc_wide_normals_hpm_steep_deep_clear_vertical_reach_box = _variant_factory(
    "fgc-wide-normals-hpm-steep-deep-clear-vertical-reach-box"
)
fgc_wide_normals_fcm_steep_deep_clear_vertical_reach_box = _variant_factory(
    "fgc-wide-normals-fcm-steep-deep-clear-vertical-reach-box"
)
fgc_wide_normals_x8_hpm = _shipped_factory("fgc-wide-normals-x8-hpm")
fgc_wide_normals_x8_fcm = _shipped_factory("fgc-wide-normals-x8-fcm")
fgc_wide_normals_x8_hpm_steep_deep_clear_vertical_reach_box = _variant_factory(
    "fgc-wide-normals-x8-hpm-steep-deep-clear-vertical-reach-box"
)
fgc_wide_normals_x8_fcm_steep_deep_clear_vertical_reach_box = _variant_factory(
    "fgc-wide-normals-x8-fcm-steep-deep-clear-vertical-reach-box"
)
