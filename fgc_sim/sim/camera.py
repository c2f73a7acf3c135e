"""Off-screen depth camera: depth images, point clouds, segmentation, optional RGB and noise.

One ``DepthCamera`` owns one ``mujoco.Renderer`` (an EGL context on headless machines);
close it (or use it as a context manager) when done: leaked contexts exhaust EGL in long
evaluations. Depth is metric z-depth along the optical axis, which is what a RealSense
reports; clouds use the OpenCV pinhole model with the configured intrinsics.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from fgc_sim.sim.scene_config import CameraConfig


@dataclass
class DepthNoise:
    """Dex-Net / GIGA style depth noise: multiplicative Gamma gain plus a smooth Gaussian field.

    ``gamma_shape`` 1000 gives a ~3 % per-image scale jitter (mean 1); with probability
    ``field_probability`` a Gaussian field of ``field_sigma`` metres, drawn on a grid
    ``field_downsample`` times coarser than the image and upsampled, is added.
    """

    gamma_shape: float = 1000.0
    field_sigma: float = 0.005
    field_probability: float = 0.5
    field_downsample: int = 4

    def apply(self, depth: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        valid = depth > 0
        out = depth * rng.gamma(self.gamma_shape, 1.0 / self.gamma_shape)
        if rng.random() < self.field_probability:
            h, w = depth.shape
            gh, gw = -(-h // self.field_downsample), -(-w // self.field_downsample)
            coarse = rng.normal(0.0, self.field_sigma, size=(gh + 1, gw + 1))
            ys = np.linspace(0, gh, h)
            xs = np.linspace(0, gw, w)
            y0, x0 = np.floor(ys).astype(int).clip(0, gh - 1), np.floor(xs).astype(int).clip(0, gw - 1)
            fy, fx = (ys - y0)[:, None], (xs - x0)[None, :]
            field = ((1 - fy) * (1 - fx) * coarse[y0][:, x0] + fy * (1 - fx) * coarse[y0 + 1][:, x0]
                     + (1 - fy) * fx * coarse[y0][:, x0 + 1] + fy * fx * coarse[y0 + 1][:, x0 + 1])
            out = out + field
        return np.where(valid, out, 0.0).astype(np.float32)


def depth_to_points(depth: np.ndarray, intrinsics: np.ndarray) -> np.ndarray:
    """Back-project an (H, W) metric depth image to (H*W, 3) camera-frame points (OpenCV axes).

    Pixels with depth <= 0 give (0, 0, 0); callers keep the validity mask ``depth > 0``.
    """
    h, w = depth.shape
    fx, fy, cx, cy = intrinsics[0, 0], intrinsics[1, 1], intrinsics[0, 2], intrinsics[1, 2]
    u = np.arange(w, dtype=np.float32)
    v = np.arange(h, dtype=np.float32)
    z = depth.astype(np.float32)
    x = (u[None, :] - cx) / fx * z  # OpenCV: pixel (u, v) centres at integer coordinates
    y = (v[:, None] - cy) / fy * z
    return np.stack([x, y, z], axis=-1).reshape(-1, 3)


def transform_points(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    """Apply a 4x4 pose to (N, 3) points."""
    return points @ pose[:3, :3].T + pose[:3, 3]


@dataclass
class Frame:
    """One camera observation."""

    depth: np.ndarray  # (H, W) float32 metres, 0 where nothing was hit within zfar
    intrinsics: np.ndarray  # (3, 3)
    extrinsics: np.ndarray  # (4, 4) camera-to-world, OpenCV axes
    segmentation: np.ndarray | None = None  # (H, W) int32 geom id, -1 for background
    rgb: np.ndarray | None = None  # (H, W, 3) uint8

    @property
    def valid(self) -> np.ndarray:
        return self.depth.reshape(-1) > 0

    def points_camera(self) -> np.ndarray:
        """(N_valid, 3) points in the camera frame."""
        return depth_to_points(self.depth, self.intrinsics)[self.valid]

    def points_world(self) -> np.ndarray:
        """(N_valid, 3) points in the world frame."""
        return transform_points(self.points_camera(), self.extrinsics)


class DepthCamera:
    """Renders a scene's fixed camera off-screen.

    Robot visual geoms can be hidden from depth and segmentation (``hide_groups``) when
    the arm is known to be out of view; by default everything visible is rendered, as a
    real camera would see it.
    """

    def __init__(self, model: mujoco.MjModel, camera: str, config: CameraConfig,
                 noise: DepthNoise | None = None, hide_groups: tuple[int, ...] = ()):
        self.model = model
        self.camera = camera
        self.config = config
        self.noise = noise
        self._renderer = mujoco.Renderer(model, height=config.height, width=config.width)
        self._option = mujoco.MjvOption()
        for g in hide_groups:
            self._option.geomgroup[g] = 0
        self._extrinsics = config.extrinsics()
        self._intrinsics = config.intrinsics

    def __enter__(self) -> "DepthCamera":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None

    def _require_open(self) -> mujoco.Renderer:
        if self._renderer is None:
            raise RuntimeError("DepthCamera is closed")
        return self._renderer

    def render_depth(self, data: mujoco.MjData, rng: np.random.Generator | None = None) -> np.ndarray:
        r = self._require_open()
        r.enable_depth_rendering()
        r.update_scene(data, camera=self.camera, scene_option=self._option)
        depth = r.render().copy()
        r.disable_depth_rendering()
        depth[depth >= self.config.zfar * 0.999] = 0.0  # background: no return, like a real sensor
        if self.noise is not None:
            if rng is None:
                raise ValueError("depth noise needs a numpy Generator (rng)")
            depth = self.noise.apply(depth, rng)
        return depth.astype(np.float32)

    def render_segmentation(self, data: mujoco.MjData) -> np.ndarray:
        """(H, W) geom id per pixel, -1 where no geom is seen."""
        r = self._require_open()
        r.enable_segmentation_rendering()
        r.update_scene(data, camera=self.camera, scene_option=self._option)
        seg = r.render()
        r.disable_segmentation_rendering()
        ids = np.where(seg[..., 1] == int(mujoco.mjtObj.mjOBJ_GEOM), seg[..., 0], -1)
        return ids.astype(np.int32)

    def render_rgb(self, data: mujoco.MjData) -> np.ndarray:
        r = self._require_open()
        r.update_scene(data, camera=self.camera, scene_option=self._option)
        return r.render().copy()

    def capture(self, data: mujoco.MjData, rng: np.random.Generator | None = None, rgb: bool = False,
                segmentation: bool = True) -> Frame:
        """Depth (+ segmentation, + RGB) of the current state as one ``Frame``."""
        depth = self.render_depth(data, rng)
        seg = self.render_segmentation(data) if segmentation else None
        color = self.render_rgb(data) if rgb else None
        return Frame(depth, self._intrinsics.copy(), self._extrinsics.copy(), seg, color)
