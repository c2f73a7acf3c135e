"""Grasp networks in plain PyTorch: FGC-GraspNet, its no-depth ablation, the GraspNet baseline.

Modules (docs/networks.md): ``pointops`` (FPS, ball / cylinder query, three-NN, grouping),
``backbone`` (PointNet++ SSG), ``heads`` (approach, crop + local attention, operation),
``model`` (the shared two-stage network), ``fgc_graspnet`` / ``graspnet_baseline`` (the
models), ``config`` (presets ``paper`` and ``cpu``), ``targets`` (training targets from
labels), ``loss`` (the joint loss), ``decode`` (rows, NMS, collision check), ``ensemble``
(several trained networks averaged at shared seeds).

::

    from fgc_sim.nets import FGCGraspNet, compute_loss, decode
    model = FGCGraspNet(preset="cpu")
    end = model(points)                     # (B, N, 3) camera frame
    rows = decode(end, depths=model.cfg.depths)   # list of (k, 17) GraspNet rows
"""

from fgc_sim.nets.config import CropConfig, NetConfig, SAConfig, make_config
from fgc_sim.nets.decode import DecodeConfig, decode, grasp_nms, raw_grasps
from fgc_sim.nets.ensemble import EnsembleNetwork
from fgc_sim.nets.fgc_graspnet import FGCGraspNet
from fgc_sim.nets.graspnet_baseline import GraspNetBaseline
from fgc_sim.nets.loss import LossConfig, compute_loss
from fgc_sim.nets.model import GraspNetwork, build_model, load_checkpoint
from fgc_sim.nets.targets import CloudLabels, ObjectGraspLabels, PreparedLabels, prepare_labels

__all__ = [
    "CloudLabels",
    "CropConfig",
    "DecodeConfig",
    "EnsembleNetwork",
    "FGCGraspNet",
    "GraspNetBaseline",
    "GraspNetwork",
    "LossConfig",
    "NetConfig",
    "ObjectGraspLabels",
    "PreparedLabels",
    "SAConfig",
    "build_model",
    "compute_loss",
    "decode",
    "grasp_nms",
    "load_checkpoint",
    "make_config",
    "prepare_labels",
    "raw_grasps",
]
