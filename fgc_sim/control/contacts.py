"""Who touches whom: robot contact monitoring and the both-pads grasp predicate."""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from fgc_sim.sim import robot
from fgc_sim.sim.scene import Scene, subtree_bodies


@dataclass(frozen=True)
class RobotHit:
    """The contact that aborted a guarded motion: the sentence for the records, and where it was.

    Why more than the sentence: the networks' clutter failures are mostly pushes on the way down
    (docs/experiments/occlusion-shadow.md), and whether a push is of the grasped object's far
    side or of a neighbour, and with which part of the gripper, is read from the contact point.
    """

    description: str
    robot_geom: str
    other_geom: str
    object_index: int  # index into the scene's objects; -1 for the table, the box or an arm contact's other geom
    point: np.ndarray  # world-frame contact position (3,)
    force: float  # normal force (N); 0.0 where the abort does not depend on it (arm links)

    def __str__(self) -> str:
        return self.description


@dataclass
class RobotContacts:
    """Geom sets of the robot in one compiled scene, and queries over ``data.contact``."""

    scene: Scene

    def __post_init__(self) -> None:
        m = self.scene.model
        robot_bodies = subtree_bodies(m, m.body(robot.BASE_BODY).id)
        gripper_bodies = set().union(*(subtree_bodies(m, m.body(b).id) for b in robot.GRIPPER_BODIES))
        body_of = m.geom_bodyid
        collides = (m.geom_contype > 0) | (m.geom_conaffinity > 0)
        self.robot_geoms = {g for g in range(m.ngeom) if collides[g] and body_of[g] in robot_bodies}
        self.gripper_geoms = {g for g in self.robot_geoms if body_of[g] in gripper_bodies}
        self.arm_geoms = self.robot_geoms - self.gripper_geoms
        self.pad_geoms = tuple(m.geom(name).id for name in robot.PAD_GEOMS)
        self.geom_object = self.scene.geom_to_object_index()
        self._force = np.zeros(6)

    def _normal_force(self, i: int) -> float:
        mujoco.mj_contactForce(self.scene.model, self.scene.data, i, self._force)
        return abs(float(self._force[0]))

    def robot_collision(
        self, allow_finger_object_contact: bool, table_force: float = 1.0, object_force: float = 15.0
    ) -> RobotHit | None:
        """The robot contact that aborts an approach (``str()`` describes it), or ``None``.

        Aborts on: any arm-link contact; the gripper pressing the table or the storage box
        harder than ``table_force``; the gripper pushing an object harder than
        ``object_force`` (fingers brushing an object on the way in are allowed, as in
        VGN's benchmark, when ``allow_finger_object_contact``).
        """
        d = self.scene.data
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            if g1 in self.robot_geoms and g2 in self.robot_geoms:
                continue
            mine, other = (g1, g2) if g1 in self.robot_geoms else (g2, g1)
            if mine not in self.robot_geoms:
                continue
            other_name = self.scene.model.geom(other).name or f"geom {other}"
            mine_name = self.scene.model.geom(mine).name or f"geom {mine}"
            where = (mine_name, other_name, int(self.geom_object[other]), np.array(c.pos, dtype=float))
            if mine in self.arm_geoms:
                return RobotHit(f"arm link {mine_name} touched {other_name}", *where, 0.0)
            force = self._normal_force(i)
            if self.geom_object[other] < 0:
                if force > table_force:
                    return RobotHit(f"gripper pressed {other_name} with {force:.1f} N", *where, force)
            elif not allow_finger_object_contact or force > object_force:
                return RobotHit(f"gripper pushed {other_name} with {force:.1f} N", *where, force)
        return None

    def pad_objects(self) -> tuple[set[int], set[int]]:
        """Object indices touched by the left pad and by the right pad."""
        d = self.scene.data
        left: set[int] = set()
        right: set[int] = set()
        for i in range(d.ncon):
            c = d.contact[i]
            for pad, bucket in zip(self.pad_geoms, (left, right)):
                if c.geom1 == pad or c.geom2 == pad:
                    other = c.geom2 if c.geom1 == pad else c.geom1
                    k = int(self.geom_object[other])
                    if k >= 0:
                        bucket.add(k)
        return left, right

    def held_objects(self) -> set[int]:
        """Objects squeezed between both pads (robosuite's bilateral-pad predicate)."""
        left, right = self.pad_objects()
        return left & right
