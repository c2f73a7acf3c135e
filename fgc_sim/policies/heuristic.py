"""``antipodal-heuristic``: analytic grasps from the observed point cloud alone.

Uses only ``points`` and ``points_mask`` of the observation (and the camera position in
``extrinsics`` to orient normals): no segmentation, no object ids, no simulator state.

1. drop padding and the table (z below ``table_z``), thin the cloud on a voxel grid;
2. normals by PCA over the k nearest neighbours (``scipy.spatial.cKDTree``), turned
   towards the camera; Euclidean clusters stand in for objects;
3. two candidate families:

   - antipodal pairs: for a sampled point p, points q within the stroke that lie along
     -n_p, with both normals inside a friction cone around the line p -> q (a camera sees
     both sides of a thin or tilted part only sometimes);
   - top-down slabs, for the sides the camera does not see: over each cluster, closing
     axes at several angles about its principal horizontal axes, a few centres along the
     fingers; the cloud in the finger's height band sets the width (all of it must fit
     between the fingers) and the band's top the grasp height, the fingertips going up to
     4 cm below it but staying above the table; antipodality from the horizontal normals
     at the band's two ends;

   each with a few approach tilts about the closing axis;
4. reject candidates whose RG2 fingers (swept along the approach) or housing contain
   cloud points, or that dip below the table plane (``gripper_check``);
5. score: antipodality, approach verticality, centre near the cluster centroid, room to
   open; best ``max_grasps`` rows.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from fgc_sim.envs.observation import above_table
from fgc_sim.grasp.grasp_row import DEFAULT_HEIGHT, MAX_WIDTH, make_rows
from fgc_sim.pointcloud import oriented_normals
from fgc_sim.policies.base import BasePolicy, empty_plan, finalize_rows
from fgc_sim.policies.gripper_check import RG2, frames, lowest_z, points_in_gripper, tilt_about, voxel_downsample
from fgc_sim.policies.reach import reachable_first

#: Default workspace (world.toml) with the observation's crop margin: rows outside are dropped.
WORKSPACE_X = (0.16 - 0.05, 0.40 + 0.05)
WORKSPACE_Y = (-0.12 - 0.05, 0.12 + 0.05)


def euclidean_clusters(tree: cKDTree, n: int, radius: float) -> np.ndarray:
    """Connected components of the radius graph: a label per point."""
    pairs = tree.query_pairs(radius, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1]


class AntipodalHeuristicPolicy(BasePolicy):
    """Geometric grasp heuristic on the observed cloud; see the module docstring."""

    name = "antipodal-heuristic"

    def __init__(
        self,
        seed: int = 0,
        max_grasps: int = 50,
        table_z: float = 0.004,
        voxel: float = 0.003,
        k_normals: int = 16,
        cluster_radius: float = 0.008,
        min_cluster: int = 30,
        n_samples: int = 300,
        mu: float = 0.5,
        tilts_deg: tuple[float, ...] = (0.0, 20.0, -20.0),
        slab_angles: int = 6,
        table_clearance: float = 0.005,
        width_margin: float = 0.012,
        reach_prior: bool = False,
    ):
        super().__init__(seed)
        self.max_grasps = max_grasps
        self.table_z = table_z
        self.voxel = voxel
        self.k_normals = k_normals
        self.cluster_radius = cluster_radius
        self.min_cluster = min_cluster
        self.n_samples = n_samples
        self.mu = mu
        self.tilts = np.radians(np.asarray(tilts_deg, dtype=np.float64))
        self.slab_angles = slab_angles
        self.table_clearance = table_clearance
        self.width_margin = width_margin
        # Rank rows the UR3 can reach straight down and lift from first (fgc_sim.policies.reach):
        # off, the heuristic's published numbers; on, for comparison with the networks' prior.
        if not isinstance(reach_prior, bool):
            raise ValueError(f"reach_prior is true or false; got {reach_prior!r}")
        self.reach_prior = reach_prior

    # -- plan ----------------------------------------------------------------------------
    def plan(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        mask = np.asarray(observation["points_mask"]).astype(bool)
        pts = np.asarray(observation["points"], dtype=np.float64)[mask]
        pts = pts[above_table(pts, self.table_z)]
        if len(pts) < self.min_cluster:
            return empty_plan()
        pts = voxel_downsample(pts, self.voxel)
        if len(pts) < self.min_cluster:
            return empty_plan()
        camera = np.asarray(observation["extrinsics"], dtype=np.float64)[:3, 3]
        tree = cKDTree(pts)
        normals = oriented_normals(pts, tree, self.k_normals, camera)
        labels = euclidean_clusters(tree, len(pts), self.cluster_radius)
        counts = np.bincount(labels)
        good = counts >= self.min_cluster
        if not good.any():
            return empty_plan()
        centroids = np.zeros((len(counts), 3))
        np.add.at(centroids, labels, pts)
        centroids /= np.maximum(counts, 1)[:, None]

        families = (self._antipodal(pts, normals, tree, labels, good), self._slabs(pts, normals, labels, good))
        fams = [f for f in families if f is not None and len(f["centre"])]
        if not fams:
            return empty_plan()
        c = {k: np.concatenate([f[k] for f in fams]) for k in fams[0]}
        rot = frames(c["approach"], c["closing"])
        inside = (
            (c["centre"][:, 0] >= WORKSPACE_X[0])
            & (c["centre"][:, 0] <= WORKSPACE_X[1])
            & (c["centre"][:, 1] >= WORKSPACE_Y[0])
            & (c["centre"][:, 1] <= WORKSPACE_Y[1])
        )
        ok = inside & (c["width"] <= MAX_WIDTH) & (c["width"] > 0) & (c["approach"][:, 2] <= -0.25)
        ok &= lowest_z(rot, c["centre"], c["width"], c["depth"]) > self.table_clearance
        idx = np.flatnonzero(ok)
        hit = points_in_gripper(
            pts, rot[idx], c["centre"][idx], c["width"][idx], c["depth"][idx], swept=True, safety=0.002, min_hits=2
        )
        idx = idx[~hit]
        if len(idx) == 0:
            return empty_plan()
        rot = rot[idx]
        c = {k: v[idx] for k, v in c.items()}
        vert = -rot[:, 2, 0]
        d_ctr = np.linalg.norm((c["centre"] - centroids[c["cluster"]])[:, :2], axis=1)
        s_ctr = 1.0 - np.clip(d_ctr / 0.05, 0, 1)
        s_wide = 1.0 - np.clip((c["width"] - 0.08) / 0.03, 0, 1)
        score = 0.3 * c["antipodal"] + 0.3 * vert + 0.3 * s_ctr + 0.1 * s_wide
        rows = make_rows(rot, c["centre"], c["width"], c["depth"], score, heights=DEFAULT_HEIGHT, object_ids=-1)
        if self.reach_prior:
            rows = reachable_first(rows)
        return finalize_rows(rows, self.max_grasps)

    # -- candidate families ----------------------------------------------------------------
    def _antipodal(self, pts, normals, tree, labels, good) -> dict[str, np.ndarray] | None:
        cos_lim = np.cos(np.arctan(self.mu))
        cand = np.flatnonzero(good[labels])
        if len(cand) == 0:
            return None
        pick = self.rng.choice(cand, size=min(self.n_samples, len(cand)), replace=False)
        pick.sort()
        reach = MAX_WIDTH - self.width_margin - 0.005
        lists = tree.query_ball_point(pts[pick], reach)
        lens = np.array([len(x) for x in lists])
        if lens.sum() == 0:
            return None
        src = np.repeat(pick, lens)
        dst = np.concatenate([np.asarray(x, dtype=np.int64) for x in lists])
        d = pts[dst] - pts[src]
        dist = np.linalg.norm(d, axis=1)
        sel = dist > 0.005
        src, dst, d, dist = src[sel], dst[sel], d[sel], dist[sel]
        u = d / dist[:, None]
        c1 = -np.einsum("ij,ij->i", normals[src], u)  # p's inward normal along the line
        c2 = np.einsum("ij,ij->i", normals[dst], u)  # q's outward normal along the line
        sel = (c1 >= cos_lim) & (c2 >= cos_lim) & (labels[src] == labels[dst])
        if not sel.any():
            return None
        src, dst, u, dist, q = src[sel], dst[sel], u[sel], dist[sel], np.minimum(c1[sel], c2[sel])
        # Best partner per sampled point.
        order = np.lexsort((-q, src))
        first = np.ones(len(order), dtype=bool)
        first[1:] = src[order][1:] != src[order][:-1]
        best = order[first]
        src, dst, u, dist, q = src[best], dst[best], u[best], dist[best], q[best]
        keep = np.abs(u[:, 2]) < 0.85  # a vertical closing axis cannot be reached from above
        src, dst, u, dist, q = src[keep], dst[keep], u[keep], dist[keep], q[keep]
        if len(src) == 0:
            return None
        mid = 0.5 * (pts[src] + pts[dst])
        down = np.array([0.0, 0.0, -1.0])
        a0 = down - (u @ down)[:, None] * u
        a0 /= np.linalg.norm(a0, axis=1, keepdims=True)
        depths = np.array([0.01, 0.02, 0.03])
        n_t, n_d = len(self.tilts), len(depths)
        rep = n_t * n_d
        u_r, a0_r, mid_r = (np.repeat(x, rep, axis=0) for x in (u, a0, mid))
        tilt = np.tile(np.repeat(self.tilts, n_d), len(src))
        approach = tilt_about(u_r, a0_r, tilt)
        s_ap = (np.repeat(q, rep) - cos_lim) / (1.0 - cos_lim)
        return {
            "approach": approach,
            "closing": u_r,
            "centre": mid_r,
            "width": np.minimum(MAX_WIDTH, np.repeat(dist, rep) + self.width_margin),
            "depth": np.tile(depths, len(src) * n_t),
            "antipodal": s_ap,
            "cluster": np.repeat(labels[src], rep),
        }

    def _slabs(self, pts, normals, labels, good) -> dict[str, np.ndarray] | None:
        half_h = RG2.finger_height / 2 + 0.003
        out: dict[str, list[Any]] = {  # axes and centres (arrays), width, depth, score, cluster (scalars)
            k: [] for k in ("approach", "closing", "centre", "width", "depth", "antipodal", "cluster")
        }
        down = np.array([0.0, 0.0, -1.0])
        for lab in np.flatnonzero(good):
            cp = pts[labels == lab]
            cn = normals[labels == lab]
            xy = cp[:, :2]
            ctr = xy.mean(axis=0)
            cov = np.cov((xy - ctr).T)
            _, vecs = np.linalg.eigh(cov)
            minor = vecs[:, 0]
            base = np.arctan2(minor[1], minor[0])
            # The minor axis itself, then the other angles of the fan and the off-centre
            # bands jittered by the policy's generator (a seed changes the candidate set).
            jitter = self.rng.uniform(-0.5, 0.5, size=self.slab_angles) * np.pi / (2 * self.slab_angles)
            jitter[0] = 0.0
            shifts = self.rng.uniform(-0.1, 0.1, size=(self.slab_angles, 5))
            shifts[:, 0] = 0.0
            for k in range(self.slab_angles):
                th = base + k * np.pi / self.slab_angles + jitter[k]
                close = np.array([np.cos(th), np.sin(th)])
                along = np.array([-close[1], close[0]])
                s_along = (xy - ctr) @ along
                lo_a, hi_a = np.percentile(s_along, [5, 95])
                for j, frac in enumerate((0.0, -0.25, 0.25, -0.5, 0.5)):
                    frac = frac + shifts[k, j]
                    off = frac * (hi_a - lo_a) / 2 + (lo_a + hi_a) / 2 * (j != 0)
                    band = np.abs(s_along - off) <= half_h
                    if band.sum() < 8:
                        continue
                    bp = cp[band]
                    z_top = float(bp[:, 2].max())
                    depth = float(np.clip(z_top - self.table_clearance - 0.003, 0.01, 0.04))
                    t_z = max(z_top, self.table_clearance + 0.003 + depth)
                    tip_z = t_z - depth
                    sel = bp[:, 2] >= tip_z - 0.002
                    if not sel.any():  # the band lies below the lowest allowed fingertip (e.g. a tilted cloud)
                        continue
                    above, above_n = bp[sel], cn[band][sel]
                    s_close = (above[:, :2] - ctr) @ close
                    lo, hi = float(s_close.min()), float(s_close.max())
                    # Antipodality seen from above: the outward horizontal normals at both
                    # ends of the band should point along -closing and +closing.
                    ends = []
                    for sign, edge in ((-1.0, lo), (1.0, hi)):
                        nh = above_n[np.abs(s_close - edge) <= 0.004, :2].sum(axis=0)
                        norm = float(np.linalg.norm(nh))
                        ends.append(sign * float(nh @ close) / norm if norm > 1e-9 else 0.0)
                    s_ap = float(np.clip(np.mean(ends), 0.0, 1.0))
                    width = hi - lo + self.width_margin
                    if width > MAX_WIDTH:
                        continue
                    c_xy = ctr + off * along + (lo + hi) / 2 * close
                    centre = np.array([c_xy[0], c_xy[1], t_z])
                    closing = np.array([close[0], close[1], 0.0])
                    for tilt in self.tilts:
                        a = tilt_about(closing[None], down[None], np.array([tilt]))[0]
                        out["approach"].append(a)
                        out["closing"].append(closing)
                        out["centre"].append(centre)
                        out["width"].append(width)
                        out["depth"].append(depth)
                        out["antipodal"].append(s_ap)
                        out["cluster"].append(lab)
        if not out["centre"]:
            return None
        return {k: np.asarray(v) for k, v in out.items()}
