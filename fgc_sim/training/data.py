"""Training samples from dataset shards: one camera view -> input cloud + grasp labels.

A sample is a view of a shard: its camera-frame cloud subsampled to the network's input
size (above the table only when the config says so) and the scene's grasp labels in the
same frame, ready for ``fgc_sim.nets.targets`` (``PreparedLabels``). The label metric
(``fcm`` or ``hpm``) is the only thing that differs between an FCM and an HPM model
trained on the same data.

Three choices, all off by default (the first scheme):

- ``bank``: each view gets that many fixed subsamples, drawn once, and every epoch takes
  the next of them (round robin from a seeded start). Why: with a fresh 5,000-of-20,000
  draw per epoch a seed's crop holds different SA1 points every time (about 14 at the
  ``cpu`` preset), which a network cannot memorise; and a fixed subsample's backbone neighbourhoods can be computed once
  (``sample_key`` names the subsample for that cache).
- ``visible_radius``: only label points within this distance of the view's cloud may be
  matched by a seed (GraspNet keeps only the label points a view sees).
- ``augment``: GraspNet's random mirror and tilt of the camera frame
  (``fgc_sim.training.augment``), drawn per (epoch, sample);
- ``depth_noise``: the D435 axial depth noise of the evaluation camera on each input
  point, drawn per (epoch, sample);
- ``normals``: each input point also carries its estimated normal
  (``fgc_sim.nets.input_cloud.network_input``, after the noise and the augmentation, as
  the policy computes it on the evaluation camera's cloud; each point's neighbours are
  found among the drawn points before the noise, where repeats are exact and skipped).

Each shard's labels are prepared once (cleaned score tables, world frame) and kept in
memory in half precision, the big tables as each object's own (shared by every scene that
holds it) plus the scene's collision bits (``fgc_sim.nets.scene_tables``: about 0.9 MB per
scene of ``data/sim-real`` instead of 18); a sample only poses them into its camera frame.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from scipy.spatial import cKDTree

from fgc_sim.data.generate import load_labelled_object, read_shard, stored_config
from fgc_sim.grasp.labels import ObjectLabels
from fgc_sim.nets.input_cloud import MIN_INPUT_POINTS, input_candidates, network_input, normal_neighbours, sample_input
from fgc_sim.nets.scene_tables import SceneTable
from fgc_sim.nets.targets import (
    CloudLabels,
    PreparedLabels,
    cleaned_scores,
    object_labels_to_camera,
    prepare_labels,
)
from fgc_sim.sim.camera import D435Noise
from fgc_sim.training.augment import depth_noise, view_augmentation


@dataclass
class Sample:
    points: torch.Tensor  # (N, 3) camera frame (augmented when the views are); (N, 6) with normals
    labels: PreparedLabels
    shard: str
    view: int
    #: ``(sample index, subsample)`` when the subsample comes from the fixed bank (the key of
    #: its cached backbone neighbourhoods), None for a fresh draw.
    sample_key: tuple[int, int] | None = None


class ShardViews:
    """All (shard, view) pairs of a split folder, with each shard's labels prepared once."""

    def __init__(
        self,
        root: Path,
        split: str,
        metric: str,
        num_points: int,
        seed: int = 0,
        min_height: float | None = None,
        bank: int = 0,
        visible_radius: float | None = None,
        augment: bool = False,
        depth_noise: bool = False,
        normals: bool = False,
        executed_gripper: bool = False,
    ):
        if metric not in ("fcm", "hpm"):
            raise ValueError(f"metric must be 'fcm' or 'hpm', not {metric!r}")
        if bank < 0:
            raise ValueError(f"bank must be >= 0 (0: a fresh subsample every epoch), got {bank}")
        if visible_radius is not None and not visible_radius > 0:
            raise ValueError(f"visible_radius must be a positive distance in metres or None, got {visible_radius!r}")
        self.root = Path(root)
        meta = self.root / "dataset.json"
        if not meta.is_file():
            raise FileNotFoundError(f"{meta} not found: generate the dataset first (fgc-sim-dataset --out {root})")
        self.config = stored_config(json.loads(meta.read_text())["config"])
        self.shards = sorted((self.root / split).glob("scene_*.npz"))
        if not self.shards:
            raise FileNotFoundError(f"no shards in {self.root / split}")
        self.metric = metric
        self.num_points = num_points
        self.min_height = min_height
        self.seed = seed
        self.bank = bank
        self.visible_radius = visible_radius
        self.augment = augment
        self.depth_noise = depth_noise
        self.normals = normals
        self.executed_gripper = executed_gripper
        first = read_shard(self.shards[0])
        self.views_per_shard = int(first["points"].shape[0])
        self._labels: dict[str, ObjectLabels] = {}
        self._tables: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}  # per object spec, shared
        self._shard_cache: dict[int, dict] = {}
        self._prepared: dict[int, PreparedLabels] = {}  # per shard, world frame
        self._visible: dict[int, torch.Tensor] = {}  # per sample index
        self._picks: dict[tuple[int, int], np.ndarray] = {}  # per (sample index, subsample)
        self._normal_neighbours: dict[tuple[int, int], np.ndarray] = {}  # the same keys, with normals

    def __len__(self) -> int:
        return len(self.shards) * self.views_per_shard

    def _object_labels(self, spec: str) -> ObjectLabels:
        if spec not in self._labels:
            self._labels[spec] = load_labelled_object(spec, self.config.label_params())[1]
        return self._labels[spec]

    def _shard(self, k: int) -> dict:
        if k not in self._shard_cache:
            if len(self._shard_cache) > 64:
                self._shard_cache.clear()
            self._shard_cache[k] = read_shard(self.shards[k])
        return self._shard_cache[k]

    def prepared_world(self, k: int) -> PreparedLabels:
        """Shard ``k``'s labels in the world frame, scene collisions applied (computed once)."""
        if k not in self._prepared:
            shard = self._shard(k)
            specs = [str(spec) for spec in shard["objects"]]
            masks = self._collision_masks(shard, specs)
            objects = []
            for j, spec in enumerate(specs):
                labels = self._object_labels(spec)
                grid = labels.fcm.shape
                coll = np.unpackbits(masks[j])[: int(np.prod(grid))].reshape(grid).astype(bool)
                objects.append(object_labels_to_camera(labels, shard["object_poses"][j], self.metric, collision=coll))
            index = torch.zeros(0, dtype=torch.long)  # replaced per view
            prep = prepare_labels(CloudLabels(index, objects))
            # The dense tables are dropped: the same values come from the objects' shared
            # tables and the scene's packed collision bits (nets.scene_tables); a scene without
            # objects keeps prepare_labels' empty ones.
            fields = {f: getattr(prep, f) for f in prep.__dataclass_fields__}
            if specs:
                fields["scores"] = SceneTable([self._object_tables(s)[0] for s in specs], masks)
                fields["widths"] = SceneTable([self._object_tables(s)[1] for s in specs])
            self._prepared[k] = PreparedLabels(**fields)
        return self._prepared[k]

    def _collision_masks(self, shard: dict, specs: list[str]) -> list[np.ndarray]:
        """The shard's bit-packed scene collision masks; with ``executed_gripper``, OR the grasps
        the simulated RG2 meets something with (``fgc_sim.grasp.executed_collisions``)."""
        masks = [np.asarray(shard[f"collision_{j}"], dtype=np.uint8) for j in range(len(specs))]
        if not self.executed_gripper or not specs:
            return masks
        from fgc_sim.grasp.executed_collisions import cached_executed_gripper_collisions

        labels = [self._object_labels(s) for s in specs]
        hits = cached_executed_gripper_collisions(labels, list(shard["object_poses"]), masks)
        return [m | h for m, h in zip(masks, hits)]

    def _object_tables(self, spec: str) -> tuple[torch.Tensor, torch.Tensor]:
        """An object's score table cleaned as ``prepare_labels`` cleans it (all but the scene's
        collisions) and its width table, in half precision, once per object for every scene."""
        if spec not in self._tables:
            labels = self._object_labels(spec)
            scores = torch.from_numpy(np.asarray(labels.scores(self.metric), dtype=np.float32))
            widths = torch.from_numpy(np.asarray(labels.width, dtype=np.float32))
            collision = torch.from_numpy(np.asarray(labels.collision, bool))
            self._tables[spec] = (cleaned_scores(scores, widths, collision).half(), widths.half())
        return self._tables[spec]

    def _visible_points(self, index: int, prep: PreparedLabels, cloud_camera: np.ndarray, world_to_cam) -> torch.Tensor:
        if index not in self._visible:
            pts = prep.points.numpy().astype(np.float64) @ world_to_cam[:3, :3].T + world_to_cam[:3, 3]
            dist = cKDTree(cloud_camera).query(pts, distance_upper_bound=self.visible_radius)[0]
            self._visible[index] = torch.from_numpy(dist < self.visible_radius)
        return self._visible[index]

    def _pick(self, index: int, epoch: int, cloud: np.ndarray, cam_to_world: np.ndarray, where: str):
        """Input indices of this (index, epoch) and the bank key they came from (None: fresh)."""
        if self.bank:  # round robin from a seeded start: each subsample once per `bank` epochs
            start = np.random.default_rng(np.random.SeedSequence([self.seed, index, 2])).integers(self.bank)
            key = (index, int((start + epoch) % self.bank))
            if key not in self._picks:
                rng = np.random.default_rng(np.random.SeedSequence([self.seed, index, key[1], 3]))
                self._picks[key] = self._draw(cloud, cam_to_world, rng, where)
            return self._picks[key], key
        rng = np.random.default_rng(np.random.SeedSequence([self.seed, epoch, index]))
        return self._draw(cloud, cam_to_world, rng, where), None

    def _draw(self, cloud: np.ndarray, cam_to_world: np.ndarray, rng: np.random.Generator, where: str) -> np.ndarray:
        allowed = input_candidates(cloud, cam_to_world, self.min_height)
        if allowed is None:
            raise ValueError(
                f"{where}: fewer than {MIN_INPUT_POINTS} input points above the table (min_height {self.min_height})"
            )
        return sample_input(allowed, self.num_points, rng)

    def sample(self, index: int, epoch: int = 0) -> Sample:
        k, view = divmod(index, self.views_per_shard)
        shard = self._shard(k)
        cloud = shard["points"][view].astype(np.float32)
        cam_to_world = shard["camera_poses"][view]
        pick, key = self._pick(index, epoch, cloud, cam_to_world, f"{self.shards[k]} view {view}")
        world_to_cam = np.linalg.inv(cam_to_world)
        prep = self.prepared_world(k)
        candidate = None
        if self.visible_radius is not None:
            candidate = self._visible_points(index, prep, cloud.astype(np.float64), world_to_cam)
        points = cloud[pick]
        if self.depth_noise:
            noise_rng = np.random.default_rng(np.random.SeedSequence([self.seed, epoch, index, 2]))
            points = depth_noise(points, noise_rng, D435Noise().sigma)
        to_input = world_to_cam
        if self.augment:
            rng = np.random.default_rng(np.random.SeedSequence([self.seed, epoch, index, 1]))
            t = np.eye(4)
            t[:3, :3] = view_augmentation(rng)
            to_input = t @ world_to_cam
            points = points @ t[:3, :3].T.astype(np.float32)
        labels = prep.posed(torch.from_numpy(to_input.astype(np.float32)))
        labels.object_index = torch.from_numpy(shard["point_object"][view][pick].astype(np.int64))
        labels.candidate = candidate
        # Neighbour sets of the drawn points before the noise: the surface's own neighbours, and a
        # point stored or drawn twice is still an exact repeat there (normal_neighbours skips it).
        # A fixed subsample's are computed once: they do not change under the augmentation.
        neighbours = None
        if self.normals and key is None:
            neighbours = normal_neighbours(cloud[pick])
        elif self.normals:
            if key not in self._normal_neighbours:
                self._normal_neighbours[key] = normal_neighbours(cloud[pick])
            neighbours = self._normal_neighbours[key]
        inputs = network_input(points, self.normals, neighbours)
        return Sample(torch.from_numpy(inputs), labels, str(self.shards[k]), view, key)
