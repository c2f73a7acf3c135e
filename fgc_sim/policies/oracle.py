"""``oracle``: antipodal grasps on the TRUE object meshes, checked against the simulated RG2.

Privileged: ``reset(env)`` hands over the environment, and ``plan`` reads the remaining
objects' meshes and their current world poses from ``env.scene.data`` (objects move
between clutter rounds); the observation is not used.

Per plan:

1. sample points on every remaining object's surface; cast a ray from each into its
   object along the inward normal; the exit point closes an antipodal pair, kept when
   both normals lie in a friction cone around the line (``fcm.friction_angles``);
2. closing axis = the pair's line; approach = the most downward direction perpendicular
   to it, tilted about the closing axis by a few angles; contact line held at a few
   distances behind the fingertips (the row's ``depth``);
3. each candidate is checked like the executor will run it: fingertips and housing above
   the table; closing lines cast across the whole finger area (pad and plate) against all
   objects (``contacts.cast_closing_lines``) to get the width, to see that the pads, not
   the recessed finger plates, touch first, that no finger starts inside anything and that
   only the target lies between the fingers; the approach volume of fingers and housing
   free of any object's surface points; force closure at the pad contacts;
4. score: low friction needed, top-down approach, contact line through the centre of mass,
   flat pad contact, room to open; the best are then run through the executor's own IK
   sequence (pre-grasp from the ready pose, approach and lift lines at its waypoint
   spacing and branch-jump rule), each configuration also checked for self-collision and
   arm links near the table on the robot-only model; the first ``ik_need`` reachable ones
   lead, unreachable ones drop behind every other row;
5. verification: the best ``verify_top`` distinct rows (centres 5 mm or approaches 15 degrees
   apart) are tried, one after the other, by the environment's own executor on a copy of
   the physics state (restored after each trial). The executed pose will carry an error
   that even an oracle cannot know in advance (``[uncertainty]`` pose error): a row that
   succeeds at its nominal pose is tried again under ``robust_trials`` errors drawn from
   the environment's own error model (the policy's generator, not the attempt's draw).
   The first row that succeeds in every trial leads the plan; when none does, the one with
   the most successful trials does. While no row has succeeded at all, up to ``verify_max``
   rows are tried; a row the executor's pre-check finds unreachable at its nominal pose is
   skipped without a trial. MuJoCo is deterministic, so without a pose error a
   verified grasp succeeds when executed. Without an environment (``reset()`` not given
   one) or with ``verify_top=0`` the plan is the scored one.

Two passes. The first keeps margins everywhere (walls of 4 mm and more between the pads,
contacts 4-21 mm behind the fingertips, fingers 4 mm above the table, objects at most 100 mm
across the closing line). Only if it finds no reachable grasp, a relaxed second pass tries
what a tight grasp still holds: thin walls and rims down to 0.8 mm (cups, plates, shell
scans), contacts 2.5 mm behind the tips with the tips 1.5 mm above the table (flat tools),
spans up to 102 mm, contacts that need up to the pads' nominal friction (0.6 instead of 0.4),
and grasp points spread over the whole surface by area. The second pass
also runs when none of the first pass's grasps survives verification. Where neither
pass has a grasp, ``no_grasp_reason`` says which check stopped every candidate, and the
protocol runner records it as the attempt's ``detail``. So the oracle is a ceiling for
what a 0-110 mm parallel gripper can hold from an object's resting pose.

Surface samples are cached per asset; meshes are posed at every plan.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import mujoco
import numpy as np
import trimesh

from fgc_sim.control.executor import READY_QPOS, ExecutorConfig
from fgc_sim.control.ik import solve_ik
from fgc_sim.grasp.contacts import cast_closing_lines
from fgc_sim.grasp.fcm import friction_angles
from fgc_sim.grasp.grasp_row import DEFAULT_HEIGHT, make_rows
from fgc_sim.grasp.sampling import sample_surface_even
from fgc_sim.policies.base import BasePolicy, empty_plan, finalize_rows
from fgc_sim.policies.gripper_check import RG2, frames, lowest_z, points_in_gripper, tilt_about
from fgc_sim.sim import robot
from fgc_sim.sim.uncertainty import rigid_error

_HIT, _BLOCKED = 1, 2


def _near(a: np.ndarray, b: np.ndarray, distance: float = 0.005, angle_deg: float = 15.0) -> bool:
    """Two grasp rows with centres within ``distance`` and approach axes within ``angle_deg``."""
    ra, rb = a[4:13].reshape(3, 3), b[4:13].reshape(3, 3)
    close = np.linalg.norm(a[13:16] - b[13:16]) < distance
    return bool(close and float(ra[:, 0] @ rb[:, 0]) > np.cos(np.radians(angle_deg)))


@dataclass(frozen=True)
class _Pass:
    """Margins of one planning pass."""

    min_thickness: float  # thinnest wall between the pads (m)
    contact_depths: tuple[float, ...]  # contact line distances behind the fingertips (m)
    table_clearance: float  # fingers and housing at least this far above the table (m)
    side_margin: float  # object span at most the stroke less twice this (m)
    dense_sampling: bool = False  # grasp points by surface area (up to max_samples_per_object)
    mu_floor: float = 0.0  # friction the pass accepts at least, whatever the policy's mu_max


#: The second pass: 0.8 mm walls, contacts 2.5 mm behind the tips with the tips 1.5 mm above
#: the table, objects up to the stroke less 8 mm (the first pass: less 10 mm), and contacts
#: that need up to the pads' nominal friction (0.6, envs/world.toml; attempts draw 0.45-0.75):
#: scanned flat tools touch the pads on edges whose normals lean, and the physics
#: verification, not the friction estimate, decides which of those hold.
RELAXED = _Pass(0.0008, (0.0025, 0.004, 0.009, 0.015), 0.0015, 0.004, dense_sampling=True, mu_floor=0.6)
#: Approaches must point at least this much downwards (-z component).
MIN_DOWN = 0.25
#: Arm links (elbow, forearm, wrist) must stay this high above the table at pre-grasp and grasp.
ARM_TABLE_CLEARANCE = 0.015


@dataclass
class _ObjectCache:
    points: np.ndarray  # (M, 3) object-frame surface sample for grasp points
    normals: np.ndarray
    dense: np.ndarray  # (K, 3) object-frame sample for collision tests


class OraclePolicy(BasePolicy):
    """Ground-truth antipodal grasps; see the module docstring."""

    name = "oracle"
    #: Reads the true meshes and poses from the environment handed to ``reset``.
    requires_privileged = True

    def __init__(
        self,
        seed: int = 0,
        max_grasps: int = 50,
        samples_per_object: int = 300,
        sample_spacing: float = 0.01,
        max_samples_per_object: int = 1500,
        mu_max: float = 0.4,
        tilts_deg: tuple[float, ...] = (0.0, 20.0, -20.0, 40.0, -40.0),
        contact_depths: tuple[float, ...] = (0.004, 0.009, 0.015, 0.021),
        table_clearance: float = 0.004,
        min_thickness: float = 0.004,
        relaxed: bool = True,
        max_checked: int = 2500,
        check_ik: bool = True,
        ik_top: int = 20,
        ik_need: int = 3,
        verify_top: int = 6,
        robust_trials: int = 3,
        verify_max: int = 16,
    ):
        super().__init__(seed)
        self.max_grasps = max_grasps
        self.samples_per_object = samples_per_object
        self.sample_spacing = sample_spacing
        self.max_samples_per_object = max_samples_per_object
        # Pass 1 keeps a margin everywhere; pass 2 (``relaxed``), tried when pass 1 has no reachable
        # grasp, is for what only a tight grasp holds: thin walls and rims, flat tools, near-stroke widths.
        self.passes = [_Pass(min_thickness, tuple(contact_depths), table_clearance, 0.005)]
        if relaxed:
            self.passes.append(RELAXED)
        self._p = self.passes[0]
        self.mu_max = mu_max
        self.tilts = np.radians(np.asarray(tilts_deg, dtype=np.float64))
        self.max_checked = max_checked
        self.check_ik = check_ik
        self.ik_top = ik_top
        self.ik_need = ik_need
        self.verify_top = verify_top
        self.robust_trials = robust_trials
        self.verify_max = max(verify_max, verify_top)
        self.env: Any = None
        self._cache: dict[str, _ObjectCache] = {}
        self._ik_model: mujoco.MjModel | None = None
        self.stats: dict[str, Any] = {}  # counts, and the verification trials (a list)
        #: Why the last ``plan`` proposed nothing ("" when it proposed grasps); the runner records it.
        self.no_grasp_reason = ""

    @property
    def _mu_max(self) -> float:
        """The friction coefficient the current pass accepts."""
        return max(self.mu_max, self._p.mu_floor)

    def reset(self, env: Any = None, seed: int | None = None) -> None:
        super().reset(env, seed)
        if env is not None:
            self.env = getattr(env, "unwrapped", env)

    # -- ground truth ------------------------------------------------------------------------
    def _object_cache(self, asset) -> _ObjectCache:
        key = asset.key
        if key not in self._cache:
            grasp = sample_surface_even(asset.mesh, 0.005, seed=0)
            # Collisions: the surface and the convex parts MuJoCo actually collides with
            # (they stand up to ~3 mm proud of the surface).
            dense = [sample_surface_even(asset.mesh, 0.004, seed=1).points]
            parts = getattr(asset, "parts", None)
            if parts is not None and len(parts):
                # concatenate() is typed as returning a Geometry; given meshes it returns a Trimesh.
                part_mesh = cast(trimesh.Trimesh, trimesh.util.concatenate(parts.meshes()))
                dense.append(sample_surface_even(part_mesh, 0.004, seed=2).points)
            self._cache[key] = _ObjectCache(grasp.points, grasp.normals, np.concatenate(dense))
        return self._cache[key]

    def _world(self):
        if self.env is None:
            raise RuntimeError("OraclePolicy needs reset(env) before plan(): it reads the true scene")
        scene = self.env.scene
        objs = list(self.env.remaining_objects())
        meshes, dense, owners, info = [], [], [], []
        for k, obj in enumerate(objs):
            pose = obj.pose(scene.data)
            cache = self._object_cache(obj.asset)
            mesh = obj.asset.mesh.copy()
            mesh.apply_transform(pose)
            meshes.append(mesh)
            dense.append(cache.dense @ pose[:3, :3].T + pose[:3, 3])
            owners.append(np.full(len(mesh.faces), k))
            com = pose[:3, :3] @ obj.asset.center_of_mass + pose[:3, 3]
            info.append((obj, pose, cache, com))
        return objs, meshes, dense, owners, info

    # -- planning --------------------------------------------------------------------------
    def plan(self, observation: dict[str, np.ndarray] | None = None) -> np.ndarray:
        world = self._world()
        self.no_grasp_reason = ""
        if not world[0]:
            return self._nothing("no object left in the workspace")
        best = empty_plan()
        reasons: list[str] = []
        trials: list[str] = []
        for k, p in enumerate(self.passes):
            self._p, self._reachable_found = p, 0
            rows = self._plan_pass(*world)
            if len(rows) and (self._reachable_found or not self.check_ik):
                rows, verified = self._verify(rows, trials)
                if verified:
                    self.stats.update({"pass": k + 1, "trials": trials})
                    self.no_grasp_reason = ""  # an earlier pass's reason no longer holds
                    return rows
            if len(rows) and not len(best):
                best = rows  # grasps, none verified: kept unless a later pass does better
            reasons.append(self.no_grasp_reason or "no reachable grasp")
        self.stats["trials"] = trials
        self.no_grasp_reason = "" if len(best) else "; relaxed: ".join(reasons)
        return best

    # -- verification on a copy of the scene ------------------------------------------------
    def _verify(self, rows: np.ndarray, trials: list[str]) -> tuple[np.ndarray, bool]:
        """Run the best ``verify_top`` rows through the environment's own executor on a copy
        of the physics state, at the nominal pose and then under sampled pose errors (module
        docstring, step 5); the most robust row goes first. The state is restored after each
        trial, so the attempt that follows starts exactly where the trials did. True when a
        row succeeded at least at its nominal pose."""
        world = getattr(self.env, "world", None)
        if not self.verify_top or world is None:
            return rows, True
        from fgc_sim.envs.grasp_env import SingleObjectEnv

        scene, executor = world.scene, world.executor
        saved = mujoco.MjData(scene.model)
        mujoco.mj_copyData(saved, scene.model, scene.data)
        callback, executor.frame_callback = executor.frame_callback, None  # no video of the trials
        clutter = not isinstance(self.env, SingleObjectEnv)
        errors = self._trial_pose_errors()
        tried: list[np.ndarray] = []
        best, best_count = -1, 0
        try:
            for i in range(len(rows)):
                # verify_top rows; up to verify_max while none has succeeded even at its nominal pose
                if len(tried) >= (self.verify_top if best >= 0 else self.verify_max):
                    break
                if any(_near(rows[i], r) for r in tried):  # a near-copy of a grasp that failed
                    continue
                if executor.precheck(rows[i]):  # unreachable at its nominal pose: no physics trial
                    trials.append("unreachable (pre-check)")
                    continue
                tried.append(rows[i])
                count = 0
                for error in errors:  # stop at the first failed trial
                    outcome = executor.execute(rows[i], clutter=clutter, pose_error=error)
                    mujoco.mj_copyData(scene.data, scene.model, saved)
                    trials.append(outcome.reason.value)
                    if not outcome.success:
                        break
                    count += 1
                if count > best_count:
                    best, best_count = i, count
                if count == len(errors):
                    break
        finally:
            mujoco.mj_copyData(scene.data, scene.model, saved)
            executor.frame_callback = callback
        if best < 0:
            return rows, False
        order = [best] + [j for j in range(len(rows)) if j != best]
        return rows[order], True

    def _trial_pose_errors(self) -> list[np.ndarray | None]:
        """The poses a row is tried at: nominal, then ``robust_trials`` draws of the
        environment's executed-pose error (none when its ``[uncertainty]`` has no pose error)."""
        errors: list[np.ndarray | None] = [None]
        cfg = getattr(getattr(self.env, "config", None), "uncertainty", None)
        sigma_t = float(getattr(cfg, "pose_translation", 0.0) or 0.0)
        sigma_r = float(getattr(cfg, "pose_rotation", 0.0) or 0.0)
        if sigma_t > 0 or sigma_r > 0:
            errors += [rigid_error(self.rng, sigma_t, sigma_r) for _ in range(self.robust_trials)]
        return errors

    def _plan_pass(self, objs, meshes, dense, owners, info) -> np.ndarray:
        """One planning pass with the margins of ``self._p``; see the module docstring."""
        scene_mesh = meshes[0] if len(meshes) == 1 else cast(trimesh.Trimesh, trimesh.util.concatenate(meshes))
        face_owner = np.concatenate(owners)
        all_dense = np.concatenate(dense)

        per_object = (self._candidates(k, meshes[k], *info[k][1:]) for k in range(len(objs)))
        cands = [c for c in per_object if c is not None]
        if not cands:
            return self._nothing(
                f"no antipodal contact pair (friction coefficient <= {self._mu_max}) narrower than the "
                f"{RG2.max_width * 1000:.0f} mm stroke on a horizontal-enough closing line"
            )
        c = {key: np.concatenate([d[key] for d in cands]) for key in cands[0]}
        # Cheap checks first: table clearance of fingers and housing.
        rot = frames(c["approach"], c["closing"])
        keep = lowest_z(rot, c["centre"], np.zeros(len(rot)), c["depth"]) > self._p.table_clearance
        keep &= c["approach"][:, 2] <= -MIN_DOWN
        idx = np.flatnonzero(keep)
        self.stats = {"candidates": len(rot), "above_table": len(idx)}
        if len(idx) > self.max_checked:  # best prior first
            idx = idx[np.argsort(-c["prior"][idx], kind="stable")[: self.max_checked]]
        if len(idx) == 0:
            return self._nothing(
                f"all {len(rot)} candidate grasps would put a finger or the housing within "
                f"{self._p.table_clearance * 1000:.1f} mm of the table (object too flat at its graspable parts)"
            )
        res = self._evaluate(scene_mesh, face_owner, c["target"][idx], rot[idx], c["centre"][idx], c["depth"][idx])
        ok = res["ok"]
        self.stats.update({k: int(v.sum()) for k, v in res.items() if k.startswith("n_")})
        self.stats["contacts_ok"] = int(ok.sum())
        idx, rot = idx[ok], rot[idx][ok]
        res = {k: v[ok] for k, v in res.items()}
        if len(idx) == 0:
            counts = ", ".join(f"{k[2:]} {v}" for k, v in self.stats.items() if k.startswith("n_") and v)
            return self._nothing(
                f"no candidate passed the closing-line check ({counts} of {self.stats['above_table']})"
            )
        # Centre midway between where the two fingers stop; its own table test with the real opening.
        width, depth = res["width"], c["depth"][idx]
        centre = c["centre"][idx] + res["shift"][:, None] * rot[:, :, 1]
        coms = np.stack([info[k][3] for k in c["target"][idx]])
        score = self._score(rot, res, coms)
        score[lowest_z(rot, centre, width, depth) <= self._p.table_clearance] = -np.inf
        order = np.argsort(-score, kind="stable")
        order = order[np.isfinite(score[order])]
        # The approach volume against every object's surface, best first, until enough are free.
        free = np.zeros(len(order), dtype=bool)
        for start in range(0, len(order), 64):
            sl = order[start : start + 64]
            free[start : start + 64] = ~points_in_gripper(
                all_dense, rot[sl], centre[sl], width[sl], depth[sl], swept=True, safety=0.002, tip_safety=0.005
            )
            if free.sum() >= self.max_grasps:
                break
        order = order[free]
        self.stats["collision_free"] = len(order)
        if len(order) == 0:
            return self._nothing(
                f"every one of {len(free)} checked grasps has the fingers' or housing's approach through an object "
                "or within reach of the table"
            )
        idx, rot, centre = idx[order], rot[order], centre[order]
        width, depth, score = width[order], depth[order], score[order]
        if self.check_ik:
            # Best first until ``ik_need`` are reachable; unreachable ones go after everything.
            score = score.copy()
            found = 0
            for i in range(min(self.ik_top, len(score))):
                if self._reachable(rot[i], centre[i], depth[i]):
                    found += 1
                    self._reachable_found = found
                    if found >= self.ik_need:
                        break
                else:
                    score[i] -= 10.0
            self.stats["ik_checked"] = i + 1 if len(score) else 0
        ids = np.array(
            [objs[k].asset.object_id if objs[k].asset.object_id is not None else -1 for k in c["target"][idx]]
        )
        rows = make_rows(rot, centre, width, depth, score, heights=DEFAULT_HEIGHT, object_ids=ids)
        return finalize_rows(rows, self.max_grasps)

    def _nothing(self, reason: str) -> np.ndarray:
        self.no_grasp_reason = reason
        return empty_plan()

    def _candidates(
        self, k: int, mesh: trimesh.Trimesh, pose: np.ndarray, cache: _ObjectCache, com: np.ndarray
    ) -> dict[str, np.ndarray] | None:
        # Relaxed pass: about one sample per sample_spacing^2 of surface (a plate's rim is a small part of it).
        wanted = self.samples_per_object
        if self._p.dense_sampling:
            wanted = min(max(wanted, int(mesh.area / self.sample_spacing**2)), self.max_samples_per_object)
        n = min(wanted, len(cache.points))
        pick = np.sort(self.rng.choice(len(cache.points), size=n, replace=False))
        p = cache.points[pick] @ pose[:3, :3].T + pose[:3, 3]
        nrm = cache.normals[pick] @ pose[:3, :3].T
        # Into the object along the inward normal: the exit is the other side of the slab.
        origins = p - 1e-4 * nrm
        face = np.asarray(mesh.ray.intersects_first(origins, -nrm), dtype=np.int64)
        hit = face >= 0
        if not hit.any():
            return None
        p, nrm, origins, face = p[hit], nrm[hit], origins[hit], face[hit]
        fn = mesh.face_normals[face]
        v0 = mesh.vertices[mesh.faces[face, 0]]
        denom = np.einsum("ij,ij->i", fn, -nrm)
        # Scans stitched from pieces may have a piece wound the other way: the exit normal then
        # points inwards; turn it round (a real exit faces away from the entry).
        if not mesh.is_watertight:
            fn = np.where((denom < 0)[:, None], -fn, fn)
            denom = np.abs(denom)
        with np.errstate(divide="ignore", invalid="ignore"):
            dist = np.einsum("ij,ij->i", fn, v0 - origins) / denom
        q = origins - dist[:, None] * nrm
        # Thin walls (cup rims, plate rims, blades) down to min_thickness; up to the stroke less 3 mm a side.
        ok = (
            (denom > 1e-6)
            & np.isfinite(dist)
            & (dist > self._p.min_thickness)
            & (dist < RG2.max_width - 2 * self._p.side_margin)
        )
        pts = np.stack([p, q], axis=1)
        nrms = np.stack([nrm, fn], axis=1)
        ang = friction_angles(pts, nrms).max(axis=-1)
        ok &= ang <= np.arctan(self._mu_max)
        if not ok.any():
            return None
        p, q = p[ok], q[ok]
        u = (q - p) / np.linalg.norm(q - p, axis=1, keepdims=True)
        ok = np.abs(u[:, 2]) < 0.85  # a vertical closing axis cannot be reached from above
        p, q, u = p[ok], q[ok], u[ok]
        if len(p) == 0:
            return None
        mid = 0.5 * (p + q)
        down = np.array([0.0, 0.0, -1.0])
        a0 = down - (u @ down)[:, None] * u
        a0 /= np.linalg.norm(a0, axis=1, keepdims=True)
        depths = np.asarray(self._p.contact_depths, dtype=np.float64)
        n_p, n_t, n_d = len(p), len(self.tilts), len(depths)
        tilt = np.tile(np.repeat(self.tilts, n_d), n_p)
        rep = n_t * n_d
        u_r, a0_r, mid_r = (np.repeat(x, rep, axis=0) for x in (u, a0, mid))
        approach = tilt_about(u_r, a0_r, tilt)
        depth = np.tile(depths, n_p * n_t)
        # Prior: vertical approaches, contact line near the centre of mass.
        line_dist = np.linalg.norm(np.cross(com - mid_r, u_r), axis=1)
        prior = -approach[:, 2] - 2.0 * line_dist
        return {
            "approach": approach,
            "closing": u_r,
            "centre": mid_r,
            "depth": depth,
            "target": np.full(len(depth), k),
            "prior": prior,
        }

    def _evaluate(
        self,
        mesh: trimesh.Trimesh,
        face_owner: np.ndarray,
        target: np.ndarray,
        rot: np.ndarray,
        centre: np.ndarray,
        depth: np.ndarray,
    ) -> dict[str, np.ndarray]:
        """Closing-line analysis over the finger area of every candidate (see module docstring)."""
        g = RG2
        n = len(rot)
        back = np.arange(0.001, g.finger_length, 0.005)  # distances behind the fingertip
        pad = back <= g.pad_length
        zs = np.array([-0.4, 0.0, 0.4]) * g.finger_height
        bx, bz = np.meshgrid(back, zs, indexing="ij")
        bx, bz, is_pad = bx.ravel(), bz.ravel(), np.repeat(pad, len(zs))
        reach = g.max_width / 2 + g.finger_thickness
        a, y, h = rot[:, :, 0], rot[:, :, 1], rot[:, :, 2]
        x_lv = depth[:, None] - bx[None, :]  # grasp-frame x of each line
        ctr = centre[:, None, :] + x_lv[..., None] * a[:, None, :] + bz[None, :, None] * h[:, None, :]
        hits = cast_closing_lines(mesh, ctr, np.broadcast_to(y[:, None, :], ctr.shape), reach)
        st, yy, face = hits.state, hits.y, hits.face  # (n, L, 2)
        blocked = (st == _BLOCKED).any(axis=(1, 2))
        owner = np.where(face >= 0, face_owner[np.maximum(face, 0)], -1)
        foreign = ((owner >= 0) & (owner != target[:, None, None])).any(axis=(1, 2))
        # Extent of the object towards each finger on each line (side 0 = -y finger, 1 = +y).
        ext = np.where(st == _HIT, np.stack([-yy[..., 0], yy[..., 1]], axis=-1), -np.inf)
        e_pad = np.where(is_pad[None, :, None], ext, -np.inf).max(axis=1)  # (n, 2)
        e_plate = np.where(~is_pad[None, :, None], ext, -np.inf).max(axis=1)
        has_pad = np.isfinite(e_pad).all(axis=1)
        pad_first = (e_pad >= e_plate - g.pad_thickness + 0.001).all(axis=1)
        stop = np.maximum(e_pad, e_plate - g.pad_thickness)
        # Re-centre between the two stops; the width then covers both with margin.
        with np.errstate(invalid="ignore"):  # lines without a pad contact hold -inf; has_pad masks them
            shift = np.where(has_pad, (stop[:, 1] - stop[:, 0]) / 2, 0.0)
            half = np.where(has_pad, (stop[:, 0] + stop[:, 1]) / 2, np.inf)
        # 5 mm to spare a side, less where the object nearly fills the stroke (side_margin at least).
        width = np.minimum(2 * half + 0.01, g.max_width)
        thick = e_pad.sum(axis=1) >= self._p.min_thickness
        fits = 2 * half <= g.max_width - 2 * self._p.side_margin
        ok = ~blocked & ~foreign & has_pad & pad_first & thick & fits
        # Contacts (the pad line reaching furthest on each side) and their normals.
        ext_pad = np.where(is_pad[None, :, None], ext, -np.inf)
        kbest = np.argmax(ext_pad, axis=1)  # (n, 2)
        rows = np.arange(n)
        pts = np.empty((n, 2, 3))
        nrm = np.full((n, 2, 3), np.nan)
        cover = np.zeros(n)
        for side, sign in ((0, -1.0), (1, 1.0)):
            kb = kbest[:, side]
            e = np.where(np.isfinite(e_pad[:, side]), e_pad[:, side], 0.0)
            pts[:, side] = ctr[rows, kb] + (sign * e)[:, None] * y
            f = face[rows, kb, side]
            nrm[:, side] = np.where((f >= 0)[:, None], mesh.face_normals[np.maximum(f, 0)], np.nan)
            near = is_pad[None, :] & (ext[..., side] >= e_pad[:, side, None] - 0.002)
            cover += near.sum(axis=1) / max(1, is_pad.sum()) / 2
        ang = friction_angles(pts, nrm)
        mu = np.tan(np.clip(np.nanmax(np.where(np.isnan(ang), np.pi / 2, ang), axis=1), 0, np.pi / 2 - 1e-6))
        ok &= mu <= self._mu_max
        diag = {
            "n_blocked": blocked,
            "n_foreign": foreign,
            "n_no_pad": ~has_pad,
            "n_plate_first": has_pad & ~pad_first,
            "n_too_wide": has_pad & ~fits,
            "n_mu": has_pad & (mu > self._mu_max),
        }
        width = np.clip(np.where(ok, width, g.max_width), 0.0, g.max_width)
        return {"ok": ok, "width": width, "shift": shift, "mu": mu, "cover": cover, "contacts": pts, **diag}

    def _score(self, rot: np.ndarray, res: dict[str, np.ndarray], coms: np.ndarray) -> np.ndarray:
        vert = -rot[:, 2, 0]  # approach . (-z)
        p = res["contacts"]
        line = p[:, 1] - p[:, 0]
        line /= np.linalg.norm(line, axis=1, keepdims=True)
        com_dist = np.linalg.norm(np.cross(coms - p[:, 0], line), axis=1)
        s_com = 1.0 - np.clip(com_dist / 0.06, 0, 1)
        s_mu = 1.0 - np.clip(res["mu"] / self._mu_max, 0, 1)
        s_wide = 1.0 - np.clip((res["width"] - 0.08) / 0.03, 0, 1)  # room to open beyond the width
        return 0.35 * vert + 0.25 * s_com + 0.15 * s_mu + 0.15 * res["cover"] + 0.10 * s_wide

    # -- reachability (the executor's IK) -----------------------------------------------------
    def _executor_config(self) -> ExecutorConfig:
        cfg = getattr(self.env, "executor_config", None)
        return cfg if isinstance(cfg, ExecutorConfig) else ExecutorConfig()

    def _reachable(self, rot: np.ndarray, centre: np.ndarray, depth: float) -> bool:
        """The executor's IK sequence (pre-grasp from the ready pose, the approach and lift
        lines at its waypoint spacing and branch-jump rule), each configuration also free of
        self-collision and with the links above the table."""
        if self._ik_model is None:
            self._ik_model = robot.robot_only_model()
            self._ik_data = mujoco.MjData(self._ik_model)
            self._arm_adr = [self._ik_model.joint(j).qposadr[0] for j in robot.ARM_JOINTS]
            m = self._ik_model
            base = m.body(robot.BASE_BODY).id
            gripper = {m.body(b).id for b in robot.GRIPPER_BODIES}
            self._link_geoms = np.array(
                [
                    g
                    for g in range(m.ngeom)
                    if (m.geom_contype[g] or m.geom_conaffinity[g])
                    and m.geom_bodyid[g] not in gripper
                    and m.geom_bodyid[g] != base
                    and int(m.geom_type[g]) in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER))
                ],
                dtype=np.int64,
            )
        cfg = self._executor_config()
        tcp = np.eye(4)
        tcp[:3, :3] = rot
        tcp[:3, 3] = centre + (depth - RG2.pad_centre_behind_tip) * rot[:, 0]
        pre = tcp.copy()
        pre[:3, 3] -= cfg.standoff * rot[:, 0]
        lift = tcp.copy()
        lift[2, 3] += cfg.lift_height
        r = solve_ik(self._ik_model, pre, np.asarray(READY_QPOS, dtype=np.float64))
        if not r.converged or not self._config_ok(r.q):
            return False
        q = r.q[self._arm_adr]
        for start, end in ((pre, tcp), (tcp, lift)):
            line_end = self._line(start, end, q, cfg.waypoint_spacing)
            if line_end is None:
                return False
            q = line_end
        return True

    def _line(self, start: np.ndarray, end: np.ndarray, q: np.ndarray, spacing: float) -> np.ndarray | None:
        length = float(np.linalg.norm(end[:3, 3] - start[:3, 3]))
        n = max(2, int(np.ceil(length / spacing)))
        prev = None
        for s in np.linspace(0.0, 1.0, n + 1)[1:]:
            pose = end.copy()
            pose[:3, 3] = start[:3, 3] + s * (end[:3, 3] - start[:3, 3])
            r = solve_ik(self._ik_model, pose, q)
            q_new = r.q[self._arm_adr]
            if not r.converged or (prev is not None and np.abs(q_new - prev).max() > 0.5):
                return None
            if not self._config_ok(r.q):
                return None
            prev = q = q_new
        return q

    def _config_ok(self, qpos: np.ndarray) -> bool:
        """No self-collision (the executor's IK does not look, and a link blocked by another
        stalls the arm short of its target) and the arm links above the table."""
        m, d = self._ik_model, self._ik_data
        assert m is not None, "_reachable builds the IK model first"
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        if any(d.contact[i].dist < -1e-4 for i in range(d.ncon)):
            return False
        g = self._link_geoms
        axis_z = np.abs(d.geom_xmat[g, 8])
        radius, half = m.geom_size[g, 0], m.geom_size[g, 1]
        is_capsule = m.geom_type[g] == int(mujoco.mjtGeom.mjGEOM_CAPSULE)
        side = np.where(is_capsule, radius, radius * np.sqrt(np.clip(1 - axis_z**2, 0, 1)))
        return float(np.min(d.geom_xpos[g, 2] - axis_z * half - side)) >= ARM_TABLE_CLEARANCE
