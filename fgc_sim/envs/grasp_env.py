"""Gymnasium environments: one ``step`` = one grasp attempt executed by the UR3 + RG2.

``FGCGrasp-Single-v0``: one object re-posed on every reset (paper Table 2); an episode is
one attempt. ``FGCGrasp-Clutter-v0``: five objects dropped together (paper Table 3); an
episode is a clutter attempt of 5 grasp rounds (``episode="paper"``) or VGN's rule, until
the table is clear or 2 consecutive failures (``episode="vgn"``). Both are registered on
``import fgc_sim``; ``gym.make("fgc_sim:FGCGrasp-Clutter-v0")`` imports the package itself.

Keyword arguments (``gym.make(ID, **kwargs)``): ``render_mode`` (None, "rgb_array",
"depth_array"), ``objects_dir`` (GraspNet-1Billion ``models/`` folder: real meshes under the
same ids), ``num_points`` (cloud size, 20000), ``depth_noise`` (Dex-Net style noise on the
depth image), ``rgb`` (add the colour image), ``privileged`` (add the ground-truth keys
``points_object_id`` and ``segmentation``; off by default, see ``fgc_sim.envs.observation``),
``strict`` (success also needs the object to survive a shake), ``executor_config``;
clutter only: ``scene`` (fix the scene), ``episode``, ``rounds`` (override the round count).

Action: one GraspNet 17-float row in the WORLD frame (``fgc_sim.envs.action``; build one
with ``fgc_sim.make_row``): ``[score, width, height, depth, R (9, row-major), t (3),
object_id]``, R's columns the approach, closing and height axes. Anything is accepted: a
row that is not a grasp ends the attempt as ``invalid_grasp``, one out of reach as
``unreachable``; ``skip_attempt()`` records a round in which the policy proposed nothing.

Episode ends: single: ``terminated`` after every step. Clutter: ``terminated`` when no
object is left in the workspace; ``truncated`` after the last round (5 in the paper's
scenes) or, with ``episode="vgn"``, after 2 consecutive failed rounds. ``info`` carries
``outcome``, ``success``, ``detail``, ``grasped_object_id``, ``lift_height``,
``physics_steps``, ``object_ids`` (objects still in the workspace), ``timings`` and, in
clutter, ``round``.
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np

from fgc_sim.control.executor import OBSERVE_QPOS, ExecutorConfig, GraspExecutor
from fgc_sim.control.outcome import Outcome, Reason
from fgc_sim.envs.action import action_space
from fgc_sim.envs.observation import DEFAULT_NUM_POINTS, build_observation, observation_space
from fgc_sim.envs.timings import Timings
from fgc_sim.sim.camera import D435Noise, DepthCamera, DepthNoise
from fgc_sim.sim.objects import ObjectAsset, load_object
from fgc_sim.sim.scene import CAMERA_NAME, Scene
from fgc_sim.sim.scene_config import SceneConfig, load_scene_config, with_overrides
from fgc_sim.sim.uncertainty import AttemptUncertainty


class _World:
    """A compiled scene with its executor and (lazily created) camera."""

    def __init__(
        self,
        config: SceneConfig,
        assets: list[ObjectAsset],
        executor_config: ExecutorConfig,
        noise: DepthNoise | D435Noise | None,
    ):
        self.scene = Scene(config, assets)
        self.executor = GraspExecutor(self.scene, executor_config)
        self._noise = noise
        self.camera: DepthCamera | None = None
        lut = self.scene.geom_to_object_index()
        ids = np.array([a.object_id if a.object_id is not None else 1000 + k for k, a in enumerate(assets)] + [-1])
        self.geom_graspnet_id = ids[lut]  # lut == -1 picks the trailing -1

    def camera_(self) -> DepthCamera:
        # Created on first use, inside the process that renders: EGL contexts cannot be pickled
        # or shared across a fork (AsyncVectorEnv workers).
        if self.camera is None:
            self.camera = DepthCamera(self.scene.model, CAMERA_NAME, self.scene.config.camera, noise=self._noise)
        return self.camera

    def close(self) -> None:
        if self.camera is not None:
            self.camera.close()
            self.camera = None


class FGCGraspEnv(gym.Env):
    """Shared machinery of the single-object and clutter environments."""

    metadata = {"render_modes": ["rgb_array", "depth_array"], "render_fps": 2}

    def __init__(
        self,
        scene: str = "single",
        *,
        render_mode: str | None = None,
        objects_dir: str | None = None,
        standins: bool = False,
        num_points: int = DEFAULT_NUM_POINTS,
        depth_noise: bool = False,
        rgb: bool = False,
        privileged: bool = False,
        strict: bool = False,
        executor_config: ExecutorConfig | None = None,
        physics: dict[str, Any] | None = None,
        uncertainty: dict[str, Any] | str | None = None,
    ):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {self.metadata['render_modes']}, not {render_mode!r}")
        self.render_mode = render_mode
        # physics / uncertainty: overrides of the [physics] / [uncertainty] tables of
        # envs/world.toml (docs/physics.md); uncertainty="none" is the noise-free setting.
        self._overrides = (physics, uncertainty)
        self.config = with_overrides(load_scene_config(scene), physics, uncertainty)
        self.objects_dir = objects_dir
        self.standins = bool(standins)  # prefer the procedural stand-in where an id also has a shipped scan
        self.num_points = int(num_points)
        self.include_rgb = rgb
        self.privileged = bool(privileged)
        base = executor_config or ExecutorConfig()
        self.executor_config = ExecutorConfig(**{**base.__dict__, "shake": strict or base.shake})
        self.noise = DepthNoise() if depth_noise else AttemptUncertainty(self.config.uncertainty, 0).depth_noise()
        self.uncertainty = AttemptUncertainty(self.config.uncertainty, 0)  # redrawn from the seed at every reset
        self.observation_space = observation_space(self.config.camera, self.num_points, rgb, self.privileged)
        self.action_space = action_space()
        self._worlds: dict[tuple[int, ...], _World] = {}
        self._assets: dict[int, ObjectAsset] = {}
        self.world: _World | None = None
        self._last_obs: dict[str, np.ndarray] | None = None

    # -- world management ----------------------------------------------------------------
    def _asset(self, object_id: int) -> ObjectAsset:
        if object_id not in self._assets:
            self._assets[object_id] = load_object(object_id, objects_dir=self.objects_dir, standins=self.standins)
        return self._assets[object_id]

    def _world_for(self, object_ids: tuple[int, ...]) -> _World:
        if object_ids not in self._worlds:
            assets = [self._asset(i) for i in object_ids]
            self._worlds[object_ids] = _World(self.config, assets, self.executor_config, self.noise)
        return self._worlds[object_ids]

    @property
    def scene(self) -> Scene:
        if self.world is None:
            raise RuntimeError("call reset() first")
        return self.world.scene

    # -- observation -----------------------------------------------------------------------
    def _observe(self) -> dict[str, np.ndarray]:
        t0 = time.perf_counter()
        assert self.world is not None, "reset() builds the world before observing it"
        # Segmentation is rendered only for a privileged observation (it draws nothing from the
        # generator: the points are the same either way).
        noise_rng = self.uncertainty.depth_rng if self.config.uncertainty.depth_noise != "none" else self.np_random
        frame = self.world.camera_().capture(
            self.scene.data, rng=noise_rng, rgb=self.include_rgb, segmentation=self.privileged
        )
        if self.uncertainty.has_calibration_error:  # the robot's belief of where the camera is
            frame = replace(frame, extrinsics=self.uncertainty.reported_extrinsics(frame.extrinsics), rays_world=None)
        pixel_ids = None
        if self.privileged:
            seg = frame.segmentation
            assert seg is not None  # asked for above
            pixel_ids = np.where(seg >= 0, self.world.geom_graspnet_id[np.clip(seg, 0, None)], -1)
        obs = build_observation(
            frame, pixel_ids, self.config.workspace, self.num_points, self.np_random, self.include_rgb
        )
        self._render_time = time.perf_counter() - t0
        self._last_obs = obs
        return obs

    def _new_uncertainty(self, seed: int | None) -> None:
        """This attempt's uncertainty draws, from ``seed`` (or the env's generator when unseeded)."""
        cfg = self.config.uncertainty
        if seed is None:
            seed = int(self.np_random.integers(2**63)) if cfg.enabled else 0
        self.uncertainty = AttemptUncertainty(cfg, seed)

    def _drop(self, object_ids: tuple[int, ...]) -> None:
        self.world = self._world_for(object_ids)
        factors = self.uncertainty.object_factors(len(self.scene.objects))
        if factors is not None:  # before the reset: mj_setConst uses the data as scratch space
            self.scene.set_object_variation(*factors)
        self.scene.reset(OBSERVE_QPOS)
        self.scene.drop_objects(self.np_random)
        if self.config.uncertainty.object_pose_jitter > 0:
            self.scene.jitter_object_poses(self.uncertainty.jitter_rng, self.config.uncertainty.object_pose_jitter)

    def _info(self, outcome: Outcome | None = None) -> dict[str, Any]:
        info: dict[str, Any] = {
            "scene": self.config.name,
            "object_ids": [o.asset.object_id for o in self.remaining_objects()],
        }
        timings = {"render": self._render_time}
        if outcome is not None:
            info.update(
                {
                    "outcome": outcome.reason.value,
                    "success": outcome.success,
                    "grasped_object_id": outcome.object_id,
                    "detail": outcome.detail,
                    "lift_height": outcome.lift_height,
                    "physics_steps": outcome.physics_steps,
                    "grip_rotation": outcome.grip_rotation,
                    "grip_slip": outcome.grip_slip,
                    "strict_success": outcome.strict,
                    "pose_error": outcome.pose_error,
                    "contact": outcome.contact,
                }
            )
            timings.update(outcome.timings)
        info["timings"] = Timings(timings)
        return info

    def remaining_objects(self):
        """Objects still in the workspace (not parked, not in the storage box, not on the floor)."""
        ws = self.config.workspace
        out = []
        for obj in self.scene.active_objects():
            pos = self.scene.data.xipos[obj.body_id]
            if ws.contains_xy(pos, margin=0.08) and pos[2] > -0.02:
                out.append(obj)
        return out

    def _execute(self, action: np.ndarray, clutter: bool) -> Outcome:
        assert self.world is not None, "reset() builds the world before a step"
        pose_error = self.uncertainty.next_pose_error()
        return self.world.executor.execute(np.asarray(action), clutter=clutter, pose_error=pose_error)

    # -- Gymnasium API ---------------------------------------------------------------------
    def render(self):
        if self.render_mode is None or self.world is None:
            return None
        if self.render_mode == "depth_array":
            # noise-free: a render is for people and must not draw from the observation's noise stream
            return self.world.camera_().render_depth(self.scene.data, apply_noise=False)
        return self.world.camera_().render_rgb(self.scene.data)

    def close(self) -> None:
        for world in self._worlds.values():
            world.close()
        super().close()


class SingleObjectEnv(FGCGraspEnv):
    """``FGCGrasp-Single-v0``: one object per episode, one grasp attempt per episode.

    ``reset(options={"object_id": 42})`` picks the object; otherwise one of the paper's
    eight (``envs/single.toml``) is drawn from the environment's generator.
    """

    def __init__(self, scene: str = "single", **kwargs: Any):
        super().__init__(scene, **kwargs)
        self.object_id: int | None = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        if "object_id" in options:
            object_id = int(options["object_id"])
        else:
            object_id = int(self.np_random.choice(self.config.object_ids))
        self.object_id = object_id
        self._new_uncertainty(seed)
        self._drop((object_id,))
        return self._observe(), self._info()

    def step(self, action):
        outcome = self._execute(action, clutter=False)
        obs = self._observe()
        reward = 1.0 if outcome.success else 0.0
        return obs, reward, True, False, self._info(outcome)

    def skip_attempt(self, reason: Reason = Reason.NO_GRASP, detail: str = ""):
        """Record an attempt that executed nothing (the policy proposed no grasp)."""
        return self._observe(), 0.0, True, False, self._info(Outcome(reason, detail=detail))


class ClutterEnv(FGCGraspEnv):
    """``FGCGrasp-Clutter-v0``: a pile of five objects, grasp rounds until the episode rule ends it.

    ``reset(options={"scene": "clutter-3"})`` picks one of the paper's four scenes (or any
    ``envs/*.toml``); otherwise one is drawn from the generator. ``episode="paper"``: 5
    rounds (truncated after the last); ``episode="vgn"``: until clear or 2 consecutive
    failures. ``terminated`` is True when no object is left in the workspace.
    """

    SCENES = ("clutter-1", "clutter-2", "clutter-3", "clutter-4")

    def __init__(self, scene: str | None = None, *, episode: str = "paper", rounds: int | None = None, **kwargs: Any):
        if episode not in ("paper", "vgn"):
            raise ValueError(f"episode must be 'paper' or 'vgn', not {episode!r}")
        self.fixed_scene = scene
        super().__init__(scene or self.SCENES[0], **kwargs)
        self.episode = episode
        self.rounds = rounds
        self._configs: dict[str, SceneConfig] = {self.config.name: self.config}
        self.round = 0
        self.consecutive_failures = 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = options or {}
        name = options.get("scene") or self.fixed_scene or str(self.np_random.choice(self.SCENES))
        if name not in self._configs:
            self._configs[name] = with_overrides(load_scene_config(name), *self._overrides)
        self.config = self._configs[name]
        self._new_uncertainty(seed)
        self._drop(tuple(self.config.object_ids))
        self.round = 0
        self.consecutive_failures = 0
        return self._observe(), self._info()

    def _max_rounds(self) -> int:
        if self.rounds is not None:
            return self.rounds
        if self.episode == "paper":
            return int(self.config.protocol.get("rounds", 5))
        return 2 * len(self.config.object_ids)  # VGN: bounded by its failure rule in practice

    def _advance(self, outcome: Outcome):
        self.round += 1
        self.consecutive_failures = 0 if outcome.success else self.consecutive_failures + 1
        self.scene.settle()
        for obj in self.scene.active_objects():  # knocked off the table: out of play
            if self.scene.data.xipos[obj.body_id][2] < -0.05:
                self.scene.park_object(obj)
        obs = self._observe()
        info = self._info(outcome)
        info["round"] = self.round
        terminated = len(self.remaining_objects()) == 0
        truncated = not terminated and (
            self.round >= self._max_rounds() or (self.episode == "vgn" and self.consecutive_failures >= 2)
        )
        return obs, 1.0 if outcome.success else 0.0, terminated, truncated, info

    def step(self, action):
        return self._advance(self._execute(action, clutter=True))

    def skip_attempt(self, reason: Reason = Reason.NO_GRASP, detail: str = ""):
        """A round in which the policy proposed nothing: a failure, nothing is executed."""
        return self._advance(Outcome(reason, detail=detail))
