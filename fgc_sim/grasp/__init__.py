"""Grasps: the 17-float row (``grasp_row``) and labels from object meshes (docs/labels.md).

Label modules, one concern each: ``views`` (orientations), ``sampling`` (surface points),
``gripper`` (the gripper model), ``contacts`` (ray-cast contacts and width), ``collision``
(gripper boxes vs points / table), ``fcm`` and ``hpm`` (the metrics), ``labels`` (an
object's label set and its cache), ``scene_labels`` (objects placed in a scene), ``plot``.

The names below load on first use, so importing ``fgc_sim.grasp.grasp_row`` does not pull
in trimesh and scipy.
"""

from __future__ import annotations

import importlib
from typing import Any

_LAZY = {
    "DEFAULT_GRIPPER": "fgc_sim.grasp.gripper",
    "GripperGeometry": "fgc_sim.grasp.gripper",
    "GraspStatus": "fgc_sim.grasp.status",
    "LABEL_FORMAT_VERSION": "fgc_sim.grasp.labels",
    "LabelParams": "fgc_sim.grasp.labels",
    "ObjectLabels": "fgc_sim.grasp.labels",
    "compute_object_labels": "fgc_sim.grasp.labels",
    "compute_point_labels": "fgc_sim.grasp.labels",
    "labels_for_asset": "fgc_sim.grasp.labels",
    "load_labels": "fgc_sim.grasp.labels",
    "save_labels": "fgc_sim.grasp.labels",
    "grasp_rows": "fgc_sim.grasp.scene_labels",
    "scene_collision_labels": "fgc_sim.grasp.scene_labels",
}

__all__ = sorted(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'fgc_sim.grasp' has no attribute {name!r}")
