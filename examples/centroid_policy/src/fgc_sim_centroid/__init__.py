"""Example fgc-sim policy: grasp the highest object cluster top-down across its narrow side.

Everything a plug-in needs: subclass ``fgc_sim.policies.BasePolicy`` (or just provide
``plan``), read the observation dict, return GraspNet rows in the world frame, best first.
"""

from __future__ import annotations

import numpy as np
from scipy.cluster.hierarchy import fcluster, linkage

from fgc_sim.envs.observation import valid_points
from fgc_sim.grasp.grasp_row import make_rows
from fgc_sim.policies import BasePolicy, empty_plan, finalize_rows

TABLE_CLEARANCE = 0.004  # points lower than this are the table (m)
MAX_WIDTH = 0.11  # RG2 stroke (m)


class CentroidTopDownPolicy(BasePolicy):
    """One candidate per cluster: over its centroid, closing across its narrow horizontal axis."""

    name = "centroid-top-down"

    def plan(self, observation: dict[str, np.ndarray]) -> np.ndarray:
        pts = valid_points(observation)
        pts = pts[pts[:, 2] > TABLE_CLEARANCE]
        if len(pts) < 30:
            return empty_plan()
        sample = pts[self.rng.choice(len(pts), size=min(len(pts), 1500), replace=False)]
        labels = fcluster(linkage(sample[:, :2], "single"), t=0.01, criterion="distance")
        rows = []
        for k in np.unique(labels):
            cluster = sample[labels == k]
            if len(cluster) < 30:
                continue
            xy = cluster[:, :2] - cluster[:, :2].mean(axis=0)
            _, _, vt = np.linalg.svd(xy, full_matrices=False)
            narrow = np.array([vt[1, 0], vt[1, 1], 0.0])  # closing axis: the cluster's narrow direction
            width = float(np.ptp(xy @ vt[1])) + 0.02
            if width > MAX_WIDTH:
                continue
            top = float(cluster[:, 2].max())
            approach = np.array([0.0, 0.0, -1.0])
            rot = np.stack([approach, narrow, np.cross(approach, narrow)], axis=1)
            centre = np.array([*cluster[:, :2].mean(axis=0), top])
            depth = float(np.clip(top - 0.01, 0.01, 0.04))  # fingertips stay above the table
            rows.append(make_rows(rot[None], centre[None], np.array([width]), np.array([depth]), np.array([top]))[0])
        return finalize_rows(np.array(rows)) if rows else empty_plan()
