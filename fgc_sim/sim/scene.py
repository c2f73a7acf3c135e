"""The work cell as one compiled MuJoCo model: UR3 + RG2, table, storage box, camera, objects.

A scene is compiled once per object set and reused across attempts: a new attempt only
rewrites the objects' free-joint state and lets them fall (``drop_objects``), which is
far cheaper than recompiling and keeps the model identical between attempts. All
randomness comes from the ``numpy.random.Generator`` passed in, so the same seed gives
the same settled scene, bit for bit, on one machine and MuJoCo version.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import mujoco
import numpy as np
import trimesh
from scipy.spatial.transform import Rotation

from fgc_sim.sim import robot
from fgc_sim.sim.objects import ObjectAsset
from fgc_sim.sim.scene_config import CameraConfig, PhysicsConfig, SceneConfig

CAMERA_NAME = "depth_camera"
#: Object contact settings: stiff (time constant 2 x timestep) so resting objects sink
#: well under a millimetre; condim 4 adds torsional friction against spinning in the grip.
OBJECT_FRICTION = (0.8, 0.02, 0.0001)
OBJECT_SOLREF = (0.004, 1.0)
OBJECT_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)
#: Table contacts add rolling resistance (condim 6, 1 mm): without it a can or an apple
#: knocked over keeps rolling forever on the frictionless-in-rolling soft-contact model.
TABLE_FRICTION = (0.8, 0.02, 0.001)
#: Angular speed (rad/s) below which an object counts as settled (with the linear threshold).
SETTLE_SPIN = 0.05
#: Where removed objects are parked: far below the table, out of every camera's view.
PARKING_Z = -5.0
#: Deepest contact an object may rest in after a drop (m); deeper, it is dropped again. A
#: scan whose origin lies far from its centre can spawn partly inside the table and come to
#: rest wedged in it (the Windex bottle once rested 14 mm deep); resting contacts sink well
#: under a millimetre.
MAX_REST_PENETRATION = 0.005

#: Stable resting poses per asset key (trimesh's quasi-static estimate; a fraction of a second per mesh).
_REST_POSES: dict[str, tuple[np.ndarray, np.ndarray]] = {}


def stable_rest_poses(asset: ObjectAsset) -> tuple[np.ndarray, np.ndarray]:
    """(transforms (K, 4, 4), probabilities (K,)): the asset resting on z = 0 on each face of its hull.

    ``trimesh.poses.compute_stable_poses`` with no noise: the probability of each hull face
    is the solid angle it covers as seen from the centre of mass, as in a quasi-static drop.
    """
    if asset.key not in _REST_POSES:
        poses, probs = trimesh.poses.compute_stable_poses(
            asset.mesh, center_mass=asset.center_of_mass, sigma=0.0, n_samples=1
        )
        probs = np.asarray(probs, dtype=float)
        _REST_POSES[asset.key] = (np.asarray(poses, dtype=float), probs / probs.sum())
    return _REST_POSES[asset.key]


@dataclass
class SceneObject:
    """One object instance in a compiled scene, with the ids needed to read and move it."""

    asset: ObjectAsset
    body_name: str
    body_id: int = -1
    qpos_adr: int = -1
    qvel_adr: int = -1
    geom_ids: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    def pose(self, data: mujoco.MjData) -> np.ndarray:
        """4x4 world pose of the object frame."""
        out = np.eye(4)
        out[:3, :3] = data.xmat[self.body_id].reshape(3, 3)
        out[:3, 3] = data.xpos[self.body_id]
        return out


class Scene:
    """A compiled work cell with its objects; owns ``model`` and ``data``."""

    def __init__(self, config: SceneConfig, assets: Sequence[ObjectAsset]):
        self.config = config
        self.spec = build_spec(config, assets)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.objects = [SceneObject(a, f"object_{k}") for k, a in enumerate(assets)]
        for obj in self.objects:
            obj.body_id = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_BODY, obj.body_name)
            jnt = self.model.body_jntadr[obj.body_id]
            obj.qpos_adr = int(self.model.jnt_qposadr[jnt])
            obj.qvel_adr = int(self.model.jnt_dofadr[jnt])
            obj.geom_ids = np.flatnonzero((self.model.geom_bodyid == obj.body_id) & (self.model.geom_contype > 0))
        self.arm_qpos_adr = np.array([self.model.jnt_qposadr[self.model.joint(j).id] for j in robot.ARM_JOINTS])
        self.table_geom = mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, "table")
        robot_bodies = subtree_bodies(self.model, self.model.body(robot.BASE_BODY).id)
        self._robot_geom = np.isin(self.model.geom_bodyid, list(robot_bodies))
        # Nominal values of what ``set_object_variation`` changes per attempt.
        self.pad_geoms = np.array([self.model.geom(g).id for g in robot.PAD_GEOMS])
        self._pad_friction = self.model.geom_friction[self.pad_geoms].copy()
        body_ids = [o.body_id for o in self.objects]
        self._mass = self.model.body_mass[body_ids].copy()
        self._inertia = self.model.body_inertia[body_ids].copy()
        self.mass_scale = np.ones(len(self.objects))
        self.friction_scale = np.ones(len(self.objects))
        self.reset_robot()

    def reset(self, arm_qpos: Sequence[float] | None = None) -> None:
        """Forget all history (clock, warm start, contacts) and put the robot at ``arm_qpos``.

        A seeded drop must not depend on what ran before in this model: the solver's warm
        start alone shifts a settled pose by ~1e-7 m, enough to change a later grasp.
        """
        mujoco.mj_resetData(self.model, self.data)
        self.reset_robot(arm_qpos)

    # -- robot ---------------------------------------------------------------------------
    def reset_robot(self, arm_qpos: Sequence[float] | np.ndarray | None = None) -> None:
        """Put the arm at ``arm_qpos`` (default home), gripper open, controls matching, at rest."""
        q = np.asarray(robot.HOME_QPOS if arm_qpos is None else arm_qpos, float)
        self.data.qpos[self.arm_qpos_adr] = q
        for joint in robot.FINGER_JOINTS:  # open: each finger at half the stroke
            self.data.qpos[self.model.joint(joint).qposadr[0]] = robot.MAX_WIDTH / 2
        self.data.ctrl[self.model.actuator(robot.GRIPPER_ACTUATOR).id] = robot.MAX_WIDTH
        for name, value in zip(robot.ARM_JOINTS, q):
            self.data.ctrl[self.model.actuator(name).id] = value
        self.data.qvel[:] = 0.0
        mujoco.mj_forward(self.model, self.data)

    # -- per-attempt variation (fgc_sim.sim.uncertainty draws the factors) ------------------
    def set_object_variation(
        self, mass_scale: Sequence[float] | np.ndarray, friction_scale: Sequence[float] | np.ndarray
    ) -> None:
        """Scale each object's mass and inertia, and its pad-object friction, from the nominal values.

        Mass and inertia scale together (a density error: the shape and the centre of mass
        stay). The friction factor applies to contacts between the pads and that object
        (:meth:`grip_object`): the pads have contact priority, so their coefficients are
        the ones MuJoCo uses, and object-table contacts keep the table's. Call before
        ``reset`` (a mass change runs ``mj_setConst``, which uses the data as scratch
        space); factors of 1 restore the nominal model exactly.
        """
        mass_scale = np.asarray(mass_scale, float)
        friction_scale = np.asarray(friction_scale, float)
        if mass_scale.shape != (len(self.objects),) or friction_scale.shape != (len(self.objects),):
            raise ValueError(f"need one mass and one friction factor per object ({len(self.objects)})")
        if (mass_scale <= 0).any() or (friction_scale <= 0).any():
            raise ValueError("mass and friction factors must be positive")
        if not np.array_equal(mass_scale, self.mass_scale):
            for k, obj in enumerate(self.objects):
                self.model.body_mass[obj.body_id] = self._mass[k] * mass_scale[k]
                self.model.body_inertia[obj.body_id] = self._inertia[k] * mass_scale[k]
            mujoco.mj_setConst(self.model, self.data)  # derived inertia quantities the solver uses
        self.mass_scale = mass_scale.copy()
        self.friction_scale = friction_scale.copy()
        self.grip_object(None)

    def grip_object(self, index: int | None) -> None:
        """Set the pads' friction (sliding and torsional) for gripping object ``index``; None: nominal."""
        scale = 1.0 if index is None else float(self.friction_scale[index])
        friction = self._pad_friction.copy()
        friction[:, :2] *= scale
        self.model.geom_friction[self.pad_geoms] = friction

    def jitter_object_poses(self, rng: np.random.Generator, sigma: float) -> None:
        """Move every active object by N(0, sigma) m per axis and turn it by N(0, sigma) rad per axis.

        A probe of the protocol's sensitivity (docs/physics.md, noise floor): with sigma
        ~1e-6 nothing physical changes, so whatever outcomes flip were decided by chaos.
        """
        for obj in self.active_objects():
            adr = obj.qpos_adr
            self.data.qpos[adr : adr + 3] += rng.normal(0.0, sigma, 3)
            turn = Rotation.from_rotvec(rng.normal(0.0, sigma, 3))
            quat = Rotation.from_quat(np.roll(self.data.qpos[adr + 3 : adr + 7], -1))
            self.data.qpos[adr + 3 : adr + 7] = np.roll((turn * quat).as_quat(), 1)
        mujoco.mj_forward(self.model, self.data)

    # -- objects -------------------------------------------------------------------------
    def set_object_pose(self, obj: SceneObject, position: Sequence[float], quat_wxyz: Sequence[float]) -> None:
        self.data.qpos[obj.qpos_adr : obj.qpos_adr + 3] = position
        self.data.qpos[obj.qpos_adr + 3 : obj.qpos_adr + 7] = quat_wxyz
        self.data.qvel[obj.qvel_adr : obj.qvel_adr + 6] = 0.0

    def park_object(self, obj: SceneObject) -> None:
        """Take an object out of play (VGN-style removal) without recompiling."""
        k = self.objects.index(obj)
        self.set_object_pose(obj, (2.0 + 0.3 * k, 2.0, PARKING_Z), (1, 0, 0, 0))

    def active_objects(self) -> list[SceneObject]:
        return [o for o in self.objects if self.data.qpos[o.qpos_adr + 2] > PARKING_Z / 2]

    def object_speed(self, obj: SceneObject) -> float:
        """Linear speed of the object (m/s)."""
        return float(np.linalg.norm(self.data.qvel[obj.qvel_adr : obj.qvel_adr + 3]))

    def object_spin(self, obj: SceneObject) -> float:
        """Angular speed of the object (rad/s): a slowly toppling tube has little linear speed."""
        return float(np.linalg.norm(self.data.qvel[obj.qvel_adr + 3 : obj.qvel_adr + 6]))

    def touches_robot(self, obj: SceneObject) -> bool:
        """True if the object is in contact with any robot geom (e.g. resting against the base)."""
        mine = set(obj.geom_ids.tolist())
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            other = g2 if g1 in mine else g1 if g2 in mine else None
            if other is not None and self._robot_geom[other]:
                return True
        return False

    def drop_objects(
        self, rng: np.random.Generator, objects: Sequence[SceneObject] | None = None, max_redrops: int = 5
    ) -> None:
        """Drop objects from random poses over the workspace and simulate until they rest.

        Spawn heights are staggered so objects never start interpenetrating; an object that
        comes to rest outside the workspace (rolled away) or wedged in the table (deeper than
        ``MAX_REST_PENETRATION``) is dropped again, up to
        ``max_redrops`` times, drawing from the same generator so the result stays seeded.
        One that still rolls away (a cup on its side rolls in circles off the table) is then
        set down in one of its stable resting poses (:func:`stable_rest_poses`, by their
        probabilities) at a random yaw, ``max_redrops`` more times; only after those it is
        parked, and the attempt has no object.
        """
        ws = self.config.workspace
        margin = min(0.03, 0.25 * (ws.x[1] - ws.x[0]))  # spawn centres this far inside the workspace
        pending = list(self.objects if objects is None else objects)
        for _ in range(max_redrops + 1):
            lo, hi = ws.drop_height
            heights = np.linspace(lo, hi, len(pending)) if len(pending) > 1 else [lo]
            for obj, z in zip(pending, heights):
                radius = float(np.linalg.norm(obj.asset.mesh.extents)) / 2
                xy = [rng.uniform(ws.x[0] + margin, ws.x[1] - margin), rng.uniform(ws.y[0] + margin, ws.y[1] - margin)]
                quat_xyzw = Rotation.random(random_state=rng).as_quat()
                com_offset = Rotation.from_quat(quat_xyzw).apply(obj.asset.center_of_mass)
                self.set_object_pose(
                    obj, [xy[0] - com_offset[0], xy[1] - com_offset[1], max(z, radius + 0.005)], np.roll(quat_xyzw, 1)
                )
            mujoco.mj_forward(self.model, self.data)
            self.settle()
            pending = [o for o in pending if not self._kept_in_workspace(o)]
            if not pending:
                return
        for _ in range(max_redrops):
            for obj in pending:
                self._set_down_at_rest(obj, rng, margin)
            mujoco.mj_forward(self.model, self.data)
            self.settle()
            pending = [o for o in pending if not self._kept_in_workspace(o)]
            if not pending:
                return
        for obj in pending:  # could not be kept in the workspace: take it out rather than leave it on the floor
            self.park_object(obj)
        mujoco.mj_forward(self.model, self.data)

    def _kept_in_workspace(self, obj: SceneObject) -> bool:
        """At rest on the table inside the workspace, clear of the robot (the drop's acceptance test)."""
        ws = self.config.workspace
        pos = self.data.xpos[obj.body_id]
        return (
            ws.contains_xy(pos, margin=0.05)
            and pos[2] >= -0.01
            and not self.touches_robot(obj)
            and self.max_penetration([obj]) <= MAX_REST_PENETRATION
        )

    def _set_down_at_rest(self, obj: SceneObject, rng: np.random.Generator, margin: float) -> None:
        """Place ``obj`` 3 mm above the table in a random stable resting pose and yaw."""
        ws = self.config.workspace
        poses, probs = stable_rest_poses(obj.asset)
        rest = poses[rng.choice(len(probs), p=probs)]
        yaw = np.eye(4)
        yaw[:3, :3] = Rotation.from_euler("z", rng.uniform(0.0, 2.0 * np.pi)).as_matrix()
        pose = yaw @ rest  # object frame -> world, resting face on z = 0
        com = pose[:3, :3] @ obj.asset.center_of_mass + pose[:3, 3]
        xy = [rng.uniform(ws.x[0] + margin, ws.x[1] - margin), rng.uniform(ws.y[0] + margin, ws.y[1] - margin)]
        position = pose[:3, 3] + [xy[0] - com[0], xy[1] - com[1], 0.003]
        self.set_object_pose(obj, position, np.roll(Rotation.from_matrix(pose[:3, :3]).as_quat(), 1))

    def step(self, nstep: int = 1) -> None:
        """Advance the physics ``nstep`` steps (one call into MuJoCo, no Python loop)."""
        mujoco.mj_step(self.model, self.data, nstep=nstep)

    def settle(self, max_time: float | None = None) -> float:
        """Step with the robot holding still until every active object is slower than the threshold."""
        ws = self.config.workspace
        max_time = ws.settle_time if max_time is None else max_time
        steps_per_check = 25
        t0 = self.data.time
        active = self.active_objects()
        while self.data.time - t0 < max_time:
            self.step(steps_per_check)
            if self.data.time - t0 > 0.3 and all(
                self.object_speed(o) < ws.settle_speed and self.object_spin(o) < SETTLE_SPIN for o in active
            ):
                break
        return self.data.time - t0

    # -- queries -------------------------------------------------------------------------
    def max_penetration(self, objects: Sequence[SceneObject] | None = None) -> float:
        """Deepest contact penetration (m) involving a geom of ``objects`` (default: all); 0 if none."""
        objects = self.objects if objects is None else objects
        obj_geoms = set(np.concatenate([o.geom_ids for o in objects]).tolist()) if objects else set()
        depth = 0.0
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if c.geom1 in obj_geoms or c.geom2 in obj_geoms:
                depth = max(depth, -float(c.dist))
        return depth

    def warnings(self) -> dict[str, int]:
        """MuJoCo warnings raised so far (non-zero counts only)."""
        return {mujoco.mjtWarning(i).name: int(w.number) for i, w in enumerate(self.data.warning) if w.number > 0}

    def geom_to_object_index(self) -> np.ndarray:
        """Per geom id: index into ``self.objects`` of the object it belongs to, or -1."""
        lut = np.full(self.model.ngeom, -1, dtype=np.int32)
        for k, obj in enumerate(self.objects):
            lut[self.model.geom_bodyid == obj.body_id] = k
        return lut


def subtree_bodies(model: mujoco.MjModel, root: int) -> set[int]:
    """Ids of ``root`` and every body below it in the kinematic tree."""
    out = set()
    for body in range(model.nbody):
        b = body
        while b > 0:
            if b == root:
                out.add(body)
                break
            b = model.body_parentid[b]
    return out


# ---------------------------------------------------------------------------------------
# Model construction
# ---------------------------------------------------------------------------------------


def build_spec(config: SceneConfig, assets: Sequence[ObjectAsset]) -> mujoco.MjSpec:
    """Robot MJCF plus table, storage box, camera, lights and the objects' free bodies."""
    spec = robot.load_robot_spec()
    for key in list(spec.keys):  # robot keyframes do not cover the objects' free joints
        spec.delete(key)
    spec.modelname = f"fgc_sim_{config.name}"
    robot.apply_physics_options(spec)  # options live on the top-level spec
    apply_physics_config(spec, config.physics)
    spec.stat.extent = 1.0  # fixes the renderer's near/far scaling independently of the objects
    spec.stat.center = [0.2, 0.0, 0.2]
    spec.visual.map.znear = config.camera.znear
    spec.visual.map.zfar = config.camera.zfar
    spec.visual.global_.offwidth = max(640, config.camera.width)
    spec.visual.global_.offheight = max(480, config.camera.height)
    spec.visual.quality.shadowsize = 0  # no shadow maps: software EGL renders 3x faster without them
    _add_table(spec, config)
    _add_box(spec, config)
    _add_camera(spec, config.camera)
    world = spec.worldbody
    world.add_light(name="key_light", pos=[0.3, 0.0, 1.5], dir=[0, 0, -1], diffuse=[0.7, 0.7, 0.7], castshadow=False)
    world.add_light(
        name="fill_light", pos=[-0.5, 0.6, 1.0], dir=[0.5, -0.6, -1], diffuse=[0.3, 0.3, 0.3], castshadow=False
    )
    for k, asset in enumerate(assets):
        _add_object(spec, asset, f"object_{k}", parking=(2.0 + 0.3 * k, 2.0, PARKING_Z))
    return spec


def apply_physics_config(spec: mujoco.MjSpec, physics: PhysicsConfig) -> None:
    """Override the MJCF's pad friction, torsion, grip force and multiccd where ``physics`` sets them."""
    for name in robot.PAD_GEOMS:
        pad = spec.geom(name)
        friction = list(pad.friction)
        if physics.pad_friction is not None:
            friction[0] = physics.pad_friction
        if physics.pad_torsion is not None:
            friction[1] = physics.pad_torsion
        pad.friction = friction
    if physics.grip_force is not None:
        spec.actuator(robot.GRIPPER_ACTUATOR).forcerange = [-physics.grip_force, physics.grip_force]
    if physics.multiccd is not None:
        flag = int(mujoco.mjtDisableBit.mjDSBL_MULTICCD)
        if physics.multiccd:
            spec.option.disableflags &= ~flag
        else:
            spec.option.disableflags |= flag


def _add_table(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    t = config.table
    spec.worldbody.add_geom(
        name="table",
        type=mujoco.mjtGeom.mjGEOM_BOX,
        size=[t.size[0] / 2, t.size[1] / 2, t.thickness / 2],
        pos=[t.center[0], t.center[1], -t.thickness / 2],
        rgba=[0.55, 0.45, 0.35, 1.0],
        friction=list(TABLE_FRICTION),
        solref=list(OBJECT_SOLREF),
        solimp=list(OBJECT_SOLIMP),
        condim=6,
    )
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.1], pos=[0, 0, -0.75], rgba=[0.3, 0.3, 0.32, 1.0]
    )


def _add_box(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    """Open storage box as five thin boxes (a mesh would be convexified into a solid block)."""
    b = config.box
    body = spec.worldbody.add_body(name="storage_box", pos=[b.center[0], b.center[1], 0.0])
    hx, hy, hz, tt = b.inner_size[0] / 2, b.inner_size[1] / 2, b.wall_height / 2, b.wall_thickness / 2
    rgba = [0.2, 0.35, 0.6, 1.0]
    walls = {
        "floor": ([hx + 2 * tt, hy + 2 * tt, tt], [0, 0, tt]),
        "wall_px": ([tt, hy + 2 * tt, hz], [hx + tt, 0, hz]),
        "wall_nx": ([tt, hy + 2 * tt, hz], [-hx - tt, 0, hz]),
        "wall_py": ([hx, tt, hz], [0, hy + tt, hz]),
        "wall_ny": ([hx, tt, hz], [0, -hy - tt, hz]),
    }
    for name, (size, pos) in walls.items():
        body.add_geom(
            name=f"box_{name}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=size,
            pos=pos,
            rgba=rgba,
            solref=list(OBJECT_SOLREF),
            solimp=list(OBJECT_SOLIMP),
        )


def _add_camera(spec: mujoco.MjSpec, cam: CameraConfig) -> None:
    """Fixed camera whose pinhole intrinsics equal ``cam``'s K exactly (focal/principal in pixels)."""
    pose = cam.extrinsics()
    # MuJoCo cameras look down their -z with +y up: OpenCV axes rotated 180 deg about x.
    mj_rot = pose[:3, :3] @ np.diag([1.0, -1.0, -1.0])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, mj_rot.flatten())
    camera = spec.worldbody.add_camera(name=CAMERA_NAME, pos=pose[:3, 3].tolist(), quat=quat.tolist())
    camera.resolution = [cam.width, cam.height]
    camera.focal_pixel = [cam.fx, cam.fy]
    # OpenCV puts pixel centres at integers, OpenGL at half-integers: hence the +0.5.
    camera.principal_pixel = [cam.cx + 0.5 - cam.width / 2, cam.cy + 0.5 - cam.height / 2]
    camera.sensor_size = [cam.width * 1e-5, cam.height * 1e-5]  # any non-zero size switches to intrinsics mode


def _add_object(spec: mujoco.MjSpec, asset: ObjectAsset, name: str, parking: Sequence[float]) -> None:
    """Free body with explicit inertia, convex collision parts (group 3) and a visual mesh (group 2)."""
    body = spec.worldbody.add_body(name=name, pos=list(parking))
    body.add_freejoint(name=f"{name}_free")
    body.explicitinertial = True
    body.mass = asset.mass
    body.ipos = asset.center_of_mass.tolist()
    body.fullinertia = [
        asset.inertia[0, 0],
        asset.inertia[1, 1],
        asset.inertia[2, 2],
        asset.inertia[0, 1],
        asset.inertia[0, 2],
        asset.inertia[1, 2],
    ]
    for j, (verts, faces) in enumerate(zip(asset.parts.vertices, asset.parts.faces)):
        mesh_name = f"{name}_part{j}"
        spec.add_mesh(
            name=mesh_name,
            uservert=np.asarray(verts, float).flatten().tolist(),
            userface=np.asarray(faces, int).flatten().tolist(),
        )
        body.add_geom(
            name=mesh_name,
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=mesh_name,
            group=3,
            friction=list(OBJECT_FRICTION),
            solref=list(OBJECT_SOLREF),
            solimp=list(OBJECT_SOLIMP),
            condim=4,
            density=0.0,
            rgba=[0.9, 0.5, 0.2, 1.0],
        )
    vis = f"{name}_visual"
    spec.add_mesh(
        name=vis,
        uservert=np.asarray(asset.mesh.vertices, float).flatten().tolist(),
        userface=np.asarray(asset.mesh.faces, int).flatten().tolist(),
    )
    color = _object_color(asset)
    body.add_geom(
        name=vis,
        type=mujoco.mjtGeom.mjGEOM_MESH,
        meshname=vis,
        group=2,
        contype=0,
        conaffinity=0,
        density=0.0,
        rgba=color,
    )


def _object_color(asset: ObjectAsset) -> list[float]:
    """A stable colour per object (hash of its key), so images are readable and deterministic."""
    seed = int(asset.key[:8], 16)
    hue = (seed % 360) / 360.0
    import colorsys

    r, g, b = colorsys.hsv_to_rgb(hue, 0.55, 0.9)
    return [r, g, b, 1.0]
