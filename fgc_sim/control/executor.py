"""Executes one grasp row with the whole UR3 arm: Mink IK, joint-space motion, RG2 force close.

Sequence (VGN / graspnet real-robot practice, on position-controlled joints):

1. parse and validate the row (``invalid_grasp``);
2. IK on a robot-only model for pre-grasp (``standoff`` back along the approach), every
   centimetre of the straight approach, and the lift (``unreachable``);
3. move to the pre-grasp in joint space at a fraction of the UR3 speed limits, open the
   RG2 to the grasp width plus a margin, approach in a straight line
   (``collision_before_close`` when the arm or the gripper hits something);
4. close with the RG2's force limit, lift straight up, hold (``empty_close``, ``slipped``);
5. clutter only: carry over the storage box, release (``dropped_in_transit``, ``missed_box``).

MuJoCo decides every outcome; nothing is checked kinematically except IK reachability.

Beyond success the outcome records how the object moved in the grip between the close and
the judgement (``grip_rotation``, ``grip_slip``), and a stricter verdict alongside
(``strict_success``): held, and turned by at most ``grip_rotation_limit``; with
``strict_shake`` the single-object attempt is also shaken after it was judged, and must
survive that too. An executed-pose error (``execute(..., pose_error=)``) moves the grasp in
its own frame before anything is planned, as a real arm and gripper would.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import mujoco
import numpy as np

from fgc_sim.control.contacts import RobotContacts, RobotHit
from fgc_sim.control.ik import solve_ik
from fgc_sim.control.outcome import Outcome, Reason
from fgc_sim.grasp.grasp_row import Grasp, InvalidGraspError, parse_row
from fgc_sim.sim import robot
from fgc_sim.sim.scene import Scene
from fgc_sim.sim.uncertainty import error_vector

#: Arm pose for taking pictures: the arm swung behind its base, out of the camera's view.
OBSERVE_QPOS: tuple[float, ...] = (np.pi, -1.5708, 1.5708, -1.5708, -1.5708, 0.0)
#: Upper bound of the shoulder-to-TCP distance: |a2| + |a3| + d4 + d5 + d6 + the RG2's
#: TCP offset (0.93 m). Targets beyond it skip the IK (cheap rejection of nonsense rows).
MAX_TCP_REACH = 0.24365 + 0.21325 + 0.11235 + 0.08535 + 0.0819 + robot.TCP_OFFSET
#: Where the arm starts every attempt's motion: the TCP 0.25 m above the workspace centre.
READY_QPOS: tuple[float, ...] = robot.HOME_QPOS
#: A motion plan: pre-grasp pose, grasp pose (4x4 TCP poses), q_pre, approach path, lift path (joint waypoints).
MotionPlan = tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray], list[np.ndarray]]


@dataclass(frozen=True)
class ExecutorConfig:
    """Motion parameters; defaults follow the RG2 datasheet and VGN's benchmark."""

    standoff: float = 0.10  # pre-grasp distance back along the approach axis (m)
    approach_speed: float = 0.08  # TCP speed on the straight approach and lift (m/s)
    joint_speed_fraction: float = 0.4  # of the UR3 joint speed limits for free-space moves
    open_margin: float = 0.02  # opening beyond the grasp width before approaching (m)
    close_time: float = 1.0  # longest close (the RG2 needs 0.06-0.21 s per the datasheet)
    lift_height: float = 0.15  # straight-up lift after closing (m)
    success_lift: float = 0.10  # the object must rise at least this much (m)
    hold_time: float = 1.0  # hold after the lift before judging (s)
    shake: bool = False  # strict mode: +-5 cm shakes in x and y at 2 Hz after the hold
    grip_rotation_limit: float = float(np.radians(10.0))  # strict success: most the object may turn in the grip
    strict_shake: bool = False  # strict success (single only): shake after judging success, must still hold
    transport_clearance: float = 0.12  # TCP height above the box rim while carrying (m)
    release_time: float = 0.8
    control_period: int = 10  # physics steps per control tick (20 ms at dt 2 ms)
    waypoint_spacing: float = 0.05  # IK waypoint spacing on straight lines (m); joint-space in between


class _PoseChecker:
    """Robot + table model for rejecting IK solutions in self-collision or touching the table.

    The IK model has no table and Mink's configuration limit knows nothing of link
    collisions; without this check a solution that folds the gripper into the upper arm
    is accepted and the arm stalls on the way.
    """

    def __init__(self) -> None:
        spec = robot.load_robot_spec()
        spec.worldbody.add_geom(
            name="checker_table", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[2.0, 2.0, 0.01], pos=[0.0, 0.0, -0.001]
        )  # 1 mm below the top: resting contact is no collision
        self.model = spec.compile()
        self.data = mujoco.MjData(self.model)

    def collision(self, qpos: np.ndarray) -> str:
        self.data.qpos[:] = qpos
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        for i in range(self.data.ncon):
            c = self.data.contact[i]
            if c.dist < 0:
                return f"{self.model.geom(c.geom1).name or c.geom1} / {self.model.geom(c.geom2).name or c.geom2}"
        return ""


class GraspExecutor:
    """Runs grasp attempts in one ``Scene``. Reuse it across attempts: models are built once."""

    def __init__(self, scene: Scene, config: ExecutorConfig = ExecutorConfig()):
        self.scene = scene
        self.config = config
        self.ik_model = robot.robot_only_model()
        self._checker = _PoseChecker()
        self.contacts = RobotContacts(scene)
        m = scene.model
        self._arm_act = np.array([m.actuator(j).id for j in robot.ARM_JOINTS])
        self._grip_act = m.actuator(robot.GRIPPER_ACTUATOR).id
        self._tcp = m.site(robot.TCP_SITE).id
        self._finger_qadr = np.array([m.joint(j).qposadr[0] for j in robot.FINGER_JOINTS])
        self._finger_dadr = np.array([m.joint(j).dofadr[0] for j in robot.FINGER_JOINTS])
        self._vmax = np.array([robot.JOINT_VELOCITY_LIMITS[j] for j in robot.ARM_JOINTS])
        self._pad_behind_tip = robot.FINGERTIP_OFFSET - robot.TCP_OFFSET
        self._physics_time = 0.0
        self._ik_time = 0.0
        self._steps = 0
        self.frame_callback: Callable[[], None] | None = None  # called every few ticks (video)

    # -- public ----------------------------------------------------------------------------
    def execute(self, row: np.ndarray, clutter: bool = False, pose_error: np.ndarray | None = None) -> Outcome:
        """Attempt ``row`` (world frame) from the current state; the arm ends at ``OBSERVE_QPOS``.

        ``pose_error``: 4x4 rigid error in the grasp's own frame; the arm executes
        ``grasp pose @ pose_error`` instead of the row's pose (recorded in the outcome).
        """
        self._physics_time = self._ik_time = 0.0
        self._steps = 0
        t_start = time.perf_counter()
        try:
            grasp = parse_row(row)
        except InvalidGraspError as exc:
            return self._finish(Outcome(Reason.INVALID_GRASP, detail=str(exc)), t_start)
        if pose_error is not None:
            grasp = replace(
                grasp,
                rotation=grasp.rotation @ pose_error[:3, :3],
                translation=grasp.translation + grasp.rotation @ pose_error[:3, 3],
            )
        self.scene.grip_object(None)
        outcome = self._attempt(grasp, clutter)
        if pose_error is not None:
            outcome.pose_error = error_vector(pose_error)
        self.scene.grip_object(None)
        self.scene.reset_robot(OBSERVE_QPOS)  # the return flight is above everything: not simulated
        return self._finish(outcome, t_start)

    def precheck(self, row: np.ndarray) -> str:
        """The checks ``execute`` makes before moving, without moving: "" if ``row`` passes, else why not.

        Row validity, reach, and IK for the pre-grasp, every approach and lift waypoint, each
        configuration free of self-collision and of the table (the robot-only checker). A
        deployed system runs this to pick the best *feasible* grasp; the physics (collisions
        with objects on the way, the close, the lift) is left to ``execute``.
        """
        try:
            grasp = parse_row(row)
        except InvalidGraspError as exc:
            return str(exc)
        plan = self._motion_plan(grasp)
        return plan.detail if isinstance(plan, Outcome) else ""

    # -- the sequence ----------------------------------------------------------------------
    def _motion_plan(self, grasp: Grasp) -> Outcome | MotionPlan:
        """(pre-grasp pose, grasp pose, q_pre, approach path, lift path), or an ``unreachable`` outcome."""
        cfg = self.config
        tcp_grasp = grasp.tcp_pose(self._pad_behind_tip)
        approach = grasp.approach
        pre = tcp_grasp.copy()
        pre[:3, 3] -= cfg.standoff * approach
        lift = tcp_grasp.copy()
        lift[:3, 3] += np.array([0.0, 0.0, cfg.lift_height])

        shoulder = np.array([0.0, 0.0, 0.1519])
        for name, pose in (("pre-grasp", pre), ("grasp", tcp_grasp)):
            if np.linalg.norm(pose[:3, 3] - shoulder) > MAX_TCP_REACH:
                return Outcome(Reason.UNREACHABLE, detail=f"{name} is beyond the UR3's reach")
        q_ready = np.asarray(READY_QPOS, float)
        q_pre, reason = self._ik(pre, q_ready, "pre-grasp")
        if reason:
            return Outcome(Reason.UNREACHABLE, detail=reason)
        approach_path, reason = self._ik_line(pre, tcp_grasp, q_pre, "approach")
        if reason:
            return Outcome(Reason.UNREACHABLE, detail=reason)
        lift_path, reason = self._ik_line(tcp_grasp, lift, approach_path[-1], "lift")
        if reason:
            return Outcome(Reason.UNREACHABLE, detail=reason)
        return pre, tcp_grasp, q_pre, approach_path, lift_path

    def _attempt(self, grasp: Grasp, clutter: bool) -> Outcome:
        cfg = self.config
        plan = self._motion_plan(grasp)
        if isinstance(plan, Outcome):
            return plan
        pre, tcp_grasp, q_pre, approach_path, lift_path = plan
        q_ready = np.asarray(READY_QPOS, float)
        aimed = self._nearest_object_to(tcp_grasp[:3, 3])  # for the contact record of an abort

        # Free-space moves: the arm starts at the ready pose above the workspace.
        self.scene.reset_robot(q_ready)
        self._set_gripper(min(robot.MAX_WIDTH, grasp.width + cfg.open_margin))
        self._open_fingers_now(min(robot.MAX_WIDTH, grasp.width + cfg.open_margin))
        hit = self._move_joints([q_pre], self._free_durations(q_ready, [q_pre]), guard=True)
        if hit:
            contact = self._contact(hit, aimed, tcp_grasp[:3, 3])
            return Outcome(Reason.COLLISION_BEFORE_CLOSE, detail=f"moving to pre-grasp: {hit}", contact=contact)
        self._dwell(0.1)
        err = float(np.linalg.norm(self.scene.data.site_xpos[self._tcp] - pre[:3, 3]))
        if err > 0.01:
            return Outcome(
                Reason.COLLISION_BEFORE_CLOSE, detail=f"arm stopped {err * 1000:.0f} mm short of the pre-grasp"
            )
        hit = self._move_joints(approach_path, self._line_durations(approach_path), guard=True)
        if hit:
            contact = self._contact(hit, aimed, tcp_grasp[:3, 3])
            return Outcome(Reason.COLLISION_BEFORE_CLOSE, detail=f"approaching: {hit}", contact=contact)
        self._dwell(0.1)
        err = float(np.linalg.norm(self.scene.data.site_xpos[self._tcp] - tcp_grasp[:3, 3]))
        if err > 0.01:
            return Outcome(Reason.COLLISION_BEFORE_CLOSE, detail=f"blocked {err * 1000:.0f} mm short of the grasp")

        self.scene.grip_object(self._nearest_object())  # pad-object friction of what the pads close on
        self._close()
        held = self.contacts.held_objects()
        if not held:
            left, right = self.contacts.pad_objects()
            return Outcome(Reason.EMPTY_CLOSE, detail=f"pads touch left={sorted(left)} right={sorted(right)}")
        target = self._pick_held(held)
        self.scene.grip_object(target)
        z0 = self._object_z(target)
        in_grip = self._object_in_tcp(target)
        self._move_joints(lift_path, self._line_durations(lift_path), guard=False)
        self._dwell(cfg.hold_time)
        if cfg.shake:
            self._shake(lift_path[-1])
        rise = self._object_z(target) - z0
        obj = self.scene.objects[target]
        base = Outcome(Reason.SUCCESS, target, obj.asset.object_id, lift_height=rise)
        base.grip_rotation, base.grip_slip = self._grip_motion(target, in_grip)
        if target not in self.contacts.held_objects() or rise < cfg.success_lift:
            still = "still" if target in self.contacts.held_objects() else "no longer"
            base.reason, base.detail = (
                Reason.SLIPPED,
                f"object rose {rise * 100:.1f} cm and is {still} held by both pads",
            )
            base.strict_success = False
            return base
        base.strict_success = base.grip_rotation <= cfg.grip_rotation_limit
        if cfg.strict_shake and not clutter and not cfg.shake:
            self._shake(lift_path[-1])
            base.grip_rotation, base.grip_slip = self._grip_motion(target, in_grip)
            base.strict_success = bool(
                target in self.contacts.held_objects() and base.grip_rotation <= cfg.grip_rotation_limit
            )
        if not clutter:
            return base
        return self._transport(target, lift_path[-1], base)

    def _transport(self, target: int, q_lift: np.ndarray, outcome: Outcome) -> Outcome:
        cfg, box = self.config, self.scene.config.box
        above = np.eye(4)
        above[:3, :3] = self.scene.data.site_xmat[self._tcp].reshape(3, 3)
        above[:3, 3] = [box.center[0], box.center[1], box.wall_height + cfg.transport_clearance]
        q_box, reason = self.box_ik(above, q_lift, self.scene.data.site_xpos[self._tcp][:2])
        if reason:  # the box pose is fixed; a wrist orientation that cannot reach it is a miss
            outcome.reason, outcome.detail = Reason.MISSED_BOX, reason
            return outcome
        self._move_joints([q_box], self._free_durations(q_lift, [q_box]), guard=False)
        if target not in self.contacts.held_objects():
            outcome.reason, outcome.detail = Reason.DROPPED_IN_TRANSIT, "lost between lift and box"
            return outcome
        self._set_gripper(robot.MAX_WIDTH)
        self._dwell(cfg.release_time)
        pos = self.scene.data.xipos[self.scene.objects[target].body_id]
        if not box.contains(pos):
            outcome.reason, outcome.detail = Reason.MISSED_BOX, f"released at {np.round(pos, 3).tolist()}"
        return outcome

    def box_ik(self, above: np.ndarray, q_lift: np.ndarray, lift_xy: np.ndarray) -> tuple[np.ndarray, str]:
        """Joint angles for the carry pose ``above`` the storage box, from the lifted configuration
        ``q_lift`` whose TCP stands at ``lift_xy`` (world x, y): (q, "") or (best effort, why not).

        Seeded first from ``q_lift`` (the nearby branch), then, if that fails, from ``q_lift``
        with the base joint turned by the angle between the lifted TCP and the box about the
        base axis. The differential IK alone stalls about 5 cm short on that long swing for
        grasps near the base on the far side of the box (7-10 % of clutter rounds ended
        "no IK for storage box" before 2026-12-23, docs/experiments/reach-radius.md); the
        turned seed is the same arm pose swung towards the box, which a planner would try.
        """
        q_box, reason = self._ik(above, q_lift, "storage box")
        if not reason:
            return q_box, reason
        turned = np.array(q_lift, dtype=float)
        turned[0] += np.arctan2(above[1, 3], above[0, 3]) - np.arctan2(lift_xy[1], lift_xy[0])  # shoulder pan
        q_turned, reason_turned = self._ik(above, turned, "storage box")
        return (q_turned, "") if not reason_turned else (q_box, reason)

    # -- IK ----------------------------------------------------------------------------------
    def _ik(self, pose: np.ndarray, seed: np.ndarray, what: str) -> tuple[np.ndarray, str]:
        t0 = time.perf_counter()
        res = solve_ik(self.ik_model, pose, seed)
        q = res.q[[self.ik_model.joint(j).qposadr[0] for j in robot.ARM_JOINTS]]
        hit = self._checker.collision(res.q) if res.converged else ""
        self._ik_time += time.perf_counter() - t0
        if not res.converged:
            return q, f"no IK for {what} (error {res.pos_err * 1000:.1f} mm, {np.degrees(res.rot_err):.1f} deg)"
        if hit:
            return q, f"IK for {what} puts the robot in collision: {hit}"
        return q, ""

    def _ik_line(
        self, start: np.ndarray, end: np.ndarray, q_start: np.ndarray, what: str
    ) -> tuple[list[np.ndarray], str]:
        length = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
        n = max(2, int(np.ceil(length / self.config.waypoint_spacing)))
        path: list[np.ndarray] = []
        q = q_start
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            pose = end.copy()
            pose[:3, 3] = start[:3, 3] + s * (end[:3, 3] - start[:3, 3])
            q, reason = self._ik(pose, q, what)
            if reason:
                return path, reason
            if path and np.abs(q - path[-1]).max() > 0.5:  # a wrist flip mid-line is not a straight line
                return path, f"IK branch jump on the {what} line"
            path.append(q)
        return path, ""

    # -- motion ------------------------------------------------------------------------------
    def _free_durations(self, q_from: np.ndarray, targets: Sequence[np.ndarray]) -> list[float]:
        out, prev = [], q_from
        for q in targets:
            # smooth-step peaks at 1.5x the mean speed: keep the peak under the fraction
            out.append(
                max(0.3, 1.5 * float(np.max(np.abs(q - prev) / (self._vmax * self.config.joint_speed_fraction))))
            )
            prev = q
        return out

    def _line_durations(self, path: Sequence[np.ndarray]) -> list[float]:
        dt = self.config.waypoint_spacing / self.config.approach_speed
        return [dt] * len(path)

    def _current_arm_ctrl(self) -> np.ndarray:
        return self.scene.data.ctrl[self._arm_act].copy()

    def _move_joints(self, targets: Sequence[np.ndarray], durations: Sequence[float], guard: bool) -> RobotHit | None:
        """Track joint targets with smooth-step interpolation (single moves) or linear segments (lines)."""
        period = self.config.control_period
        dt_tick = period * self.scene.model.opt.timestep
        q_prev = self._current_arm_ctrl()
        smooth = len(targets) == 1
        for q_next, duration in zip(targets, durations):
            ticks = max(1, int(np.ceil(duration / dt_tick)))
            for k in range(1, ticks + 1):
                s = k / ticks
                if smooth:
                    s = s * s * (3.0 - 2.0 * s)
                self.scene.data.ctrl[self._arm_act] = q_prev + s * (q_next - q_prev)
                self._step(period)
                if guard:
                    hit = self.contacts.robot_collision(allow_finger_object_contact=True)
                    if hit:
                        return hit
            q_prev = np.asarray(q_next, float)
        return None

    def _dwell(self, seconds: float) -> None:
        period = self.config.control_period
        ticks = int(np.ceil(seconds / (period * self.scene.model.opt.timestep)))
        for _ in range(ticks):
            self._step(period)

    def _set_gripper(self, width: float) -> None:
        self.scene.data.ctrl[self._grip_act] = float(np.clip(width, 0.0, robot.MAX_WIDTH))

    def _open_fingers_now(self, width: float) -> None:
        """The RG2 opens while the arm is in free space above the scene: skip simulating it."""
        self.scene.data.qpos[self._finger_qadr] = width / 2
        self.scene.data.qvel[self._finger_dadr] = 0.0
        mujoco.mj_forward(self.scene.model, self.scene.data)

    def _close(self) -> None:
        """Command full closure; the actuator's force limit sets the grip force. Stop when the fingers rest."""
        self._set_gripper(0.0)
        period = self.config.control_period
        dt_tick = period * self.scene.model.opt.timestep
        t = 0.0
        while t < self.config.close_time:
            self._step(period)
            t += dt_tick
            if t > 0.2 and np.abs(self.scene.data.qvel[self._finger_dadr]).max() < 1e-3:
                break
        self._dwell(0.1)

    def _shake(self, q_center: np.ndarray) -> None:
        """+-5 cm at 2 Hz along world x then y, streamed through IK, like ACRONYM's shake."""
        center = np.eye(4)
        center[:3, :3] = self.scene.data.site_xmat[self._tcp].reshape(3, 3)
        center[:3, 3] = self.scene.data.site_xpos[self._tcp]
        period = self.config.control_period
        dt_tick = period * self.scene.model.opt.timestep
        q = q_center
        for axis in (0, 1):
            for k in range(int(1.0 / dt_tick)):
                pose = center.copy()
                pose[axis, 3] += 0.05 * np.sin(2 * np.pi * 2.0 * k * dt_tick)
                q, _ = self._ik(pose, q, "shake")
                self.scene.data.ctrl[self._arm_act] = q
                self._step(period)

    def _step(self, n: int) -> None:
        t0 = time.perf_counter()
        self.scene.step(n)
        self._physics_time += time.perf_counter() - t0
        self._steps += n
        if self.frame_callback is not None and (self._steps // n) % 3 == 0:
            self.frame_callback()

    # -- helpers -----------------------------------------------------------------------------
    def _nearest_of(self, indices: Iterable[int], point: np.ndarray) -> int:
        """Of the objects ``indices``, the one whose centre of mass is nearest ``point`` (world)."""
        d, objects = self.scene.data, self.scene.objects
        return min(indices, key=lambda k: float(np.linalg.norm(d.xipos[objects[k].body_id] - point)))

    def _nearest_object_to(self, point: np.ndarray) -> int | None:
        """Index of the active object whose centre of mass is nearest ``point`` (world; None if none)."""
        active = [self.scene.objects.index(o) for o in self.scene.active_objects()]
        return self._nearest_of(active, np.asarray(point, float)) if active else None

    def _contact(self, hit: RobotHit, aimed: int | None, grasp_centre: np.ndarray) -> dict[str, Any]:
        """``Outcome.contact`` of an aborting contact: where on the gripper, on what, and the aimed object."""
        d = self.scene.data
        rot, pos = d.site_xmat[self._tcp].reshape(3, 3), d.site_xpos[self._tcp]
        objects = self.scene.objects
        return {
            "robot_geom": hit.robot_geom,
            "other_geom": hit.other_geom,
            "point_tcp": [round(float(v), 5) for v in rot.T @ (hit.point - pos)],
            "force": round(hit.force, 3),
            "tcp_to_grasp": round(float(np.linalg.norm(np.asarray(grasp_centre, float) - pos)), 5),  # m still to go
            "object_id": objects[hit.object_index].asset.object_id if hit.object_index >= 0 else None,
            "aimed_object_id": objects[aimed].asset.object_id if aimed is not None else None,
        }

    def _nearest_object(self) -> int | None:
        """Index of the active object whose centre of mass is nearest the TCP (None if none)."""
        return self._nearest_object_to(self.scene.data.site_xpos[self._tcp])

    def _object_in_tcp(self, index: int) -> np.ndarray:
        """4x4 pose of object ``index`` in the TCP frame."""
        d, body = self.scene.data, self.scene.objects[index].body_id
        tcp = np.eye(4)
        tcp[:3, :3] = d.site_xmat[self._tcp].reshape(3, 3)
        tcp[:3, 3] = d.site_xpos[self._tcp]
        obj = np.eye(4)
        obj[:3, :3] = d.xmat[body].reshape(3, 3)
        obj[:3, 3] = d.xipos[body]  # centre of mass: the slip that matters
        return np.linalg.inv(tcp) @ obj

    def _grip_motion(self, index: int, start: np.ndarray) -> tuple[float, float]:
        """(rotation angle in rad, displacement in m) of the object in the grip since ``start``."""
        now = self._object_in_tcp(index)
        rel = start[:3, :3].T @ now[:3, :3]
        angle = float(np.arccos(np.clip((np.trace(rel) - 1.0) / 2.0, -1.0, 1.0)))
        return angle, float(np.linalg.norm(now[:3, 3] - start[:3, 3]))

    def _pick_held(self, held: set[int]) -> int:
        """If both pads squeeze several objects, the one nearest the TCP is 'the' grasped one."""
        return self._nearest_of(held, self.scene.data.site_xpos[self._tcp])

    def _object_z(self, index: int) -> float:
        return float(self.scene.data.xipos[self.scene.objects[index].body_id][2])

    def _finish(self, outcome: Outcome, t_start: float) -> Outcome:
        outcome.physics_steps = self._steps
        outcome.timings = {"physics": self._physics_time, "ik": self._ik_time, "execute": time.perf_counter() - t_start}
        if outcome.object_index is not None and outcome.object_id is None:
            outcome.object_id = self.scene.objects[outcome.object_index].asset.object_id
        return outcome
