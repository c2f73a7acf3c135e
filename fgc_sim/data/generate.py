"""Training and test data from the simulator: settled scenes, several camera views each.

A shard is one scene: which procedural objects it holds (``family/index``), their settled
world poses, their scene-collision masks over the label grid (gripper vs table and the
other objects, bit-packed), and per camera view the cloud in the camera frame (sampled to
a fixed size), each point's object index and the camera pose. Grasp labels themselves are
not copied into shards: they are per object and come from the label cache
(``fgc_sim.grasp.labels``), keyed by the object's mesh.

Splits follow GraspNet-1Billion: ``train`` and ``test_seen`` use the training objects
(different scenes), ``test_similar`` new objects of the training families,
``test_novel`` objects of held-out families. With ``real_objects`` the shipped YCB scans
join the pools (``ycb/<id>`` specs): their train / similar / novel split is by category
(``fgc_sim.sim.objects.real``), novel = thin-walled containers and flat tools. Everything
is seeded per scene, so shards do not depend on the number of workers or on which shards
already exist.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fgc_sim.cache import atomic_write, load_npz, save_npz_atomic
from fgc_sim.grasp.labels import LabelParams, ObjectLabels, labels_for_asset
from fgc_sim.nets.input_cloud import MIN_INPUT_POINTS
from fgc_sim.parallel.backend import Backend
from fgc_sim.sim.objects import ObjectAsset, load_family_object
from fgc_sim.sim.objects.families import split_objects

SHARD_VERSION = 1
SPLITS = ("train", "test_seen", "test_similar", "test_novel")
#: Camera poses drawn for one view before a scene is given up. A pose is redrawn when the
#: workspace crop holds fewer than the network's minimum input (``MIN_INPUT_POINTS``): from
#: behind the robot's base the UR3 can fill the whole image (train scene 322 of the default
#: seed). Views with at least that many points are kept as drawn, so shards made before the
#: redraw existed are unchanged (the fewest in ``data/sim-real``'s 960 training views: 248).
MAX_VIEW_DRAWS = 32
#: World z of the table top, and how far above it every gripper box must stay for a
#: labelled grasp not to collide with it (m); AP re-evaluation uses the same pair.
TABLE_Z = 0.0
TABLE_CLEARANCE = 0.003


@dataclass(frozen=True)
class DatasetConfig:
    """What to generate; stored in ``dataset.json`` so a dataset documents itself."""

    train_scenes: int = 120
    test_scenes: int = 12  # per test split
    views_per_scene: int = 4
    objects_per_scene: tuple[int, int] = (3, 5)
    points_per_view: int = 20000
    per_family_train: int = 4
    per_family_similar: int = 2
    per_family_novel: int = 4
    #: More objects per training family for ``train`` only, drawn from the indices after the
    #: similar ones: more shapes to learn from while test_seen / test_similar / test_novel keep
    #: exactly the objects (and so the shards) of a dataset without them.
    extra_train_per_family: int = 0
    #: Scale variants of each training scan for ``train`` only (``fgc_sim.sim.objects.scaled``;
    #: needs ``real_objects``): more real-geometry shapes, the test splits unchanged.
    scan_variants: int = 0
    label_points: int = 80  # grasp points per object label set (GraspNet's are denser)
    seed: int = 0
    #: Add the shipped YCB scans to the splits (fgc_sim.sim.objects.real: train / similar / novel
    #: by category). Off in datasets made before the real set existed, so their dataset.json reads the same.
    real_objects: bool = False

    def __post_init__(self) -> None:
        # Refused here, not in the object split, so that no dataset.json is written for it.
        if self.scan_variants and not self.real_objects:
            raise ValueError(f"scan_variants={self.scan_variants}: the variants are of the real scans; set real_objects")

    def label_params(self) -> LabelParams:
        return LabelParams(max_points=self.label_points)


def stored_config(raw: dict[str, Any]) -> DatasetConfig:
    """A ``dataset.json`` config as a DatasetConfig; a field added after the dataset was made reads at its default."""
    raw = dict(raw)
    if "objects_per_scene" in raw:
        raw["objects_per_scene"] = tuple(raw["objects_per_scene"])
    try:
        return DatasetConfig(**raw)
    except TypeError as exc:  # a field this version does not know
        raise ValueError(f"dataset.json holds a configuration this version cannot read: {exc}") from None


def split_object_ids(config: DatasetConfig) -> dict[str, list[tuple[str, int]]]:
    objects = split_objects(
        config.per_family_train,
        config.per_family_similar,
        config.per_family_novel,
        real=config.real_objects,
        extra_train=config.extra_train_per_family,
        scan_variants=config.scan_variants,
    )
    return {
        "train": objects["train"] + objects["extra_train"],
        "test_seen": objects["train"],
        "test_similar": objects["similar"],
        "test_novel": objects["novel"],
    }


def object_spec(family: str, index: int) -> str:
    return f"{family}/{index}"


def parse_object_spec(spec: str) -> tuple[str, int]:
    family, _, index = spec.partition("/")
    return family, int(index)


def load_labelled_object(spec: str, params: LabelParams) -> tuple[ObjectAsset, ObjectLabels]:
    """The asset and its (cached) labels for ``family/index`` (``ycb/<id>``: a shipped real scan)."""
    family, index = parse_object_spec(spec)
    asset = load_family_object(family, index)
    return asset, labels_for_asset(asset, params)


def _camera_pose(rng: np.random.Generator, target_center: np.ndarray) -> np.ndarray:
    """A camera on a cap above the workspace looking at a jittered point of it (OpenCV axes)."""
    elevation = rng.uniform(np.radians(45), np.radians(80))
    azimuth = rng.uniform(-np.pi, np.pi)
    distance = rng.uniform(0.5, 0.75)
    target = target_center + np.array([rng.uniform(-0.04, 0.04), rng.uniform(-0.04, 0.04), 0.0])
    eye = target + distance * np.array(
        [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
    )
    z = target - eye
    z /= np.linalg.norm(z)
    x = np.cross(z, [0.0, 0.0, 1.0])
    x /= np.linalg.norm(x)
    pose = np.eye(4)
    pose[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    pose[:3, 3] = eye
    return pose


def scene_seed(config: DatasetConfig, split: str, index: int) -> np.random.SeedSequence:
    return np.random.SeedSequence([config.seed, SPLITS.index(split), index, SHARD_VERSION])


def generate_scene(config: DatasetConfig, split: str, index: int) -> dict[str, np.ndarray]:
    """Render one scene's shard (arrays ready for ``np.savez``)."""
    from fgc_sim.envs.observation import workspace_crop
    from fgc_sim.grasp.scene_labels import scene_collision_labels
    from fgc_sim.sim.camera import DepthCamera
    from fgc_sim.sim.scene import CAMERA_NAME, Scene
    from fgc_sim.sim.scene_config import load_scene_config

    rng = np.random.default_rng(scene_seed(config, split, index))
    pool = split_object_ids(config)[split]
    count = int(rng.integers(config.objects_per_scene[0], config.objects_per_scene[1] + 1))
    chosen = [pool[i] for i in sorted(rng.choice(len(pool), size=min(count, len(pool)), replace=False))]
    specs = [object_spec(f, i) for f, i in chosen]
    params = config.label_params()
    loaded = [load_labelled_object(s, params) for s in specs]
    cfg = load_scene_config("clutter-1")
    scene = Scene(cfg, [a for a, _ in loaded])
    scene.drop_objects(rng)
    active = scene.active_objects()
    keep = [k for k, o in enumerate(scene.objects) if o in active]
    poses = np.stack([scene.objects[k].pose(scene.data) for k in keep])
    collisions = scene_collision_labels(
        [loaded[k][1] for k in keep], list(poses), table_z=TABLE_Z, table_clearance=TABLE_CLEARANCE
    )
    geom_object = scene.geom_to_object_index()
    remap = np.full(len(scene.objects) + 1, -1, np.int8)
    for new, old in enumerate(keep):
        remap[old] = new
    views = config.views_per_scene
    points = np.zeros((views, config.points_per_view, 3), np.float16)
    point_object = np.full((views, config.points_per_view), -1, np.int8)
    camera_poses = np.zeros((views, 4, 4))
    with DepthCamera(scene.model, CAMERA_NAME, cfg.camera) as camera:
        for v in range(views):
            for _ in range(MAX_VIEW_DRAWS):
                pose = _camera_pose(rng, cfg.workspace.center)
                camera.set_extrinsics(pose)
                frame = camera.capture(scene.data)
                idx = np.flatnonzero(workspace_crop(frame.points_world(), cfg.workspace))  # the env's crop
                if len(idx) >= MIN_INPUT_POINTS:
                    break
            else:
                raise RuntimeError(
                    f"scene {split}/{index}: {MAX_VIEW_DRAWS} camera poses in a row saw fewer than "
                    f"{MIN_INPUT_POINTS} workspace points (the arm in front of the camera?)"
                )
            assert frame.segmentation is not None  # capture() segments by default
            pts = frame.points_camera()
            seg = frame.segmentation.reshape(-1)[frame.valid]
            obj = remap[geom_object[np.clip(seg, 0, None)]]
            obj[seg < 0] = -1
            idx = rng.choice(idx, size=config.points_per_view, replace=len(idx) < config.points_per_view)
            points[v] = pts[idx]
            point_object[v] = obj[idx]
            camera_poses[v] = pose
    out = {
        "version": np.array(SHARD_VERSION),
        "objects": np.array([specs[k] for k in keep]),
        "object_poses": poses,
        "camera_poses": camera_poses,
        "points": points,
        "point_object": point_object,
    }
    for new, coll in enumerate(collisions):
        out[f"collision_{new}"] = np.packbits(coll.reshape(-1))
    return out


def shard_path(root: Path, split: str, index: int) -> Path:
    return Path(root) / split / f"scene_{index:05d}.npz"


def _no_state(report: Any = None) -> None:
    """``Task.setup`` of the scene workers: they keep nothing between scenes (the caches are on disk)."""
    return None


def _scene_job(state: None, args: tuple[DatasetConfig, str, int, str]) -> str:
    """``Task.run``: one scene's shard."""
    return _work(args)


def _work(args: tuple[DatasetConfig, str, int, str]) -> str:
    config, split, index, root = args
    path = shard_path(Path(root), split, index)
    if load_npz(path) is None:  # resumable: finished shards are skipped
        save_npz_atomic(path, **generate_scene(config, split, index))
    return str(path)


def _object_job(state: None, args: tuple[str, LabelParams]) -> str:
    """``Task.run``: decompose and label one object into the caches."""
    spec, params = args
    load_labelled_object(spec, params)
    return spec


def prepare_objects(config: DatasetConfig, splits: Sequence[str], backend: Backend, progress: bool = True) -> None:
    """Decompose and label every object of the splits once (the scene workers then hit the caches).

    One object per job on ``backend`` (a few seconds to half a minute each, so a dataset with
    many new objects spends minutes here); a failing object raises, naming it.
    """
    from contextlib import closing

    from tqdm import tqdm

    from fgc_sim.parallel.backend import Failure, Task

    specs = sorted({object_spec(f, i) for s in splits for f, i in split_object_ids(config)[s]})
    jobs = [(spec, config.label_params()) for spec in specs]
    bar = tqdm(total=len(specs), desc="objects: CoACD + labels", disable=not progress)
    try:
        with closing(backend.run(Task(_no_state, _object_job, threads=None), jobs)) as results:
            for index, value in results:
                if isinstance(value, Failure):
                    raise RuntimeError(f"object {specs[index]}: {value.detail}")
                bar.update(1)
    finally:
        bar.close()


def generate_dataset(
    root: Path,
    config: DatasetConfig,
    splits: Sequence[str] = SPLITS,
    workers: int = 1,
    progress: bool = True,
    backend: Backend | None = None,
) -> list[str]:
    """Generate (or finish) the shards of ``splits`` under ``root``; returns the shard paths (in job order).

    The scenes run on ``backend`` (``fgc_sim.parallel``; None: a process pool of ``workers``,
    or this process); each scene is seeded by (seed, split, index), so the shards are the
    same on any backend and worker count. The objects are decomposed and labelled first, on
    the same backend.
    """
    from fgc_sim.parallel.backend import make_backend

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    meta_path = root / "dataset.json"
    if meta_path.exists():
        stored = json.loads(meta_path.read_text())
        if stored_config(stored.get("config", {})) != config:
            raise ValueError(f"{meta_path} was generated with a different configuration; use another folder")
    atomic_write(
        meta_path, lambda p: p.write_text(json.dumps({"version": SHARD_VERSION, "config": asdict(config)}, indent=1))
    )
    runner = backend if backend is not None else make_backend("pool", workers)
    try:
        prepare_objects(config, splits, runner, progress)
        return _render_scenes(root, config, splits, runner, progress)
    finally:
        if backend is None:
            runner.close()


def _render_scenes(
    root: Path, config: DatasetConfig, splits: Sequence[str], runner: Backend, progress: bool
) -> list[str]:
    from contextlib import closing

    from tqdm import tqdm

    from fgc_sim.parallel.backend import Failure, Task

    jobs = [
        (config, s, i, str(root))
        for s in splits
        for i in range(config.train_scenes if s == "train" else config.test_scenes)
    ]
    bar = tqdm(total=len(jobs), desc="scenes", disable=not progress)
    done: dict[int, str] = {}
    try:
        with closing(runner.run(Task(_no_state, _scene_job, threads=None), jobs)) as results:
            for index, value in results:
                if isinstance(value, Failure):
                    _, split, scene, _ = jobs[index]
                    raise RuntimeError(f"scene {split}/{scene}: {value.detail}")
                done[index] = value
                bar.update(1)
    finally:
        bar.close()
    return [done[i] for i in range(len(jobs))]


def read_shard(path: Path) -> dict[str, Any]:
    """A shard's arrays (collision masks stay bit-packed: ``np.unpackbits`` to the label grid)."""
    data = load_npz(Path(path))
    if data is None:
        raise FileNotFoundError(f"dataset shard {path} is missing or unreadable")
    return data
